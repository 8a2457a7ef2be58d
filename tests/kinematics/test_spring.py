"""Static model of the spring neck (thesis Sections 3.3.1 and 4.1) against independent oracles.

The oracles are built here from first principles: the cable geometry from the
anchor points, the beam-column ODE integrated by scipy, the thesis's printed
numbers. They do not call the module's private solver.
"""

import dataclasses
import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from neckid.errors import InputError
from neckid.ik import SpringIK
from neckid.kinematics import spring as sp
from neckid.kinematics.constant_curvature import anchor_points
from neckid.units import DEG2RAD, STANDARD_GRAVITY
from neckid.kinematics.rotation import rotation_matrix
from neckid.necks import get_neck



@pytest.fixture(scope="module")
def neck():
    return get_neck("spring")


def _grid(n_beta=24, alphas_deg=(5.0, 20.0, 40.0)):
    a, b = np.meshgrid(np.asarray(alphas_deg) * DEG2RAD, np.arange(n_beta) * 2 * np.pi / n_beta)
    return a.ravel(), b.ravel()


# -- constants (Equations 3.3, 3.4, 3.21, 3.22; Table 3.2) -----------------------------------

def test_constants_from_table_3_1(neck):
    c = sp.spring_constants(neck)
    assert c.inertia_m4 == pytest.approx(3.9761e-12, rel=1e-4)  # Table 3.2 prints this I
    assert c.rate_n_per_m == pytest.approx(2000.0, rel=1e-12)
    assert c.beta0_nm2 == pytest.approx(0.0500, rel=1e-12)
    # Compression stiffness is K L0 (both describe the same axial spring).
    assert c.alpha0_n == pytest.approx(c.rate_n_per_m * c.free_length_m, rel=1e-12)
    assert c.gamma0_n == pytest.approx(500.0, rel=1e-12)


def test_table_3_2_is_reproduced_by_handbook_moduli(neck):
    """Table 3.2's K = 1982.5 and beta0 = 0.0505 come from G = 79.3 GPa, E = 207 GPa, R = D/2."""
    sp_params = dataclasses.replace(neck.spring, shear_modulus_pa=79.3e9, elastic_modulus_pa=207e9)
    c = sp.spring_constants(sp_params, free_length_m=0.1)
    assert c.rate_n_per_m == pytest.approx(sp.TABLE_3_2.rate_n_per_m, rel=1e-6)
    assert c.beta0_nm2 == pytest.approx(sp.TABLE_3_2.beta0_nm2, rel=2e-3)
    # The printed Eq. 3.4 (wire radius d/2 in place of the coil radius) is 10x stiffer (0.50).
    d, D = neck.spring.wire_diameter_m, neck.spring.coil_diameter_m
    assert sp.spring_constants(neck).beta0_nm2 * D / d == pytest.approx(0.50, rel=1e-12)


def test_loaded_stiffness_scales_with_length(neck):
    c = sp.spring_constants(neck)
    assert sp.loaded_bending_stiffness(c, 0.08) == pytest.approx(0.8 * c.beta0_nm2)


# -- spring_static ---------------------------------------------------------------------------

def test_rest_pose(neck):
    st = sp.spring_static(np.zeros(3), np.array([0.0, 1.0, 4.0]), np.zeros(3), neck)
    w = neck.spring.platform_mass_kg * STANDARD_GRAVITY
    L = neck.length_m - w / sp.spring_constants(neck).rate_n_per_m
    np.testing.assert_allclose(st.tensions, 0.0, atol=0)
    np.testing.assert_allclose(st.t0, L, rtol=1e-12)
    np.testing.assert_allclose(st.s0, 0.0, atol=1e-15)
    np.testing.assert_allclose(st.cable_lengths, L, rtol=1e-12)  # a = b: straight, vertical cables
    assert st.converged.all()


def test_continuous_as_alpha_goes_to_zero(neck):
    """From every direction, tensions -> 0 linearly and lengths -> the rest length."""
    beta = np.arange(0, 360, 15.0) * DEG2RAD
    rest = sp.spring_static(np.zeros(1), np.zeros(1), np.zeros(1), neck).cable_lengths[0]
    prev = None
    for alpha in (1e-3, 1e-5, 1e-7):
        st = sp.spring_static(np.full_like(beta, alpha), beta, np.zeros_like(beta), neck)
        assert st.converged.all()
        k = st.tensions.max(axis=1) / alpha  # N/rad, must settle to a finite slope
        if prev is not None:
            np.testing.assert_allclose(k, prev, rtol=1e-2)
        prev = k
        assert np.abs(st.cable_lengths - rest).max() < 0.06 * alpha  # ~ a alpha
    assert np.all(prev > 0) and np.all(prev < 50)


def test_tensions_nonnegative_and_converged_over_workspace(neck):
    a, b = _grid(36, (0.0, 2.0, 10.0, 25.0, 40.0))
    for payload in (0.0, 0.5, 1.0, 2.0, 5.0):
        st = sp.spring_static(a, b, np.full_like(a, payload), neck)
        assert st.converged.all(), payload
        assert st.tensions.min() >= 0.0
        assert st.residual.max() < 1e-9
        # Least effort: one cable is slack at every tilted pose.
        assert np.all(st.tensions.min(axis=1) == 0.0)


def _platform_loads(state, alpha, beta, payload, geometry, com=0.0):
    """Force and moment (about P_o) of the cables and the weight, built from scratch."""
    phi = np.radians(geometry.cable_angles_deg)
    A = anchor_points(geometry.base_radius_m, phi)
    R = rotation_matrix(alpha, beta)
    RB = np.einsum("nij,kj->nki", R, anchor_points(geometry.platform_radius_m, phi))
    d = A - (state.position[:, None, :] + RB)
    f = d / np.linalg.norm(d, axis=-1, keepdims=True) * state.tensions[..., None]
    W = (payload + geometry.spring.platform_mass_kg) * STANDARD_GRAVITY
    F = f.sum(axis=1) - W[:, None] * np.array([0.0, 0.0, 1.0])
    weight = -W[:, None] * np.array([0.0, 0.0, 1.0])
    M = np.cross(RB, f).sum(axis=1) + np.cross(com * R[:, :, 2], weight)
    return F, M


@pytest.mark.parametrize("payload, com", [(0.0, 0.0), (1.0, 0.0), (0.8, 0.04)])
def test_beam_column_ode_reproduces_the_pose(neck, payload, com):
    """Integrate Eq. 4.16 (both planes) by scipy from the clamped base under the returned loads.

    The tip must land on the returned position with slope tan(alpha) along beta
    and an arc length equal to L0 - F2/K: the platform is then in equilibrium
    under cables, weight and the spring's reaction.
    """
    alpha = np.array([10.0, 25.0, 40.0, 40.0, 33.0]) * DEG2RAD
    beta = np.array([90.0, 17.0, 0.0, 200.0, 300.0]) * DEG2RAD
    pay = np.full(5, payload)
    st = sp.spring_static(alpha, beta, pay, neck, com_height_m=com)
    assert st.converged.all()
    F, M = _platform_loads(st, alpha, beta, pay, neck, com=com)
    c = sp.spring_constants(neck)
    for i in range(5):
        X, Y, t0 = st.position[i]
        P = -F[i, 2]
        assert P == pytest.approx(st.axial_force[i], rel=1e-12)
        L = c.free_length_m - P / c.rate_n_per_m
        bs = c.beta0_nm2 * L / c.free_length_m

        def rhs(z, u):  # u = (x, x', y, y', arc)
            d = np.array([X - u[0], Y - u[2], t0 - z])
            m = M[i] + np.cross(d, F[i])  # moment of the platform loads about r(z)
            return [u[1], m[1] / bs, u[3], -m[0] / bs, math.sqrt(1 + u[1] ** 2 + u[3] ** 2)]

        sol = solve_ivp(rhs, (0.0, t0), [0, 0, 0, 0, 0], rtol=1e-11, atol=1e-13)
        x, xp, y, yp, arc = sol.y[:, -1]
        assert x == pytest.approx(X, abs=1e-8)
        assert y == pytest.approx(Y, abs=1e-8)
        assert xp == pytest.approx(math.tan(alpha[i]) * math.cos(beta[i]), abs=1e-7)
        assert yp == pytest.approx(math.tan(alpha[i]) * math.sin(beta[i]), abs=1e-7)
        assert arc == pytest.approx(st.compressed_length[i], abs=1e-8)
        assert st.compressed_length[i] == pytest.approx(L, rel=1e-12)


def test_cable_lengths_are_eq_4_11_at_the_returned_position(neck):
    a, b = _grid(24)
    st = sp.spring_static(a, b, np.full_like(a, 0.7), neck)
    # a = b: the spring bends in the plane of beta without this being imposed.
    assert np.abs(st.u0).max() < 1e-12
    P = np.stack([st.s0 * np.cos(b), st.s0 * np.sin(b), st.t0], axis=-1)  # corrected P_o
    phi = np.radians(neck.cable_angles_deg)
    R = rotation_matrix(a, b)
    RB = np.einsum("nij,kj->nki", R, anchor_points(neck.platform_radius_m, phi))
    L = np.linalg.norm(P[:, None, :] + RB - anchor_points(neck.base_radius_m, phi), axis=-1)
    np.testing.assert_allclose(st.cable_lengths, L, atol=1e-12)


def test_120_degree_symmetry_permutes_the_cables(neck):
    """Rotating beta by 120 deg moves each cable's role to the next cable (phi_i + 120)."""
    a, b = _grid(12)
    pay = np.full_like(a, 0.4)
    s1 = sp.spring_static(a, b, pay, neck)
    s2 = sp.spring_static(a, b + 120 * DEG2RAD, pay, neck)
    # cable 1 (90) -> 2 (210) -> 3 (330) -> 1
    perm = [2, 0, 1]
    np.testing.assert_allclose(s2.tensions, s1.tensions[:, perm], atol=1e-9)
    np.testing.assert_allclose(s2.cable_lengths, s1.cable_lengths[:, perm], atol=1e-12)
    np.testing.assert_allclose(s2.t0, s1.t0, atol=1e-13)
    np.testing.assert_allclose(s2.s0, s1.s0, atol=1e-13)


def test_mirror_symmetry_about_cable_1(neck):
    """beta and 180 - beta mirror each other about the plane of cable 1 (x = 0)."""
    a, b = _grid(12)
    s1 = sp.spring_static(a, b, np.zeros_like(a), neck)
    s2 = sp.spring_static(a, np.pi - b, np.zeros_like(a), neck)
    np.testing.assert_allclose(s2.tensions, s1.tensions[:, [0, 2, 1]], atol=1e-9)


def test_more_payload_compresses_more(neck):
    a, b = _grid(8, (0.0, 15.0, 30.0))
    t0 = [sp.spring_static(a, b, np.full_like(a, p), neck).t0 for p in (0.0, 0.5, 1.0, 2.0)]
    assert np.all(np.diff(np.stack(t0), axis=0) < 0)


def test_pretension_is_the_redundant_parameter(neck):
    """More tension in the low cable: same pose, more tension in the others, shorter spring."""
    a = np.array([10.0, 30.0, 40.0]) * DEG2RAD
    b = np.array([45.0, 90.0, 260.0]) * DEG2RAD
    s0 = sp.spring_static(a, b, np.zeros(3), neck)
    s5 = sp.spring_static(a, b, np.zeros(3), neck, min_tension_n=5.0)
    assert s5.converged.all()
    assert np.all(s5.tensions.min(axis=1) == pytest.approx(5.0))
    assert np.all(s5.tensions > s0.tensions)  # every cable works harder for the same pose
    assert np.all(s5.t0 < s0.t0)


def test_heavy_payload_is_held_back_by_the_far_cables(neck):
    """At 5 kg the weight sags the neck past 40 deg: the cables opposite beta must pull."""
    st = sp.spring_static(np.array([40 * DEG2RAD]), np.array([90 * DEG2RAD]), np.array([5.0]), neck)
    assert st.converged.all()
    assert st.tensions[0, 0] == 0.0            # cable 1, on the bending side, is slack
    assert st.tensions[0, 1] == pytest.approx(st.tensions[0, 2], rel=1e-9) and st.tensions[0, 1] > 1
    light = sp.spring_static(np.array([40 * DEG2RAD]), np.array([90 * DEG2RAD]), np.array([0.0]), neck)
    assert light.tensions[0, 0] > 1 and light.tensions[0, 1] == 0.0


def test_tensions_continuous_where_the_pulling_side_switches(neck):
    """Near 1.75 kg at 40 deg the weight alone holds the pose; tensions pass through 0 there."""
    p = np.linspace(1.6, 1.9, 61)
    for beta_deg in (90.0, 60.0, 100.0):
        st = sp.spring_static(np.full_like(p, 40 * DEG2RAD), np.full_like(p, beta_deg * DEG2RAD), p, neck)
        assert st.converged.all()
        T = st.tensions
        assert np.abs(np.diff(T, axis=0)).max() < 0.05  # N per 5 g step, no jump
        assert T[0, 0] > 0 and T[-1, 0] == 0.0          # cable 1 pulls, then the far side
        assert T.sum(axis=1).min() < 0.03


def test_tensions_continuous_in_beta(neck):
    """The low cable changes at beta = phi_i (and opposite); nothing jumps there."""
    beta = np.arange(0.0, 360.0, 0.25) * DEG2RAD
    for payload in (0.0, 1.0, 3.0):
        st = sp.spring_static(np.full_like(beta, 40 * DEG2RAD), beta, np.full_like(beta, payload), neck)
        assert st.converged.all()
        jump = np.abs(np.diff(st.tensions, axis=0)).max()
        assert jump < 0.02 * st.tensions.max(), payload
        assert np.abs(np.diff(st.cable_lengths, axis=0)).max() < 1e-3


def test_scalar_and_empty_input(neck):
    st = sp.spring_static(0.3, 1.0, 0.2, neck)
    assert st.tensions.shape == (3,) and st.t0.shape == () and bool(st.converged)
    st = sp.spring_static(np.zeros(0), np.zeros(0), np.zeros(0), neck)
    assert st.tensions.shape == (0, 3)


def test_payload_centre_of_mass_height_adds_sag(neck):
    a, b, p = np.array([30 * DEG2RAD]), np.array([90 * DEG2RAD]), np.array([0.5])
    low = sp.spring_static(a, b, p, neck)
    high = sp.spring_static(a, b, p, neck, com_height_m=0.05)
    assert high.converged.all()
    assert high.tensions[0, 0] < low.tensions[0, 0]  # the raised weight helps the bend


def test_bad_input(neck):
    with pytest.raises(InputError):
        sp.spring_static(np.array([-0.1]), np.zeros(1), np.zeros(1), neck)
    with pytest.raises(InputError):
        sp.spring_static(np.zeros(1), np.zeros(1), np.array([-1.0]), neck)
    with pytest.raises(InputError):
        sp.spring_static(np.array([np.nan]), np.zeros(1), np.zeros(1), neck)
    with pytest.raises(InputError):
        sp.spring_static(np.zeros(1), np.zeros(1), np.zeros(1), get_neck("thesis-soft"))


# -- the planar one-cable analysis (Section 3.3.1.1) ----------------------------------------

def test_planar_equals_the_3d_model_along_cable_1(neck):
    """Two codings of the same physics: 3.8-3.20 in the plane, 4.16 in 3-D at beta = phi_1."""
    th = np.arange(0, 41, 5.0) * DEG2RAD
    t_planar = sp.planar_one_cable_tension(th, neck)
    st = sp.spring_static(th, np.full_like(th, 90 * DEG2RAD), np.zeros_like(th), neck)
    np.testing.assert_allclose(t_planar, st.tensions[:, 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(st.tensions[:, 1:], 0.0, atol=1e-12)


def test_planar_against_thesis_60_392_n(neck):
    """The thesis: T1 = 60.392 N at 40 deg. This model: 8.416 N, 86.1 % below.

    The tolerance (0.2 percentage points of deviation, i.e. +-0.12 N) only pins
    the number the docstrings report: the deviation is not a numerical error but
    a factor of ~10 in the bending stiffness. The thesis's number lies between
    its two bending stiffnesses (Table 3.2's 0.0505 and Eq. 3.4's literal 0.50)
    and needs beta0 ~ 0.334 N m^2 in this model.
    """
    ref = sp.THESIS_T1_AT_40_DEG_N
    t = sp.planar_one_cable_tension(40 * DEG2RAD, neck)
    assert isinstance(t, float)
    assert t == pytest.approx(8.416, abs=0.001)
    assert (t - ref) / ref == pytest.approx(-0.861, abs=0.002)
    base = sp.spring_constants(neck)
    t_table = sp.planar_one_cable_tension(40 * DEG2RAD, neck, constants=sp.TABLE_3_2)
    t_literal = sp.planar_one_cable_tension(40 * DEG2RAD, neck, constants=base._replace(beta0_nm2=0.5))
    assert (t_table - ref) / ref == pytest.approx(-0.859, abs=0.002)
    assert (t_literal - ref) / ref == pytest.approx(+0.531, abs=0.002)
    assert t_table < ref < t_literal
    t_fit = sp.planar_one_cable_tension(40 * DEG2RAD, neck, constants=base._replace(beta0_nm2=0.3336))
    assert t_fit == pytest.approx(ref, rel=1e-3)


def test_planar_curve_shape_vs_fitted_line(neck):
    """Like the thesis's curve (Eq. 3.23, negative intercept), T1(theta) is convex, through 0.

    (Convex from about 5 deg; below it, nearly linear and very slightly concave.)
    """
    deg = np.arange(0, 41, 1.0)
    t = sp.planar_one_cable_tension(deg * DEG2RAD, neck)
    assert t[0] == 0.0 and np.all(np.diff(t, 2)[5:] > 0)
    slope, intercept = np.polyfit(deg, t, 1)
    assert slope == pytest.approx(0.201, abs=0.001)
    assert intercept == pytest.approx(-0.391, abs=0.002)
    # The thesis's own line misses its own 40 deg value (48.65 N vs 60.392 N).
    assert sp.thesis_fitted_tension(40.0) == pytest.approx(48.648)


# -- SpringIK through the public interface ---------------------------------------------------

def test_spring_ik_is_payload_aware_and_fast(neck):
    ik = SpringIK(neck)
    th0 = ik.motor_angles(20.0, 90.0)
    th1 = ik.motor_angles(20.0, 90.0, 1.0)
    assert th0.shape == (3,) and np.isfinite(th0).all() and np.isfinite(th1).all()
    assert th0[0] > 0 and th0[1] < 0                   # cable 1 wound in, the others paid out
    assert np.abs(th1 - th0).max() > 0.05               # 1 kg compresses the spring ~5 mm
    assert np.all(ik.tensions(20.0, 90.0, 0.0) >= 0)
    rng = np.random.default_rng(0)
    n = 1000
    inc, ori, pay = rng.uniform(0, 40, n), rng.uniform(0, 360, n), rng.uniform(0, 2, n)
    ik.motor_angles(inc[:10], ori[:10], pay[:10])  # warm up
    t = time.perf_counter()
    out = ik.motor_angles(inc, ori, pay)
    elapsed = time.perf_counter() - t
    assert out.shape == (n, 3) and np.isfinite(out).all()
    assert elapsed < 1.0, elapsed
