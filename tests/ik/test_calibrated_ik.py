"""Calibrated analytical IK: recovers known geometry, exports, serves through the CLI."""

import math

import numpy as np
import pytest

from neckid.ik.calibrated import CalibratedAnalyticalIK, CalibrationParams, calibrated_motor_angles
from neckid.ik import ConstantCurvatureIK
from neckid.necks import get_neck


@pytest.fixture(scope="module")
def truth():
    g = get_neck("thesis-soft")
    p = CalibrationParams(0.12, 0.046, g.winch_radius_m, math.radians(4.0), (0.03, 0.03, 0.03),
                          tuple(g.cable_angles_rad))
    rng = np.random.default_rng(0)
    inc = rng.uniform(3, 38, 400)
    ori = rng.uniform(0, 360, 400)
    theta = calibrated_motor_angles(np.deg2rad(inc), np.deg2rad(ori), p) + rng.normal(0, 1e-3, (400, 3))
    return g, p, inc, ori, theta


def test_nominal_params_equal_the_cc_model():
    g = get_neck("thesis-soft")
    inc, ori = np.linspace(0, 40, 9), np.linspace(0, 350, 9)
    np.testing.assert_allclose(CalibratedAnalyticalIK(g).motor_angles(inc, ori),
                               ConstantCurvatureIK(g).motor_angles(inc, ori), atol=1e-12)


def test_fit_recovers_the_geometry(truth):
    g, p, inc, ori, theta = truth
    ik = CalibratedAnalyticalIK.fit(g, inc, ori, theta, offsets="common")
    q = ik.params
    assert q.length_m == pytest.approx(p.length_m, rel=0.05)
    assert q.anchor_radius_m == pytest.approx(p.anchor_radius_m, rel=0.01)
    assert q.orientation_offset_rad == pytest.approx(p.orientation_offset_rad, abs=math.radians(0.2))
    assert q.offsets_rad[0] == pytest.approx(0.03, abs=2e-3)
    assert ik.fit_info["rmse_deg"] < 0.1
    nominal = ConstantCurvatureIK(g).motor_angles(inc, ori)
    assert np.sqrt(np.mean((nominal - theta) ** 2)) > 10 * np.sqrt(np.mean((ik.motor_angles(inc, ori) - theta) ** 2))


def test_export_load_round_trip_and_cli(truth, tmp_path):
    from neckid.cli.main import main
    from neckid.ik import load_model

    g, p, inc, ori, theta = truth
    ik = CalibratedAnalyticalIK.fit(g, inc, ori, theta)
    folder = ik.export(tmp_path / "cal")
    back = load_model(folder, geometry=g)
    assert isinstance(back, CalibratedAnalyticalIK)
    np.testing.assert_allclose(back.motor_angles(inc, ori), ik.motor_angles(inc, ori), atol=1e-14)
    with pytest.raises(Exception, match="neck"):
        load_model(folder, geometry=get_neck("spring"))
    out = tmp_path / "out.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["ik", "--neck", "thesis-soft", "--model", str(folder), "--inclination", "20",
                   "--orientation", "90", "--json"])
    assert rc == 0
    text = buf.getvalue()
    expected = ik.motor_angles(20.0, 90.0)
    for v in expected:
        assert f"{v:.6f}"[:7] in text


def test_fit_refuses_too_few_samples():
    from neckid.errors import InputError

    g = get_neck("thesis-soft")
    with pytest.raises(InputError, match="6"):
        CalibratedAnalyticalIK.fit(g, [10, 20], [0, 90], np.zeros((2, 3)))
