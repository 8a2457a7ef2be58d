"""Counts <-> rad at the winch shaft: one place, round trip within one count."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from neckid.errors import ConfigError, InputError
from neckid.hardware import HardwareConfig, counts_per_rad, counts_to_rad, rad_to_counts


def test_final_neck_resolution():
    cfg = HardwareConfig()
    # 512 lines x 4 edges x 24:1 gear per winch-shaft turn.
    assert cfg.counts_per_turn == 512 * 4 * 24 == 49152
    assert counts_per_rad(cfg) == pytest.approx(49152 / (2 * math.pi))
    assert int(rad_to_counts(2 * math.pi, cfg)) == 49152


@given(st.floats(-8.0, 8.0, allow_nan=False), st.sampled_from([(512, 24.0), (1000, 1.0), (128, 100.0)]))
def test_round_trip_within_one_count(theta, enc):
    cfg = HardwareConfig(encoder_lines=enc[0], gear_ratio=enc[1])
    back = float(counts_to_rad(rad_to_counts(theta, cfg), cfg))
    one_count = 1.0 / counts_per_rad(cfg)
    assert abs(back - theta) <= 0.5 * one_count + 1e-12
    # and counts -> rad -> counts is exact
    c = rad_to_counts(theta, cfg)
    assert rad_to_counts(counts_to_rad(c, cfg), cfg) == c


def test_refuses_non_finite_and_int32_overflow():
    cfg = HardwareConfig()
    with pytest.raises(InputError, match="finite"):
        rad_to_counts([0.0, np.nan, 1.0], cfg)
    with pytest.raises(InputError, match="INTEGER32"):
        rad_to_counts(1e6, cfg)


@pytest.mark.parametrize("kw", [{"encoder_lines": 0}, {"gear_ratio": float("nan")},
                                {"node_ids": (1, 1, 2)}, {"node_ids": (1, 2, 200)},
                                {"heartbeat_producer_ms": 100, "heartbeat_timeout_s": 0.05}])
def test_config_validated_where_built(kw):
    with pytest.raises(ConfigError):
        HardwareConfig(**kw)


def test_config_from_yaml(tmp_path):
    from neckid.hardware.config import hardware_config_from_dict, load_hardware_config

    f = tmp_path / "hw.yaml"
    f.write_text("hardware:\n  encoder_lines: 1024\n  node_ids: [31, 32, 33]\n")
    cfg = load_hardware_config(f)
    assert cfg.counts_per_turn == 1024 * 4 * 24 and cfg.node_ids == (31, 32, 33)
    with pytest.raises(ConfigError, match="encoder_line = 512: unknown key"):
        hardware_config_from_dict({"encoder_line": 512})


def test_virtual_rig_refuses_another_encoder():
    from neckid.hardware.simulated import VirtualRig
    from neckid.twin import VirtualNeck

    with pytest.raises(ConfigError, match="encoder"):
        VirtualRig(VirtualNeck("thesis-soft").simulator(), "enc-check", HardwareConfig(encoder_lines=1000))
