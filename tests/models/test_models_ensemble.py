"""A trained seed ensemble: its spread grows outside the training domain, and each member
is the run its seed gives."""

from __future__ import annotations

import numpy as np
import pytest

from neckid.datasets.generator import generate_dataset
from neckid.ik import EnsembleIK, LearnedIK, analytical_ik, load_model
from neckid.models.config_train import train_config_from_dict
from neckid.models.ensemble import export_ensemble, member_configs, train_ensemble, training_poses
from neckid.necks import get_neck
from neckid.trajectories.loader import trajectory_from_dict

pytest.importorskip("torch")

#: The training domain: inclinations 5..25 deg, payloads 0..0.6 kg (thesis Section 3.3's
#: spring neck, whose analytical model bends less under a payload, Eq. 3.9).
TRAINING_GRID = {"kind": "grid", "inclination_deg": [5, 7.5, 10, 12.5, 15, 17.5, 20, 22.5, 25],
                 "orientation_deg": {"start": 0, "stop": 340, "step": 20}, "dwell_s": 0.1,
                 "sample_rate_hz": 10, "payload_schedule_kg": {"start": 0.0, "stop": 0.6, "step": 0.2}}


def _config(epochs: int, seeds, hidden=(16, 16)):
    return train_config_from_dict({
        "name": "ensemble-test",
        "model": {"hidden": list(hidden), "activation": "tanh", "orientation_encoding": "tilt",
                  "inputs": ["inclination_deg", "orientation_deg", "payload_kg"]},
        "trainer": {"epochs": epochs, "batch_size": "full", "learning_rate": 0.03,
                    "weight_decay": 0.0},
        "ensemble": {"seeds": list(seeds)}})


@pytest.fixture(scope="module")
def spring_data():
    g = get_neck("spring")
    ds = generate_dataset(analytical_ik(g), trajectory_from_dict(TRAINING_GRID), samples_per_pose=1,
                          seed=0)
    return g, ds


@pytest.fixture(scope="module")
def trained(spring_data, tmp_path_factory):
    g, ds = spring_data
    cfg = _config(150, (0, 1, 2))
    results = train_ensemble(cfg, ds, progress=False)
    folder = tmp_path_factory.mktemp("ens") / "model"
    metrics = export_ensemble(results, folder, g, cfg, ds)
    return load_model(folder), metrics, results


def _median_spread(ens: EnsembleIK, inc_deg, pay_kg, seed):
    rng = np.random.default_rng(seed)
    n = 400
    inc = rng.uniform(*inc_deg, n)
    ori = rng.uniform(0.0, 360.0, n)
    pay = rng.uniform(*pay_kg, n)
    return float(np.median(ens.motor_angles_spread(inc, ori, pay).spread_max_rad))


def test_the_spread_grows_outside_the_training_domain(trained):
    ens, metrics, _ = trained
    assert ens.training_domain.inclination_deg == (5.0, 25.0)
    assert ens.training_domain.payload_kg == (0.0, 0.6)
    inside = _median_spread(ens, (5.0, 25.0), (0.0, 0.6), 1)
    held_out_payload = _median_spread(ens, (5.0, 25.0), (0.9, 1.2), 2)
    beyond_poses = _median_spread(ens, (30.0, 35.0), (0.0, 0.6), 3)
    # Measured (150 epochs, 3 members): inside ~0.02 rad, held-out payloads and poses
    # beyond the range ~0.09-0.10 rad, 4-5 times more; the test asks for twice.
    assert held_out_payload > 2.0 * inside, (inside, held_out_payload)
    assert beyond_poses > 2.0 * inside, (inside, beyond_poses)
    # The members are fitted: the mean is an IK of this neck, not noise.
    assert metrics["rmse_deg"] < 10.0 and metrics["n_members"] == 3


def test_the_threshold_comes_from_the_training_poses(trained, spring_data):
    ens, metrics, _ = trained
    g, ds = spring_data
    inc, ori, pay = training_poses(_config(150, (0, 1, 2)), ds, g.workspace)
    smax = ens.motor_angles_spread(inc, ori, pay).spread_max_rad
    rule = ens.spread
    assert rule.reference == "training poses" and rule.n_reference == inc.size == len(ds.subset("train"))
    assert rule.reference_quantile_rad == pytest.approx(float(np.quantile(smax, 0.99)), rel=1e-12)
    assert rule.threshold_rad == pytest.approx(2.0 * rule.reference_quantile_rad, rel=1e-12)
    assert metrics["spread_threshold_rad"] == rule.threshold_rad
    # every training pose passes the check; (almost) every pose far out of the domain fails
    assert ens.check_domain(inc, ori, pay, strict=True)
    assert (smax <= rule.threshold_rad).all()


def test_each_member_is_the_run_of_its_seed(spring_data, tmp_path):
    from neckid.models.trainer import train

    g, ds = spring_data
    cfg = _config(5, (3, 8), hidden=(6,))
    assert [c.trainer.seed for c in member_configs(cfg)] == [3, 8]
    export_ensemble(train_ensemble(cfg, ds, progress=False), tmp_path / "ens", g, cfg, ds)
    ens = load_model(tmp_path / "ens")
    alone = train(cfg.with_overrides(seed=8), ds, progress=False)
    from neckid.models.folder import export_model

    oracle = LearnedIK.load(export_model(alone, tmp_path / "alone", g))
    inc, ori = np.linspace(5, 25, 7), np.linspace(0, 300, 7)
    np.testing.assert_allclose(ens.members[1].motor_angles(inc, ori, 0.3),
                               oracle.motor_angles(inc, ori, 0.3), rtol=0, atol=1e-12)
    assert ens.seeds == (3, 8)
    assert not np.allclose(ens.members[0].motor_angles(inc, ori, 0.3), oracle.motor_angles(inc, ori, 0.3))
