"""A seed ensemble: N models of one kind and one neck served as one IK, with their spread.

A trained network says nothing about where it can be trusted; thesis Section 5.5
notes that the MLP extrapolates without any guarantee outside its training data.
Networks trained on the same data from different seeds agree where the data pinned
them down and disagree where it did not, so the spread of their predictions is a
data-driven measure of the model's own uncertainty (a "deep ensemble"; here the
members differ only in their initial weights and batch order).

:class:`EnsembleIK` serves the members' **mean** as its motor angles and reports
the **spread** with :meth:`EnsembleIK.motor_angles_spread`: per motor, the sample
standard deviation over the members (``ddof=1``, rad), and its largest value over
the three motors, ``spread_max_rad``.

The rule (:meth:`EnsembleIK.check_domain`, which the CLI, the control loop and the
hardware layer call before commanding a pose): a pose is out of domain when it lies
outside the ensemble's training domain, **or** when ``spread_max_rad`` exceeds the
threshold stored in the folder. The threshold is data-driven and recorded at export
(:func:`spread_rule`): ``factor`` (default :data:`SPREAD_FACTOR`, 2) times the
``quantile`` (default :data:`SPREAD_QUANTILE`, 0.99) of ``spread_max_rad`` over the
training poses, so a pose whose members disagree twice as much as on all but the
worst 1 % of the poses they were trained on is refused under ``strict``.

The training domain of an ensemble is the **intersection** of its members'
(:func:`intersect_domains`): the mean is trustworthy only where every member was
trained; members trained on one dataset share one domain, so it is then that domain.

An ensemble folder (kind ``ensemble``, :mod:`neckid.ik.folder`) holds its members
as model folders ``members/<k>/`` (each checksummed as any model folder) and its own
``config.json`` listing each member's path, kind and folder checksum (a SHA-256) and
the spread rule; loading re-verifies every member and refuses one whose checksum is
not the recorded one. Everything here is numpy: an ensemble of ``mlp`` members loads
without torch or scikit-learn.
"""

from __future__ import annotations

import hashlib
import math
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import ConfigError, InputError
from neckid.ik.base import InverseKinematics, Poses, validate_poses
from neckid.ik.domain import TrainingDomain
from neckid.ik.folder import ModelFolderError, folder_geometry, geometry_id, read_model_folder
from neckid.necks.geometry import NeckGeometry, Workspace
from neckid.necks.limits import validate_motor_angles

__all__ = [
    "MEMBERS_DIR",
    "SPREAD_FACTOR",
    "SPREAD_QUANTILE",
    "EnsembleIK",
    "EnsemblePrediction",
    "SpreadRule",
    "intersect_domains",
    "member_spread",
    "spread_rule",
    "write_ensemble_folder",
]

#: The sub-folder of an ensemble folder that holds its members, ``members/<k>/``.
MEMBERS_DIR = "members"
#: Default quantile of the training poses' spread that the threshold scales.
SPREAD_QUANTILE = 0.99
#: Default factor on that quantile: the threshold is ``SPREAD_FACTOR`` x the quantile.
SPREAD_FACTOR = 2.0


class EnsemblePrediction(NamedTuple):
    """Motor angles with the members' spread.

    Attributes:
        motor_angles_rad: the members' mean, (n, 3) (or (3,) for one scalar pose), rad.
        spread_rad: per motor, the sample standard deviation over the members, same shape, rad.
        spread_max_rad: the largest of the three, (n,) (or a 0-d array), rad.
    """

    motor_angles_rad: np.ndarray
    spread_rad: np.ndarray
    spread_max_rad: np.ndarray


@dataclass(frozen=True)
class SpreadRule:
    """The data-driven spread threshold of an ensemble (module docstring).

    Attributes:
        threshold_rad: ``factor * reference_quantile_rad``: above it a pose is out of domain.
        quantile: the quantile of the reference poses' ``spread_max_rad``, in (0, 1].
        factor: the factor on it, > 0.
        reference_quantile_rad: that quantile, rad.
        reference_median_rad: the median spread over the reference poses, rad (for reports).
        n_reference: how many reference poses it was taken over.
        reference: what the reference poses were (``"training poses"``, ``"domain grid poses"``).
    """

    threshold_rad: float
    quantile: float
    factor: float
    reference_quantile_rad: float
    reference_median_rad: float
    n_reference: int
    reference: str = "training poses"

    def to_dict(self) -> dict[str, Any]:
        return {"threshold_rad": self.threshold_rad, "quantile": self.quantile,
                "factor": self.factor, "reference_quantile_rad": self.reference_quantile_rad,
                "reference_median_rad": self.reference_median_rad,
                "n_reference": self.n_reference, "reference": self.reference}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SpreadRule:
        return cls(float(d["threshold_rad"]), float(d["quantile"]), float(d["factor"]),
                   float(d["reference_quantile_rad"]), float(d["reference_median_rad"]),
                   int(d["n_reference"]), str(d["reference"]))

    def describe(self) -> str:
        return (f"{self.factor:g} x the {self.quantile:g} quantile of the spread over "
                f"{self.n_reference} {self.reference}")


def member_spread(stack: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, per-motor spread and largest spread of members' motor angles.

    Args:
        stack: (N, n, 3), rad, N >= 2 members.

    Returns:
        ``(mean (n, 3), spread (n, 3), spread_max (n,))``, rad; the spread is the sample
        standard deviation over the members (``ddof=1``).
    """
    stack = np.asarray(stack, dtype=float)
    if stack.ndim != 3 or stack.shape[0] < 2 or stack.shape[2] != 3:
        raise ValueError(f"member_spread: expected (N >= 2, n, 3) motor angles, got {stack.shape}")
    mean = stack.mean(axis=0)
    spread = stack.std(axis=0, ddof=1)
    return mean, spread, spread.max(axis=1) if spread.shape[0] else np.zeros(0)


def _pair_intersection(pairs: list[tuple[float, float] | None]) -> tuple[float, float] | None:
    given = [p for p in pairs if p is not None]
    if not given:
        return None
    return max(p[0] for p in given), min(p[1] for p in given)


def intersect_domains(domains: Sequence[TrainingDomain | None]) -> TrainingDomain | None:
    """The training domain every member shares (module docstring: why the intersection).

    A member without a domain (an analytical model: its domain is the workspace) does
    not narrow it. The dataset manifest hash is kept when all members share one.

    Raises:
        ConfigError: the members' inclination (or payload) ranges do not overlap.
    """
    doms = [d for d in domains if d is not None]
    if not doms:
        return None
    inc = _pair_intersection([d.inclination_deg for d in doms])
    pay = _pair_intersection([d.payload_kg for d in doms])
    for name, pair, unit in (("inclination_deg", inc, "deg"), ("payload_kg", pay, "kg")):
        if pair is not None and pair[0] > pair[1]:
            raise ConfigError(f"ensemble: the members' {name} ranges do not overlap "
                              f"(the intersection would be [{pair[0]}, {pair[1]}] {unit})")
    ori = _pair_intersection([d.orientation_deg for d in doms])
    if ori is not None and ori[0] > ori[1]:
        ori = None
    hashes = {d.dataset_manifest_hash for d in doms}
    return TrainingDomain(inc, pay, ori, hashes.pop() if len(hashes) == 1 else None)  # type: ignore[arg-type]


class EnsembleIK(InverseKinematics):
    """N models of one kind and one neck as one IK: their mean, with their spread.

    Build it with :func:`neckid.ik.load_model` on an ensemble folder, or from loaded
    members (then ``spread`` may be computed with :func:`spread_rule`).

    Args:
        members: two or more models of one ``model_kind``, one neck geometry and one
            ``payload_aware`` (typically :class:`~neckid.ik.learned.LearnedIK` of
            different seeds).
        spread: the threshold rule (None: only the training domain is checked).
        model_id: the folder checksum (default: a SHA-256 over the members' ids).
        path: the folder it was loaded from.
        seeds: the members' training seeds, if known (for :meth:`describe`).

    Raises:
        ConfigError: fewer than two members, members of different kinds, necks or
            payload inputs, or members whose domains do not overlap.
    """

    model_kind = "ensemble"

    def __init__(self, members: Sequence[InverseKinematics], spread: SpreadRule | None = None, *,
                 model_id: str | None = None, path: Path | None = None,
                 seeds: Sequence[int | None] | None = None) -> None:
        members = list(members)
        if len(members) < 2:
            raise ConfigError(f"ensemble: needs at least 2 members to have a spread, got {len(members)}")
        kinds = {m.model_kind for m in members}
        if len(kinds) != 1:
            raise ConfigError(f"ensemble: the members are of different kinds ({', '.join(sorted(kinds))}); "
                              "an ensemble is of one kind")
        if "ensemble" in kinds:
            raise ConfigError("ensemble: a member may not itself be an ensemble")
        g = members[0].geometry
        gid = geometry_id(g)["sha256"]
        for k, m in enumerate(members[1:], start=1):
            if m.geometry.name != g.name or geometry_id(m.geometry)["sha256"] != gid:
                raise ConfigError(f"ensemble: member {k} serves neck {m.geometry.name!r} with another "
                                  f"geometry than member 0 (neck {g.name!r})")
        aware = {bool(m.payload_aware) for m in members}
        if len(aware) != 1:
            raise ConfigError("ensemble: some members take the payload as an input and some do not")
        lo = max(m.workspace.inclination_min_deg for m in members)
        hi = min(m.workspace.inclination_max_deg for m in members)
        super().__init__(g, Workspace(inclination_min_deg=lo, inclination_max_deg=hi))
        self.members = tuple(members)
        self.payload_aware = aware.pop()
        self.training_domain = intersect_domains([m.training_domain for m in members])
        self.spread = spread
        self.path = path
        self.seeds = None if seeds is None else tuple(seeds)
        self._model_id = model_id or hashlib.sha256(
            "\n".join(m.model_id for m in members).encode()).hexdigest()
        self._inv_n = 1.0 / len(members)

    # -- loading -------------------------------------------------------------------------------
    @classmethod
    def from_folder(cls, mf, geometry: NeckGeometry | None = None, **kwargs: Any) -> EnsembleIK:
        """From a verified ``ensemble`` folder: every member is read and verified as a
        model folder for the ensemble's neck, and its checksum must be the recorded one.

        ``kwargs`` go to the members' loaders (``batch_dtype`` for ``mlp`` members).
        """
        # The kind table lives one module up (it names this class); imported here, not at
        # the top, so the two modules do not import each other while loading.
        from neckid.ik.registry import MODEL_KINDS

        rec = mf.record
        g = folder_geometry(mf, geometry)
        root = Path(mf.path).resolve()
        members = []
        for k, m in enumerate(rec.members):
            where = Path(mf.path) / m.path
            if root not in where.resolve().parents:
                raise ModelFolderError(f"model folder {mf.path}: member {k} at {m.path!r} lies outside "
                                       "the ensemble folder")
            try:
                member = read_model_folder(where, g)
            except ModelFolderError as exc:
                raise ModelFolderError(f"model folder {mf.path}: member {k} refused: {exc}") from None
            if member.checksum != m.sha256:
                raise ModelFolderError(
                    f"model folder {mf.path}: member {k} ({m.path}) has checksum {member.checksum[:12]}..., "
                    f"the ensemble recorded {m.sha256[:12]}...: the member was replaced since export; "
                    "refusing to load it")
            if member.model_kind != m.model_kind or member.model_kind == "ensemble":
                raise ModelFolderError(f"model folder {mf.path}: member {k} is of kind "
                                       f"{member.model_kind!r}, the ensemble recorded {m.model_kind!r}")
            members.append(MODEL_KINDS[member.model_kind].from_folder(member, g, **kwargs))
        try:
            return cls(members, SpreadRule.from_dict(rec.spread.model_dump()), model_id=rec.checksum,
                       path=mf.path, seeds=[m.seed for m in rec.members])
        except ConfigError as exc:
            raise ModelFolderError(f"model folder {mf.path}: {exc}") from None

    # -- the mean --------------------------------------------------------------------------------
    def _motor_angles(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray) -> np.ndarray:
        return self._stack(inclination_rad, orientation_rad, payload_kg).mean(axis=0)

    def _motor_angles_one(self, inclination_rad: float, orientation_rad: float,
                          payload_kg: float) -> tuple[float, float, float]:
        s1 = s2 = s3 = 0.0
        for m in self.members:
            t1, t2, t3 = m._motor_angles_one(inclination_rad, orientation_rad, payload_kg)
            s1, s2, s3 = s1 + t1, s2 + t2, s3 + t3
        k = self._inv_n
        return s1 * k, s2 * k, s3 * k

    def _stack(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
               payload_kg: np.ndarray) -> np.ndarray:
        """The members' motor angles for validated poses, (N, n, 3), rad."""
        # Members are called below their validation: the ensemble validated the poses
        # against a workspace inside every member's, and validates the mean it returns.
        return np.stack([np.asarray(m._motor_angles(inclination_rad, orientation_rad, payload_kg),
                                    dtype=float) for m in self.members])

    # -- the spread ------------------------------------------------------------------------------
    def motor_angles_spread(self, inclination_deg: ArrayLike, orientation_deg: ArrayLike,
                            payload_kg: ArrayLike | None = None) -> EnsemblePrediction:
        """The members' mean motor angles and their spread (validated as :meth:`motor_angles`).

        Returns:
            :class:`EnsemblePrediction`; shapes (3,), (3,), () for scalar inputs, else
            (n, 3), (n, 3), (n,); rad.

        Raises:
            InputError: as :meth:`motor_angles` (bad pose, payload, or a mean beyond
                the neck's motor position limit).
        """
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        mean, spread, smax = member_spread(self._stack(*poses))
        validate_motor_angles(mean, self.geometry.limits)
        if np.ndim(inclination_deg) == 0 and np.ndim(orientation_deg) == 0 and np.ndim(payload_kg) == 0:
            return EnsemblePrediction(mean[0], spread[0], smax[0])
        return EnsemblePrediction(mean, spread, smax)

    def _outside_domain(self, poses: Poses, payload_given: bool) -> str | None:
        """Outside the training domain, or a spread above the stored threshold (or both)."""
        msgs = [super()._outside_domain(poses, payload_given)]
        rule = self.spread
        if rule is not None and poses.inclination_rad.size:
            smax = member_spread(self._stack(*poses))[2]
            bad = ~(smax <= rule.threshold_rad)  # NaN is refused too
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                msgs.append(f"spread_max_rad={float(smax[i]):.6g} (index {i}): the members disagree "
                            f"more than the limit {rule.threshold_rad:.6g} rad ({rule.describe()})")
        text = "; ".join(m for m in msgs if m)
        return text or None

    # -- self-description ----------------------------------------------------------------------
    @property
    def model_id(self) -> str:
        """The ensemble folder's checksum (in memory: a SHA-256 over the members' ids)."""
        return self._model_id

    @property
    def n_members(self) -> int:
        return len(self.members)

    def _describe_extra(self) -> dict[str, Any]:
        return {
            "folder": str(self.path) if self.path is not None else None,
            "n_members": self.n_members,
            "member_kind": self.members[0].model_kind,
            "members": [m.model_id for m in self.members],
            "seeds": None if self.seeds is None else list(self.seeds),
            "spread": None if self.spread is None else self.spread.to_dict(),
        }

    def __repr__(self) -> str:
        return (f"EnsembleIK(neck={self.geometry.name!r}, members={self.n_members} x "
                f"{self.members[0].model_kind}, id={self._model_id[:12]})")


def _domain_grid(ik: InverseKinematics, n_inc: int = 9, n_ori: int = 24,
                 n_pay: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A grid of poses over an IK's training domain (its workspace when it has none), deg."""
    dom = ik.training_domain
    ws = ik.workspace
    lo, hi = (ws.inclination_min_deg, ws.inclination_max_deg) if dom is None else dom.inclination_deg
    # Measured training poses may pass the workspace's edge by their noise: stay inside it.
    lo, hi = max(lo, ws.inclination_min_deg), min(hi, ws.inclination_max_deg)
    pays = [None]
    if ik.payload_aware and dom is not None and dom.payload_kg is not None:
        pays = list(np.linspace(dom.payload_kg[0], dom.payload_kg[1], n_pay))
    inc, ori, pay = [], [], []
    for p in pays:
        I, O = np.meshgrid(np.linspace(lo, hi, n_inc), np.linspace(0.0, 360.0, n_ori, endpoint=False),
                           indexing="ij")
        inc.append(I.ravel())
        ori.append(O.ravel())
        pay.append(np.full(I.size, 0.0 if p is None else p))
    return np.concatenate(inc), np.concatenate(ori), (np.concatenate(pay) if pays != [None] else None)


def spread_rule(ensemble: EnsembleIK, inclination_deg: ArrayLike | None = None,
                orientation_deg: ArrayLike | None = None, payload_kg: ArrayLike | None = None, *,
                quantile: float = SPREAD_QUANTILE, factor: float = SPREAD_FACTOR,
                reference: str = "training poses") -> SpreadRule:
    """The spread threshold of an ensemble from reference poses (module docstring).

    Args:
        ensemble: the members as an :class:`EnsembleIK` (its own rule is ignored).
        inclination_deg, orientation_deg, payload_kg: the reference poses, deg and kg
            (the members' training poses); None: a grid over the training domain.
        quantile: in (0, 1].
        factor: > 0.
        reference: what the reference poses are (recorded in the folder).

    Raises:
        InputError: an invalid quantile or factor, no reference pose, or a pose the
            ensemble refuses.
    """
    if not (isinstance(quantile, (int, float)) and 0.0 < quantile <= 1.0):
        raise InputError(f"spread quantile={quantile!r}: must be in (0, 1]")
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0.0):
        raise InputError(f"spread factor={factor!r}: must be a finite number > 0")
    if inclination_deg is None:
        inclination_deg, orientation_deg, payload_kg = _domain_grid(ensemble)
        reference = "domain grid poses"
    pay = payload_kg if ensemble.payload_aware else None
    smax = np.atleast_1d(ensemble.motor_angles_spread(inclination_deg, orientation_deg, pay).spread_max_rad)
    if smax.size == 0:
        raise InputError("spread rule: no reference poses")
    q = float(np.quantile(smax, quantile))
    # A threshold of exactly 0 (identical members) would refuse every pose: keep it
    # at the float resolution of the motor angles instead.
    thr = max(factor * q, 1e-12)
    return SpreadRule(thr, float(quantile), float(factor), q, float(np.median(smax)),
                      int(smax.size), reference)


def write_ensemble_folder(folder: str | Path, member_folders: Sequence[str | Path], *,
                          reference_poses: tuple[ArrayLike, ArrayLike, ArrayLike | None] | None = None,
                          quantile: float = SPREAD_QUANTILE, factor: float = SPREAD_FACTOR,
                          seeds: Sequence[int | None] | None = None,
                          metrics: Mapping[str, Any] | None = None, geometry=None) -> Path:
    """Write an ensemble folder from member model folders (format: module docstring).

    Each member folder is verified and copied to ``folder/members/<k>/`` (one already
    there is used as it is); the spread threshold is computed from ``reference_poses``
    (``(inclination_deg, orientation_deg, payload_kg)``, the training poses; None: a
    grid over the training domain) with :func:`spread_rule`; then ``config.json`` is
    written with the members' checksums. The caller picks a safe ``folder``
    (:mod:`neckid.outputs`); a ``members/<k>`` already there (other than the source
    itself) is refused, never replaced.

    Raises:
        ModelFolderError: a member folder is refused.
        ConfigError: the members do not form an ensemble (see :class:`EnsembleIK`).
        InputError: a bad quantile, factor or reference pose.
    """
    from neckid.ik.folder import write_model_folder
    from neckid.ik.registry import load_model

    folder = Path(folder)
    if seeds is not None and len(seeds) != len(member_folders):
        raise ConfigError(f"ensemble: {len(seeds)} seeds for {len(member_folders)} members")
    sources = [Path(f) for f in member_folders]
    loaded = [load_model(f, geometry) for f in sources]
    EnsembleIK(loaded)  # refuse a set that is not an ensemble before anything is copied
    places = [(f"{MEMBERS_DIR}/{k}", src) for k, src in enumerate(sources)]
    for rel, src in places:  # all checked before anything is copied
        dst = folder / rel
        if dst.resolve() != src.resolve() and (dst.exists() or dst.is_symlink()):
            # never replaced: it may not be neckid's
            raise ModelFolderError(f"ensemble folder {folder}: {rel} exists already; write the "
                                   "ensemble into a new folder")
    records = []
    for k, (rel, src) in enumerate(places):
        dst = folder / rel
        if dst.resolve() != src.resolve():
            shutil.copytree(src, dst)
        mf = read_model_folder(dst, geometry)
        records.append({"path": rel, "model_kind": mf.model_kind, "sha256": mf.checksum,
                        "seed": None if seeds is None else seeds[k]})
    members = [load_model(folder / r["path"], geometry) for r in records]
    ens = EnsembleIK(members)
    inc, ori, pay = (None, None, None) if reference_poses is None else reference_poses
    rule = spread_rule(ens, inc, ori, pay, quantile=quantile, factor=factor)
    body = {"members": records, "spread": rule.to_dict()}
    all_metrics = {"members": [dict(m.describe().extra.get("metrics") or {}) for m in members],
                   **dict(metrics or {})}
    return write_model_folder(folder, "ensemble", body, None, ens.geometry,
                              training_domain=ens.training_domain, metrics=all_metrics)
