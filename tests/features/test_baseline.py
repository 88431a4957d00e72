"""gearml.features.baseline against closed forms: noise-only differences are N(0, 1)
z-scores whatever the unit's own signal; a known added signal moves them by its SNR."""

import math

import numpy as np
import pytest

from gearml.features.baseline import (BASELINE_KEYS, baseline_statistics, tsa_baseline, tsa_noise_power,
                                      tsa_spectrum)
from gearml.features.tsa import TSAResult

SPR, M, Z, SIGMA = 512, 12, 19, 1.0


def _result(signal, rng, sigma=SIGMA, m=M):
    revs = signal[None, :] + sigma * rng.standard_normal((m, signal.size))
    spr = signal.size
    return TSAResult(revs.mean(axis=0), 2 * np.pi * np.arange(spr) / spr, m, spr, np.arange(m + 1.0), revs)


def _unit_signal(spr=SPR, scale=1000.0):
    """A unit's own healthy signal, far above the noise: mesh harmonics, shaft orders and a
    fixed tooth-to-tooth pattern (its deviations)."""
    a = 2 * np.pi * np.arange(spr) / spr
    rng = np.random.default_rng(42)
    sig = sum(np.cos(m * Z * a + rng.uniform(0, 6)) / m for m in range(1, 6))
    sig += 0.3 * sum(np.cos(k * a + rng.uniform(0, 6)) for k in range(1, 6))
    return scale * (sig + 0.2 * rng.standard_normal(spr))


def test_noise_power_is_the_variance_of_the_average():
    rng = np.random.default_rng(0)
    noise = np.mean([tsa_noise_power(_result(np.zeros(SPR), rng))[1:-1].mean() for _ in range(50)])
    # each order of rfft(x)/n of white noise of variance σ² has E|X_k|² = σ²/n; the TSA has σ²/M
    assert noise == pytest.approx(SIGMA ** 2 / SPR / M, rel=0.05)


def test_healthy_unit_gives_standard_normal_z_whatever_its_own_signal():
    rng = np.random.default_rng(1)
    sig = _unit_signal()
    stats = []
    for _ in range(300):
        base = tsa_baseline([_result(sig, rng) for _ in range(3)])
        stats.append(baseline_statistics(_result(sig, rng), base, Z))
    for key in ("rel_z", "rel_mesh_z", "rel_nonmesh_z"):
        v = np.array([s[key] for s in stats])
        # the noise estimates have M-1 = 11 degrees of freedom: |D|²/N has mean (M-1)/(M-3) ~ 1.22
        # under H0 for a plug-in estimate; the z is centred within its spread
        assert abs(np.median(v)) < 0.25 and 0.8 < np.std(v) < 1.3, key
    sec = np.array([s["rel_sector_z_max"] for s in stats])
    assert np.percentile(sec, 95) < 5.0
    assert set(stats[0]) == set(BASELINE_KEYS)


def test_tooth_signal_lands_in_its_sector_with_its_energy():
    """A transient on tooth 7 of the recording only: its sector wins, and the all-order z
    rises by the closed-form SNR Σ|S_k|²/N_k / sqrt(K)."""
    rng = np.random.default_rng(2)
    sig = _unit_signal()
    sector = SPR * 2 // (2 * Z)                        # sector length on the n = 2k grid, in TSA samples
    bump = np.zeros(SPR)
    t0 = 7 * SPR // Z + 4
    bump[t0:t0 + 12] = 1.5 * np.hanning(12)
    S = tsa_spectrum(TSAResult(bump, None, 1, SPR, None, bump[None]))
    hits, rel = [], []
    for _ in range(60):
        base = tsa_baseline([_result(sig, rng) for _ in range(3)])
        r = _result(sig + bump, rng)
        st = baseline_statistics(r, base, Z)
        hits.append(st["rel_sector_argmax"] == 7)
        rel.append(st["rel_z"])
    k = SPR // 2
    noise = SIGMA ** 2 / SPR / M * (1 + 1 / 3)
    expected = np.sum(np.abs(S[1:k]) ** 2) / noise / math.sqrt(k - 1)
    assert np.mean(hits) > 0.9 and sector > 0
    assert np.mean(rel) == pytest.approx(expected, rel=0.25)


def test_mismatched_lengths_compare_on_common_orders():
    rng = np.random.default_rng(3)
    t = np.arange(SPR + 8)
    base = tsa_baseline([_result(np.cos(2 * np.pi * 19 * t / (SPR + 8)), rng) for _ in range(2)])
    st = baseline_statistics(_result(np.cos(2 * np.pi * 19 * np.arange(SPR) / SPR), rng), base, Z)
    assert abs(st["rel_z"]) < 6


def test_needs_two_revolutions():
    rng = np.random.default_rng(4)
    with pytest.raises(ValueError, match="at least 2 revolutions"):
        tsa_noise_power(_result(np.zeros(SPR), rng, m=1))


def test_recording_to_recording_variation_seen_in_the_baseline_is_not_a_fault():
    """Healthy recordings that differ by more than noise (a band of orders whose phase moves
    from run to run, as speed wobble moves the body-mode ringing): the baseline's own spread
    sets the null there, so healthy z stay small; a tooth transient still stands out."""
    rng = np.random.default_rng(6)
    sig = _unit_signal()
    a = 2 * np.pi * np.arange(SPR) / SPR

    def run(extra=0.0):
        wobble = sum(0.8 * np.cos(k * a + rng.uniform(0, 2 * np.pi)) for k in range(150, 200))
        return _result(sig + wobble + extra, rng)
    healthy = [baseline_statistics(run(), tsa_baseline([run() for _ in range(3)]), Z)["rel_z"] for _ in range(60)]
    assert np.median(healthy) < 2.0 and np.percentile(healthy, 95) < 6.0
    bump = np.zeros(SPR)
    bump[7 * SPR // Z + 4:7 * SPR // Z + 16] = 1.5 * np.hanning(12)
    faulty = [baseline_statistics(run(bump), tsa_baseline([run() for _ in range(3)]), Z) for _ in range(30)]
    assert np.median([f["rel_z"] for f in faulty]) > np.percentile(healthy, 95)
    assert np.mean([f["rel_sector_argmax"] == 7 for f in faulty]) > 0.8
