r"""Baseline-relative statistics: a recording's TSA against its own gearbox's healthy baseline.

A monitored gearbox (a *unit*) is recorded healthy first. Everything that is the unit's own
and does not change over its life -- its manufacturing deviations, housing resonances,
sensor gain -- is in those baseline recordings as much as in every later one, so the
difference between a new recording's time-synchronous average (TSA) and the mean TSA of the
unit's baseline at the same operating point is, for a healthy unit, noise only; a growing pit
adds its own signature to it. This is the classical baseline comparison of condition
monitoring (the "NA4*" of Decker 2002, NASA/TM-2002-211492, normalises by the healthy run's
residual variance; here every TSA order is referenced to its own noise).

Conventions. Spectra are ``rfft(tsa) / samples_per_rev`` (independent of the TSA length), so
TSAs of slightly different lengths (speed fluctuation) compare order by order up to the lower
Nyquist order. The noise left in a TSA is measured from its own revolutions (the
revolution-to-revolution scatter divided by the number averaged, ``M``); the noise in the
difference ``D_k = Y_k - mean_b Y_{b,k}`` is ``N_k = N_{x,k} + Σ_b N_{b,k} / B²`` -- with a
single baseline recording. Healthy recordings of one unit differ by more than noise (the
speed wobble of each run and the dynamic response to it move the high orders; content
locked to the other shaft shows in the revolution scatter but repeats from run to run), so
with two or more baseline recordings the null is measured on the baseline itself:
``N_k = v_k (1 + 1/B)``, ``v_k`` the variance of the baseline spectra about their mean,
averaged over ±8 orders (:data:`SPREAD_HALF_WIDTH`; ``2 (B - 1) 17`` degrees of freedom). For a
healthy unit ``|D_k|² / N_k`` is then about exponentially distributed with mean 1 in every
order, at any speed, load or noise level, so the statistics below are z-scores (≈ N(0, 1)
healthy) that need no calibration per unit.

Statistics (:func:`baseline_statistics`, keys :data:`BASELINE_KEYS`):

* ``rel_z``: all orders 1 .. Nyquist, ``Σ_k (|D_k|²/N_k - 1) / sqrt(K)``;
* ``rel_mesh_z``: the same over the mesh orders m·Z and their first sidebands m·Z ± 1;
* ``rel_nonmesh_z``: the same over the other orders;
* ``rel_sector_z_max``: the whitened difference ``irfft(D / sqrt(N))`` split into Z equal
  angular sectors (one per tooth of the averaged shaft); the largest sector energy as a
  z-score against the whitened noise (mean ``n c(0)``, variance ``2 n Σ c(τ)²``, ``c`` its
  autocovariance) -- a pit on one tooth concentrates its difference in one sector;
* ``rel_sector_argmax``: the index of that sector (which tooth, for the tooth's angle in the
  TSA's reference);
* ``rel_band_sector_z_max``: the same with each order weighted by the unit's transfer shape
  (the baseline's mesh-harmonic power, smoothed over ±2 mesh harmonics): a pit's transient
  rings where the mesh excitation rings, so this weights orders as a matched filter would;
* ``rel_excess_db``: ``10 log10(Σ_k max(|D_k|² - N_k, 0) / Σ_k |Ȳ_{b,k}|²)``: the size of the
  change relative to the baseline's power (floored at -120 dB), a grading feature.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from gearml.common.checks import positive_int, require
from gearml.features.tsa import TSAResult, reference_marks, time_synchronous_average

__all__ = ["BASELINE_COLUMNS", "BASELINE_KEYS", "TSABaseline", "WhitenedDifference", "baseline_columns",
           "baseline_statistics", "recording_tsas", "tsa_baseline", "tsa_noise_power", "tsa_spectrum",
           "whitened_difference", "window_energy_z"]

#: keys of :func:`baseline_statistics`, in order
BASELINE_KEYS = ("rel_z", "rel_mesh_z", "rel_nonmesh_z", "rel_sector_z_max", "rel_sector_argmax",
                 "rel_band_sector_z_max", "rel_excess_db")
#: the columns of :func:`baseline_columns`: the pinion TSA's statistics, then the wheel's
BASELINE_COLUMNS = tuple(BASELINE_KEYS) + tuple("rel_wheel_" + k[len("rel_"):] for k in BASELINE_KEYS)
_FLOOR_DB = -120.0
#: orders each side over which the baseline's recording-to-recording spread is averaged
SPREAD_HALF_WIDTH = 8


class TSABaseline(NamedTuple):
    """The healthy baseline of a unit at one operating point (:func:`tsa_baseline`)."""

    spectrum: np.ndarray   #: (K,) mean of the baseline TSA spectra, orders 0 .. K-1
    noise: np.ndarray      #: (K,) noise power left in that mean, per order
    n_recordings: int      #: B, the baseline recordings averaged
    noise_dof: np.ndarray  #: (K,) degrees of freedom of the noise estimate (Satterthwaite)
    #: (K,) variance of one baseline recording's spectrum about the mean (smoothed over
    #: +-SPREAD_HALF_WIDTH orders): all that varies between healthy recordings of the unit
    #: (noise, speed wobble, their dynamic response); None for a single recording
    spread: np.ndarray | None = None


def tsa_spectrum(result: TSAResult) -> np.ndarray:
    """``rfft(tsa) / samples_per_rev``: order k of the averaged shaft in bin k."""
    return np.fft.rfft(result.tsa) / result.samples_per_rev


def tsa_noise_power(result: TSAResult) -> np.ndarray:
    """Noise power left in each order of :func:`tsa_spectrum`: the revolution-to-revolution
    scatter of that order divided by ``M`` (unbiased, ``M - 1`` degrees of freedom).

    Raises ValueError for fewer than 2 revolutions (no scatter to measure)."""
    M, spr = result.revolutions.shape
    require(M >= 2, "", "result.n_averages", M, "must be at least 2 revolutions to measure the noise")
    R = np.fft.rfft(result.revolutions - result.tsa, axis=1) / spr
    return np.sum(np.abs(R) ** 2, axis=0) / ((M - 1) * M)


def tsa_baseline(results: Sequence[TSAResult]) -> TSABaseline:
    """The mean spectrum of baseline TSAs and the noise left in it, on their common orders."""
    require(len(results) >= 1, "", "results", len(results), "must hold at least one baseline TSA")
    k = min(r.samples_per_rev // 2 + 1 for r in results)
    spectra = np.array([tsa_spectrum(r)[:k] for r in results])
    noise = np.array([tsa_noise_power(r)[:k] for r in results]) / len(results) ** 2
    dof = np.array([2.0 * (r.n_averages - 1) for r in results])[:, None]
    total = noise.sum(axis=0)
    mean = spectra.mean(axis=0)
    spread = None
    if len(results) >= 2:
        raw = np.sum(np.abs(spectra - mean) ** 2, axis=0) / (len(results) - 1)
        spread = _smooth(raw)
    return TSABaseline(mean, total, len(results), _satterthwaite(noise, dof), spread)


def _smooth(v: np.ndarray) -> np.ndarray:
    """Moving average over +-:data:`SPREAD_HALF_WIDTH` orders (edges repeated)."""
    w = SPREAD_HALF_WIDTH
    return np.convolve(np.pad(v, w, mode="edge"), np.ones(2 * w + 1) / (2 * w + 1), mode="valid")


def _satterthwaite(parts: np.ndarray, dof: np.ndarray) -> np.ndarray:
    """Degrees of freedom of a sum of independent scaled chi-square variance estimates
    (``parts``, rows with ``dof`` each): ``(Σ s)² / Σ (s² / ν)`` (Satterthwaite 1946)."""
    den = np.sum(parts ** 2 / dof, axis=0)
    return np.where(den > 0, np.sum(parts, axis=0) ** 2 / np.where(den > 0, den, 1.0), np.inf)


def _z(ratio: np.ndarray) -> float:
    return float(np.sum(ratio - 1.0) / math.sqrt(ratio.size)) if ratio.size else float("nan")


def window_energy_z(white, noise_power, gain, windows, n_windows: int) -> tuple[np.ndarray, np.ndarray]:
    """``(z, energy)``: the energy z-score of each of ``n_windows`` angle windows of
    ``irfft(gain * white)``, and that weighted signal's energy at each angle.

    ``white``, ``noise_power``, ``gain``: rfft-layout arrays of one length (``n // 2 + 1``
    for a grid of ``n`` angles a revolution): the whitened spectrum, the noise power each bin
    carries in it (1 where a whitened order is kept, 0 where it is left out) and the weight
    of each bin; ``windows``: (n,) window index of each angle (-1: in none). Under the noise
    alone a window's energy has mean ``m c(0)`` and variance ``2 m Σ c(τ)²`` (``m`` its
    samples, ``c`` the autocovariance of the weighted noise; Gaussian, ``m`` well above its
    correlation length). All NaN where the weighted noise has no power. The one energy
    detector of the sector statistics here and of
    :func:`gearml.features.localization.tooth_energy_z`."""
    white, noise_power, gain = (np.asarray(a) for a in (white, noise_power, gain))
    windows = np.asarray(windows, int)
    n = windows.size
    w = np.fft.irfft(gain * white, n=n)
    # E[w_t w_t+tau] = (2/n²) Σ_j g_j² P_j cos(2π j tau / n) = irfft(g² P) / n
    c = np.fft.irfft(gain ** 2 * noise_power, n=n) / n
    energy = w ** 2
    inside = windows >= 0
    e = np.bincount(windows[inside], weights=energy[inside], minlength=n_windows)
    count = np.bincount(windows[inside], minlength=n_windows).astype(float)
    if c[0] <= 0:
        return np.full(n_windows, np.nan), energy
    return (e - count * c[0]) / np.sqrt(2.0 * count * np.sum(c ** 2)), energy


def _sector_z(white: np.ndarray, gain: np.ndarray, z: int) -> tuple[float, int]:
    """Largest of the Z equal angular sectors' energy z-scores (:func:`window_energy_z`) of
    ``irfft(gain * white)`` (orders 1 .. k-1 of unit noise power, on a grid of ``n = 2k``
    angles: none of them the grid's Nyquist order) and its sector; the last ``n mod Z``
    angles are in no sector."""
    k = white.size + 1
    n = 2 * k
    n_sec = n // z
    if n_sec < 1:
        return float("nan"), -1
    full, g, p = np.zeros(k + 1, complex), np.zeros(k + 1), np.zeros(k + 1)
    full[1:k], g[1:k], p[1:k] = white, gain, 1.0
    windows = np.full(n, -1)
    windows[: n_sec * z] = np.repeat(np.arange(z), n_sec)
    sz, _ = window_energy_z(full, p, g, windows, z)
    if not np.all(np.isfinite(sz)):
        return float("nan"), -1
    best = int(np.argmax(sz))
    return float(sz[best]), best


def _null(result: TSAResult, baseline: TSABaseline, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(N, ν)``: the expected |D|² of a healthy recording in orders 1 .. k-1 and the degrees
    of freedom of that estimate."""
    if baseline.spread is not None:
        # the null is what healthy recordings of this unit vary by, measured on the baseline
        # itself: E|Y - mean|² = v (1 + 1/B) for a recording varying like one baseline
        # recording (noise, and whatever else moves from run to run: speed wobble and its
        # dynamic response, content not locked to this shaft). The revolution scatter
        # would count wheel-locked content that repeats between runs as noise.
        b = baseline.n_recordings
        noise = np.maximum(baseline.spread[1:k], np.finfo(float).tiny) * (1.0 + 1.0 / b)
        return noise, np.full(k - 1, 2.0 * (b - 1) * (2 * SPREAD_HALF_WIDTH + 1))
    # one baseline recording: the noise both TSAs show revolution to revolution, 2(M-1)
    # degrees of freedom per TSA for a complex order
    N = tsa_noise_power(result)[1:k]
    noise = N + baseline.noise[1:k]
    noise = np.where(noise > 0, noise, np.min(noise[noise > 0]) if np.any(noise > 0) else 1.0)
    nu = _satterthwaite(np.array([N, baseline.noise[1:k]]),
                        np.array([np.full(k - 1, 2.0 * (result.n_averages - 1)), baseline.noise_dof[1:k]]))
    return noise, nu


class WhitenedDifference(NamedTuple):
    """A recording's TSA minus its baseline, order by order, in units of its healthy spread
    (:func:`whitened_difference`)."""

    white: np.ndarray       #: (k-1,) complex ``D_k / sqrt(N_k)``, orders 1 .. k-1
    ratio: np.ndarray       #: (k-1,) ``|D_k|² / N_k`` scaled for the estimated null (mean 1 healthy)
    transfer_gain: np.ndarray  #: (k-1,) sqrt of the unit's smoothed mesh-harmonic power, max 1
    difference_power: np.ndarray  #: (k-1,) ``|D_k|²``
    noise: np.ndarray       #: (k-1,) ``N_k``


def whitened_difference(result: TSAResult, baseline: TSABaseline, teeth: int) -> WhitenedDifference:
    """``result``'s TSA spectrum minus the ``baseline``'s, each order divided by the noise
    a healthy recording of the unit shows in it (see the module docstring), on orders
    1 .. k-1 (k: the lower of the two Nyquist orders; the Nyquist order has no phase).

    ``irfft`` of ``white`` on a grid of ``n = 2k`` angles (padded with zeros at orders 0
    and k) is the difference in the angle domain with unit noise power per order: the
    input of the tooth-sector statistics here and of :mod:`gearml.features.localization`.
    ``transfer_gain``: the unit's transfer shape (the baseline's mesh-harmonic power,
    smoothed over +-2 mesh harmonics, square-rooted): a pit's transient rings where the
    mesh excitation rings, so weighting ``white`` by it is a matched filter's weighting in
    frequency.
    """
    z = positive_int("", "teeth", teeth, 1)
    require(result.n_averages >= 2, "", "result.n_averages", result.n_averages,
            "must be at least 2 revolutions to measure the noise")
    Y = tsa_spectrum(result)
    k = min(Y.size, baseline.spectrum.size) - 1
    D = Y[1:k] - baseline.spectrum[1:k]
    noise, nu = _null(result, baseline, k)
    # |D|²/N̂ with an estimated N̂ has mean ν/(ν-2), not 1 (ν: the estimate's degrees of
    # freedom): scale it back so healthy z stay centred
    ratio = np.abs(D) ** 2 / noise * np.where(nu > 2, (nu - 2) / nu, 1.0)
    orders = np.arange(1, k)
    mesh = orders[orders % z == 0]
    shape = np.interp(orders, mesh, np.abs(baseline.spectrum[mesh]) ** 2)
    shape = np.convolve(shape, np.ones(4 * z) / (4 * z), mode="same")
    shape = shape / shape.max() if shape.max() > 0 else np.ones_like(shape)
    return WhitenedDifference(D / np.sqrt(noise), ratio, np.sqrt(shape), np.abs(D) ** 2, noise)


def baseline_statistics(result: TSAResult, baseline: TSABaseline, teeth: int) -> dict[str, float]:
    """Statistics of ``result``'s TSA minus the ``baseline`` (see the module docstring).

    ``teeth``: teeth of the gear on the averaged shaft (sets the mesh orders and the sectors).
    Orders above the lower of the two Nyquist orders are left out; the Nyquist order itself
    is too (it has no phase).
    """
    z = positive_int("", "teeth", teeth, 1)
    wd = whitened_difference(result, baseline, z)
    ratio = wd.ratio
    k = ratio.size + 1
    orders = np.arange(1, k)
    near_mesh = np.isin(orders % z, (0, 1, z - 1))
    # whitened difference, back in the angle domain: unit noise power in orders 1 .. k-1,
    # on a grid of n = 2k angles (so none of them is the grid's Nyquist order)
    sector_max, best = _sector_z(wd.white, np.ones(k - 1), z)
    band_max, _ = _sector_z(wd.white, wd.transfer_gain, z)
    excess = float(np.sum(np.maximum(wd.difference_power - wd.noise, 0.0)))
    base_power = float(np.sum(np.abs(baseline.spectrum[1:k]) ** 2))
    excess_db = 10.0 * math.log10(excess / base_power) if excess > 0 and base_power > 0 else _FLOOR_DB
    return {"rel_z": _z(ratio), "rel_mesh_z": _z(ratio[near_mesh]), "rel_nonmesh_z": _z(ratio[~near_mesh]),
            "rel_sector_z_max": sector_max, "rel_sector_argmax": float(best), "rel_band_sector_z_max": band_max,
            "rel_excess_db": max(excess_db, _FLOOR_DB)}


def recording_tsas(acc, fs_hz: float, teeth: tuple[int, int], *, tach_v=None, rpm=None,
                   tsa_angle: str = "speed") -> tuple[TSAResult | None, TSAResult | None]:
    """Pinion and wheel TSAs of one recording (``teeth`` = (Z_pinion, Z_wheel), the tach or
    speed channel on the pinion shaft; :func:`gearml.features.tsa.reference_marks` for
    ``tsa_angle``); None for a shaft with fewer than 2 whole revolutions."""
    acc = np.asarray(acc, float)
    marks, ppr = reference_marks(fs_hz, tach_v=tach_v, rpm=rpm, tsa_angle=tsa_angle, n=acc.size)
    out = []
    for ratio in (1.0, teeth[0] / teeth[1]):
        try:
            res = time_synchronous_average(acc, fs_hz, rev_times_s=marks, shaft_ratio=ratio, pulses_per_rev=ppr)
        except ValueError:                 # shorter than one revolution of this shaft
            res = None
        out.append(res if res is not None and res.n_averages >= 2 else None)
    return tuple(out)


def baseline_columns(tsas, baselines, teeth: tuple[int, int]) -> dict[str, float]:
    """:data:`BASELINE_COLUMNS` of one recording: its pinion and wheel TSAs (``tsas``, from
    :func:`recording_tsas`) against the baseline of each shaft (``baselines``: two
    :class:`TSABaseline` or None); NaN for a shaft without either."""
    values = {k: float("nan") for k in BASELINE_COLUMNS}
    for mine, base, prefix, z in zip(tsas, baselines, ("rel_", "rel_wheel_"), teeth):
        if mine is not None and base is not None:
            st = baseline_statistics(mine, base, z)
            values.update({prefix + k[len("rel_"):]: v for k, v in st.items()})
    return values
