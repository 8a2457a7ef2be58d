"""The twin refuses commands past the neck's position limit, yet simulates where its
motors physically are (a drive fault may leave one past it): the statics of the
motors' own angles are solved without the command limit, never without the finite check."""

import math

import numpy as np
import pytest

from neckid.errors import InputError
from neckid.twin import VirtualNeck


def test_the_statics_of_a_motor_past_the_limit_are_solved_only_when_it_is_not_a_command():
    neck = VirtualNeck("thesis-soft", seed=0)
    limit = neck.geometry.limits.motor_position_max_rad
    past = np.array([[-(limit + 0.05), 0.0, 0.0]])  # paying cable 1 out: slack, no overload
    with pytest.raises(InputError, match="position limit"):
        neck.settle(past, 0.0)
    res = neck.settle(past, 0.0, within_limits=False, check_tension=False)
    inside = neck.settle(np.array([[-(limit - 0.05), 0.0, 0.0]]), 0.0, check_tension=False)
    # the same physics on both sides of the limit: a continuous pose, not a refusal
    assert math.isfinite(float(res.inclination_rad[0]))
    assert abs(float(res.inclination_rad[0]) - float(inside.inclination_rad[0])) < 0.01
    for bad in (np.nan, np.inf):
        with pytest.raises(InputError, match="finite"):
            neck.settle(np.array([[bad, 0.0, 0.0]]), 0.0, within_limits=False)
    with pytest.raises(InputError):  # and a command through the simulator is still refused
        neck.simulator().command(past[0])
