"""Gear geometry against closed forms and the seed paper's Table 1."""

import math

import pytest

from gearml.physics.geometry import GEAR_PAIR_PRESETS, Gear, GearPair, gear_pair_preset


def test_seed_19_48_matches_table1_base_radii():
    # Table 1 gives base radii 30.1 / 76.1 mm; the 19/48 pair (m 3.2 mm, 20 deg) gives
    # 28.57 / 72.17 mm base and 30.4 / 76.8 mm pitch radii: the table's radii are within
    # 1 % of the pitch radii, and their ratio is the 48/19 tooth ratio.
    pair = gear_pair_preset("seed_19_48")
    assert pair.pinion.pitch_radius_m == pytest.approx(30.1e-3, rel=0.011)
    assert pair.wheel.pitch_radius_m == pytest.approx(76.1e-3, rel=0.011)
    assert 76.1 / 30.1 == pytest.approx(pair.gear_ratio, rel=0.002)


def test_standard_radii_and_contact_ratio_closed_form():
    pair = gear_pair_preset("seed_30_90")
    p, w = pair.pinion, pair.wheel
    a0 = math.radians(20)
    assert p.base_radius_m == pytest.approx(0.030 * math.cos(a0))
    assert p.root_radius_m == pytest.approx(2e-3 * (15 - 1.25))
    assert p.addendum_radius_m == pytest.approx(0.032)
    # epsilon = [sqrt(Ra1^2-Rb1^2) + sqrt(Ra2^2-Rb2^2) - a sin a0] / (pi m cos a0)
    a = 0.030 + 0.090
    eps = (math.sqrt(0.032**2 - p.base_radius_m**2) + math.sqrt(0.092**2 - w.base_radius_m**2)
           - a * math.sin(a0)) / (math.pi * 2e-3 * math.cos(a0))
    assert pair.contact_ratio == pytest.approx(eps, rel=1e-12)


def test_contact_ratio_of_62_62_reference_pair():
    g = dict(teeth=62, module_m=2e-3, face_width_m=20e-3, bore_radius_m=17.5e-3)
    assert GearPair(Gear(**g), Gear(**g)).contact_ratio == pytest.approx(1.790, abs=0.001)


def test_mesh_frequency():
    pair = gear_pair_preset("seed_19_48")
    assert pair.mesh_frequency_hz(600.0) == pytest.approx(190.0)


@pytest.mark.parametrize("name", sorted(GEAR_PAIR_PRESETS))
def test_presets_build_and_state_their_source(name):
    pair = gear_pair_preset(name)
    assert pair.name == name
    assert len(pair.source) > 40
    assert 1.0 < pair.contact_ratio < 2.0


def test_unknown_preset_names_choices():
    with pytest.raises(ValueError, match="gear preset = 'nope'.*seed_19_48"):
        gear_pair_preset("nope")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(teeth=19, module_m=-3e-3, face_width_m=0.016, bore_radius_m=0.01), "module_m = -0.003"),
        (dict(teeth=19, module_m=3e-3, face_width_m=0.0, bore_radius_m=0.01), "face_width_m = 0.0"),
        (dict(teeth=19, module_m=3e-3, face_width_m=0.016, bore_radius_m=0.05), "bore_radius_m = 0.05"),
        (dict(teeth=3, module_m=3e-3, face_width_m=0.016, bore_radius_m=0.001), "teeth = 3"),
        (dict(teeth=19, module_m=3e-3, face_width_m=0.016, bore_radius_m=0.01,
              poisson_ratio=0.7), "poisson_ratio = 0.7"),
    ],
)
def test_invalid_gear_names_field_and_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Gear(**kwargs)


def test_root_radius_must_be_positive():
    # Z = 2 * dedendum gives R_f = 0: checked before any other derived quantity.
    with pytest.raises(ValueError, match="root_radius_m"):
        Gear(teeth=8, module_m=1e-3, face_width_m=0.01, bore_radius_m=1e-4, dedendum_coeff=4.0)


def test_contact_ratio_below_one_is_rejected():
    # Stub teeth (addendum 0.3 m) on a 20/20 pair give epsilon < 1.
    g = dict(teeth=20, module_m=2e-3, face_width_m=0.01, bore_radius_m=5e-3, addendum_coeff=0.3)
    with pytest.raises(ValueError, match="contact_ratio = 0\\."):
        GearPair(Gear(**g), Gear(**g))


def test_mismatched_modules_rejected():
    with pytest.raises(ValueError, match="wheel.module_m"):
        GearPair(Gear(teeth=19, module_m=3e-3, face_width_m=0.01, bore_radius_m=0.01),
                 Gear(teeth=48, module_m=2e-3, face_width_m=0.01, bore_radius_m=0.01))
