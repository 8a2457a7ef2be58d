"""The neck's quasi-static forward map: motor angles and payload to the settled pose.

Combines the rod (:mod:`neckid.twin.rod`), the cable and gravity loads
(:mod:`neckid.twin.loads`) and the as-built geometry
(:mod:`neckid.twin.imperfections`). Motor angle theta_i sets the free length of
cable i, l_free_i = l_zero_i - r_i theta_i (thesis Eq. 4.26 read the other way:
positive theta_i winds cable i in); the settled pose is the equilibrium of the rod
clamped at the base and loaded by the platform.

Rigidities from the geometry:

* soft link (NinjaFlex, thesis Table 3.6): B = E I, C = G J with
  G = E / (2 (1 + nu)), A = E A_s of the equivalent tube; self-weight rho A_s g.
* spring (thesis Eq. 3.4, Table 3.1): bending beta_0, shear gamma_0, compression
  alpha_0 = k L0 and the torsion rigidity, all from
  :func:`neckid.kinematics.spring.spring_constants` (which documents Eq. 3.4's
  misprint, d/2 for the coil radius R = D/2); self-weight of the wire. The
  rigidities fall with compression as in Eq. 3.3 (``soften_with_compression``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import ConfigError, InputError
from neckid.kinematics.constant_curvature import forward_from_motor_angles
from neckid.kinematics.spring import spring_constants
from neckid.necks.geometry import NeckGeometry
from neckid.twin.config import TwinConfig
from neckid.twin.imperfections import AsBuilt
from neckid.twin.loads import cable_state, platform_wrench
from neckid.twin.rod import RodParams, solve_rod

__all__ = ["SettleResult", "check_tensions", "loaded_zero_slack_m", "platform_mass_kg", "rod_params", "settle",
           "validate_payload"]

_STEEL_DENSITY = 7850.0  # kg/m^3, ASTM A228 music wire


def rod_params(geometry: NeckGeometry, config: TwinConfig) -> RodParams:
    """The backbone's :class:`RodParams` for a neck (see the module docstring)."""
    rc = config.rod
    L0 = geometry.length_m
    if geometry.kind == "soft-link":
        link = geometry.link
        if link is None:
            raise ConfigError(f"neck {geometry.name!r}: a soft-link neck needs a link block")
        do, di = link.outer_diameter_m, link.inner_diameter_m
        I = math.pi * (do**4 - di**4) / 64.0
        area = math.pi * (do**2 - di**2) / 4.0
        E = link.youngs_modulus_pa
        G = E / (2.0 * (1.0 + rc.poisson_ratio))
        return RodParams(L0, rc.n_segments, E * I * rc.bending_scale,
                         G * 2.0 * I * rc.bending_scale, E * area * rc.axial_scale,
                         math.inf, link.density_kg_m3 * area, False)
    if geometry.kind == "spring":
        sp = geometry.spring
        c = spring_constants(geometry)
        d, D, Na = sp.wire_diameter_m, sp.coil_diameter_m, sp.active_coils
        mass = _STEEL_DENSITY * math.pi * d * d / 4.0 * math.pi * D * Na  # the wire's
        return RodParams(L0, rc.n_segments, c.beta0_nm2 * rc.bending_scale,
                         c.torsion_nm2 * rc.bending_scale, c.alpha0_n * rc.axial_scale,
                         c.gamma0_n * rc.bending_scale, mass / L0, True)
    raise ConfigError(
        f"neck {geometry.name!r}: the virtual neck models straight cables (kinds soft-link, "
        f"spring), got kind {geometry.kind!r}"
    )


def platform_mass_kg(geometry: NeckGeometry, config: TwinConfig) -> float:
    """The spring preset states its platform mass (m_0 of Eq. 3.9); others use the config."""
    if geometry.spring is not None:
        return geometry.spring.platform_mass_kg
    return config.loads.platform_mass_kg


class SettleResult(NamedTuple):
    """The settled neck for a batch of n commands (SI units).

    Attributes:
        inclination_rad, orientation_rad: (n,) platform pose; orientation in
            [0, 2 pi), NaN where the inclination is exactly 0.
        twist_rad: (n,) rotation of the platform about its own axis (psi; 0 in
            the thesis's model, small here).
        position_m: (n, 3) platform centre.
        rotation: (n, 3, 3) platform rotation.
        tensions_n: (n, 3) cable tensions (0 for a slack cable).
        cable_lengths_m, free_lengths_m: (n, 3) geometric and unstretched lengths.
        shape_m: (n, N + 1, 3) the link's centre line, or None.
        base_force_n, base_moment_n_m: (n, 3) clamp reaction (the warm start of a next solve).
        residual: (n,) scaled equilibrium residual; converged: (n,) bool.
        iterations: (n,) Newton iterations.
    """

    inclination_rad: np.ndarray
    orientation_rad: np.ndarray
    twist_rad: np.ndarray
    position_m: np.ndarray
    rotation: np.ndarray
    tensions_n: np.ndarray
    cable_lengths_m: np.ndarray
    free_lengths_m: np.ndarray
    shape_m: np.ndarray | None
    base_force_n: np.ndarray
    base_moment_n_m: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray


def validate_payload(payload_kg: ArrayLike, n: int, max_kg: float) -> np.ndarray:
    """Payload as an (n,) array, finite, >= 0 and <= max_kg (the neck's
    ``limits.payload_max_kg``, :class:`neckid.necks.limits.Limits`)."""
    try:
        p = np.array(payload_kg, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"payload_kg: expected numbers, got {payload_kg!r}") from None
    if p.size not in (1, n):
        raise InputError(f"payload_kg has {p.size} values, the commands {n}: must match")
    if not np.isfinite(p).all():
        raise InputError(f"payload_kg={float(p[~np.isfinite(p)][0])!r}: must be a finite number")
    if p.size and p.min() < 0.0:
        raise InputError(f"payload_kg={float(p.min())!r}: must be >= 0")
    if p.size and p.max() > max_kg:
        raise InputError(f"payload_kg={float(p.max())!r}: above the neck's payload limit of {max_kg} kg")
    return np.broadcast_to(p, (n,)).copy()


def loaded_zero_slack_m(geometry: NeckGeometry, config: TwinConfig, built: AsBuilt, params: RodParams,
                        payload_kg: np.ndarray) -> np.ndarray:
    """How much shorter each cable path is on the neck carrying its weight than at assembly, m.

    The as-built zero free lengths (:func:`neckid.twin.imperfections.as_built`) are
    the cable lengths of the straight, unloaded neck. Per payload (n,), the neck is
    solved with every cable slack, under the platform's and payload's weight alone
    (straight, unless the payload's centre of mass is off the axis), and the
    anchor-to-anchor length of each cable there is set against its length at
    assembly: the difference (n, 3) is the slack a cable zeroed at assembly has at
    motor angle 0 under that payload (``cables.zero_under_payload`` takes it up).
    """
    pay = np.asarray(payload_kg, float).reshape(-1)
    uniq, inv = np.unique(pay, return_inverse=True)
    # every cable 1 m longer than its path: no tension, only the weight loads the rod
    slack_cfg = config.replace(cables={"zero_under_payload": False})
    res = settle(geometry, slack_cfg, built, params, np.zeros((uniq.size, 3)), uniq,
                 np.ones((uniq.size, 3)), None, False, False, None)
    if not res.converged.all():
        raise InputError(f"payload {float(uniq[~res.converged][0]):g} kg: the neck under its own weight does "
                         "not settle (cannot zero the cables under the payload)")
    assembly = built.zero_free_lengths_m + config.cables.pretension_m
    return (assembly[None, :] - res.cable_lengths_m)[inv]


def settle(geometry: NeckGeometry, config: TwinConfig, built: AsBuilt, params: RodParams,
           theta_rad: np.ndarray, payload: np.ndarray, free_length_offsets: np.ndarray | None = None,
           warm_start: tuple[np.ndarray, np.ndarray] | None = None,
           keep_shape: bool = False, check_tension: bool = True,
           tip_moment_n_m: np.ndarray | None = None, zero_slack_m: np.ndarray | None = None) -> SettleResult:
    """Solve the statics for validated motor angles (n, 3) and payloads (n,).

    Args:
        free_length_offsets: (n, 3) extra free length per cable (the friction
            play of the simulator), m; None for none.
        warm_start: (base force, base moment), each (n, 3); else a start from the
            constant-curvature pose of the commanded angles.
        check_tension: raise :class:`InputError` when a settled tension exceeds
            ``cables.max_tension_n``.
        tip_moment_n_m: (n, 3) an extra external moment on the platform, base
            frame, N m (the probe of :func:`neckid.twin.dynamics.tilt_stiffness`);
            None for none.
        zero_slack_m: (n, 3) :func:`loaded_zero_slack_m` of these payloads, used when
            ``cables.zero_under_payload`` (None: computed here; a caller that
            solves one payload many times passes it, :class:`neckid.twin.VirtualNeck`).
    """
    n = theta_rad.shape[0]
    free = built.zero_free_lengths_m[None, :] - theta_rad * built.winch_radii_m[None, :]
    if config.cables.zero_under_payload:
        free = free - (loaded_zero_slack_m(geometry, config, built, params, payload)
                       if zero_slack_m is None else zero_slack_m)
    if free_length_offsets is not None:
        free = free + free_length_offsets
    if (free <= 0.0).any():
        i, j = np.argwhere(free <= 0.0)[0]
        raise InputError(
            f"motor angle {j + 1} = {float(theta_rad[i, j])} rad (command {i}): winds cable {j + 1} "
            "in past its whole length"
        )
    g = np.array([0.0, 0.0, -config.loads.gravity_m_s2])
    mp = platform_mass_kg(geometry, config)
    cp = np.array([0.0, 0.0, config.loads.platform_com_height_m])
    off = config.loads.payload_com_offset_m
    cl = np.array([off[0], off[1], config.loads.payload_com_height_m])
    k = config.cables.stiffness_n_m
    A, B = built.base_anchors_m, built.platform_anchors_m

    def tip_load(p: np.ndarray, R: np.ndarray, idx: np.ndarray):
        cs = cable_state(p, R, A, B, free[idx], k)
        F, M = platform_wrench(p, R, cs, g, mp, cp, payload[idx], cl)
        if tip_moment_n_m is not None:
            M = M + tip_moment_n_m[idx]
        return F, M

    if warm_start is None:
        cc = forward_from_motor_angles(theta_rad, _nominal(geometry))
        beta_rad = np.nan_to_num(cc.orientation_rad)
        # Start at half the commanded CC bend: the rod never reaches the full bend.
        mag = 0.5 * params.moment_scale_n_m * cc.inclination_rad
        m0 = np.stack([-np.sin(beta_rad) * mag, np.cos(beta_rad) * mag, np.zeros(n)], axis=1)
        total = (mp + payload + params.mass_per_length_kg_m * params.length_m)
        n0 = total[:, None] * g[None, :]
        warm_start = (n0, m0)
    sol = solve_rod(params, tip_load, n, g, warm_start, tol=config.solver.tol,
                    max_iter=config.solver.max_iter, keep_shape=keep_shape)
    if not sol.converged.all():
        sol = _retry(params, tip_load, g, theta_rad, geometry, config, sol, keep_shape)
    p, R = sol.shape.tip_position_m, sol.shape.tip_rotation
    cs = cable_state(p, R, A, B, free, k)
    nx, ny, nz = R[:, 0, 2], R[:, 1, 2], R[:, 2, 2]
    hor = np.hypot(nx, ny)
    alpha_rad = np.arctan2(hor, nz)
    beta_rad = np.where(hor > 0.0, np.mod(np.arctan2(ny, nx), 2.0 * np.pi), np.nan)
    # Twist: the platform's x axis against the twist-free R(alpha, beta) x axis.
    twist_rad = _twist(R, alpha_rad, np.nan_to_num(beta_rad))
    if check_tension:
        check_tensions(theta_rad, cs.tensions_n, config.cables.max_tension_n)
    shape = sol.shape.positions_m if keep_shape else None
    return SettleResult(alpha_rad, beta_rad, twist_rad, p, R, cs.tensions_n, cs.lengths_m, free, shape,
                        sol.base_force_n, sol.base_moment_n_m, sol.residual, sol.converged,
                        sol.iterations)


def check_tensions(theta_rad: np.ndarray, tensions_n: np.ndarray, max_tension_n: float) -> None:
    """Refuse settled tensions (n, 3) past ``max_tension_n`` (``cables.max_tension_n``).

    Raises:
        InputError: naming the command, the cable, its tension and the limit.
    """
    over = tensions_n > max_tension_n
    if over.any():
        i, j = np.argwhere(over)[0]
        raise InputError(
            f"motor angles {theta_rad[i].tolist()} rad (command {i}): cable {j + 1} would be "
            f"stretched to {tensions_n[i, j]:.1f} N, past its limit of {max_tension_n} N"
        )


def _retry(params, tip_load, g, theta_rad, geometry, config, sol, keep_shape):
    """Restart the problems that did not converge from bigger and smaller bends.

    Near a fold (a heavy payload on a soft backbone: the column is close to its
    buckling load) the branch Newton started on can end; the neck then falls
    over until a slack cable catches it, an equilibrium at a larger bend than
    the start. Starts at 2, 3 and 0.25 times the CC bend moment find it.
    """
    bad = np.flatnonzero(~sol.converged)
    cc = forward_from_motor_angles(theta_rad[bad], _nominal(geometry))
    beta_rad = np.nan_to_num(cc.orientation_rad)
    fields_ = [f if j == 2 else np.array(f, copy=True) for j, f in enumerate(sol)]
    for factor in (2.0, 3.0, 0.25):
        if bad.size == 0:
            break
        mag = factor * params.moment_scale_n_m * np.maximum(cc.inclination_rad, 0.05)
        m0 = np.stack([-np.sin(beta_rad) * mag, np.cos(beta_rad) * mag, np.zeros(bad.size)], axis=1)
        n0 = sol.base_force_n[bad]

        def sub_load(p, R, idx, _bad=bad):
            return tip_load(p, R, _bad[idx])

        s2 = solve_rod(params, sub_load, bad.size, g, (n0, m0), tol=config.solver.tol,
                       max_iter=config.solver.max_iter, keep_shape=keep_shape)
        ok = s2.converged
        take = bad[ok]
        fields_[0][take], fields_[1][take] = s2.base_force_n[ok], s2.base_moment_n_m[ok]
        sh = [np.array(f, copy=True) if f is not None else None for f in fields_[2]]
        for j, f in enumerate(s2.shape):
            if f is not None:
                sh[j][take] = f[ok]
        fields_[2] = type(sol.shape)(*sh)
        for j in (3, 4, 5):
            fields_[j][take] = s2[j][ok]
        bad = bad[~ok]
        cc = forward_from_motor_angles(theta_rad[bad], _nominal(geometry))
        beta_rad = np.nan_to_num(cc.orientation_rad)
    return type(sol)(*fields_)


def _twist(R: np.ndarray, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
    from neckid.kinematics.rotation import rotation_matrix

    R0 = rotation_matrix(alpha_rad, beta_rad)
    Rz = np.einsum("nji,njk->nik", R0, R)  # R0^T R = Rz(psi) up to round-off
    return np.arctan2(Rz[:, 1, 0], Rz[:, 0, 0])


_NOMINAL: dict[NeckGeometry, NeckGeometry] = {}


def _nominal(geometry: NeckGeometry) -> NeckGeometry:
    """A symmetric (a = b) stand-in for the closed-form CC start when a != b."""
    if geometry.symmetric:
        return geometry
    g = _NOMINAL.get(geometry)
    if g is None:
        import dataclasses

        r = 0.5 * (geometry.base_radius_m + geometry.platform_radius_m)
        g = dataclasses.replace(geometry, base_radius_m=r, platform_radius_m=r)
        _NOMINAL[geometry] = g
    return g
