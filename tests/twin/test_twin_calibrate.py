"""Calibration on the shared real data; residuals are reported in deg."""

from pathlib import Path

import numpy as np
import pytest

from neckid.necks import get_neck
from neckid.twin import TwinConfig
from neckid.twin.calibrate import fit_imu_error, fit_twin, steady_states_open_loop, steady_states_step

DATA = Path(__file__).resolve().parents[2] / "data" / "humasoft"


def test_fit_soft25_step_files_reports_residuals_in_degrees(capsys):
    files = [DATA / "three-necks-step" / f"test_soft25mm_{g}gr.csv" for g in (0, 200, 400, 600, 800, 1000)]
    data = steady_states_step(files)
    assert len(data) == 6 and data.payload_kg[-1] == 1.0
    start = TwinConfig().replace(rod={"bending_scale": 0.5}, cables={"stiffness_n_m": 5000.0,
                                                                    "pretension_m": 1e-3})
    res = fit_twin(get_neck("thesis-soft"), data, start, max_nfev=12,
                   bounds={"stiffness_n_m": (500.0, 1e5)})
    with capsys.disabled():
        print(f"\n[calibration soft25mm step] params={res.params} residuals_deg="
              f"{np.round(res.residuals_deg, 2).tolist()} rms={res.rms_deg:.2f} deg "
              f"(start {res.initial_rms_deg:.2f} deg)")
    assert res.residuals_deg.shape == (6,)
    assert res.rms_deg < res.initial_rms_deg
    assert res.rms_deg < 2.0


def test_open_loop_steady_states_match_the_readme():
    d = steady_states_open_loop(DATA / "spring-open-loop" / "spring_test_0gr.csv", 0.0)
    assert len(d) == 70
    # README: 15 deg poses reach about 13.9 deg, 25 deg poses about 21.4 deg on the IMU.
    assert np.mean(d.inclination_deg[:35]) == pytest.approx(13.9, abs=0.6) or \
        np.mean(d.inclination_deg[35:]) == pytest.approx(13.9, abs=0.6)


def test_imu_error_model_from_mocap():
    out = fit_imu_error(DATA / "mocap-vs-imu" / "00-mocap-imu.csv", taus_s=(0.0, 0.5))
    for ax in ("roll", "pitch"):
        assert 0.8 < out[ax]["scale"] < 1.1
        assert out[ax]["fit_rms_deg"] < out[ax]["raw_rms_deg"]
        assert 0.0 < out[ax]["noise_std_deg"] < 0.5
