"""The group's outer loop identified from the recorded controller signals (spring-closed-loop)."""

from pathlib import Path

import numpy as np
import pytest

from neckid.control.identify import load_identified_law, simulate_law
from neckid.necks.presets import configs_dir
from neckid.report import loop_id

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "humasoft"


@pytest.fixture(scope="module")
def result():
    return loop_id.identify_group_loop(DATA)


def test_the_cc_ik_is_the_group_ik_of_the_kinematics_columns():
    # The files' kinematics_* columns are the group's FK of the encoders: the CC model
    # of the spring geometry reproduces them (the oracle is the recorded column).
    from neckid.csvio import read_numeric_csv

    path = DATA / "spring-closed-loop" / "frontier_test_400gr.csv"
    t = read_numeric_csv(path, required=("encoder1", "encoder2", "encoder3", "kinematics_inclination"),
                         extra="ignore")
    inc, _ = loop_id.commanded_poses(np.column_stack([t[f"encoder{k}"] for k in (1, 2, 3)]))
    bent = t["kinematics_inclination"] > 3.0
    assert np.sqrt(np.mean((inc[bent] - t["kinematics_inclination"][bent]) ** 2)) < 0.1


def test_the_recorded_controller_is_a_pi_with_one_pole_on_the_error_alone(result):
    assert result["segments"] == 18
    # u = C(z) e from rest: the first command is b0 times the first error, in every
    # segment that starts away from the target, to the recording's rounding.
    first = result["first_command_over_error"]
    assert first["n"] >= 12 and first["max"] - first["min"] < 1e-4
    assert result["law"].b[0] == pytest.approx(first["min"], abs=1e-3)
    # Only the inclination is closed: the commanded orientation is the target's.
    assert result["orientation_follows_target_deg"] < 0.05
    # The data pick the structure: the pole halves the PI's residual; it holds on
    # held-out segments; the same law at every payload.
    s = result["structures"]
    assert s["pi-filter"]["rms_deg"] < 0.6 * s["pi"]["rms_deg"]
    assert result["pooled"]["held_out_rms_deg_max"] < 0.05
    b0 = [r["b"][0] for r in result["per_payload"]]
    ki = [r["ki_per_s"] for r in result["per_payload"]]
    assert np.ptp(b0) < 0.005 and np.ptp(ki) < 0.02
    # About ten times below the thesis's FOPI at its 20 rad/s crossover.
    ratio = result["thesis"]["gain_at_20_rad_s"] / result["pooled"]["gain_at_20_rad_s"]
    assert 8.0 < ratio < 14.0


def test_the_shipped_law_reproduces_the_recorded_commands(result):
    law = load_identified_law(configs_dir() / "control" / "spring-group-loop.yaml")
    assert np.allclose(law.b, result["law"].b, atol=1e-6) and law.a == pytest.approx(result["law"].a, abs=1e-6)
    seg = loop_id.controller_segments(DATA)[7]
    u = simulate_law(law, seg.error_deg)
    assert np.sqrt(np.mean((u - seg.commanded_inclination_deg) ** 2)) < 0.05


def test_the_two_readings_of_a_control_unit_each_match_the_open_loop_gain_on_half_the_payloads():
    # The open-loop files (targets in degrees) give the neck's gain; the closed-loop
    # commands read at 42.78 deg per unit match it at 0 kg, read as rad at 1 kg.
    r = loop_id.drive_unit_check(DATA)
    ol = {row["payload_kg"]: row["gain"] for row in r["open_loop"]}
    cl = {row["payload_kg"]: row for row in r["closed_loop"]}
    assert 0.8 < ol[0.0] < 1.0 and 0.9 < ol[1.0] < 1.1
    for row in cl.values():  # the readings differ by the unit ratio, 57.30 / 42.78
        assert row["gain_if_42_78_deg"] / row["gain_if_rad"] == pytest.approx(57.2958 / 42.78, rel=0.02)
    assert abs(cl[0.0]["gain_if_42_78_deg"] - ol[0.0]) < 0.1 < abs(cl[0.0]["gain_if_rad"] - ol[0.0])
    assert abs(cl[1.0]["gain_if_rad"] - ol[1.0]) < 0.1 < abs(cl[1.0]["gain_if_42_78_deg"] - ol[1.0])
