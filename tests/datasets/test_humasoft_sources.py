"""Every kind of HumaSoft recording: units found from the data, counts, merge provenance."""

import json
from pathlib import Path

import numpy as np
import pytest

from neckid.cli.main import main
from neckid.datasets.humasoft import import_humasoft
from neckid.datasets.humasoft_sources import (
    CLOSED_LOOP_DEG_PER_UNIT,
    closed_loop_scale,
    fit_group_fk,
    source_kind,
    target_gain,
)
from neckid.datasets.merge import merge_datasets
from neckid.datasets.schema import Dataset, sha256_file
from neckid.errors import InputError
from neckid.necks import get_neck

DATA = Path(__file__).resolve().parents[2] / "data" / "humasoft"
OPEN = sorted((DATA / "spring-open-loop").glob("*.csv"))
CLOSED = sorted((DATA / "spring-closed-loop").glob("*.csv"))
STEP = sorted((DATA / "three-necks-step").glob("test_*.csv"))


def _header(p):
    return p.read_text().splitlines()[0].split(",")


def test_kinds_from_headers():
    assert {source_kind(_header(p)) for p in OPEN} == {"open-loop"}
    assert {source_kind(_header(p)) for p in CLOSED} == {"closed-loop"}
    assert {source_kind(_header(p)) for p in STEP} == {"step"}
    assert source_kind(_header(DATA / "mocap-vs-imu" / "00-mocap-imu.csv")) == "other"


@pytest.mark.parametrize("path", OPEN + STEP, ids=lambda p: p.name)
def test_open_and_step_encoders_are_in_the_targets_degrees(path):
    # The encoders track the group's IK targets (deg): a gain of 1, not 57.3 or 1/57.3.
    assert 0.95 < target_gain(path) < 1.05


def test_closed_loop_unit_found_against_the_groups_own_kinematics():
    fk = fit_group_fk(OPEN)
    for p in CLOSED:
        r = closed_loop_scale(p, fk)
        # The group's FK column of the same rows is reproduced to hundredths of a degree
        # at the fitted factor, and neither degrees nor radians come close.
        assert r["rms_deg"] < 0.05, (p.name, r)
        assert abs(r["scale"] / CLOSED_LOOP_DEG_PER_UNIT - 1) < 0.005, (p.name, r)
        assert r["rms_if_deg"] > 10 and r["rms_if_rad"] > 3, (p.name, r)


def test_converted_closed_loop_angles_match_open_loop_magnitudes():
    # At 15 deg inclination the differential motor angles of the two kinds must be
    # the same size once each is in its true unit (the open-loop 15 deg poses).
    g = get_neck("spring")
    cl = import_humasoft(CLOSED, geometry=g).frame
    op = import_humasoft(OPEN, geometry=g).frame
    op = op[op["cmd_inclination_deg"] == 15]

    def amp(f):
        th = np.rad2deg(f[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy())
        return float(np.sqrt(np.mean((th - th.mean(axis=1, keepdims=True)) ** 2)))

    assert 0.7 < amp(cl) / amp(op) < 1.4


def test_counts_kept_and_dropped_per_file():
    ds = import_humasoft(OPEN + CLOSED + [p for p in STEP if "spring" in p.name],
                         geometry=get_neck("spring"))
    by = {n["name"]: n for n in ds.manifest["sources"]}
    for n in by.values():
        assert n["kept"] + n["dropped_settling"] + n["dropped_out_of_range"] == n["rows"]
        assert n["dropped_out_of_range"] == 0
        assert n["sha256"] == sha256_file(n["path"])
    # 1 s poses, last 0.5 s kept; 3 runs of 5 s at 50 Hz, last 3 s; 3 s step, last 1 s.
    assert by["spring_test_0gr.csv"]["kept"] == 3500 and by["spring_test_0gr.csv"]["kind"] == "open-loop"
    assert all(by[p.name]["kept"] == 453 and by[p.name]["poses"] == 3 for p in CLOSED)
    assert by["test_spring_400gr.csv"]["kept"] == 101
    assert sorted(ds.frame["payload_kg"].unique()) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert ds.neck == "spring" and len(ds.frame) == sum(n["kept"] for n in by.values())


def _import(tmp_path, name, files, neck="spring"):
    args = ["dataset", "import-humasoft", *map(str, files), "--out", str(tmp_path / name)]
    assert main(args + (["--neck", neck] if neck else [])) == 0
    return tmp_path / name


def test_merge_keeps_provenance_and_hashes(tmp_path, capsys):
    a = _import(tmp_path, "open", OPEN)
    b = _import(tmp_path, "closed", CLOSED)
    assert main(["dataset", "merge", str(a), str(b), "--out", str(tmp_path / "m")]) == 0
    m = Dataset.load(tmp_path / "m")
    pa, pb = Dataset.load(a), Dataset.load(b)
    assert len(m.frame) == len(pa.frame) + len(pb.frame) and m.neck == "spring"
    parts = m.manifest["parts"]
    for part, src in zip(parts, (a, b)):
        man = json.loads((src / "manifest.json").read_text())
        assert part["samples_sha256"] == man["samples_sha256"] == sha256_file(src / "samples.parquet")
        assert part["manifest_sha256"] == Dataset.load(src).manifest_hash
    names = [s["name"] for s in m.manifest["sources"]]
    assert names == [p.name for p in OPEN] + [p.name for p in CLOSED]
    # Pose ids stay unique: no pose of one part shares an id with the other's.
    ids_a = set(m.frame["pose_id"][: len(pa.frame)])
    ids_b = set(m.frame["pose_id"][len(pa.frame):])
    assert not ids_a & ids_b
    assert m.counts()["poses"] == pa.counts()["poses"] + pb.counts()["poses"]
    # Each part keeps its own split.
    assert (m.frame["split"].to_numpy() == np.r_[pa.frame["split"], pb.frame["split"]]).all()


def test_merge_refuses_no_neck_and_two_necks(tmp_path):
    a = _import(tmp_path, "a", OPEN[:1])
    none = _import(tmp_path, "none", OPEN[1:], neck=None)
    with pytest.raises(InputError, match="names no neck; re-import it with --neck"):
        merge_datasets([a, none])
    teo = _import(tmp_path, "teo", STEP[:1], neck="teo")
    with pytest.raises(InputError, match="different necks"):
        merge_datasets([a, teo])
    with pytest.raises(InputError, match="at least 2"):
        merge_datasets([a])
