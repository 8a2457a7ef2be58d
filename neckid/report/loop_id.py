"""The HumaSoft group's outer loop, identified from its recorded controller signals.

The closed-loop recordings of the spring neck
(data/humasoft/spring-closed-loop/frontier_test_*gr.csv, thesis Section 6.4.1,
Figure 6.11) carry, every 20 ms, the error the controller saw
(``inclination_error`` = target - IMU inclination, to 0.01 deg) and the motor
position targets it sent (``control_signal_m1..3``, in the closed-loop encoder
unit). This module turns those targets back into the pose that was commanded
and fits the law from error to commanded pose
(:func:`neckid.control.identify.fit_law`). Only the controller's own signals
enter: this is the group's set-up as recorded, not a fit of the plant on the
validation files (the twin's plant stays calibrated on held poses and open-loop
steps, :mod:`neckid.twin.calibrate`, :mod:`neckid.twin.step_fit`, and nothing of
it is touched here).

The group's IK. The ``kinematics_*`` columns (the group's forward kinematics of
the encoders, with :data:`neckid.datasets.humasoft_sources.CLOSED_LOOP_DEG_PER_UNIT`
= 42.78 deg per unit) are reproduced by the constant-curvature model of the
spring neck's geometry (:class:`neckid.ik.analytical.ConstantCurvatureIK`, the
spring ignored; thesis Section 4.2) to 0.05 to 0.07 deg RMS, and by the spring's
static model (:class:`~neckid.ik.analytical.SpringIK`) only to 0.28 to 0.77 deg;
so the commanded pose is the CC forward kinematics of the control signals
(:func:`commanded_poses`). The targets are exactly that pose's CC IK in degrees /
42.78 plus one common-mode offset, 0.1335 units on every motor (standard
deviation 1e-4 over all 4518 rows, :func:`motor_offset_units`; read as rad, the
offset would vary by 0.0013 to 0.004): the group's software works in that unit.
(The open-loop files were commanded by the spring's static model at 0 kg
instead: its angles for 15 deg at orientation 10 are within 0.2 deg of theirs.)

What one unit is at the motor shaft the files do not say; :func:`drive_unit_check`
weighs the two readings by the plant gain (IMU inclination over commanded CC
inclination), which the open-loop files (targets in degrees) give as 0.92 at 0 kg
and 0.965 at 1 kg (targets 10 to 15.5 deg). The closed-loop commands give 0.93,
0.77, 1.35, 1.31, 1.33, 1.31 at 0 to 1 kg read at 42.78 deg per unit, and 0.69,
0.57, 1.01, 0.98, 0.99, 0.98 read as rad: the 42.78 reading matches at 0 kg, the
rad reading from 0.4 kg on, and neither at every payload (the 0 and 0.2 kg files
are the two whose encoders fit the 42.78 scale slightly off,
:mod:`neckid.datasets.humasoft_sources`). The shipped law takes rad
(:data:`DRIVE_RAD_PER_UNIT`, four of the six payloads); ``neckid settling
--drive-unit group-fk`` runs the other reading.

What the signals show (``neckid settling --identify-loop``, figures in
configs/control/spring-group-loop.yaml):

* only the inclination is controlled: the commanded orientation equals the
  target orientation in every row (within 2e-4 deg once the commanded inclination
  exceeds 1 deg);
* there is no feed-forward of the target: the first command of every segment is
  0.3252 times the first error (0.32524 to 0.32524 over the 13 segments that start
  more than 1 deg away; u = C(z) e from rest, not target + C(z) e);
* the law: an integer PI fits the commands to 0.041 deg RMS (simulated from the
  errors alone); a fractional integral (Grünwald-Letnikov, lambda 0.5 to 0.95)
  fits worse (0.43 deg at 0.95, 0.88 at 0.9, 5.0 at 0.5); a PI with one more real
  pole (``pi-filter``) fits to 0.022 deg RMS (held-out segments 0.022 mean, 0.036
  worst): the data pick it. C(z) = (0.3252 - 0.5278 z^-1 + 0.2110 z^-2) /
  ((1 - z^-1)(1 - 0.7493 z^-1)): first gain 0.325, integral gain 1.67 /s, pole
  at 14.4 rad/s (0.069 s); fitted per payload, b0 0.3252 to 0.3253, pole 0.748 to
  0.751, ki 1.672 to 1.674 /s, RMS 0.020 to 0.023 deg: one law at every payload;
* against the thesis's FOPI (kp 2.99, ki 22.744, lambda 0.9, Section 6.4.1):
  at its 20 rad/s crossover the thesis law has gain 3.57 and phase -25 deg, the
  recorded one 0.331 and -17 deg: about 10.8 times lower gain (in commanded
  degrees of the group's kinematics per degree of IMU error), i.e. about a
  tenth of the thesis gains, with a near-integer integral.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from neckid.control.identify import STRUCTURES, IdentifiedLaw, LawFit, fit_law
from neckid.control.outer_loop import THESIS_OUTER_LOOP
from neckid.errors import InputError
from neckid.units import DEG2RAD, RAD2DEG

__all__ = [
    "DRIVE_RAD_PER_UNIT",
    "ControllerSegment",
    "commanded_poses",
    "controller_segments",
    "drive_unit_check",
    "identify_group_loop",
    "motor_offset_units",
    "thesis_frequency_response",
    "write_identified_law",
]

_CS = ("control_signal_m1", "control_signal_m2", "control_signal_m3")
_ENC = ("encoder1", "encoder2", "encoder3")

#: What one recorded control unit is at the motor shaft, rad (module docstring: the
#: closed-loop commands then need the open-loop files' plant gain; at 42.78 deg per
#: unit, the unit of the group's own kinematics, they would need 1.3 to 1.4 times it).
DRIVE_RAD_PER_UNIT = 1.0


@dataclass(frozen=True)
class ControllerSegment:
    """One step of a recording from the controller's side, one row per 20 ms:
    the error it saw and the pose it commanded, deg.

    ``control_signal`` (the motor targets it sent) and ``encoder`` (the motors'
    readings) are (n, 3) in the recorded control unit
    (:mod:`neckid.datasets.humasoft_sources`: the encoders are in the unit of the
    targets). ``period_s`` is the file's sample period (the median positive step of
    its ``time`` column) and ``time_s`` each row's time since the segment's first
    row (row count times ``period_s``, to 1e-9 s, as
    :func:`neckid.report.settling.read_closed_loop_segments` counts it).
    """

    source: str
    payload_kg: float
    index: int
    inclination_target_deg: float
    orientation_target_deg: float
    error_deg: np.ndarray
    commanded_inclination_deg: np.ndarray
    commanded_orientation_deg: np.ndarray
    control_signal: np.ndarray
    encoder: np.ndarray
    period_s: float
    time_s: np.ndarray


def commanded_poses(control_signal: np.ndarray, geometry="spring"):
    """The pose commanded by closed-loop motor targets (n, 3) in the recorded unit:
    the CC forward kinematics of the spring neck (module docstring), deg."""
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
    from neckid.ik.analytical import ConstantCurvatureIK
    from neckid.necks.presets import get_neck

    ik = ConstantCurvatureIK(get_neck(geometry))
    r = ik.forward(np.asarray(control_signal, float) * CLOSED_LOOP_DEG_PER_UNIT * DEG2RAD)
    return np.asarray(r.inclination_deg, float), np.asarray(r.orientation_deg, float)


def motor_offset_units(control_signal: np.ndarray, geometry="spring") -> tuple[float, float]:
    """The common-mode offset of closed-loop motor targets (n, 3) over the CC IK of the
    pose they command, in the recorded unit: (mean, standard deviation over the rows).

    The CC forward kinematics ignores a common-mode winding, so the targets are the CC
    IK of their own pose plus this offset (a constant: the software's pretension)."""
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
    from neckid.ik.analytical import ConstantCurvatureIK
    from neckid.necks.presets import get_neck

    ik = ConstantCurvatureIK(get_neck(geometry))
    cs = np.asarray(control_signal, float)
    inc, ori = commanded_poses(cs, geometry)
    back = ik.motor_angles(inc, np.where(np.isfinite(ori), ori, 0.0)) * RAD2DEG / CLOSED_LOOP_DEG_PER_UNIT
    off = (cs - back).mean(axis=1)
    return float(off.mean()), float(off.std())


def controller_segments(data_dir: str | os.PathLike) -> list[ControllerSegment]:
    """Every segment of the closed-loop recordings, from the controller's side.

    The one split of those files (data/humasoft/spring-closed-loop): a segment starts
    where the target inclination or orientation changes or the clock restarts, and
    holds every row up to the next start, none trimmed (callers take their own
    windows by ``time_s``).
    """
    from neckid.csvio import read_numeric_csv
    from neckid.datasets.humasoft import payload_from_name
    from neckid.report.settling import closed_loop_files

    out = []
    for path in closed_loop_files(data_dir):
        t = read_numeric_csv(path, required=("time", "inclination_target", "orientation_target",
                                             "inclination_error", *_CS, *_ENC), extra="ignore",
                             label=f"humasoft file {path.name}")
        time = t["time"]
        inc_t, ori_t = t["inclination_target"], t["orientation_target"]
        new = np.r_[True, (np.diff(time) <= 0) | (np.diff(inc_t) != 0) | (np.diff(ori_t) != 0)]
        seg = np.cumsum(new) - 1
        period_s = float(np.median(np.diff(time)[np.diff(time) > 0]))
        cs = np.column_stack([t[c] for c in _CS])
        enc = np.column_stack([t[c] for c in _ENC])
        inc_c, ori_c = commanded_poses(cs)
        payload = float(payload_from_name(path) or 0.0)
        for k in range(int(seg.max()) + 1):
            m = seg == k
            time_s = np.round(np.arange(int(m.sum())) * period_s, 9)
            out.append(ControllerSegment(path.name, payload, k, float(inc_t[m][0]), float(ori_t[m][0]),
                                         np.asarray(t["inclination_error"][m], float), inc_c[m], ori_c[m],
                                         cs[m], enc[m], period_s, time_s))
    return out


def thesis_frequency_response(omega_rad_s) -> np.ndarray:
    """The thesis's outer-loop FOPI kp + ki (j omega)^-lambda (Section 6.4.1), complex."""
    w = np.asarray(omega_rad_s, float)
    g = THESIS_OUTER_LOOP
    return g["kp"] + g["ki"] * (1j * w) ** (-g["lam"])


def _law_row(fit: LawFit) -> dict[str, Any]:
    law = fit.law
    c20 = complex(law.frequency_response(20.0))
    return {**law.as_dict(), "rms_deg": fit.rms_deg,
            "held_out_rms_deg_max": max(fit.held_out_rms_deg) if fit.held_out_rms_deg else float("nan"),
            "held_out_rms_deg_mean": float(np.mean(fit.held_out_rms_deg)) if fit.held_out_rms_deg else float("nan"),
            "first_gain": law.kp_high_frequency, "ki_per_s": law.ki_per_s,
            "gain_at_20_rad_s": abs(c20), "phase_at_20_rad_s_deg": math.degrees(math.atan2(c20.imag, c20.real))}


def identify_group_loop(data_dir: str | os.PathLike, *, structure: str = "pi-filter",
                        rad_per_unit: float = DRIVE_RAD_PER_UNIT) -> dict[str, Any]:
    """Fit the group's law pooled over all segments and per payload (module docstring).

    Returns ``law`` (the pooled :class:`IdentifiedLaw`), ``pooled`` and
    ``per_payload`` rows (coefficients, RMS, held-out RMS, gain and phase at the
    thesis's 20 rad/s crossover), ``structures`` (the pooled fit of each of
    :data:`~neckid.control.identify.STRUCTURES`, so the data pick one), ``thesis``
    (the thesis FOPI's gain and phase at 20 rad/s) and ``orientation_follows_target_deg``
    (the largest commanded-minus-target orientation where the commanded inclination
    exceeds 1 deg).
    """
    if structure not in STRUCTURES:
        raise InputError(f"--structure {structure!r}: expected one of {', '.join(STRUCTURES)}")
    segs = controller_segments(data_dir)
    errs = [s.error_deg for s in segs]
    cmds = [s.commanded_inclination_deg for s in segs]
    fits = {st: fit_law(errs, cmds, structure=st) for st in STRUCTURES}
    per = []
    for p in sorted({s.payload_kg for s in segs}):
        mine = [s for s in segs if abs(s.payload_kg - p) < 1e-9]
        f = fit_law([s.error_deg for s in mine], [s.commanded_inclination_deg for s in mine], structure=structure)
        per.append({"payload_kg": p, **_law_row(f)})
    dev = 0.0
    for s in segs:
        bent = s.commanded_inclination_deg > 1.0
        if bent.any():
            d = (s.commanded_orientation_deg[bent] - s.orientation_target_deg + 180.0) % 360.0 - 180.0
            dev = max(dev, float(np.abs(d).max()))
    first = [float(s.commanded_inclination_deg[0] / s.error_deg[0]) for s in segs if abs(s.error_deg[0]) > 1.0]
    c = complex(thesis_frequency_response(20.0))
    offset, offset_std = motor_offset_units(np.vstack([s.control_signal for s in segs]))
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT

    law = replace(fits[structure].law, deg_per_unit=CLOSED_LOOP_DEG_PER_UNIT, motor_offset_units=offset,
                  rad_per_unit=float(rad_per_unit))
    return {"law": law, "structure": structure, "segments": len(segs),
            "motor_offset_units": offset, "motor_offset_std_units": offset_std,
            "pooled": _law_row(fits[structure]),
            "structures": {st: _law_row(f) for st, f in fits.items()},
            "per_payload": per,
            "first_command_over_error": {"min": min(first), "max": max(first), "n": len(first)},
            "orientation_follows_target_deg": dev,
            "thesis": {**THESIS_OUTER_LOOP, "gain_at_20_rad_s": abs(c),
                       "phase_at_20_rad_s_deg": math.degrees(math.atan2(c.imag, c.real))}}


def write_identified_law(path: str | os.PathLike, result: dict[str, Any], command: str) -> None:
    """Write the pooled law as YAML (a ``law:`` block that
    :func:`neckid.control.identify.load_identified_law` reads) with the fit's figures."""
    import yaml

    from neckid.ik.folder import jsonable

    law: IdentifiedLaw = result["law"]
    head = ("# The HumaSoft group's outer loop on the spring neck, identified from the recorded\n"
            "# controller signals of data/humasoft/spring-closed-loop (neckid/report/loop_id.py):\n"
            "# commanded inclination u = C(z) e, e = target - IMU inclination (deg), every period_s;\n"
            "# the commanded orientation is the target's; the pose goes through the CC IK of the\n"
            "# spring geometry. Written by:\n"
            f"#   {command}\n")
    body = {"law": law.as_dict(),
            "fit": jsonable({k: v for k, v in result.items() if k != "law"})}
    with open(path, "w", encoding="utf-8") as f:
        f.write(head)
        yaml.safe_dump(body, f, sort_keys=False, default_flow_style=None, width=110)


def drive_unit_check(data_dir: str | os.PathLike, settle_s: float = 2.0) -> dict[str, Any]:
    """The plant gain (IMU inclination over the CC inclination the motor targets
    command) in the open-loop files (targets in degrees) and in the closed-loop files
    under the two readings of a control unit: 42.78 deg (the unit of the group's own
    kinematics columns) or 1 rad. The same neck should show one gain at one payload.

    Returns per file: ``payload_kg`` and the median gain over rows at least
    ``settle_s`` (closed loop; open loop: its 0.5 s settling window) after their
    command with a commanded inclination above 5 deg; for the closed-loop files
    under both readings.
    """
    from pathlib import Path

    from neckid.csvio import read_numeric_csv
    from neckid.datasets.humasoft import payload_from_name
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT, SETTLE_S

    def _settled(time, *keys, settle_s=settle_s):
        new = np.r_[True, (np.diff(time) <= 0) | np.any([np.diff(k) != 0 for k in keys], axis=0)]
        start = np.maximum.accumulate(np.where(new, np.arange(time.size), 0))
        dt = float(np.median(np.diff(time)[np.diff(time) > 0]))
        return (np.arange(time.size) - start) * dt >= settle_s - 1e-9

    out: dict[str, Any] = {"open_loop": [], "closed_loop": []}
    for path in sorted(Path(data_dir).glob("spring-open-loop/spring_test_*gr.csv")):
        t = read_numeric_csv(path, required=("time", "inclination_sensor", "target_motor1", "target_motor2",
                                             "target_motor3"), extra="ignore", label=f"humasoft file {path.name}")
        tm = np.column_stack([t[f"target_motor{k}"] for k in (1, 2, 3)])
        inc, _ = commanded_poses(tm / CLOSED_LOOP_DEG_PER_UNIT)  # degrees: undo the closed-loop scale
        keep = _settled(t["time"], *tm.T, settle_s=SETTLE_S["open-loop"]) & (inc > 5.0)
        out["open_loop"].append({"file": path.name, "payload_kg": float(payload_from_name(path) or 0.0),
                                 "gain": float(np.median(t["inclination_sensor"][keep] / inc[keep]))})
    segs = controller_segments(data_dir)
    for p in sorted({s.payload_kg for s in segs}):
        g42, grad = [], []
        for s in (s for s in segs if abs(s.payload_kg - p) < 1e-9):
            keep = s.time_s >= settle_s - 1e-9
            imu = s.inclination_target_deg - s.error_deg
            inc_rad, _ = commanded_poses(s.control_signal * RAD2DEG / CLOSED_LOOP_DEG_PER_UNIT)
            keep &= s.commanded_inclination_deg > 5.0
            g42.append(imu[keep] / s.commanded_inclination_deg[keep])
            grad.append(imu[keep] / inc_rad[keep])
        out["closed_loop"].append({"payload_kg": p, "gain_if_42_78_deg": float(np.median(np.concatenate(g42))),
                                   "gain_if_rad": float(np.median(np.concatenate(grad)))})
    return out
