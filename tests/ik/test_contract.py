"""The IK contract suite over every implementation (scikit-learn's test_common model).

Other model kinds (learned, calibrated, hybrid) add themselves to IMPLEMENTATIONS
through their own fixtures in their test modules, calling the same checks.
"""

import pytest

from neckid.ik import ConstantCurvatureIK, InverseKinematics, analytical_ik
from neckid.ik.checks import check_ik_contract, ik_contract_checks
from neckid.necks import get_neck, list_necks


def _analytical_models():
    models = [(f"analytical:{n}", lambda n=n: analytical_ik(get_neck(n))) for n in list_necks()]
    models += [(f"eq4.11:{n}", lambda n=n: ConstantCurvatureIK(get_neck(n), method="eq4.11"))
               for n in ("thesis-soft", "teo")]
    return models


IMPLEMENTATIONS = _analytical_models()


def test_every_preset_is_covered():
    names = {name.split(":", 1)[1] for name, _ in IMPLEMENTATIONS}
    assert set(list_necks()) <= names


@pytest.mark.parametrize("check", list(ik_contract_checks()), ids=lambda c: c.__name__)
@pytest.mark.parametrize("factory", [f for _, f in IMPLEMENTATIONS], ids=[n for n, _ in IMPLEMENTATIONS])
def test_contract(factory, check):
    ik = factory()
    assert isinstance(ik, InverseKinematics)
    check(ik)


class _Broken(ConstantCurvatureIK):
    """A model with hidden mutable state: each call drifts a little."""

    calls = 0

    def _motor_angles(self, alpha, beta, payload):
        type(self).calls += 1
        return super()._motor_angles(alpha, beta, payload) + 1e-3 * type(self).calls


def test_contract_catches_a_broken_model():
    # The suite must be able to fail. (Orientation periodicity cannot be broken any
    # more: the interface wraps orientation into [0, 360) deg before a model sees it.)
    broken = _Broken(get_neck("thesis-soft"), method="eq4.11")
    with pytest.raises(AssertionError):
        check_ik_contract(broken)


def test_orientation_reaches_models_wrapped():
    seen = []

    class Spy(ConstantCurvatureIK):
        def _motor_angles(self, alpha, beta, payload):
            seen.append(beta.copy())
            return super()._motor_angles(alpha, beta, payload)

    ik = Spy(get_neck("thesis-soft"))
    a = ik.motor_angles([10.0, 10.0, 10.0], [-90.0, 720.0 + 45.0, 1e9])
    assert ((seen[0] >= 0) & (seen[0] < 2 * 3.141592653589794)).all()
    import numpy as np

    np.testing.assert_allclose(a, ik.motor_angles([10.0, 10.0, 10.0], [270.0, 45.0, 1e9 % 360.0]),
                               atol=1e-12)
