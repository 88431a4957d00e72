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


def _xz(pair, pit):
    from gearml.physics.faults import flank_x_at_radius_m
    return float(flank_x_at_radius_m(pair.pinion, pit.center_radius_m)), pit.center_z_m


def test_growing_tooth_meets_each_area_and_only_grows():
    """Every state's area is met exactly; each pit of a state is in the next at the same
    place, no smaller and no shallower; pits never overlap (validate_faults passes)."""
    from gearml.physics.faults import growing_pitted_tooth, pitted_area_fraction
    pair = gear_pair_preset("seed_19_48")
    fractions = [0.005, 0.02, 0.05, 0.10, 0.18, 0.30]
    states = growing_pitted_tooth(pair, fractions, radius_m=0.5e-3, depth_m=(0.1e-3, 0.4e-3), seed=3, tooth=7)
    assert [pitted_area_fraction(pair, s.pits) for s in states] == pytest.approx(fractions, rel=1e-9)
    assert all(s.tooth == 7 for s in states)
    assert [s.pits[0].depth_m for s in states] == pytest.approx(np.interp(fractions, [0.005, 0.30], [0.1e-3, 0.4e-3]))
    for before, after in zip(states, states[1:]):
        assert len(after.pits) >= len(before.pits)
        for p, q in zip(before.pits, after.pits):
            assert _xz(pair, q) == pytest.approx(_xz(pair, p), abs=1e-12)
            assert q.radius_m >= p.radius_m * (1 - 1e-12) and q.depth_m >= p.depth_m
    assert len(states[0].pits) == 1 and len(states[-1].pits) > 3       # a nucleus that spreads


def test_growing_tooth_spreads_from_its_nucleus():
    """New pits appear next to existing ones: the grown layout is more compact than a
    random layout of the same area (mean distance of the pits from their centroid)."""
    from gearml.physics.faults import growing_pitted_tooth
    pair = gear_pair_preset("seed_19_48")

    def spread(pits):
        xz = np.array([_xz(pair, p) for p in pits])
        return np.mean(np.hypot(*(xz - xz.mean(0)).T))
    grown = [spread(growing_pitted_tooth(pair, [0.01, 0.04, 0.10], 0.4e-3, 0.3e-3, seed=s)[-1].pits)
             for s in range(8)]
    rand = [spread(random_pitted_tooth(pair, 0.10, 0.4e-3, 0.3e-3, seed=s).pits) for s in range(8)]
    assert np.median(grown) < 0.8 * np.median(rand)


@pytest.mark.parametrize("kwargs, match", [
    ({"area_fractions": [0.1, 0.05]}, "non-decreasing"),
    ({"area_fractions": []}, "non-empty"),
    ({"depth_m": (0.3e-3, 0.1e-3)}, "first <= last"),
    ({"growth": 0.9}, "growth"),
    ({"area_fractions": [0.1, 0.7]}, r"area_fractions\[1\] = 0.7: could not place"),
])
def test_growing_tooth_refuses_what_cannot_grow(kwargs, match):
    from gearml.physics.faults import growing_pitted_tooth
    pair = gear_pair_preset("seed_19_48")
    args = {"area_fractions": [0.05, 0.1], "radius_m": 0.5e-3, "depth_m": 0.2e-3, "seed": 0} | kwargs
    with pytest.raises(ValueError, match=match):
        growing_pitted_tooth(pair, **args)


def test_single_contact_dedendum_lies_one_angular_pitch_of_roll_below_the_tip():
    """The inner point of single-tooth contact B (ISO 6336-2) is where the tooth ahead
    leaves mesh at the pinion tip: their involute roll angles differ by one angular pitch,
    ``sqrt((r_a/r_b)^2 - 1) - sqrt((r_B/r_b)^2 - 1) = 2 pi / Z``; the range then runs up to
    the pitch circle (seed 19/48: 29.73 to 30.40 mm, inside the active flank)."""
    from gearml.physics.faults import (active_flank_x_range_m, flank_x_at_radius_m,
                                       single_contact_dedendum_x_range_m)
    from scipy.optimize import brentq
    pair = gear_pair_preset("seed_19_48")
    p = pair.pinion
    x_b, x_p = single_contact_dedendum_x_range_m(pair)
    r_b = brentq(lambda r: float(flank_x_at_radius_m(p, r)) - x_b, p.base_radius_m, p.addendum_radius_m, xtol=1e-15)
    roll = lambda r: np.sqrt((r / p.base_radius_m) ** 2 - 1.0)
    assert roll(p.addendum_radius_m) - roll(r_b) == pytest.approx(2 * np.pi / p.teeth, rel=1e-9)
    assert x_p == pytest.approx(float(flank_x_at_radius_m(p, p.pitch_radius_m)), rel=1e-12)
    assert r_b * 1e3 == pytest.approx(29.73, abs=0.01) and p.pitch_radius_m * 1e3 == pytest.approx(30.40, abs=0.01)
    x0, x1 = active_flank_x_range_m(pair)
    assert x0 < x_b < x_p < x1


def test_growing_tooth_nucleus_starts_in_its_range_and_none_is_the_whole_flank():
    """The first pit is centred inside ``nucleus_x_range_m`` for every seed; None and the
    active flank's own range give the same layouts (the draws are the old ones)."""
    from gearml.physics.faults import active_flank_x_range_m, growing_pitted_tooth, single_contact_dedendum_x_range_m
    pair = gear_pair_preset("seed_19_48")
    lo, hi = single_contact_dedendum_x_range_m(pair)
    for s in range(12):
        states = growing_pitted_tooth(pair, [0.03, 0.1, 0.2], 0.5e-3, 0.2e-3, seed=s, nucleus_x_range_m=(lo, hi))
        assert lo <= _xz(pair, states[0].pits[0])[0] <= hi
        a = growing_pitted_tooth(pair, [0.03, 0.1], 0.5e-3, 0.2e-3, seed=s)
        b = growing_pitted_tooth(pair, [0.03, 0.1], 0.5e-3, 0.2e-3, seed=s, nucleus_x_range_m=active_flank_x_range_m(pair))
        assert a == b
    with pytest.raises(ValueError, match="nucleus_x_range_m = .*active flank"):
        growing_pitted_tooth(pair, [0.03], 0.5e-3, 0.2e-3, seed=0, nucleus_x_range_m=(0.0, hi))
