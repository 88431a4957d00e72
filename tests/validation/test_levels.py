"""Level / line statistics against closed forms, the extended-contact geometry, and the
seed_rig preset's levels against the seed's figures (the claim of the README table)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness
from gearml.validation import levels as L


def test_order_line_fraction_of_a_tone_and_of_a_tone_in_noise():
    spr, n = 430.2, 2**17
    k = np.arange(n)
    tone = 3.0 * np.cos(2 * math.pi * 32.0 * k / spr + 0.4)
    assert L.order_line_fraction(tone, spr) == pytest.approx(1.0, abs=2e-3)
    noise = np.random.default_rng(0).standard_normal(n) * 3.0 / math.sqrt(2)   # same power
    # line RMS / total RMS = sqrt(1/2) when the noise carries as much power as the tone
    assert L.order_line_fraction(tone + noise, spr) == pytest.approx(math.sqrt(0.5), rel=0.02)
    # white noise alone: the +-0.2-order band holds 0.4 / (spr/2) of its power (the floor)
    assert L.order_line_fraction(noise, spr) == pytest.approx(math.sqrt(0.4 / (spr / 2)), rel=0.1)


def test_level_stats_of_a_sine():
    fs, f = 10_000.0, 600.0
    t = np.arange(20_000) / fs
    x = 2.0 * np.sin(2 * math.pi * f * t) + 0.5 * np.sin(2 * math.pi * 3000.0 * t)
    s = L.level_stats(x, fs, mesh_hz=300.0)
    assert s["rms_m_s2"] == pytest.approx(math.sqrt(2.0 + 0.125), rel=1e-3)
    assert s["dominant_hz"] == pytest.approx(600.0, abs=40.0)          # Welch, 39 Hz bins
    assert s["band_fraction"] == pytest.approx(2.0 / 2.125, rel=1e-3)  # 600 Hz in 50-800
    assert s["mesh_h2_m_s2"] == pytest.approx(2.0, rel=2e-3)
    assert s["mesh_h1_m_s2"] < 1e-2 and s["mesh_h3_m_s2"] < 1e-2


def test_corner_gap_is_second_order_and_the_extension_scales_with_sqrt_load():
    pair = gear_pair_preset("seed_19_48")
    for at_start in (True, False):
        g0 = L._corner_gap_m(pair, 0.0, at_start)
        g1, g2 = (L._corner_gap_m(pair, e, at_start) for e in (2e-3, 4e-3))
        assert abs(g0) < 1e-12 and g1 > 0
        assert g2 / g1 == pytest.approx(4.0, rel=0.05)     # conjugate action: gap ~ eps^2
    k = mesh_stiffness(pair)
    a, b = L.extended_contact_fraction(pair, 11.9, k), L.extended_contact_fraction(pair, 47.6, k)
    assert 0.01 < a["start_mesh_periods"] < 0.05 and 0.01 < a["end_mesh_periods"] < 0.05
    assert b["start_mesh_periods"] / a["start_mesh_periods"] == pytest.approx(2.0, rel=0.05)
    assert a["start_deflection_m"] == pytest.approx(11.9 / pair.pinion.base_radius_m
                                                    / k.stiffness_n_per_m.min())


def test_extended_contact_stiffness_keeps_the_mean_and_spreads_the_steps():
    pair = gear_pair_preset("seed_19_48")
    k = mesh_stiffness(pair)
    s = L.extended_contact_stiffness(k, pair, 0.025)
    assert s.mean_n_per_m == pytest.approx(k.mean_n_per_m, rel=1e-12)
    step = lambda a: np.max(np.abs(np.diff(a.stiffness_n_per_m)))
    assert step(s) < step(k) / 5
    assert L.extended_contact_stiffness(k, pair, 0.0) is k
    with pytest.raises(ValueError, match="fraction = 1.5"):
        L.extended_contact_stiffness(k, pair, 1.5)


def test_seed_rig_preset_healthy_levels_within_a_factor_2_of_the_seed():
    """The claim of the level table for the seed_rig preset path on the physical (rolling-
    bearing) dynamics: healthy seed_19_48, 11.9 N m, corner contact as generated: peaks
    within x2 of 6 / 12.5 / 13.5 m/s^2; the dominant frequency within 10 % of 600 Hz at 500
    rpm only (at 100 and 300 rpm the mesh comb's harmonics on the ~1 kHz motor-coupling
    torsional mode win: see the README section)."""
    from gearml.signals.transfer import force_path_preset
    df = L.seed_demo_table({"seed_rig": L.seed_rig_sensor(force_path_preset("seed_rig"))},
                           ("loaded",), duration_s=1.0)
    assert ((df["peak_over_seed"] > 0.5) & (df["peak_over_seed"] < 2.0)).all(), df
    dom = dict(zip(df["speed_rpm"], df["dominant_hz"]))
    assert abs(dom[500.0] / 600.0 - 1) < 0.1, dom


def test_experiment_seed_rig_levels_and_resonance_on_the_seeds_plain_bearings(compose):
    """``generate experiment=seed_rig`` as configured (the seed's plain bearings: dynamics
    preset seed_rig; housing 3 kg with its own mode at 570 Hz): healthy peaks within x2 of
    the seed's figures at 100 / 300 / 500 rpm, and the dominant frequency within 10 % of the
    seed's 600 Hz at all three (586 / 586 / 625 Hz in the README's level table; at 300 rpm
    the 6th mesh harmonic, 570 Hz, not the 7th, 665 Hz, which wins once the housing's own
    mode is at 585 Hz or above)."""
    import math
    from gearml.datasets.design import PathConfig
    from gearml.signals.transfer import ForcePath
    cfg = compose("generate", ["experiment=seed_rig"])
    path = ForcePath(**PathConfig(**cfg["sensor"]["path"]).resolved())
    assert math.sqrt(path.mount_stiffness_n_per_m / path.housing_mass_kg) / (2 * math.pi) \
        == pytest.approx(570.0, rel=1e-4)      # the housing's own mode, as stated
    df = L.seed_demo_table({"exp": L.seed_rig_sensor(path)}, ("loaded",), duration_s=1.0,
                           dynamics=cfg["dynamics"]["preset"])
    assert ((df["peak_over_seed"] > 0.5) & (df["peak_over_seed"] < 2.0)).all(), df
    dom = dict(zip(df["speed_rpm"], df["dominant_hz"]))
    assert all(abs(f / 600.0 - 1) < 0.1 for f in dom.values()), dom
    assert dom[300.0] < 600.0, dom           # the 6th harmonic's side of the housing mode


def test_sim_rig_line_fractions_takes_the_composed_config_and_leaves_it_as_it_was(compose):
    """The caller composes the generate config (the library never imports the app helper);
    the recordings last ``cfg["sensor"]["duration_s"]``, and ``with_path`` edits a copy."""
    import copy
    cfg = compose("generate", ["experiment=rig_sim", "sensor.duration_s=0.25"])
    before = copy.deepcopy(cfg)
    df = L.sim_rig_line_fractions(cfg, 2, with_path=True)
    assert cfg == before
    assert len(df) == 2 and list(df.columns) == ["recording", "torque_nm", "samples_per_rev",
                                                 "line_fraction"]
    assert ((df["line_fraction"] > 0) & (df["line_fraction"] <= 1)).all(), df
    assert (df["samples_per_rev"] > 100).all(), df
    with pytest.raises(ValueError, match="fault_type"):
        L.sim_rig_line_fractions(cfg, 1, fault_type="no_such_fault")
    with pytest.raises(ValueError, match="generate config"):
        L.sim_rig_line_fractions(None, 1)
