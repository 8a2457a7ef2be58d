"""Public API and config validation of neckid.twin."""

import pytest

import neckid.twin as twin
from neckid.cli.main import main
from neckid.errors import ConfigError
from neckid.twin import TwinConfig, load_twin_config, twin_config_from_dict


def test_all_names_exist():
    for name in twin.__all__:
        assert hasattr(twin, name)


@pytest.mark.parametrize("neck", ["thesis-soft", "teo", "spring"])
def test_preset_configs_load_and_round_trip(neck):
    cfg = load_twin_config(neck)
    assert cfg.neck == neck
    assert twin_config_from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize("data, word", [
    ({"cables": {"stiffnes_n_m": 1.0}}, "unknown key"),
    ({"rod": {"bending_scale": -1}}, "bending_scale"),
    ({"imu": {"scale": [1.0]}}, "2 numbers"),
    ({"bogus": {}}, "unknown key"),
])
def test_bad_config_names_the_key(data, word):
    with pytest.raises(ConfigError, match=word):
        twin_config_from_dict(data)


def test_soft_arm_is_refused_with_a_clear_message():
    with pytest.raises(ConfigError, match="straight cables"):
        twin.VirtualNeck("soft-arm", TwinConfig())


def test_bench_twin_is_discovered(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "twin", "--help"])
    assert "real time" in capsys.readouterr().out
