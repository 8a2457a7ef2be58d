"""The three motor drives: profile position, the identified motor, quantised encoders.

Per motor (thesis Section 6.1, Eq. 6.1; reference sections 9 and 10):

* a profile-position generator (CiA 402 profile position mode: target, profile
  velocity 0x6081 and acceleration 0x6083): a trapezoidal reference
  (theta_ref, omega_ref) that reaches the target with |omega| <= v_p and
  |d omega / dt| <= a_p;
* a position loop, omega_cmd = omega_ref + k_p (theta_ref - theta_enc), clipped
  to the drive's velocity limit; it acts on the quantised encoder, as the
  drive's does;
* the identified motor: velocity loop 54.89 / (s + 54.89) and an integrator
  (Eq. 6.1, in rad and rad/s at the output shaft, so k_enc = 1);
* a current (torque) limit: the output torque J a + T r (inertia plus the cable's
  load torque; positive theta winds the cable in against its tension) is
  limited to k_t i_max, which caps the acceleration and stalls a motor whose
  cable load exceeds it;
* an encoder of lines x 4 (quadrature) x gear counts per output turn
  (512 x 4 x 24 = 49152 for the final neck), read as whole counts; the velocity
  the drive reports is the count difference over ``velocity_window_s``.

The state is advanced with explicit Euler at the simulator's step (1 ms; the
velocity pole gives 54.89 dt = 0.055, well inside stability). Each motor is
integrated with plain floats: three motors are too few for numpy to pay off.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from neckid.twin.config import DriveConfig

__all__ = ["Drives"]


class Drives:
    """Three drives with a shared config; positions in rad at the output shaft."""

    def __init__(self, config: DriveConfig, winch_radii_m: np.ndarray, dt_s: float) -> None:
        self.config = config
        self.dt = float(dt_s)
        self.r = [float(x) for x in winch_radii_m]
        self.cpr = config.counts_per_rad
        self.theta = [0.0, 0.0, 0.0]        # true output angle
        self.omega = [0.0, 0.0, 0.0]
        self.ref = [0.0, 0.0, 0.0]          # profile reference
        self.ref_v = [0.0, 0.0, 0.0]
        self.target = [0.0, 0.0, 0.0]
        self.current = [0.0, 0.0, 0.0]
        self.counts = [0, 0, 0]
        w = max(1, round(config.velocity_window_s / self.dt))
        self._hist = deque([(0, 0, 0)] * (w + 1), maxlen=w + 1)
        self._window = w * self.dt

    def set_targets(self, targets: np.ndarray) -> None:
        self.target = [float(x) for x in targets]

    @property
    def idle(self) -> bool:
        """Target reached: every reference at its target, every encoder inside the
        position window and every motor slower than 1e-3 rad/s (CiA 402 "target
        reached"); an idle drive holds its motor where it is."""
        win = self.config.position_window_counts
        return all(self.ref[i] == self.target[i] and self.ref_v[i] == 0.0
                   and abs(self.counts[i] - self.target[i] * self.cpr) <= win
                   and abs(self.omega[i]) < 1e-3
                   for i in range(3))

    def step(self, n_steps: int, tensions_n: np.ndarray, record_every: int = 0) -> list:
        """Advance ``n_steps`` steps with the cable tensions held; returns the true
        angles every ``record_every`` steps (after the step), as a list of tuples."""
        c = self.config
        dt, cpr = self.dt, self.cpr
        vp, ap = c.profile_velocity_rad_s, c.profile_acceleration_rad_s2
        vmax, kp, pole = c.max_velocity_rad_s, c.position_gain_1_s, c.velocity_pole_rad_s
        J, kt, imax = c.inertia_kg_m2, c.torque_constant_n_m_a, c.current_limit_a
        tmax = kt * imax
        load = [float(tensions_n[i]) * self.r[i] for i in range(3)]
        th, om, ref, rv, tg = self.theta, self.omega, self.ref, self.ref_v, self.target
        cnt, cur = self.counts, self.current
        hist = self._hist
        out = []
        adt = ap * dt
        for s in range(1, n_steps + 1):
            for i in range(3):
                # Profile generator: accelerate towards the target, brake in time.
                d = tg[i] - ref[i]
                if d != 0.0 or rv[i] != 0.0:
                    vd = math.copysign(min(vp, math.sqrt(2.0 * ap * abs(d))), d)
                    dv = vd - rv[i]
                    if dv > adt:
                        dv = adt
                    elif dv < -adt:
                        dv = -adt
                    rv[i] += dv
                    nxt = ref[i] + rv[i] * dt
                    if (tg[i] - nxt) * d <= 0.0 or abs(d) < 1e-12:
                        ref[i], rv[i] = tg[i], 0.0
                    else:
                        ref[i] = nxt
                # Position loop on the quantised encoder, velocity loop, torque limit.
                wc = rv[i] + kp * (ref[i] - cnt[i] / cpr)
                if wc > vmax:
                    wc = vmax
                elif wc < -vmax:
                    wc = -vmax
                acc = pole * (wc - om[i])
                torque = J * acc + load[i]
                if torque > tmax:
                    torque = tmax
                    acc = (tmax - load[i]) / J
                elif torque < -tmax:
                    torque = -tmax
                    acc = (-tmax - load[i]) / J
                cur[i] = torque / kt
                om[i] += acc * dt
                th[i] += om[i] * dt
                cnt[i] = round(th[i] * cpr)
            hist.append((cnt[0], cnt[1], cnt[2]))
            if record_every and s % record_every == 0:
                out.append((th[0], th[1], th[2]))
        return out

    def hold(self, tensions_n: np.ndarray) -> None:
        """Update the holding current of idle motors (no motion)."""
        kt = self.config.torque_constant_n_m_a
        for i in range(3):
            self.current[i] = float(tensions_n[i]) * self.r[i] / kt
        last = (self.counts[0], self.counts[1], self.counts[2])
        self._hist.extend([last] * len(self._hist))

    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position rad, velocity rad/s, current A) as the drive reports them."""
        cpr = self.cpr
        first, last = self._hist[0], self._hist[-1]
        pos = np.array(last, float) / cpr
        vel = (np.array(last, float) - np.array(first, float)) / (cpr * self._window)
        return pos, vel, np.array(self.current, float)
