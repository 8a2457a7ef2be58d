"""Physics of the rod statics against independent oracles."""

import numpy as np
import pytest

from neckid.kinematics import arc_offsets, cable_lengths, rotation_matrix
from neckid.necks import get_neck
from neckid.twin import TwinConfig, VirtualNeck
from neckid.twin.rod import RodParams, so3_exp_and_v, solve_rod

L0, B = 0.107, 0.23


def _const_load(F, M):
    F, M = np.atleast_2d(F), np.atleast_2d(M)

    def load(p, R, idx):
        return np.broadcast_to(F, (len(idx), 3))[: len(idx)] if len(F) == 1 else F[idx], \
            np.broadcast_to(M, (len(idx), 3)) if len(M) == 1 else M[idx]
    return load


def test_exp_map_is_a_rotation_and_matches_axis_angle():
    rng = np.random.default_rng(1)
    phi = rng.normal(size=(50, 3)) * rng.choice([1e-6, 0.1, 2.0], size=(50, 1))
    E, _ = so3_exp_and_v(phi)
    assert np.allclose(E @ E.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(E), 1.0)
    # The rotation axis is fixed by the rotation.
    assert np.allclose(np.einsum("nij,nj->ni", E, phi), phi, atol=1e-12)


def test_pure_end_moment_gives_a_circular_arc_matching_cc():
    rod = RodParams(L0, 12, B, B / 1.45, 5e3)
    M = np.array([[0.0, 0.3, 0.0], [-0.2, 0.1, 0.0], [0.05, -0.4, 0.0]])
    sol = solve_rod(rod, _const_load(np.zeros(3), M), 3, keep_shape=True)
    assert sol.converged.all()
    alpha = np.linalg.norm(M, axis=1) * L0 / B          # Euler-Bernoulli: curvature M / B
    beta = np.arctan2(-M[:, 0], M[:, 1])                 # bending towards M x e_z ... direction
    s0, t0 = arc_offsets(alpha, L0)
    expect = np.stack([s0 * np.cos(beta), s0 * np.sin(beta), t0], axis=1)
    assert np.allclose(sol.shape.tip_position_m, expect, atol=1e-6 * L0)
    assert np.allclose(sol.shape.tip_rotation, rotation_matrix(alpha, beta), atol=1e-6)
    # Every node lies on one circle of radius B/|M| (centre on the bending axis).
    P = sol.shape.positions_m
    radius = B / np.linalg.norm(M, axis=1)
    centre = np.stack([radius * np.cos(beta), radius * np.sin(beta), 0 * radius], axis=1)
    dist = np.linalg.norm(P - centre[:, None, :], axis=2)
    assert np.allclose(dist, radius[:, None], rtol=1e-9)


def test_cantilever_tip_load_matches_euler_bernoulli():
    for N in (16, 32):
        rod = RodParams(L0, N, B, B / 1.45, 1e12)
        P = 1e-3 * B / L0**2                            # tiny load: linear regime
        sol = solve_rod(rod, _const_load([P, 0, 0], np.zeros(3)), 1)
        delta = P * L0**3 / (3 * B)
        slope = P * L0**2 / (2 * B)
        tip = sol.shape.tip_position_m[0]
        assert tip[0] == pytest.approx(delta, rel=3.0 / N**2 + 1e-4)
        assert sol.shape.tip_rotation[0, 0, 2] == pytest.approx(np.sin(slope), rel=3.0 / N**2 + 1e-4)


def test_platform_and_whole_neck_are_in_equilibrium():
    neck = VirtualNeck("thesis-soft")
    theta = np.array([[2.0, -0.9, -1.0], [0.5, 1.5, -1.2]])
    res = neck.settle(theta, [0.7, 0.2], keep_shape=True)
    assert res.converged.all()
    cfg, built = neck.config, neck.built
    g = np.array([0, 0, -cfg.loads.gravity_m_s2])
    for k in range(2):
        R, p = res.rotation[k], res.position_m[k]
        Bw = p + built.platform_anchors_m @ R.T
        d = built.base_anchors_m - Bw
        F_c = d / np.linalg.norm(d, axis=1)[:, None] * res.tensions_n[k][:, None]
        # Whole neck (rod + platform): cables, gravity, clamp reaction -n0, -m0.
        off = cfg.loads.payload_com_offset_m
        c_pl = p + R @ np.array([0, 0, cfg.loads.platform_com_height_m])
        c_pay = p + R @ np.array([off[0], off[1], cfg.loads.payload_com_height_m])
        w_pl = cfg.loads.platform_mass_kg * g
        w_pay = [0.7, 0.2][k] * g
        S = res.shape_m[k]
        mids = 0.5 * (S[1:] + S[:-1])
        w_rod = neck.rod.mass_per_length_kg_m * neck.rod.step_m * g
        F = F_c.sum(0) + w_pl + w_pay + w_rod * len(mids) - res.base_force_n[k]
        M = (np.cross(Bw, F_c).sum(0) + np.cross(c_pl, w_pl) + np.cross(c_pay, w_pay)
             + np.cross(mids, w_rod).sum(0) - res.base_moment_n_m[k])
        scale = max(np.abs(F_c).max(), 1.0)
        assert np.abs(F).max() < 1e-6 * scale
        assert np.abs(M).max() < 1e-4 * scale * L0       # midpoint rule for the self-weight


def test_slack_cable_carries_zero_tension():
    neck = VirtualNeck("thesis-soft", TwinConfig().ideal().replace(cables={"pretension_m": 0.0}))
    # Wind cable 1 in, pay the others far out: they go slack.
    res = neck.settle([2.0, -2.0, -2.0])
    assert res.converged.all()
    assert res.tensions_n[0, 0] > 1.0
    assert res.tensions_n[0, 1] == 0.0 and res.tensions_n[0, 2] == 0.0
    assert (res.cable_lengths_m[0, 1:] < res.free_lengths_m[0, 1:]).all()


def test_rotating_a_command_by_120_deg_rotates_the_orientation():
    neck = VirtualNeck("thesis-soft", TwinConfig().ideal())
    th = np.array([1.7, -0.4, -0.9])
    res = neck.settle(np.stack([th, np.roll(th, 1), np.roll(th, 2)]), 0.4)
    assert res.converged.all()
    assert np.allclose(res.inclination_rad, res.inclination_rad[0], atol=1e-9)
    d = np.degrees(np.diff(res.orientation_rad)) % 360.0
    assert np.allclose(d, 120.0, atol=1e-6)
    assert np.allclose(np.sort(res.tensions_n[1]), np.sort(res.tensions_n[0]), atol=1e-7)


def test_zero_motor_angles_stand_straight_without_gravity():
    cfg = TwinConfig().replace(loads={"gravity_m_s2": 0.0}, cables={"pretension_m": 0.0})
    neck = VirtualNeck("thesis-soft", cfg, seed=5)
    res = neck.settle([0.0, 0.0, 0.0])
    assert res.inclination_rad[0] < 1e-9
    assert np.allclose(res.tensions_n, 0.0)


def test_cc_cable_lengths_of_the_arc():
    """The arc of a pure moment has exactly the CC cable lengths (Eq. 4.11)."""
    g = get_neck("thesis-soft")
    rod = RodParams(g.length_m, 8, B, B / 1.45, 5e3)
    M = np.array([[0.0, 0.5, 0.0]])
    sol = solve_rod(rod, _const_load(np.zeros(3), M), 1)
    from neckid.kinematics import anchor_points
    phi = np.asarray(g.cable_angles_rad)
    A = anchor_points(g.base_radius_m, phi)
    Bp = anchor_points(g.platform_radius_m, phi)
    Bw = sol.shape.tip_position_m[0] + Bp @ sol.shape.tip_rotation[0].T
    alpha = 0.5 * g.length_m / B
    assert np.allclose(np.linalg.norm(Bw - A, axis=1), cable_lengths(alpha, 0.0, g), atol=1e-9)


def test_a_singular_problem_does_not_disturb_the_rest_of_the_batch():
    """One problem of the batch starts with a torsion unknown so large (1e12 in units
    of B/L0) that a forward-difference step cannot change it in float64: its Jacobian
    has an exactly zero column, NaN-free but singular. The other problems must take
    their own Newton steps and reach what they reach when solved alone."""
    rod = RodParams(L0, 12, B, B / 1.45, 5e3)
    M = np.array([[0.0, 0.3, 0.0], [-0.2, 0.1, 0.0], [0.05, -0.4, 0.0], [0.1, 0.1, 0.0]])
    F = np.array([[0.1, 0.0, -1.0], [0.0, 0.3, -0.5], [-0.2, 0.1, -2.0], [0.0, 0.0, -1.0]])
    n0, m0 = np.zeros((4, 3)), np.zeros((4, 3))
    m0[3, 2] = 1e12 * rod.moment_scale_n_m
    batch = solve_rod(rod, _const_load(F, M), 4, x0=(n0, m0))
    alone = solve_rod(rod, _const_load(F[:3], M[:3]), 3, x0=(n0[:3], m0[:3]))
    assert alone.converged.all()
    assert batch.converged[:3].all()
    assert not batch.converged[3]
    assert np.allclose(batch.base_force_n[:3], alone.base_force_n, rtol=0, atol=1e-12)
    assert np.allclose(batch.base_moment_n_m[:3], alone.base_moment_n_m, rtol=0, atol=1e-12)
    # The equilibrium itself: with no gravity, n(0) = n(L0) = F at the tip.
    assert np.allclose(batch.base_force_n[:3], F[:3], atol=1e-9)


def test_the_spring_rod_takes_its_rigidities_from_the_one_spring_model():
    """The twin's spring backbone uses the constants of kinematics.spring (Eq. 3.4 with
    the coil radius), scaled by the config; the torsion rigidity E I L0 / (pi D Na)
    equals gamma0 R^2 / 2 (the same Timoshenko coil formulas, R = D / 2)."""
    from neckid.kinematics.spring import TABLE_3_2, spring_constants

    neck = VirtualNeck("spring")
    c = spring_constants(neck.geometry)
    rc = neck.config.rod
    assert neck.rod.bending_n_m2 == pytest.approx(c.beta0_nm2 * rc.bending_scale, rel=1e-15)
    assert neck.rod.axial_n == pytest.approx(c.alpha0_n * rc.axial_scale, rel=1e-15)
    assert neck.rod.shear_n == pytest.approx(c.gamma0_n * rc.bending_scale, rel=1e-15)
    assert neck.rod.torsion_n_m2 == pytest.approx(c.torsion_nm2 * rc.bending_scale, rel=1e-15)
    R = 0.5 * neck.geometry.spring.coil_diameter_m
    assert c.torsion_nm2 == pytest.approx(c.gamma0_n * R * R / 2, rel=1e-12)
    assert TABLE_3_2.torsion_nm2 == pytest.approx(TABLE_3_2.gamma0_n * 0.015**2 / 2, rel=1e-3)
    # alpha0 = K L0 (the axial rigidity of a coil spring is its rate times its length).
    assert c.alpha0_n == pytest.approx(c.rate_n_per_m * c.free_length_m, rel=1e-12)


def test_so3_exp_without_small_rotations_equals_the_masked_branch_bit_for_bit():
    # a batch with no small rotation takes the unmasked branch; one small rotation
    # appended sends the whole batch through the masked one: the same values
    phi = np.random.default_rng(3).normal(size=(40, 3)) * 0.2
    E, ve = so3_exp_and_v(phi)
    E2, ve2 = so3_exp_and_v(np.vstack([phi, [[0.0, 0.0, 1e-6]]]))
    assert np.array_equal(E, E2[:-1]) and np.array_equal(ve, ve2[:-1])
