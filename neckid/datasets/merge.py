"""One dataset from several: the same neck, the same schema, every source's provenance kept.

A merge is how recordings at different payloads become one payload-varying
dataset (the spring neck's open-loop, closed-loop and step files of
data/humasoft). It refuses datasets of different necks, a dataset with no neck
(re-import it with ``--neck``), and datasets of another schema version. Pose ids
are renumbered so that no two sources share one; each source keeps its
``split`` (so a merged dataset trains on exactly the poses its parts trained
on). The manifest lists every part: its folder, its manifest hash, its table's
SHA-256, its counts and its own sources (files and their hashes).
"""

from __future__ import annotations

import os
from typing import Sequence

import pandas as pd

import neckid
from neckid.datasets.schema import SCHEMA_VERSION, Dataset
from neckid.errors import InputError

__all__ = ["merge_datasets", "require_neck"]


def require_neck(ds: Dataset, where: str) -> str:
    """The dataset's neck, or an InputError with the hint to re-import with ``--neck``."""
    if not ds.neck:
        raise InputError(f"dataset {where}: its manifest names no neck; re-import it with --neck NAME "
                         "(e.g. neckid dataset import-humasoft FILES --neck spring --out DIR)")
    return str(ds.neck)


def merge_datasets(parts: Sequence[Dataset | str | os.PathLike]) -> Dataset:
    """Concatenate datasets of one neck and one schema (module docstring).

    Args:
        parts: datasets or dataset folders, at least two.

    Raises:
        InputError: fewer than two parts, a part without a neck, two necks, or
            another schema version.
    """
    if len(parts) < 2:
        raise InputError(f"dataset merge: {len(parts)} dataset given, need at least 2")
    loaded: list[tuple[str, Dataset]] = []
    for p in parts:
        if isinstance(p, Dataset):
            loaded.append((str(p.manifest.get("folder", "<in memory>")), p))
        else:
            loaded.append((str(p), Dataset.load(p)))
    necks = {where: require_neck(ds, where) for where, ds in loaded}
    if len(set(necks.values())) > 1:
        raise InputError("dataset merge: the datasets are of different necks ("
                         + ", ".join(f"{w}: {n}" for w, n in necks.items()) + "); merge one neck at a time")
    for where, ds in loaded:
        v = ds.manifest.get("schema_version", SCHEMA_VERSION)
        if v != SCHEMA_VERSION:
            raise InputError(f"dataset merge: {where} has schema_version {v!r}, this neckid writes "
                             f"{SCHEMA_VERSION}")
    frames, provenance, offset = [], [], 0
    for where, ds in loaded:
        f = ds.frame.copy()
        # Renumber so that pose ids stay unique across parts (a pose is a group).
        ids, uniq = pd.factorize(f["pose_id"])
        f["pose_id"] = ids + offset
        offset += len(uniq)
        frames.append(f)
        provenance.append({"dataset": where, "manifest_sha256": ds.manifest_hash,
                           "samples_sha256": ds.manifest.get("samples_sha256"),
                           "generator": ds.manifest.get("generator"), "counts": ds.counts(),
                           "sources": ds.manifest.get("sources", [])})
    neck = next(iter(necks.values()))
    limits = loaded[0][1].manifest.get("limits")
    manifest = {
        "kind": "merged",
        "generator": "neckid.datasets.merge.merge_datasets",
        "neckid_version": neckid.__version__,
        "neck": neck,
        "limits": limits,
        "parts": provenance,
        # The files behind every part, flattened: what a model trained on this saw.
        "sources": [s for part in provenance for s in part["sources"]],
        "split": {"kept_from_parts": True, "grouped_by": "each part's own grouping"},
    }
    return Dataset(pd.concat(frames, ignore_index=True), manifest)
