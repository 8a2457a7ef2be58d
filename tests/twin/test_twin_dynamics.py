"""The head's rocking (neckid.twin.dynamics): its physics against closed forms, its
read pattern, and the step fit recovering parameters a twin was generated with."""

import math

import numpy as np
import pytest

from neckid.necks.presets import configs_dir
from neckid.twin import VirtualNeck, load_twin_config
from neckid.twin.dynamics import head_inertia, tilt_stiffness
from neckid.twin.step_fit import StepRecord, fit_step_dynamics, ringing_frequency_hz, simulate_step
from neckid.units import DEG2RAD, RAD2DEG, STANDARD_GRAVITY

# The open-loop step of data/humasoft/three-necks-step (motor targets, deg -> rad).
STEP_RAD = np.array([108.5, -38.7, -38.7]) * DEG2RAD


def _config(**dynamics):
    """The spring twin without noise, bias or play, a fast IMU, the dynamics on."""
    base = load_twin_config("spring").ideal()
    return base.replace(dynamics={"enabled": True, **dynamics}, imu={"filter_time_constant_s": 0.0})


def _imu_trace(cfg, payload_kg, duration_s=3.0, theta=STEP_RAD):
    sim = VirtualNeck("spring", cfg, seed=0).simulator(payload_kg=payload_kg)
    sim.command(theta)
    rows = sim.advance_sampled(duration_s, 0.01)
    t = np.array([r[0] for r in rows])
    inc = np.array([r[4].inclination_rad for r in rows]) * RAD2DEG
    return sim, t, inc


def test_off_by_default_and_in_the_presets_not_calibrated_for_it():
    from neckid.twin import TwinConfig

    assert TwinConfig().dynamics.enabled is False
    for neck in ("thesis-soft", "teo"):
        assert load_twin_config(neck).dynamics.enabled is False
    # configs/twin/spring.yaml stays quasi-static; spring-rocking.yaml beside it carries the
    # step fit (neckid.twin.step_fit).
    assert load_twin_config("spring").dynamics.enabled is False
    assert load_twin_config(configs_dir() / "twin" / "spring-rocking.yaml", neck="spring").dynamics.enabled is True
    cfg = load_twin_config("spring").replace(dynamics={"enabled": False})
    assert VirtualNeck("spring", cfg, seed=0).simulator(payload_kg=0.4)._head is None


def test_a_damped_step_ends_at_the_quasi_static_equilibrium_after_overshooting_it():
    sim, _, inc = _imu_trace(_config(damping_ratio=0.1), 0.4)
    eq = sim.true_pose()[0] * RAD2DEG   # the statics' settled inclination
    assert inc[-20:] == pytest.approx(np.full(20, eq), abs=1e-3)
    assert inc.max() > eq + 1.0          # the head overshoots: it has inertia


def test_tilt_stiffness_agrees_with_a_moment_from_shifting_the_payload():
    # An independent probe: moving the payload's centre of mass by dx along the tilt
    # direction (platform frame y at orientation 90 deg) adds the moment m g dx cos(alpha)
    # about the tilt axis; K = that moment / the change of inclination.
    theta = STEP_RAD  # tilts towards orientation 90 deg
    cfg = _config()
    neck = VirtualNeck("spring", cfg, seed=0)
    m = 0.6
    base = neck.settle(theta, m, check_tension=False)
    assert abs(base.orientation_rad[0] - 0.5 * math.pi) < 0.05
    dx = 2e-4
    shifted = VirtualNeck("spring", cfg.replace(loads={"payload_com_offset_m": (0.0, dx)}), seed=0).settle(
        theta, m, check_tension=False, warm_start=base)
    d_alpha = float(shifted.inclination_rad[0] - base.inclination_rad[0])
    k_offset = m * STANDARD_GRAVITY * dx * math.cos(float(base.inclination_rad[0])) / d_alpha
    assert tilt_stiffness(neck, theta, m, base) == pytest.approx(k_offset, rel=0.05)


def test_the_ringing_frequency_is_sqrt_k_over_i_and_falls_with_the_payload():
    zeta, depth = 0.02, 0.03
    cfg = _config(damping_ratio=zeta, pivot_depth_m=depth)
    neck = VirtualNeck("spring", cfg, seed=0)
    length = neck.geometry.length_m
    freqs = []
    for m in (0.4, 0.6, 0.8):
        _, t, inc = _imu_trace(cfg, m)
        state = neck.settle(STEP_RAD, m, check_tension=False)
        k = tilt_stiffness(neck, STEP_RAD, m, state)
        # I of point masses about the pivot, written out (not head_inertia's code).
        inertia = 0.1 * (depth + 0.01) ** 2 + m * (depth + 0.03) ** 2
        assert head_inertia(neck, m) == pytest.approx(inertia, rel=1e-12)
        assert neck.geometry.length_m == length and 0.1 == neck.geometry.spring.platform_mass_kg
        expect = math.sqrt(k / inertia) * math.sqrt(1.0 - zeta**2) / (2.0 * math.pi)
        got = ringing_frequency_hz(t, inc)
        assert got == pytest.approx(expect, rel=0.05), (m, got, expect)
        freqs.append(got)
    assert freqs[0] > freqs[1] > freqs[2]


def _soft_run(read_every: int, enabled: bool = True):
    """The thesis-soft twin with the dynamics on, three targets 0.4 s each, advanced 0.01 s
    at a time, the IMU read every ``read_every`` steps (0: only at the 0.1 s marks)."""
    from neckid.ik import analytical_ik

    cfg = load_twin_config("thesis-soft").replace(dynamics={"enabled": enabled, "damping_ratio": 0.05})
    neck = VirtualNeck("thesis-soft", cfg, seed=4)
    ik = analytical_ik(neck.geometry)
    sim = neck.simulator(payload_kg=0.5)
    marks = []
    for inc, ori in ((8.0, 30.0), (20.0, 200.0), (0.0, 0.0)):
        sim.command(ik.motor_angles(np.array([inc]), np.array([ori]))[0])
        for k in range(40):
            sim.advance(0.01)
            if (k + 1) % 10 == 0:
                s = sim.read_imu()
                marks.append([s.t_s, s.pitch_rad, s.roll_rad])
            elif read_every and k % read_every == 0:
                sim.read_imu()
    return np.array(marks), [s.pitch_rad for s in sim.imu_samples()]


def test_reading_often_or_rarely_gives_the_same_rocking():
    # The read pattern of tests/twin/test_twin_read_pattern.py with the head rocking: the
    # samples drawn ahead and rolled back carry the head's state, so no number moves.
    rare, rare_all = _soft_run(0)
    often, often_all = _soft_run(1)
    np.testing.assert_allclose(rare, often, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rare_all, often_all, rtol=0, atol=1e-12)
    assert len(rare_all) == 120
    # ... and the head does rock there: the quasi-static twin's samples differ.
    _, still = _soft_run(0, enabled=False)
    assert np.abs(np.array(still) - rare_all).max() > 1e-3


def test_the_step_fit_recovers_the_parameters_a_twin_step_was_made_with():
    # Twin steps made with known rocking and IMU lag; the fit starts elsewhere, finds the
    # pivot from the ringing frequencies (closed form) and the rest by least squares.
    truth = {"damping_ratio": 0.04, "pivot_depth_m": 0.03, "imu_time_constant_s": 0.03}
    cfg = _config(damping_ratio=truth["damping_ratio"], pivot_depth_m=truth["pivot_depth_m"]).replace(
        imu={"filter_time_constant_s": truth["imu_time_constant_s"]})
    t = np.round(np.arange(0.0, 2.5, 0.01), 9)
    records = []
    for m in (0.6,):
        rec = StepRecord("twin", m, t, STEP_RAD, np.zeros((t.size, 3)), np.zeros(t.size))
        inc, enc = simulate_step(cfg, rec)
        records.append(StepRecord(f"twin {m}", m, t, STEP_RAD, enc, inc))
    wrong = cfg.replace(dynamics={"damping_ratio": 0.1, "pivot_depth_m": None},
                        imu={"filter_time_constant_s": 0.1})
    out = fit_step_dynamics(records, wrong, fit_drive=False, window_s=1.0, max_nfev=8)
    assert out["rms_after"] < 0.1 * out["rms_before"]
    assert out["params"]["pivot_depth_m"] == pytest.approx(truth["pivot_depth_m"], rel=0.1)
    # The damping from the envelope decay, the IMU lag by least squares.
    for name in ("damping_ratio", "imu_time_constant_s"):
        assert out["params"][name] == pytest.approx(truth[name], rel=0.15), name


def test_a_move_ends_on_the_branch_its_path_reaches_not_a_spurious_fold():
    # At 1 kg the CC guess for these angles (a correction the outer loop sent) converges
    # to a neck folded over to 138 deg, hanging from cable 2 at 64 N (a true equilibrium
    # of the model, residual 1e-13), so the move was refused; Newton from the rest pose,
    # and the statics continued along the motors' path, reach 17.2 deg with the cables
    # slack. The quasi-static twin, dynamics off.
    theta = np.array([0.571531414630931, -0.7056706183361391, 1.911426619281903])
    neck = VirtualNeck("spring", load_twin_config("spring").replace(dynamics={"enabled": False}), seed=0)
    folded = neck.settle(theta, 1.0, check_tension=False)
    assert folded.inclination_rad[0] * RAD2DEG > 120.0 and folded.tensions_n[0].max() > 60.0
    sim = neck.simulator(payload_kg=1.0)
    from_rest = neck.settle(theta, 1.0, check_tension=False, warm_start=sim.state)
    sim.command(theta)  # refused before: "cable 2 would be stretched to 64.1 N"
    target = sim._move[3]  # the equilibrium the move ends in
    assert float(target.inclination_rad[0]) == pytest.approx(float(from_rest.inclination_rad[0]), abs=1e-6)
    assert 15.0 < float(target.inclination_rad[0]) * RAD2DEG < 20.0
    assert target.tensions_n[0].max() < 1.0
