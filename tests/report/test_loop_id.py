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


def test_the_controller_segments_are_the_importers_segments_with_every_row_and_the_encoders():
    # The one split of the closed-loop files, checked against the strict importer's
    # (neckid/datasets/humasoft.py, pose_id): same segments, same times since the step,
    # and the IMU the importer reads is the target less the recorded error.
    from neckid.csvio import read_numeric_csv
    from neckid.report.settling import closed_loop_files, read_closed_loop_segments

    segs = loop_id.controller_segments(DATA)
    imported = [s for p in closed_loop_files(DATA) for s in read_closed_loop_segments(p)]
    assert [(s.source, s.index) for s in segs] == [(s.source, s.index) for s in imported]
    for s, r in zip(segs, imported):
        assert s.period_s == pytest.approx(0.02, abs=1e-12)
        assert np.array_equal(s.time_s, r.time_s)
        assert np.abs(s.inclination_target_deg - s.error_deg - r.inclination_deg).max() < 1e-5
    # No row trimmed or moved: per file the segments put back together are the file's columns.
    for path in closed_loop_files(DATA):
        t = read_numeric_csv(path, required=("encoder1", "encoder2", "encoder3", "control_signal_m1",
                                             "control_signal_m2", "control_signal_m3"), extra="ignore")
        mine = [s for s in segs if s.source == path.name]
        assert np.array_equal(np.vstack([s.encoder for s in mine]),
                              np.column_stack([t[f"encoder{k}"] for k in (1, 2, 3)]))
        assert np.array_equal(np.vstack([s.control_signal for s in mine]),
                              np.column_stack([t[f"control_signal_m{k}"] for k in (1, 2, 3)]))


def test_the_drive_unit_check_gives_the_figures_of_its_own_split():
    # drive_unit_check's figures as computed at commit bc6ecd1, before ControllerSegment
    # carried the time base (then: row count times 0.02 s); the module docstring quotes them.
    r = loop_id.drive_unit_check(DATA)
    assert [(row["file"], row["payload_kg"]) for row in r["open_loop"]] == [
        ("spring_test_0gr.csv", 0.0), ("spring_test_1000gr.csv", 1.0)]
    assert [row["gain"] for row in r["open_loop"]] == pytest.approx([0.8924989001867684, 0.9817401900526022],
                                                                     rel=1e-12)
    assert [row["payload_kg"] for row in r["closed_loop"]] == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert [row["gain_if_42_78_deg"] for row in r["closed_loop"]] == pytest.approx(
        [0.9276228779662989, 0.7660679225927858, 1.353628128258191, 1.3147208219326845, 1.3315069789250138,
         1.3126075064959428], rel=1e-12)
    assert [row["gain_if_rad"] for row in r["closed_loop"]] == pytest.approx(
        [0.690748708095068, 0.5697139761128823, 1.0093297094997622, 0.9802942174052541, 0.9928708923008952,
         0.9787615827825878], rel=1e-12)
