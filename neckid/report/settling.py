"""Closed-loop settling: the recorded IMU loop of the spring neck against the twin's.

The HumaSoft group closed an outer loop on the IMU (thesis Figure 6.11, Section
6.4.1: a fractional-order PI on the measured inclination, tuned for a 20 rad/s
crossover and a 45 deg phase margin) and recorded it on the spring neck in
``data/humasoft/spring-closed-loop/frontier_test_{000..1000}gr.csv``: 50 Hz, three
5 s segments per file, each a step from the rest pose (inclination near 0) to
inclination 15 deg at orientation 0, 45 and 90 deg, payloads 0 to 1 kg. This
module measures how fast those runs settle and runs the virtual spring neck
(:class:`neckid.twin.VirtualNeck`) through the project's outer loop
(:class:`neckid.control.outer_loop.OuterLoop`) on the same steps.

What the recordings show (so what "the group's set-up" is here):

* the loop acts from the first sample: the ``control_signal_m*`` columns change
  every 20 ms from t = 0 (no open-loop wait), so the loop period is 0.02 s and it
  engages at once (:data:`GROUP_LOOP`); ``OuterLoopConfig``'s own defaults (0.05 s,
  engaged after 1 s) are the project's choice, not the group's;
* ``control_signal_m*`` are motor *position* targets, not velocities: they are
  constant whenever the encoders are, and the encoders follow them (gain 0.95
  to 0.97 in the encoder unit of :mod:`neckid.datasets.humasoft_sources`), with the
  motors moving at up to 170 to 300 deg/s;
* only the inclination is closed: the orientation ends 2 to 10 deg from its target
  (0 g at 90 deg: 90.6; 200 g at 90 deg: 99.5) and stays there, so the
  orientation's settling is taken against its own final value;
* the steps are fast and mostly underdamped at 0.4 kg and above (peak 16 to 18 deg
  for a 15 deg target, then back within a second), slower and closer to
  overdamped at 0 and 0.2 kg; at 1 kg the first segment keeps oscillating by about
  +-1.5 deg (a limit cycle), so it never settles in a 1 deg band.

Settling time (:func:`settling_time`): the first sample time after the step from
which the signal stays within a band around its reference until the end of the
segment (NaN when the last sample is outside it, or when that final in-band run
lasts less than :data:`FINAL_WINDOW_S`). The inclination's reference is
the target, its band :data:`INCLINATION_BAND_DEG` = 1 deg (6.7 % of 15 deg): the
recordings wander by 0.1 to 0.4 deg (standard deviation after 2 s) around the
target, so a 2 % band (0.3 deg) or 0.5 deg band would time the last excursion of
that wander rather than the transient; both are available through ``band_deg``.
The orientation's reference is its final value (circular mean of the last
:data:`FINAL_WINDOW_S`) and its band is the same displacement of the tilt vector:
``band_deg / (target inclination in rad)``, 3.8 deg at 15 deg (:func:`orientation_band_deg`).

The twin side (:func:`twin_segments`) starts every segment from a fresh
simulator at rest in the straight pose, as each recorded segment starts near
zero inclination, and records the IMU for the segment's 5 s (with
configs/twin/spring-rocking.yaml the twin's head rocks, :mod:`neckid.twin.dynamics`;
the default, configs/twin/spring.yaml, is quasi-static), under one of two loops:

* ``law`` given (``neckid settling --loop identified``, the default): the group's
  law as its recorded controller signals show it (:mod:`neckid.report.loop_id`,
  configs/control/spring-group-loop.yaml): u = C(z) e on the inclination error,
  a PI with one more pole, every 20 ms from the first sample, the target
  orientation, motor targets = CC IK (degrees / 42.78) + 0.1335 units, a unit a
  rad (:class:`neckid.control.identify.LawLoop`). A segment whose error grows
  past its first value by :data:`DIVERGE_MARGIN_DEG` is stopped and reported
  "not settled (diverged at t)";
* ``law`` None (``--loop thesis``): neckid's outer loop
  (:class:`~neckid.control.outer_loop.OuterLoop`) at the thesis gains,
  :data:`GROUP_LOOP`, correcting the spring's analytical IK
  (:func:`neckid.ik.analytical.analytical_ik`), its settle test switched off
  (a tolerance of :data:`NEVER_SETTLE_DEG`) so that every run lasts the full
  segment, as a recorded one does.

Validation only: nothing of the twin is fitted on the closed-loop files; what
is fitted on them is the group's controller, from its own recorded input (the
error) and output (the motor targets) alone (:mod:`neckid.report.loop_id`), never
from the neck's response. The
spring twin's statics come from held poses (:mod:`neckid.twin.calibrate`), its head
dynamics, IMU lag and drive profile from the open-loop steps of
data/humasoft/three-necks-step (:mod:`neckid.twin.step_fit`, configs/twin/spring-rocking.yaml).

Findings (band 1 deg, seed 0; the figures of ``neckid settling`` and of
:func:`twin_segments` per payload):

* recorded: every step settles in 0.7 to 2.5 s, except 1 kg at orientation 0
  (a limit cycle of about +-1 deg at 2.5 Hz: never settles, counted as "not
  settled" on the recorded side, not dropped) and 1 kg at 90 deg (3.4 s); 6 to
  21 % overshoot from 0.4 kg on. The recorded closed loop shows no trace of the
  head's 7 to 11 Hz ringing that the open-loop steps show (standard deviation
  0.1 to 0.4 deg after 2 s below 1 kg);
* the group's loop (:mod:`neckid.report.loop_id`, from the recorded controller
  signals alone): u = C(z) e on the inclination error, C(z) = (0.3252 - 0.5278
  z^-1 + 0.2110 z^-2) / ((1 - z^-1)(1 - 0.7493 z^-1)) every 20 ms from rest (first
  gain 0.325, integral 1.67 /s; fit RMS 0.022 deg, held-out segments 0.036 worst;
  the same law at every payload), the target orientation unchanged, no
  feed-forward of the target: at 20 rad/s its gain is 0.331 against the thesis
  FOPI's 3.57, about a tenth of the thesis gains;

Under the identified law (``--loop identified``, the default; the motor targets
as the group's software makes them, a unit read as a rad):

* the quasi-static twin settles in 1.22 to 2.28 s at every payload (overshoot 4.6 to 6.8 %
  below 1 kg, 17 % at 1 kg; recorded 1 to 21 %). Within 30 %: 8 of 18 segments
  (orientation 9 of 18; per-payload medians 4 of 6, ratios 0.57 to 1.32). Ratios
  twin / recorded at orientation 0 / 45 / 90: 0 kg 1.49 / 0.96 / 0.73, 0.2 kg
  1.30 / 0.61 / 0.65, 0.4 kg 1.16 / 2.23 / 0.58, 0.6 kg 1.08 / 1.16 / 0.66, 0.8 kg
  1.73 / 1.32 / 1.12; 1 kg: orientation 0 refused before its first reading (the
  simulator: motor 2 at -12.3 rad along its path, past 8 rad; the recording
  limit-cycles there, not settled either), 45 deg 1.10, 90 deg never settles (a
  +-1 deg wander near the fold to the end; recorded 3.40 s). Under thesis gains
  it was 7 of 18;
* the rocking twin (configs/twin/spring-rocking.yaml) no longer oscillates
  below 1 kg: overshoot 0.1 to 1.5 % (recorded 1 to 20 %), settling 1.62 to 2.48 s.
  Within 30 %: 6 of 18 segments (orientation 6; per-payload medians 2 of 6, ratios
  1.01 to 1.83). Ratios at orientation 0 / 45 / 90: 0 kg 2.04 / 1.28 / 0.98, 0.2 kg
  1.80 / 0.80 / 0.86, 0.4 kg 1.62 / 3.17 / 0.75, 0.6 kg 1.47 / 1.85 / 0.90, 0.8 kg
  1.70 / 1.83 / 1.54; at 1 kg all three are stopped as diverging at 0.60 / 0.50 /
  0.58 s (the head falls past 35 deg: the slack-cable fold below, rocking). Under
  the thesis gains it was 0 of the 12 run;
* why, from the plant (:func:`twin_on_recorded_commands`, ``neckid settling
  --plant-check``): the recorded settled motor targets, which hold the real neck
  at 15.0 deg (14.85 to 15.11), put the quasi-static twin at 9.9 / 14.5 / 18.4 deg
  (orientation 0 / 45 / 90) at 0 kg, 11.5 / 17.5 / 21.6 at 0.2 kg, 7.1 / 8.3 /
  12.2 at 0.4 kg, 6.9 / 7.9 / 11.7 at 0.6 kg, 5.7 / 6.8 / 10.7 at 0.8 kg and
  19.7 / 21.2 / 22.2 at 1 kg (the rocking twin's statics the same to 0.4 deg below
  1 kg); read at 42.78 deg per unit, 2.5 to 16.1 deg below 1 kg. The recorded neck
  bends further with payload (it needs 10.7 deg of commanded CC pose at 0.4 to
  1 kg, 12 to 21 deg at 0 to 0.2 kg); the twin bends less from 0 to 0.8 kg and
  then folds at 1 kg. The identified loop integrates the twin to 15 deg anyway,
  so its settling time follows its own plant gain and lag, nearly the same at
  every payload (quasi-static 1.22 to 1.56 s but 2.28 s at 0.8 kg orientation 0;
  rocking 1.62 to 2.48 s), while the recorded ones spread 0.70 to 3.40 s (and the
  1 kg orientation 0 limit cycle) with no order the twin shares.

Are the closed-loop sessions the neck of the other recordings? (Plant gain g = IMU
inclination over the CC inclination of the settled encoders, which equal the settled
control signals to 0.1 %.) Unit-free, since a unit is one common factor: within one
session g at orientation 0 over g at 45 / 90 deg is 1.03 to 1.05 in the open loop at 0 kg
and 1.03 to 1.06 in the 0.4 to 1 kg closed-loop files, but 1.40 / 1.35 at 0 kg and
1.45 / 1.38 at 0.2 kg; from 0.2 to 0.4 kg the closed-loop g jumps by x1.74 to x1.83
where the step files give x1.06. The unit that would give each segment the open-loop
gain of its payload is 58.5 to 64.5 deg per unit in all 12 segments at 0.4 to 1 kg (1 rad
= 57.3) but 33.8 to 58.9 within the 0 and 0.2 kg files: those two sessions fit no unit
and no neck of the other recordings (a premise problem for 6 of the 18 segments). The
42.78 deg of the kinematics columns is what the group's software assumed; under it the
0.4 to 1 kg sessions would need g = 1.29 to 1.40, above any open-loop or step pose.

Why the spring twin missed the plant (``--plant-check`` above): configs/twin/spring.yaml
zeroes the cables on the straight unloaded neck, so the weight of platform and payload
(the spring compresses 0.68 mm at 0 kg, 5.59 mm at 1 kg) leaves every cable slack at
motor angle 0 by 0.07 to 0.59 rad of winch: the twin bends less with payload and folds at
1 kg, where the open-loop recordings bend as far at 1 kg as at 0 kg. With the cables
zeroed on the loaded neck (``cables.zero_under_payload``,
:func:`neckid.twin.statics.loaded_zero_slack_m`) and refitted on the same open-loop and
step held poses, the residual falls from 3.78 to 1.52 deg RMS (cable path 9.7e4 N/m) or
1.73 deg (3000 N/m, configs/twin/spring-loaded-zero-rocking.yaml, where the step ringing
also fits with a 44 mm rocking pivot; at 9.7e4 N/m it would need 0.37 m); that twin, which
never saw a closed-loop file, holds the recorded settled commands of all 12 segments at 0.4
to 1 kg at 13.6 to 15.6 deg (recorded 15.0; read at 42.78 deg per unit: 10.1 to 11.6), the
0 and 0.2 kg ones at 13.2 to 24.0. Refitting its bending and winch scales also on the other
payloads' closed-loop states (:func:`lopo_statics_twin`, ``--lopo-statics``) moves them by
1 to 3 %: the 0.4 to 1 kg states are already fitted (0.23 to 1.27 deg RMS), the 0 and 0.2 kg
ones cannot be (2.9 and 6.5 deg RMS when trained on): their error depends on the orientation.

Under the identified law with configs/twin/spring-loaded-zero-rocking.yaml (seed 0): within
30 % in 7 of 18 segments (per-payload medians 5 of 6, ratios 0.79 to 1.37); ratios at
orientation 0 / 45 / 90: 0 kg 1.96 / 1.24 / 0.94, 0.2 kg 1.81 / 0.88 / 0.78, 0.4 kg diverged /
diverged / 0.66, 0.6 kg 1.36 / diverged / 0.77, 0.8 kg 1.24 / 1.37 / 1.27, 1 kg (recorded limit
cycle) / 1.54 / 0.49; overshoot 0 to 1 % where the recording has 1 to 21 %, and three segments
(0.4 kg at 0 and 45, 0.6 kg at 45) grow into a 3 to 4 Hz oscillation. What remains is the
loop's lag: in every recorded segment the encoders follow the control signals 0.22 to 0.30 s
late (best pure delay of the differential motor angles, first 1.5 s: :func:`command_delay_fit`),
the IMU stays near 0
for 0.3 s, then rises faster than the twin and overshoots, as a PI winds up over a dead time;
the twin's drives, fitted on the open-loop steps (90 % of a 1.9 rad step in 0.04 to 0.09 s),
have no such lag. With every command reaching the twin's motors 0.28 s late (a what-if,
``--command-delay-s 0.28``, the measured median, nothing fitted on settling) the twin overshoots
0.5 to 13 % and the 0.4 kg divergence goes, the per-payload medians come within 30 % at all six
payloads (ratios 0.72 to 1.22), but the segments stay 7 of 18: the recorded times themselves scatter across
orientations at one payload (0.4 kg: 1.22 / 0.70 / 2.20 s; 1 kg: not settled / 1.18 / 3.40 s)
where the plant is symmetric to 6 %, so any prediction of one settling time per payload hits
at most 14 of 18 within 30 %, and the 1 kg orientation-0 recording never settles: 18 of 18
is out of reach of any twin.

Under neckid's outer loop at the thesis gains (``--loop thesis``; the earlier figures):

* the quasi-static twin (configs/twin/spring.yaml, the default: no dynamics, IMU
  0.5 s, drive 10 rad/s): 0.8 to 2.0 s, never an overshoot, nearly the same trace at
  every payload. With the fold fix below: within 30 % in 7 of 18 segments
  (orientation 6 of 18; per-payload medians 2 of 6, ratios 0.46 to 0.71 at 0 to
  0.8 kg): the twin
  settles in 0.78 to 1.48 s at every payload where the recording takes 0.70 to 3.40 s,
  so its ratios scatter 0.35 to 1.28 with the recorded times; at 1 kg it refuses a
  correction in all three segments (a cable past 30 N). Near that fold the branch
  depends on the solve: with both a cold and a warm solve on every command it settled
  at orientation 0 in 0.92 s (the recording limit-cycles there, so neither counts);
  with the warm solve only where the cold one is suspect (the simulator's rule) it is
  refused there too; the counts above are the same for both. Before the fix: 5 of
  18, refusing at 0.8 and 1 kg;
* the calibrated twin (configs/twin/spring-rocking.yaml: head rocking at 11.0 / 8.5 / 7.7 Hz
  for 0.4 / 0.6 / 0.8 kg, damping 0.014, IMU 0.10 s, drive 34.5 rad/s) under the same
  loop: 0 kg settles in 0.54 / 0.52 / 0.46 s at orientation 0 / 45 / 90 (recorded
  0.94 / 1.58 / 1.66 s: ratios 0.57 / 0.33 / 0.28, no overshoot); 0.2 kg overshoots
  by 20 and 27 % and never settles at 0 and 45 deg, settles in 0.46 s at 90 deg
  (recorded 1.92 s); from 0.4 kg on the thesis gains (kp = 2.99 deg of commanded
  pose per deg of error, ki = 22.7, lambda 0.9, every 20 ms) drive the lightly
  damped head into a growing oscillation: 0.4 kg overshoots by 245 / 134 / 203 %
  (recorded 16 / 6 / 15 %), 0.6 and 0.8 kg at orientation 0 by 920 % (ending near
  90 deg, +-38 deg) and 282 % (+-11 deg in the last second); none of these settles.
  At 1 kg orientation 0 (the recorded limit cycle, counted as not settled on the
  recorded side) the twin refuses the loop's first correction at 0.04 s,
  (0.595, -1.044, 2.405) rad: its statics, continued along the motors' path, fold
  over with cable 2 at 64.6 N, past the 30 N limit. Within 30 %: 0 of the 12
  segments run (0 to 0.4 kg, and orientation 0 at 0.6 to 1 kg; the other six take
  tens of minutes each on the unstable oscillation and were not run to the end);
* so the acceptance (every segment within 30 %) does not hold. (1) The loop,
  now settled: the group's loop is about a tenth of the thesis gains and has no
  feed-forward (the law above); under it the rocking twin no longer oscillates
  below 1 kg. (2) The plant: under the group's own settled commands the twin's
  statics are 0.5 to 9.3 deg off the recorded 15 deg at 0 to 0.8 kg and fold at
  1 kg (the plant check above), and the twin's settling does not follow the
  recorded spread over payloads and orientations. (3) The statics at 1 kg: the twin's spring holds the head at 22.4 deg with all three
  cables slack for IK commands of 15 to 25 deg (tilt stiffness 0.04 N m/rad near
  the fold), where the recorded 1 kg step rings at 6.35 Hz, i.e. K = I w^2 = 4.5
  N m/rad: the recorded neck stays on a taut cable, the twin's does not (the
  held-pose fit under-predicts the 1 kg open-loop poses by 5 to 9 deg). The
  138 deg branch that a cold Newton solve found for one 1 kg correction was a
  solver artefact and is fixed (:meth:`NeckSimulator.command` follows the path
  where a cold and a warm solve disagree);
* IMU lag: :func:`imu_lag_fit` finds the recorded IMU 0.15 s behind the encoders
  (RMS 0.79 deg; 1.91 deg with 0.5 s); the step fit's 0.10 s IMU plus the head's
  rocking are consistent with it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.control.outer_loop import OuterLoop, OuterLoopConfig
from neckid.errors import InputError
from neckid.units import DEG2RAD, RAD2DEG

__all__ = [
    "CLOSED_LOOP_GLOB",
    "DIVERGE_MARGIN_DEG",
    "FINAL_WINDOW_S",
    "GROUP_LAW_CONFIG",
    "GROUP_LOOP",
    "INCLINATION_BAND_DEG",
    "NEVER_SETTLE_DEG",
    "RATIO_TOLERANCE",
    "Segment",
    "closed_loop_files",
    "command_delay_fit",
    "compare_settling",
    "final_value",
    "imu_lag_fit",
    "lopo_statics_frame",
    "lopo_statics_twin",
    "orientation_band_deg",
    "read_closed_loop_segments",
    "recorded_settling",
    "segment_settling",
    "settling_time",
    "summarise",
    "twin_on_recorded_commands",
    "twin_segments",
    "twin_settling",
    "write_settling_report",
]

#: The inclination band of the settling time, deg (module docstring: the recordings'
#: steady-state wander is 0.1 to 0.4 deg, standard deviation).
INCLINATION_BAND_DEG = 1.0
#: The window over which a segment's final value is averaged, s; also how long the
#: final in-band run must last for a segment to count as settled (``min_hold_s``).
FINAL_WINDOW_S = 1.0
#: The acceptance: the twin's settling time within 30 % of the recorded one.
RATIO_TOLERANCE = 0.30
#: A settle tolerance the IMU's noise never meets: the loop then runs its whole timeout.
NEVER_SETTLE_DEG = 1e-9
#: The early stop of a twin segment under the identified law: the inclination error
#: past its first value by this much (35 deg of inclination on a 15 deg step, where the
#: recordings peak at 18 deg), deg.
DIVERGE_MARGIN_DEG = 5.0
#: The group's law identified from the recorded controller signals (neckid.report.loop_id),
#: under the configs folder.
GROUP_LAW_CONFIG = "control/spring-group-loop.yaml"
#: The closed-loop recordings under a data folder (data/humasoft).
CLOSED_LOOP_GLOB = "spring-closed-loop/frontier_test_*gr.csv"
#: Held poses per file of a leave-one-payload-out statics fit (:func:`lopo_statics_twin`):
#: the 70-pose open-loop files thinned to 18 (as configs/twin/spring-loaded-zero.yaml
#: was fitted), the 3-pose closed-loop and 1-pose step files whole.
LOPO_POSES_PER_FILE = 18

#: ``--loop thesis``: neckid's outer loop at the thesis gains with the recordings'
#: timing (module docstring): a 20 ms period, engaged from the first sample, run for
#: the recorded 5 s segment. (The group's own law is the identified one.)
GROUP_LOOP = OuterLoopConfig(period_s=0.02, engage_after_s=0.0, timeout_s=5.0, correction_max_deg=8.0,
                             settle_tolerance_deg=NEVER_SETTLE_DEG, settle_hold_s=0.5)


@dataclass(frozen=True)
class Segment:
    """One step of a closed-loop run: the IMU's pose from the command on.

    ``time_s`` counts from the step's command (s); ``inclination_deg`` and
    ``orientation_deg`` are the IMU's, same shape. ``note`` says why a twin
    segment holds no samples (a command the twin refused).
    """

    source: str
    payload_kg: float
    index: int
    inclination_target_deg: float
    orientation_target_deg: float
    time_s: np.ndarray
    inclination_deg: np.ndarray
    orientation_deg: np.ndarray
    note: str = ""


def _wrapped(diff: np.ndarray, period: float | None) -> np.ndarray:
    if period is None:
        return diff
    return (diff + 0.5 * period) % period - 0.5 * period


def settling_time(time_s, value, reference: float, band: float, *, period: float | None = None,
                  min_hold_s: float = 0.0) -> float:
    """The first time from which ``value`` stays within ``reference +- band`` to the end.

    Args:
        time_s: sample times (n,), s, increasing; the result is one of them.
        value: the signal (n,); NaN counts as outside the band.
        reference: what it settles to (a target, or the final value).
        band: half-width of the band, > 0, in the signal's unit.
        period: for an angle that wraps (orientation: 360), the difference is
            taken on the circle.
        min_hold_s: the final in-band run must last at least this long (from its
            first sample to the last of the record), or the record ends before the
            signal has shown it settled: a run still oscillating through the band
            would otherwise count as settled at its last crossing.

    Returns:
        ``time_s[k]`` of the first sample of the final in-band run; NaN when the
        last sample is outside the band, or the run is shorter than ``min_hold_s``
        (not settled within the record).
    """
    t = np.asarray(time_s, float)
    y = np.asarray(value, float)
    if t.ndim != 1 or t.shape != y.shape or t.size == 0:
        raise InputError(f"settling_time: time and value must be 1-D of the same non-zero length, got "
                         f"shapes {t.shape} and {y.shape}")
    if not (math.isfinite(band) and band > 0):
        raise InputError(f"settling_time: band = {band:g}: must be a finite number > 0")
    outside = ~(np.abs(_wrapped(y - float(reference), period)) <= band)
    if outside[-1]:
        return float("nan")
    idx = np.flatnonzero(outside)
    start = float(t[idx[-1] + 1] if idx.size else t[0])
    return start if t[-1] - start >= min_hold_s - 1e-12 else float("nan")


def final_value(time_s, value, window_s: float = FINAL_WINDOW_S, *, period: float | None = None) -> float:
    """Mean of ``value`` over the last ``window_s`` (circular mean when ``period`` is given)."""
    t = np.asarray(time_s, float)
    y = np.asarray(value, float)
    last = y[t >= t[-1] - window_s]
    if period is None:
        return float(np.mean(last))
    a = last * (2.0 * math.pi / period)
    return float(math.atan2(np.sin(a).mean(), np.cos(a).mean()) * period / (2.0 * math.pi) % period)


def orientation_band_deg(band_deg: float, inclination_deg: float) -> float:
    """The orientation band that moves the tilt vector as far as ``band_deg`` of inclination.

    At inclination alpha a change d beta of the orientation moves the tilt vector
    (alpha cos beta, alpha sin beta) by alpha d beta (beta in rad): 1 deg at 15 deg
    is 3.8 deg of orientation.
    """
    return float(band_deg / (inclination_deg * DEG2RAD))


def segment_settling(seg: Segment, band_deg: float = INCLINATION_BAND_DEG) -> dict[str, Any]:
    """Settling of one segment: inclination (to the target) and orientation (to its final value).

    Returns a row: ``inclination_settling_s``, ``orientation_settling_s``, the final
    inclination and orientation, the orientation's offset from its target, the
    peak inclination and the overshoot in percent of the target.
    """
    row: dict[str, Any] = {"source": seg.source, "payload_kg": seg.payload_kg, "segment": seg.index,
                           "inclination_target_deg": seg.inclination_target_deg,
                           "orientation_target_deg": seg.orientation_target_deg, "note": seg.note}
    if seg.time_s.size == 0 or seg.note.startswith("refused"):
        return {**row, "inclination_settling_s": float("nan"), "orientation_settling_s": float("nan"),
                "final_inclination_deg": float("nan"), "final_orientation_deg": float("nan"),
                "orientation_offset_deg": float("nan"), "peak_inclination_deg": float("nan"),
                "overshoot_pct": float("nan")}
    t, inc, ori = seg.time_s, seg.inclination_deg, seg.orientation_deg
    ori_final = final_value(t, ori, period=360.0)
    peak = float(np.max(inc))
    if seg.note.startswith("not settled"):  # stopped early as diverging: its trace ends outside the band
        row = {**row, "inclination_settling_s": float("nan"), "orientation_settling_s": float("nan")}
    return {**row,
            "inclination_settling_s": settling_time(t, inc, seg.inclination_target_deg, band_deg,
                                                    min_hold_s=FINAL_WINDOW_S),
            "orientation_settling_s": settling_time(
                t, ori, ori_final, orientation_band_deg(band_deg, seg.inclination_target_deg), period=360.0,
                min_hold_s=FINAL_WINDOW_S),
            **row,
            "final_inclination_deg": final_value(t, inc),
            "final_orientation_deg": ori_final,
            "orientation_offset_deg": float(_wrapped(np.array(ori_final - seg.orientation_target_deg), 360.0)),
            "peak_inclination_deg": peak,
            "overshoot_pct": 100.0 * max(0.0, peak - seg.inclination_target_deg) / seg.inclination_target_deg}


def read_closed_loop_segments(path: str | os.PathLike) -> list[Segment]:
    """The segments of one closed-loop recording, read by the strict HumaSoft reader.

    :func:`neckid.datasets.humasoft.read_humasoft_csv` splits the file where the
    command changes or the clock restarts (``pose_id``) and gives each row its
    time since that command (``t_s - t_cmd_s``); the payload comes from the name.
    """
    from neckid.datasets.humasoft import read_humasoft_csv

    frame, note = read_humasoft_csv(path)
    out = []
    for k, (_, g) in enumerate(frame.groupby("pose_id", sort=True)):
        out.append(Segment(source=note["name"], payload_kg=float(note["payload_kg"]), index=k,
                           inclination_target_deg=float(g["cmd_inclination_deg"].iloc[0]),
                           orientation_target_deg=float(g["cmd_orientation_deg"].iloc[0]),
                           time_s=np.round((g["t_s"] - g["t_cmd_s"]).to_numpy(float), 9),
                           inclination_deg=g["inclination_deg"].to_numpy(float),
                           orientation_deg=g["orientation_deg"].to_numpy(float)))
    return out


def closed_loop_files(data_dir: str | os.PathLike) -> list[Path]:
    """The closed-loop recordings under ``data_dir`` (data/humasoft), by payload.

    Raises:
        InputError: none found.
    """
    from neckid.datasets.humasoft import payload_from_name

    files = sorted(Path(data_dir).glob(CLOSED_LOOP_GLOB), key=lambda p: (payload_from_name(p) or 0.0, p.name))
    if not files:
        raise InputError(f"--data {str(data_dir)!r}: no closed-loop recordings ({CLOSED_LOOP_GLOB}) there")
    return files


def recorded_settling(data_dir: str | os.PathLike, *, band_deg: float = INCLINATION_BAND_DEG,
                      payloads_kg: Sequence[float] | None = None) -> pd.DataFrame:
    """One row per recorded segment (:func:`segment_settling`) of the closed-loop files."""
    segs = [seg for path in closed_loop_files(data_dir) for seg in read_closed_loop_segments(path)]
    have = sorted({seg.payload_kg for seg in segs})
    if payloads_kg is not None:
        missing = [p for p in payloads_kg if not any(abs(h - p) < 1e-9 for h in have)]
        if missing:
            raise InputError(f"--payloads {missing[0]:g}: no closed-loop recording at this payload "
                             f"(recorded: {', '.join(f'{h:g}' for h in have)} kg)")
        segs = [seg for seg in segs if any(abs(seg.payload_kg - p) < 1e-9 for p in payloads_kg)]
    return pd.DataFrame([segment_settling(seg, band_deg) for seg in segs])


class _TracedPlant:
    """A :class:`neckid.plant.Plant` that passes everything to ``plant`` and keeps each
    IMU reading (time, inclination and orientation in deg, read from the quaternion
    as :class:`~neckid.control.outer_loop.OuterLoop` reads it), so a run the plant
    ends by refusing a command still leaves its trace up to the refusal."""

    def __init__(self, plant) -> None:
        self.plant = plant
        self.trace: list[tuple[float, float, float]] = []

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    def command(self, motor_targets_rad) -> None:
        self.plant.command(motor_targets_rad)

    def advance(self, duration_s: float) -> None:
        self.plant.advance(duration_s)

    def read_encoders(self):
        return self.plant.read_encoders()

    def read_imu(self):
        from neckid.kinematics.imu import pose_from_quaternion

        imu = self.plant.read_imu()
        a, b = pose_from_quaternion(imu.quaternion_xyzw)
        self.trace.append((float(self.plant.time_s), float(a) * RAD2DEG, float(b) * RAD2DEG))
        return imu


class _DelayedPlant:
    """A :class:`neckid.plant.Plant` whose motors receive each command ``periods`` commands
    late (the recorded encoders follow the control signals 0.22 to 0.30 s late,
    :func:`command_delay_fit`); until then they hold where they are."""

    def __init__(self, plant, periods: int) -> None:
        self.plant = plant
        self.periods = int(periods)
        self._queue: list[np.ndarray] = []

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    def command(self, motor_targets_rad) -> None:
        self._queue.append(np.asarray(motor_targets_rad, float))
        if len(self._queue) > self.periods:
            self.plant.command(self._queue.pop(0))

    def advance(self, duration_s: float) -> None:
        self.plant.advance(duration_s)

    def read_encoders(self):
        return self.plant.read_encoders()

    def read_imu(self):
        return self.plant.read_imu()


def _law_segments(neck, payload_kg: float, targets_deg, law, segment_s: float,
                  diverge_margin_deg: float, command_delay_s: float = 0.0) -> list[Segment]:
    """:func:`twin_segments` under an identified law (:class:`neckid.control.identify.LawLoop`),
    commanded through the CC IK of the neck's geometry, the group's IK (:mod:`neckid.report.loop_id`)."""
    from neckid.control.identify import LawLoop
    from neckid.ik.analytical import ConstantCurvatureIK

    loop = LawLoop(ConstantCurvatureIK(neck.geometry), law, diverge_margin_deg=diverge_margin_deg)
    out = []
    for k, (inc, ori) in enumerate(targets_deg):
        sim = neck.simulator(payload_kg=payload_kg)
        if command_delay_s > 0.0:
            sim = _DelayedPlant(sim, round(command_delay_s / law.period_s))
        try:
            run = loop.run(sim, float(inc), float(ori), segment_s)
        except InputError as exc:  # the target's first command refused before any reading
            out.append(Segment(f"twin {neck.geometry.name}", float(payload_kg), k, float(inc), float(ori),
                               np.zeros(0), np.zeros(0), np.zeros(0), note=f"refused at 0.00 s: {exc}"))
            continue
        note = run.refused
        if math.isfinite(run.diverged_at_s):
            note = f"not settled (diverged at {run.diverged_at_s:.2f} s: error past the first by {diverge_margin_deg:g} deg)"
        out.append(Segment(f"twin {neck.geometry.name}", float(payload_kg), k, float(inc), float(ori),
                           run.time_s, run.inclination_deg, run.orientation_deg, note=note))
    return out


def twin_segments(payload_kg: float, *, targets_deg: Sequence[tuple[float, float]] = ((15.0, 0.0), (15.0, 45.0),
                                                                                      (15.0, 90.0)),
                  geometry="spring", twin_config=None, loop_config: OuterLoopConfig = GROUP_LOOP,
                  ik=None, segment_s: float = 5.0, seed: int = 0, law=None,
                  diverge_margin_deg: float = DIVERGE_MARGIN_DEG, command_delay_s: float = 0.0) -> list[Segment]:
    """The twin's closed-loop steps: one fresh simulator at rest per target (module docstring).

    Args:
        payload_kg: the head's payload.
        targets_deg: (inclination, orientation) of each segment, deg.
        twin_config: a :class:`neckid.twin.TwinConfig` (None: configs/twin/<neck>.yaml).
        loop_config: the outer loop; its ``timeout_s`` is set to ``segment_s`` and its
            settle test switched off, so each run lasts the segment.
        ik: the IK the loop corrects (default: the neck's analytical IK).
        seed: the twin's seed (manufacturing offsets, IMU noise).
        law: an :class:`neckid.control.identify.IdentifiedLaw`: run it instead of the
            outer loop (``loop_config`` and ``ik`` unused), through the CC IK, with the
            early stop of ``diverge_margin_deg`` (a segment stopped there is "not settled").
        command_delay_s: with ``law``, a what-if: every command reaches the twin's motors
            this much later (rounded to loop periods; the recordings' own delay is
            :func:`command_delay_fit`'s); 0 for none.

    A target or a correction the twin refuses (a cable past its tension limit)
    ends that segment: it keeps its samples up to the refusal, ``note`` says when
    and why, and :func:`segment_settling` gives it no settling time.
    """
    from neckid.ik.analytical import analytical_ik
    from neckid.twin import VirtualNeck

    neck = VirtualNeck(geometry, config=twin_config, seed=seed)
    if not (math.isfinite(command_delay_s) and 0.0 <= command_delay_s <= 0.5 * segment_s):
        raise InputError(f"command delay {command_delay_s:g} s: must be within [0, {0.5 * segment_s:g}] s")
    if law is not None:
        return _law_segments(neck, payload_kg, targets_deg, law, segment_s, diverge_margin_deg, command_delay_s)
    if command_delay_s > 0.0:
        raise InputError("command delay: only with the identified law (--loop identified)")
    ik = ik if ik is not None else analytical_ik(neck.geometry)
    hold = min(loop_config.settle_hold_s, 0.5 * segment_s)
    cfg = replace(loop_config, timeout_s=float(segment_s), settle_hold_s=hold, settle_tolerance_deg=NEVER_SETTLE_DEG)
    loop = OuterLoop(ik, cfg)
    payload_arg = payload_kg if getattr(ik, "payload_aware", False) else None
    out = []
    for k, (inc, ori) in enumerate(targets_deg):
        sim = _TracedPlant(neck.simulator(payload_kg=payload_kg))
        t0 = float(sim.time_s)
        note = ""
        try:
            loop.move_to(sim, float(inc), float(ori), payload_arg)
        except InputError as exc:
            at = sim.trace[-1][0] - t0 if sim.trace else 0.0
            note = f"refused at {at:.2f} s: {exc}"
        tr = np.asarray(sim.trace, float).reshape(-1, 3)
        out.append(Segment(f"twin {neck.geometry.name}", float(payload_kg), k, float(inc), float(ori),
                           np.round(tr[:, 0] - t0, 9), tr[:, 1], tr[:, 2], note=note))
    return out


def twin_settling(payloads_kg: Sequence[float], *, band_deg: float = INCLINATION_BAND_DEG,
                  progress: bool = False, **kwargs: Any) -> tuple[pd.DataFrame, list[Segment]]:
    """:func:`twin_segments` at each payload, scored by :func:`segment_settling`.

    Returns the rows and the segments (for plots)."""
    segs: list[Segment] = []
    payloads = list(payloads_kg)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(payloads), desc="twin", unit="payload")
    for p in payloads:
        segs.extend(twin_segments(float(p), **kwargs))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return pd.DataFrame([segment_settling(s, band_deg) for s in segs]), segs


def compare_settling(recorded: pd.DataFrame, twin: pd.DataFrame,
                     tolerance: float = RATIO_TOLERANCE) -> pd.DataFrame:
    """Per payload and segment: recorded and twin settling times, their ratio, within ``tolerance``.

    ``ratio`` is twin / recorded; ``within`` is ``|ratio - 1| <= tolerance`` (False
    when either side did not settle).
    """
    keys = ["payload_kg", "segment"]
    cols = ["inclination_settling_s", "orientation_settling_s", "overshoot_pct", "final_inclination_deg"]
    rec = recorded[keys + ["orientation_target_deg"] + cols].copy()
    rec["payload_kg"] = rec["payload_kg"].round(6)
    tw = twin[keys + cols + ["note"]].copy()
    tw["payload_kg"] = tw["payload_kg"].round(6)
    df = rec.merge(tw, on=keys, suffixes=("_recorded", "_twin"))
    for what in ("inclination", "orientation"):
        r, t = df[f"{what}_settling_s_recorded"], df[f"{what}_settling_s_twin"]
        df[f"{what}_ratio"] = t / r
        df[f"{what}_within"] = (df[f"{what}_ratio"] - 1.0).abs() <= tolerance
    return df


def summarise(table: pd.DataFrame, tolerance: float = RATIO_TOLERANCE) -> dict[str, Any]:
    """Counts of the comparison and, per payload, the median settling over its segments."""
    per = table.groupby("payload_kg").agg(
        recorded_median_s=("inclination_settling_s_recorded", "median"),
        twin_median_s=("inclination_settling_s_twin", "median")).reset_index()
    per["ratio"] = per["twin_median_s"] / per["recorded_median_s"]
    per["within"] = (per["ratio"] - 1.0).abs() <= tolerance
    return {"segments": len(table),
            "inclination_within": int(table["inclination_within"].sum()),
            "orientation_within": int(table["orientation_within"].sum()),
            "recorded_not_settled": int(table["inclination_settling_s_recorded"].isna().sum()),
            "twin_not_settled": int(table["inclination_settling_s_twin"].isna().sum()),
            "tolerance": tolerance,
            "per_payload": per.to_dict(orient="records"),
            "payloads_within": int(per["within"].sum())}


def _markdown(table: pd.DataFrame, summary: dict[str, Any], info: dict[str, Any]) -> str:
    def f(v, fmt="{:.2f}"):
        return "n/s" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)

    lines = ["# Closed-loop settling: recorded spring neck vs twin (thesis Section 6.4.1)", "",
             (f"Band: inclination +-{info['band_deg']:g} deg of the target, orientation the same tilt "
              f"displacement around its final value; ratio = twin / recorded, within "
              f"{100 * summary['tolerance']:.0f} %. n/s: not settled in the 5 s segment; refused: the twin "
              "refused a command of the loop (a cable past its tension limit)."), "",
             ("| payload kg | orientation deg | rec inc s | twin inc s | ratio | rec ori s | twin ori s | ratio |"
              " rec overshoot % | twin overshoot % |"),
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for _, r in table.iterrows():
        note = str(r.get("note", ""))
        twin_inc = ("refused" if note.startswith("refused") else
                    "diverged" if note.startswith("not settled") else f(r["inclination_settling_s_twin"]))
        lines.append(f"| {r['payload_kg']:g} | {r['orientation_target_deg']:g} | "
                     f"{f(r['inclination_settling_s_recorded'])} | {twin_inc} | "
                     f"{f(r['inclination_ratio'])} | {f(r['orientation_settling_s_recorded'])} | "
                     f"{f(r['orientation_settling_s_twin'])} | {f(r['orientation_ratio'])} | "
                     f"{f(r['overshoot_pct_recorded'], '{:.0f}')} | {f(r['overshoot_pct_twin'], '{:.0f}')} |")
    lines += ["", "| payload kg | recorded median s | twin median s | ratio |", "| --- | --- | --- | --- |"]
    for r in summary["per_payload"]:
        lines.append(f"| {r['payload_kg']:g} | {f(r['recorded_median_s'])} | {f(r['twin_median_s'])} | "
                     f"{f(r['ratio'])} |")
    lines += ["", (f"Inclination within {100 * summary['tolerance']:.0f} %: {summary['inclination_within']} of "
                   f"{summary['segments']} segments; orientation: {summary['orientation_within']}; per-payload "
                   f"medians: {summary['payloads_within']} of {len(summary['per_payload'])}."), ""]
    if info.get("loop_kind") == "identified":
        law = info["loop"]
        lines += [(f"Loop: the group's law identified from the recorded controller signals "
                   f"({law['structure']}, b = {', '.join(f'{x:.4f}' for x in law['b'])}, a = {law['a']:.4f}, "
                   f"every {law['period_s']:g} s; {law['rad_per_unit']:.4f} rad per control unit); a twin segment "
                   f"whose error grows {info.get('diverge_margin_deg', DIVERGE_MARGIN_DEG):g} deg past its first is "
                   "stopped (diverged)."), ""]
    elif info.get("loop_kind") == "thesis":
        lines += ["Loop: neckid's outer loop at the thesis gains (kp 2.99, ki 22.744, lambda 0.9), 20 ms.", ""]
    if info.get("lopo_statics"):
        lines += ["Statics refitted per payload, leaving that payload's closed-loop file out "
                  "(lopo_statics_twin; held poses only):", "",
                  "| held out kg | bending scale | winch scale | poses | RMS deg | max deg |",
                  "| --- | --- | --- | --- | --- | --- |"]
        lines += [f"| {r['held_out_kg']:g} | {r['bending_scale']:.4f} | {r['winch_radius_scale']:.4f} | "
                  f"{r['poses']} | {r['rms_deg']:.2f} | {r['max_abs_deg']:.2f} |" for r in info["lopo_statics"]]
        lines.append("")
    lag = info.get("recorded_imu_lag")
    if lag:
        best = lag["best_tau_s"]
        lines += [(f"Recorded IMU lag behind the encoders (first-order fit over the first {lag['window_s']:g} s "
                   f"of each step): best tau {best:g} s, RMS {lag['rms_deg'][best]:.2f} deg"
                   + (f" (at 0.5 s: {lag['rms_deg'][0.5]:.2f} deg)" if 0.5 in lag["rms_deg"] else "")
                   + f"; the twin's IMU filter: {info.get('imu_filter_time_constant_s', float('nan')):g} s."), ""]
    return "\n".join(lines)


def _plot(path: Path, recorded: Sequence[Segment], twin: Sequence[Segment], band_deg: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    payloads = sorted({s.payload_kg for s in twin})
    fig, axes = plt.subplots(len(payloads), 3, figsize=(12, 2.4 * len(payloads)), squeeze=False, sharex=True)
    for i, p in enumerate(payloads):
        for j in range(3):
            ax = axes[i, j]
            for segs, style, label in ((recorded, "-", "recorded"), (twin, "--", "twin")):
                s = next((s for s in segs if abs(s.payload_kg - p) < 1e-9 and s.index == j), None)
                if s is not None and s.time_s.size:
                    ax.plot(s.time_s, s.inclination_deg, style, label=label)
                    lo, hi = s.inclination_target_deg - band_deg, s.inclination_target_deg + band_deg
                    ax.axhspan(lo, hi, color="0.9", zorder=0)
            ax.set_title(f"{p:g} kg, segment {j}", fontsize=9)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel("IMU inclination, deg")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time since the step, s")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_settling_report(folder: str | os.PathLike, table: pd.DataFrame, summary: dict[str, Any],
                          info: dict[str, Any], recorded: Sequence[Segment] = (),
                          twin: Sequence[Segment] = ()) -> dict[str, Path]:
    """Write settling.csv, settling.md, settling.json and (with segments) settling.png into ``folder``."""
    import json

    from neckid.ik.folder import jsonable

    folder = Path(folder)
    paths = {"csv": folder / "settling.csv", "md": folder / "settling.md", "json": folder / "settling.json"}
    table.to_csv(paths["csv"], index=False)
    paths["md"].write_text(_markdown(table, summary, info))
    paths["json"].write_text(json.dumps(jsonable({"info": info, "summary": summary,
                                                     "rows": table.to_dict(orient="records")}),
                                        indent=2, allow_nan=False) + "\n")
    if twin:
        paths["png"] = folder / "settling.png"
        _plot(paths["png"], recorded, twin, float(info["band_deg"]))
    return paths


def imu_lag_fit(data_dir: str | os.PathLike, taus_s: Sequence[float] = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5),
                window_s: float = 1.5) -> dict[str, Any]:
    """How far the IMU lags the encoders in the closed-loop recordings: a first-order fit.

    Over the first ``window_s`` of every step, the IMU inclination is fitted as
    ``g * lag_tau(k) + c`` (least squares per segment), ``k`` the file's
    ``kinematics_inclination`` (the group's forward kinematics of the encoders,
    instantaneous), ``lag_tau`` the exact discretisation of 1 / (tau s + 1) at the
    file's rate; the first row of each step is left out (in some files it still
    holds the previous step's last IMU sample). The neck's own motion lags the motors too, so the best tau bounds
    the IMU filter's time constant from above. The twin's IMU
    (:class:`neckid.twin.config.ImuConfig`, ``filter_time_constant_s``) uses the
    value fitted on data/humasoft/mocap-vs-imu.

    Returns ``rms_deg`` (tau -> RMS over all segments), ``best_tau_s`` and the
    per-segment best taus.
    """
    from scipy.signal import lfilter

    from neckid.csvio import read_numeric_csv
    from neckid.datasets.humasoft import read_humasoft_csv

    sq = np.zeros(len(taus_s))
    n = 0
    best_per: list[float] = []
    for path in closed_loop_files(data_dir):
        frame, _ = read_humasoft_csv(path)
        kin = read_numeric_csv(path, required=("kinematics_inclination",), extra="ignore",
                               label=f"humasoft file {path.name}")["kinematics_inclination"]
        if len(kin) != len(frame):  # rows dropped as out of range: the columns would not align
            raise InputError(f"humasoft file {path.name}: {len(kin) - len(frame)} rows dropped, cannot align "
                             "kinematics_inclination with the IMU")
        for _, g in frame.groupby("pose_id", sort=True):
            keep = ((g["t_s"] - g["t_cmd_s"]) <= window_s).to_numpy().copy()
            keep[0] = False  # some segments' first row repeats the previous segment's last IMU sample
            y = g["inclination_deg"].to_numpy(float)[keep]
            k = kin[g.index.to_numpy()][keep]
            dt = float(np.median(np.diff(g["t_s"].to_numpy())))
            errs = []
            for j, tau in enumerate(taus_s):
                a = math.exp(-dt / tau) if tau > 0 else 0.0
                x = lfilter([1.0 - a], [1.0, -a], k, zi=[a * k[0]])[0]
                design = np.c_[x, np.ones_like(x)]
                coef = np.linalg.lstsq(design, y, rcond=None)[0]
                e = float(np.sum((design @ coef - y) ** 2))
                sq[j] += e
                errs.append(e)
            n += y.size
            best_per.append(float(taus_s[int(np.argmin(errs))]))
    rms = np.sqrt(sq / n)
    return {"taus_s": list(map(float, taus_s)), "rms_deg": dict(zip(map(float, taus_s), map(float, rms))),
            "best_tau_s": float(taus_s[int(np.argmin(rms))]), "best_per_segment_s": best_per,
            "window_s": window_s}


def twin_on_recorded_commands(data_dir: str | os.PathLike, *, rad_per_unit: float = 1.0, twin_config=None,
                              geometry="spring", seed: int = 0, hold_s: float = 3.0,
                              payloads_kg: Sequence[float] | None = None) -> pd.DataFrame:
    """The twin's statics under the recorded settled motor targets (a plant check).

    Per recorded segment the mean ``control_signal_m*`` over its last
    :data:`FINAL_WINDOW_S` (the settled command, read at ``rad_per_unit`` rad per
    unit) is sent open loop to a fresh twin at the segment's payload; after
    ``hold_s`` its IMU inclination is set against the recorded final one. Only the
    controller's recorded output enters, so the difference is the twin's plant
    (statics, payload), not the loop.

    Returns one row per segment: payload, segment, recorded and twin final
    inclination (deg, NaN where the twin refuses the command, ``note`` says why).
    """
    from neckid.kinematics.imu import pose_from_quaternion
    from neckid.report.loop_id import controller_segments
    from neckid.twin import VirtualNeck

    neck = VirtualNeck(geometry, config=twin_config, seed=seed)
    rows = []
    for s in controller_segments(data_dir):
        if payloads_kg is not None and not any(abs(s.payload_kg - p) < 1e-9 for p in payloads_kg):
            continue
        n_last = max(1, round(FINAL_WINDOW_S / 0.02))
        theta = s.control_signal[-n_last:].mean(axis=0) * rad_per_unit
        rec = float(np.mean(s.inclination_target_deg - s.error_deg[-n_last:]))
        sim = neck.simulator(payload_kg=s.payload_kg)
        note, twin = "", float("nan")
        try:
            sim.command(theta)
            sim.advance(hold_s)
            a, _ = pose_from_quaternion(sim.read_imu().quaternion_xyzw)
            twin = float(a) * RAD2DEG
        except InputError as exc:
            note = f"refused: {exc}"
        rows.append({"payload_kg": s.payload_kg, "segment": s.index, "orientation_target_deg": s.orientation_target_deg,
                     "recorded_final_inclination_deg": rec, "twin_inclination_deg": twin, "note": note})
    return pd.DataFrame(rows)


def lopo_statics_frame(data_dir: str | os.PathLike, held_out_kg: float, *, rad_per_unit: float = 1.0,
                       geometry="spring") -> pd.DataFrame:
    """The settled rows one leave-one-payload-out fold of the statics may see.

    Every spring recording under ``data_dir``
    (:func:`neckid.report.realdata_lopo.spring_sources`: open loop, closed loop,
    step) read by the importer, less the closed-loop file of ``held_out_kg``, whose
    settling the fold predicts (the open-loop and step files at that payload stay:
    they are other sessions). The closed-loop motor columns are read at
    ``rad_per_unit`` rad per recorded unit, the drive unit the loop runs the twin
    under (:class:`neckid.control.identify.IdentifiedLaw`), instead of the
    importer's 42.78 deg (:mod:`neckid.datasets.humasoft_sources`): the twin must be
    fitted in the unit it is commanded in.

    Raises:
        InputError: no closed-loop recording at ``held_out_kg``.
    """
    from neckid.datasets.humasoft import import_humasoft, payload_from_name
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
    from neckid.datasets.schema import MOTOR_COLUMNS
    from neckid.necks.presets import get_neck
    from neckid.report.realdata_lopo import spring_sources

    closed = {p.name: float(payload_from_name(p) or 0.0) for p in closed_loop_files(data_dir)}
    held = [n for n, p in closed.items() if abs(p - held_out_kg) < 1e-9]
    if not held:
        raise InputError(f"held-out payload {held_out_kg:g} kg: no closed-loop recording at it (recorded: "
                         f"{', '.join(f'{p:g}' for p in sorted(set(closed.values())))} kg)")
    paths = [p for p in spring_sources(data_dir) if p.name not in held]
    frame = import_humasoft(paths, geometry=get_neck(geometry)).frame.copy()
    cl = frame["source"].isin(list(closed)).to_numpy()
    frame.loc[cl, list(MOTOR_COLUMNS)] *= rad_per_unit * RAD2DEG / CLOSED_LOOP_DEG_PER_UNIT
    return frame


def lopo_statics_twin(data_dir: str | os.PathLike, held_out_kg: float, base_config, *,
                      rad_per_unit: float = 1.0, geometry="spring", poses_per_file: int = LOPO_POSES_PER_FILE,
                      max_nfev: int = 10) -> dict[str, Any]:
    """The twin of one leave-one-payload-out fold: its statics refitted on held poses only.

    :func:`neckid.twin.calibrate.fit_twin` refits
    :data:`~neckid.twin.calibrate.FAST_FIT` (bending scale, winch scale) on the
    settled states of :func:`lopo_statics_frame` (at most ``poses_per_file`` per
    file), started from ``base_config``'s values, with the bounds of
    :func:`neckid.report.transfer.calibrate_on` (bending within a factor 2, winch
    0.8 to 1.25). No settling time enters, and no row of the held-out payload's
    closed-loop file.

    Returns ``config`` (``base_config`` with the fitted values, its imperfections
    and IMU kept, for :func:`twin_segments`), ``calibration``
    (:class:`~neckid.twin.calibrate.CalibrationResult`), ``report`` (residual per
    payload and file), ``files`` (the recordings fitted) and ``held_out_kg``.
    """
    from neckid.necks.presets import get_neck
    from neckid.twin.calibrate import FAST_FIT, fit_twin, residual_report, steady_states_from_frame

    geo = get_neck(geometry)
    train = lopo_statics_frame(data_dir, held_out_kg, rad_per_unit=rad_per_unit, geometry=geo)
    steady = steady_states_from_frame(train, poses_per_file=poses_per_file)
    b0 = base_config.rod.bending_scale
    cal = fit_twin(geo, steady, base_config, fit=FAST_FIT,
                   bounds={"bending_scale": (b0 / 2.0, b0 * 2.0), "winch_radius_scale": (0.8, 1.25)},
                   max_nfev=max_nfev)
    config = base_config.replace(rod={"bending_scale": cal.params["bending_scale"]},
                                 imperfections={"winch_radius_scale": cal.params["winch_radius_scale"]})
    return {"config": config, "calibration": cal, "report": residual_report(cal, steady),
            "files": list(dict.fromkeys(steady.file_names())), "held_out_kg": float(held_out_kg)}


def command_delay_fit(data_dir: str | os.PathLike, *, max_delay_s: float = 0.4,
                      window_s: float = 1.5) -> dict[str, Any]:
    """How late the recorded motors follow the group controller's commands.

    Per closed-loop segment (:func:`neckid.report.loop_id.controller_segments`),
    over its first ``window_s``: the differential
    encoder angles (each row less its mean over the three motors, so the
    common-mode winding drops out) against the differential ``control_signal_m*``
    shifted by whole samples, 0 to ``max_delay_s``; the shift of least RMS is the
    segment's delay. Both columns are in the same recorded unit, so no unit enters.

    Returns ``delays_s`` (per segment, file order), ``median_s``, and ``rms_at_best``
    and ``rms_at_zero`` (medians over the segments, recorded units).
    """
    from neckid.report.loop_id import controller_segments

    delays, best_rms, zero_rms = [], [], []
    for seg in controller_segments(data_dir):
        dt = seg.period_s
        n = int(round(window_s / dt))
        e = seg.encoder[:n] - seg.encoder[:n].mean(axis=1, keepdims=True)
        c = seg.control_signal[:n] - seg.control_signal[:n].mean(axis=1, keepdims=True)
        rms = []
        for s in range(int(round(max_delay_s / dt)) + 1):
            shifted = np.r_[np.repeat(c[:1], s, axis=0), c[: len(c) - s]]
            rms.append(float(np.sqrt(np.mean((e - shifted) ** 2))))
        j = int(np.argmin(rms))
        delays.append(round(j * dt, 9))
        best_rms.append(rms[j])
        zero_rms.append(rms[0])
    return {"delays_s": delays, "median_s": float(np.median(delays)), "rms_at_best": float(np.median(best_rms)),
            "rms_at_zero": float(np.median(zero_rms))}
