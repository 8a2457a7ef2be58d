"""Neck geometry: presets load, validation names the key and the value."""

import dataclasses

import pytest
import yaml

from neckid.errors import ConfigError
from neckid.necks import NeckGeometry, geometry_from_dict, get_neck, list_necks, load_geometry

EXPECTED = {
    # name: (L0, a, b, winch) from the issue and the thesis
    "thesis-soft": (0.107, 0.05, 0.05, 0.0075),
    "teo": (0.1085, 0.052, 0.052, 0.0075),
    "spring": (0.1, 0.05, 0.05, 0.010),
    "soft-arm": (0.2, None, None, 0.0093),
}


def test_presets_exist_and_match_the_thesis():
    assert set(EXPECTED) <= set(list_necks())
    for name, (L0, a, b, r) in EXPECTED.items():
        g = get_neck(name)
        assert isinstance(g, NeckGeometry) and g.name == name
        assert g.length_m == L0 and g.winch_radius_m == r
        if a is not None:
            assert g.base_radius_m == a and g.platform_radius_m == b
        assert g.cable_angles_deg == (90.0, 210.0, 330.0)
        assert g.workspace.inclination_min_deg == 0 and g.workspace.inclination_max_deg == 40


def test_spring_preset_has_table_3_1():
    s = get_neck("spring").spring
    assert (s.wire_diameter_m, s.active_coils, s.shear_modulus_pa, s.elastic_modulus_pa) == (
        0.003, 15, 80e9, 200e9)
    assert get_neck("soft-arm").routing_radius_m > 0


def test_geometry_is_frozen_and_round_trips():
    g = get_neck("teo")
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.length_m = 1.0  # type: ignore[misc]
    assert geometry_from_dict(g.to_dict()) == g


@pytest.mark.parametrize("key,value,fragment", [
    ("length_m", -0.1, "length_m"),
    ("length_m", "abc", "length_m"),
    ("winch_radius_m", 0.0, "winch_radius_m"),
    ("kind", "rigid", "kind"),
    ("cable_angles_deg", [90, 210], "cable_angles_deg"),
    ("colour", "red", "colour"),
])
def test_validation_names_key_and_value(key, value, fragment):
    d = get_neck("thesis-soft").to_dict()
    d[key] = value
    with pytest.raises(ConfigError) as exc:
        geometry_from_dict(d)
    assert fragment in str(exc.value) and (repr(value) in str(exc.value) or key == "colour")


def test_workspace_validation(tmp_path):
    d = get_neck("thesis-soft").to_dict()
    d["workspace"] = {"inclination_min_deg": 10, "inclination_max_deg": 5}
    with pytest.raises(ConfigError, match="workspace.inclination_max_deg"):
        geometry_from_dict(d)
    d["workspace"] = {"inclination_max_deg": 30}
    p = tmp_path / "small.yaml"
    d["name"] = "small"
    p.write_text(yaml.safe_dump(d))
    g = load_geometry(p)
    assert g.workspace.inclination_max_deg == 30
    assert get_neck(str(p)) == g


def test_unknown_neck_lists_the_known_ones():
    with pytest.raises(ConfigError) as exc:
        get_neck("giraffe")
    assert "giraffe" in str(exc.value) and "thesis-soft" in str(exc.value)


def test_every_preset_carries_its_limits_block():
    import yaml as _yaml

    from neckid.necks import Limits
    from neckid.necks.presets import configs_dir

    for name in list_necks():
        raw = _yaml.safe_load((configs_dir() / "necks" / f"{name}.yaml").read_text())
        assert set(raw["limits"]) == {"motor_position_max_rad", "payload_max_kg",
                                      "motor_velocity_max_rad_s"}
        g = get_neck(name)
        assert isinstance(g.limits, Limits) and g.limits == Limits(**raw["limits"])
        assert geometry_from_dict(g.to_dict()).limits == g.limits


@pytest.mark.parametrize("limits, fragment", [
    ({"payload_max_kg": 0}, "limits.payload_max_kg = 0: must be greater than 0"),
    ({"motor_position_max_rad": "8"}, "limits.motor_position_max_rad = '8': expected a number"),
    ({"motor_position_max_rad": float("inf")}, "limits.motor_position_max_rad = inf: expected a finite"),
    ({"payload_max": 3}, "limits.payload_max = 3: unknown key (allowed: motor_position_max_rad, "
                         "motor_velocity_max_rad_s, payload_max_kg)"),
])
def test_limits_are_validated_with_the_geometry(limits, fragment):
    d = get_neck("thesis-soft").to_dict()
    d["limits"] = limits
    with pytest.raises(ConfigError) as exc:
        geometry_from_dict(d)
    assert str(exc.value).startswith(fragment), str(exc.value)


def test_direct_construction_validates_too():
    from neckid.necks import Limits

    with pytest.raises(ConfigError, match=r"payload_max_kg = -1: must be greater than 0"):
        Limits(payload_max_kg=-1)
    with pytest.raises(ConfigError, match="spring = null: the 'spring' kind needs a spring block"):
        dataclasses.replace(get_neck("thesis-soft"), kind="spring")
