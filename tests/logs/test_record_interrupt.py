"""An interrupted recording closes its log saying how much it holds.

Ctrl-C, a plant fault or any exception during ``record_run`` must leave a log
whose metadata is true: ``complete: false``, the poses whose whole dwell was
recorded, and the reason; ``dataset build`` then reports the short log. The
oracle for the counts is the trajectory itself (poses, samples per pose) and
the mcap library's reader of the metadata records.
"""

import json
import warnings

import numpy as np
import pytest
from mcap.reader import make_reader

from neckid.datasets.builder import build_dataset
from neckid.ik import analytical_ik
from neckid.logs import Recorder, read_logs, record_run, run_metadata
from neckid.trajectories import load_trajectory

START_NS = 1_700_000_000_000_000_000
META = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b",
            trajectory={"n_poses": 4}, seed=0)


class PlantFault(RuntimeError):
    """What a drive reports when it trips (a test double of a hardware fault)."""


def _stop_after(plant, n_advances, exc):
    """Make ``plant.advance`` raise ``exc`` on its (n_advances + 1)-th call."""
    calls = {"n": 0}
    advance = plant.advance

    def failing(dt):
        if calls["n"] >= n_advances:
            raise exc
        calls["n"] += 1
        advance(dt)

    plant.advance = failing
    plant.advance_sampled = None  # the per-sample path: stop at a known sample


def _metadata_records(path):
    with open(path, "rb") as f:
        return {r.name: {k: json.loads(v) for k, v in r.metadata.items()}
                for r in make_reader(f).iter_metadata()}


def _record(plant, path, traj):
    ik = analytical_ik(plant.geometry)
    meta = run_metadata(plant.geometry, ik, traj, payload_kg=None, seed=0, plant="ideal-test-double")
    return record_run(plant, ik, traj, path, metadata=meta, start_ns=START_NS)


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), PlantFault("drive 2: following error"),
                                 ValueError("bad sample")], ids=["ctrl-c", "plant-fault", "error"])
def test_interrupted_record_run_closes_a_true_log(ideal_neck, tmp_path, exc):
    traj = load_trajectory("quick")
    per_pose = int(traj.samples_per_pose[0])
    stop = 2 * per_pose + per_pose // 3  # inside the third pose
    _stop_after(ideal_neck, stop, exc)
    p = tmp_path / "cut.mcap"
    with pytest.raises(type(exc)):
        _record(ideal_neck, p, traj)
    recs = _metadata_records(p)  # the file has its summary: the mcap library reads it
    assert recs["neckid.run"]["complete"] is False and recs["neckid.run"]["status"] == "recording"
    end = recs["neckid.run.end"]
    assert end["complete"] is False
    assert end["poses_recorded"] == 2 and end["poses_planned"] == traj.n_poses
    assert end["samples_recorded"] == stop
    assert type(exc).__name__ in end["reason"]
    from neckid.logs import IncompleteLogWarning

    with pytest.warns(IncompleteLogWarning, match=rf"short log, 2 of {traj.n_poses} poses recorded"):
        log = read_logs(p)
    assert len(log.frame) == stop
    assert log.files[0]["recording"]["complete"] is False
    assert log.metadata[0]["poses_recorded"] == 2


def test_complete_run_says_complete(ideal_neck, tmp_path):
    traj = load_trajectory("quick")
    out = _record(ideal_neck, tmp_path / "ok.mcap", traj)
    end = _metadata_records(tmp_path / "ok.mcap")["neckid.run.end"]
    assert end["complete"] is True and end["reason"] is None
    assert end["poses_recorded"] == traj.n_poses == out["poses_recorded"]
    assert end["samples_recorded"] == traj.n_samples
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = read_logs(tmp_path / "ok.mcap")
    assert log.files[0]["recording"]["complete"] is True


def test_recorder_block_left_by_an_exception_is_closed(tmp_path):
    p = tmp_path / "r.mcap"
    with pytest.raises(KeyboardInterrupt):
        with Recorder(p, META, start_ns=0) as rec:
            for i in range(30):  # poses 0, 1, 2 started; 2 is cut
                t = i * 0.1
                rec.write_joint_command(t, [0.1, 0.2, 0.3])
                rec.write_commanded_pose(t, 10.0, 0.0, 0.0, i // 12)
                rec.write_imu(t + 0.05, [0, 0, 0, 1])
                rec.write_joint_state(t + 0.05, [0.1, 0.2, 0.3])
            raise KeyboardInterrupt
    end = _metadata_records(p)["neckid.run.end"]
    assert end["complete"] is False and end["poses_recorded"] == 2
    assert "Ctrl-C" in end["reason"] and end["messages"]["/neck/imu"] == 30


def test_never_closed_log_is_reported_short(tmp_path):
    p = tmp_path / "crash.mcap"
    rec = Recorder(p, META, start_ns=0)
    for i in range(200):
        t = i * 0.02
        rec.write_joint_command(t, [0.1, 0.2, 0.3])
        rec.write_commanded_pose(t, 10.0, 0.0, 0.0, i // 100)
        rec.write_imu(t + 0.01, [0, 0, 0, 1])
        rec.write_joint_state(t + 0.01, [0.1, 0.2, 0.3])
    rec.abandon()  # what a kill leaves: no end record, no summary
    from neckid.logs import IncompleteLogWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_logs(p)
    lines = [str(w.message) for w in caught if issubclass(w.category, IncompleteLogWarning)]
    assert lines and "never closed" in lines[0] and "of 4 poses found" in lines[0]
    assert log.files[0]["recording"]["closed"] is False


def test_dataset_build_reports_the_short_log(ideal_neck, tmp_path, capsys):
    from neckid.cli.main import main

    traj = load_trajectory("quick")
    per_pose = int(traj.samples_per_pose[0])
    _stop_after(ideal_neck, 3 * per_pose + 2, KeyboardInterrupt())
    p = tmp_path / "cut.mcap"
    with pytest.raises(KeyboardInterrupt):
        _record(ideal_neck, p, traj)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds, report = build_dataset([p], settle_s=0.5)
    short = report["short_logs"]
    assert len(short) == 1 and short[0]["poses_recorded"] == 3
    assert short[0]["poses_planned"] == traj.n_poses
    assert ds.manifest["short_logs"] == short
    # The three whole poses are intact; the cut fourth (2 samples) is dropped, counted.
    assert [d["pose_index"] for d in report["damaged_poses"]] == [3]
    assert report["poses"]["dropped_by_reason"] == {"end lost": 1}
    rc = main(["dataset", "build", str(p), "--out", str(tmp_path / "ds"), "--settle", "0.5"])
    err = capsys.readouterr().err
    assert rc == 0
    warn = [ln for ln in err.splitlines() if "short log" in ln]
    assert len(warn) == 1 and f"3 of {traj.n_poses} poses recorded" in warn[0]
    assert "KeyboardInterrupt" in warn[0]
    # The dataset holds exactly the settled samples of what was recorded.
    assert np.isin(ds.frame.cmd_inclination_deg.unique(), traj.inclination_deg).all()


def test_recorder_refuses_a_folder_and_a_missing_parent(tmp_path):
    from neckid.errors import InputError

    with pytest.raises(InputError, match="is a folder"):
        Recorder(tmp_path, META)
    with pytest.raises(InputError, match="does not exist"):
        Recorder(tmp_path / "no" / "r.mcap", META)
    assert list(tmp_path.iterdir()) == []


def test_bad_values_are_named_plainly(tmp_path):
    from neckid.errors import InputError

    with Recorder(tmp_path / "v.mcap", META, start_ns=0) as rec:
        with pytest.raises(InputError) as err:
            rec.write_joint_state(0.0, np.array([0.1, np.nan, 0.2]))
        assert "position[1]=nan" in str(err.value) and "np." not in str(err.value)
        with pytest.raises(InputError) as err:
            rec.write_commanded_pose(0.0, np.float64(-1.0), 0.0, 0.0, np.int64(0))
        assert "inclination_deg=-1" in str(err.value) and "np." not in str(err.value)
