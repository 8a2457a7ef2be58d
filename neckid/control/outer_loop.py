"""The outer IMU loop (thesis Figure 6.11, Section 6.4.1): a FOPI on the measured pose.

The IK alone leaves the error of its model (the neck is not the model it was
derived or trained on; a payload bends it further). The outer loop closes that
gap with the IMU: every ``period_s`` it compares the target pose with the pose
the IMU measures and corrects the pose *commanded to the IK* with a
fractional-order PI, C(s) = kp + ki s^-lambda. The thesis tuned it for a gain
crossover of 20 rad/s and a 45 deg phase margin: kp = 2.99, ki = 22.744,
lambda = 0.9 (its defaults here).

Coordinates. The error is taken in the tilt vector (alpha cos beta, alpha sin
beta), deg, one FOPI per component: unlike (alpha, beta) it is continuous
through zero inclination, where the orientation is undefined, and the wrap of
beta at 360 deg never enters a controller.

Safety. The loop never sends a motor angle of its own: each corrected pose goes
through the IK, so the IK's workspace and domain checks and
:func:`neckid.necks.limits.validate_motor_angles` see every target, as in an
open-loop run. A corrected pose the IK refuses is not sent; the previous one is
held and the refusal counted.

Limits. What bounds a correction is the IK's workspace, not a fixed angle: the
pose commanded to the IK stays within the workspace's inclination
(``geometry.workspace.inclination_max_deg``, a disc in tilt coordinates; thesis
Section 3.1: 40 deg), beyond which any IK refuses. A correction that lands
outside is scaled back onto the disc. Anti-windup is by tracking: whenever the
correction sent differs from the FOPIs' output (scaled back, or refused and
held), their integrals are set to give the one sent, so the loop winds up no
error it cannot act on, while the error's component along the edge still moves
the command along it, until the error is normal to the edge (the pose closest to
the target when the neck reaches what it is commanded, up to a gain). So a model
whose open-loop error is large is corrected as far as the workspace allows; a
fixed limit (``correction_max_deg``, None by default; the FOPIs' own
conditional integration) below that error leaves the pose short of its target
however long the loop runs.

Sequence per target: the IK's own motor angles are sent first (feed-forward);
the loop engages ``engage_after_s`` later (the IMU's filter lags by about 0.5 s,
so the error during the move is mostly the sensor's lag, not the model's), with
a bumpless start at zero correction. Closed loop, the pose is settled once the
error has stayed within ``settle_tolerance_deg`` for ``settle_hold_s``; the
reported pose is the mean over that hold window. ``timeout_s`` bounds the wait.

Open loop there is no reference but the pose itself, and the IMU's filter
approaches it exponentially (a first-order lag of ``imu_time_constant_s``, thesis
Section 6.2, Figure 5.4), so the last ``settle_hold_s`` of samples are read
through that model (``settle_method="fit"``, the default): once the drives report
rest (encoder velocities below ``rest_velocity_rad_s``) for the whole window, the
tilt is fitted per component as c + d exp(-t / tau) by least squares; the pose is
settled when the fit explains the window (every residual within
``settle_tolerance_deg``) and the lag left at the window's end, |d exp(-t_end /
tau)|, is within ``settle_tolerance_deg``; the reported pose is the fitted
asymptote c. The neck is quasi-static, so at rest its pose is constant and the
model is the filter's own; it needs no wait until the lag has died out, which a
model-free window (``settle_method="window"``: the window's spread within the
tolerance and the drift between its first and last quarters within a quarter of
it, the mean reported) needs, and it has no bias from that tail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from neckid.configio import Bool, FieldError, NonNegFloat, PosFloat, schema, validate_config
from neckid.control.fopid import FOPI
from neckid.errors import InputError
from neckid.kinematics.imu import pose_from_quaternion
from neckid.necks.limits import validate_motor_angles
from neckid.units import DEG2RAD, RAD2DEG

__all__ = [
    "THESIS_OUTER_LOOP",
    "OuterLoop",
    "OuterLoopConfig",
    "PoseRun",
    "load_outer_loop_config",
    "pose_from_tilt_deg",
    "tilt_from_pose_deg",
]

#: The thesis's outer-loop FOPI (Section 6.4.1): crossover 20 rad/s, phase margin 45 deg.
THESIS_OUTER_LOOP = {"kp": 2.99, "ki": 22.744, "lam": 0.9, "crossover_rad_s": 20.0}


@schema
class OuterLoopConfig:
    """The outer loop's gains, timing and settle criterion (YAML: an ``outer_loop:`` block).

    Gains default to the thesis's (Section 6.4.1). ``period_s`` is the loop's
    sample period (a whole number of the plant's steps: SYNC periods on the bus);
    ``enabled`` False runs the same sequence open loop (feed-forward only), which is
    how an evaluation without the outer loop measures the settled pose.
    ``correction_max_deg`` bounds each tilt component of the correction on top of
    the workspace (None: the workspace alone, see the module docstring).
    ``settle_method``, ``imu_time_constant_s`` and ``rest_velocity_rad_s`` select and
    parametrise the open-loop settle test (see the module docstring); at rest it reads
    the IMU every ``settle_sample_s`` (its 100 Hz; a plant that steps coarser, a
    longer SYNC period, is read every ``period_s``).
    """

    kp: NonNegFloat = THESIS_OUTER_LOOP["kp"]
    ki: NonNegFloat = THESIS_OUTER_LOOP["ki"]
    lam: PosFloat = THESIS_OUTER_LOOP["lam"]
    crossover_rad_s: PosFloat = THESIS_OUTER_LOOP["crossover_rad_s"]
    period_s: PosFloat = 0.05
    engage_after_s: NonNegFloat = 1.0
    correction_max_deg: PosFloat | None = None
    settle_tolerance_deg: PosFloat = 0.2
    settle_hold_s: PosFloat = 0.5
    timeout_s: PosFloat = 10.0
    enabled: Bool = True
    settle_method: Literal["fit", "window"] = "fit"
    imu_time_constant_s: PosFloat = 0.5
    rest_velocity_rad_s: PosFloat = 0.05
    settle_sample_s: PosFloat = 0.01

    def __post_init__(self) -> None:
        if not self.lam <= 1.0:
            raise FieldError("lam", self.lam, "must lie in (0, 1]")
        if self.settle_hold_s >= self.timeout_s:
            raise FieldError("settle_hold_s", self.settle_hold_s, f"must be below timeout_s = {self.timeout_s:g}")


def load_outer_loop_config(path) -> OuterLoopConfig:
    """An :class:`OuterLoopConfig` from a YAML file (its keys at the top level, or under ``outer_loop:``)."""
    from neckid.configio import load_yaml_config

    def build(data):
        if isinstance(data, dict) and set(data) == {"outer_loop"}:
            data = data["outer_loop"]
        return validate_config(OuterLoopConfig, data if data is not None else {})

    return load_yaml_config(path, build)


def tilt_from_pose_deg(inclination_deg, orientation_deg) -> np.ndarray:
    """The tilt vector (alpha cos beta, alpha sin beta), deg, shape (..., 2); a NaN
    orientation (zero inclination) gives (0, 0)."""
    a = np.asarray(inclination_deg, float)
    b = np.asarray(orientation_deg, float) * DEG2RAD
    b = np.where(np.isfinite(b) | (a != 0.0), b, 0.0)
    return np.stack([a * np.cos(b), a * np.sin(b)], axis=-1)


def pose_from_tilt_deg(tilt_deg) -> tuple[float, float]:
    """(inclination_deg, orientation_deg in [0, 360)) of a tilt vector, deg."""
    x, y = float(tilt_deg[0]), float(tilt_deg[1])
    return math.hypot(x, y), math.degrees(math.atan2(y, x)) % 360.0


@dataclass
class PoseRun:
    """One target's run: the trace (one row per loop period) and its outcome.

    ``time_s`` is the plant's clock; ``measured_deg`` / ``commanded_deg`` hold
    (inclination, orientation) of the IMU and of the pose sent to the IK.
    ``reached_*`` is the mean over the settle window (circular for the
    orientation); ``settling_time_s`` runs from the first command to the first
    sample of that window (NaN when the pose never settled before the timeout).
    """

    target_deg: tuple[float, float]
    time_s: np.ndarray
    measured_deg: np.ndarray
    commanded_deg: np.ndarray
    reached_inclination_deg: float
    reached_orientation_deg: float
    settled: bool
    settling_time_s: float
    refused_corrections: int
    outer_loop: bool
    extra: dict[str, Any] = field(default_factory=dict)


class OuterLoop:
    """Drive ``plant`` to target poses through ``ik``, corrected by the IMU (Figure 6.11).

    Args:
        ik: any IK with ``motor_angles(inclination_deg, orientation_deg, payload_kg)``
            (rad, (n, 3)) and ``geometry.limits``; ``check_domain`` is called when present.
        config: an :class:`OuterLoopConfig` (thesis gains by default).
        strict_domain: passed to the IK's ``check_domain`` for the target.
    """

    def __init__(self, ik, config: OuterLoopConfig | None = None, *, strict_domain: bool = False) -> None:
        self.ik = ik
        self.config = config or OuterLoopConfig()
        self.strict_domain = strict_domain

    def _motor_angles(self, inc_deg: float, ori_deg: float, payload_kg) -> np.ndarray:
        theta = self.ik.motor_angles(np.array([inc_deg]), np.array([ori_deg]),
                                     None if payload_kg is None else np.array([payload_kg]))
        return validate_motor_angles(theta, self.ik.geometry.limits)[0]

    def _moving(self, plant) -> bool:
        """The drives report motion (an encoder velocity above ``rest_velocity_rad_s``)."""
        return bool(np.abs(plant.read_encoders()[1]).max() > self.config.rest_velocity_rad_s)

    def move_to(self, plant, inclination_deg: float, orientation_deg: float,
                payload_kg: float | None = None) -> PoseRun:
        """Run one target on ``plant`` until it settles or ``timeout_s`` passes.

        Raises:
            InputError: the target itself is refused by the IK (nothing is sent).
        """
        cfg = self.config
        inc_t, ori_t = float(inclination_deg), float(orientation_deg)
        check = getattr(self.ik, "check_domain", None)
        if check is not None:
            check(np.array([inc_t]), np.array([ori_t]), None if payload_kg is None else np.array([payload_kg]),
                  strict=self.strict_domain)
        theta = self._motor_angles(inc_t, ori_t, payload_kg)  # refused: raises before anything moves
        r = tilt_from_pose_deg(inc_t, ori_t)
        plant.command(theta)
        t0 = float(plant.time_s)
        n_hold = max(1, round(cfg.settle_hold_s / cfg.period_s))
        n_max = math.ceil(cfg.timeout_s / cfg.period_s)
        n_engage = round(cfg.engage_after_s / cfg.period_s)
        ctrls = None
        u_sent = np.zeros(2)
        radius = _workspace_radius_deg(self.ik)
        cmd = (inc_t, ori_t)
        refused = 0
        times, meas, cmds, tilts = [], [], [], []
        settled_at = None
        fit = not cfg.enabled and cfg.settle_method == "fit"
        # The open-loop fit reads the IMU at settle_sample_s once the drives rest (its
        # samples, fit_t / fit_m; the window may start at rest_from), at period_s before.
        fit_t: list[float] = []
        fit_m: list[np.ndarray] = []
        rest_from = 0
        n_sub = max(1, round(cfg.period_s / cfg.settle_sample_s))
        n_win = max(3, round(cfg.settle_hold_s / (cfg.period_s / n_sub)))
        resting = False
        fit_settled = None
        for k in range(n_max):
            if fit and resting and n_sub > 1:
                t_before = float(plant.time_s)
                plant.advance(cfg.period_s / n_sub)
                if float(plant.time_s) <= t_before:
                    # The plant steps coarser than settle_sample_s (a longer SYNC period):
                    # read at the loop period instead.
                    n_sub, n_win = 1, n_hold
                    plant.advance(cfg.period_s)
                else:
                    for _ in range(n_sub - 1):
                        fit_t.append(float(plant.time_s))
                        fit_m.append(_read_tilt(plant)[1])
                        if self._moving(plant):
                            rest_from = len(fit_m)
                        plant.advance(cfg.period_s / n_sub)
            else:
                plant.advance(cfg.period_s)
            (m_inc, m_ori), m = _read_tilt(plant)
            e = r - m
            if cfg.enabled and k >= n_engage:
                if ctrls is None:  # bumpless: the first update returns zero correction
                    lim = math.inf if cfg.correction_max_deg is None else cfg.correction_max_deg
                    ctrls = [FOPI(cfg.kp, cfg.ki, cfg.lam, cfg.period_s, u_min=-lim, u_max=lim,
                                  omega_rad_s=min(cfg.crossover_rad_s, 0.5 * math.pi / cfg.period_s))
                             for _ in range(2)]
                    for c, ek in zip(ctrls, e):
                        c.start(float(ek), 0.0)
                u, limited = _correct(ctrls, e, r, radius)
                want = pose_from_tilt_deg(r + u)
                try:
                    th = self._motor_angles(want[0], want[1], payload_kg)
                except InputError:
                    # refused by the IK (its domain, the motor limits): hold the last pose
                    refused += 1
                    u, limited = u_sent, True
                else:
                    plant.command(th)
                    cmd = want
                if limited:
                    _track(ctrls, e, u)
                u_sent = u
            times.append(float(plant.time_s))
            meas.append((m_inc, m_ori))
            cmds.append(cmd)
            tilts.append(m)
            if fit:
                fit_t.append(times[-1])
                fit_m.append(m)
                resting = not self._moving(plant)
                if not resting:
                    rest_from = len(fit_m)  # the window may only start after the motion
                if len(fit_m) - n_win >= rest_from:
                    asymptote, ok = _fit_settled(np.asarray(fit_t[-n_win:]), np.asarray(fit_m[-n_win:]),
                                                 cfg.imu_time_constant_s, cfg.settle_tolerance_deg)
                    if ok:
                        fit_settled = (asymptote, fit_t[-n_win])
                        settled_at = int(np.searchsorted(times, fit_t[-n_win] - 1e-9))
                        break
            elif len(tilts) >= n_hold and (not cfg.enabled or k >= n_engage):
                window = np.asarray(tilts[-n_hold:])
                if cfg.enabled:
                    ok = np.hypot(*(window - r).T).max() <= cfg.settle_tolerance_deg
                else:
                    # Model-free: the pose must stay near its mean AND have stopped drifting
                    # (the IMU's lag approaches the pose exponentially, so a spread test
                    # alone would stop short of it).
                    q = max(1, n_hold // 4)
                    drift = np.hypot(*(window[-q:].mean(axis=0) - window[:q].mean(axis=0)))
                    ok = (np.hypot(*(window - window.mean(axis=0)).T).max() <= cfg.settle_tolerance_deg
                          and drift <= cfg.settle_tolerance_deg / 4.0)
                if ok:
                    settled_at = len(tilts) - n_hold
                    break
        meas_a = np.asarray(meas)
        if settled_at is None:
            window = slice(len(tilts) - n_hold, len(tilts))
            settling = float("nan")
        else:
            window = slice(settled_at, settled_at + n_hold)
            settling = times[settled_at] - t0  # the first sample of the settled window
        if fit_settled is not None:
            reached = pose_from_tilt_deg(fit_settled[0])
            settling = fit_settled[1] - t0
        else:
            reached = pose_from_tilt_deg(np.asarray(tilts[window]).mean(axis=0))
        return PoseRun(target_deg=(inc_t, ori_t), time_s=np.asarray(times), measured_deg=meas_a,
                       commanded_deg=np.asarray(cmds), reached_inclination_deg=reached[0],
                       reached_orientation_deg=reached[1], settled=settled_at is not None,
                       settling_time_s=settling, refused_corrections=refused, outer_loop=cfg.enabled)


def _workspace_radius_deg(ik) -> float:
    """The largest inclination the IK takes (its geometry's workspace), deg; inf if it names none."""
    ws = getattr(getattr(ik, "geometry", None), "workspace", None)
    return float(getattr(ws, "inclination_max_deg", math.inf))


def _correct(ctrls, e, r, radius: float) -> tuple[np.ndarray, bool]:
    """One FOPI step per tilt component; the commanded tilt r + u scaled back onto the
    workspace disc of ``radius`` when it lands outside.

    Returns:
        (u, limited): the correction (2,), deg, and whether it was scaled back (then
        :func:`_track` makes the integrators take it up).
    """
    u = np.array([c.update(float(ei)) for c, ei in zip(ctrls, e)])
    cmd = r + u
    norm = float(np.hypot(*cmd))
    if norm <= radius:
        return u, False
    return cmd * (radius * (1.0 - 1e-12) / norm) - r, True  # just inside: the IK's bound is inclusive


def _track(ctrls, e, u) -> None:
    """Anti-windup by tracking: each FOPI's integral is set so that its output is the
    correction actually sent, ``u`` (a limited or a refused one).

    Only the part of a step that moved the command is kept, so the loop integrates no
    error it cannot act on, yet a correction pressed against the workspace's edge still
    slides along it (the component of the error along the edge moves the command),
    where two per-component limits would lock it in place.
    """
    for c, ei, ui in zip(ctrls, e, u):
        if c.ki > 0.0:
            c.integrator.x = (float(ui) - c.kp * float(ei)) / c.ki
        c.output = float(ui)


def _read_tilt(plant) -> tuple[tuple[float, float], np.ndarray]:
    """The IMU's pose now: ((inclination, orientation), tilt vector (2,)), deg."""
    a, b = pose_from_quaternion(plant.read_imu().quaternion_xyzw)
    m_inc, m_ori = float(a) * RAD2DEG, float(b) * RAD2DEG
    return (m_inc, m_ori), tilt_from_pose_deg(m_inc, m_ori)


def _fit_settled(times_s: np.ndarray, tilts_deg: np.ndarray, tau_s: float,
                 tolerance_deg: float) -> tuple[np.ndarray, bool]:
    """The open-loop settle test on a window at rest (see the module docstring).

    Least squares of tilts (n, 2) = c + d exp(-(t - t_0) / tau) per component.

    Returns:
        (c, ok): the fitted asymptote (2,), deg, and whether the fit explains the
        window (every residual within ``tolerance_deg``) and the lag left at the
        window's end is within ``tolerance_deg``.
    """
    e = np.exp(-(times_s - times_s[0]) / tau_s)
    X = np.column_stack([np.ones_like(e), e])
    coef, *_ = np.linalg.lstsq(X, tilts_deg, rcond=None)
    residual = np.hypot(*(tilts_deg - X @ coef).T).max()
    lag = float(np.hypot(*(coef[1] * e[-1])))
    return coef[0], bool(residual <= tolerance_deg and lag <= tolerance_deg)
