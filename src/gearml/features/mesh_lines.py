"""Does a recording show gear-mesh lines at a given shaft speed? (A plausibility check.)

A model trained on gear vibration reads the mesh harmonics (``k x teeth`` orders of the
pinion shaft) and what sits around them. A recording without those lines -- white noise, a
disconnected sensor with a live amplifier, another gear pair, a stated speed far from the
true one -- still gets a P(faulty) from any model, and that verdict means nothing.
:func:`mesh_line_contrast` measures how far the spectrum at the mesh harmonics stands above
the spectrum around them, in dB, so inference can warn when it does not.

The measure:

* the power spectral density in the *order* domain (Welch, Hann, 50 % overlap, segments of
  ``revs_per_segment`` shaft revolutions, or an eighth of a shorter recording): for a constant speed the time
  signal with a sampling rate expressed in samples per revolution; for a varying per-sample
  speed (a tach or speed channel) the signal first resampled to the shaft angle
  (:func:`gearml.features.spectral.angular_resample`), so a run-up does not smear the lines;
* the *floor* at every order: the running median of the PSD over ``teeth`` orders (one mesh
  spacing) -- the median, so the lines, shaft sidebands and a few other tones do not raise it;
* every mesh harmonic below 0.45 of the sampling rate, not the first few: an accelerometer
  on a housing sees the harmonics its resonances amplify (the simulator's 3.5 kHz housing
  mode puts the strongest lines of a 19-tooth pinion at 300 rpm near the 36th harmonic,
  50 dB over the floor, while the first five barely stand out);
* the *contrast* of a comb of harmonics ``k * teeth * s``: the summed line power (the
  largest bin within +-1 bin of each harmonic) over the summed floor there, in dB -- an
  energy ratio, so the strong harmonics decide and white noise, whose bins all scatter about
  the floor, stays within a few dB of 0;
* the largest contrast over speed factors ``s`` within ``1 +- search_rel`` (steps that move
  the highest harmonic by less than a bin): the stated speed may be off by the motor's slip
  (the SpectraQuest rig's input shaft slows by 0.5 % from 0 to 90 % load). The best ``s`` is
  returned: ``speed_factor`` times the stated speed is the speed the lines were found at.

White noise gives a few dB; the threshold inference uses, :data:`MESH_LINE_MIN_DB`, was
set from measured recordings (its comment says which).

What it does not tell: *which* gear pair or speed. A gear recording is rich in lines (mesh
harmonics, their sidebands at every shaft order, a housing resonance lifting dozens of
harmonics), so a comb at a wrong speed or tooth count still meets some of them: measured on
a simulated 19-tooth pinion at 300 rpm (2 s, 10 dB), combs at 0.5-6 times the speed gave
19-25 dB, as high as the right one (22 dB). It separates "a gear mesh is in this signal"
from "no gear signal" (noise, a dead or wrong channel); a speed outside the model's range
is caught by the range check of inference, not here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.fft as sfft
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal as _sig
from scipy.ndimage import median_filter

from gearml.common.checks import as_signal, positive_finite, positive_int
from gearml.features.spectral import angular_resample

__all__ = ["MESH_LINE_MIN_DB", "MeshLines", "mesh_line_contrast"]

#: Below this contrast (dB) a recording shows no mesh lines at the speed it was scored at.
#: Between what white noise and real gears give, measured by ``benchmarks/bench_predict.py
#: mesh-lines``: white noise (1,920 draws; 10-25.6 kHz, 60-3000 rpm, 19/32 teeth, 2.2-40
#: revolutions) at most 3.0 dB (99.9 % below 2.8); the 14 SpectraQuest rig files (channels
#: a1-a4, 32 teeth, 1800 rpm, the assumed 12.9 kHz) at least 6.6 dB (a1 at least 10.2);
#: simulated seed-pair recordings (healthy and 20 % pitted, 100-500 rpm, 2-8 s, 10-30 dB
#: SNR) at least 18.0 dB.
MESH_LINE_MIN_DB = 5.0


class MeshLines(NamedTuple):
    """Output of :func:`mesh_line_contrast`."""

    contrast_db: float          #: summed line power over summed floor, dB (NaN: cannot tell)
    speed_factor: float         #: the lines' speed / the stated (mean) speed
    orders: np.ndarray          #: (n,) the mesh orders checked at the stated speed, ``k * teeth``
    mesh_hz: float              #: the first mesh frequency at the mean speed, Hz
    order_resolution: float     #: Welch bin spacing, orders


def _welch(y: np.ndarray, nperseg: int) -> np.ndarray:
    """Welch's averaged periodogram (periodic Hann, 50 % overlap), unscaled -- only ratios
    of its bins are used. ``scipy.signal.welch`` computes the same shape 5x slower here
    (13 ms vs 2.3 ms for 80,000 samples), which mattered at a CNN's 100 recordings/s."""
    frames = sliding_window_view(y, nperseg)[:: nperseg - nperseg // 2]
    win = _sig.get_window("hann", nperseg)
    return np.mean(np.abs(sfft.rfft(frames * win, axis=1)) ** 2, axis=0)


def mesh_line_contrast(
    x,
    fs_hz: float,
    speed_rpm,
    teeth: int,
    *,
    search_rel: float = 0.03,
    revs_per_segment: float = 4.0,
    max_samples: int = 1 << 20,
) -> MeshLines:
    """How far the mesh harmonics stand above the neighbouring spectrum (dB).

    Args:
        x: the vibration channel (any unit: the result is a ratio).
        fs_hz: its sampling rate (Hz).
        speed_rpm: the speed of the shaft carrying the ``teeth``-tooth gear (rpm): a
            number (stated) or one value per sample (a tach or speed channel).
        teeth: teeth of the gear on that shaft (the mesh order).
        search_rel: the relative speed error searched (the comb is moved by up to this).
        revs_per_segment: the longest Welch segment in shaft revolutions (order
            resolution ``1 / revs_per_segment``); shorter recordings get segments of an
            eighth of their length, down to half a revolution.
        max_samples: at most this many samples from the start are used (bounded time
            and memory on long files; a mesh line is there in the first minutes or not).

    Returns:
        :class:`MeshLines`; ``contrast_db`` is NaN when the recording covers fewer than
        two shaft revolutions or no mesh harmonic lies below 0.45 ``fs_hz``.

    Raises:
        ValueError: a non-finite or non-positive rate, speed or tooth count, or a speed
            array of another length than ``x``.
    """
    fs = positive_finite("", "fs_hz", fs_hz)
    z = positive_int("", "teeth", teeth)
    if not (0 < search_rel < 0.5):
        raise ValueError(f"search_rel = {search_rel!r}: must be in (0, 0.5)")
    revs_seg = positive_finite("", "revs_per_segment", revs_per_segment)
    v = as_signal("", "x", x, min_len=4)
    rpm = np.asarray(speed_rpm, dtype=float)
    if rpm.ndim and rpm.shape != v.shape:
        raise ValueError(f"speed_rpm: one value per sample of x ({v.size}) or a number, got shape "
                         f"{rpm.shape}")
    v = v[: int(max_samples)]
    if rpm.ndim == 0:
        rpm_mean = positive_finite("", "speed_rpm", float(rpm))
        spr = fs * 60.0 / rpm_mean                  # samples per revolution, constant speed
        y = v
    else:
        rpm = rpm[: v.size]
        if not (np.all(np.isfinite(rpm)) and rpm.min() > 0):
            raise ValueError(f"speed_rpm: must be finite and > 0, got min {float(np.nanmin(rpm))!r}")
        rpm_mean = float(rpm.mean())
        if rpm.max() - rpm.min() <= 1e-3 * rpm_mean:   # steady: no resampling needed
            spr, y = fs * 60.0 / rpm_mean, v
        else:
            ang = angular_resample(v, fs, rpm=rpm)
            spr, y = float(ang.samples_per_rev), ang.signal
    mesh_hz = z * rpm_mean / 60.0
    n_revs = y.size / spr
    empty = np.empty(0)
    nyq_order = 0.45 * fs / (rpm_mean / 60.0)       # 0.45 fs, as an order of the mean speed
    k_max = int((nyq_order - z / 2) / (z * (1 + search_rel)))
    if n_revs < 2 or k_max < 1:
        return MeshLines(math.nan, math.nan, empty, mesh_hz, math.nan)
    # at least 8 segments where the recording allows: the floor and the lines are then
    # averages of >= 15 (50 % overlap) periodograms, and white noise stays near 0 dB
    nperseg = int(round(spr * float(np.clip(n_revs / 8, 0.5, revs_seg))))
    psd = _welch(y - y.mean(), nperseg)
    d_order = spr / nperseg                         # bin spacing, orders
    floor = median_filter(psd, size=max(3, int(round(z / d_order)) | 1), mode="nearest")
    orders = z * np.arange(1, k_max + 1, dtype=float)
    # speed factors: the highest harmonic moves by half a bin per step
    n_s = int(math.ceil(search_rel * orders[-1] / (0.5 * d_order)))
    factors = 1.0 + search_rel * np.linspace(-1.0, 1.0, 2 * n_s + 1)
    peak = psd.copy()                                # the largest bin within +-1 bin
    np.maximum(peak[1:], psd[:-1], out=peak[1:])
    np.maximum(peak[:-1], psd[1:], out=peak[:-1])
    centre = np.minimum(np.rint(np.outer(factors, orders) / d_order).astype(np.intp), psd.size - 1)
    line = peak[centre].sum(axis=1)                  # (n_s,): per speed factor
    below = floor[centre].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(below > 0, line / below, np.nan)
    if not np.isfinite(ratio).any():
        return MeshLines(math.nan, math.nan, orders, mesh_hz, d_order)
    best = int(np.nanargmax(ratio))
    return MeshLines(float(10 * np.log10(ratio[best])), float(factors[best]), orders, mesh_hz, d_order)
