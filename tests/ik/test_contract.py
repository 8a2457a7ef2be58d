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
    """A model that ignores orientation periodicity by using raw degrees linearly."""

    def _motor_angles(self, alpha, beta, payload):
        out = super()._motor_angles(alpha, beta, payload)
        return out + beta[:, None] * 1e-3


def test_contract_catches_a_broken_model():
    # The suite must be able to fail: a model that is not periodic in orientation.
    broken = _Broken(get_neck("thesis-soft"), method="eq4.11")
    with pytest.raises(AssertionError, match="check_orientation_periodic"):
        check_ik_contract(broken)
