"""Log write/read throughput (messages/s), bytes per message, and log -> dataset time.

Workload: a synthetic run of ``--minutes`` at ``--rate-hz`` on the four topics
(default 10 min at 50 Hz: 120,000 messages), poses changing every 2 s.
Baselines, run in the same process on the same messages: the ``mcap-ros2-support``
writer (its dynamic CDR encoder from the message definitions) and its reader
(``mcap``'s reader with its ``DecoderFactory``: dynamic decoding into
message objects). neckid writes
with its fixed-type validated encoders, and reads with its CRC-checking,
damage-tolerant scanner and fixed-type decoders straight into arrays.

Target: the default log read and turned into the dataset in <= 3 s on one core.
"""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

__all__ = ["DESCRIPTION", "add_arguments", "run"]

DESCRIPTION = """Log I/O: write and read messages/s, bytes/message, log -> dataset seconds, vs mcap-ros2-support.

Target: a 10-minute log of 4 topics at 50 Hz (120k messages) read and turned into
the dataset in <= 3 s on one core.

examples:
  neckid bench io
  neckid bench io --minutes 1 --rate-hz 50 --json
"""

META = dict(neck="bench", geometry={}, payload_kg=0.0, ik_model="none", ik_model_id="none",
            trajectory={"name": "bench"}, seed=0)


def add_arguments(parser) -> None:
    from neckid.argtypes import finite_float

    parser.add_argument("--minutes", type=finite_float("--minutes", 0.0, 24 * 60.0, lo_open=True),
                        default=10.0, help="length of the log (10)")
    parser.add_argument("--rate-hz", type=finite_float("--rate-hz", 0.0, 10_000.0, lo_open=True),
                        default=50.0, help="rate of every topic (50)")
    parser.add_argument("--skip-baseline", action="store_true", help="neckid only")


def _workload(n: int, rate: float):
    rng = np.random.default_rng(0)
    t = np.arange(n) / rate
    pose = (t // 2.0).astype(int)
    inc = 5.0 + 5.0 * (pose % 7)
    ori = 10.0 * (pose % 36)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    theta = rng.normal(scale=0.5, size=(n, 3))
    return t, pose, inc, ori, q, theta


def _write_neckid(path: Path, w) -> None:
    from neckid.logs import Recorder

    t, pose, inc, ori, q, theta = w
    with Recorder(path, META, start_ns=10**18) as rec:
        for i in range(t.size):
            ti = float(t[i])
            rec.write_joint_command(ti, theta[i])
            rec.write_commanded_pose(ti, float(inc[i]), float(ori[i]), 0.0, int(pose[i]))
            rec.write_imu(ti + 0.005, q[i])
            rec.write_joint_state(ti + 0.005, theta[i], theta[i] * 0, theta[i] * 0)


def _write_baseline(path: Path, w) -> None:
    from mcap_ros2.writer import Writer

    from neckid.logs import messages as m

    t, pose, inc, ori, q, theta = w
    with open(path, "wb") as f:
        wr = Writer(f)
        s = {name: wr.register_msgdef(name, text) for name, text in m.MSGDEFS.items()}
        for i in range(t.size):
            ns = 10**18 + int(t[i] * 1e9)
            hdr = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": ""}
            pos = [float(v) for v in theta[i]]
            wr.write_message(m.TOPIC_JOINT_COMMANDS, s[m.JOINT_STATE_TYPE],
                             {"header": hdr, "name": list(m.JOINT_NAMES), "position": pos,
                              "velocity": [], "effort": []}, log_time=ns, publish_time=ns)
            wr.write_message(m.TOPIC_COMMANDED_POSE, s[m.COMMANDED_POSE_TYPE],
                             {"header": hdr, "inclination_deg": float(inc[i]),
                              "orientation_deg": float(ori[i]), "payload_kg": 0.0,
                              "pose_index": int(pose[i])}, log_time=ns, publish_time=ns)
            qq = q[i]
            wr.write_message(m.TOPIC_IMU, s[m.IMU_TYPE],
                             {"header": hdr, "orientation": {"x": qq[0], "y": qq[1], "z": qq[2], "w": qq[3]},
                              "orientation_covariance": [0.0] * 9,
                              "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
                              "angular_velocity_covariance": [-1.0] + [0.0] * 8,
                              "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 0.0},
                              "linear_acceleration_covariance": [-1.0] + [0.0] * 8},
                             log_time=ns + 5_000_000, publish_time=ns + 5_000_000)
            wr.write_message(m.TOPIC_JOINT_STATES, s[m.JOINT_STATE_TYPE],
                             {"header": hdr, "name": list(m.JOINT_NAMES), "position": pos,
                              "velocity": [0.0] * 3, "effort": [0.0] * 3},
                             log_time=ns + 5_000_000, publish_time=ns + 5_000_000)
        wr.finish()


def _read_baseline(path: Path) -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return sum(1 for _ in reader.iter_decoded_messages())


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def run(args) -> dict:
    from neckid.datasets.builder import build_dataset
    from neckid.logs import read_log

    n = int(round(args.minutes * 60 * args.rate_hz))
    if n < 2:
        from neckid.errors import InputError

        raise InputError(f"--minutes {args.minutes} at --rate-hz {args.rate_hz}: fewer than 2 samples")
    w = _workload(n, args.rate_hz)
    n_msg = 4 * n
    fig: dict = {"messages": n_msg, "minutes": args.minutes, "rate_hz": args.rate_hz,
                 "cpu_count": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "neckid.mcap"
        fig["neckid_write_s"], _ = _timed(lambda: _write_neckid(p, w))
        fig["neckid_bytes_per_message"] = p.stat().st_size / n_msg
        fig["neckid_read_s"], log = _timed(lambda: read_log(p))
        assert len(log.frame) == n
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fig["neckid_read_and_build_s"], (ds, _) = _timed(lambda: build_dataset([p], settle_s=1.0))
        fig["dataset_samples"] = ds.counts()["samples"]
        if not args.skip_baseline:
            b = Path(tmp) / "baseline.mcap"
            fig["baseline_write_s"], _ = _timed(lambda: _write_baseline(b, w))
            fig["baseline_bytes_per_message"] = b.stat().st_size / n_msg
            fig["baseline_read_s"], count = _timed(lambda: _read_baseline(b))
            assert count == n_msg
            # Cross-check: the baseline reads neckid's file too.
            fig["baseline_reads_neckid_file"] = _read_baseline(p) == n_msg
    fig["neckid_write_msgs_per_s"] = n_msg / fig["neckid_write_s"]
    fig["neckid_read_msgs_per_s"] = n_msg / fig["neckid_read_s"]
    fig["target_read_and_build_s"] = 3.0 * n_msg / 120_000
    fig["meets_target"] = fig["neckid_read_and_build_s"] <= fig["target_read_and_build_s"]
    print(f"log I/O, {n_msg} messages ({args.minutes:g} min x 4 topics x {args.rate_hz:g} Hz), "
          f"{os.cpu_count()} CPUs (shared machines: noisy)")
    print(f"  neckid write   {fig['neckid_write_msgs_per_s']:>10.0f} msg/s   "
          f"{fig['neckid_bytes_per_message']:.1f} bytes/msg")
    print(f"  neckid read    {fig['neckid_read_msgs_per_s']:>10.0f} msg/s")
    print(f"  read + build   {fig['neckid_read_and_build_s']:.2f} s "
          f"(target <= {fig['target_read_and_build_s']:.2f} s: {'met' if fig['meets_target'] else 'MISSED'})")
    if not args.skip_baseline:
        fig["write_speedup_vs_baseline"] = fig["baseline_write_s"] / fig["neckid_write_s"]
        fig["read_speedup_vs_baseline"] = fig["baseline_read_s"] / fig["neckid_read_s"]
        print(f"  baseline (mcap-ros2-support) write {n_msg / fig['baseline_write_s']:.0f} msg/s, "
              f"read {n_msg / fig['baseline_read_s']:.0f} msg/s, "
              f"{fig['baseline_bytes_per_message']:.1f} bytes/msg")
        print(f"  neckid vs baseline: write x{fig['write_speedup_vs_baseline']:.2f}, "
              f"read x{fig['read_speedup_vs_baseline']:.2f}")
    return fig
