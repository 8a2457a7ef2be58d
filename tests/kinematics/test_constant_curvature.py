"""Constant-curvature kinematics against independent oracles (thesis Section 4.2)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neckid.ik import analytical_ik
from neckid.kinematics import (
    arc_offsets,
    cable_lengths,
    cable_lengths_chord,
    forward_from_motor_angles,
    forward_kinematics,
    forward_kinematics_newton,
    forward_newton,
    motor_angles,
    motor_angles_from_lengths,
    motor_angles_scalar,
    rest_cable_length,
    rotation_matrix,
)
from neckid.kinematics.constant_curvature import _SERIES_BELOW
from neckid.necks import geometry_from_dict, get_neck, list_necks

SOFT = ("thesis-soft", "teo")


def _angle_diff_deg(a, b):
    """Signed smallest difference of two angles, deg."""
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def _forward_for(neck_name):
    """The DK of each preset, from motor angles (rad) to (alpha, beta) rad."""
    return analytical_ik(get_neck(neck_name)).forward


# -- DK(IK(x)) = x ------------------------------------------------------------------------
poses = st.tuples(
    st.floats(1e-6, 40.0, allow_nan=False),   # inclination, deg (0 is tested separately)
    st.floats(0.0, 360.0, allow_nan=False, exclude_max=True),
)


@pytest.mark.parametrize("neck", [n for n in list_necks() if n != "spring"])
@given(pose=poses)
def test_dk_of_ik_is_identity(neck, pose):
    """DK(IK(x)) = x to 1e-9 deg over the workspace (issue acceptance)."""
    inc, ori = pose
    ik = analytical_ik(get_neck(neck))
    theta = ik.motor_angles(np.array([inc]), np.array([ori]))
    res = _forward_for(neck)(theta, np.zeros(1))
    assert abs(math.degrees(res.inclination_rad[0]) - inc) < 1e-9
    assert abs(_angle_diff_deg(math.degrees(res.orientation_rad[0]), ori)) < 1e-9
    assert abs(res.residual[0]) < 1e-12  # exactly a CC pose


@settings(max_examples=40)  # each example solves the spring statics inside Gauss-Newton
@given(pose=st.tuples(st.floats(0.5, 40.0), st.floats(0.0, 360.0, exclude_max=True)),
       payload=st.sampled_from([0.0, 0.5, 1.0]))
def test_dk_of_ik_is_identity_spring(pose, payload):
    """The spring neck's DK (Gauss-Newton on its static model) inverts its IK."""
    inc, ori = pose
    ik = analytical_ik(get_neck("spring"))
    theta = ik.motor_angles(np.array([inc]), np.array([ori]), np.array([payload]))
    res = _forward_for("spring")(theta, np.array([payload]))
    assert abs(math.degrees(res.inclination_rad[0]) - inc) < 1e-9
    assert abs(_angle_diff_deg(math.degrees(res.orientation_rad[0]), ori)) < 1e-9


@pytest.mark.parametrize("neck", list_necks())
def test_dk_at_zero_inclination_reports_undefined_orientation(neck):
    ik = analytical_ik(get_neck(neck))
    theta = ik.motor_angles(np.zeros(1), np.array([123.0]))
    np.testing.assert_allclose(theta, 0.0, atol=1e-12)
    res = _forward_for(neck)(theta, np.zeros(1))
    assert res.inclination_rad[0] == pytest.approx(0.0, abs=1e-9)
    assert np.isnan(res.orientation_rad[0]) or neck == "spring"


@given(pose=poses)
def test_dk_through_cable_lengths(pose):
    """From lengths (not motor angles) the pose round-trips too; beta is only as
    well determined as the lengths allow, so compare the tilt vector alpha*(cos b, sin b)."""
    g = get_neck("thesis-soft")
    a, b = np.radians(pose[0]), np.radians(pose[1])
    L = cable_lengths(np.array([a]), np.array([b]), g)
    res = forward_kinematics(L, g)
    tilt = a * np.array([np.cos(b), np.sin(b)])
    got = res.inclination_rad[0] * np.array([np.cos(res.orientation_rad[0]), np.sin(res.orientation_rad[0])])
    assert np.degrees(np.abs(got - tilt)).max() < 1e-9


@given(pose=poses, b_radius=st.floats(0.03, 0.07))
def test_newton_dk_for_unequal_radii(pose, b_radius):
    """For a != b, Gauss-Newton on Eq. 4.11 recovers the pose (tilt vector to 1e-9 deg)."""
    d = get_neck("thesis-soft").to_dict()
    d.update(name="unequal", platform_radius_m=b_radius)
    g = geometry_from_dict(d)
    a, b = np.radians(pose[0]), np.radians(pose[1])
    L = cable_lengths(np.array([a]), np.array([b]), g)
    res = forward_kinematics_newton(L, g)
    tilt = a * np.array([np.cos(b), np.sin(b)])
    got = res.inclination_rad[0] * np.array([np.cos(res.orientation_rad[0]), np.sin(res.orientation_rad[0])])
    assert np.degrees(np.abs(got - tilt)).max() < 1e-9
    assert res.residual[0] < 1e-12


# -- chord form = Eq. 4.11 ----------------------------------------------------------------------
@pytest.mark.parametrize("neck", SOFT + ("spring",))
def test_chord_form_equals_eq_4_11(neck):
    g = get_neck(neck)
    rng = np.random.default_rng(0)
    a = np.radians(np.concatenate([[0.0, 1e-9, 1e-4, 0.05, 40.0], rng.uniform(0, 40, 5000)]))
    b = np.radians(np.concatenate([[0.0, 90.0, 180.0, 270.0, 359.9], rng.uniform(0, 360, 5000)]))
    chord = cable_lengths_chord(a, b, g.length_m, g.base_radius_m, g.cable_angles_rad)
    vector = cable_lengths(a, b, g)
    assert np.abs(chord - vector).max() < 1e-12


@pytest.mark.parametrize("neck", SOFT)
def test_fast_kernel_equals_chord_form(neck):
    g = get_neck(neck)
    rng = np.random.default_rng(1)
    a = np.radians(np.concatenate([[0.0, 40.0], rng.uniform(0, 40, 5000)]))
    b = np.radians(np.concatenate([[180.0, 180.0], rng.uniform(-720, 720, 5000)]))
    chord = cable_lengths_chord(a, b, g.length_m, g.base_radius_m, g.cable_angles_rad)
    ref = motor_angles_from_lengths(chord, rest_cable_length(g), g.winch_radius_m)
    fast = motor_angles(a, b, g)
    # 1e-12 m of cable, expressed in rad of winch
    assert np.abs(fast - ref).max() < 1e-12 / g.winch_radius_m
    for k in range(0, 5002, 500):
        np.testing.assert_allclose(motor_angles_scalar(a[k], b[k], g), fast[k], atol=1e-13)


# -- limits at alpha -> 0 ---------------------------------------------------------------------------
def test_arc_offsets_limits_are_finite_and_continuous():
    L0 = 0.107
    s0, t0 = arc_offsets(np.array([0.0]), L0)
    assert s0[0] == 0.0 and t0[0] == L0
    # Both sides of the series switch agree with the closed form to ~1e-16 relative.
    edge = np.array([_SERIES_BELOW * (1 - 1e-12), _SERIES_BELOW * (1 + 1e-12)])
    s, t = arc_offsets(edge, L0)
    assert abs(s[1] - s[0]) < 1e-15 and abs(t[1] - t[0]) < 1e-15
    # Against the textbook forms (4.24, 4.25) evaluated in 50-digit arithmetic.
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 50
    a = np.array([1e-12, 1e-8, 1e-5, 5e-4, 9.99e-4, 1.001e-3, 2e-3, 0.1, 0.7])
    s, t = arc_offsets(a, L0)
    s_ref = [float(L0 * (1 - mpmath.cos(mpmath.mpf(x))) / mpmath.mpf(x)) for x in a]
    t_ref = [float(L0 * mpmath.sin(mpmath.mpf(x)) / mpmath.mpf(x)) for x in a]
    np.testing.assert_allclose(s, s_ref, rtol=1e-14)
    np.testing.assert_allclose(t, t_ref, rtol=1e-15)


@pytest.mark.parametrize("neck", SOFT)
def test_cable_lengths_continuous_at_zero(neck):
    g = get_neck(neck)
    a = np.array([0.0, 1e-12, 1e-9, 1e-6])
    for method in (lambda x: cable_lengths(x, np.full_like(x, 0.3), g),
                   lambda x: cable_lengths_chord(x, np.full_like(x, 0.3), g.length_m,
                                                 g.base_radius_m, g.cable_angles_rad)):
        L = method(a)
        assert np.isfinite(L).all()
        np.testing.assert_allclose(L[0], rest_cable_length(g), atol=1e-15)
        assert np.abs(np.diff(L, axis=0)).max() < 1e-7  # Lipschitz: |dL/da| <= a_r


# -- misprints listed in the reference: each printed formula fails a property -------------------------
def _misprinted_rotation_t12(alpha, beta):
    R = rotation_matrix(alpha, beta)
    R[..., 0, 1] = R[..., 1, 0] = (np.cos(beta) - 1.0) * np.cos(beta) * np.sin(beta)
    return R


def _misprinted_rotation_46(alpha, beta):
    R = rotation_matrix(alpha, beta)
    R[..., 0, 0] = np.sin(alpha) ** 2 + np.cos(alpha) * np.cos(beta) ** 2
    return R


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def test_rotation_equals_product_and_misprints_fail():
    rng = np.random.default_rng(2)
    for a, b in rng.uniform([0.05, 0.1], [0.7, 6.2], size=(50, 2)):
        oracle = _rz(b) @ _ry(a) @ _rz(-b)  # Equation 4.6 as a product
        np.testing.assert_allclose(rotation_matrix(a, b), oracle, atol=1e-15)
        for bad in (_misprinted_rotation_t12, _misprinted_rotation_46):
            assert np.abs(bad(a, b) - oracle).max() > 1e-3
            Rb = bad(a, b)
            assert np.abs(Rb @ Rb.T - np.eye(3)).max() > 1e-4  # not a rotation


def test_platform_position_misprint_breaks_eq_4_11():
    """Eq. 4.9 prints P_o = (s0 cos a, s0 sin a, t0); with it Eq. 4.11 no longer equals
    the chord form, while the corrected (s0 cos b, s0 sin b, t0) does to 1e-12 m."""
    from neckid.kinematics import anchor_points

    g = get_neck("thesis-soft")
    a, b = np.radians(25.0), np.radians(200.0)
    s0, t0 = arc_offsets(a, g.length_m)
    A = anchor_points(g.base_radius_m, g.cable_angles_rad)
    B = anchor_points(g.platform_radius_m, g.cable_angles_rad)
    R = rotation_matrix(a, b)
    chord = cable_lengths_chord(a, b, g.length_m, g.base_radius_m, g.cable_angles_rad)
    for P, ok in ((np.array([s0 * np.cos(b), s0 * np.sin(b), t0]), True),
                  (np.array([s0 * np.cos(a), s0 * np.sin(a), t0]), False)):
        L = np.linalg.norm(P + B @ R.T - A, axis=-1)
        assert (np.abs(L - chord).max() < 1e-12) == ok


def _lengths(inc_deg, ori_deg, g):
    return cable_lengths(np.radians(inc_deg), np.radians(ori_deg), g)


def test_direct_kinematics_misprints_fail():
    g = get_neck("thesis-soft")
    a_r = g.base_radius_m
    for ori in (30.0, 120.0, 200.0, 300.0):
        L1, L2, L3 = _lengths(20.0, ori, g)
        # Printed Eq. 4.32: numerator L2 - 2 L1 - L3 (misprint): wrong even modulo 180 deg.
        printed = math.degrees(math.atan((L2 - 2 * L1 - L3) / (math.sqrt(3) * (L2 - L3))))
        assert abs(_angle_diff_deg(printed, ori)) > 1.0 and abs(_angle_diff_deg(printed + 180, ori)) > 1.0
        # Corrected numerator but arctan: right only modulo 180 deg (loses the quadrant).
        fixed_num = math.degrees(math.atan((L2 + L3 - 2 * L1) / (math.sqrt(3) * (L2 - L3))))
        assert min(abs(_angle_diff_deg(fixed_num, ori)), abs(_angle_diff_deg(fixed_num + 180, ori))) < 1e-6
        # neckid's atan2 form gets the quadrant right.
        res = forward_kinematics(np.array([L1, L2, L3]), g)
        assert abs(_angle_diff_deg(math.degrees(res.orientation_rad), ori)) < 1e-9
    # Eq. 4.41 divides by cos(beta): undefined at 90 and 270 deg; the closed form is not.
    for ori in (90.0, 270.0):
        L1, L2, L3 = _lengths(20.0, ori, g)
        with np.errstate(divide="ignore", invalid="ignore"):
            eq441 = 2 * np.arcsin(np.float64(L2 - L3) / (2 * math.sqrt(3) * a_r * np.cos(np.radians(ori))))
        assert not abs(math.degrees(eq441) - 20.0) < 1e-6
        res = forward_kinematics(np.array([L1, L2, L3]), g)
        assert abs(math.degrees(res.inclination_rad) - 20.0) < 1e-9


def test_cc_residual_flags_non_cc_lengths():
    g = get_neck("thesis-soft")
    L = _lengths(20.0, 45.0, g)
    assert abs(forward_kinematics(L, g).residual) < 1e-15
    assert abs(forward_kinematics(L + 1e-3, g).residual - (-1e-3)) < 1e-12  # all cables 1 mm longer


def test_bending_shortens_the_cable_on_the_bending_side():
    """Physics sanity of theta_i = (L_rest - L_i)/r: bending towards cable 1 (beta = 90)
    winds cable 1 in (positive) and lets the other two out."""
    ik = analytical_ik(get_neck("thesis-soft"))
    th = ik.motor_angles(20.0, 90.0)
    assert th[0] > 0 and th[1] < 0 and th[2] < 0
    assert th[1] == pytest.approx(th[2], abs=1e-12)


def test_gauss_newton_dk_survives_a_degenerate_pose_in_the_batch():
    """A model whose lengths do not depend on the pose for one batch member (a rank-
    deficient Jacobian: J^T J singular) used to make the batched solve raise for all;
    the others must still invert to what they give alone."""
    import dataclasses

    g = dataclasses.replace(get_neck("thesis-soft"), platform_radius_m=0.04)
    a = np.radians([10.0, 25.0, 33.0])
    b = np.radians([40.0, 200.0, 300.0])
    L = cable_lengths(a, b, g)

    def model(al, be, idx):
        out = cable_lengths(al, be, g)
        out[idx == 1] = L[1]                      # member 1: lengths frozen
        return out

    batch = forward_newton(L, model, g)
    alone = forward_newton(L[[0, 2]], lambda al, be, idx: cable_lengths(al, be, g), g)
    assert np.abs(batch.inclination_rad[[0, 2]] - alone.inclination_rad).max() < 1e-12
    assert np.abs(batch.inclination_rad[[0, 2]] - a[[0, 2]]).max() < 1e-9 * math.pi / 180
    assert np.isfinite(batch.inclination_rad[1])
