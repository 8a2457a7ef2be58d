"""Time-stepped simulation of the virtual neck: drives, cables, quasi-static neck, IMU.

The drives (:mod:`neckid.twin.drive`) run at the fixed step ``dt_s`` (1 kHz by
default). The neck itself is quasi-static: its settling time is that of the soft
link's elastic response, far below the drives' and the IMU filter's, so instead
of integrating its dynamics the simulator re-solves the statics
(:func:`neckid.twin.statics.settle`, warm-started from the last solution) at
``statics_rate_hz`` (100 Hz) while a motor moves by more than
``resolve_tolerance_rad``, and holds the last solution while the motors rest.

The work is done in chunks of ``chunk_s`` (0.5 s): the drives step through the
chunk with the cable load torque of the last solved statics (a lag of at most one
chunk in the load the current limit sees), then all the statics instants of the
chunk are solved in one batch and the IMU samples its instants from them (zero
order hold). When the drives are idle the chunk is skipped in closed form.

The statics and the IMU samples are solved when they are read (:meth:`read_imu`,
:attr:`state`, :meth:`true_pose`, a new command ...), or once a chunk's worth is
due: nothing the drives do depends on them inside a move (their load is the
interpolation of :meth:`_load`), so a caller that advances in small steps (the
simulated drives, one SYNC period at a time) gets one batch per read instead of
one solve per step, and the same numbers. :meth:`imu_time_s` gives the newest
sample's time stamp without solving anything (what a watchdog needs).

Friction and hysteresis of the cable path: a play operator of width ``play_m``
per cable between the winch and the cable, theta_eff follows theta once the
difference exceeds half the band (in cable length), so a cable reached from
winding in ends a little longer than the same angle reached by paying out.

Head dynamics (opt-in, ``dynamics.enabled``; :mod:`neckid.twin.dynamics`): the
equilibrium directions the IMU samples pass first through the head's rocking, a
second-order lag whose natural frequency sqrt(K / I) is probed from the statics
at each command's target (:meth:`_update_head`); the samples drawn ahead and
rolled back carry its state. Off, the code path and the numbers are the
quasi-static twin's.

Seeds: the IMU noise comes from ``numpy.random.default_rng([seed, 1])``, the
manufacturing offsets from ``[seed, 0]`` (see :class:`~neckid.twin.neck.VirtualNeck`).
"""

from __future__ import annotations

import bisect
import copy
import math
from collections import deque
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError
from neckid.necks.limits import validate_motor_angles
from neckid.twin.drive import DriveAxis
from neckid.twin.dynamics import HeadDynamics, head_inertia, natural_frequency_rad_s, tilt_stiffness
from neckid.twin.imu import ImuModel, ImuSample
from neckid.twin.statics import SettleResult, check_tensions, validate_payload

__all__ = ["NeckSimulator"]

_IMU_AHEAD = 50  # IMU samples drawn ahead while the pose holds (0.5 s at 100 Hz)
#: The largest motor step of the statics' continuation along a move, rad (see
#: NeckSimulator._target_statics): small against the 1 to 2 rad of a big move.
_CONTINUATION_STEP_RAD = 0.1


class _Warm(NamedTuple):
    base_force_n: np.ndarray
    base_moment_n_m: np.ndarray


class NeckSimulator:
    """A running virtual neck (use :meth:`VirtualNeck.simulator` to make one).

    It is a :class:`neckid.plant.Plant` (``time_s``, ``command``, ``advance``,
    ``read_encoders``, ``read_imu``), a :class:`neckid.plant.PayloadSettable`
    (``set_payload``: only a simulator can change its head) and a
    :class:`neckid.plant.SampledPlant` (``advance_sampled``), so the recorder,
    the deployment and the evaluation drive it exactly like the neck on its
    bus. Its three motors are three :class:`neckid.twin.drive.DriveAxis`
    (:attr:`axes`).
    """

    def __init__(self, neck, payload_kg: float = 0.0, dt_s: float | None = None) -> None:
        cfg = neck.config
        self.neck = neck
        self.config = cfg
        dt = cfg.simulation.dt_s if dt_s is None else dt_s
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt <= 0.01):
            raise InputError(f"dt_s={dt!r}: must be in (0, 0.01] s")
        self.dt_s = float(dt)
        self._rng = np.random.default_rng([neck.seed, 1])
        # One drive model per motor (the same object a simulated CANopen drive wraps).
        self.axes = tuple(DriveAxis(cfg.drive, neck.seed, dt_s=self.dt_s) for _ in range(3))
        self._winch_r = [float(x) for x in neck.built.winch_radii_m]
        self.imu = ImuModel(cfg.imu, self._rng)
        self._limits = neck.geometry.limits
        self._payload = float(validate_payload(payload_kg, 1, self._limits.payload_max_kg)[0])
        self._step = 0
        self._imu_k = 0
        self._statics_every = max(1, round(1.0 / (cfg.simulation.statics_rate_hz * self.dt_s)))
        self._half_play = 0.5 * cfg.cables.play_m / neck.built.winch_radii_m  # rad, per cable
        self._theta_eff = np.zeros(3)
        self._state = self._solve(np.zeros((1, 3)), np.zeros((1, 3)), None, check=True)
        self._solved_eff = self._theta_eff.copy()
        self._imu_ahead: dict | None = None  # IMU samples drawn ahead at rest, see _emit_imu_until
        self._held_dir: tuple | None = None  # (state, its sensed direction), see _emit_held
        # The head's rocking (None: the quasi-static twin); _head_at is the (tilt vector,
        # payload) its stiffness was probed at.
        self._head = None
        self._head_at: tuple | None = None
        if cfg.dynamics.enabled:
            self._head = HeadDynamics(cfg.dynamics, 1.0 / cfg.imu.rate_hz)
            self._update_head(np.zeros(3), self._state, self._payload)
        self._emit_imu_until(0)
        self._pending: list[ImuSample] = []
        self._move = None
        self._lead = None  # (index, start angle, travel) of the motor that moves most, see _set_move
        # Statics instants recorded but not yet solved (see the module docstring): each
        # (angles (k, 3), play offsets (k, 3), warm start or None for "the latest state",
        # steps (k,)); _emitted is the step up to which the IMU has sampled.
        self._due: list[tuple] = []
        self._due_count = 0
        self._emitted = 0
        self._solved_ahead: dict[int, tuple] = {}  # step -> (inputs, solution), see _ahead_rows

    # -- properties -------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self._step * self.dt_s

    @property
    def imu_rate_hz(self) -> float:
        return self.config.imu.rate_hz

    @property
    def payload_kg(self) -> float:
        return self._payload

    @property
    def state(self) -> SettleResult:
        """The current settled statics (batch of one)."""
        self._flush()
        return self._state

    # -- statics ----------------------------------------------------------------------
    def _solve(self, theta_rad: np.ndarray, offsets: np.ndarray, warm, check: bool,
               payload: float | None = None) -> SettleResult:
        p = self._payload if payload is None else payload
        ws = None
        if isinstance(warm, _Warm):
            ws = (warm.base_force_n, warm.base_moment_n_m)
        elif warm is not None:
            n = theta_rad.shape[0]
            ws = (np.broadcast_to(warm.base_force_n[-1:], (n, 3)),
                  np.broadcast_to(warm.base_moment_n_m[-1:], (n, 3)))
        # The motors' own angles (or a command validated before): a motor a fault found
        # past the position limit is still simulated there (the drives' software limit
        # stops it, neckid.hardware.simulated).
        return self.neck.settle(theta_rad, np.full(theta_rad.shape[0], p), warm_start=ws,
                                check_tension=check, free_length_offsets_m=offsets, within_limits=False)

    def _warm(self, theta_rad: np.ndarray):
        """Warm start for the statics at angles (n, 3): the base wrench interpolated
        between the solutions at the start and at the target of the current move
        (None: the latest solved state, known only once the statics before are solved)."""
        if self._lead is None:
            return None
        s0, s1 = self._move[2], self._move[3]
        j, th0_j, d_j = self._lead
        f = np.clip((theta_rad[:, j] - th0_j) / d_j, 0.0, 1.0)[:, None]
        force = (1 - f) * s0.base_force_n[-1] + f * s1.base_force_n[-1]
        moment = (1 - f) * s0.base_moment_n_m[-1] + f * s1.base_moment_n_m[-1]
        return _Warm(force, moment)

    def _load(self) -> np.ndarray:
        """Cable tensions (3,) the drives hold now: during a move, the equilibrium
        tensions at its start and at its target interpolated by the progress of the
        motor that moves most (the statics are nearly linear along a move); the last
        solved tensions otherwise."""
        if self._lead is not None:
            j, th0_j, d_j = self._lead
            s0, s1 = self._move[2], self._move[3]
            f = min(max((self.axes[j].theta - th0_j) / d_j, 0.0), 1.0)
            return (1.0 - f) * s0.tensions_n[-1] + f * s1.tensions_n[-1]
        self._flush()
        return self._state.tensions_n[-1]

    def _offsets(self, theta_rad: np.ndarray) -> np.ndarray:
        """Free-length offsets of the cable-path play for a sequence of angles (n, 3)."""
        out = np.empty_like(theta_rad)
        eff = self._theta_eff
        h = self._half_play
        r = self.neck.built.winch_radii_m
        for k in range(theta_rad.shape[0]):
            # np.clip's value, without its dispatch (a few microseconds, every SYNC period)
            eff = np.minimum(np.maximum(eff, theta_rad[k] - h), theta_rad[k] + h)
            out[k] = r * (theta_rad[k] - eff)
        self._theta_eff = eff
        return out

    # -- commands ---------------------------------------------------------------------
    def command(self, motor_targets_rad: ArrayLike) -> None:
        """Set the three drives' profile-position targets, rad.

        Raises:
            InputError: NaN/inf, beyond the neck's position limit
                (``geometry.limits``), a target whose settled
                statics would stretch a cable past its limit, or whose holding
                torque exceeds the drive's current limit. Nothing moves then.
        """
        th = validate_motor_angles(motor_targets_rad, self._limits)
        if th.shape[0] != 1:
            raise InputError(f"motor targets: expected 3 numbers, got shape {np.shape(motor_targets_rad)}")
        self._flush()  # the move starts from the state solved up to now
        self._solved_ahead.clear()
        res = self._target_statics(th)
        dc = self.config.drive
        torque = res.tensions_n[0] * self.neck.built.winch_radii_m
        tmax = dc.torque_constant_n_m_a * dc.current_limit_a
        if (torque > tmax).any():
            j = int(np.argmax(torque))
            raise InputError(
                f"motor target {j + 1} = {float(th[0, j])!r} rad: holding it needs {torque[j]:.3f} N m, "
                f"above the drive's torque limit of {tmax:.3f} N m"
            )
        if self._head is not None:
            self._update_head(th[0], res, self._payload)
        for axis, target in zip(self.axes, th[0]):
            axis.set_target(float(target))
        # Warm starts along the move: interpolate the base wrench between here and there.
        self._set_move((self.true_motor_angles(), th[0].copy(), self._state, res))

    def _set_move(self, move: tuple) -> None:
        """The current move (start angles, target angles, start and target statics) and
        its lead motor, the one that moves most (None when no motor moves), which
        :meth:`_load` and :meth:`_warm` interpolate along; found once per move."""
        self._move = move
        d = move[1] - move[0]
        j = int(np.argmax(np.abs(d)))
        self._lead = (j, move[0][j], d[j]) if abs(d[j]) >= 1e-9 else None

    def _target_statics(self, th: np.ndarray) -> SettleResult:
        """The equilibrium a move to motor angles ``th`` (1, 3) ends in, its tensions checked.

        Solved cold (from the CC guess: the current state can be far from the target,
        and a Newton started there may settle on a spurious equilibrium) and warm from
        the current state. Where the two differ, one of them is another branch of the
        statics (a heavy head near the fold: at 1 kg the CC guess for (0.572, -0.706,
        1.911) rad converges to a neck folded over to 138 deg hanging from cable 2 at
        64 N, the current state to 17.2 deg with the cables slack), and the one the
        neck reaches is decided by following the motors' path: the statics continued
        from the current angles to the target in steps of at most
        :data:`_CONTINUATION_STEP_RAD`, each warm-started from the last. Where they
        agree the cold solution is kept, so nothing else moves. The warm solve is
        only tried when the cold solution is suspect (a tension past the limit, or an
        inclination past the neck's workspace, as the folded branch is): a cold
        solution within both is kept as it stands, as before the continuation existed;
        the second solve on every command made the evaluation about 1.5x slower.

        Raises:
            InputError: a settled tension past ``cables.max_tension_n``.
        """
        zero = np.zeros((1, 3))
        res = self._solve(th, zero, None, check=False)
        max_inc_rad = self.neck.geometry.workspace.inclination_max_deg * math.pi / 180.0
        if (float(res.tensions_n.max()) <= self.config.cables.max_tension_n
                and float(res.inclination_rad[-1]) <= max_inc_rad):
            return res
        alt = self._solve(th, zero, self._state, check=False)
        if not (np.allclose(res.position_m, alt.position_m, rtol=0.0, atol=1e-6)
                and np.allclose(res.rotation, alt.rotation, rtol=0.0, atol=1e-6)):
            start = self.true_motor_angles()
            n = max(1, int(math.ceil(float(np.abs(th[0] - start).max()) / _CONTINUATION_STEP_RAD)))
            res = self._state
            for f in np.linspace(0.0, 1.0, n + 1)[1:]:
                res = self._solve((start + f * (th[0] - start))[None, :], zero, res, check=False)
        check_tensions(th, res.tensions_n, self.config.cables.max_tension_n)
        return res

    def set_payload(self, kg: float) -> None:
        """Change the payload (kg) now; the neck re-settles at once (quasi-static)."""
        p = float(validate_payload(kg, 1, self._limits.payload_max_kg)[0])
        self._flush()
        self._solved_ahead.clear()
        th = self.true_motor_angles()[None, :]
        off = self.neck.built.winch_radii_m * (th[0] - self._theta_eff)
        self._state = self._solve(th, off[None, :], self._state, check=True, payload=p)
        self._payload = p
        if self._head is not None:
            self._update_head(th[0], self._state, p)

    def _update_head(self, theta_rad: np.ndarray, target: SettleResult, payload: float) -> None:
        """Probe the stiffness at a move's target equilibrium (motor angles (3,)) and set the
        head's natural frequency, when the target's tilt vector moved more than
        ``dynamics.update_deg`` from where it was probed or the payload changed."""
        a = float(target.inclination_rad[-1])
        b = float(np.nan_to_num(target.orientation_rad[-1]))
        tilt = np.array([a * math.cos(b), a * math.sin(b)])
        if self._head_at is not None:
            t0, p0 = self._head_at
            if p0 == payload and np.hypot(*(tilt - t0)) <= self.config.dynamics.update_deg * math.pi / 180.0:
                return
        k = tilt_stiffness(self.neck, theta_rad, payload, target)
        self._head_at = (tilt, payload)
        self._drop_imu_ahead()  # samples drawn ahead used the old frequency
        self._head.set_omega(natural_frequency_rad_s(k, head_inertia(self.neck, payload)))

    # -- time -------------------------------------------------------------------------
    def advance(self, duration_s: float) -> None:
        """Integrate for ``duration_s`` (rounded to whole steps)."""
        self._advance(self._steps_of("duration_s", duration_s), 0)

    def advance_sampled(self, duration_s: float, period_s: float) -> list[tuple]:
        """Integrate for ``duration_s`` and read the sensors every ``period_s``.

        The same integration as :meth:`advance`, but the statics of the whole span
        are solved in chunk-sized batches instead of once per call, which is what
        makes recording at 50 Hz fast (a recorder calling :meth:`advance` per
        sample solves a batch of two states each time).

        Returns:
            One tuple per sample instant: (time_s, encoder position rad (3,),
            velocity rad/s (3,), current A (3,), the latest IMU sample), exactly
            what :meth:`read_encoders` and :meth:`read_imu` would return there.
        """
        every = self._steps_of("period_s", period_s)
        if every < 1:
            raise InputError(f"period_s={period_s!r}: must be at least one step ({self.dt_s} s)")
        self._flush()
        return self._advance(self._steps_of("duration_s", duration_s), every)

    def _steps_of(self, name: str, value: float) -> int:
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise InputError(f"{name}={value!r}: must be a finite number >= 0")
        return round(value / self.dt_s)

    def _advance(self, total: int, sample_every: int) -> list[tuple]:
        chunk = max(1, round(self.config.simulation.chunk_s / self.dt_s))
        tol = self.config.simulation.resolve_tolerance_rad
        origin = self._step
        readings: list[tuple] = []   # (step, pos, vel, current)
        self._imu_log = [self.imu.last]  # the IMU samples of this span, for _imu_at
        done = 0
        while done < total:
            steps = min(chunk, total - done)
            start = self._step
            end = start + steps
            samples = ([] if not sample_every else
                       list(range(origin + sample_every * (-(-(start + 1 - origin) // sample_every)),
                                  end + 1, sample_every)))
            if self._idle():
                self._hold(self._load())
                if samples:
                    pos, vel, cur = self.read_encoders()
                    readings.extend((k, pos, vel, cur) for k in samples)
                self._step = end
            else:
                every = self._statics_every
                statics = set(range(start + every, end + 1, every)) | {end}
                rec, rec_steps = [], []
                at = start
                for b in sorted(statics | set(samples)):
                    # The load the drives feel during a move: the equilibrium tensions
                    # interpolated along the move (see _load), refreshed at every
                    # statics and sample instant. Idle drives hold. Both are decided
                    # at these instants, so the drive run is the same however
                    # advance() is called.
                    if self._idle():
                        self._hold(self._load())
                    else:
                        load = self._load()
                        for i, axis in enumerate(self.axes):
                            axis.run_steps(b - at, float(load[i]) * self._winch_r[i])
                    at = b
                    if b in statics:
                        rec.append(tuple(axis.theta for axis in self.axes))
                        rec_steps.append(b)
                    if sample_every and b in samples:
                        readings.append((b, *self.read_encoders()))
                theta_rad = np.array(rec)
                offsets = self._offsets(theta_rad)
                eff = theta_rad - offsets / self.neck.built.winch_radii_m
                if np.abs(eff - self._solved_eff).max() > tol:
                    # Solved when read (_flush): the decision and the warm start are this chunk's.
                    self._solved_eff = eff[-1].copy()
                    self._due.append((theta_rad, offsets, self._warm(theta_rad), np.array(rec_steps)))
                    self._due_count += len(rec_steps)
                self._step = end
            if self._due_count >= chunk // self._statics_every or self._step - self._emitted >= chunk:
                self._flush()  # at most a chunk's worth waits
            done += steps
        if not sample_every:
            return []
        self._flush()
        return [(k * self.dt_s, pos, vel, cur, self._imu_at(k * self.dt_s))
                for k, pos, vel, cur in readings]

    def _flush(self) -> None:
        """Solve the statics instants due and sample the IMU up to now (see the module
        docstring). Instants solved ahead (:meth:`_ahead_rows`) with exactly these
        inputs are taken from there; the others are solved in batches as large as
        their warm starts allow (an instant warm-started from the latest state waits
        for the solution before it)."""
        due, self._due, self._due_count = self._due, [], 0
        before = self._state
        rows = []  # (step, angles (3,), play offsets (3,), warm (force, moment) or None)
        for theta, offsets, warm, steps in due:
            for i, step in enumerate(steps):
                rows.append((int(step), theta[i], offsets[i], None if warm is None else
                             (warm.base_force_n[i], warm.base_moment_n_m[i])))
        solved: list[SettleResult | None] = [None] * len(rows)
        for k, (step, *inputs) in enumerate(rows):
            hit = self._solved_ahead.pop(step, None)
            if hit is not None and inputs[2] is not None and all(
                    np.array_equal(a, b) for a, b in zip(hit[0], (inputs[0], inputs[1], *inputs[2]))):
                solved[k] = hit[1]
        k = 0
        while k < len(rows):
            if solved[k] is not None:
                k += 1
                continue
            batch = [k]
            while (batch[-1] + 1 < len(rows) and solved[batch[-1] + 1] is None
                   and rows[batch[-1] + 1][3] is not None):
                batch.append(batch[-1] + 1)
            last = solved[k - 1] if k > 0 else before
            warm = [rows[i][3] or (last.base_force_n[-1], last.base_moment_n_m[-1]) for i in batch]
            ahead = self._ahead_rows() if rows[batch[-1]][3] is not None else []
            theta = np.array([rows[i][1] for i in batch] + [a[1] for a in ahead])
            offsets = np.array([rows[i][2] for i in batch] + [a[2] for a in ahead])
            res = self._solve(theta, offsets, _Warm(np.array([w[0] for w in warm] + [a[3][0] for a in ahead]),
                                                    np.array([w[1] for w in warm] + [a[3][1] for a in ahead])),
                              check=False)
            for n, i in enumerate(batch + [None] * len(ahead)):
                row = SettleResult(*(None if f is None else f[n:n + 1] for f in res))
                if i is not None:
                    solved[i] = row
                else:
                    a = ahead[n - len(batch)]
                    self._solved_ahead[a[0]] = ((a[1], a[2], *a[3]), row)
            k = batch[-1] + 1
        if rows:
            self._state = solved[-1]
            self._emit_imu_until(self._step, np.array([r[0] for r in rows]),
                                 np.concatenate([r.rotation for r in solved]), before)
        else:
            self._emit_imu_until(self._step)
        self._emitted = self._step

    def _ahead_rows(self) -> list[tuple]:
        """The statics instants of the rest of the current move, from now: what the
        drives will do if no new command comes (a copy of them runs ahead, as
        :meth:`_advance` would run them, one statics period at a time), with the play
        offsets and warm starts :meth:`_advance` would record. Solving them in the
        batch of the instants due makes one solve per move instead of one per read;
        :meth:`_flush` takes one only where its inputs turn out exactly the same.
        Empty when nothing is ahead or it cannot be foreseen (an external position
        controller keeps state of its own; a move that is not one, see :meth:`_warm`)."""
        every = self._statics_every
        first = self._step + every
        if (self._move is None or first in self._solved_ahead
                or any(a._controller is not None for a in self.axes)):
            return []
        if self._lead is None:
            return []
        s0, s1 = self._move[2], self._move[3]
        j, th0_j, d_j = self._lead
        axes = [copy.copy(a) for a in self.axes]
        for c, a in zip(axes, self.axes):
            c._hist = deque(a._hist, maxlen=a._hist.maxlen)
        limit = max(1, round(self.config.simulation.chunk_s / self.dt_s)) // every
        tail = 10  # instants recorded after the drives stop (a chunk ends where its caller says)
        thetas = []
        while len(thetas) < limit and tail > 0:
            if all(a.target_reached for a in axes):
                tail -= 1
            else:
                f = min(max((axes[j].theta - th0_j) / d_j, 0.0), 1.0)
                load = (1.0 - f) * s0.tensions_n[-1] + f * s1.tensions_n[-1]
                for i, axis in enumerate(axes):
                    axis.run_steps(every, float(load[i]) * self._winch_r[i])
            thetas.append(tuple(a.theta for a in axes))
        if not thetas:
            return []
        theta = np.array(thetas)
        saved = self._theta_eff
        offsets = self._offsets(theta)
        self._theta_eff = saved  # the real play state moves only when the instants are recorded
        warm = self._warm(theta)
        return [(first + n * every, theta[n], offsets[n], (warm.base_force_n[n], warm.base_moment_n_m[n]))
                for n in range(len(thetas))]

    def _imu_at(self, t_s: float) -> ImuSample:
        """The latest IMU sample at or before ``t_s`` among those of the current span."""
        log = self._imu_log
        k = bisect.bisect_right([smp.t_s for smp in log], t_s + 1e-9) - 1
        return log[max(k, 0)]

    def _emit_imu_until(self, step: int, rec_steps: np.ndarray | None = None,
                        rotations: np.ndarray | None = None, before: SettleResult | None = None) -> None:
        """IMU samples at every IMU instant up to (and at) ``step``: the statics solved
        at ``rec_steps`` (zero-order hold; ``before`` holds until the first), or the
        current state throughout."""
        period = 1.0 / self.imu_rate_hz
        t_end = step * self.dt_s + 1e-9
        k_end = int(math.floor(t_end / period))
        if k_end < self._imu_k:
            return
        if rotations is None:
            self._emit_held(k_end, period)
            return
        self._drop_imu_ahead()
        ks = np.arange(self._imu_k, k_end + 1)
        times = ks * period
        # Zero-order hold: the last statics solved at or before each IMU instant.
        rec_t = rec_steps * self.dt_s
        idx = np.searchsorted(rec_t, times + 1e-9, side="right") - 1
        all_dirs = self.imu.sensed_direction(rotations)
        prev = self.imu.sensed_direction((before or self._state).rotation)[-1]
        dirs = np.where((idx >= 0)[:, None], all_dirs[np.maximum(idx, 0)], prev)
        self._keep_imu(self._imu_sample(times, np.ascontiguousarray(dirs)), k_end)

    def _imu_sample(self, times: np.ndarray, directions: np.ndarray) -> list[ImuSample]:
        """The IMU's samples of the equilibrium directions (n, 3), through the head's rocking
        when the dynamics are on."""
        if self._head is not None:
            directions = np.ascontiguousarray(self._head.filter(directions))
        return self.imu.sample(times, directions)

    def _keep_imu(self, samples: list[ImuSample], k_end: int) -> None:
        if hasattr(self, "_pending"):
            self._pending.extend(samples)
        if hasattr(self, "_imu_log"):
            self._imu_log.extend(samples)
        self._imu_k = k_end + 1

    def _emit_held(self, k_end: int, period: float) -> None:
        """The IMU samples up to ``k_end`` while the pose holds (the current state).

        A held pose is what a settle test reads at the IMU's rate, one sample per
        read; the filter and its noise are drawn ahead in one batch instead
        (``_IMU_AHEAD`` samples), handed out as time reaches them, and rolled back
        (:meth:`_drop_imu_ahead`) when the pose changes: the same samples either way.
        """
        held = self._held_dir
        if held is None or held[0] is not self._state:  # the same state: the same direction
            held = self._held_dir = (self._state, self.imu.sensed_direction(self._state.rotation)[-1])
        d = held[1]
        ah = self._imu_ahead
        if ah is not None and not (np.array_equal(ah["dir"], d) and k_end < ah["k0"] + len(ah["samples"])):
            self._drop_imu_ahead()
            ah = None
        if ah is None:
            n = max(k_end - self._imu_k + 1, _IMU_AHEAD)
            ah = {"k0": self._imu_k, "dir": d, "rng": copy.deepcopy(self.imu.rng.bit_generator.state),
                  "y": None if self.imu.y is None else self.imu.y.copy(), "last": self.imu.last,
                  "head": None if self._head is None else self._head.snapshot()}
            ah["samples"] = self._imu_sample(np.arange(self._imu_k, self._imu_k + n) * period,
                                            np.ascontiguousarray(np.broadcast_to(d, (n, 3))))
            self._imu_ahead = ah
        out = ah["samples"][self._imu_k - ah["k0"]:k_end - ah["k0"] + 1]
        self.imu.last = ah["samples"][k_end - ah["k0"]]
        self._keep_imu(out, k_end)

    def _drop_imu_ahead(self) -> None:
        """Roll the IMU back to the last sample handed out: its noise generator and filter
        as before the batch drawn ahead, then the samples handed out drawn again."""
        ah, self._imu_ahead = self._imu_ahead, None
        if ah is None:
            return
        self.imu.rng.bit_generator.state = ah["rng"]
        self.imu.y, self.imu.last = ah["y"], ah["last"]
        if ah["head"] is not None:
            self._head.restore(ah["head"])
        used = self._imu_k - ah["k0"]
        if used > 0:
            period = 1.0 / self.imu_rate_hz
            self._imu_sample(np.arange(ah["k0"], self._imu_k) * period,
                            np.ascontiguousarray(np.broadcast_to(ah["dir"], (used, 3))))

    # -- sensors ----------------------------------------------------------------------
    def read_encoders(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position rad (3,), velocity rad/s (3,), current A (3,)) as the drives see them:
        whole encoder counts, velocity from counts over the drive's window."""
        ax = self.axes
        return (np.array([a.position_rad for a in ax]), np.array([a.velocity_rad_s for a in ax]),
                np.array([a.current_a for a in ax]))

    def read_imu(self) -> ImuSample:
        """The latest IMU sample (at or before :attr:`time_s`)."""
        self._flush()
        return self.imu.last

    def imu_time_s(self) -> float:
        """The time stamp of the sample :meth:`read_imu` would return, s, computed
        without solving the statics due (a watchdog on the IMU's age needs no more)."""
        period = 1.0 / self.imu_rate_hz
        return float(math.floor((self._step * self.dt_s + 1e-9) / period) * period)

    def imu_samples(self) -> list[ImuSample]:
        """All IMU samples since the previous call (for a recorder at the IMU rate)."""
        self._flush()
        out, self._pending = self._pending, []
        return out

    def true_pose(self) -> tuple[float, float]:
        """Ground truth (inclination rad, orientation rad) of the platform now."""
        self._flush()
        s = self._state
        return float(s.inclination_rad[-1]), float(s.orientation_rad[-1])

    def true_motor_angles(self) -> np.ndarray:
        """The motors' true (unquantised) output angles, rad (for tests)."""
        return np.array([a.theta for a in self.axes])

    # -- drives -----------------------------------------------------------------------
    def _idle(self) -> bool:
        """Every drive has reached its target (an idle drive holds its motor)."""
        return all(a.target_reached for a in self.axes)

    def _hold(self, tensions_n: np.ndarray) -> None:
        """The holding currents of the idle motors under the cable tensions (3,), N."""
        for i, axis in enumerate(self.axes):
            axis.hold(float(tensions_n[i]) * self._winch_r[i])
