"""Sensor model: from simulated bearing acceleration to what a rig accelerometer records.

Plain functions on arrays (scipy.signal style) plus a :class:`SensorModel` that chains them.
The chain follows the usual measurement path for a gearbox casing accelerometer
(Randall, *Vibration-based Condition Monitoring*, Wiley 2011, ch. 2-3):

1. :func:`housing_transfer` -- the pinion bearing acceleration ``ÿ1`` is transmitted to the
   accelerometer through one or more lightly damped housing resonances (SDOF modes, a few kHz,
   damping ratio a few per cent), modelled as base-excited SDOF oscillators.
2. :func:`decimate_to_rate` -- anti-alias filter and integer decimation to the rig rate
   (10 kHz by default), zero phase.
3. :class:`ShaftLockedTone` (optional, off by default) -- an additive tone locked to the
   input-shaft angle, for a mesh the dynamics do not model (the second stage of a two-stage
   gearbox), added to the recorded vibration before the noise.
4. :class:`ShaftExcitation` (optional, off by default) -- the housing acceleration from
   shaft-locked forces the dynamics do not model: residual unbalance of each shaft
   (ISO 21940-11 balance grade) and coupling misalignment harmonics, through the accelerance
   of the gearbox on its mount; added after the tone, before the noise.
5. :func:`add_white_noise` -- additive Gaussian white noise at a given SNR,
   ``sigma = rms(x) * 10**(-snr_db / 20)``.

:func:`tach_pulses` builds a once-per-revolution tach channel from the nominal pinion angle.

Units are SI and appear in argument names (``_hz``, ``_s``, ``_rad``, ``_m_s2``, ``_v``).
Invalid arguments raise :class:`ValueError` naming the argument and its value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal, Sequence

import numpy as np
from scipy import signal as _sig

from gearml.common.checks import choice, error, positive_finite
from gearml.signals.transfer import ForcePath, ModalForcePath

__all__ = [
    "HousingForm",
    "SensorModel",
    "ShaftExcitation",
    "ShaftLockedTone",
    "add_white_noise",
    "antialias_fir",
    "decimate_to_rate",
    "decimation_factor",
    "housing_mode_sos",
    "housing_response_analog",
    "housing_transfer",
    "mount_accelerance",
    "tach_edges",
    "tach_pulses",
]

HousingForm = Literal["transmissibility", "relative"]
_FORMS = ("transmissibility", "relative")

# Anti-alias specification (see decimate_to_rate): passband edge and stopband edge as
# fractions of the OUTPUT rate, and the Kaiser design attenuation in dB. 75 dB design
# attenuation leaves margin over the 60 dB requirement at the stopband edge.
PASSBAND_EDGE_FRAC = 0.4
STOPBAND_EDGE_FRAC = 0.5
ANTIALIAS_ATTEN_DB = 75.0


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _as_rng(rng) -> np.random.Generator:
    """Generator from a Generator, an int seed, a SeedSequence, or None (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer, np.random.SeedSequence)):
        return np.random.default_rng(rng)
    raise ValueError(f"rng must be a numpy Generator, an int seed or None, got {rng!r}")


def _as_1d_floats(name: str, values) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got {values!r}")
    return tuple(float(v) for v in arr)


def _check_modes(fs_hz, resonances_hz, damping_ratios, gains):
    """Validate and normalise mode parameters; returns (fs, fn tuple, zeta tuple, gain tuple).

    ``fs_hz=None`` skips the Nyquist check (used before the input rate is known).
    """
    fs = math.inf if fs_hz is None else positive_finite("", "fs_hz", fs_hz)
    fn = _as_1d_floats("resonances_hz", resonances_hz)
    zeta = _as_1d_floats("damping_ratios", damping_ratios)
    if len(zeta) == 1 and len(fn) > 1:
        zeta = zeta * len(fn)
    if len(zeta) != len(fn):
        raise ValueError(
            f"damping_ratios must have one entry per resonance ({len(fn)}), got {damping_ratios!r}"
        )
    for f in fn:
        if not (math.isfinite(f) and 0.0 < f < fs / 2.0):
            limit = "" if fs == math.inf else f" and below fs_hz/2 = {fs / 2.0:g} Hz"
            raise ValueError(f"resonances_hz entries must be positive{limit}, got {f!r}")
    for z in zeta:
        if not (math.isfinite(z) and 0.0 < z < 1.0):
            raise ValueError(f"damping_ratios entries must lie in (0, 1), got {z!r}")
    if gains is None:
        g = tuple(1.0 / len(fn) for _ in fn)
    else:
        g = _as_1d_floats("gains", gains)
        if len(g) != len(fn):
            raise ValueError(f"gains must have one entry per resonance ({len(fn)}), got {gains!r}")
        if not all(math.isfinite(v) for v in g):
            raise ValueError(f"gains must be finite, got {gains!r}")
    return fs, fn, zeta, g


# --------------------------------------------------------------------------------------------
# 1. housing transfer path
# --------------------------------------------------------------------------------------------
def housing_response_analog(
    freqs_hz, resonance_hz: float, damping_ratio: float, form: HousingForm = "transmissibility"
) -> np.ndarray:
    """Continuous-time complex frequency response of one base-excited SDOF housing mode.

    With r = f / f_n and ζ the damping ratio (base acceleration in, acceleration out):

    * ``"transmissibility"`` (absolute acceleration of the mass; default):
      ``H = (1 + 2jζr) / (1 - r² + 2jζr)``; ``H(0) = 1``, ``|H(f_n)| = sqrt(1 + 4ζ²) / (2ζ)``,
      rolls off as ``2ζ/r`` far above resonance.
    * ``"relative"`` (acceleration of the mass relative to the base):
      ``H = r² / (1 - r² + 2jζr)``; ``H(0) = 0``, ``|H(f_n)| = 1 / (2ζ)``, tends to -1 far above.

    Reference: Rao, *Mechanical Vibrations*, 6th ed., §3.6 (base excitation).
    """
    r = np.asarray(freqs_hz, dtype=float) / float(resonance_hz)
    den = 1.0 - r**2 + 2j * damping_ratio * r
    if choice("", "form", form, _FORMS) == "transmissibility":
        return (1.0 + 2j * damping_ratio * r) / den
    return r**2 / den


def housing_mode_sos(
    fs_hz: float, resonance_hz: float, damping_ratio: float, form: HousingForm = "transmissibility"
) -> np.ndarray:
    """Digital second-order section (shape (1, 6)) of one housing mode at sample rate ``fs_hz``.

    Discretisation: bilinear (Tustin) transform with the natural frequency prewarped,
    ω_w = 2·fs·tan(π·f_n/fs). Why bilinear rather than impulse invariance:

    * impulse invariance aliases the response -- the transmissibility numerator has a
      zero-order term so its impulse response has a step, and the digital gain error near
      resonance grows with f_n/fs; the relative form (improper, H(∞) = -1) cannot be
      impulse-invariant at all;
    * the bilinear map sends the whole jω axis onto the unit circle with no aliasing and keeps
      stability; prewarping makes the digital response at f_n *exactly* the analogue one, so
      the resonance frequency and peak height are exact at any input rate. Away from f_n the
      digital response is the analogue one evaluated at r_w = tan(πf/fs) / tan(πf_n/fs)
      (a frequency warp that is < 1 % for f < fs/10).
    """
    fs = positive_finite("", "fs_hz", fs_hz)
    fn = positive_finite("", "resonance_hz", resonance_hz)
    if fn >= fs / 2.0:
        raise ValueError(f"resonance_hz must be below fs/2 = {fs / 2.0:g} Hz, got {resonance_hz!r}")
    z = float(damping_ratio)
    if not (0.0 < z < 1.0):
        raise ValueError(f"damping_ratio must lie in (0, 1), got {damping_ratio!r}")
    wn = 2.0 * fs * math.tan(math.pi * fn / fs)  # prewarped natural frequency, rad/s
    a = [1.0, 2.0 * z * wn, wn * wn]
    if choice("", "form", form, _FORMS) == "transmissibility":
        b = [0.0, 2.0 * z * wn, wn * wn]
    else:
        b = [-1.0, 0.0, 0.0]  # -s² / (s² + 2ζω s + ω²): at s = jω this is r² / (1 - r² + 2jζr)
    bd, ad = _sig.bilinear(b, a, fs=fs)
    return np.concatenate([bd, ad])[np.newaxis, :] / ad[0]


def housing_transfer(
    accel_m_s2,
    fs_hz: float,
    resonances_hz,
    damping_ratios,
    gains=None,
    *,
    form: HousingForm = "transmissibility",
    axis: int = -1,
) -> np.ndarray:
    """Pass a bearing acceleration through the housing transfer path (sum of SDOF modes).

    ``y = Σ_i gains[i] · H_i(x)`` with each ``H_i`` a base-excited SDOF mode
    (see :func:`housing_response_analog` for the two ``form`` s and their closed forms),
    discretised at ``fs_hz`` by :func:`housing_mode_sos`. The filter is causal (a physical path)
    and starts from rest.

    Parameters
    ----------
    accel_m_s2 : array, acceleration in m/s² sampled at ``fs_hz`` (filtered along ``axis``).
    resonances_hz : one or more natural frequencies, each in (0, fs_hz/2).
    damping_ratios : one per resonance (or a single value for all), each in (0, 1).
    gains : one per resonance; default ``1/n_modes`` each, so that for the default
        transmissibility form the low-frequency (rigid-body) gain is 1.
    """
    x = np.asarray(accel_m_s2, dtype=float)
    fs, fn, zeta, g = _check_modes(fs_hz, resonances_hz, damping_ratios, gains)
    choice("", "form", form, _FORMS)
    y = np.zeros_like(x)
    for f_i, z_i, g_i in zip(fn, zeta, g):
        if g_i == 0.0:
            continue
        y += g_i * _sig.sosfilt(housing_mode_sos(fs, f_i, z_i, form), x, axis=axis)
    return y


# --------------------------------------------------------------------------------------------
# 2. anti-alias + decimation
# --------------------------------------------------------------------------------------------
def decimation_factor(fs_in_hz: float, fs_out_hz: float) -> int:
    """Integer ratio ``fs_in_hz / fs_out_hz``; ValueError if it is not an integer >= 1."""
    fs_in = positive_finite("", "fs_in_hz", fs_in_hz)
    fs_out = positive_finite("", "fs_out_hz", fs_out_hz)
    ratio = fs_in / fs_out
    q = int(round(ratio))
    if q < 1 or abs(ratio - q) > 1e-9 * max(ratio, 1.0):
        raise ValueError(
            f"fs_out_hz must divide fs_in_hz by an integer factor, got fs_in_hz={fs_in_hz!r}, "
            f"fs_out_hz={fs_out_hz!r} (ratio {ratio:g})"
        )
    return q


@lru_cache(maxsize=32)
def _antialias_fir_cached(q: int) -> np.ndarray:
    nyq_frac_width = 2.0 * (STOPBAND_EDGE_FRAC - PASSBAND_EDGE_FRAC) / q  # of the input Nyquist
    numtaps, beta = _sig.kaiserord(ANTIALIAS_ATTEN_DB, nyq_frac_width)
    numtaps |= 1  # odd length: type-I linear phase, integer group delay (exact zero phase)
    cutoff = (PASSBAND_EDGE_FRAC + STOPBAND_EDGE_FRAC) / q  # fraction of input Nyquist
    h = _sig.firwin(numtaps, cutoff, window=("kaiser", beta), scale=True)
    h.setflags(write=False)
    return h


def antialias_fir(decimation: int) -> np.ndarray:
    """Linear-phase Kaiser FIR used by :func:`decimate_to_rate` for an integer factor.

    DC gain 1; passband to ``0.4·fs_out`` (ripple < 0.003 dB), stopband from ``0.5·fs_out``
    (≥ 75 dB design attenuation). Odd length, so the group delay is an integer number of input
    samples and is removed exactly. Returns a read-only array.
    """
    q = int(decimation)
    if q != decimation or q < 1:
        raise ValueError(f"decimation must be an integer >= 1, got {decimation!r}")
    return _antialias_fir_cached(q)


def decimate_to_rate(x, fs_in_hz: float, fs_out_hz: float, *, axis: int = -1) -> np.ndarray:
    """Anti-alias filter and decimate ``x`` from ``fs_in_hz`` to ``fs_out_hz`` (integer ratio).

    Uses :func:`scipy.signal.resample_poly` with the :func:`antialias_fir` filter; resample_poly
    compensates the FIR's group delay, so the result is zero phase: output sample ``n`` is
    aligned with input sample ``q·n`` (time ``n / fs_out_hz``). A tone below ``0.4·fs_out_hz``
    passes within 0.01 dB; anything above ``fs_out_hz / 2`` is attenuated by ≥ 60 dB before it
    can alias. Output length is ``ceil(n_in / q)``. The first and last ~``len(fir) / 2`` input
    samples see zero padding (edge transient). ``fs_in_hz == fs_out_hz`` returns a copy.
    """
    q = decimation_factor(fs_in_hz, fs_out_hz)
    x = np.asarray(x, dtype=float)
    if q == 1:
        return x.copy()
    for stage_q, taps in _decimation_cascade(q):
        x = _sig.resample_poly(x, 1, stage_q, axis=axis, window=taps)
    return x


def _stage_factors(q: int) -> list[int]:
    """Split q into stages of at most 4 (largest first), e.g. 16 -> [4, 4], 8 -> [4, 2]."""
    primes, n, p = [], q, 2
    while n > 1:
        while n % p == 0:
            primes.append(p)
            n //= p
        p += 1
    stages: list[int] = []
    for f in sorted(primes, reverse=True):
        if stages and stages[-1] * f <= 4:
            stages[-1] *= f
        else:
            stages.append(f)
    return sorted(stages, reverse=True)


@lru_cache(maxsize=32)
def _decimation_cascade(q: int) -> tuple[tuple[int, np.ndarray], ...]:
    """Multistage anti-alias decimation with the same overall specification as
    :func:`antialias_fir` (passband 0.4 fs_out, stopband from 0.5 fs_out, 75 dB).

    Every stage but the last only has to stop what would alias into the final band
    [0, 0.5 fs_out]: at its output rate f_next that is everything from
    f_next - 0.5 fs_out up, so its transition band is wide and its FIR short; the last
    stage has the narrow 0.4 -> 0.5 fs_out transition at a rate already reduced.
    Cost for 160 -> 10 kHz: about a third of the single 749-tap filter.
    """
    factors = _stage_factors(q)
    if len(factors) == 1:
        return ((q, antialias_fir(q)),)
    out = []
    rate = float(q)  # in units of fs_out
    for i, f in enumerate(factors):
        nxt = rate / f
        stop = (nxt - STOPBAND_EDGE_FRAC) if i < len(factors) - 1 else STOPBAND_EDGE_FRAC
        width = 2.0 * (stop - PASSBAND_EDGE_FRAC) / rate          # of this stage's Nyquist
        numtaps, beta = _sig.kaiserord(ANTIALIAS_ATTEN_DB, width)
        numtaps |= 1
        cutoff = (PASSBAND_EDGE_FRAC + stop) / rate
        h = _sig.firwin(numtaps, cutoff, window=("kaiser", beta), scale=True)
        h.setflags(write=False)
        out.append((f, h))
        rate = nxt
    return tuple(out)


# --------------------------------------------------------------------------------------------
# 3. noise
# --------------------------------------------------------------------------------------------
def add_white_noise(x, snr_db: float | None, rng=None) -> np.ndarray:
    """Add zero-mean Gaussian white noise with ``sigma = rms(x) · 10**(-snr_db / 20)``.

    ``rms(x)`` is taken over the whole array (mean power, DC included). ``snr_db`` None or +inf
    returns a copy of ``x`` without drawing from ``rng``. ``rng`` is a numpy Generator, an int
    seed, or None (fresh OS entropy -- not reproducible).
    """
    x = np.asarray(x, dtype=float)
    if snr_db is None or (isinstance(snr_db, (int, float, np.floating)) and snr_db == math.inf):
        return x.copy()
    snr = float(snr_db)
    if not math.isfinite(snr):
        raise ValueError(f"snr_db must be finite, +inf or None, got {snr_db!r}")
    gen = _as_rng(rng)
    rms = math.sqrt(float(np.mean(np.square(x)))) if x.size else 0.0
    sigma = rms * 10.0 ** (-snr / 20.0)
    return x + gen.normal(0.0, 1.0, size=x.shape) * sigma


# --------------------------------------------------------------------------------------------
# 4. tach channel
# --------------------------------------------------------------------------------------------
def tach_edges(pinion_angle_rad, phase_rad: float = 0.0) -> np.ndarray:
    """Sample indices of the once-per-revolution rising edges.

    An edge is at sample ``n`` when the angle reaches a new revolution boundary
    ``phase_rad + 2πk`` there: ``θ[n-1] < phase + 2πk <= θ[n]``. Sample 0 carries an edge only
    if ``θ[0]`` lies exactly on a boundary. The angle must be non-decreasing (forward rotation)
    and finite.
    """
    theta = np.asarray(pinion_angle_rad, dtype=float)
    if theta.ndim != 1 or theta.size == 0:
        raise ValueError(f"pinion_angle_rad must be a non-empty 1-D array, got shape {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError("pinion_angle_rad must be finite")
    d = np.diff(theta)
    if np.any(d < 0.0):
        i = int(np.argmax(d < 0.0))
        raise ValueError(
            f"pinion_angle_rad must be non-decreasing, got a decrease of {d[i]!r} rad at sample {i + 1}"
        )
    rev = np.floor((theta - float(phase_rad)) / (2.0 * math.pi))
    # Samples where a boundary is reached; a sample can only cross one boundary cleanly.
    jumps = np.diff(rev)
    if np.any(jumps > 1):
        raise ValueError(
            "pinion_angle_rad advances more than one revolution between samples; sample rate too low"
        )
    edges = np.flatnonzero(jumps > 0) + 1
    u0 = (theta[0] - float(phase_rad)) / (2.0 * math.pi)
    if u0 == math.floor(u0):
        edges = np.concatenate([[0], edges])
    return edges.astype(np.int64)


def tach_pulses(
    pinion_angle_rad,
    fs_hz: float,
    pulse_width_s: float = 5e-4,
    *,
    high_v: float = 5.0,
    low_v: float = 0.0,
    phase_rad: float = 0.0,
    rise_time_s: float | None = None,
) -> np.ndarray:
    """Once-per-revolution TTL-like tach channel (volts) from the nominal pinion angle.

    ``pinion_angle_rad`` is the nominal (rigid-body) angle ∫ω dt sampled at ``fs_hz`` (the
    output rate). A pulse of ``high_v`` lasting ``pulse_width_s`` starts where the angle
    crosses each revolution boundary (the crossing time is interpolated between samples);
    elsewhere the channel is ``low_v``. Edges are linear ramps of ``rise_time_s`` (default
    two samples) centred on the crossing, like a real sensor's finite rise time: an ideal
    0/5 V step sampled at fs would put every edge on the sample grid, and the +-0.5 sample
    edge jitter that follows smears a time-synchronous average above ~1 kHz. With a ramp of
    at least two samples, the mid-level crossing interpolated between samples is exact.
    ValueError if a pulse would not end before the next edge (pulse too wide for the speed).
    """
    fs = positive_finite("", "fs_hz", fs_hz)
    width = positive_finite("", "pulse_width_s", pulse_width_s)
    rise = 2.0 / fs if rise_time_s is None else positive_finite("", "rise_time_s", rise_time_s)
    theta = np.asarray(pinion_angle_rad, dtype=float)
    edges = tach_edges(theta, phase_rad)
    n = theta.size
    w = width * fs
    r = rise * fs
    if edges.size > 1 and float(np.min(np.diff(edges))) <= w + r + 1:
        raise ValueError(
            f"pulse_width_s={pulse_width_s!r} ({w:g} samples) is not shorter than the shortest "
            f"revolution ({int(np.min(np.diff(edges)))} samples)"
        )
    out = np.full(n, float(low_v))
    two_pi = 2.0 * math.pi
    for e in edges:
        if e == 0:
            c = 0.0
        else:
            boundary = float(phase_rad) + two_pi * math.floor((theta[e] - float(phase_rad)) / two_pi)
            c = (e - 1) + (boundary - theta[e - 1]) / (theta[e] - theta[e - 1])
        i0, i1 = max(int(math.floor(c - r)), 0), min(int(math.ceil(c + w + r)) + 1, n)
        u = np.arange(i0, i1, dtype=float)
        level = np.clip((u - c) / r + 0.5, 0.0, 1.0) - np.clip((u - c - w) / r + 0.5, 0.0, 1.0)
        out[i0:i1] = np.maximum(out[i0:i1], float(low_v) + (float(high_v) - float(low_v)) * level)
    return out


# --------------------------------------------------------------------------------------------
# 5. shaft-locked tone (a second gear stage the dynamics do not model)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShaftLockedTone:
    """An additive tone locked to the input-shaft angle, with harmonics and slow AM.

    Why: the SpectraQuest gearbox of ``../shared/data/spectraquest-gfd`` has a second stage
    (48/64 after 32/80) whose mesh line sits at 19.2 orders of the input shaft (data README,
    measured). The 6-DOF model simulates the first stage only, so a detector trained on it
    never sees that line; adding it with a random level and phase per recording makes its
    presence and size uninformative (domain randomisation).

    The waveform, with θ the input-shaft angle (rad)::

        w(θ) = (1 + am_depth·cos(am_order·θ + am_phase_rad)) · Σ_h g_h·cos(h·order·θ + φ_h)

    (``h = 1..len(harmonic_weights)``, ``g_h = harmonic_weights[h-1]``, ``φ_h = phases_rad[h-1]``),
    scaled so that its RMS over the recording is ``amplitude_ratio`` times the RMS of the
    (mean-removed) signal it is added to. The AM at ``am_order`` (0.3 = the output shaft of
    32/80 then 48/64) stands for the run-out of the second-stage gears: sidebands at
    ``h·order ± am_order``.
    """

    amplitude_ratio: float
    order: float = 19.2
    harmonic_weights: Sequence[float] = (1.0,)
    phases_rad: Sequence[float] | None = None
    am_order: float = 0.3
    am_depth: float = 0.0
    am_phase_rad: float = 0.0

    def __post_init__(self):
        r = float(self.amplitude_ratio)
        if not (math.isfinite(r) and r >= 0.0):
            raise ValueError(f"amplitude_ratio must be a finite number >= 0, got {self.amplitude_ratio!r}")
        object.__setattr__(self, "amplitude_ratio", r)
        object.__setattr__(self, "order", positive_finite("", "order", self.order))
        g = _as_1d_floats("harmonic_weights", self.harmonic_weights)
        if not all(math.isfinite(v) and v >= 0.0 for v in g) or not any(v > 0.0 for v in g):
            raise ValueError(f"harmonic_weights must be finite, >= 0 and not all 0, got {self.harmonic_weights!r}")
        object.__setattr__(self, "harmonic_weights", g)
        ph = (0.0,) * len(g) if self.phases_rad is None else _as_1d_floats("phases_rad", self.phases_rad)
        if len(ph) != len(g) or not all(math.isfinite(v) for v in ph):
            raise ValueError(f"phases_rad must hold {len(g)} finite values (one per harmonic), "
                             f"got {self.phases_rad!r}")
        object.__setattr__(self, "phases_rad", ph)
        object.__setattr__(self, "am_order", positive_finite("", "am_order", self.am_order))
        d = float(self.am_depth)
        if not (math.isfinite(d) and 0.0 <= d < 1.0):
            raise ValueError(f"am_depth must lie in [0, 1), got {self.am_depth!r}")
        object.__setattr__(self, "am_depth", d)
        p = float(self.am_phase_rad)
        if not math.isfinite(p):
            raise ValueError(f"am_phase_rad must be finite, got {self.am_phase_rad!r}")
        object.__setattr__(self, "am_phase_rad", p)

    def waveform(self, shaft_angle_rad) -> np.ndarray:
        """Unscaled ``w(θ)`` at the given input-shaft angles (rad)."""
        theta = np.asarray(shaft_angle_rad, dtype=float)
        carrier = np.zeros_like(theta)
        for h, (g, ph) in enumerate(zip(self.harmonic_weights, self.phases_rad), start=1):
            carrier += g * np.cos(h * self.order * theta + ph)
        return (1.0 + self.am_depth * np.cos(self.am_order * theta + self.am_phase_rad)) * carrier

    def add_to(self, x, shaft_angle_rad) -> np.ndarray:
        """``x`` plus the tone scaled to ``amplitude_ratio · rms(x - mean(x))``."""
        x = np.asarray(x, dtype=float)
        theta = np.asarray(shaft_angle_rad, dtype=float)
        if theta.shape != x.shape:
            raise ValueError(f"shaft_angle_rad must have the shape of the signal {x.shape}, got {theta.shape}")
        if self.amplitude_ratio == 0.0 or x.size == 0:
            return x.copy()
        w = self.waveform(theta)
        rms_w = math.sqrt(float(np.mean(np.square(w))))
        rms_x = float(np.std(x))
        return x + w * (self.amplitude_ratio * rms_x / rms_w if rms_w > 0 else 0.0)

    @classmethod
    def randomized(cls, rng, *, order: float = 19.2, n_harmonics: int = 3,
                   amplitude_ratio_range: tuple[float, float] = (0.01, 0.1),
                   harmonic_weight_range: tuple[float, float] = (0.1, 1.0),
                   am_order: float = 0.3, am_depth_range: tuple[float, float] = (0.0, 0.3)
                   ) -> "ShaftLockedTone":
        """Uniform random level, harmonic weights, phases and AM depth/phase, in that draw order."""
        gen = _as_rng(rng)
        if int(n_harmonics) != n_harmonics or n_harmonics < 1:
            raise ValueError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
        ratio = float(gen.uniform(*amplitude_ratio_range))
        g = gen.uniform(*harmonic_weight_range, size=int(n_harmonics))
        ph = gen.uniform(0.0, 2.0 * math.pi, size=int(n_harmonics))
        depth = float(gen.uniform(*am_depth_range))
        am_ph = float(gen.uniform(0.0, 2.0 * math.pi))
        return cls(ratio, order, tuple(float(v) for v in g), tuple(float(v) for v in ph),
                   am_order, depth, am_ph)


# --------------------------------------------------------------------------------------------
# 6. shaft-locked forces: residual unbalance and coupling misalignment
# --------------------------------------------------------------------------------------------
def mount_accelerance(freqs_hz, mass_kg: float, natural_frequency_hz: float,
                      damping_ratio: float) -> np.ndarray:
    """Accelerance (m/s² per N, complex) of an SDOF mode of modal mass ``m``, natural
    frequency ``f_n`` and damping ratio ``ζ`` driven by a force:
    ``A(jω) = (jω)² / (k - m ω² + j c ω)``, ``k = m (2π f_n)²``, ``c = 2 ζ sqrt(k m)``.
    Closed forms: ``|A(f_n)| = 1 / (2 ζ m)``; far above ``f_n`` the mass line ``A → 1/m``."""
    m = positive_finite("", "mass_kg", mass_kg)
    wn = 2.0 * math.pi * positive_finite("", "natural_frequency_hz", natural_frequency_hz)
    z = float(damping_ratio)
    if not (math.isfinite(z) and 0.0 < z < 1.0):
        raise ValueError(f"damping_ratio must lie in (0, 1), got {damping_ratio!r}")
    w = 2.0 * math.pi * np.asarray(freqs_hz, dtype=float)
    k, c = m * wn * wn, 2.0 * z * m * wn
    return -(w * w) / (k - m * w * w + 1j * c * w)


@dataclass(frozen=True)
class ShaftExcitation:
    """Housing acceleration from shaft-locked forces: residual unbalance of each shaft and
    coupling misalignment harmonics of one shaft, through the mount's accelerance.

    Why here and not in the dynamics: the 6-DOF model grounds both bearings on a rigid
    housing, so a rotating force on a bearing DOF reaches ground through the 6.56e8 N/m
    bearing (``ÿ1 = ω² F / kb1``: 5e-5 m/s² per N at 30 Hz) -- what makes shaft orders
    visible on a real rig, the housing moving on its mount, is not in the model. These
    forces lie far below the mesh and bearing modes and do not depend on the mesh state,
    so with the housing linear and one-way coupled their response adds exactly to the
    recorded vibration.

    Forces (``Ω_s`` = shaft ``s``'s angular speed, rad/s; ``θ_s`` its angle):

    * unbalance of rotor ``s``, at 1x of that shaft: ``F_s = m_s e_s Ω_s²`` with the
      specific unbalance ``e_s = G_s / Ω_service`` (ISO 21940-11: balance grade
      ``G = e·Ω`` in mm/s at the rotor's service speed), so ``F = m G Ω`` at the service
      speed and ``∝ Ω²`` elsewhere;
    * misalignment of the coupling on the shaft at ``misalignment_order``: lines at
      harmonics ``h = 1..n`` of that shaft with forces ``misalignment_forces_n[h-1]``
      (a coupling's reaction force, radial stiffness × offset, does not depend on speed).

    Each line ``F cos(h θ_s + φ)`` is recorded as ``|A(h f_s)| F cos(h θ_s + φ + ∠A)``,
    with ``A`` = :func:`mount_accelerance` at the instantaneous line frequency
    (quasi-stationary speed). Orders are in input-shaft orders (the shaft whose angle is
    given); ``e`` in metres.
    """

    rotor_orders: Sequence[float]
    rotor_masses_kg: Sequence[float]
    eccentricities_m: Sequence[float]
    unbalance_phases_rad: Sequence[float] | None = None
    misalignment_order: float = 1.0
    misalignment_forces_n: Sequence[float] = ()
    misalignment_phases_rad: Sequence[float] | None = None
    mount_mass_kg: float = 10.0
    mount_frequency_hz: float = 5.0
    mount_damping_ratio: float = 0.05

    def __post_init__(self):
        o = _as_1d_floats("rotor_orders", self.rotor_orders)
        n = len(o)
        m = _as_1d_floats("rotor_masses_kg", self.rotor_masses_kg)
        e = _as_1d_floats("eccentricities_m", self.eccentricities_m)
        ph = (0.0,) * n if self.unbalance_phases_rad is None else _as_1d_floats(
            "unbalance_phases_rad", self.unbalance_phases_rad)
        for name, v in (("rotor_masses_kg", m), ("eccentricities_m", e), ("unbalance_phases_rad", ph)):
            if len(v) != n:
                raise ValueError(f"{name} must hold {n} values (one per rotor), got {v!r}")
        if not all(math.isfinite(v) and v > 0 for v in o + m):
            raise ValueError(f"rotor_orders and rotor_masses_kg must be positive, got {o!r}, {m!r}")
        if not all(math.isfinite(v) and v >= 0 for v in e) or not all(math.isfinite(v) for v in ph):
            raise ValueError(f"eccentricities_m must be >= 0 and phases finite, got {e!r}, {ph!r}")
        f = tuple(float(v) for v in np.atleast_1d(np.asarray(self.misalignment_forces_n, dtype=float)))
        if not all(math.isfinite(v) and v >= 0 for v in f):
            raise ValueError(f"misalignment_forces_n must be finite and >= 0, got {self.misalignment_forces_n!r}")
        fph = (0.0,) * len(f) if self.misalignment_phases_rad is None else tuple(
            float(v) for v in np.atleast_1d(np.asarray(self.misalignment_phases_rad, dtype=float)))
        if len(fph) != len(f) or not all(math.isfinite(v) for v in fph):
            raise ValueError(f"misalignment_phases_rad must hold {len(f)} finite values, "
                             f"got {self.misalignment_phases_rad!r}")
        for name, v in (("rotor_orders", o), ("rotor_masses_kg", m), ("eccentricities_m", e),
                        ("unbalance_phases_rad", ph), ("misalignment_forces_n", f),
                        ("misalignment_phases_rad", fph)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "misalignment_order",
                           positive_finite("", "misalignment_order", self.misalignment_order))
        mount_accelerance(1.0, self.mount_mass_kg, self.mount_frequency_hz, self.mount_damping_ratio)
        for name in ("mount_mass_kg", "mount_frequency_hz", "mount_damping_ratio"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @staticmethod
    def eccentricity_from_grade(balance_grade_mm_s: float, service_speed_rpm: float) -> float:
        """ISO 21940-11: specific unbalance ``e = G / Ω`` (m) of a rotor balanced to grade
        ``G`` (mm/s) at its service speed."""
        g = float(balance_grade_mm_s)
        if not (math.isfinite(g) and g >= 0):
            raise ValueError(f"balance_grade_mm_s must be >= 0, got {balance_grade_mm_s!r}")
        return g * 1e-3 / (positive_finite("", "service_speed_rpm", service_speed_rpm) * math.pi / 30.0)

    def lines(self, input_speed_rad_s):
        """``[(order, force_n, phase_rad), ...]`` of every line at the given input-shaft
        speed(s) (rad/s; arrays broadcast): unbalance lines, then misalignment harmonics."""
        w = np.asarray(input_speed_rad_s, dtype=float)
        out = [(o, m * e * (o * w) ** 2, ph) for o, m, e, ph in
               zip(self.rotor_orders, self.rotor_masses_kg, self.eccentricities_m,
                   self.unbalance_phases_rad)]
        out += [(h * self.misalignment_order, f * np.ones_like(w), ph) for h, (f, ph) in
                enumerate(zip(self.misalignment_forces_n, self.misalignment_phases_rad), start=1)]
        return out

    def acceleration(self, shaft_angle_rad, shaft_speed_rad_s) -> np.ndarray:
        """Recorded acceleration (m/s²) at input-shaft angles ``θ`` and speeds ``ω``."""
        theta = np.asarray(shaft_angle_rad, dtype=float)
        w = np.broadcast_to(np.asarray(shaft_speed_rad_s, dtype=float), theta.shape)
        out = np.zeros_like(theta)
        for order, force, ph in self.lines(w):
            if not np.any(force):
                continue
            a = mount_accelerance(order * w / (2.0 * math.pi), self.mount_mass_kg,
                                  self.mount_frequency_hz, self.mount_damping_ratio)
            out += np.abs(a) * force * np.cos(order * theta + ph + np.angle(a))
        return out

    @classmethod
    def randomized(cls, rng, *, rotor_orders: Sequence[float], rotor_masses_kg: Sequence[float],
                   service_speed_rpm: float,
                   balance_grade_mm_s_range: tuple[float, float] = (1.0, 6.3),
                   misalignment_order: float = 1.0,
                   misalignment_force_n_ranges: Sequence[tuple[float, float]] = (),
                   mount_mass_kg_range: tuple[float, float] = (10.0, 10.0),
                   mount_frequency_hz_range: tuple[float, float] = (5.0, 5.0),
                   mount_damping_range: tuple[float, float] = (0.05, 0.05)
                   ) -> tuple["ShaftExcitation", tuple[float, ...]]:
        """A unit drawn from ranges: ``(excitation, balance grades)``; ``service_speed_rpm``
        is the input shaft's (rotor ``s`` serves at ``rotor_orders[s]`` times it). Draw order: a balance
        grade per rotor (uniform: a rotor balanced to a grade sits anywhere below its limit),
        an unbalance phase per rotor, the misalignment force of each harmonic (log-uniform in
        its range, 0 where the range is [0, 0]), a phase per harmonic, then the mount's
        modal mass (log-uniform), natural frequency and damping ratio (uniform)."""
        gen = _as_rng(rng)
        n = len(_as_1d_floats("rotor_orders", rotor_orders))
        grades = tuple(float(v) for v in gen.uniform(*balance_grade_mm_s_range, size=n))
        ph = tuple(float(v) for v in gen.uniform(0.0, 2.0 * math.pi, size=n))
        forces = tuple(float(math.exp(gen.uniform(math.log(lo), math.log(hi)))) if hi > 0 else 0.0
                       for lo, hi in misalignment_force_n_ranges)
        fph = tuple(float(v) for v in gen.uniform(0.0, 2.0 * math.pi, size=len(forces)))
        lo, hi = mount_mass_kg_range
        mass = float(math.exp(gen.uniform(math.log(lo), math.log(hi))))
        fn = float(gen.uniform(*mount_frequency_hz_range))
        zeta = float(gen.uniform(*mount_damping_range))
        ecc = tuple(cls.eccentricity_from_grade(g, service_speed_rpm * o)
                    for g, o in zip(grades, rotor_orders))
        return cls(tuple(rotor_orders), tuple(rotor_masses_kg), ecc, ph, misalignment_order,
                   forces, fph, mass, fn, zeta), grades

    def add_to(self, x, shaft_angle_rad, shaft_speed_rad_s) -> np.ndarray:
        """``x`` plus :meth:`acceleration` (same shape as ``x``)."""
        x = np.asarray(x, dtype=float)
        theta = np.asarray(shaft_angle_rad, dtype=float)
        if theta.shape != x.shape:
            raise ValueError(f"shaft_angle_rad must have the shape of the signal {x.shape}, got {theta.shape}")
        return x + self.acceleration(theta, shaft_speed_rad_s)


# --------------------------------------------------------------------------------------------
# 7. the chain
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SensorModel:
    """Accelerometer measurement chain: housing transfer → anti-alias/decimate
    → optional shaft-locked tone → optional shaft forces → white noise.

    Fields
    ------
    resonances_hz : housing natural frequencies (Hz), typically 2-6 kHz.
    damping_ratios : one per resonance (or a single value for all), typically 0.02-0.05.
    gains : one per resonance; None → ``1/n_modes`` each (unit low-frequency gain).
    fs_out_hz : rig sample rate; must divide the input rate by an integer.
    snr_db : signal-to-noise ratio of the added white noise; None or inf → no noise.
    seed : used by :meth:`apply` when no ``rng`` is passed (None → fresh entropy).
    form : ``"transmissibility"`` (absolute acceleration, default) or ``"relative"``.
    second_stage : a :class:`ShaftLockedTone` added after decimation, before the noise
        (its level is relative to the recorded first-stage vibration; it reaches the
        sensor by its own path, so it is not passed through this housing); None → none.
    shaft : a :class:`ShaftExcitation` (unbalance and misalignment forces through the
        mount's accelerance) added after decimation and the tone, before the noise; None
        (default) → none: every output is exactly what it was without this field.
    path : a :class:`gearml.signals.transfer.ForcePath` (force-driven housing mode, e.g.
        ``force_path_preset("seed_rig")``) or a :class:`gearml.signals.transfer.ModalForcePath`
        (several such modes summed at the accelerometer) applied to the input FIRST, before the modes
        above; the modes then stand for what lies between the housing and the sensor (the
        accelerometer's mounted resonance, several kHz). None (default) → no force path:
        every output is exactly what it was without this field.

    A resonance above the OUTPUT Nyquist is allowed: the anti-alias filter removes what lies
    above ``fs_out/2``, as it would on a real rig.
    """

    resonances_hz: Sequence[float] = (3500.0,)
    damping_ratios: Sequence[float] = (0.03,)
    gains: Sequence[float] | None = None
    fs_out_hz: float = 10_000.0
    snr_db: float | None = 30.0
    seed: int | None = None
    form: HousingForm = "transmissibility"
    second_stage: ShaftLockedTone | None = None
    path: ForcePath | ModalForcePath | None = None
    shaft: ShaftExcitation | None = None
    _modes: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        fn = _as_1d_floats("resonances_hz", self.resonances_hz)
        zeta = _as_1d_floats("damping_ratios", self.damping_ratios)
        # validate everything except the Nyquist limit, which needs the input rate
        _, fn, zeta, g = _check_modes(None, fn, zeta, self.gains)
        object.__setattr__(self, "resonances_hz", fn)
        object.__setattr__(self, "damping_ratios", zeta)
        object.__setattr__(self, "gains", None if self.gains is None else g)
        object.__setattr__(self, "fs_out_hz", positive_finite("", "fs_out_hz", self.fs_out_hz))
        if self.snr_db is not None:
            s = float(self.snr_db)
            if math.isnan(s) or s == -math.inf:
                raise ValueError(f"snr_db must be finite, +inf or None, got {self.snr_db!r}")
            object.__setattr__(self, "snr_db", s)
        if self.seed is not None and not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"seed must be an int or None, got {self.seed!r}")
        choice("", "form", self.form, _FORMS)
        if self.second_stage is not None and not isinstance(self.second_stage, ShaftLockedTone):
            raise ValueError(f"second_stage must be a ShaftLockedTone or None, got {self.second_stage!r}")
        if self.path is not None and not isinstance(self.path, (ForcePath, ModalForcePath)):
            raise error("SensorModel", "path", self.path, "must be a ForcePath, a ModalForcePath or None")
        if self.shaft is not None and not isinstance(self.shaft, ShaftExcitation):
            raise error("SensorModel", "shaft", self.shaft, "must be a ShaftExcitation or None")
        object.__setattr__(self, "_modes", (fn, zeta, g))

    def validate_input_rate(self, fs_in_hz: float) -> int:
        """Check ``fs_in_hz`` against the model; returns the decimation factor."""
        fs_in = positive_finite("", "fs_in_hz", fs_in_hz)
        for f in self.resonances_hz:
            if f >= fs_in / 2.0:
                raise ValueError(
                    f"resonances_hz entry {f!r} is not below the input Nyquist fs_in_hz/2 = {fs_in / 2.0:g} Hz"
                )
        if self.path is not None and self.path.natural_frequency_hz >= fs_in / 2.0:
            raise error("SensorModel", "path.natural_frequency_hz", self.path.natural_frequency_hz,
                        f"must be below the input Nyquist fs_in_hz/2 = {fs_in / 2.0:g} Hz")
        return decimation_factor(fs_in, self.fs_out_hz)

    def housing(self, accel_m_s2, fs_in_hz: float) -> np.ndarray:
        """Step 1 only: force path (if any), then the housing modes, at the input rate."""
        self.validate_input_rate(fs_in_hz)
        fn, zeta, g = self._modes
        x = accel_m_s2 if self.path is None else self.path.apply(accel_m_s2, fs_in_hz)
        return housing_transfer(x, fs_in_hz, fn, zeta, g, form=self.form)

    def apply(self, accel_m_s2, fs_in_hz: float, rng=None, shaft_angle_rad=None,
              shaft_speed_rad_s=None) -> np.ndarray:
        """Housing transfer at ``fs_in_hz``, decimate to ``fs_out_hz``, add the second-stage
        tone (if any), add noise (in that order).

        ``rng``: Generator or int seed; None → ``np.random.default_rng(self.seed)``.
        ``shaft_angle_rad``: input-shaft angle at the OUTPUT samples (length ``ceil(n / q)``),
        needed only when ``second_stage`` or ``shaft`` is set; ``shaft_speed_rad_s``: the
        input-shaft speed there (scalar or array), needed only when ``shaft`` is set.
        Returns the recorded signal at ``fs_out_hz`` (length ``ceil(n / q)``).
        """
        x = np.asarray(accel_m_s2, dtype=float)
        if x.ndim != 1 or x.size == 0:
            raise ValueError(f"accel_m_s2 must be a non-empty 1-D array, got shape {x.shape}")
        y = self.housing(x, fs_in_hz)
        y = decimate_to_rate(y, fs_in_hz, self.fs_out_hz)
        if self.second_stage is not None:
            if shaft_angle_rad is None:
                raise ValueError("shaft_angle_rad = None: a SensorModel with second_stage needs "
                                 "the input-shaft angle at the output samples")
            y = self.second_stage.add_to(y, shaft_angle_rad)
        if self.shaft is not None:
            if shaft_angle_rad is None or shaft_speed_rad_s is None:
                raise ValueError("shaft_angle_rad / shaft_speed_rad_s = None: a SensorModel with "
                                 "shaft needs the input-shaft angle and speed at the output samples")
            y = self.shaft.add_to(y, shaft_angle_rad, shaft_speed_rad_s)
        if self.snr_db is None or self.snr_db == math.inf:
            return y
        gen = _as_rng(self.seed if rng is None else rng)
        return add_white_noise(y, self.snr_db, gen)

    def tach(self, pinion_angle_rad, pulse_width_s: float = 5e-4, **kwargs) -> np.ndarray:
        """Tach channel at ``fs_out_hz`` from the nominal angle sampled at ``fs_out_hz``."""
        return tach_pulses(pinion_angle_rad, self.fs_out_hz, pulse_width_s, **kwargs)

    @classmethod
    def randomized(
        cls,
        rng,
        *,
        n_modes: int = 2,
        resonance_range_hz: tuple[float, float] = (2000.0, 6000.0),
        damping_range: tuple[float, float] = (0.02, 0.05),
        gain_range: tuple[float, float] = (0.5, 1.5),
        snr_range_db: tuple[float, float] | None = (10.0, 40.0),
        fs_out_hz: float = 10_000.0,
        form: HousingForm = "transmissibility",
    ) -> "SensorModel":
        """Draw a sensor with uniform random resonances, damping, gains and SNR.

        For domain randomisation: vary what is not the fault. Gains are drawn in
        ``gain_range`` and normalised to sum to 1 (unit low-frequency gain for the
        transmissibility form). ``snr_range_db=None`` → no noise. The returned model's
        ``seed`` is drawn from ``rng`` too, so ``apply`` without an rng is reproducible.
        """
        gen = _as_rng(rng)
        if int(n_modes) != n_modes or n_modes < 1:
            raise ValueError(f"n_modes must be an integer >= 1, got {n_modes!r}")
        for name, rr in (("resonance_range_hz", resonance_range_hz), ("damping_range", damping_range),
                         ("gain_range", gain_range)):
            if len(rr) != 2 or not (0.0 < rr[0] <= rr[1]):
                raise ValueError(f"{name} must be (low, high) with 0 < low <= high, got {rr!r}")
        fn = np.sort(gen.uniform(*resonance_range_hz, size=n_modes))
        zeta = gen.uniform(*damping_range, size=n_modes)
        g = gen.uniform(*gain_range, size=n_modes)
        g = g / g.sum()
        snr = None if snr_range_db is None else float(gen.uniform(*snr_range_db))
        seed = int(gen.integers(0, 2**63 - 1))
        return cls(tuple(fn), tuple(zeta), tuple(g), fs_out_hz, snr, seed, form)
