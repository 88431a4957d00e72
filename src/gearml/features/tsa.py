r"""Time-synchronous averaging and gear condition metrics.

Definitions
-----------
The time-synchronous average (TSA) of a shaft is the vibration resampled to
``samples_per_rev`` equally spaced shaft angles per revolution and averaged over ``M`` whole
revolutions (McFadden 1987; MATLAB ``tsa``). Components locked to that shaft (its orders, in
particular the mesh orders ``m·Z`` of a gear with Z teeth on it) are kept; everything else,
including white noise, falls by a factor ``M`` in power.

On a TSA of N samples, DFT bin k is shaft order k. With ``Z = teeth`` and, following the
standard definitions (Stewart 1977; Zakrajsek, Townsend & Decker 1993, NASA TM-105950;
Lebold et al. 2000; MATLAB ``tsaregular``/``tsaresidual``/``tsadifference``):

* **regular** ``g`` -- the shaft orders ``1 .. n_shaft_harmonics`` and the mesh harmonics
  ``m·Z`` (``m = 1 ..``, up to ``n_mesh_harmonics`` or the Nyquist order N/2);
* **residual** ``r = TSA - mean - g`` (TSA without shaft orders and mesh harmonics);
* **difference** ``d = r - (first-order sidebands)``: the residual with the sidebands
  ``m·Z ± s`` for ``s = 1 .. n_sidebands`` (default 1) also removed.

The mean (order 0) is removed from all three. The components are removed exactly by zeroing
their DFT bins (they are integer orders of the TSA).

Metrics (:func:`gear_condition_metrics`; MATLAB ``gearConditionMetrics``); ``x̄`` is the mean,
sums run over the N samples of one TSA:

* FM0 = PP(TSA) / Σ_m P_m -- peak-to-peak of the TSA over the sum of the mesh-harmonic
  amplitudes (Stewart 1977). A pure mesh tone gives 2.
* FM4 = N Σ (d - d̄)⁴ / [Σ (d - d̄)²]² -- normalised kurtosis of the difference signal
  (Stewart 1977); 3 for Gaussian d, larger for a localised fault on one or two teeth.
* M6A = N² Σ (d - d̄)⁶ / [Σ (d - d̄)²]³, M8A = N³ Σ (d - d̄)⁸ / [Σ (d - d̄)²]⁴ -- sixth and
  eighth normalised moments of d (Martin 1989); 15 and 105 for Gaussian d.
* NA4 = N Σ_i (r_i - r̄)⁴ / [ (1/M_run) Σ_{j=1}^{M_run} Σ_i (r_ij - r̄_j)² ]² -- the fourth
  moment of the current residual over the squared *run-ensemble mean* variance of the residuals
  recorded so far in the run, j = 1..M_run (Zakrajsek et al. 1993); equivalently
  ``mean((r - r̄)⁴) / v̄²`` with v̄ the mean of the per-recording variances. The ensemble
  variance grows as damage grows, so NA4 keeps
  rising with the damage instead of dropping back to 3. **Single-recording case**: without a
  reference the run consists of this recording alone (M_run = 1) and NA4 equals the kurtosis of
  the residual (3 for Gaussian). Pass ``reference_residual_variance`` (e.g. the mean residual
  variance of the healthy recordings of a run, or of all earlier recordings: Decker 2002,
  NASA/TM-2002-211492, "NA4*" uses the healthy baseline) to get the run-normalised value.
* NB4 -- as NA4 but on the envelope ``E = |analytic(b)|`` of the TSA band-passed around the
  first mesh harmonic (orders ``Z ± nb4_half_band`` , default ± Z/2, mesh order included):
  ``NB4 = m4(E) / (mean run variance of E)²`` (Zakrajsek et al. 1993). Same single-recording rule.
* ER = RMS(d) / RMS(g) -- energy ratio (Swansson 1980): difference energy over regular energy.
* SER = Σ_{s=1}^{n_ser} (A_{Z-s} + A_{Z+s}) / A_Z -- sideband energy ratio of the first mesh
  harmonic (Hanna et al. 2011), amplitudes from the TSA spectrum, default 6 sidebands a side.
* Mesh-harmonic amplitudes ``A_{mZ}``, sideband amplitudes ``A_{mZ±s}`` and the sideband level
  ``20 log10(Σ_s (A_{mZ-s} + A_{mZ+s}) / A_{mZ})`` dB for ``s = 1 .. n_sidebands``.
* Basic statistics of the TSA (mean removed): RMS, peak-to-peak, crest factor (max |x| / RMS),
  kurtosis (Pearson, 3 for Gaussian), skewness.

Amplitudes are peak amplitudes in the signal's units: ``A_k = 2 |X_k| / N`` (a sine of
amplitude A at order k reads A).
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from scipy import signal as _sig
from scipy.interpolate import CubicSpline

from gearml.common.checks import as_signal, choice, positive_finite, positive_int
from gearml.features.spectral import interp_at, lowpass, shaft_angle_from_rpm, spectrogram_image
from gearml.features.tach import tach_edge_times

__all__ = [
    "TOOTH_SECTOR_KEYS",
    "TSAResult",
    "angle_marks_from_rpm",
    "band_envelope",
    "band_envelope_hz",
    "reference_marks",
    "tooth_sector_statistics",
    "tsa_residual_image",
    "TSASignals",
    "ResidualSpectrum",
    "WhitenedResidual",
    "residual_spectrum",
    "white_orders",
    "whitened_residual",
    "envelope_spectrum",
    "fm4",
    "gear_condition_metrics",
    "m6a",
    "m8a",
    "na4",
    "rev_times_from_rpm",
    "time_synchronous_average",
    "tsa_signals",
]


# --------------------------------------------------------------------------------------------
# TSA
# --------------------------------------------------------------------------------------------
class TSAResult(NamedTuple):
    """Output of :func:`time_synchronous_average`."""

    tsa: np.ndarray  #: (samples_per_rev,) the average over n_averages revolutions
    angle_rad: np.ndarray  #: (samples_per_rev,) shaft angle of each TSA sample, from 0
    n_averages: int  #: number of whole revolutions averaged (M)
    samples_per_rev: int
    rev_start_times_s: np.ndarray  #: (M + 1,) time at which each averaged revolution starts/ends
    revolutions: np.ndarray  #: (M, samples_per_rev) the resampled revolutions themselves


def rev_times_from_rpm(rpm, fs_hz: float, n: int | None = None, *, phase_rad: float = 0.0) -> np.ndarray:
    """Times (s) at which the shaft angle ∫ rpm dt reaches ``phase_rad + 2πk`` (k = 0, 1, ...).

    For a nominal speed channel without a tach. The angle is :func:`shaft_angle_from_rpm`
    (θ = 0 at t = 0), crossing times are linearly interpolated between samples.
    """
    fs = positive_finite("", "fs_hz", fs_hz)
    theta = shaft_angle_from_rpm(rpm, fs, n)
    ph = float(phase_rad) % (2 * math.pi)
    k = np.arange(math.ceil((theta[0] - ph) / (2 * math.pi)), math.floor((theta[-1] - ph) / (2 * math.pi)) + 1)
    marks = ph + 2 * math.pi * k
    return np.interp(marks, theta, np.arange(theta.size) / fs)


def angle_marks_from_rpm(rpm, fs_hz: float, marks_per_rev: int = 64, n: int | None = None, *,
                         start_time_s: float = 0.0) -> np.ndarray:
    """Times (s) at which the integrated shaft angle passes ``2πk / marks_per_rev``, counted
    from the angle at ``start_time_s`` (e.g. a tach edge, so revolutions start at the tach
    angle as with tach marks).

    For an encoder-grade speed channel (one value per sample): ``marks_per_rev`` marks a
    revolution let :func:`time_synchronous_average` (``rev_times_s=..., pulses_per_rev=``)
    follow speed changes *within* a revolution, which a once-per-revolution tach cannot --
    a 0.5 % speed wobble between tach pulses shifts the 36th mesh harmonic of a 19-tooth
    pinion by a large fraction of a cycle and smears it over the TSA.
    """
    p = positive_int("", "marks_per_rev", marks_per_rev)
    fs = positive_finite("", "fs_hz", fs_hz)
    r = np.asarray(rpm, float) * p
    theta0 = float(np.interp(start_time_s * fs, np.arange(np.size(r) if n is None else n),
                             shaft_angle_from_rpm(r, fs, n)))
    marks = rev_times_from_rpm(r, fs, n, phase_rad=theta0)
    return marks[marks >= start_time_s - 1e-12]


ENCODER_MARKS_PER_REV = 64   # tsa_angle="speed": angle marks a revolution from the speed channel


def reference_marks(fs_hz: float, *, tach_v=None, rpm=None, tsa_angle: str = "tach",
                    pulses_per_rev: int = 1, n: int | None = None) -> tuple[np.ndarray, int]:
    """``(marks_s, marks_per_rev)`` for :func:`time_synchronous_average` (``rev_times_s``,
    ``pulses_per_rev``) from the available speed reference.

    ``tsa_angle="tach"``: once-per-revolution marks from the rising edges of ``tach_v``
    (``pulses_per_rev`` pulses a revolution), else from the integrated ``rpm``.
    ``"speed"``: :data:`ENCODER_MARKS_PER_REV` marks a revolution from ``rpm`` (one value per
    sample, an encoder-grade speed channel), starting at the first tach edge if there is one
    so revolutions have the tach's angle origin.
    """
    if tsa_angle == "speed":
        if np.ndim(rpm) != 1:
            raise ValueError("tsa_angle = 'speed' needs rpm with one value per sample (a speed channel)")
        edges = tach_edge_times(tach_v, fs_hz) if tach_v is not None else np.empty(0)
        t0 = float(edges[0]) if edges.size else 0.0
        return angle_marks_from_rpm(rpm, fs_hz, ENCODER_MARKS_PER_REV, start_time_s=t0), ENCODER_MARKS_PER_REV
    if tsa_angle != "tach":
        raise ValueError(f"tsa_angle = {tsa_angle!r}: must be 'tach' or 'speed'")
    if tach_v is not None:
        return tach_edge_times(tach_v, fs_hz)[::pulses_per_rev], 1
    if rpm is None:
        raise ValueError("give rpm or tach_v: the shaft speed is needed")
    return rev_times_from_rpm(rpm, fs_hz, n), 1   # a scalar rpm needs n samples


def time_synchronous_average(
    x,
    fs_hz: float,
    *,
    rev_times_s=None,
    tach_v=None,
    pulses_per_rev: int = 1,
    samples_per_rev: int | None = None,
    shaft_ratio: float = 1.0,
    n_revs: int | None = None,
    angle_interp: Literal["spline", "linear"] = "spline",
    threshold_v: float | None = None,
    antialias: bool = True,
    oversample: int = 4,
) -> TSAResult:
    """Time-synchronous average of ``x`` over whole revolutions of a chosen shaft.

    The reference shaft is the one carrying the tach: give either ``rev_times_s`` (times of
    successive marks, ``pulses_per_rev`` per revolution -- once per revolution by default, or
    many from an encoder, see :func:`angle_marks_from_rpm` -- >= 2, increasing) or ``tach_v``
    (a pulse channel sampled with ``x``; rising edges found by
    :func:`gearml.features.tach.tach_edge_times`, ``pulses_per_rev`` per revolution). The reference angle between marks is interpolated
    (``angle_interp="spline"``: a cubic spline of mark time against mark angle, exact at the
    marks and smooth across them, so a speed ramp needs no per-revolution constant-speed
    assumption; ``"linear"``: constant speed within each mark interval, as MATLAB ``tsa``).

    The averaged shaft turns at ``shaft_ratio`` times the reference speed (1: the tach shaft;
    e.g. ``Z_pinion / Z_wheel`` for the wheel when the tach is on the pinion). Its revolutions
    start at the first mark (angle 0 there); ``M = floor(shaft_ratio · revolutions spanned by
    the marks)`` whole revolutions are used (``n_revs`` caps M). Each is resampled to
    ``samples_per_rev`` points (default: the smallest even number with no loss of sample rate
    at the slowest revolution) by a cubic interpolating spline of ``x``, and the M revolutions
    are averaged. If the angular sample rate falls below ``fs_hz``, ``x`` is first low-pass
    filtered at 0.45 of the lowest angular rate (``antialias=True``). Before interpolation
    ``x`` is oversampled ``oversample`` times with a band-limited polyphase filter, so the
    spline's error near the Nyquist frequency does not leak into the residual signal.
    """
    fs = positive_finite("", "fs_hz", fs_hz)
    xx = as_signal("", "x", x, min_len=4)
    ratio = positive_finite("", "shaft_ratio", shaft_ratio)
    choice("", "angle_interp", angle_interp, ("spline", "linear"))
    ppr = positive_int("", "pulses_per_rev", pulses_per_rev)
    if (rev_times_s is None) == (tach_v is None):
        raise ValueError("give exactly one of rev_times_s or tach_v")
    if tach_v is not None:
        tv = as_signal("", "tach_v", tach_v)
        if tv.size != xx.size:
            raise ValueError(f"tach_v must have one sample per sample of x ({xx.size}), got {tv.size}")
        marks = tach_edge_times(tv, fs, threshold_v=threshold_v)
        mark_angle = 2 * math.pi * np.arange(marks.size) / ppr
        what = "tach_v rising edges"
    else:
        marks = np.asarray(rev_times_s, dtype=float)
        if marks.ndim != 1:
            raise ValueError(f"rev_times_s must be 1-D, got shape {marks.shape}")
        mark_angle = 2 * math.pi * np.arange(marks.size, dtype=float) / ppr
        what = "rev_times_s entries"
    if marks.size < 2:
        raise ValueError(f"need at least 2 {what} to define a revolution, got {marks.size}")
    if not np.all(np.isfinite(marks)) or np.any(np.diff(marks) <= 0):
        raise ValueError(f"{what} must be finite and strictly increasing")
    t_end = (xx.size - 1) / fs
    if marks[0] < 0 or marks[-1] > t_end:
        raise ValueError(
            f"{what} must lie within the recording [0, {t_end:g}] s, got [{marks[0]:g}, {marks[-1]:g}] s"
        )
    ref_revs = mark_angle[-1] / (2 * math.pi)
    M = int(math.floor(ratio * ref_revs * (1 + 1e-12)))
    if n_revs is not None:
        M = min(M, positive_int("", "n_revs", n_revs))
    if M < 1:
        raise ValueError(
            f"the marks span {ref_revs:.3g} reference revolutions = {ratio * ref_revs:.3g} revolutions "
            f"of the averaged shaft (shaft_ratio={shaft_ratio!r}); at least 1 whole revolution is needed"
        )
    # time as a function of reference angle
    if angle_interp == "spline" and marks.size >= 3:
        t_of = CubicSpline(mark_angle, marks, bc_type="not-a-knot", extrapolate=False)
    else:
        t_of = lambda a: np.interp(a, mark_angle, marks)  # noqa: E731
    a_max = mark_angle[-1]
    rev_edges_t = np.asarray(t_of(np.minimum(2 * math.pi * np.arange(M + 1) / ratio, a_max)), dtype=float)
    if np.any(np.diff(rev_edges_t) <= 0):
        raise ValueError("the interpolated shaft angle is not monotonic; use angle_interp='linear'")
    t_rev_max = float(np.max(np.diff(rev_edges_t)))
    spr = 2 * math.ceil(fs * t_rev_max / 2.0 - 1e-6) if samples_per_rev is None else positive_int("", "samples_per_rev", samples_per_rev, 4)
    phi = 2 * math.pi * np.arange(M * spr) / spr  # averaged-shaft angle
    t_s = np.asarray(t_of(np.minimum(phi / ratio, a_max)), dtype=float)
    ang_rate_min = spr / t_rev_max
    if antialias and ang_rate_min < fs * (1 - 1e-9):
        xx = lowpass(xx, fs, 0.45 * ang_rate_min)
    # Band-limited oversampling before the spline: a cubic spline through the raw samples
    # loses ~20 % of a 4 kHz component at fs = 10 kHz and leaves that error in the residual
    # (measured on simulated gear signals: residual/regular 0.09 -> 0.001 with x4).
    up = int(oversample)
    if up > 1:
        # long Kaiser interpolator, passband to 0.95 of the original Nyquist
        taps = _sig.firwin(64 * up + 1, 0.95 / up, window=("kaiser", 8.6))
        xx = _sig.resample_poly(xx, up, 1, window=taps)
    revs = interp_at(xx, t_s * fs * up).reshape(M, spr)
    angle = 2 * math.pi * np.arange(spr) / spr
    return TSAResult(revs.mean(axis=0), angle, M, spr, rev_edges_t, revs)


# --------------------------------------------------------------------------------------------
# regular / residual / difference
# --------------------------------------------------------------------------------------------
class TSASignals(NamedTuple):
    """Output of :func:`tsa_signals` (all mean-free, same length as the TSA)."""

    regular: np.ndarray
    residual: np.ndarray
    difference: np.ndarray
    sidebands: np.ndarray  #: the removed first-order sidebands (residual - difference)


def _orders(n, teeth, n_shaft_harmonics, n_mesh_harmonics, n_sidebands):
    nyq = n // 2
    shaft = set(range(1, min(n_shaft_harmonics, nyq) + 1))
    m_max = nyq // teeth if n_mesh_harmonics is None else min(n_mesh_harmonics, nyq // teeth)
    mesh = {m * teeth for m in range(1, m_max + 1)}
    side = set()
    for c in mesh:
        for s in range(1, n_sidebands + 1):
            for o in (c - s, c + s):
                if 0 < o <= nyq:
                    side.add(o)
    side -= shaft | mesh
    return sorted(shaft), sorted(mesh), sorted(side)


def _check_tsa(tsa, teeth):
    y = as_signal("", "tsa", tsa, min_len=8)
    z = positive_int("", "teeth", teeth, 1)
    if 2 * z > y.size:
        raise ValueError(
            f"teeth={teeth!r}: the mesh order exceeds the Nyquist order {y.size // 2} of a {y.size}-sample TSA"
        )
    return y, z


def _band(X, orders, n):
    Y = np.zeros_like(X)
    if orders:
        o = np.asarray(orders)
        Y[o] = X[o]
    return np.fft.irfft(Y, n)


def tsa_signals(
    tsa,
    teeth: int,
    *,
    n_shaft_harmonics: int = 3,
    n_mesh_harmonics: int | None = None,
    n_sidebands: int = 1,
) -> TSASignals:
    """Regular, residual and difference signals of a TSA (see the module docstring).

    ``teeth`` is the number of teeth Z of the gear on the averaged shaft (mesh order Z).
    Shaft orders ``1..n_shaft_harmonics`` (default 3) and mesh orders ``m·Z`` (all below the
    Nyquist order, or the first ``n_mesh_harmonics``) form the regular signal; sidebands
    ``m·Z ± 1..n_sidebands`` are removed in addition for the difference signal.
    """
    y, z = _check_tsa(tsa, teeth)
    nsh = positive_int("", "n_shaft_harmonics", n_shaft_harmonics, 0)
    nmh = None if n_mesh_harmonics is None else positive_int("", "n_mesh_harmonics", n_mesh_harmonics)
    nsb = positive_int("", "n_sidebands", n_sidebands, 0)
    n = y.size
    X = np.fft.rfft(y - y.mean())
    shaft, mesh, side = _orders(n, z, nsh, nmh, nsb)
    regular = _band(X, shaft + mesh, n)
    sidebands = _band(X, side, n)
    residual = (y - y.mean()) - regular
    return TSASignals(regular, residual, residual - sidebands, sidebands)


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def _central_moment(x, p):
    d = x - x.mean()
    return float(np.mean(d**p))


def _norm_moment(x, p, name):
    x = as_signal("", name, x, min_len=2)
    m2 = _central_moment(x, 2)
    if m2 <= 0:
        return float("nan")
    return _central_moment(x, p) / m2 ** (p / 2)


def fm4(difference) -> float:
    """FM4 = N Σ(d - d̄)⁴ / [Σ(d - d̄)²]² of the difference signal (Stewart 1977); 3 for Gaussian."""
    return _norm_moment(difference, 4, "difference")


def m6a(difference) -> float:
    """M6A = N² Σ(d - d̄)⁶ / [Σ(d - d̄)²]³ (Martin 1989); 15 for Gaussian."""
    return _norm_moment(difference, 6, "difference")


def m8a(difference) -> float:
    """M8A = N³ Σ(d - d̄)⁸ / [Σ(d - d̄)²]⁴ (Martin 1989); 105 for Gaussian."""
    return _norm_moment(difference, 8, "difference")


def na4(residual, reference_variance: float | None = None) -> float:
    """NA4 = m4(r) / σ̄²_run², with ``m4 = mean((r - r̄)⁴)`` (Zakrajsek et al. 1993).

    ``reference_variance`` is the run-ensemble mean variance of the residual,
    ``(1/M) Σ_j mean((r_j - r̄_j)²)`` over the recordings of the run so far (or a healthy
    baseline, Decker 2002's NA4*). None: single recording, the run is this residual alone and
    NA4 is its kurtosis. Also used for NB4 with the envelope in place of the residual.
    """
    r = as_signal("", "residual", residual, min_len=2)
    var = _central_moment(r, 2) if reference_variance is None else positive_finite("", "reference_variance", reference_variance)
    if var <= 0:
        return float("nan")
    return _central_moment(r, 4) / var**2


def _amp(X, n, k):
    a = 2.0 * np.abs(X[k]) / n
    if k == 0 or (n % 2 == 0 and k == n // 2):
        a /= 2.0
    return float(a)


def band_envelope(X, n, lo, hi):
    """Envelope of a band: |analytic signal| of the rfft bins ``lo..hi`` of a real
    ``n``-sample signal whose rfft is ``X`` (bins clipped to ``1..(n - 1) // 2``)."""
    A = np.zeros(n, dtype=complex)
    ks = np.arange(max(lo, 1), min(hi, (n - 1) // 2) + 1)
    A[ks] = 2.0 * X[ks]
    return np.abs(np.fft.ifft(A))


def _stats(x, prefix=""):
    d = x - x.mean()
    rms = float(np.sqrt(np.mean(d**2)))
    m2 = float(np.mean(d**2))
    out = {
        f"{prefix}rms": rms,
        f"{prefix}peak_to_peak": float(d.max() - d.min()),
        f"{prefix}crest_factor": float(np.max(np.abs(d)) / rms) if rms > 0 else float("nan"),
        f"{prefix}kurtosis": float(np.mean(d**4) / m2**2) if m2 > 0 else float("nan"),
        f"{prefix}skewness": float(np.mean(d**3) / m2**1.5) if m2 > 0 else float("nan"),
    }
    return out


def gear_condition_metrics(
    tsa,
    teeth: int,
    *,
    n_shaft_harmonics: int = 3,
    n_mesh_harmonics: int | None = None,
    n_sidebands: int = 1,
    n_ser_sidebands: int = 6,
    nb4_half_band: int | None = None,
    n_report_harmonics: int = 3,
    reference_residual_variance: float | None = None,
    reference_envelope_variance: float | None = None,
) -> dict[str, float]:
    """Gear condition metrics of one TSA (cf. MATLAB ``gearConditionMetrics``), as a flat dict.

    See the module docstring for every definition and reference. Keys:
    ``fm0, fm4, m6a, m8a, na4, nb4, energy_ratio, ser``; ``rms, peak_to_peak, crest_factor,
    kurtosis, skewness`` (of the TSA); ``residual_rms, difference_rms, regular_rms,
    residual_variance, envelope_variance`` (to build run references for NA4/NB4); and for
    ``m = 1 .. n_report_harmonics`` (mesh harmonics below Nyquist; NaN beyond):
    ``mesh{m}_amplitude``, ``mesh{m}_sb_minus{s}``, ``mesh{m}_sb_plus{s}`` (s = 1..n_sidebands)
    and ``mesh{m}_sideband_level_db``.

    ``teeth``: teeth on the averaged shaft's gear. Sidebands ``m·Z ± s`` that fall on another
    listed order (shaft harmonic, mesh harmonic) are still reported by amplitude.
    """
    y, z = _check_tsa(tsa, teeth)
    n = y.size
    nyq = n // 2
    nsb = positive_int("", "n_sidebands", n_sidebands, 0)
    nser = positive_int("", "n_ser_sidebands", n_ser_sidebands, 1)
    nrep = positive_int("", "n_report_harmonics", n_report_harmonics, 0)
    half = max(1, z // 2) if nb4_half_band is None else positive_int("", "nb4_half_band", nb4_half_band)
    sig = tsa_signals(y, z, n_shaft_harmonics=n_shaft_harmonics, n_mesh_harmonics=n_mesh_harmonics,
                      n_sidebands=nsb)
    X = np.fft.rfft(y - y.mean())
    _, mesh, _ = _orders(n, z, 0, None if n_mesh_harmonics is None else int(n_mesh_harmonics), 0)
    mesh_amps = [_amp(X, n, k) for k in mesh]
    out: dict[str, float] = {}
    out.update(_stats(y))
    pp = out["peak_to_peak"]
    out["fm0"] = pp / sum(mesh_amps) if sum(mesh_amps) > 0 else float("nan")
    out["fm4"] = fm4(sig.difference)
    out["m6a"] = m6a(sig.difference)
    out["m8a"] = m8a(sig.difference)
    out["na4"] = na4(sig.residual, reference_residual_variance)
    env = band_envelope(X, n, z - half, z + half)
    out["nb4"] = na4(env, reference_envelope_variance)
    rms_reg = float(np.sqrt(np.mean(sig.regular**2)))
    rms_dif = float(np.sqrt(np.mean(sig.difference**2)))
    out["energy_ratio"] = rms_dif / rms_reg if rms_reg > 0 else float("nan")
    a_z = _amp(X, n, z)
    sb = sum(_amp(X, n, z + s) + _amp(X, n, z - s) for s in range(1, nser + 1) if z + s <= nyq and z - s >= 1)
    out["ser"] = sb / a_z if a_z > 0 else float("nan")
    out["regular_rms"] = rms_reg
    out["residual_rms"] = float(np.sqrt(np.mean(sig.residual**2)))
    out["difference_rms"] = rms_dif
    # Tooth-localised energy: a fault on one tooth concentrates the residual energy in the
    # angular sectors of the meshes it takes part in, which a global moment (FM4) dilutes.
    # Energy of the residual per tooth sector (Z equal sectors), max / median and CV.
    n_sec = (sig.residual.size // z) * z
    if n_sec >= z:
        e = np.sum(sig.residual[:n_sec].reshape(z, -1) ** 2, axis=1)
        med = float(np.median(e))
        out["tooth_energy_max_ratio"] = float(e.max() / med) if med > 0 else float("nan")
        out["tooth_energy_cv"] = float(e.std() / e.mean()) if e.mean() > 0 else float("nan")
    else:
        out["tooth_energy_max_ratio"] = out["tooth_energy_cv"] = float("nan")
    out["residual_variance"] = _central_moment(sig.residual, 2)
    out["envelope_variance"] = _central_moment(env, 2)
    for m in range(1, nrep + 1):
        c = m * z
        ok = c <= nyq
        a_c = _amp(X, n, c) if ok else float("nan")
        out[f"mesh{m}_amplitude"] = a_c
        tot = 0.0
        for s in range(1, nsb + 1):
            lo = _amp(X, n, c - s) if ok else float("nan")
            hi = _amp(X, n, c + s) if ok and c + s <= nyq else float("nan")
            out[f"mesh{m}_sb_minus{s}"] = lo
            out[f"mesh{m}_sb_plus{s}"] = hi
            tot += (lo if math.isfinite(lo) else 0.0) + (hi if math.isfinite(hi) else 0.0)
        if ok and a_c > 0 and tot > 0:
            out[f"mesh{m}_sideband_level_db"] = 20.0 * math.log10(tot / a_c)
        else:
            out[f"mesh{m}_sideband_level_db"] = float("nan")
    return out


def _tsa_noise_spectrum(result: TSAResult, z: int):
    """``(Y, noise, nonmesh)``: the TSA's rfft, the expected noise power left in each bin
    (revolution-to-revolution scatter / M) and the mask of non-mesh orders; None when it
    cannot be estimated (fewer than 2 revolutions, no noise)."""
    M, spr = result.revolutions.shape
    if M < 2 or 2 * z > spr:
        return None
    Y = np.fft.rfft(result.tsa)
    R = np.fft.rfft(result.revolutions - result.tsa, axis=1)
    noise = np.sum(np.abs(R) ** 2, axis=0) / ((M - 1) * M)   # E|N_k|² of the average
    k = np.arange(Y.size)
    nonmesh = (k >= 1) & (k % z != 0) & (k < spr // 2)          # Nyquist bin excluded
    if not np.any(noise[nonmesh] > 0):
        return None
    return Y, np.where(noise > 0, noise, np.min(noise[noise > 0])), nonmesh


def white_orders(spectrum, noise, nonmesh) -> np.ndarray:
    """``spectrum / sqrt(noise)`` on the ``nonmesh`` orders, 0 elsewhere: each order of a TSA
    residual in units of the noise amplitude left in it (any common scaling of ``spectrum``
    and ``sqrt(noise)`` cancels)."""
    return np.where(nonmesh, spectrum / np.sqrt(noise), 0.0)


class ResidualSpectrum(NamedTuple):
    """The TSA's order spectrum and the noise power left in each order
    (:func:`residual_spectrum`), in :func:`gearml.features.baseline.tsa_spectrum`'s scaling."""

    spectrum: np.ndarray   #: (spr // 2 + 1,) complex ``rfft(tsa) / spr``
    noise: np.ndarray      #: (spr // 2 + 1,) revolution-to-revolution scatter of each order / M (same scaling)
    nonmesh: np.ndarray    #: (spr // 2 + 1,) bool: the orders a perfect gear leaves to noise (not 0, mesh, Nyquist)


def residual_spectrum(result: TSAResult, teeth: int) -> ResidualSpectrum | None:
    """The TSA's spectrum, its noise per order and the non-mesh mask (the inputs of
    :func:`whitened_residual` before the division); None when the noise cannot be estimated
    (fewer than 2 revolutions, fewer than 2 samples a tooth, no noise)."""
    z = positive_int("", "teeth", teeth, 1)
    spec = _tsa_noise_spectrum(result, z)
    if spec is None:
        return None
    Y, noise, nonmesh = spec
    spr = result.samples_per_rev
    return ResidualSpectrum(Y / spr, noise / spr ** 2, nonmesh)


class WhitenedResidual(NamedTuple):
    """The TSA without its mesh orders, each order in units of the noise left in it
    (:func:`whitened_residual`); ``rfft`` layout of the TSA's ``samples_per_rev`` grid."""

    white: np.ndarray          #: (spr // 2 + 1,) complex ``Y_k / sqrt(N_k)``; 0 at order 0, mesh orders, Nyquist
    transfer_gain: np.ndarray  #: (spr // 2 + 1,) sqrt of the smoothed mesh-harmonic power, max 1
    samples_per_rev: int


def whitened_residual(result: TSAResult, teeth: int) -> WhitenedResidual | None:
    """The cold (no-baseline) counterpart of
    :func:`gearml.features.baseline.whitened_difference`: the TSA's non-mesh orders divided
    by the noise amplitude left in each (revolution-to-revolution scatter / M), and the
    transfer shape of :func:`tooth_sector_statistics`; None when the noise cannot be
    estimated (fewer than 2 revolutions). A healthy *perfect* gear has only noise there; a
    real one also has its own pitch and profile deviations, which this cannot tell from a
    fault (the baseline-relative form can)."""
    z = positive_int("", "teeth", teeth, 1)
    spec = _tsa_noise_spectrum(result, z)
    if spec is None:
        return None
    Y, noise, nonmesh = spec
    k = np.arange(Y.size)
    mesh = k[(k % z == 0) & (k > 0)]
    shape = np.interp(k, mesh, np.abs(Y[mesh]) ** 2)
    shape = np.convolve(shape, np.ones(4 * z) / (4 * z), mode="same")   # +-2 mesh harmonics
    shape = shape / shape.max() if shape.max() > 0 else np.ones_like(shape)
    return WhitenedResidual(white_orders(Y, noise, nonmesh), np.sqrt(shape), result.samples_per_rev)


def tsa_residual_image(result: TSAResult, teeth: int, *, n_freq: int = 64, n_time: int = 64,
                       window_len: int = 128, dynamic_range_db: float = 40.0) -> np.ndarray:
    """Angle x order image of the whitened TSA residual, for a CNN: ``(n_freq, n_time)``.

    The TSA without its mesh orders, each order divided by the noise amplitude left in it
    (:func:`tooth_sector_statistics`), is a signal of unit noise power per order; its
    short-time spectrum over one revolution (Kaiser(``window_len``, 5), circular) shows
    where in the revolution (column: angle, one tooth = n_time / Z columns) and at which
    orders (row 0: lowest) energy rises above the noise. Values in dB re the noise level
    (0 dB = noise only), floored at ``-dynamic_range_db``; not normalised per image, so the
    level above noise is kept. Zeros when the noise cannot be estimated (< 2 revolutions).
    """
    z = positive_int("", "teeth", teeth, 1)
    spec = _tsa_noise_spectrum(result, z)
    spr = result.samples_per_rev
    if spec is None:
        return np.zeros((n_freq, n_time), np.float32)
    Y, noise, nonmesh = spec
    white = np.fft.irfft(white_orders(Y, noise, nonmesh), n=spr) * math.sqrt(spr / 2.0)
    wl = min(int(window_len), spr // 4)
    wrapped = np.concatenate([white[-wl // 2:], white, white[:wl // 2]])   # circular in angle
    img = spectrogram_image(wrapped, float(spr), n_freq=n_freq, n_time=n_time, window_len=wl,
                            hop=max(1, spr // (2 * n_time)), scale="db", dynamic_range_db=None,
                            workers=1)
    # the level of whitened noise in the image depends on the STFT's window and hop, so the
    # image is referenced to its median cell, which is noise for a fault confined to a few teeth
    img = img - np.median(img)
    return np.maximum(img, -float(dynamic_range_db)).astype(np.float32)


#: keys of :func:`tooth_sector_statistics`, in order
TOOTH_SECTOR_KEYS = ("nonmesh_z", "sector_z_max", "sector_band_z_max", "noise_db")


def tooth_sector_statistics(result: TSAResult, teeth: int) -> dict[str, float]:
    """Noise-normalised energy of the TSA outside the mesh harmonics, per tooth sector.

    A defect on one tooth adds, once per revolution, a transient that rings at the system's
    modes (in this simulator most of the healthy-vs-pitted difference of a pitted pinion lies
    away from the mesh orders and their first sidebands, near the 3.4 kHz mode: see
    tests/test_detectability.py); a
    healthy gear's TSA has nothing outside the mesh orders but averaged noise. The noise
    left in the TSA is measured from the revolutions themselves (revolution-to-revolution
    scatter / M), so the statistics are self-calibrating: about 0 for a healthy gear at
    any speed, load or noise level, and large when a tooth differs. Keys:

    * ``nonmesh_z``: all non-mesh orders, each weighted by the smoothed mesh-harmonic power
      around it (the system's transfer shape, where a fault's ringing is largest), as a
      z-score ``Σ w (P/N - 1) / sqrt(Σ w²)``;
    * ``sector_z_max``: the residual (mesh orders removed) split into Z equal angular
      sectors of n samples; the largest sector energy as a z-score against the noise,
      ``(E - n c(0)) / sqrt(2n Σ c(τ)²)`` with ``c`` the autocovariance of the noise;
    * ``sector_band_z_max``: the same after weighting orders by the transfer shape;
    * ``noise_db``: noise power left in the TSA over the TSA's power (dB), an SNR estimate.

    NaN when fewer than 2 revolutions were averaged (no noise estimate).
    """
    z = positive_int("", "teeth", teeth, 1)
    spec = _tsa_noise_spectrum(result, z)
    if spec is None:
        return {k: float("nan") for k in TOOTH_SECTOR_KEYS}
    Y, noise, nonmesh = spec
    spr = result.samples_per_rev
    k = np.arange(Y.size)
    # noise left in the average relative to the TSA's power: lets a model condition its
    # decision on the recording's SNR (which is not known at inference)
    tsa_power = float(np.sum(np.abs(Y[1:]) ** 2))
    noise_db = 10.0 * math.log10(float(np.sum(noise[1:])) / tsa_power) if tsa_power > 0 else float("nan")
    mesh = k[(k % z == 0) & (k > 0)]
    shape = np.interp(k, mesh, np.abs(Y[mesh]) ** 2)
    shape = np.convolve(shape, np.ones(4 * z) / (4 * z), mode="same")   # +-2 mesh harmonics
    shape = shape / shape.max() if shape.max() > 0 else np.ones_like(shape)
    ratio = np.abs(Y) ** 2 / noise - 1.0
    w = shape[nonmesh]
    out = {"nonmesh_z": float(np.sum(w * ratio[nonmesh]) / np.sqrt(np.sum(w ** 2))), "noise_db": noise_db}
    n_sec = spr // z
    for name, gain in (("sector_z_max", np.ones_like(shape)), ("sector_band_z_max", np.sqrt(shape))):
        Yr = np.where(nonmesh, Y * gain, 0.0)
        r = np.fft.irfft(Yr, n=spr)
        # autocovariance of the noise left in r (coloured by the mask and the gain): the
        # sector energy has mean n·c(0) and variance 2n·Σ c(τ)² (Gaussian, n >> correlation)
        c = np.fft.irfft(noise * nonmesh * gain ** 2, n=spr) / spr
        e = np.sum(r[: n_sec * z].reshape(z, n_sec) ** 2, axis=1)
        out[name] = float(np.max((e - n_sec * c[0]) / np.sqrt(2.0 * n_sec * np.sum(c ** 2))))
    return {k: out[k] for k in TOOTH_SECTOR_KEYS}


# --------------------------------------------------------------------------------------------
# envelope spectrum
# --------------------------------------------------------------------------------------------
def band_envelope_hz(xx, fs, band_hz):
    """Envelope |analytic| of xx after an ideal (FFT-mask) band-pass to band_hz (None: all but DC)."""
    n = xx.size
    f = np.fft.rfftfreq(n, 1.0 / fs)
    if band_hz is None:
        lo, hi = 0.0, fs / 2.0
    else:
        try:
            lo, hi = (float(b) for b in band_hz)
        except (TypeError, ValueError):
            raise ValueError(f"band_hz must be a pair (low, high) in Hz, got {band_hz!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi <= fs / 2.0):
            raise ValueError(f"band_hz must satisfy 0 <= low < high <= fs_hz/2 = {fs / 2:g}, got {band_hz!r}")
    X = np.fft.rfft(xx)
    A = np.zeros(n, dtype=complex)
    ks = np.flatnonzero((f >= lo) & (f <= hi) & (f > 0))
    if n % 2 == 0:
        ks = ks[ks < n // 2]  # the Nyquist bin has no analytic counterpart
    A[ks] = 2.0 * X[ks]
    return np.abs(np.fft.ifft(A))


def envelope_spectrum(
    x,
    fs_hz: float,
    band_hz: tuple[float, float] | None = None,
    *,
    remove_mean: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Envelope spectrum ``(freqs_hz, amplitude)`` (cf. MATLAB ``envspectrum``).

    The signal is band-pass filtered to ``band_hz = (low, high)`` (default: the whole band
    except DC) by zeroing FFT bins outside the band -- an ideal zero-phase filter -- and its
    envelope is the magnitude of the analytic signal built from the retained positive
    frequencies. The envelope's mean is removed (``remove_mean``) and its single-sided
    amplitude spectrum is ``2 |FFT| / N`` (DC not doubled). For ``(1 + m cos 2π f_a t) cos 2π
    f_c t`` with the band containing ``f_c ± f_a`` the spectrum reads m at ``f_a``.
    """
    xx = as_signal("", "x", x, min_len=8)
    fs = positive_finite("", "fs_hz", fs_hz)
    n = xx.size
    f = np.fft.rfftfreq(n, 1.0 / fs)
    env = band_envelope_hz(xx, fs, band_hz)
    if remove_mean:
        env = env - env.mean()
    E = np.abs(np.fft.rfft(env)) * 2.0 / n
    E[0] /= 2.0
    if n % 2 == 0:
        E[-1] /= 2.0
    return f, E
