"""The public IK convention (poses in degrees both ways), the limits from the neck's
geometry, the one resolver of --ik / --model, and the training domain of fitted models."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from neckid.errors import InputError, OutOfDomainWarning
from neckid.ik import (
    CalibratedAnalyticalIK,
    ConstantCurvatureIK,
    ForwardPose,
    ModelFolderError,
    analytical_ik,
    load_model,
    resolve_ik,
)
from neckid.necks import get_neck, list_necks
from neckid.necks.limits import Limits


@pytest.mark.parametrize("neck", list_necks())
def test_forward_returns_degrees_and_inverts_motor_angles(neck):
    ik = analytical_ik(get_neck(neck))
    w = ik.workspace
    inc = np.linspace(w.inclination_min_deg, w.inclination_max_deg, 7)[1:]
    ori = np.linspace(0.0, 350.0, 6)
    I, O = (a.ravel() for a in np.meshgrid(inc, ori))
    back = ik.forward(ik.motor_angles(I, O))
    assert isinstance(back, ForwardPose)
    np.testing.assert_allclose(back.inclination_deg, I, atol=1e-6)
    np.testing.assert_allclose((back.orientation_deg - O + 180.0) % 360.0 - 180.0, 0.0, atol=1e-6)
    assert ((back.orientation_deg >= 0.0) & (back.orientation_deg < 360.0)).all()


def test_forward_orientation_is_nan_at_zero_inclination():
    ik = ConstantCurvatureIK(get_neck("thesis-soft"))
    back = ik.forward(np.zeros((2, 3)))
    np.testing.assert_array_equal(back.inclination_deg, 0.0)
    assert np.isnan(back.orientation_deg).all()
    one = ik.forward(ik.motor_angles(10.0, 0.0))
    assert one.orientation_deg.shape == () and float(one.orientation_deg) == pytest.approx(0.0, abs=1e-9)


def test_payload_and_motor_limits_come_from_the_geometry():
    g = get_neck("spring")
    ik = analytical_ik(g)
    top = g.limits.payload_max_kg
    assert ik.payload_max_kg == top
    ik.motor_angles(20.0, 90.0, top)  # at the limit: accepted
    with pytest.raises(InputError, match=rf"payload_kg=5.0: above the neck's maximum {top} kg"):
        ik.motor_angles(20.0, 90.0, 5.0)
    with pytest.raises(InputError, match=r"payload_kg=5.0 \(index 1\): above the neck's maximum"):
        ik.motor_angles([20.0, 20.0], [90.0, 90.0], [1.0, 5.0])
    # a tighter motor position limit: the same pose is now refused, scalar and batch alike
    theta = ConstantCurvatureIK(get_neck("thesis-soft")).motor_angles(40.0, 90.0)
    tight = dataclasses.replace(get_neck("thesis-soft"),
                                limits=Limits(motor_position_max_rad=0.5 * float(np.abs(theta).max())))
    strict = ConstantCurvatureIK(tight)
    with pytest.raises(InputError, match="beyond the neck's position limit"):
        strict.motor_angles(40.0, 90.0)
    with pytest.raises(InputError, match=r"motor angle 1 = .* \(command 1\): beyond the neck's position limit"):
        strict.motor_angles([1.0, 40.0], [90.0, 90.0])


def test_orientation_passes_wrap_deg():
    ik = ConstantCurvatureIK(get_neck("thesis-soft"))
    np.testing.assert_allclose(ik.motor_angles(20.0, -90.0), ik.motor_angles(20.0, 270.0), atol=1e-12)
    np.testing.assert_allclose(ik.motor_angles([20.0], [3600.0 + 10.0]), ik.motor_angles([20.0], [10.0]),
                               atol=1e-9)
    with pytest.raises(InputError, match="orientation_deg=1e\\+20"):
        ik.motor_angles(20.0, 1e20)
    with pytest.raises(InputError, match="orientation_deg"):
        ik.motor_angles([20.0], [1e20])


def test_resolve_ik(tmp_path):
    g = get_neck("thesis-soft")
    assert isinstance(resolve_ik(None, g), ConstantCurvatureIK)
    assert isinstance(resolve_ik("analytical", g), ConstantCurvatureIK)
    with pytest.raises(InputError, match="expected 'analytical' or a model folder"):
        resolve_ik(str(tmp_path / "missing"), g)
    with pytest.raises(ModelFolderError, match="no config.json"):
        resolve_ik(str(tmp_path), g)
    from neckid.cli.common import resolve_ik as cli_resolve

    assert type(cli_resolve(g, None)) is ConstantCurvatureIK  # the CLI delegates to the same function


def _fitted(tmp_path):
    g = get_neck("thesis-soft")
    cc = ConstantCurvatureIK(g)
    rng = np.random.default_rng(0)
    inc, ori = rng.uniform(5, 25, 200), rng.uniform(0, 360, 200)
    return g, CalibratedAnalyticalIK.fit(g, inc, ori, cc.motor_angles(inc, ori)), (inc, ori)


def test_analytical_models_have_no_training_domain():
    ik = analytical_ik(get_neck("teo"))
    assert ik.training_domain is None
    assert ik.check_domain(ik.workspace.inclination_max_deg, 0.0, strict=True)


def test_calibrated_domain_round_trips_through_the_folder(tmp_path):
    from neckid.ik.domain import TrainingDomain

    g, ik, (inc, ori) = _fitted(tmp_path)
    ik.training_domain = TrainingDomain.from_samples(inc, ori, None, "abc")
    back = load_model(ik.export(tmp_path / "cal"))
    assert back.training_domain == ik.training_domain
    assert back.training_domain.inclination_deg == (inc.min(), inc.max())
    with pytest.warns(OutOfDomainWarning, match="outside the training domain"):
        back.check_domain([30.0], [0.0])
    with pytest.raises(InputError, match="calibrated-cc model: inclination_deg=1.0"):
        back.check_domain(1.0, 0.0, strict=True)
