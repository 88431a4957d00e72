"""gearml.features.localization: the angle convention against the simulator's tooth
numbering, and the per-tooth z-scores against their noise-only closed form."""

import math

import numpy as np
import pytest

from gearml.features.baseline import recording_tsas, tsa_baseline, whitened_difference
from gearml.features.localization import (TOOTH_WINDOW_START_MESH_PERIODS, locate_tooth, tooth_energy_z,
                                          tooth_of_angle, tooth_windows)
from gearml.features.modulation import (ModulationSubspace, modulation_basis, modulation_coefficients,
                                        modulation_functions)
from gearml.features.tsa import TSAResult
from gearml.physics.faults import Pit, PittedTooth
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.signals.sensor import SensorModel
from gearml.signals.simulate import SimulationInput, simulate_batch

Z = 19


def test_tooth_k_window_is_the_mesh_period_centred_one_mesh_period_after_its_engagement():
    pitch = 360.0 / Z
    for k in (0, 5, 18):
        engage = k * pitch
        assert tooth_of_angle(engage + pitch, Z) == k          # the window's centre
        assert tooth_of_angle(engage + 0.51 * pitch, Z) == k
        assert tooth_of_angle(engage + 1.49 * pitch, Z) == k
        assert tooth_of_angle(engage + 0.49 * pitch, Z) == (k - 1) % Z
        assert tooth_of_angle(engage + 1.51 * pitch, Z) == (k + 1) % Z
    win = tooth_windows(Z * 40, Z)
    assert np.bincount(win).tolist() == [40] * Z               # every tooth one mesh period
    assert win[0] == Z - 1 and win[int(0.5 * 40)] == 0          # the mark falls in tooth Z-1's window
    assert TOOTH_WINDOW_START_MESH_PERIODS == 0.5


def test_noise_only_tooth_scores_are_standard_normal():
    """Whitened white noise (unit power per order, some orders weighted): each tooth's
    window energy z-score has mean 0 and standard deviation 1 (the Gaussian closed form
    of the mean and variance of a quadratic form), whatever the weighting."""
    rng = np.random.default_rng(0)
    n = 2 * 400
    bins = n // 2 + 1
    keep = np.zeros(bins)
    keep[1:-1] = 1.0
    gain = np.where(np.arange(bins) > 100, 1.0, 0.3) * keep
    zs = []
    for _ in range(400):
        white = (rng.standard_normal(bins) + 1j * rng.standard_normal(bins)) / math.sqrt(2) * keep
        zs.append(tooth_energy_z(white, keep, gain, n, Z)[0])
    zs = np.array(zs)
    assert abs(zs.mean()) < 0.05
    assert zs.std() == pytest.approx(1.0, abs=0.08)


def test_a_transient_in_tooth_k_window_names_tooth_k_with_its_runner_up():
    """A synthetic TSA: noise plus a burst centred one mesh period after tooth 11 engages
    (the window's centre), the same burst at half amplitude on tooth 4: tooth 11 named,
    tooth 4 the runner-up, the event angle at the burst."""
    rng = np.random.default_rng(3)
    spr, m = 19 * 32, 12
    a = np.arange(spr) / spr * 360.0
    pitch = 360.0 / Z

    def burst(centre_deg, amp):
        return amp * np.exp(-0.5 * ((a - centre_deg) / (0.1 * pitch)) ** 2) * np.cos(2 * np.pi * 90 * a / 360)

    sig = burst(12 * pitch, 3.0) + burst(5 * pitch, 1.5)
    revs = sig[None, :] + rng.standard_normal((m, spr))
    res = TSAResult(revs.mean(0), np.deg2rad(a), m, spr, np.arange(m + 1.0), revs)
    loc = locate_tooth(res, Z)
    assert (loc.tooth, loc.runner_up, loc.method) == (11, 4, "residual")
    assert loc.angle_deg == pytest.approx(12 * pitch, abs=0.15 * pitch)
    assert loc.score > loc.runner_up_score > 3.0
    assert len(loc.scores) == Z


def _pitted(tooth: int) -> tuple:
    # a severe pit near the pitch line (pitch radius 30.4 mm), mid face
    return (PittedTooth(tooth, (Pit(1.2e-3, 4e-4, 0.0306, 0.01), Pit(1.0e-3, 4e-4, 0.0300, 0.004))),)


@pytest.mark.slow
def test_pit_on_tooth_k_is_reported_as_tooth_k_at_any_start_angle_and_speed():
    """The simulator's tooth numbering and the localization's convention agree: a pit on
    pinion tooth k (PittedTooth.tooth, the manifest's faulty_tooth) is named tooth k from
    the TSA referenced to the tach, at start angles 0 and 2.5 rad and at 300 and 500 rpm,
    baseline-relative (2 healthy recordings at other start angles) and cold."""
    pair = gear_pair_preset("seed_19_48")
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    dur = 1.6
    items, keys = [], []
    for rpm in (300.0, 500.0):
        for b, ang in enumerate((1.1, 4.0)):
            items.append(SimulationInput(pair=pair, speed=SpeedProfile.constant(rpm, dur, initial_angle_rad=ang),
                                         torque_nm=10.0, sensor=SensorModel(snr_db=30.0, seed=10 + b), seed=b))
            keys.append(("base", rpm, None, ang))
        for tooth in (0, 7, 18):
            for ang in (0.0, 2.5):
                items.append(SimulationInput(pair=pair, speed=SpeedProfile.constant(rpm, dur, initial_angle_rad=ang),
                                             torque_nm=10.0, faults=_pitted(tooth),
                                             sensor=SensorModel(snr_db=30.0, seed=20 + tooth), seed=3))
                keys.append(("pit", rpm, tooth, ang))
    recs = simulate_batch(items, dur)
    tsas = {}
    for key, rec in zip(keys, recs):
        s = rec.signals
        tsas[key] = recording_tsas(s["acceleration_m_s2"], rec.fs_hz, teeth, tach_v=s["tach_v"],
                                   rpm=s["speed_rpm"], tsa_angle="speed")[0]
    for rpm in (300.0, 500.0):
        base = tsa_baseline([t for k, t in tsas.items() if k[0] == "base" and k[1] == rpm])
        for (kind, r, tooth, ang), t in tsas.items():
            if kind != "pit" or r != rpm:
                continue
            rel, cold = locate_tooth(t, teeth[0], base), locate_tooth(t, teeth[0])
            assert rel.method == "baseline" and cold.method == "residual"
            assert (rel.tooth, cold.tooth) == (tooth, tooth), (rpm, tooth, ang)
            assert tooth_of_angle(rel.angle_deg, teeth[0]) == tooth
            assert rel.score > 5.0 + rel.runner_up_score
    # the learned modulation subspace, fitted on the 300 rpm pits at their tooth, names the
    # pitted tooth at 500 rpm too (a speed it never saw: the templates are the unit's own
    # mesh waveform there)
    fit_base = tsa_baseline([t for k, t in tsas.items() if k[0] == "base" and k[1] == 300.0])
    coefs = []
    for (kind, r, tooth, ang), t in tsas.items():
        if kind == "pit" and r == 300.0:
            wd = whitened_difference(t, fit_base, teeth[0])
            basis = modulation_basis(fit_base.spectrum, wd.noise, teeth[0], [tooth])[0]
            coefs.append(modulation_coefficients(wd.white, basis))
    sub = ModulationSubspace.fit(coefs, dims=2)
    # what it learnt is physical: the modulation lies where the pitted tooth is in contact
    # (0 .. contact ratio mesh periods after its engagement), not elsewhere
    u = np.linspace(-0.5, 2.5, 601)
    f = modulation_functions(sub, u)[0]                       # the leading direction
    inside = (u >= 0.0) & (u <= pair.contact_ratio)
    assert np.sum(f[:, inside] ** 2) > 0.8 * np.sum(f ** 2)
    base = tsa_baseline([t for k, t in tsas.items() if k[0] == "base" and k[1] == 500.0])
    for (kind, r, tooth, ang), t in tsas.items():
        if kind == "pit" and r == 500.0:
            loc = locate_tooth(t, teeth[0], base, subspace=sub)
            assert loc.method == "subspace" and loc.tooth == tooth and loc.score > 5.0 + loc.runner_up_score
