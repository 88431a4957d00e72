"""Corner contact inside the one-sided per-pair contact (``mesh_excitation(contact_extension=
"loaded")``, issue #14): the quasi-static deflection of the table against the quasi-static
load-sharing table of ``mesh_stiffness``, and premature contact of an advanced tooth against
the closed-form criterion (corner gap = deflection + pitch advance)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from gearml.physics.deviations import GearDeviations
from gearml.physics.dynamics import static_mesh_deflection
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import (corner_gap_m, corner_reach_gap_m, mesh_excitation,
                                      mesh_stiffness)

PAIR = gear_pair_preset("seed_19_48")
N = 256          # grid points per mesh period


def _deflections(exc, force_n):
    k, e = exc.pair_stiffness_n_per_m, exc.pair_error_m
    return np.array([static_mesh_deflection(k[i], e[i], force_n) for i in range(k.shape[0])])


@pytest.mark.parametrize("torque_nm", [0.0, 2.0, 11.9, 47.6])
def test_zero_deviations_give_the_quasi_static_load_sharing_table(torque_nm):
    """With perfect gears the one-sided contact with corner gaps solves the same load
    sharing as the precomputed table: delta = F / k_t(loaded) at every angle."""
    force = torque_nm / PAIR.pinion.base_radius_m
    exc = mesh_excitation(PAIR, contact_extension="loaded")
    table = mesh_stiffness(PAIR, contact_extension="loaded", torque_nm=torque_nm)
    np.testing.assert_allclose(_deflections(exc, force), force / table.stiffness_n_per_m,
                               rtol=1e-12, atol=1e-18)


def test_theoretical_path_is_unchanged_and_corner_slots_sit_outside_it():
    plain = mesh_excitation(PAIR)
    ext = mesh_excitation(PAIR, contact_extension="loaded")
    k0, k1 = plain.pair_stiffness_n_per_m, ext.pair_stiffness_n_per_m
    on = k0 > 0
    np.testing.assert_array_equal(k1[on], k0[on])                 # same pairs, same k ...
    np.testing.assert_array_equal(ext.pair_error_m[on], 0.0)      # ... on their theoretical path
    extra = (k1 > 0) & ~on
    assert extra.any()
    assert np.all(ext.pair_error_m[extra] > 0)                    # a rigid-body gap
    # the slot holds corner contact up to its reach, where the gap is tens of um
    reach = corner_reach_gap_m(PAIR)
    assert ext.pair_error_m[extra].max() <= max(reach.values()) * (1 + 1e-12)
    assert min(reach.values()) > 30e-6


def _advanced_tooth(advance_m, tooth=5):
    """Pinion tooth ``tooth``'s flank advanced by ``advance_m`` along the line of action
    (material added: its pair closes earlier than the others by that much)."""
    f = np.zeros(PAIR.pinion.teeth)
    f[tooth] = -advance_m / math.cos(PAIR.pressure_angle_rad)
    return GearDeviations.from_cumulative_pitch(f), tooth


@pytest.mark.parametrize("advance_um", [0.0, 3.0, 10.0])
def test_an_advanced_tooth_touches_where_its_corner_gap_equals_deflection_plus_advance(advance_um):
    """Quasi-statically, before the advanced pair's theoretical start one pair carries
    F alone: delta = F / k_single + e_other. The advanced pair (error e_other - a) touches
    where its corner gap g(theta) = F / k_single + a: premature contact (Smith 2003 ch. 3),
    which grows like sqrt(a) (the gap is quadratic in the roll angle)."""
    torque = 11.9
    force = torque / PAIR.pinion.base_radius_m
    dev, tooth = _advanced_tooth(advance_um * 1e-6)
    exc = mesh_excitation(PAIR, deviations=(dev, None), contact_extension="loaded")
    k, e = exc.pair_stiffness_n_per_m, exc.pair_error_m
    delta = _deflections(exc, force)
    start = tooth * N                          # grid row of the tooth's theoretical start
    rows = np.arange(start - N // 2, start)    # the half mesh before it
    # the slot of the tooth's pair: in contact on the theoretical path from `start` on only
    plain = mesh_excitation(PAIR).pair_stiffness_n_per_m
    slot = int(np.flatnonzero((plain[start] > 0) & (plain[start - 1] == 0))[0])
    touching = rows[(k[rows, slot] > 0) & (delta[rows] > e[rows, slot])]
    first = touching.min() if touching.size else start
    measured = (start - first) * PAIR.mesh_period_rad / N
    # closed form: the single pair's deflection just before the start, plus the advance
    k_single = float(k[start - 1].sum() - k[start - 1, slot])
    target = force / k_single + advance_um * 1e-6
    expected = brentq(lambda x: corner_gap_m(PAIR, x, True) - target, 1e-9,
                      0.2 * PAIR.mesh_period_rad, xtol=1e-14)
    step = PAIR.mesh_period_rad / N
    assert abs(measured - expected) <= 1.01 * step, (measured / step, expected / step)
    if advance_um:
        assert measured > 2 * step             # clearly earlier than the perfect pair's ~6 steps


def test_refuses_an_unknown_extension():
    with pytest.raises(ValueError, match="contact_extension"):
        mesh_excitation(PAIR, contact_extension="tip")


def test_corner_contact_bridges_the_hand_over_that_pitch_errors_open():
    """3 um pitch errors at the seed's 11.9 N m (static deflection 2.6 um): on the theoretical
    path alone a lagging pair takes over late and the teeth briefly separate (free flight and
    impact); with corner contact the advanced pairs touch early on their tip corners, so the
    mesh never opens and double contact lasts longer."""
    from gearml.physics import dynamics as dyn
    from gearml.physics.speed import SpeedProfile

    rng = np.random.default_rng(1)
    f = rng.uniform(-1, 1, PAIR.pinion.teeth) * 3e-6 / math.cos(PAIR.pressure_angle_rad)
    dev = GearDeviations.from_cumulative_pitch(f)
    params = dyn.dynamic_preset("physical", PAIR, mesh_stiffness(PAIR))
    share = {}
    for ext in ("none", "loaded"):
        exc = mesh_excitation(PAIR, deviations=(dev, None), contact_extension=ext)
        res = dyn.simulate_dynamics(PAIR, params, exc, SpeedProfile.constant(400.0), 11.9, 0.04,
                                    method="rk4", output_every=1)
        share[ext] = np.bincount(res.pairs_in_contact, minlength=3) / res.pairs_in_contact.size
    assert share["none"][0] > 0 and share["loaded"][0] == 0, share
    assert share["loaded"][2] > share["none"][2] + 0.01, share
