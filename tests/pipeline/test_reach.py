"""The reach of a model: the closest pose the virtual neck gets to a target through it.

The oracle is a model whose image misses part of the workspace by construction:
the constant-curvature IK asked for half the inclination, so commanding the
workspace's 40 deg takes the neck only to the pose the CC IK gives for 20 deg.
A target beyond that rim is out of reach by the distance to the rim, which the
test computes on its own from the neck's statics and IMU model.
"""

import numpy as np
import pandas as pd
import pytest

from neckid.errors import InputError
from neckid.ik import analytical_ik
from neckid.ik.base import InverseKinematics
from neckid.kinematics.imu import pose_from_pitch_roll
from neckid.kinematics.rotation import platform_normal
from neckid.necks import get_neck
from neckid.pipeline.study import (
    REACH_TOLERANCE_DEG,
    comparison_markdown,
    comparison_rows,
    reach,
    reach_outcomes,
)
from neckid.twin import VirtualNeck


class HalfTiltIK(InverseKinematics):
    """The CC IK at half the asked inclination: its image ends near 20 deg."""

    model_kind = "test-half-tilt"

    def __init__(self, geometry):
        super().__init__(geometry)
        self._cc = analytical_ik(geometry)

    def _motor_angles(self, inclination_rad, orientation_rad, payload_kg):
        return self._cc._motor_angles(0.5 * inclination_rad, orientation_rad, payload_kg)


@pytest.fixture(scope="module")
def neck():
    return get_neck("thesis-soft")


def _imu_pose_deg(geometry, theta, payload_kg, seed=0):
    """The settled, noise-free IMU reading, written out from the IMU's documented model
    (gain and bias on pitch and roll of the platform normal; no mounting offset)."""
    vn = VirtualNeck(geometry, seed=seed)
    res = vn.settle(theta, payload_kg)
    imu = vn.config.imu
    assert tuple(imu.mount_offset_deg) == (0.0, 0.0)
    z = res.rotation[:, :, 2]
    roll = -np.arcsin(z[:, 1]) * imu.scale[0] + np.radians(imu.bias_deg[0])
    pitch = np.arctan2(z[:, 0], z[:, 2]) * imu.scale[1] + np.radians(imu.bias_deg[1])
    a, b = pose_from_pitch_roll(pitch, roll)
    return np.degrees(a), np.degrees(b)


def _distance_deg(a1, b1, a2, b2):
    n1 = platform_normal(np.radians(a1), np.radians(b1))
    n2 = platform_normal(np.radians(a2), np.radians(b2))
    return np.degrees(np.arccos(np.clip(np.sum(n1 * n2, axis=-1), -1.0, 1.0)))


def test_the_analytical_ik_reaches_every_target_of_the_grid_range(neck):
    targets_a = np.array([5.0, 12.5, 24.5, 33.0])
    targets_b = np.array([0.0, 100.0, 230.0, 298.0])
    for payload in (0.0, 1.0):
        r = reach(neck, analytical_ik(neck), targets_a, targets_b, payload)
        assert r["in_reach"].all(), r
        assert (r["reach_error_deg"] < 0.05).all(), r["reach_error_deg"].tolist()
        # the command it names takes the neck there (recomputed independently)
        a, b = _imu_pose_deg(neck, analytical_ik(neck).motor_angles(
            r["command_inclination_deg"].to_numpy(), r["command_orientation_deg"].to_numpy()), payload)
        assert np.allclose(a, r["reached_inclination_deg"], atol=1e-9)
        assert np.allclose(_distance_deg(a, b, targets_a, targets_b), r["reach_error_deg"], atol=1e-9)


def test_a_target_beyond_the_image_is_out_of_reach_by_its_distance_to_the_rim(neck):
    ik = HalfTiltIK(neck)
    targets_a, targets_b = np.array([10.0, 30.0]), np.array([60.0, 200.0])
    r = reach(neck, ik, targets_a, targets_b, 0.0)
    assert r["in_reach"].tolist() == [True, False]
    assert r.loc[0, "reach_error_deg"] < 0.05
    # oracle: the rim of the image is the workspace's edge (40 deg asked, 20 deg commanded),
    # the closest rim point to an outside target found on a fine sweep of orientations
    rim_b = np.linspace(150.0, 250.0, 2001)
    theta = analytical_ik(neck).motor_angles(np.full(rim_b.size, 20.0), rim_b)
    a, b = _imu_pose_deg(neck, theta, 0.0)
    rim = _distance_deg(a, b, 30.0, 200.0).min()
    assert 5.0 < rim  # the construction misses the target by far
    assert r.loc[1, "reach_error_deg"] == pytest.approx(rim, abs=0.01)
    assert r.loc[1, "command_inclination_deg"] == pytest.approx(40.0, abs=0.05)


def test_reach_refuses_mismatched_targets(neck):
    with pytest.raises(InputError, match="2 inclinations and 1 orientations"):
        reach(neck, analytical_ik(neck), [10.0, 20.0], [0.0])
    with pytest.raises(InputError, match="orientation"):
        reach(neck, analytical_ik(neck), [10.0], [np.nan])


def _poses(model, reached):
    """Outer-loop poses of one model at 0 kg: targets and the settled IMU poses."""
    t = np.array([[10.0, 60.0], [30.0, 200.0]])
    return pd.DataFrame({
        "model": model, "payload_kg": 0.0, "outer_loop": True, "pose_id": [0, 1],
        "target_inclination_deg": t[:, 0], "target_orientation_deg": t[:, 1],
        "reached_inclination_deg": reached[:, 0], "reached_orientation_deg": reached[:, 1],
        "refused": False, "settled": True, "settling_time_s": 3.0, "refused_corrections": 0,
        "inclination_error_deg": reached[:, 0] - t[:, 0], "inclination_error_pct": np.nan,
        "orientation_error_deg": 0.0})


def test_reach_outcomes_search_only_what_the_loop_missed_and_count_it(neck):
    from neckid.pipeline.evaluate_closed_loop import summarise

    # the half-tilt model settled on the first target; the second ended at its rim
    poses = pd.concat([_poses("half", np.array([[10.1, 60.0], [17.0, 200.0]])),
                       _poses("cc", np.array([[10.0, 60.0], [29.9, 200.0]]))], ignore_index=True)
    table = reach_outcomes(neck.name, {"half": HalfTiltIK(neck), "cc": None}, poses)
    assert table["searched"].tolist() == [False, True, False, False]
    assert table["in_reach"].tolist() == [True, False, True, True]
    assert table.loc[1, "reach_error_deg"] > REACH_TOLERANCE_DEG
    assert np.isnan(table.loc[0, "reach_error_deg"])
    rows = comparison_rows({"outer loop": summarise(poses)}, table, {"outer loop": poses})
    by = {r["model"]: r for r in rows}
    assert by["half"]["poses_out_of_reach"] == 1 and by["cc"]["poses_out_of_reach"] == 0
    # the mean over the targets in reach leaves out only the one out of reach
    assert by["half"]["inclination_mean_abs_error_in_reach_deg"] == pytest.approx(0.1)
    assert by["half"]["inclination_mean_abs_error_deg"] == pytest.approx((0.1 + 13.0) / 2)
    md = comparison_markdown(rows)
    assert "| out of reach | mean in reach (deg) |" in md.splitlines()[0]
    assert "| 1/2 | 0.10 |" in md
    # without reach outcomes the table keeps its columns
    assert "out of reach" not in comparison_markdown(comparison_rows({"outer loop": summarise(poses)}))


def test_the_report_lists_every_target_out_of_reach():
    from neckid.pipeline.demo import _reach_lines

    off = {"model": "m", "payload_kg": 0.5, "pose_id": 2, "target_inclination_deg": 32.36,
           "target_orientation_deg": 297.97, "loop_error_deg": 9.28, "reach_error_deg": 7.17,
           "command_inclination_deg": 30.6, "command_orientation_deg": 299.4}
    lines = _reach_lines({"file": "reach.csv", "tolerance_deg": 0.5, "searched": 3, "out_of_reach": [off]})
    text = "\n".join(lines)
    assert "3 searched" in text and "Outside the model's reach" in text
    assert "`m` at 0.5 kg: target 32.4 deg at 298 deg; the closest the neck gets is 7.17 deg" in text
    assert "the outer loop ended 9.28 deg" in text
    none = "\n".join(_reach_lines({"file": "reach.csv", "tolerance_deg": 0.5, "searched": 0, "out_of_reach": []}))
    assert "Every target is within reach of every model." in none
    assert _reach_lines(None) == []
