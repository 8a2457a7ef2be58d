"""Static model of the spring-based neck (thesis Sections 3.3.1 and 4.1).

The backbone is a compression spring (Table 3.1) treated, after Timoshenko, as a
beam-column whose stiffness falls as it compresses (Equations 3.3, 3.4, 3.19,
3.20). It is clamped to the base, carries the platform at its free end, and is
loaded there by the three straight cables (A_i to B_i) and by the weight of the
platform and its payload. For a commanded platform pose (inclination alpha,
orientation beta) :func:`spring_static` finds that equilibrium numerically and
returns the platform position, the cable tensions and the cable lengths of
Equation 4.11 (with the corrected P_o, see :mod:`neckid.kinematics.constant_curvature`).
:func:`planar_one_cable_tension` is the one-cable planar analysis of Section
3.3.1.1 (Equations 3.8 to 3.20, T3 = m_e = 0), the thesis's own check.

Spring constants (:func:`spring_constants`)
-------------------------------------------
I = pi d^4 / 64 (3.21) and K = G d^4 / (64 Na (D/2)^3) (3.22). Equation 3.4 is
printed with the wire radius d/2 where Timoshenko's formulas have the *coil*
radius R = D/2 (in the bending and shear stiffness and, cubed, in the compression
stiffness). Taken literally it gives beta0 = 0.50 N m^2 and alpha0 = 2.0e5 N
(a spring 1000 times stiffer axially than its own rate K: alpha0 must equal
K L0, which holds only with R = D/2). With R = D/2 and the Table 3.1 moduli
(G = 80 GPa, E = 200 GPa):

    I = 3.976e-12 m^4, K = 2000 N/m, alpha0 = 200 N (= K L0),
    beta0 = 0.0500 N m^2, gamma0 = 500 N.

Table 3.2 prints K = 1982.5 N/m and beta0 = 0.0505 N m^2: both are reproduced
exactly by the handbook moduli of ASTM A228 music wire, G = 79.3 GPa and
E = 207 GPa, with R = D/2 (K = 1982.5, beta0 = 0.05051). So Table 3.2 is right
and the printed Equation 3.4 is the misprint. This module uses the moduli of the
neck's geometry (Table 3.1 values in ``configs/necks/spring.yaml``), i.e.
K = 2000 N/m and beta0 = 0.0500 N m^2, 1 % from Table 3.2; :data:`TABLE_3_2`
holds the printed values for comparison. The loaded stiffness is
beta_s = beta0 L / L0 (3.3). Equation 3.2 with F = 9.8 N gives a deflection of
4.9 mm, not the 1 mm of Table 3.1; the model uses K, not that delta.

Model and assumptions (:func:`spring_static`)
---------------------------------------------
* Bending: the linear beam-column of Equation 4.16 (small-slope curvature s''),
  applied in both horizontal directions of the base frame, which decouple for a
  round, isotropic spring: beta_s x'' = m_y(z), beta_s y'' = -m_x(z), where m(z)
  is the moment of all platform loads about the centreline point at height z.
  That is exactly 4.16 in the bending plane, with F2 the vertical compression,
  F1 the horizontal force and M the moment at the platform (the P-delta term
  F2 (s0 - s) included). Boundary conditions 4.17: clamped base (s(0) = 0,
  s'(0) = 0) and tip slope tan(alpha) in the direction beta. The nonlinear
  curvature of 4.15 is not used: the thesis solves the linear form (3.7, 4.16),
  and this keeps the comparison with its numbers like for like. Shear
  flexibility (gamma_s) is neglected, as in the thesis.
* Length: the centreline is inextensible in bending; its arc length (Gauss-
  Legendre quadrature of sqrt(1 + |s'|^2)) equals the compressed length
  L = L0 - F2 / K (3.19, 3.20, F2 the vertical load as in 3.20). t0, the tip
  height, follows; it is not fixed at 0.1 m as in Section 4.1.5 (a spring that
  carries load cannot keep its free length).
* Loads: cables are straight from A_i to B_i = P_o + R b_i, massless, tension
  T_i >= 0 pulling the platform towards A_i. Gravity acts along -Z at the
  platform origin o (the top centre of the spring): the payload's centre of mass
  is taken on the platform centre (``com_height_m`` moves it along the platform
  normal). The spring is torsionally rigid (psi = 0, Section 4.1.1): the twist
  moment of the cables is carried by the spring and imposes nothing.
* Redundancy: three tensions set three things, the two tilt angles and the
  axial compression, so a commanded (alpha, beta) leaves one free parameter, the
  pretension (equivalently t0). The thesis removes it by fixing t0 = 0.1 m
  (Section 4.1.5), which no loaded spring can keep; here the pose is reached with
  the least-effort set: one cable carries only ``min_tension_n`` (default 0,
  slack) and the other two are solved for. Adding tension to that cable raises
  the other two (it compresses the spring and pulls against the bend), so this
  is the member of the family with the least tensions, the least compression and
  the greatest t0. The low cable is the one most opposite to the direction the
  cables must pull the platform: the bending direction beta, unless the weight
  alone would bend the neck further than commanded (a heavy payload on this
  soft spring: with beta0 = 0.05 N m^2, above about 1.75 kg at 40 deg, where
  the weight alone holds the pose), when the far-side cables hold it back. The
  tensions pass continuously through zero at that switch. At beta = phi_i only
  cable i pulls. Should that choice need a tension below the minimum, the other
  two choices are tried and the feasible one with the least total tension kept.
* Stability is not assessed. The free spring's Euler load,
  pi^2 beta_s / (4 L^2) = pi^2 beta0 / (4 L0 L), is about 13 N: with more than
  about 1.2 kg of payload (plus the platform) the unpretensioned spring is past
  it. The equilibrium computed here still exists (the cables hold it), but the
  least-effort one, with a slack cable, may be unstable; ``min_tension_n``
  pretensions all three cables.
* Out-of-plane offset: the platform position is solved in 3-D (X, Y, t0), and
  ``u0`` reports its offset perpendicular to the bending plane. The thesis
  assumes planar bending (u0 = 0, Section 4.1.1); for a = b this model gives
  u0 = 0 to rounding (< 1e-12 m at every pose tried) without imposing it, so the
  lengths are Equation 4.11 with the corrected P_o = (s0 cos b, s0 sin b, t0).
  For a != b the full position (X, Y, t0) is used.
* No solid-length check: the spring closes at about Na d = 45 mm, approached
  only with several kg and full tilt (t0 = 51 mm at 5 kg, 40 deg).
* alpha = 0: nothing is singular (the unknowns are Cartesian): with
  ``min_tension_n = 0`` the tensions are 0, the spring stands straight,
  compressed by the weight alone, and beta is irrelevant. Tensions and lengths
  are continuous as alpha -> 0 from any beta.
* The quadratic 4.20 of [84] is not used (its coefficients are printed
  inconsistently with 4.14 and 4.18/4.19); the equilibrium is solved directly by
  Newton's method, vectorised over poses.

The 60.392 N reference (Section 3.3.1.1)
---------------------------------------
:func:`planar_one_cable_tension` at theta_x = 40 deg, m0 = 0.1 kg, m_e = 0:

====================================  ==========  ===================
constants                              T1 (N)      vs 60.392 N
====================================  ==========  ===================
this module (beta0 0.0500, K 2000)      8.416      -51.98 N, -86.1 %
Table 3.2 (beta0 0.0505, K 1982.5)      8.505      -51.89 N, -85.9 %
Eq. 3.4 as printed (beta0 0.50)        92.46       +32.07 N, +53.1 %
====================================  ==========  ===================

Neither of the thesis's bending stiffnesses reproduces its number. T1 grows
roughly in proportion to beta0 (pure bending gives T1 a ~ beta0 theta / L0, the
L/L0 of 3.3 cancelling; here x 11 for x 10), and 60.392 N needs
beta0 = 0.334 N m^2 in this model. A literal transcription of 3.10 to 3.13
(the vertical extent of the spring taken as L, z_y by 3.14), tried while
writing this module and not kept, gives for m0 = 0 to 0.5 kg: 67 to 71 N with
beta0 = 0.50 or 0.505 and theta_x ~ y' as printed (+12 to +18 %), 81 to 88 N
with tan(theta_x), and 4.5 to 8.9 N with Table 3.2's 0.0505. So the thesis's
tension was computed with a bending stiffness of order 0.3 to 0.5 N m^2, most
likely the misprinted Equation 3.4 (wire radius), not the 0.0505 its Table 3.2
prints; the motors sized from it (Section 3.3.2) then have a large margin for
the spring as specified. The fitted line 3.23 is a fit of a convex curve: at
40 deg it gives 48.65 N, not 60.392 N. This module's curve is fitted by
T1 = 0.201 theta - 0.391 (N, deg, 0..40 deg in 1 deg steps).

All quantities SI: rad, m, kg, N.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError
from neckid.kinematics.constant_curvature import anchor_points, arc_offsets
from neckid.kinematics.newton import damped_newton, max_norm
from neckid.kinematics.rotation import rotation_matrix
from neckid.necks.geometry import NeckGeometry, SpringParams
from neckid.units import STANDARD_GRAVITY

__all__ = [
    "TABLE_3_2",
    "SpringConstants",
    "spring_constants",
    "loaded_bending_stiffness",
    "SpringState",
    "spring_static",
    "planar_one_cable_tension",
    "THESIS_T1_AT_40_DEG_N",
    "thesis_fitted_tension",
]

#: The thesis's reference result (Section 3.3.1.1): T1 at theta_x = 40 deg, N.
THESIS_T1_AT_40_DEG_N = 60.392


def thesis_fitted_tension(theta_x_deg: ArrayLike) -> np.ndarray:
    """The thesis's fitted line, Equation 3.23: T1 = 1.338 theta_x - 4.872 (N, theta in deg)."""
    return 1.338 * np.asarray(theta_x_deg, float) - 4.872


class SpringConstants(NamedTuple):
    """Stiffness constants of the spring backbone (Equations 3.3, 3.4, 3.21, 3.22).

    Attributes:
        inertia_m4: I, second moment of area of the wire (3.21), m^4.
        rate_n_per_m: K, axial spring rate (3.22), N/m.
        alpha0_n: compression stiffness of the unloaded spring (3.4), N (= K L0).
        beta0_nm2: bending stiffness of the unloaded spring (3.4), N m^2.
        gamma0_n: shear stiffness of the unloaded spring (3.4), N (unused here:
            shear flexibility is neglected, as in the thesis; the virtual neck's
            rod model uses it).
        free_length_m: L0, m.
        torsion_nm2: torsion rigidity of the unloaded spring about its axis,
            E I L0 / (pi D Na) = E I L0 / (2 pi R Na) (Timoshenko: twisting the
            spring bends its wire), N m^2; used by the virtual neck's rod model.
    """

    inertia_m4: float
    rate_n_per_m: float
    alpha0_n: float
    beta0_nm2: float
    gamma0_n: float
    free_length_m: float
    torsion_nm2: float


#: Table 3.2 as printed (I, K, beta0), with alpha0 = K L0 and gamma0 from the
#: same handbook moduli (G = 79.3 GPa, E = 207 GPa) that reproduce it (gamma0 and
#: the torsion rigidity computed from them, not printed in the thesis).
TABLE_3_2 = SpringConstants(
    inertia_m4=3.9761e-12,
    rate_n_per_m=1.9825e3,
    alpha0_n=198.25,
    beta0_nm2=0.0505,
    gamma0_n=517.5,
    free_length_m=0.1,
    torsion_nm2=0.05822,
)


def spring_constants(geometry: NeckGeometry | SpringParams, free_length_m: float | None = None,
                     ) -> SpringConstants:
    """Spring constants from the wire, coil and moduli (Eqs. 3.21, 3.22, 3.4 corrected).

    Equation 3.4 is used with the coil radius R = D/2 where the thesis prints the
    wire radius d/2 (see the module docstring): alpha0 = G I L0 / (pi Na R^3),
    beta0 = 2 E G I L0 / (pi Na R (E + 2 G)), gamma0 = E I L0 / (pi Na R^3).
    For Table 3.1 this gives K = 2000 N/m and beta0 = 0.0500 N m^2. This is the
    one place these formulas live: the virtual neck's rod model
    (:func:`neckid.twin.statics.rod_params`) takes its rigidities from here.

    Args:
        geometry: a neck with a ``spring`` block, or the :class:`SpringParams`
            themselves (then ``free_length_m`` is required).
        free_length_m: L0, m; by default the neck's ``length_m``.
    """
    if isinstance(geometry, NeckGeometry):
        if geometry.spring is None:
            raise InputError(f"neck {geometry.name!r}: has no spring parameters")
        sp = geometry.spring
        L0 = geometry.length_m if free_length_m is None else float(free_length_m)
    else:
        sp = geometry
        if free_length_m is None:
            raise InputError("spring_constants: free_length_m is required with SpringParams")
        L0 = float(free_length_m)
    d, D, Na = sp.wire_diameter_m, sp.coil_diameter_m, sp.active_coils
    G, E = sp.shear_modulus_pa, sp.elastic_modulus_pa
    R = 0.5 * D
    inertia = math.pi * d**4 / 64.0
    rate = G * d**4 / (64.0 * Na * R**3)
    alpha0 = G * inertia * L0 / (math.pi * Na * R**3)
    beta0 = 2.0 * E * G * inertia * L0 / (math.pi * Na * R * (E + 2.0 * G))
    gamma0 = E * inertia * L0 / (math.pi * Na * R**3)
    torsion = E * inertia * L0 / (math.pi * D * Na)
    return SpringConstants(inertia, rate, alpha0, beta0, gamma0, L0, torsion)


def loaded_bending_stiffness(constants: SpringConstants, length_m: ArrayLike) -> np.ndarray:
    """beta_s = beta0 L / L0 (Equation 3.3): the coils per length rise as L0 / L, N m^2."""
    return constants.beta0_nm2 * np.asarray(length_m, float) / constants.free_length_m


class SpringState(NamedTuple):
    """Static equilibrium of the spring neck at a set of n poses.

    Attributes:
        cable_lengths: (n, 3), m, Equation 4.11 at the solved platform position.
        tensions: (n, 3), N, >= ``min_tension_n``.
        s0: (n,), m, tip offset along the bending direction beta (parasitic motion).
        t0: (n,), m, tip height (vertical length of the bent spring).
        u0: (n,), m, tip offset perpendicular to the bending plane (0 for planar
            bending; see the module docstring).
        position: (n, 3), m, P_o, the platform origin in the base frame.
        compressed_length: (n,), m, L = L0 - F2 / K, the arc length of the spring.
        axial_force: (n,), N, F2, the vertical compression of the spring.
        bending_stiffness: (n,), N m^2, beta_s = beta0 L / L0.
        residual: (n,), m, largest misfit of the equilibrium equations at the
            solution (tip positions, tip slopes times L0, arc length).
        converged: (n,), bool: residual below 1000 tol and every tension >=
            ``min_tension_n`` (False: no feasible equilibrium was found).
    """

    cable_lengths: np.ndarray
    tensions: np.ndarray
    s0: np.ndarray
    t0: np.ndarray
    u0: np.ndarray
    position: np.ndarray
    compressed_length: np.ndarray
    axial_force: np.ndarray
    bending_stiffness: np.ndarray
    residual: np.ndarray
    converged: np.ndarray


# Below this |w^2 z^2| the beam-column shape functions use their series: the
# closed forms divide by w^2 and lose all precision as the axial load vanishes.
_SERIES_BELOW = 1e-3
# Gauss-Legendre nodes for the arc length. The slope is a smooth trigonometric
# function of z (w t0 < 2.9 over the workspace up to 5 kg), so 8 nodes give the
# cable lengths within 2e-10 m of a 24-node rule.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def _shape_functions(w2: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """f1 = sin(wz)/w, f2 = (1 - cos wz)/w^2, f3 = (z - sin(wz)/w)/w^2 for any sign of w^2.

    They solve s'' + w^2 s = q0 + q1 z with s(0) = s'(0) = 0: s = q0 f2 + q1 f3,
    s' = q0 f1 + q1 f2. Smooth in w^2 through 0 (no axial load) and below it
    (a transient tensile load during Newton iterations).
    """
    x = w2 * z * z
    small = np.abs(x) < _SERIES_BELOW
    k = np.sqrt(np.abs(np.where(small, 1.0, w2)))
    kz = k * z
    pos = w2 > 0
    sn = np.where(pos, np.sin(kz), np.sinh(kz))
    cs = np.where(pos, np.cos(kz), np.cosh(kz))
    w2s = np.where(small, 1.0, w2)
    f1 = sn / k
    f2 = (1.0 - cs) / w2s
    f3 = (z - f1) / w2s
    z2 = z * z
    f1s = z * (1.0 - x / 6.0 + x * x / 120.0)
    f2s = z2 * (0.5 - x / 24.0 + x * x / 720.0)
    f3s = z2 * z * (1.0 / 6.0 - x / 120.0 + x * x / 5040.0)
    return np.where(small, f1s, f1), np.where(small, f2s, f2), np.where(small, f3s, f3)


class _Problem:
    """The equilibrium equations for n poses; unknowns v = (X, Y, t0, T_a, T_b)."""

    def __init__(self, alpha_rad, beta_rad, weight_n, geometry, constants, min_tension, slack,
                 com_height):
        self.n = alpha_rad.size
        phi_rad = np.asarray(geometry.cable_angles_rad)
        self.A = anchor_points(geometry.base_radius_m, phi_rad)  # (3, 3) rows i
        Bp = anchor_points(geometry.platform_radius_m, phi_rad)
        R = rotation_matrix(alpha_rad, beta_rad)  # (n, 3, 3)
        self.RB = np.einsum("nij,kj->nki", R, Bp)  # (n, 3 cables, 3 coords)
        self.com = com_height * R[:, :, 2]  # lever arm of the weight, (n, 3)
        self.tan_x = np.tan(alpha_rad) * np.cos(beta_rad)
        self.tan_y = np.tan(alpha_rad) * np.sin(beta_rad)
        self.weight = weight_n
        self.c = constants
        self.min_tension = min_tension
        self.slack = slack  # (n,) index of the low cable
        self.active = np.stack([(slack + 1) % 3, (slack + 2) % 3], axis=-1)  # the solved cables

    def tensions(self, v: np.ndarray) -> np.ndarray:
        T = np.full((v.shape[0], 3), self.min_tension)
        rows = np.arange(v.shape[0])
        T[rows, self.active[:, 0]] = v[:, 3]
        T[rows, self.active[:, 1]] = v[:, 4]
        return T

    def loads(self, v: np.ndarray):
        """Force and moment (about P_o) of cables and weight on the platform, and the lengths."""
        P = v[:, :3]
        d = self.A[None, :, :] - (P[:, None, :] + self.RB)  # B_i -> A_i, (n, 3, 3)
        ell = np.linalg.norm(d, axis=-1)
        T = self.tensions(v)
        f = d * (T / ell)[..., None]  # cable forces on the platform
        F = f.sum(axis=1)
        F[:, 2] -= self.weight
        M = np.cross(self.RB, f).sum(axis=1)
        if np.any(self.com):
            # the weight (0, 0, -W) at P_o + com: com x (0, 0, -W) = (-W com_y, W com_x, 0)
            M[:, 0] -= self.weight * self.com[:, 1]
            M[:, 1] += self.weight * self.com[:, 0]
        return F, M, ell, T

    def residual(self, v: np.ndarray, full: bool = False):
        X, Y, t0 = v[:, 0], v[:, 1], v[:, 2]
        F, M, ell, T = self.loads(v)
        P = -F[:, 2]  # vertical compression (F2 of Eq. 4.16, Eq. 3.20)
        L = self.c.free_length_m - P / self.c.rate_n_per_m
        bs = loaded_bending_stiffness(self.c, L)
        w2 = P / bs
        # Eq. 4.16 in x and y: s'' + w^2 s = q0 + q1 z (moment of the tip loads about r(z)).
        qx0 = (M[:, 1] + t0 * F[:, 0] + P * X) / bs
        qx1 = -F[:, 0] / bs
        qy0 = (-M[:, 0] + t0 * F[:, 1] + P * Y) / bs
        qy1 = -F[:, 1] / bs
        f1, f2, f3 = _shape_functions(w2, t0)
        # arc length by Gauss-Legendre on [0, t0]
        zg = 0.5 * t0[:, None] * (1.0 + _GL_X[None, :])
        g1, g2, _ = _shape_functions(w2[:, None], zg)
        sx = qx0[:, None] * g1 + qx1[:, None] * g2
        sy = qy0[:, None] * g1 + qy1[:, None] * g2
        arc = 0.5 * t0 * (np.sqrt(1.0 + sx * sx + sy * sy) @ _GL_W)
        L0 = self.c.free_length_m
        r = np.stack([
            qx0 * f2 + qx1 * f3 - X,
            L0 * (qx0 * f1 + qx1 * f2 - self.tan_x),
            qy0 * f2 + qy1 * f3 - Y,
            L0 * (qy0 * f1 + qy1 * f2 - self.tan_y),
            arc - L,
        ], axis=-1)
        r[t0 <= 0.0] = np.inf  # the spring top cannot pass its base
        if full:
            return r, dict(ell=ell, T=T, P=P, L=L, bs=bs)
        return r


def _pull_vector(alpha_rad, beta_rad, weight, geometry, c) -> np.ndarray:
    """First-order estimate of sum_i T_i e_i (e_i the horizontal unit vector of cable i), N, (n, 2).

    Pure bending into an arc: the cables give a moment ~ a T along the whole
    spring, the weight W a moment W (s0 - s(z)), whose mean over the arc is
    W alpha L / 3. Holding the tilt needs alpha beta_s / L of mean moment, so
    a |sum T_i e_i| = alpha (beta0 / L0 - W L / 3) (beta_s / L = beta0 / L0).
    A negative value means the weight alone would bend the neck further than
    commanded, and the cables on the far side must hold it back.
    """
    L = np.maximum(c.free_length_m - weight / c.rate_n_per_m, 0.2 * c.free_length_m)
    mag = alpha_rad * (c.beta0_nm2 / c.free_length_m - weight * L / 3.0) / geometry.base_radius_m
    return mag[:, None] * np.stack([np.cos(beta_rad), np.sin(beta_rad)], axis=-1)


def _initial_guess(alpha_rad, beta_rad, weight, pull, geometry, c, min_tension, slack, active):
    """Tensions that give ``pull`` with the low cable at ``min_tension``; an arc for the shape."""
    phi_rad = np.asarray(geometry.cable_angles_rad)
    e = np.stack([np.cos(phi_rad), np.sin(phi_rad)], axis=-1)  # (3, 2)
    need = pull - min_tension * e[slack]
    Mx = np.stack([e[active[:, 0]], e[active[:, 1]]], axis=-1)  # (n, 2, 2), columns = cables
    Ta = np.linalg.solve(Mx, need[..., None])[..., 0]
    P = weight + Ta.sum(axis=1) + min_tension
    L = np.maximum(c.free_length_m - P / c.rate_n_per_m, 0.2 * c.free_length_m)
    s0, t0 = arc_offsets(alpha_rad, 1.0)
    s0, t0 = s0 * L, t0 * L
    return np.stack([s0 * np.cos(beta_rad), s0 * np.sin(beta_rad), t0, Ta[:, 0], Ta[:, 1]], axis=-1)


# Central-difference steps of the Jacobian: m, m, m, N, N.
_STEPS = np.array([1e-7, 1e-7, 1e-7, 1e-6, 1e-6])


def _newton(residual, v: np.ndarray, steps: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """Damped Newton, vectorised over poses (:func:`neckid.kinematics.newton.damped_newton`).

    Args:
        residual: ``residual(idx, x)`` -> (m, k) misfits of the poses ``idx`` at
            unknowns x (m, k), all in metres so one max-norm measures them.
        v: (n, k) start. steps: (k,) central-difference steps of the Jacobian.

    The step is halved (up to 11 times) until the max-norm of the residual
    falls; a pose with no descent stops where it is (its feasibility is judged
    by the caller).
    """
    # One residual call per Jacobian direction: the arc-length quadrature is a BLAS
    # product over rows, whose round-off would otherwise change with the batch.
    return damped_newton(residual, v, steps, tol=tol, max_iter=max_iter, central=True,
                         halvings=11, accept_last=False, stacked=False).x


def _problem_residual(prob: "_Problem"):
    return lambda idx, x: _sub(prob, idx).residual(x)


def _sub(prob: _Problem, idx: np.ndarray) -> _Problem:
    """A view of ``prob`` restricted to the poses ``idx``."""
    if idx.size == prob.n and np.array_equal(idx, np.arange(prob.n)):
        return prob
    s = object.__new__(_Problem)
    s.__dict__.update(prob.__dict__)
    s.n = idx.size
    for key in ("RB", "com", "tan_x", "tan_y", "weight", "slack", "active"):
        setattr(s, key, getattr(prob, key)[idx])
    return s


def _feasible(T: np.ndarray, r: np.ndarray, min_tension: float, tol: float) -> np.ndarray:
    slack_ok = T.min(axis=1) >= min_tension - 1e-9 * (1.0 + np.abs(T).max(axis=1))
    return slack_ok & (max_norm(r) < 1e3 * tol)


def spring_static(
    alpha_rad: ArrayLike,
    beta_rad: ArrayLike,
    payload_kg: ArrayLike,
    geometry: NeckGeometry,
    *,
    min_tension_n: float = 0.0,
    constants: SpringConstants | None = None,
    com_height_m: float = 0.0,
    tol: float = 1e-12,
    max_iter: int = 40,
) -> SpringState:
    """Static equilibrium of the spring neck at commanded poses (Section 4.1, Eqs. 4.11-4.17).

    For each pose the platform is held at inclination alpha and orientation beta
    by the three cables against the spring and the weight of the platform
    (``geometry.spring.platform_mass_kg``) plus the payload. The unknowns (tip
    position X, Y, t0 and two tensions) solve the linear beam-column (4.16) in
    both horizontal directions with the boundary conditions 4.17, and the arc-
    length condition L = L0 - F2/K (3.19, 3.20), by Newton's method vectorised
    over the poses. The redundancy is resolved by least effort (module
    docstring): the cable most opposite to the needed pull (normally the one
    most opposite to beta) carries ``min_tension_n``.

    Args:
        alpha_rad: inclination, rad, shape (n,) (or scalar), 0 <= alpha < pi/2.
        beta_rad: orientation, rad, broadcastable with ``alpha_rad``.
        payload_kg: payload on the platform, kg, >= 0, broadcastable.
        geometry: a neck of kind ``spring``.
        min_tension_n: tension of the least-loaded cable, N (the pretension; 0 =
            slack). Larger values compress the spring more and lower t0.
        constants: spring constants; by default :func:`spring_constants` of the
            geometry (e.g. pass :data:`TABLE_3_2` for the thesis's printed values).
        com_height_m: height of the payload's centre of mass above the platform
            origin along the platform normal, m (0: on the platform centre).
        tol: Newton tolerance on the residual, m.
        max_iter: Newton iteration limit.

    Returns:
        :class:`SpringState`. Where no feasible equilibrium was found
        (``converged`` False) the fields hold Newton's last, finite iterate.

    Raises:
        InputError: a neck without spring parameters, alpha outside [0, pi/2), a
            negative payload or ``min_tension_n``, or non-finite input.
    """
    if geometry.spring is None:
        raise InputError(f"neck {geometry.name!r}: has no spring parameters")
    a, b, m = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float),
                                  np.asarray(payload_kg, float))
    shape = a.shape
    a, b, m = (np.ascontiguousarray(x).reshape(-1) for x in (a, b, m))
    for name, x in (("alpha_rad", a), ("beta_rad", b), ("payload_kg", m)):
        if not np.isfinite(x).all():
            raise InputError(f"{name}: must be finite")
    if a.size and (a.min() < 0.0 or a.max() >= 0.5 * math.pi):
        raise InputError(f"alpha_rad: must be in [0, pi/2), got range [{a.min()}, {a.max()}]")
    if m.size and m.min() < 0.0:
        raise InputError(f"payload_kg: must be >= 0, got {m.min()}")
    if not (math.isfinite(min_tension_n) and min_tension_n >= 0.0):
        raise InputError(f"min_tension_n: must be a finite number >= 0, got {min_tension_n!r}")
    c = spring_constants(geometry) if constants is None else constants
    weight = (m + geometry.spring.platform_mass_kg) * STANDARD_GRAVITY
    phi_rad = np.asarray(geometry.cable_angles_rad)
    pull = _pull_vector(a, b, weight, geometry, c)
    # The low cable: the one most opposite to the direction the cables must pull.
    pull_dir = np.where(np.hypot(pull[:, 0], pull[:, 1]) > 0.0,
                        np.arctan2(pull[:, 1], pull[:, 0]), b)
    order = np.argsort(np.cos(pull_dir[:, None] - phi_rad[None, :]), axis=1, kind="stable")
    slack = order[:, 0]
    prob = _Problem(a, b, weight, geometry, c, min_tension_n, slack, com_height_m)
    v0 = _initial_guess(a, b, weight, pull, geometry, c, min_tension_n, slack, prob.active)
    v = _newton(_problem_residual(prob), v0, _STEPS, tol, max_iter)
    r, extra = prob.residual(v, full=True)
    ok = _feasible(extra["T"], r, min_tension_n, tol)
    if not ok.all():
        # Another low cable: restart from the first solution with the tensions shifted by a
        # common amount (nearly a pure compression) so the new low cable is at the minimum.
        idx = np.nonzero(~ok)[0]
        T1 = extra["T"][idx]
        best = np.full(idx.size, np.inf)
        for choice in (1, 2):
            sl = order[idx, choice]
            pb = _Problem(a[idx], b[idx], weight[idx], geometry, c, min_tension_n, sl, com_height_m)
            guess = _initial_guess(a[idx], b[idx], weight[idx], pull[idx], geometry, c,
                                   min_tension_n, sl, pb.active)
            rows = np.arange(idx.size)
            shifted = T1 - T1[rows, sl][:, None] + min_tension_n
            usable = np.isfinite(v[idx]).all(axis=1) & np.isfinite(shifted).all(axis=1)
            guess[usable, :3] = v[idx][usable, :3]
            guess[usable, 3] = shifted[rows, pb.active[:, 0]][usable]
            guess[usable, 4] = shifted[rows, pb.active[:, 1]][usable]
            vv = _newton(_problem_residual(pb), guess, _STEPS, tol, max_iter)
            rr, ee = pb.residual(vv, full=True)
            good = _feasible(ee["T"], rr, min_tension_n, tol)
            better = good & (ee["T"].sum(axis=1) < best)
            if better.any():
                j = idx[better]
                v[j], r[j] = vv[better], rr[better]
                for key in extra:
                    extra[key][j] = ee[key][better]
                best[better] = ee["T"].sum(axis=1)[better]
    T = extra["T"]
    converged = _feasible(T, r, min_tension_n, tol)
    # The solved tensions of a cable that should be slack come out at -1e-15 N: rounding.
    T = np.where(converged[:, None], np.maximum(T, min_tension_n), T)
    res = np.abs(r).max(axis=1)
    X, Y, t0 = v[:, 0], v[:, 1], v[:, 2]
    cb, sb = np.cos(b), np.sin(b)
    s0 = X * cb + Y * sb
    u0 = -X * sb + Y * cb
    position = v[:, :3].copy()
    out = SpringState(
        cable_lengths=extra["ell"].reshape(shape + (3,)),
        tensions=T.reshape(shape + (3,)),
        s0=s0.reshape(shape),
        t0=t0.reshape(shape),
        u0=u0.reshape(shape),
        position=position.reshape(shape + (3,)),
        compressed_length=extra["L"].reshape(shape),
        axial_force=extra["P"].reshape(shape),
        bending_stiffness=extra["bs"].reshape(shape),
        residual=res.reshape(shape),
        converged=converged.reshape(shape),
    )
    return out


def planar_one_cable_tension(theta_x_rad: ArrayLike, geometry: NeckGeometry,
                             payload_kg: float = 0.0, *, constants: SpringConstants | None = None,
                             tol: float = 1e-12, max_iter: int = 40) -> np.ndarray | float:
    """Tension of the one pulling cable in the planar analysis of Section 3.3.1.1, N.

    Equations 3.8 to 3.20 with T3 = m_e = 0 (Figure 3.5): one cable, from the
    base at distance b from the axis to the platform at distance a, bends the
    spring until the platform is tilted by theta_x. Unknowns: T1, the tip offset
    y_b and the tip height h. Equations:

    * the deflection 3.8, written as beta_s y'' = M + P (y_b - y) + H (h - z)
      with P = m0 g + T1 cos(alpha1) (3.9), H = -T1 sin(alpha1) and
      M = T1 a cos(theta_x - alpha1) the cable's moment about the platform
      centre, i.e. 3.8 with a0 = (M + H h)/P and a1 = -H/P (3.10, 3.11); solved
      in a form that never divides by cos(w h), unlike 3.12/3.13;
    * the tip conditions y(h) = y_b (3.12) and y'(h) = tan(theta_x) (3.13; the
      thesis writes theta_x ~ y', the same to first order);
    * the cable angle alpha1 from the geometry (3.15, 3.16);
    * the compressed length L = L0 - P/K (3.19, 3.20), equal to the arc length
      of the deflected spring over [0, h] (3.14 is its small-slope form).

    The thesis takes L for the vertical extent of the spring in 3.10 to 3.13;
    here that is h, so this function is exactly :func:`spring_static` at
    beta = phi_1 (the direction of cable 1), where cables 2 and 3 are slack.
    m0 is the platform's mass from the geometry; ``payload_kg`` adds m_e at the
    platform centre (r_y = 0).

    Comparison with the thesis (T1 = 60.392 N at 40 deg): this function gives
    8.416 N with the module's constants (beta0 = 0.0500 N m^2, K = 2000 N/m,
    m0 = 0.1 kg), 51.98 N or 86.1 % below; 8.505 N (-85.9 %) with Table 3.2's
    constants and 92.46 N (+53.1 %) with beta0 = 0.50 (Eq. 3.4 as printed).
    The thesis's number needs beta0 = 0.334 N m^2; see the module docstring,
    "The 60.392 N reference", for why.

    Args:
        theta_x_rad: bending angle(s), rad, in [0, pi/2).
        geometry: a neck of kind ``spring`` (a = platform radius, b = base radius).
        payload_kg: external payload m_e, kg (the thesis: 0).
        constants: spring constants, by default :func:`spring_constants`.

    Returns:
        T1, N, a float for a scalar input, else an array of theta's shape. A
        negative value means the weight alone bends the neck past theta_x (a
        second cable would have to hold it back); NaN where Newton failed.
    """
    if geometry.spring is None:
        raise InputError(f"neck {geometry.name!r}: has no spring parameters")
    th = np.asarray(theta_x_rad, float)
    scalar = th.ndim == 0
    th = th.reshape(-1)
    if not np.isfinite(th).all() or (th.size and (th.min() < 0.0 or th.max() >= 0.5 * math.pi)):
        raise InputError("theta_x_rad: must be finite and in [0, pi/2)")
    if not (math.isfinite(payload_kg) and payload_kg >= 0.0):
        raise InputError(f"payload_kg: must be a finite number >= 0, got {payload_kg!r}")
    c = spring_constants(geometry) if constants is None else constants
    a, b = geometry.platform_radius_m, geometry.base_radius_m
    L0, K = c.free_length_m, c.rate_n_per_m
    W = (geometry.spring.platform_mass_kg + payload_kg) * STANDARD_GRAVITY
    cos_t, sin_t, tan_t = np.cos(th), np.sin(th), np.tan(th)

    def residual(idx, x, full=False):
        T1, yb, h = x[:, 0], x[:, 1], x[:, 2]
        d_h = yb + a * cos_t[idx] - b          # Delta_1 (3.15): cable's horizontal run
        h1 = h - a * sin_t[idx]                # h_1: its vertical run
        ell = np.hypot(d_h, h1)                # L_1 (3.16)
        sa, ca = d_h / ell, h1 / ell           # sin, cos alpha_1
        P = W + T1 * ca                        # 3.9 times beta_s
        H = -T1 * sa
        M = T1 * a * (ca * cos_t[idx] + sa * sin_t[idx])
        L = L0 - P / K                         # 3.19, 3.20
        bs = loaded_bending_stiffness(c, L)    # 3.3
        w2 = P / bs
        q0 = (M + P * yb + H * h) / bs
        q1 = -H / bs
        f1, f2, f3 = _shape_functions(w2, h)
        zg = 0.5 * h[:, None] * (1.0 + _GL_X[None, :])
        g1, g2, _ = _shape_functions(w2[:, None], zg)
        slope = q0[:, None] * g1 + q1[:, None] * g2
        arc = 0.5 * h * (np.sqrt(1.0 + slope * slope) @ _GL_W)
        r = np.stack([q0 * f2 + q1 * f3 - yb, L0 * (q0 * f1 + q1 * f2 - tan_t[idx]), arc - L],
                     axis=-1)
        r[h <= 0.0] = np.inf
        return r

    # Start: pure bending (see _pull_vector), an arc of the compressed length.
    L_w = max(L0 - W / K, 0.2 * L0)
    T0 = th * (c.beta0_nm2 / L0 - W * L_w / 3.0) / a
    L_g = np.maximum(L0 - (W + T0) / K, 0.2 * L0)
    s0, t0 = arc_offsets(th, 1.0)
    v0 = np.stack([T0, s0 * L_g, t0 * L_g], axis=-1)
    v = _newton(residual, v0, np.array([1e-6, 1e-7, 1e-7]), tol, max_iter)
    bad = max_norm(residual(np.arange(th.size), v)) >= 1e3 * tol
    T1 = np.where(bad, np.nan, v[:, 0])
    return float(T1[0]) if scalar else T1.reshape(np.shape(theta_x_rad))
