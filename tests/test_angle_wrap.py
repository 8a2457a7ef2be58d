"""neckid.units: the conversions and the exact angle wrap, against exact rational arithmetic."""

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from neckid.errors import InputError
from neckid.units import (
    DEG2RAD,
    MAX_ANGLE_DEG,
    RAD2DEG,
    STANDARD_GRAVITY,
    wrap_deg,
    wrap_deg_scalar,
)


def _exact_wrap(x: float) -> float:
    """The wrap of x into [0, 360) in exact rational arithmetic, rounded once."""
    w = float(Fraction(x) % 360)
    return 0.0 if w == 360.0 else w


def test_constants():
    assert DEG2RAD * 180.0 == math.pi and RAD2DEG * math.pi == 180.0
    assert STANDARD_GRAVITY == 9.80665


@given(st.lists(st.floats(-MAX_ANGLE_DEG, MAX_ANGLE_DEG, allow_nan=False), min_size=1, max_size=20))
def test_wrap_is_exact_and_in_range(values):
    got = wrap_deg(np.array(values))
    want = np.array([_exact_wrap(v) for v in values])
    np.testing.assert_array_equal(got, want)
    assert ((got >= 0.0) & (got < 360.0)).all()
    assert not np.signbit(got).any()  # never -0.0


@given(st.lists(st.floats(0.0, 360.0, exclude_max=True), min_size=1, max_size=20))
def test_angles_already_in_range_come_back_unchanged(values):
    np.testing.assert_array_equal(wrap_deg(np.array(values)), np.array(values) + 0.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 2.0**32 * 1.5, -1e20])
def test_wrap_refuses_what_cannot_be_an_angle(bad):
    with pytest.raises(InputError, match="index 1"):
        wrap_deg(np.array([10.0, bad]))


_EDGES = [0.0, -0.0, 360.0, -360.0, -720.0, -1e-20, 1e-300, -5e-324, 359.99999999999994,
          -359.99999999999994, MAX_ANGLE_DEG, -MAX_ANGLE_DEG, 1e9 + 0.5]


@given(st.floats(-MAX_ANGLE_DEG, MAX_ANGLE_DEG, allow_nan=False))
def test_the_scalar_wrap_is_the_array_wrap_bit_for_bit(x):
    for v in (x, *_EDGES):
        got = wrap_deg_scalar(v)
        assert type(got) is float
        assert np.float64(got).tobytes() == wrap_deg(np.array([v]))[0].tobytes(), v  # -0.0 too


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 2.0**32 * 1.5, -1e20])
def test_the_scalar_wrap_refuses_with_the_array_message(bad):
    with pytest.raises(InputError) as one:
        wrap_deg_scalar(bad, "beta_deg")
    with pytest.raises(InputError) as arr:
        wrap_deg(np.array(bad), "beta_deg")
    assert str(one.value) == str(arr.value) and str(one.value).startswith("beta_deg=")
    assert "index" not in str(one.value)  # a single number has no index
