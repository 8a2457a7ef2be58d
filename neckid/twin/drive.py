"""One motor drive: profile position, the identified motor, a quantised encoder.

:class:`DriveAxis` models ONE axis (thesis Section 6.1, Eq. 6.1); the virtual
neck's simulator uses three of them, and a simulated CANopen drive wraps one.
Per axis:

* a profile-position generator (CiA 402 profile position mode: target, profile
  velocity 0x6081 and acceleration 0x6083): a trapezoidal reference
  (theta_ref, omega_ref) that reaches the target with |omega| <= v_p and
  |d omega / dt| <= a_p;
* a position loop, omega_cmd = omega_ref + k_p (theta_ref - theta_enc), clipped
  to the drive's velocity limit; it acts on the quantised encoder, as the
  drive's does. :meth:`DriveAxis.set_position_controller` replaces generator
  and loop by an external position controller (the thesis's fractional-order
  PI of Eq. 6.4, say), which then maps (target, encoder position, dt) to the
  velocity command. ``DriveConfig.position_controller: fopi`` selects that
  controller from the twin config (:class:`neckid.control.PositionFOPI`, thesis
  Section 6.1: Eq. 6.4 on the plant of Eq. 6.1, which is this axis's motor);
* the identified motor: velocity loop 54.89 / (s + 54.89) and an integrator
  (Eq. 6.1, in rad and rad/s at the output shaft, so k_enc = 1);
* a current (torque) limit: the output torque J a + T_load (inertia plus the
  cable's load torque; positive theta winds the cable in against its tension)
  is limited to k_t i_max, which caps the acceleration and stalls a motor whose
  load exceeds it;
* an encoder of lines x 4 (quadrature) x gear counts per output turn
  (512 x 4 x 24 = 49152 for the final neck), read as whole counts; the velocity
  the drive reports is the count difference over ``velocity_window_s``.

The state is advanced with explicit Euler at the fixed step ``dt_s`` (1 ms; the
velocity pole gives 54.89 dt = 0.055, well inside stability), with plain floats:
one axis is far too small for numpy to pay off.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Callable

from neckid.errors import InputError
from neckid.twin.config import DriveConfig

__all__ = ["DriveAxis", "PositionController", "PROFILE_POSITION", "EXTERNAL_POSITION"]

#: ``controller(target_rad, encoder_position_rad, dt_s) -> velocity command rad/s``,
#: called once per step; it may keep state (an integrator) between calls.
PositionController = Callable[[float, float, float], float]

#: Mode names (:attr:`DriveAxis.mode`): the drive's own profile position (CiA 402
#: mode 1), or an external position controller feeding the velocity loop.
PROFILE_POSITION = "profile_position"
EXTERNAL_POSITION = "external_position"


class DriveAxis:
    """One drive and its motor; positions in rad at the output shaft.

    Args:
        config: the drive's parameters (shared by the three axes of a neck).
        seed: accepted so every simulated component is built the same way; the
            drive model has no random part, so it changes nothing.
        dt_s: the integration step, s.

    Reported values (what the real drive's objects give): :attr:`position_rad`
    (0x6064, whole encoder counts), :attr:`velocity_rad_s` (0x606C, counts over
    the window), :attr:`current_a` (0x6078), :attr:`encoder_counts`,
    :attr:`following_error_rad` (0x60F4, position demand minus actual). The true,
    unquantised state is :attr:`true_position_rad` / :attr:`true_velocity_rad_s`.
    """

    def __init__(self, config: DriveConfig, seed: int | None = None, *, dt_s: float = 1e-3) -> None:
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0.0):
            raise InputError(f"dt_s={dt_s!r}: must be a finite number > 0")
        self.config = config
        self.seed = seed
        self.dt_s = float(dt_s)
        self.cpr = config.counts_per_rad
        self._window_steps = max(1, round(config.velocity_window_s / self.dt_s))
        self._window_s = self._window_steps * self.dt_s
        self._controller: PositionController | None = None
        self._fopi = None
        #: The profile of profile position mode (0x6081, 0x6083): the config's until set.
        self.profile_velocity_rad_s = config.profile_velocity_rad_s
        self.profile_acceleration_rad_s2 = config.profile_acceleration_rad_s2
        self.reset()
        if config.position_controller == "fopi":
            # Same layer (control is pure numpy/scipy and never imports the twin); lazy so
            # a profile-position twin does not load it.
            from neckid.control.fopid import PositionFOPI

            self._fopi = PositionFOPI(velocity_max_rad_s=config.max_velocity_rad_s)
            self.set_position_controller(self._fopi.update)

    def reset(self) -> None:
        """Back to rest at 0 rad: motor, reference, target, encoder and current."""
        self.theta = 0.0        # true output angle, rad
        self.omega = 0.0        # true output speed, rad/s
        self.ref = 0.0          # profile reference (position demand), rad
        self.ref_v = 0.0        # its velocity, rad/s
        self.target = 0.0
        self.current = 0.0
        self.counts = 0
        if getattr(self, "_fopi", None) is not None:
            self._fopi.reset()  # the fractional memory and integral start again from rest
        self._hist = deque([0] * (self._window_steps + 1), maxlen=self._window_steps + 1)

    # -- commands ---------------------------------------------------------------------
    def set_target(self, target_rad: float) -> None:
        """A new position target, rad (profile position: the generator starts towards it
        from where its reference is, with the reference velocity it has)."""
        t = float(target_rad)
        if not math.isfinite(t):
            raise InputError(f"target_rad={t}: must be a finite number")
        self.target = t

    def set_profile(self, velocity_rad_s: float, acceleration_rad_s2: float) -> None:
        """Profile velocity and acceleration, rad/s and rad/s^2 (CiA 402 0x6081, 0x6083):
        the generator uses them from the next step, as a drive takes them with its next
        set-point."""
        v, a = float(velocity_rad_s), float(acceleration_rad_s2)
        if not (math.isfinite(v) and v > 0.0 and math.isfinite(a) and a > 0.0):
            raise InputError(f"profile {v} rad/s, {a} rad/s^2: both must be finite numbers > 0")
        self.profile_velocity_rad_s, self.profile_acceleration_rad_s2 = v, a

    def set_position_controller(self, controller: PositionController | None) -> None:
        """Replace profile position by ``controller`` (None: back to profile position).

        From the next step the velocity command is ``controller(target,
        encoder position, dt)`` (clipped to the velocity limit) instead of the
        profile reference plus the P loop; the reference then follows the
        target at once, so :attr:`following_error_rad` is the control error.
        """
        self._controller = controller
        self.ref, self.ref_v = (self.target, 0.0) if controller is not None else (
            self.counts / self.cpr, 0.0)

    @property
    def mode(self) -> str:
        """:data:`PROFILE_POSITION` or :data:`EXTERNAL_POSITION`."""
        return PROFILE_POSITION if self._controller is None else EXTERNAL_POSITION

    # -- time -------------------------------------------------------------------------
    def advance(self, duration_s: float, load_torque_n_m: float = 0.0) -> None:
        """Integrate for ``duration_s`` (whole steps) with the load torque held, N m."""
        if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s)
                and duration_s >= 0.0):
            raise InputError(f"duration_s={duration_s!r}: must be a finite number >= 0")
        self.run_steps(round(duration_s / self.dt_s), load_torque_n_m)

    def step(self, load_torque_n_m: float = 0.0) -> None:
        """One step of ``dt_s`` with the given load torque, N m."""
        self.run_steps(1, load_torque_n_m)

    def run_steps(self, n_steps: int, load_torque_n_m: float) -> None:
        """``n_steps`` steps with the load torque held (the simulator's inner loop)."""
        c = self.config
        dt, cpr = self.dt_s, self.cpr
        vp, ap = self.profile_velocity_rad_s, self.profile_acceleration_rad_s2
        vmax, kp, pole = c.max_velocity_rad_s, c.position_gain_1_s, c.velocity_pole_rad_s
        J, kt = c.inertia_kg_m2, c.torque_constant_n_m_a
        tmax = kt * c.current_limit_a
        load = float(load_torque_n_m)
        th, om, ref, rv, tg = self.theta, self.omega, self.ref, self.ref_v, self.target
        cnt, cur = self.counts, self.current
        ctrl = self._controller
        hist = self._hist
        adt = ap * dt
        for _ in range(n_steps):
            if ctrl is None:
                # Profile generator: accelerate towards the target, brake in time.
                d = tg - ref
                if d != 0.0 or rv != 0.0:
                    vd = math.copysign(min(vp, math.sqrt(2.0 * ap * abs(d))), d)
                    dv = vd - rv
                    if dv > adt:
                        dv = adt
                    elif dv < -adt:
                        dv = -adt
                    rv += dv
                    nxt = ref + rv * dt
                    if (tg - nxt) * d <= 0.0 or abs(d) < 1e-12:
                        ref, rv = tg, 0.0
                    else:
                        ref = nxt
                # Position loop on the quantised encoder.
                wc = rv + kp * (ref - cnt / cpr)
            else:
                ref = tg
                wc = float(ctrl(tg, cnt / cpr, dt))
            # Velocity loop, torque limit.
            if wc > vmax:
                wc = vmax
            elif wc < -vmax:
                wc = -vmax
            acc = pole * (wc - om)
            torque = J * acc + load
            if torque > tmax:
                torque = tmax
                acc = (tmax - load) / J
            elif torque < -tmax:
                torque = -tmax
                acc = (-tmax - load) / J
            cur = torque / kt
            om += acc * dt
            th += om * dt
            cnt = round(th * cpr)
            hist.append(cnt)
        self.theta, self.omega, self.ref, self.ref_v = th, om, ref, rv
        self.counts, self.current = cnt, cur

    def hold(self, load_torque_n_m: float) -> None:
        """An idle motor: the holding current of the load, no motion (the velocity
        window fills with the current count)."""
        self.current = float(load_torque_n_m) / self.config.torque_constant_n_m_a
        self._hist.extend([self.counts] * len(self._hist))

    # -- state ------------------------------------------------------------------------
    @property
    def target_reached(self) -> bool:
        """CiA 402 "target reached": the reference at the target, the encoder inside
        the position window and the motor slower than 1e-3 rad/s."""
        return (self.ref == self.target and self.ref_v == 0.0
                and abs(self.counts - self.target * self.cpr) <= self.config.position_window_counts
                and abs(self.omega) < 1e-3)

    @property
    def encoder_counts(self) -> int:
        return self.counts

    @property
    def position_rad(self) -> float:
        """The encoder position, rad (whole counts)."""
        return self.counts / self.cpr

    @property
    def velocity_rad_s(self) -> float:
        """The reported velocity: counts over the velocity window, rad/s."""
        return (self._hist[-1] - self._hist[0]) / (self.cpr * self._window_s)

    @property
    def current_a(self) -> float:
        return self.current

    @property
    def following_error_rad(self) -> float:
        """Position demand (the profile reference) minus the encoder position, rad."""
        return self.ref - self.counts / self.cpr

    @property
    def true_position_rad(self) -> float:
        return self.theta

    @property
    def true_velocity_rad_s(self) -> float:
        return self.omega
