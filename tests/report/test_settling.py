"""Settling times of the closed loop: the definition against closed forms, the recordings, the twin."""

import math
from pathlib import Path

import numpy as np
import pytest

from neckid.errors import InputError
from neckid.report import settling as st

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "humasoft"


@pytest.mark.parametrize("tau,band", [(0.3, 1.0), (0.15, 0.3), (0.5, 0.5)])
def test_first_order_step_settles_at_the_closed_form(tau, band):
    # y = r (1 - exp(-t / tau)): |y - r| = r exp(-t / tau) <= band from t* = tau ln(r / band) on.
    r, dt = 15.0, 1e-3
    t = np.arange(0.0, 5.0, dt)
    y = r * (1.0 - np.exp(-t / tau))
    t_star = tau * math.log(r / band)
    got = st.settling_time(t, y, r, band)
    assert t_star <= got < t_star + dt + 1e-12
    # Approached from above (an overdamped step down), the same closed form.
    assert st.settling_time(t, r + (r - y), r, band) == pytest.approx(got, abs=1e-12)


def test_a_late_excursion_moves_the_settling_time_and_a_short_final_run_is_not_settled():
    t = np.arange(0.0, 5.0, 0.02)
    y = np.full_like(t, 15.0)
    y[:10] = 0.0                      # the step: outside until t = 0.2
    assert st.settling_time(t, y, 15.0, 1.0) == pytest.approx(0.2)
    y[150] = 16.5                     # one sample out at t = 3.0: settled only after it
    assert st.settling_time(t, y, 15.0, 1.0) == pytest.approx(3.02)
    y[-1] = 13.0                      # outside at the end: not settled
    assert math.isnan(st.settling_time(t, y, 15.0, 1.0))
    y[-1] = 15.0
    y[230] = 13.0                     # in band only over the last 0.38 s
    assert st.settling_time(t, y, 15.0, 1.0) == pytest.approx(4.62)
    assert math.isnan(st.settling_time(t, y, 15.0, 1.0, min_hold_s=1.0))
    y[:] = np.nan                     # NaN is never inside a band
    assert math.isnan(st.settling_time(t, y, 15.0, 1.0))


def test_orientation_is_compared_on_the_circle():
    t = np.arange(0.0, 3.0, 0.02)
    rng = np.random.default_rng(0)
    ori = (rng.normal(0.0, 0.5, t.size)) % 360.0   # noise around 0 = 360
    ori[:5] = 180.0
    ori[-1] = 359.5
    assert st.settling_time(t, ori, 0.0, 2.0, period=360.0) == pytest.approx(0.1)
    final = st.final_value(t, ori, period=360.0)
    assert min(final, 360.0 - final) < 0.3     # the circular mean of values around 0 = 360
    # A plain difference would call the samples near 360 far from 0.
    assert math.isnan(st.settling_time(t, ori, 0.0, 2.0))


def test_orientation_band_moves_the_tilt_vector_as_far_as_the_inclination_band():
    alpha, band = 15.0, 1.0
    d_beta = st.orientation_band_deg(band, alpha)
    a = np.array([alpha, 0.0])
    b = alpha * np.array([math.cos(math.radians(d_beta)), math.sin(math.radians(d_beta))])
    assert np.hypot(*(b - a)) == pytest.approx(band, rel=1e-3)   # chord = arc to 0.1 %


def test_bad_inputs_are_refused():
    with pytest.raises(InputError, match="band = 0"):
        st.settling_time([0.0, 1.0], [0.0, 1.0], 1.0, 0.0)
    with pytest.raises(InputError, match="same non-zero length"):
        st.settling_time([0.0, 1.0], [0.0], 1.0, 1.0)
    with pytest.raises(InputError, match="no closed-loop recording at this payload"):
        st.recorded_settling(DATA, payloads_kg=[0.3])


@pytest.fixture(scope="module")
def recorded():
    return st.recorded_settling(DATA)


def test_recorded_segments_are_the_documented_steps(recorded):
    assert len(recorded) == 18
    assert sorted(set(recorded["payload_kg"])) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert set(recorded["inclination_target_deg"]) == {15.0}
    for p, g in recorded.groupby("payload_kg"):
        assert list(g["orientation_target_deg"]) == [0.0, 45.0, 90.0]
    # The loop drives the IMU inclination to the target: the final value is within the band.
    assert (recorded["final_inclination_deg"] - 15.0).abs().max() < st.INCLINATION_BAND_DEG


def test_recorded_settling_times_satisfy_the_definition(recorded):
    # An independent check on the raw samples: from the settling time on every sample
    # is in band; the sample before it is not.
    for path in st.closed_loop_files(DATA):
        for seg in st.read_closed_loop_segments(path):
            row = recorded[(recorded["payload_kg"] == seg.payload_kg) & (recorded["segment"] == seg.index)].iloc[0]
            ts = row["inclination_settling_s"]
            err = np.abs(seg.inclination_deg - 15.0)
            if math.isnan(ts):
                continue
            k = int(np.flatnonzero(np.isclose(seg.time_s, ts))[0])
            assert (err[k:] <= st.INCLINATION_BAND_DEG).all()
            assert k == 0 or err[k - 1] > st.INCLINATION_BAND_DEG
            assert seg.time_s[-1] - ts >= st.FINAL_WINDOW_S


def test_what_the_recordings_show(recorded):
    inc = recorded.set_index(["payload_kg", "segment"])["inclination_settling_s"]
    # 1 kg at orientation 0 is a limit cycle of about +-1.5 deg: never settled in 1 deg.
    assert math.isnan(inc[(1.0, 0)])
    settled = inc.drop((1.0, 0))
    assert settled.notna().all() and settled.between(0.5, 3.5).all()
    # Underdamped from 0.4 kg on (thesis Section 6.4.1 calls the loop overdamped):
    # every segment there overshoots the target by more than 5 %.
    heavy = recorded[recorded["payload_kg"] >= 0.4]
    assert (heavy["overshoot_pct"] > 5.0).all()
    # Only the inclination is closed: the orientation ends off its target by degrees.
    assert recorded["orientation_offset_deg"].abs().max() > 5.0


def test_comparison_of_the_recordings_with_themselves_is_exact(recorded, tmp_path):
    # The comparison's oracle: the recordings against themselves give ratio 1 everywhere
    # both sides settled, and the report files say so.
    segs = [s for f in st.closed_loop_files(DATA) for s in st.read_closed_loop_segments(f)]
    table = st.compare_settling(recorded, recorded.assign(note=""))
    settled = table["inclination_settling_s_recorded"].notna()
    assert np.allclose(table.loc[settled, "inclination_ratio"], 1.0)
    assert table["inclination_within"].sum() == settled.sum() == 17
    summary = st.summarise(table)
    assert summary["recorded_not_settled"] == summary["twin_not_settled"] == 1
    assert summary["payloads_within"] == 6
    few = [s for s in segs if s.payload_kg in (0.0, 1.0)]  # the plot of two payloads: fast
    paths = st.write_settling_report(tmp_path, table, summary, {"band_deg": 1.0}, few, few)
    assert all(p.is_file() for p in paths.values()) and set(paths) == {"csv", "md", "json", "png"}
    assert "17 of 18 segments" in paths["md"].read_text()


def test_the_recorded_imu_lags_the_encoders_by_about_0_15_s_not_0_5():
    # The twin's IMU filter (0.5 s, fitted on the mocap-vs-imu recording) against the
    # closed-loop sessions: a first-order lag on the encoders' kinematics fits best
    # near 0.15 s, and 0.5 s fits more than twice as badly.
    fit = st.imu_lag_fit(DATA)
    assert 0.1 <= fit["best_tau_s"] <= 0.2
    assert fit["rms_deg"][0.5] > 2.0 * fit["rms_deg"][fit["best_tau_s"]]
    assert np.median(fit["best_per_segment_s"]) == pytest.approx(0.15)


def test_a_refused_twin_command_ends_the_segment_but_keeps_its_trace(monkeypatch):
    from neckid.twin.simulator import NeckSimulator

    real, calls = NeckSimulator.command, []

    def command(self, theta):
        calls.append(1)
        if len(calls) == 4:  # the feed-forward, two corrections, then a refusal
            raise InputError("cable 2 would be stretched to 64.1 N, past its limit of 30.0 N")
        real(self, theta)

    monkeypatch.setattr(NeckSimulator, "command", command)
    (seg,) = st.twin_segments(0.0, targets_deg=((15.0, 0.0),), segment_s=1.0)
    assert seg.note.startswith("refused at 0.06 s: cable 2") and np.allclose(seg.time_s, [0.02, 0.04, 0.06])
    row = st.segment_settling(seg)
    assert math.isnan(row["inclination_settling_s"]) and math.isnan(row["orientation_settling_s"])


def _quasi_static_spring():
    """configs/twin/spring.yaml, the default: no head dynamics, the mocap IMU lag (0.5 s)
    and the built-in drive profile (10 rad/s, 60 rad/s^2); stated, so the test does not
    move if the preset does."""
    from neckid.twin import load_twin_config

    return load_twin_config("spring").replace(dynamics={"enabled": False}, imu={"filter_time_constant_s": 0.5},
                                              drive={"profile_velocity_rad_s": 10.0,
                                                     "profile_acceleration_rad_s2": 60.0})


def _rocking_spring():
    """configs/twin/spring-rocking.yaml: the head dynamics, IMU and drives fitted on the
    open-loop steps (neckid.twin.step_fit)."""
    from neckid.necks.presets import configs_dir
    from neckid.twin import load_twin_config

    return load_twin_config(configs_dir() / "twin" / "spring-rocking.yaml", neck="spring")


@pytest.mark.slow
def test_quasi_static_twin_step_settles_like_the_recording_at_0_4_kg():
    # One segment of the group's set-up (50 Hz loop, engaged at once), 3 s of it: the
    # quasi-static twin's settling time against the recorded 0.4 kg step at orientation 0.
    (seg,) = st.twin_segments(0.4, targets_deg=((15.0, 0.0),), segment_s=3.0, twin_config=_quasi_static_spring())
    twin = st.segment_settling(seg)
    rec = st.recorded_settling(DATA, payloads_kg=[0.4]).iloc[0]
    assert seg.note == "" and seg.time_s[0] == pytest.approx(st.GROUP_LOOP.period_s)
    ratio = twin["inclination_settling_s"] / rec["inclination_settling_s"]
    assert abs(ratio - 1.0) <= st.RATIO_TOLERANCE, (twin["inclination_settling_s"], rec["inclination_settling_s"])
    # What does not hold: the recording overshoots by 16 %, the twin does not overshoot.
    assert rec["overshoot_pct"] > 10.0 and twin["overshoot_pct"] < 1.0


@pytest.mark.slow
def test_the_rocking_twin_under_the_group_loop_overshoots_more_than_the_recording():
    # configs/twin/spring-rocking.yaml (head dynamics, IMU and drives fitted on the
    # open-loop steps): under the thesis gains at 50 Hz the loop excites the lightly damped head
    # (11 Hz at 0.4 kg, damping 0.014): in its first second it overshoots by about
    # twice the recorded 16 % (33 %; over 5 s the oscillation grows to 245 %, settling.py).
    (seg,) = st.twin_segments(0.4, targets_deg=((15.0, 0.0),), segment_s=1.0, twin_config=_rocking_spring())
    twin = st.segment_settling(seg)
    rec = st.recorded_settling(DATA, payloads_kg=[0.4]).iloc[0]
    assert seg.note == ""
    assert twin["overshoot_pct"] > 1.5 * rec["overshoot_pct"], (twin["overshoot_pct"], rec["overshoot_pct"])


def test_a_segment_stopped_as_diverging_is_not_settled_even_if_it_ends_in_band():
    t = np.arange(0.0, 2.0, 0.02)
    inc = np.full_like(t, 15.2)
    seg = st.Segment("twin spring", 0.4, 0, 15.0, 0.0, t, inc, np.zeros_like(t),
                     note="not settled (diverged at 1.98 s: error past the first by 5 deg)")
    row = st.segment_settling(seg)
    assert math.isnan(row["inclination_settling_s"]) and math.isnan(row["orientation_settling_s"])
    assert row["peak_inclination_deg"] == pytest.approx(15.2)
    # The same trace without the note settles at once.
    assert st.segment_settling(st.Segment("twin spring", 0.4, 0, 15.0, 0.0, t, inc, np.zeros_like(t)))[
        "inclination_settling_s"] == 0.0


def test_the_identified_law_drives_the_twin_through_the_groups_cc_ik(monkeypatch):
    # The first 0.1 s of a twin segment under the shipped law: the first command is
    # b0 times the first error, sent as the CC IK's motor angles of (u, target orientation)...
    from neckid.control.identify import load_identified_law
    from neckid.ik.analytical import ConstantCurvatureIK
    from neckid.necks.presets import configs_dir, get_neck
    from neckid.twin.simulator import NeckSimulator

    law = load_identified_law(configs_dir() / st.GROUP_LAW_CONFIG)
    sent = []
    real = NeckSimulator.command

    def command(self, theta):
        sent.append(np.array(theta, float))
        real(self, theta)

    monkeypatch.setattr(NeckSimulator, "command", command)
    (seg,) = st.twin_segments(0.0, targets_deg=((15.0, 45.0),), segment_s=0.1, twin_config=_quasi_static_spring(),
                              law=law)
    assert seg.note == "" and seg.time_s.size == 6 and seg.time_s[0] == 0.0
    u0 = law.b[0] * (15.0 - seg.inclination_deg[0])
    cc = ConstantCurvatureIK(get_neck("spring")).motor_angles(np.array([u0]), np.array([45.0]))[0]
    # ... in the controller's unit (CC degrees / 42.78, plus the common-mode offset), a unit a rad.
    want = (np.degrees(cc) / law.deg_per_unit + law.motor_offset_units) * law.rad_per_unit
    assert np.allclose(sent[0], want, atol=1e-9)
    assert law.deg_per_unit == pytest.approx(42.78) and law.motor_offset_units == pytest.approx(0.1335, abs=1e-3)


def test_the_plant_check_sends_the_recorded_settled_targets_to_the_twin():
    # The recorded settled commands held the real neck at the 15 deg target; the
    # twin's reading of the same targets is what its statics make of them.
    df = st.twin_on_recorded_commands(DATA, payloads_kg=[0.4], twin_config=_quasi_static_spring())
    assert list(df["segment"]) == [0, 1, 2]
    assert np.allclose(df["recorded_final_inclination_deg"], 15.0, atol=0.2)
    assert np.isfinite(df["twin_inclination_deg"]).all() and (df["note"] == "").all()


def test_a_leave_one_payload_out_fold_never_sees_the_held_out_closed_loop_file():
    from neckid.datasets.humasoft import import_humasoft
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
    from neckid.necks import get_neck

    motors = ["theta1_rad", "theta2_rad", "theta3_rad"]
    frame = st.lopo_statics_frame(DATA, 0.4, rad_per_unit=1.0)
    sources = set(frame["source"])
    assert "frontier_test_400gr.csv" not in sources
    # the other closed-loop sessions and the open-loop / step files at 0.4 kg stay
    assert {f"frontier_test_{g}gr.csv" for g in ("000", "200", "600", "800", "1000")} <= sources
    assert {"test_spring_400gr.csv", "spring_test_0gr.csv", "spring_test_1000gr.csv"} <= sources
    assert not ((frame["payload_kg"].round(6) == 0.4) & frame["source"].str.startswith("frontier")).any()
    # closed-loop motor angles in the drive unit (1 rad per recorded unit), the others as imported
    ref = import_humasoft([DATA / "spring-closed-loop" / "frontier_test_600gr.csv",
                           DATA / "three-necks-step" / "test_spring_400gr.csv"], geometry=get_neck("spring")).frame
    got = frame[frame["source"].isin(ref["source"].unique())].sort_values(["source", "t_s"])
    ref = ref.sort_values(["source", "t_s"])
    cl = (ref["source"] == "frontier_test_600gr.csv").to_numpy()
    scale = np.where(cl, 180.0 / math.pi / CLOSED_LOOP_DEG_PER_UNIT, 1.0)[:, None]
    assert np.allclose(got[motors].to_numpy(), ref[motors].to_numpy() * scale, rtol=1e-12)
    with pytest.raises(InputError, match="0.3 kg"):
        st.lopo_statics_frame(DATA, 0.3)


def test_the_recorded_motors_follow_the_controller_about_0_28_s_late():
    # Both columns are in the recorded unit: the delay is unit-free. Every segment's best
    # shift is 0.22 to 0.30 s and it halves the misfit of no shift.
    fit = st.command_delay_fit(DATA)
    assert len(fit["delays_s"]) == 18
    assert 0.22 - 1e-9 <= min(fit["delays_s"]) and max(fit["delays_s"]) <= 0.30 + 1e-9
    assert fit["median_s"] == pytest.approx(0.28)
    assert fit["rms_at_best"] < 0.5 * fit["rms_at_zero"]


def test_the_command_delays_are_those_of_the_files_own_split():
    # command_delay_fit's figures as computed at commit bc6ecd1, when it split the files
    # itself (README.md and the module docstring quote 0.22 to 0.30 s, median 0.28 s);
    # now on the segments of neckid.report.loop_id.controller_segments.
    fit = st.command_delay_fit(DATA)
    assert fit["delays_s"] == [0.3, 0.26, 0.26, 0.3, 0.24, 0.22, 0.3, 0.28, 0.3, 0.3, 0.28, 0.3, 0.28, 0.26, 0.26,
                               0.3, 0.28, 0.3]
    assert fit["rms_at_best"] == pytest.approx(0.14033953696420387, rel=1e-12)
    assert fit["rms_at_zero"] == pytest.approx(0.32109299993968965, rel=1e-12)


def test_a_delayed_plant_passes_each_command_on_k_commands_late():
    class Recorder:
        time_s = 0.0

        def __init__(self):
            self.got = []

        def command(self, theta):
            self.got.append(np.asarray(theta, float).copy())

    rec = Recorder()
    plant = st._DelayedPlant(rec, 3)
    for k in range(6):
        plant.command(np.full(3, float(k)))
        # nothing reaches the motors for the first 3 commands, then command k - 3
        assert len(rec.got) == max(0, k - 2)
    assert [float(g[0]) for g in rec.got] == [0.0, 1.0, 2.0]


def test_a_command_delay_is_refused_out_of_range_or_without_the_law():
    with pytest.raises(InputError, match="command delay -0.1 s"):
        st.twin_segments(0.0, targets_deg=((15.0, 0.0),), segment_s=1.0, command_delay_s=-0.1)
    with pytest.raises(InputError, match="only with the identified law"):
        st.twin_segments(0.0, targets_deg=((15.0, 0.0),), segment_s=1.0, command_delay_s=0.1)
