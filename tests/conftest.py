"""Shared test setup: hypothesis profiles and the hardware marker."""

import os

import pytest
from hypothesis import HealthCheck, settings

# CI has 2 cores and a time budget: enough examples to find edge cases, no deadline
# (a loaded machine must not turn into flaky failures).
settings.register_profile("ci", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_addoption(parser):
    parser.addoption("--hardware", action="store_true", help="run tests that need a real neck")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--hardware"):
        return
    skip = pytest.mark.skip(reason="needs a real neck on a CAN bus (use --hardware)")
    for item in items:
        if item.get_closest_marker("hardware") is not None:  # not the tests/hardware folder name
            item.add_marker(skip)
