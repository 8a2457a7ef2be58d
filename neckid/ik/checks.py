"""The contract every :class:`~neckid.ik.base.InverseKinematics` must keep.

Modelled on scikit-learn's ``check_estimator``: :func:`ik_contract_checks`
yields named checks, each a callable that takes the model and raises
AssertionError on a violation; :func:`check_ik_contract` runs them all. The test
suite parametrises over every implementation (analytical, learned, calibrated,
hybrid), so a new model kind gets the whole contract for free.

What the contract says:
- shapes: scalar in -> (3,) out; (n,) in -> (n, 3) out; n = 0 works;
- scalar and batch paths agree, and one pose computed alone equals the same pose
  inside a batch (no hidden batch coupling);
- outputs are finite over the whole workspace, and deterministic;
- orientation is periodic: beta and beta + 360 deg give the same angles;
- bad input is refused with InputError before any output: NaN, inf, inclination
  outside the workspace, negative payload, mismatched lengths, 2-D arrays;
- the model describes itself: its neck, inputs/outputs with units, workspace;
- payload: a payload-blind model ignores it, a payload-aware model accepts arrays.
"""

from __future__ import annotations

import math
from typing import Callable, Iterator

import numpy as np

from neckid.errors import InputError
from neckid.ik.base import OUTPUT_NAMES, InverseKinematics

__all__ = ["ik_contract_checks", "check_ik_contract", "workspace_grid"]

Check = Callable[[InverseKinematics], None]


def workspace_grid(ik: InverseKinematics, n_inc: int = 9, n_ori: int = 13) -> tuple[np.ndarray, np.ndarray]:
    """A grid of poses spanning the model's workspace, deg (flattened arrays)."""
    w = ik.workspace
    inc = np.linspace(w.inclination_min_deg, w.inclination_max_deg, n_inc)
    ori = np.linspace(0.0, 360.0, n_ori, endpoint=False)
    I, O = np.meshgrid(inc, ori, indexing="ij")
    return I.ravel(), O.ravel()


def _raises_input_error(fn: Callable[[], object], what: str) -> None:
    try:
        fn()
    except InputError as exc:
        assert str(exc), f"{what}: InputError without a message"
        return
    raise AssertionError(f"{what}: accepted, expected InputError")


def check_shapes(ik: InverseKinematics) -> None:
    out = ik.motor_angles(10.0, 45.0)
    assert isinstance(out, np.ndarray) and out.shape == (3,), f"scalar -> {getattr(out, 'shape', out)}"
    inc, ori = workspace_grid(ik)
    out = ik.motor_angles(inc, ori)
    assert out.shape == (inc.size, 3), f"batch -> {out.shape}"
    assert out.dtype == np.float64, f"dtype {out.dtype}"
    empty = ik.motor_angles(np.array([]), np.array([]))
    assert empty.shape == (0, 3), f"empty -> {empty.shape}"
    lst = ik.motor_angles([5.0, 6.0], [0.0, 10.0])
    assert lst.shape == (2, 3), f"list -> {lst.shape}"


def check_scalar_matches_batch(ik: InverseKinematics) -> None:
    inc, ori = workspace_grid(ik, 5, 7)
    batch = ik.motor_angles(inc, ori)
    for k in range(0, inc.size, 4):
        one = ik.motor_angles(float(inc[k]), float(ori[k]))
        np.testing.assert_allclose(one, batch[k], rtol=1e-9, atol=1e-9,
                                   err_msg=f"pose {inc[k]}, {ori[k]}: scalar path != batch path")
        single = ik.motor_angles(inc[k:k + 1], ori[k:k + 1])[0]
        np.testing.assert_allclose(single, batch[k], rtol=1e-9, atol=1e-9,
                                   err_msg="a pose alone differs from the same pose in a batch")


def check_finite_and_deterministic(ik: InverseKinematics) -> None:
    inc, ori = workspace_grid(ik, 17, 25)
    a = ik.motor_angles(inc, ori)
    b = ik.motor_angles(inc, ori)
    assert np.isfinite(a).all(), "non-finite motor angles inside the workspace"
    np.testing.assert_array_equal(a, b, err_msg="two identical calls differ")


def check_orientation_periodic(ik: InverseKinematics) -> None:
    inc, ori = workspace_grid(ik, 5, 8)
    a = ik.motor_angles(inc, ori)
    b = ik.motor_angles(inc, ori + 360.0)
    c = ik.motor_angles(inc, ori - 360.0)
    np.testing.assert_allclose(a, b, atol=1e-7, err_msg="beta and beta + 360 deg differ")
    np.testing.assert_allclose(a, c, atol=1e-7, err_msg="beta and beta - 360 deg differ")


def check_rejects_bad_input(ik: InverseKinematics) -> None:
    w = ik.workspace
    mid = 0.5 * (w.inclination_min_deg + w.inclination_max_deg)
    bad = [
        (lambda: ik.motor_angles(math.nan, 0.0), "NaN inclination"),
        (lambda: ik.motor_angles(mid, math.inf), "inf orientation"),
        (lambda: ik.motor_angles(np.array([mid, math.nan]), np.array([0.0, 0.0])), "NaN in a batch"),
        (lambda: ik.motor_angles(w.inclination_max_deg + 1e-6, 0.0), "inclination above max"),
        (lambda: ik.motor_angles(w.inclination_min_deg - 1.0, 0.0), "inclination below min"),
        (lambda: ik.motor_angles(np.array([mid, w.inclination_max_deg + 5]), np.zeros(2)),
         "one bad inclination in a batch"),
        (lambda: ik.motor_angles(mid, 0.0, -0.1), "negative payload"),
        (lambda: ik.motor_angles(mid, 0.0, math.nan), "NaN payload"),
        (lambda: ik.motor_angles(np.full(3, mid), np.zeros(2)), "mismatched lengths"),
        (lambda: ik.motor_angles(np.full((2, 2), mid), np.zeros((2, 2))), "2-D input"),
        (lambda: ik.motor_angles("abc", 0.0), "text"),
    ]
    for fn, what in bad:
        _raises_input_error(fn, what)


def check_describes_itself(ik: InverseKinematics) -> None:
    d = ik.describe()
    assert d.neck == ik.geometry.name, "describe().neck is not the geometry's name"
    assert tuple(d.outputs) == OUTPUT_NAMES, f"outputs {d.outputs}"
    assert d.inputs[:2] == ("inclination_deg", "orientation_deg"), f"inputs {d.inputs}"
    assert ("payload_kg" in d.inputs) == ik.payload_aware, "payload input vs payload_aware"
    for name in d.inputs + d.outputs:
        assert name in d.units, f"no unit for {name}"
    assert d.workspace["inclination_max_deg"] == ik.workspace.inclination_max_deg
    assert isinstance(ik.model_id, str) and ik.model_id, "empty model_id"
    d.to_dict()  # serialisable


def check_payload(ik: InverseKinematics) -> None:
    inc, ori = workspace_grid(ik, 4, 4)
    base = ik.motor_angles(inc, ori)
    zero = ik.motor_angles(inc, ori, np.zeros(inc.size))
    np.testing.assert_allclose(base, zero, atol=1e-12, err_msg="payload None != payload 0")
    some = min(0.5, ik.payload_max_kg)
    loaded = ik.motor_angles(inc, ori, np.full(inc.size, some))
    assert np.isfinite(loaded).all()
    if not ik.payload_aware:
        np.testing.assert_allclose(base, loaded, atol=1e-12,
                                   err_msg="a payload-blind model changed with payload")
    _raises_input_error(lambda: ik.motor_angles(10.0, 0.0, ik.payload_max_kg + 1.0),
                        "payload above the model's maximum")


def check_limits_are_the_necks(ik: InverseKinematics) -> None:
    lim = ik.geometry.limits
    assert ik.payload_max_kg == lim.payload_max_kg, (
        f"payload_max_kg {ik.payload_max_kg} is not the neck's limit {lim.payload_max_kg}")
    inc, ori = workspace_grid(ik, 5, 8)
    out = ik.motor_angles(inc, ori)
    assert np.abs(out).max() <= lim.motor_position_max_rad, "an output beyond the position limit"


def check_forward_is_in_degrees(ik: InverseKinematics) -> None:
    forward = getattr(ik, "forward", None)
    if forward is None:  # only analytical models have a direct kinematics
        return
    inc, ori = workspace_grid(ik, 4, 6)
    keep = inc > 1.0
    back = forward(ik.motor_angles(inc[keep], ori[keep]))
    np.testing.assert_allclose(back.inclination_deg, inc[keep], atol=1e-6,
                               err_msg="forward(motor_angles(pose)) != pose, deg")
    d = (back.orientation_deg - np.mod(ori[keep], 360.0) + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(d, 0.0, atol=1e-6, err_msg="forward orientation, deg")


_CHECKS: tuple[Check, ...] = (
    check_shapes,
    check_scalar_matches_batch,
    check_finite_and_deterministic,
    check_orientation_periodic,
    check_rejects_bad_input,
    check_describes_itself,
    check_payload,
    check_limits_are_the_necks,
    check_forward_is_in_degrees,
)


def ik_contract_checks() -> Iterator[Check]:
    """Yield the contract checks (callables taking the model)."""
    yield from _CHECKS


def check_ik_contract(ik: InverseKinematics) -> None:
    """Run every contract check on ``ik``; raises AssertionError naming the failed check."""
    for check in ik_contract_checks():
        try:
            check(ik)
        except AssertionError as exc:
            raise AssertionError(f"{check.__name__} failed for {ik!r}: {exc}") from exc
