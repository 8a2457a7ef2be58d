"""Run a trajectory on a plant through an IK model, and record it.

A *plant* is anything with the small interface of :class:`neckid.plant.Plant`:
the virtual neck's simulator (:mod:`neckid.twin`), the neck on a CAN bus, and
test doubles. For each pose of the trajectory the IK model gives the motor targets;
the plant is commanded, then sampled at the trajectory's sample rate for the
pose's dwell. Every sample writes the four topics: the command in force
(``/neck/joint_commands``, ``/neck/commanded_pose``) stamped at the sample
time, then the IMU and encoders after the plant has advanced one period. So a
pose of dwell D at rate f gives exactly round(D f) samples, the first 1/f after
the command.

A run stopped early (Ctrl-C, a plant fault, any exception) still closes its
log: the end record says ``complete: false``, the poses fully recorded and the
reason (:mod:`neckid.logs.recorder`); the exception then goes on to the caller.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

import neckid
from neckid.errors import InputError
from neckid.logs.recorder import Recorder
from neckid.plant import Plant, SampledPlant, can_set_payload
from neckid.trajectories import Trajectory, load_trajectory

__all__ = ["run_metadata", "record_run"]


def run_metadata(geometry, ik, trajectory: Trajectory, *, payload_kg: float | None, seed: int,
                 plant: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The run's metadata record (see :data:`neckid.logs.recorder.REQUIRED_METADATA`)."""
    import dataclasses

    try:
        geometry_dict = dataclasses.asdict(geometry)
    except TypeError:
        geometry_dict = {"name": getattr(geometry, "name", str(geometry))}
    describe = ik.describe().to_dict() if hasattr(ik, "describe") else {}
    return {
        "neck": getattr(geometry, "name", None),
        "geometry": geometry_dict,
        "payload_kg": payload_kg if payload_kg is not None else sorted(set(trajectory.payload_kg.tolist())),
        "ik_model": describe.get("model_kind", type(ik).__name__),
        "ik_model_id": ik.model_id,
        "ik": describe,
        "trajectory": trajectory.to_dict(),
        "software_version": f"neckid {neckid.__version__}",
        "seed": seed,
        "plant": plant,
        **(extra or {}),
    }


def record_run(plant: Plant, ik, trajectory: Trajectory | str, path: str | os.PathLike, *,
               metadata: dict[str, Any], start_ns: int | None = None,
               progress: bool = False) -> dict[str, Any]:
    """Drive ``plant`` through ``trajectory`` with ``ik`` and record to ``path``.

    All motor targets are computed (and validated by the IK interface) before
    the plant moves, so a pose outside the workspace stops the run before it
    starts. Returns the message counts per topic and the run's neck time.

    Interrupted (KeyboardInterrupt, a plant error, ...), the log is closed with
    ``complete: false``, the number of poses whose whole dwell was recorded and
    the reason, and the exception is raised again.
    """
    traj = load_trajectory(trajectory)
    targets = np.asarray(ik.motor_angles(traj.inclination_deg, traj.orientation_deg,
                                         traj.payload_kg), dtype=float).reshape(-1, 3)
    period = 1.0 / traj.sample_rate_hz
    counts = traj.samples_per_pose
    if (counts < 1).any():
        raise InputError(f"trajectory {traj.name!r}: a dwell shorter than one sample period")
    iterator = range(traj.n_poses)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc=f"recording {traj.name}", unit="pose")
    payload = None
    t_start = float(plant.time_s)
    with Recorder(path, metadata, start_ns=start_ns) as rec:
        rec.poses_recorded = 0
        for k in iterator:
            if payload != traj.payload_kg[k]:
                payload = float(traj.payload_kg[k])
                if can_set_payload(plant):
                    plant.set_payload(payload)
                elif k > 0:
                    # A real neck's payload is whatever is mounted; a schedule that
                    # changes it cannot be followed by software.
                    raise InputError(
                        f"trajectory {traj.name!r}: pose {k} changes the payload to {payload} kg,"
                        " but this plant cannot set its payload (only a simulator can)")
            plant.command(targets[k])
            inc_deg, ori_deg = traj.poses[k]
            if isinstance(plant, SampledPlant):
                # One call per pose: the plant batches its work over the dwell.
                t0 = float(plant.time_s) - t_start
                readings = plant.advance_sampled(int(counts[k]) * period, period)
                for j, (t_abs, pos, vel, eff, imu) in enumerate(readings):
                    t_cmd = t0 + j * period
                    rec.write_joint_command(t_cmd, targets[k])
                    rec.write_commanded_pose(t_cmd, inc_deg, ori_deg, payload, k)
                    t = float(t_abs) - t_start
                    rec.write_imu(t, imu.quaternion_xyzw, stamp_s=max(0.0, float(imu.t_s) - t_start))
                    rec.write_joint_state(t, pos, vel, eff)
                rec.poses_recorded = k + 1
                continue
            for _ in range(int(counts[k])):
                t = float(plant.time_s) - t_start
                rec.write_joint_command(t, targets[k])
                rec.write_commanded_pose(t, inc_deg, ori_deg, payload, k)
                plant.advance(period)
                t = float(plant.time_s) - t_start
                pos, vel, eff = plant.read_encoders()
                imu = plant.read_imu()
                rec.write_imu(t, imu.quaternion_xyzw,
                              stamp_s=max(0.0, float(imu.t_s) - t_start))
                rec.write_joint_state(t, pos, vel, eff)
            rec.poses_recorded = k + 1
        counts_out = dict(rec.counts)
    return {"path": str(path), "messages": counts_out, "neck_time_s": float(plant.time_s) - t_start,
            "poses": traj.n_poses, "poses_recorded": traj.n_poses, "complete": True,
            "samples": int(counts.sum())}
