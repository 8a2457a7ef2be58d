"""Closed-loop evaluation through the virtual CAN stack (thesis Section 6.6, Figure 6.26).

The learned IK is trained on virtual-neck data as the IMU reads it (the static
reading of the twin's IMU model: its filter settled, its scale and bias, plus
noise), as a dataset collected on the neck would be; the analytical IK knows
neither the twin's rod nor its IMU, so it must lose at 1 kg.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from neckid.control.outer_loop import OuterLoopConfig
from neckid.hardware.config import HardwareConfig
from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.outputs import MARKER_NAME, output_folder
from neckid.pipeline.evaluate_closed_loop import evaluate_closed_loop, summarise, write_results
from neckid.trajectories import Trajectory

PAYLOAD = 1.0


def imu_read_dataset(payload_kg: float, seed: int = 0):
    """The thesis grid commanded through the twin, its poses as the twin's IMU reads them at rest."""
    from neckid.datasets.twin_bulk import twin_grid_dataset
    from neckid.kinematics.imu import pose_from_pitch_roll
    from neckid.twin import VirtualNeck
    from neckid.units import DEG2RAD, RAD2DEG

    ds = twin_grid_dataset("thesis-soft", samples_per_pose=4, seed=seed, payload_kg=payload_kg)
    f = ds.frame
    first = f.groupby("pose_id", sort=True).first()
    theta = first[["cmd_theta1_rad", "cmd_theta2_rad", "cmd_theta3_rad"]].to_numpy()
    neck = VirtualNeck(get_neck("thesis-soft"), seed=seed)
    rot = neck.settle(theta, payload_kg).rotation
    imu = neck.config.imu
    from neckid.twin.imu import mount_rotation
    d = rot @ mount_rotation(*imu.mount_offset_deg)[:, 2]
    roll = -np.arcsin(np.clip(d[:, 1], -1, 1)) * imu.scale[0] + imu.bias_deg[0] * DEG2RAD
    pitch = np.arctan2(d[:, 0], d[:, 2]) * imu.scale[1] + imu.bias_deg[1] * DEG2RAD
    inc, ori = pose_from_pitch_roll(pitch, roll)
    idx = f["pose_id"].to_numpy()
    rng = np.random.default_rng(seed)
    f["inclination_deg"] = inc[idx] * RAD2DEG + rng.normal(0, 0.05, len(f))
    f["orientation_deg"] = np.mod(ori[idx] * RAD2DEG + rng.normal(0, 0.1, len(f)), 360.0)
    return ds


@pytest.fixture(scope="module")
def models():
    from neckid.necks.presets import configs_dir
    from neckid.report.realdata import fit_model_from_config

    g = get_neck("thesis-soft")
    learned, _ = fit_model_from_config(configs_dir() / "train" / "neckid-best.yaml", imu_read_dataset(PAYLOAD), g)
    return g, {"analytical": analytical_ik(g), "learned": learned}


# A short trajectory across the workspace; the bus at TEO's 20 ms SYNC keeps it CI-sized.
FAST_BUS = dataclasses.replace(HardwareConfig(), sync_period_s=0.02)


def _traj(poses):
    return Trajectory(name="eval-test", poses=np.asarray(poses, float), payload_kg=0.0, dwell_s=1.0,
                      sample_rate_hz=50)


def test_learned_ik_beats_analytical_at_1_kg(models, tmp_path):
    g, iks = models
    traj = _traj([[12.0, 30.0], [22.0, 150.0], [28.0, 260.0]])
    poses, trace = evaluate_closed_loop(g, iks, traj, payloads_kg=(PAYLOAD,), hardware_config=FAST_BUS)
    s = {row["model"]: row for row in summarise(poses)}
    print({m: round(r["inclination_mean_abs_error_deg"], 3) for m, r in s.items()})
    assert s["analytical"]["poses_refused"] == s["learned"]["poses_refused"] == 0
    assert s["learned"]["inclination_mean_abs_error_deg"] < s["analytical"]["inclination_mean_abs_error_deg"]
    # the percent figure is the deg figure over the target (Figure 6.26)
    ok = poses[poses["model"] == "analytical"]
    assert np.allclose(ok["inclination_error_pct"], 100 * ok["inclination_error_deg"] / ok["target_inclination_deg"])
    out = tmp_path / "eval"
    with output_folder(out, command="neckid evaluate") as work:
        doc = write_results(poses, trace, summarise(poses), work, {"neck": g.name}, final=out)
    assert (out / MARKER_NAME).exists()
    for p in doc["files"]["plots"]:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# The thesis's outer-loop gains (crossover 20 rad/s) assume a faster sensor than the twin's
# IMU (a 0.5 s filter): with the learned IK, 1.3 times as sensitive as the analytical one
# here, they limit-cycle on this neck. Gains sized for that lag (crossover near 1 rad/s).
TWIN_LOOP = OuterLoopConfig(kp=1.0, ki=2.0, lam=0.9)


def test_outer_loop_settles_below_half_a_degree_at_every_payload(models):
    g, iks = models
    traj = _traj([[18.0, 100.0]])
    poses, _ = evaluate_closed_loop(g, iks, traj, payloads_kg=(0.0, 0.5, 1.0), outer_loop=True,
                                    hardware_config=FAST_BUS, loop_config=TWIN_LOOP)
    assert not poses["refused"].any()
    assert poses["settled"].all()
    err = np.abs(poses["inclination_error_deg"]).max()
    ori = np.abs(poses["orientation_error_deg"]).max()
    print(f"outer loop: max |inclination error| {err:.3f} deg, max |orientation error| {ori:.3f} deg")
    assert err < 0.5
    assert ori < 2.0


def test_bench_evaluate_smoke():
    import argparse

    from neckid.bench import evaluate as bench

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    args = p.parse_args(["--poses", "1", "--payload", "0", "--trajectory", "quick"])
    args.json = True
    f = bench.run(args)
    assert f["poses_run_per_payload"] == 1 and f["poses_per_payload"] == 6
    assert f["wall_s"] > 0 and f["neck_time_s"] > 0 and f["direct_twin_wall_s"] > 0
    assert f["whole_run_wall_s_estimate"] == pytest.approx(6 * f["wall_s"])


@pytest.mark.parametrize("argv, message", [
    (["--payload", "0,x"], "--payload='0,x': wrong type"),
    (["--payload", "0,-1"], "out of range"),
    (["--payload", "5"], "payload limit 3"),
    (["--bus", "socketcan:can0"], "virtual bus only"),
    (["--ik", "no-such-folder"], "model folder"),
])
def test_cli_refuses_bad_arguments_with_one_line(argv, message, tmp_path, capsys):
    from neckid.cli.main import main

    rc = main(["evaluate", "--neck", "thesis-soft", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and message in err and "\n" not in err
    assert not (tmp_path / "o").exists()  # nothing written before the arguments are good


def test_cli_writes_into_out_and_refuses_a_foreign_folder(tmp_path, capsys):
    import json

    from neckid.cli.main import main

    (tmp_path / "loop.yaml").write_text("kp: 1.0\nki: 2.0\n")
    out = tmp_path / "eval"
    rc = main(["evaluate", "--neck", "thesis-soft", "--trajectory", str(_one_pose_yaml(tmp_path)),
               "--payload", "0", "--outer-loop", "--loop-config", str(tmp_path / "loop.yaml"),
               "--out", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["summary"][0]["inclination_max_abs_error_deg"] < 0.5
    assert {p.name for p in out.iterdir()} >= {MARKER_NAME, "poses.csv", "trace.csv", "summary.json", "workspace.png",
                                               "time.png", "error-per-level.png"}
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["evaluate", "--neck", "thesis-soft", "--out", str(foreign)]) == 2
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"]


def _one_pose_yaml(tmp_path):
    p = tmp_path / "one.yaml"
    p.write_text("description: one pose\nkind: poses\nposes_deg:\n  - [15, 45]\ndwell_s: 1.0\n"
                 "sample_rate_hz: 50\npayload_kg: 0.0\n")
    return p


class StiffModelIK:
    """The analytical IK of a neck model that bends 0.7 times as far as asked: every pose is
    commanded at 0.7 of its inclination (a model far stiffer than the neck)."""

    def __init__(self, ik):
        self._ik = ik

    def __getattr__(self, name):
        return getattr(self._ik, name)

    def motor_angles(self, inclination_deg, orientation_deg, payload_kg=None):
        return self._ik.motor_angles(0.7 * np.asarray(inclination_deg, float), orientation_deg, payload_kg)


def test_outer_loop_corrects_an_ik_that_misses_by_more_than_8_deg(models):
    # 22 deg is reached at about 14 deg open loop: the pose that reaches it lies about 12 deg
    # (in the tilt vector) beyond the target, inside the 40 deg workspace. The loop's
    # correction is bounded by the workspace, not by a fixed angle, so it gets there.
    g, iks = models
    stiff = {"stiff": StiffModelIK(iks["analytical"])}
    traj = _traj([[22.0, 100.0]])
    open_poses, _ = evaluate_closed_loop(g, stiff, traj, payloads_kg=(0.0,), hardware_config=FAST_BUS)
    assert open_poses["inclination_error_deg"].iloc[0] < -6.0
    cfg = dataclasses.replace(TWIN_LOOP, timeout_s=20.0)
    poses, _ = evaluate_closed_loop(g, stiff, traj, payloads_kg=(0.0,), outer_loop=True, hardware_config=FAST_BUS,
                                    loop_config=cfg)
    assert poses["settled"].all() and (poses["refused_corrections"] == 0).all()
    assert abs(poses["inclination_error_deg"].iloc[0]) < 0.5
    assert abs(poses["orientation_error_deg"].iloc[0]) < 2.0


def test_an_input_error_during_a_run_is_a_fault_not_a_refused_target(monkeypatch):
    # A refused target moves nothing (OuterLoop.move_to checks it first); an InputError once
    # the neck has moved (here a stand-in for the twin refusing a motor past its limit) is a
    # fault of the run and must not be reported as a refused pose.
    from neckid.control import outer_loop
    from neckid.errors import InputError

    def move_then_fail(self, plant, *args, **kwargs):
        plant.advance(0.1)
        raise InputError("motor angle 1 = 8.05 rad: beyond the neck's position limit of +-8.0 rad")

    g = get_neck("thesis-soft")
    monkeypatch.setattr(outer_loop.OuterLoop, "move_to", move_then_fail)
    with pytest.raises(InputError, match="position limit"):
        evaluate_closed_loop(g, {"cc": analytical_ik(g)}, _traj([[10.0, 0.0]]), payloads_kg=(0.0,),
                             hardware_config=FAST_BUS)
    # a target the IK refuses is still a refused row
    monkeypatch.undo()
    poses, _ = evaluate_closed_loop(g, {"cc": analytical_ik(g)}, _traj([[10.0, 0.0], [45.0, 0.0]]),
                                    payloads_kg=(0.0,), hardware_config=FAST_BUS)
    assert poses["refused"].tolist() == [False, True]
