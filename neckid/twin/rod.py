"""Static equilibrium of the neck's backbone as an elastic Cosserat rod (pure numpy).

The link (NinjaFlex soft link, or the spring of the first prototype) is a rod of
reference length L0, clamped at the base (position 0, tangent +Z) and carrying the
platform at its tip. The equations are those of a Cosserat rod without shear
for the soft link (Kirchhoff rod with axial stretch) and with shear for the spring
(the Timoshenko beam-column of thesis Section 3.3.1, Eqs. 3.3 to 3.9):

    p' = R v,   R' = R [u],   n' + f = 0,   m' + p' x n = 0,
    m = R K (u - 0),  K = diag(B, B, C),   v = (n_x / S, n_y / S, 1 + n_z / A)
    (n_x, n_y, n_z body-frame components of n)

with ' = d/ds over the reference arclength s in [0, L0], n(s) and m(s) the force
and moment the distal part exerts on the proximal one, f the self-weight per
unit reference length, B the bending, C the torsion, A the axial and S the shear
rigidity. The boundary conditions are p(0) = 0, R(0) = I at the clamp and
n(L0) = F_tip, m(L0) = M_tip, the wrench the platform puts on the rod tip (which
depends on the tip pose through the cables and gravity, see :mod:`neckid.twin.loads`).

Discretisation (a "piecewise constant curvature" Lie-group integrator): N steps
of length h; in each step u and v are frozen at the step's midpoint moment and
the step is integrated exactly, R_{k+1} = R_k Exp(h u), p_{k+1} = p_k + h R_k V(h u) v,
V the left Jacobian of SO(3). A pure end moment without gravity keeps n = 0 and
m constant, so every step has the same curvature and the chain is an exact
circular arc: the constant-curvature model of thesis Section 4.2 is reproduced to
round-off, whatever N is. Under a tip force the curvature varies along the rod
and the error of the midpoint rule is O(h^2).

The two-point boundary value problem is solved by shooting: the unknowns are the
base wrench (n(0), m(0)) (6 numbers, scaled by B/L0^2 and B/L0), Newton with a
forward-difference Jacobian evaluated on one stacked batch (7 integrations in one
pass over the chain), a backtracking line search on the scaled residual norm, and
warm starts. Everything is vectorised over a batch of independent problems.

Deviation from the thesis: the thesis solves the small-deflection planar
equation (3.7) for one or two cables; this module solves the large-deflection,
three-dimensional rod, with which (3.7) agrees for small loads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from neckid.kinematics.newton import damped_newton

__all__ = [
    "RodParams",
    "RodShape",
    "RodSolution",
    "so3_exp_and_v",
    "integrate_rod",
    "solve_rod",
]

# Below this rotation angle (rad) the Exp/V coefficients use their Taylor series.
_SERIES_BELOW = 1e-4


@dataclass(frozen=True)
class RodParams:
    """Mechanical parameters of the discretised backbone (SI units).

    Attributes:
        length_m: reference length L0, m.
        n_segments: N, the number of integration steps along the rod.
        bending_n_m2: bending rigidity B = E I (soft link) or beta_0 (spring), N m^2.
        torsion_n_m2: torsion rigidity C = G J, N m^2.
        axial_n: axial rigidity A = E A (soft link) or k L0 (spring), N.
        shear_n: shear rigidity S (spring, gamma_0 of Eq. 3.4), N; ``inf`` for none.
        mass_per_length_kg_m: self-weight per reference length, kg/m.
        soften_with_compression: scale B, C and S by the local stretch 1 + eps
            (thesis Eq. 3.3: the spring's rigidities fall as it compresses).
    """

    length_m: float
    n_segments: int
    bending_n_m2: float
    torsion_n_m2: float
    axial_n: float
    shear_n: float = float("inf")
    mass_per_length_kg_m: float = 0.0
    soften_with_compression: bool = False

    @property
    def step_m(self) -> float:
        return self.length_m / self.n_segments

    @property
    def force_scale_n(self) -> float:
        """B / L0^2: the natural force unit of the rod (scales the shooting unknowns)."""
        return self.bending_n_m2 / self.length_m**2

    @property
    def moment_scale_n_m(self) -> float:
        """B / L0: the moment that bends the rod by 1 rad as a circular arc."""
        return self.bending_n_m2 / self.length_m


class RodShape(NamedTuple):
    """The rod integrated from a base wrench.

    Attributes:
        tip_position_m: (n, 3).
        tip_rotation: (n, 3, 3), columns are the tip's body axes in the base frame.
        tip_force_n, tip_moment_n_m: (n, 3) internal wrench n(L0), m(L0).
        positions_m: (n, N + 1, 3) the centre line, or None when not requested.
        rotations: (n, N + 1, 3, 3) or None.
    """

    tip_position_m: np.ndarray
    tip_rotation: np.ndarray
    tip_force_n: np.ndarray
    tip_moment_n_m: np.ndarray
    positions_m: np.ndarray | None
    rotations: np.ndarray | None


def so3_exp_and_v(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exp(phi) and V(phi) e_z for rotation vectors phi of shape (n, 3).

    Exp = I + a [phi] + b [phi]^2 (Rodrigues), V e_z = e_z + b (phi x e_z)
    + c phi x (phi x e_z) with a = sin t / t, b = (1 - cos t) / t^2,
    c = (t - sin t) / t^3, t = |phi|; series near t = 0 (never divides by t).

    Returns:
        (Exp of shape (n, 3, 3), V e_z of shape (n, 3)).
    """
    x, y, z = phi[:, 0], phi[:, 1], phi[:, 2]
    t2 = x * x + y * y + z * z
    small = t2 < _SERIES_BELOW**2
    if small.any():
        t2s = np.where(small, 1.0, t2)
        t = np.sqrt(t2s)
        st, ct = np.sin(t), np.cos(t)
        a = np.where(small, 1.0 - t2 / 6.0, st / t)
        b = np.where(small, 0.5 - t2 / 24.0, (1.0 - ct) / t2s)
        c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - st) / (t2s * t))
    else:
        # the same values as the masked branch when no rotation is small (the usual
        # case), without its three np.where and their series temporaries
        t = np.sqrt(t2)
        st, ct = np.sin(t), np.cos(t)
        a = st / t
        b = (1.0 - ct) / t2
        c = (t - st) / (t2 * t)
    E = np.empty(phi.shape[:1] + (3, 3))
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    E[:, 0, 0] = 1.0 - b * (y * y + z * z)
    E[:, 1, 1] = 1.0 - b * (x * x + z * z)
    E[:, 2, 2] = 1.0 - b * (x * x + y * y)
    E[:, 0, 1] = bxy - a * z
    E[:, 1, 0] = bxy + a * z
    E[:, 0, 2] = bxz + a * y
    E[:, 2, 0] = bxz - a * y
    E[:, 1, 2] = byz - a * x
    E[:, 2, 1] = byz + a * x
    ve = np.empty_like(phi)
    # phi x e_z = (y, -x, 0); phi x (phi x e_z) = phi z - e_z t^2
    ve[:, 0] = b * y + c * x * z
    ve[:, 1] = -b * x + c * y * z
    ve[:, 2] = 1.0 + c * (z * z - t2)
    return E, ve


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross's axis handling costs more
    than the product itself at these sizes)."""
    out = np.empty_like(a)
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def integrate_rod(params: RodParams, n0: np.ndarray, m0: np.ndarray,
                  gravity_m_s2: np.ndarray | None = None, keep_shape: bool = False) -> RodShape:
    """Integrate the rod from the clamp, given the base wrench (see the module docstring).

    Args:
        params: the rod.
        n0, m0: (n, 3) internal force and moment at s = 0, N and N m.
        gravity_m_s2: gravity vector (3,) in the base frame; None for no self-weight.
        keep_shape: also return the centre line and the frames at every node.

    Returns:
        :class:`RodShape`.
    """
    nb = n0.shape[0]
    h = params.step_m
    inv_b = 1.0 / params.bending_n_m2
    inv_c = 1.0 / params.torsion_n_m2
    inv_a = 1.0 / params.axial_n
    inv_s = 0.0 if not np.isfinite(params.shear_n) else 1.0 / params.shear_n
    soften = params.soften_with_compression
    # n' = -f = -mu g: the internal force grows linearly along the rod.
    dn = None
    if gravity_m_s2 is not None and params.mass_per_length_kg_m > 0.0:
        dn = -params.mass_per_length_kg_m * np.asarray(gravity_m_s2, float)
    R = np.broadcast_to(np.eye(3), (nb, 3, 3)).copy()
    p = np.zeros((nb, 3))
    m = np.array(m0, float, copy=True)
    n0 = np.asarray(n0, float)
    if keep_shape:
        P = np.empty((nb, params.n_segments + 1, 3))
        RR = np.empty((nb, params.n_segments + 1, 3, 3))
        P[:, 0], RR[:, 0] = p, R
    for k in range(params.n_segments):
        n_mid = n0 if dn is None else n0 + dn * ((k + 0.5) * h)
        # Body-frame components: R^T n and R^T m.
        nb_ = np.einsum("bji,bj->bi", R, n_mid)
        v = np.empty_like(nb_)
        v[:, 0] = nb_[:, 0] * inv_s
        v[:, 1] = nb_[:, 1] * inv_s
        v[:, 2] = 1.0 + nb_[:, 2] * inv_a
        t = np.einsum("bij,bj->bi", R, v)
        # Midpoint moment: m(s + h/2) = m(s) - (h/2) p' x n.
        m_mid = m - (0.5 * h) * _cross(t, n_mid)
        mb = np.einsum("bji,bj->bi", R, m_mid)
        scale = v[:, 2:3] if soften else 1.0
        phi = np.empty_like(mb)
        phi[:, 0] = mb[:, 0] * (h * inv_b)
        phi[:, 1] = mb[:, 1] * (h * inv_b)
        phi[:, 2] = mb[:, 2] * (h * inv_c)
        if soften:
            phi /= scale
            v[:, :2] /= scale
        E, ve = so3_exp_and_v(phi)
        # V(phi) v = V e_z * v_z + (shear part, first order: V ~ I for the small shear).
        local = ve * v[:, 2:3]
        if inv_s:
            local[:, :2] += v[:, :2]
        dp = h * np.einsum("bij,bj->bi", R, local)
        m = m - _cross(dp, n_mid)
        p = p + dp
        R = np.matmul(R, E)
        if keep_shape:
            P[:, k + 1], RR[:, k + 1] = p, R
    n_tip = n0 if dn is None else n0 + dn * params.length_m
    return RodShape(p, R, n_tip, m, P if keep_shape else None, RR if keep_shape else None)


#: A tip load: (tip position (n, 3), tip rotation (n, 3, 3), indices into the batch)
#: -> (force (n, 3), moment about the tip (n, 3)) that the platform puts on the rod.
TipLoad = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class RodSolution(NamedTuple):
    """Result of :func:`solve_rod`.

    Attributes:
        base_force_n, base_moment_n_m: (n, 3) the solved base wrench n(0), m(0).
        shape: the integrated rod at the solution (with the full shape if asked).
        residual: (n,) max-norm of the scaled tip mismatch.
        iterations: (n,) Newton iterations used.
        converged: (n,) bool.
    """

    base_force_n: np.ndarray
    base_moment_n_m: np.ndarray
    shape: RodShape
    residual: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray


def _residual(params: RodParams, x: np.ndarray, tip_load: TipLoad, idx: np.ndarray,
              gravity: np.ndarray | None, fs: float, ms: float) -> np.ndarray:
    shape = integrate_rod(params, x[:, :3] * fs, x[:, 3:] * ms, gravity)
    F, M = tip_load(shape.tip_position_m, shape.tip_rotation, idx)
    r = np.empty_like(x)
    r[:, :3] = (shape.tip_force_n - F) / fs
    r[:, 3:] = (shape.tip_moment_n_m - M) / ms
    return r


def solve_rod(params: RodParams, tip_load: TipLoad, n: int,
              gravity_m_s2: np.ndarray | None = None,
              x0: tuple[np.ndarray, np.ndarray] | None = None,
              tol: float = 1e-10, max_iter: int = 40, fd_step: float = 1e-7,
              keep_shape: bool = False) -> RodSolution:
    """Solve the rod's boundary value problem for a batch of ``n`` tip loads.

    Newton on the scaled base wrench x = (n0 L0^2 / B, m0 L0 / B), by the shared
    :func:`neckid.kinematics.newton.damped_newton`. The Jacobian is a forward
    difference (step ``fd_step`` in scaled units) computed for all six
    directions in one stacked integration; each Newton step is followed by a
    backtracking line search (halving up to 8 times) on the max-norm of the
    residual, which keeps Newton from overshooting across the kink where a cable
    goes slack. Problems that have converged leave the active set. Each problem
    takes its own step: one whose Jacobian is singular gets its own
    least-squares step and cannot disturb the others.

    Args:
        params: the rod.
        tip_load: the platform's wrench on the rod tip as a function of the tip
            pose; called with an index array naming the batch members.
        n: batch size.
        gravity_m_s2: gravity for the self-weight (the tip load has its own).
        x0: optional warm start (base force (n, 3), base moment (n, 3)).
        tol: convergence threshold on the scaled residual.

    Returns:
        :class:`RodSolution`.
    """
    fs, ms = params.force_scale_n, params.moment_scale_n_m
    x = np.zeros((n, 6))
    if x0 is not None:
        x[:, :3] = np.asarray(x0[0], float) / fs
        x[:, 3:] = np.asarray(x0[1], float) / ms

    def residual(idx: np.ndarray, xs: np.ndarray) -> np.ndarray:
        return _residual(params, xs, tip_load, idx, gravity_m_s2, fs, ms)

    # Accepting the last, shortest trial lets Newton cross the kink where a cable
    # goes slack; a problem that stalls within 1e3 tol has converged to round-off.
    sol = damped_newton(residual, x, np.full(6, fd_step), tol=tol, max_iter=max_iter,
                        halvings=8, accept_last=True, stall_factor=1e3)
    x, err, iters, converged = sol.x, sol.error, sol.iterations, sol.converged
    shape = integrate_rod(params, x[:, :3] * fs, x[:, 3:] * ms, gravity_m_s2, keep_shape=keep_shape)
    return RodSolution(x[:, :3] * fs, x[:, 3:] * ms, shape, err, iters, converged)
