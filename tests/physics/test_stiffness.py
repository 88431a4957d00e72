"""Potential-energy mesh stiffness against published values and analytic limits.

References (docs/physics.md section 3): ROSS 2.3.0 ``Mesh`` (petrobras/ross; Ma et al.
2014 + Sainsot 2004), ISO 6336-1 Method B, and the closed-form Hertz stiffness.
"""

import math

import numpy as np
import pytest

from gearml.physics.faults import BrokenTooth, Pit, PittedTooth, active_flank_x_range_m, \
    random_pitted_tooth
from gearml.physics.geometry import Gear, GearPair, gear_pair_preset
from gearml.physics.stiffness import (hertz_stiffness_n_per_m, mesh_stiffness, pair_compliance,
                                      tooth_compliance)


def _pair(z1, z2, module_m, width_m, bore_d_m, E=2.068e11, bore2_d_m=None):
    g = dict(module_m=module_m, face_width_m=width_m, youngs_modulus_pa=E)
    return GearPair(Gear(teeth=z1, bore_radius_m=bore_d_m / 2, **g),
                    Gear(teeth=z2, bore_radius_m=(bore2_d_m or bore_d_m) / 2, **g))


ROSS_CASES = [
    # pair, (max, min, mean) N/m from ROSS 2.3.0
    (lambda: _pair(19, 48, 3.2e-3, 16e-3, 26.4e-3), (2.952e8, 1.608e8, 2.453e8)),
    (lambda: _pair(62, 62, 2e-3, 20e-3, 35e-3, E=211e9), (4.196e8, 2.349e8, 3.826e8)),
    (lambda: _pair(25, 25, 2e-3, 20e-3, 13e-3), (4.090e8, 2.271e8, 3.353e8)),
]


@pytest.mark.parametrize("make_pair, ref", ROSS_CASES, ids=["19/48", "62/62", "25/25"])
def test_tvms_matches_ross_within_5_percent(make_pair, ref):
    k = mesh_stiffness(make_pair()).stiffness_n_per_m
    got = (k.max(), k.min(), k.mean())
    for name, g, r in zip(("max", "min", "mean"), got, ref):
        assert g == pytest.approx(r, rel=0.05), f"{name}: {g:.4g} vs ROSS {r:.4g}"


@pytest.mark.parametrize(
    "make_pair, single_ref, mean_ref",
    [(lambda: _pair(19, 48, 3.2e-3, 16e-3, 26.4e-3), 2.05e8, 3.05e8),
     (lambda: _pair(30, 90, 2e-3, 10e-3, 20e-3, bore2_d_m=40e-3), 1.41e8, 2.20e8)],
    ids=["19/48", "30/90"],
)
def test_tvms_agrees_with_iso_6336_method_b(make_pair, single_ref, mean_ref):
    pair = make_pair()
    mean = mesh_stiffness(pair).mean_n_per_m
    assert mean == pytest.approx(mean_ref, rel=0.20)
    # ISO c' is the single-pair stiffness; the potential-energy value at the pitch point
    # comes out 20.4-20.6 % below it (ROSS's own single-contact minimum for 19/48,
    # 1.608e8 N/m, is 21.6 % below), so the single-pair check allows 21 %.
    pitch_point = pair.pinion.base_radius_m * math.tan(pair.pressure_angle_rad)
    single = pair_compliance(pair, [pitch_point]).stiffness_n_per_m[0]
    assert single == pytest.approx(single_ref, rel=0.21)


def test_hertz_stiffness_closed_form():
    pair = gear_pair_preset("seed_19_48")
    assert hertz_stiffness_n_per_m(pair.pinion, pair.wheel, 0.016) == pytest.approx(2.856e9, rel=5e-4)
    comp = pair_compliance(pair, np.linspace(pair.contact_start_m, pair.contact_end_m, 7))
    np.testing.assert_allclose(1.0 / comp.hertz, math.pi * 2.068e11 * 0.016 / (4 * (1 - 0.09)))


def test_healthy_tvms_is_periodic_at_mesh_period():
    pair = gear_pair_preset("seed_19_48")
    ms = mesh_stiffness(pair, points_per_mesh=128)
    k = ms.stiffness_n_per_m.reshape(pair.pinion.teeth, 128)
    np.testing.assert_allclose(k, np.broadcast_to(k[0], k.shape), rtol=1e-12)
    # and the interpolant honours it off the grid
    phi = np.linspace(0.0, 2 * math.pi, 997)
    np.testing.assert_allclose(ms.at(phi), ms.at(phi + pair.mesh_period_rad), rtol=1e-9)


def test_single_and_double_contact_zones_follow_contact_ratio():
    pair = gear_pair_preset("seed_19_48")
    n = 1000
    k = mesh_stiffness(pair, points_per_mesh=n).stiffness_n_per_m[:n]
    single = pair_compliance(pair, pair.contact_start_m + pair.base_pitch_m * np.arange(n) / n)
    # double contact lasts (epsilon - 1) of the mesh period
    double_fraction = np.mean(k > 1.2 * single.stiffness_n_per_m.max())
    assert double_fraction == pytest.approx(pair.contact_ratio - 1.0, abs=2.0 / n)


def test_identical_gears_give_symmetric_stiffness():
    # Exchanging identical gears maps contact s to (|T1T2| - s): the single-pair
    # stiffness curve must be mirror-symmetric about the pitch point.
    pair = _pair(25, 25, 2e-3, 20e-3, 13e-3)
    s = np.linspace(pair.contact_start_m, pair.contact_end_m, 201)
    k = pair_compliance(pair, s).stiffness_n_per_m
    np.testing.assert_allclose(k, k[::-1], rtol=1e-6)


def test_root_and_base_circle_branches_agree_at_the_switch():
    # R_f = R_b at Z = 2.5 / (1 - cos 20deg) = 41.45: Z <= 41 uses the straight root
    # segment below the base circle, Z >= 42 starts the beam on the root circle. At the
    # same force angle the tooth compliance falls smoothly with Z (about 4 % per tooth);
    # a mismatch between the branches would show as a kink in that trend at 41 -> 42.
    z_switch = 2.5 / (1 - math.cos(math.radians(20)))

    def compliance(z):
        gear = Gear(teeth=z, module_m=2e-3, face_width_m=0.02, bore_radius_m=0.01)
        assert gear.root_below_base == (z < z_switch)
        c = tooth_compliance(gear, [0.2], fillet=False)
        return c["bending"][0] + c["shear"][0] + c["axial"][0]

    v = {z: compliance(z) for z in (40, 41, 42, 43)}
    steps = {z: v[z + 1] / v[z] - 1 for z in (40, 41, 42)}
    neighbours = 0.5 * (steps[40] + steps[42])
    assert steps[41] == pytest.approx(neighbours, rel=0.05)


def test_fillet_foundation_term_halves_stiffness():
    # physics.md: without the fillet-foundation term stiffness is ~2x the ISO value.
    pair = gear_pair_preset("seed_19_48")
    with_f = mesh_stiffness(pair).mean_n_per_m
    without = mesh_stiffness(pair, fillet=False).mean_n_per_m
    assert 1.8 < without / 3.05e8 < 2.6
    assert without > 2 * with_f


def test_growing_pit_never_raises_stiffness():
    pair = gear_pair_preset("seed_19_48")
    x0, x1 = active_flank_x_range_m(pair)
    from gearml.physics.faults import _radius_at_x_m
    r_c = _radius_at_x_m(pair.pinion, 0.5 * (x0 + x1))
    for depth in (0.1e-3, 0.3e-3, 0.6e-3):
        prev = mesh_stiffness(pair).stiffness_n_per_m
        for radius in (0.2e-3, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3):
            tooth = PittedTooth(0, (Pit(radius, depth, r_c, 8e-3),))
            k = mesh_stiffness(pair, [tooth]).stiffness_n_per_m
            assert np.all(k <= prev * (1 + 1e-12)), f"radius {radius}, depth {depth}"
            assert k.sum() < prev.sum()
            prev = k
    # deeper pits of the same radius never raise stiffness either
    prev = mesh_stiffness(pair).stiffness_n_per_m
    for depth in (0.1e-3, 0.3e-3, 0.6e-3, 0.9e-3):
        k = mesh_stiffness(pair, [PittedTooth(0, (Pit(1e-3, depth, r_c, 8e-3),))]).stiffness_n_per_m
        assert np.all(k <= prev * (1 + 1e-12)) and k.sum() < prev.sum()
        prev = k


def test_pit_shows_once_per_revolution_only_on_its_tooth():
    pair = gear_pair_preset("seed_19_48")
    n = 256
    tooth = random_pitted_tooth(pair, 0.25, 0.8e-3, 0.4e-3, seed=3, tooth=5)
    k0 = mesh_stiffness(pair, points_per_mesh=n).stiffness_n_per_m.reshape(19, n)
    k1 = mesh_stiffness(pair, [tooth], points_per_mesh=n).stiffness_n_per_m.reshape(19, n)
    changed = np.any(k1 < k0 * (1 - 1e-9), axis=1)
    # tooth 5 is in mesh during meshes 5 and 6 (epsilon = 1.65)
    assert changed.tolist() == [m in (5, 6) for m in range(19)]


def test_pitting_effect_matches_independent_prototype():
    # physics.md section 3: 19/48 with the fillet term, 25 % random non-overlapping pits:
    # mean single-pair loss about 2 %, worst-position loss 4-6 %; without fillet 5 % and 12-16 %.
    pair = gear_pair_preset("seed_19_48")
    s = np.linspace(pair.contact_start_m, pair.contact_end_m, 400)[:-1]
    for fillet, mean_range, worst_range in ((True, (0.012, 0.03), (0.035, 0.065)),
                                            (False, (0.035, 0.07), (0.10, 0.17))):
        means, worsts = [], []
        for seed in range(4):
            tooth = random_pitted_tooth(pair, 0.25, 0.8e-3, 0.4e-3, seed=seed)
            k0 = pair_compliance(pair, s, fillet=fillet).stiffness_n_per_m
            k1 = pair_compliance(pair, s, tooth.pits, fillet=fillet).stiffness_n_per_m
            loss = 1 - k1 / k0
            means.append(loss.mean())
            worsts.append(loss.max())
        assert mean_range[0] < np.mean(means) < mean_range[1]
        assert worst_range[0] < np.mean(worsts) < worst_range[1]


def test_row_of_pits_across_the_face_drops_stiffness_by_about_half():
    # physics.md: a row of pits spanning ~94 % of the face width drops the stiffness by
    # up to ~46 % at that position (through the Hertzian contact width, seed Eq. 17).
    pair = gear_pair_preset("seed_19_48")
    x0, x1 = active_flank_x_range_m(pair)
    from gearml.physics.faults import _radius_at_x_m
    r_c = _radius_at_x_m(pair.pinion, 0.5 * (x0 + x1))
    r = 0.5e-3
    n = 15  # 15 mm of 16 mm
    pits = tuple(Pit(r, 0.3e-3, r_c, r + 2 * r * i + 0.5e-3) for i in range(n))
    s = np.linspace(pair.contact_start_m, pair.contact_end_m, 2000)
    loss = 1 - pair_compliance(pair, s, pits).stiffness_n_per_m / pair_compliance(pair, s).stiffness_n_per_m
    assert 0.35 < loss.max() < 0.6


def test_broken_tooth_scales_its_pairs():
    pair = gear_pair_preset("spectraquest_32_80")
    n = 64
    k0 = mesh_stiffness(pair, points_per_mesh=n).stiffness_n_per_m
    k1 = mesh_stiffness(pair, [BrokenTooth(0, "pinion", 0.0)], points_per_mesh=n).stiffness_n_per_m
    assert k1.size == k0.size == 32 * n
    assert np.all(k1 <= k0)
    # missing tooth: its single-contact stretch carries nothing
    assert k1.min() == 0.0
    # a wheel fault makes the table span lcm(32, 80) = 160 meshes = 5 pinion revolutions
    kw = mesh_stiffness(pair, [BrokenTooth(3, "wheel", 0.5)], points_per_mesh=n)
    assert kw.period_rad == pytest.approx(5 * 2 * math.pi)
    assert kw.stiffness_n_per_m.size == 160 * n
    lost = np.flatnonzero(kw.stiffness_n_per_m < k0[0:1].max() * 0 + np.tile(k0, 5) * (1 - 1e-9))
    meshes = np.unique(lost // n)
    # wheel tooth 3 meshes at engagements 3, 83 (mod 160) and the mesh after each
    assert set(meshes) == {3, 4, 83, 84}


def test_mesh_stiffness_rejects_bad_faults():
    pair = gear_pair_preset("seed_19_48")
    with pytest.raises(ValueError, match="tooth = 19"):
        mesh_stiffness(pair, [PittedTooth(19, ())])
    with pytest.raises(ValueError, match="does not fit on the active flank"):
        mesh_stiffness(pair, [PittedTooth(0, (Pit(3e-3, 0.2e-3, 0.031, 8e-3),))])
    with pytest.raises(ValueError, match="face width"):
        mesh_stiffness(pair, [PittedTooth(0, (Pit(0.5e-3, 0.2e-3, 0.031, 0.2e-3),))])
    with pytest.raises(ValueError, match="overlaps"):
        mesh_stiffness(pair, [PittedTooth(0, (Pit(0.5e-3, 0.2e-3, 0.031, 8e-3),
                                              Pit(0.5e-3, 0.2e-3, 0.031, 8.5e-3)))])
    with pytest.raises(ValueError, match="depth_m"):
        mesh_stiffness(pair, [PittedTooth(0, (Pit(0.5e-3, 5e-3, 0.031, 8e-3),))])
    with pytest.raises(ValueError, match="points_per_mesh"):
        mesh_stiffness(pair, points_per_mesh=4)
