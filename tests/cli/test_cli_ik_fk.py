"""``neckid ik`` and ``neckid fk`` through the installed entry point."""


import numpy as np
import pytest

from neckid.ik import analytical_ik
from neckid.necks import get_neck

from .conftest import assert_user_error


def test_ik_json_matches_the_library(neckid_cli):
    res = neckid_cli("ik", "--neck", "teo", "--inclination", 15, "--orientation", 225, "--json")
    assert res.rc == 0, res.err
    out = res.json()
    ik = analytical_ik(get_neck("teo"))
    np.testing.assert_allclose(out["motor_angles_rad"], ik.motor_angles(15.0, 225.0), rtol=1e-15)
    np.testing.assert_allclose(out["cable_lengths_m"], ik.cable_lengths(15.0, 225.0), rtol=1e-15)
    assert len(out["motor_angles_rad"]) == 3 and len(out["cable_lengths_m"]) == 3


@pytest.mark.parametrize("neck", ["thesis-soft", "teo", "soft-arm"])
def test_ik_then_fk_round_trip(neckid_cli, neck):
    ik = neckid_cli("ik", "--neck", neck, "--inclination", 27.5, "--orientation", 300, "--json").json()
    for flag, key in (("--motor-angles", "motor_angles_rad"), ("--cable-lengths", "cable_lengths_m")):
        values = [repr(v) for v in ik[key]]
        fk = neckid_cli("fk", "--neck", neck, flag, *values, "--json")
        assert fk.rc == 0, fk.err
        out = fk.json()
        assert abs(out["inclination_deg"] - 27.5) < 1e-9
        assert abs(out["orientation_deg"] - 300.0) < 1e-7


def test_fk_orientation_is_null_at_zero_inclination(neckid_cli):
    out = neckid_cli("fk", "--neck", "thesis-soft", "--motor-angles", 0, 0, 0, "--json").json()
    assert out["inclination_deg"] == 0.0 and out["orientation_deg"] is None


def test_ik_batch_csv(neckid_cli, tmp_path):
    csv = tmp_path / "poses.csv"
    csv.write_text("inclination_deg,orientation_deg,payload_kg\n5,0,0\n20,90,0.5\n35,270,1\n")
    out = neckid_cli("ik", "--neck", "spring", "--poses", csv, "--json").json()
    theta = np.array(out["motor_angles_rad"])
    assert theta.shape == (3, 3) and np.array(out["cable_lengths_m"]).shape == (3, 3)
    ik = analytical_ik(get_neck("spring"))
    np.testing.assert_allclose(theta, ik.motor_angles([5, 20, 35], [0, 90, 270], [0, 0.5, 1]), rtol=1e-12)
    out2 = neckid_cli("ik", "--neck", "thesis-soft", "--poses", csv, "--json").json()
    assert np.array(out2["motor_angles_rad"]).shape == (3, 3)


def test_ik_human_output(neckid_cli):
    res = neckid_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", 90)
    assert res.rc == 0 and "theta1_rad" in res.out and "2.387630" in res.out


@pytest.mark.parametrize("args,fragments", [
    (("--inclination", "nan", "--orientation", 0), ("inclination_deg=nan", "finite")),
    (("--inclination", "inf", "--orientation", 0), ("inclination_deg=inf",)),
    (("--inclination", 10, "--orientation=-inf"), ("orientation_deg=-inf",)),
    (("--inclination", 40.5, "--orientation", 0), ("inclination_deg=40.5", "maximum 40")),
    (("--inclination", -1, "--orientation", 0), ("inclination_deg=-1.0", "minimum 0")),
    (("--inclination", 10, "--orientation", 0, "--payload", -0.5), ("payload_kg=-0.5",)),
    (("--inclination", "ten", "--orientation", 0), ("'ten'",)),
    (("--inclination", 10), ("--orientation",)),
])
def test_ik_bad_input(neckid_cli, args, fragments):
    assert_user_error(neckid_cli("ik", "--neck", "thesis-soft", *args), *fragments)


def test_ik_unknown_neck(neckid_cli):
    assert_user_error(neckid_cli("ik", "--neck", "giraffe", "--inclination", 1, "--orientation", 0),
                      "giraffe", "thesis-soft")


def test_ik_bad_csv(neckid_cli, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("inclination_deg,orientation_deg\n5,0\nfive,10\n")
    assert_user_error(neckid_cli("ik", "--neck", "teo", "--poses", bad), "line 3", "'five'")
    missing = tmp_path / "missing.csv"
    missing.write_text("inc,ori\n5,0\n")
    assert_user_error(neckid_cli("ik", "--neck", "teo", "--poses", missing), "inclination_deg")
    out_of_range = tmp_path / "range.csv"
    out_of_range.write_text("inclination_deg,orientation_deg\n5,0\n45,10\n")
    assert_user_error(neckid_cli("ik", "--neck", "teo", "--poses", out_of_range), "45.0", "index 1")
    assert_user_error(neckid_cli("ik", "--neck", "teo", "--poses", tmp_path / "nope.csv"), "not found")


@pytest.mark.parametrize("args,fragments", [
    (("--motor-angles", 1, 2), ("expected 3",)),
    (("--motor-angles", 1, 2, 3, 4), ("unrecognized",)),
    (("--cable-lengths", 0.1, "nan", 0.1), ("cable_lengths_m[1]=nan",)),
    (("--cable-lengths", 0.1, -0.2, 0.1), ("cable_lengths_m[1]=-0.2",)),
    (("--cable-lengths", 0.05, 0.15, 0.15), ("above the workspace maximum 40",)),
    (("--motor-angles", "inf", 0, 0), ("motor_angles_rad[0]=inf",)),
    ((), ("exactly one of",)),
])
def test_fk_bad_input(neckid_cli, args, fragments):
    assert_user_error(neckid_cli("fk", "--neck", "thesis-soft", *args), *fragments)


def test_help_has_full_examples(neckid_cli):
    for cmd in ("ik", "fk"):
        res = neckid_cli(cmd, "--help")
        assert res.rc == 0 and f"neckid {cmd} --neck" in res.out
