import numpy as np
import pytest

from gearml.physics.faults import (BrokenTooth, Pit, PittedTooth, active_flank_x_range_m,
                                   flank_x_at_radius_m, pitted_area_fraction, random_pitted_tooth)
from gearml.physics.geometry import gear_pair_preset


def test_flank_x_is_radius_on_the_base_circle_and_below_radius_above():
    pair = gear_pair_preset("seed_19_48")
    g = pair.pinion
    a2 = g.half_base_tooth_angle_rad
    assert flank_x_at_radius_m(g, g.base_radius_m) == pytest.approx(g.base_radius_m * np.cos(a2))
    # above the base circle, x = r cos(polar angle from the centre line) < r
    r = g.pitch_radius_m
    polar = np.pi / (2 * g.teeth)  # half tooth angle at the pitch circle
    assert flank_x_at_radius_m(g, r) == pytest.approx(r * np.cos(polar), rel=1e-9)


@pytest.mark.parametrize("severity", [0.05, 0.25, 0.4])
def test_random_layout_hits_severity_without_overlap(severity):
    pair = gear_pair_preset("seed_19_48")
    tooth = random_pitted_tooth(pair, severity, 0.6e-3, 0.3e-3, seed=11, radius_jitter=0.3)
    assert pitted_area_fraction(pair, tooth.pits) == pytest.approx(severity, rel=1e-9)
    x = np.array([float(flank_x_at_radius_m(pair.pinion, p.center_radius_m)) for p in tooth.pits])
    z = np.array([p.center_z_m for p in tooth.pits])
    r = np.array([p.radius_m for p in tooth.pits])
    d = np.hypot(x[:, None] - x[None], z[:, None] - z[None])
    np.fill_diagonal(d, np.inf)
    assert np.all(d >= r[:, None] + r[None] - 1e-12)
    x0, x1 = active_flank_x_range_m(pair)
    assert np.all(x - r >= x0 - 1e-12) and np.all(x + r <= x1 + 1e-12)


def test_random_layout_is_seeded():
    pair = gear_pair_preset("seed_19_48")
    a = random_pitted_tooth(pair, 0.2, 0.5e-3, 0.3e-3, seed=7)
    b = random_pitted_tooth(pair, 0.2, 0.5e-3, 0.3e-3, seed=7)
    c = random_pitted_tooth(pair, 0.2, 0.5e-3, 0.3e-3, seed=8)
    assert a == b and a != c


def test_impossible_severity_is_reported():
    pair = gear_pair_preset("seed_19_48")
    with pytest.raises(ValueError, match="severity = 0.9"):
        random_pitted_tooth(pair, 0.9, 0.8e-3, 0.3e-3, seed=0, max_tries=200)
    with pytest.raises(ValueError, match="radius_m = 0.01"):
        random_pitted_tooth(pair, 0.2, 0.01, 0.3e-3, seed=0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(radius_m=-1e-3, depth_m=1e-4, center_radius_m=0.03, center_z_m=0.008), "Pit.radius_m = -0.001"),
    (dict(radius_m=1e-3, depth_m=0.0, center_radius_m=0.03, center_z_m=0.008), "Pit.depth_m = 0.0"),
])
def test_pit_rejects_negative_sizes(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Pit(**kwargs)


def test_broken_tooth_validation():
    with pytest.raises(ValueError, match="gear = 'sun'"):
        BrokenTooth(0, "sun")
    with pytest.raises(ValueError, match="remaining_width_fraction = 1.2"):
        BrokenTooth(0, "pinion", 1.2)
    with pytest.raises(ValueError, match="PittedTooth.tooth = -1"):
        PittedTooth(-1)
