"""Sensor model against closed forms: SDOF housing response, decimation specs, SNR, tach."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sg

from gearml.signals import (
    SensorModel,
    add_white_noise,
    antialias_fir,
    decimate_to_rate,
    decimation_factor,
    housing_mode_sos,
    housing_transfer,
    tach_edges,
    tach_pulses,
)
from gearml.signals.sensor import ShaftLockedTone

_freqz_sos = getattr(sg, "freqz_sos", None) or sg.sosfreqz


def sdof_transmissibility(f, fn, zeta):
    """Rao §3.6: absolute-acceleration transmissibility of a base-excited SDOF."""
    r = np.asarray(f, float) / fn
    return (1 + 2j * zeta * r) / (1 - r**2 + 2j * zeta * r)


def sdof_relative(f, fn, zeta):
    """Rao §3.6: relative acceleration (mass minus base) over base acceleration."""
    r = np.asarray(f, float) / fn
    return r**2 / (1 - r**2 + 2j * zeta * r)


def tone_phasor(y, f, fs, start=0, stop=None):
    """Least-squares complex amplitude A of y ≈ Re(A e^{j2πft}) over samples [start, stop)."""
    n = np.arange(y.size)[start:stop]
    t = n / fs
    basis = np.column_stack([np.cos(2 * np.pi * f * t), -np.sin(2 * np.pi * f * t)])
    (c, s), *_ = np.linalg.lstsq(basis, y[start:stop], rcond=None)
    return c + 1j * s


# --------------------------------------------------------------------------- housing transfer
@pytest.mark.parametrize("fs", [80_000.0, 160_000.0])
@pytest.mark.parametrize("fn,zeta", [(2000.0, 0.02), (4000.0, 0.03), (6000.0, 0.05)])
def test_housing_peak_exact_at_resonance(fs, fn, zeta):
    # Prewarped bilinear: the digital response at f_n equals the analogue one exactly.
    _, h_t = _freqz_sos(housing_mode_sos(fs, fn, zeta, "transmissibility"), worN=[fn], fs=fs)
    _, h_r = _freqz_sos(housing_mode_sos(fs, fn, zeta, "relative"), worN=[fn], fs=fs)
    assert abs(h_t[0]) == pytest.approx(math.sqrt(1 + 4 * zeta**2) / (2 * zeta), rel=1e-9)
    assert abs(h_r[0]) == pytest.approx(1 / (2 * zeta), rel=1e-9)
    # at resonance the relative response is in quadrature: r²/(2jζ) = -j/(2ζ)
    assert h_r[0] == pytest.approx(-1j / (2 * zeta), rel=1e-9)


@pytest.mark.parametrize("form,ref", [("transmissibility", sdof_transmissibility),
                                      ("relative", sdof_relative)])
def test_housing_response_matches_warped_closed_form(form, ref):
    # Away from f_n the bilinear response is the analogue one at r_w = tan(πf/fs)/tan(πf_n/fs).
    fs, fn, zeta = 80_000.0, 3500.0, 0.03
    f = np.array([10.0, 200.0, 1000.0, 3000.0, 3400.0, 3600.0, 5000.0, 9000.0, 20_000.0])
    _, h = _freqz_sos(housing_mode_sos(fs, fn, zeta, form), worN=f, fs=fs)
    fw = fn * np.tan(np.pi * f / fs) / np.tan(np.pi * fn / fs)
    np.testing.assert_allclose(h, ref(fw, fn, zeta), rtol=1e-8, atol=1e-12)
    # and close to the unwarped analogue SDOF below 1.5 f_n (warp < 1 % there)
    lo = f <= 1.5 * fn
    np.testing.assert_allclose(np.abs(h[lo]), np.abs(ref(f[lo], fn, zeta)), rtol=0.03)


def test_housing_low_frequency_gain():
    fs = 80_000.0
    _, h_t = _freqz_sos(housing_mode_sos(fs, 3000, 0.03, "transmissibility"), worN=[0.0, 10.0], fs=fs)
    _, h_r = _freqz_sos(housing_mode_sos(fs, 3000, 0.03, "relative"), worN=[0.0, 10.0], fs=fs)
    assert h_t[0] == pytest.approx(1.0, abs=1e-12)
    assert abs(h_r[0]) < 1e-12
    # r² roll-off, at the warped ratio (bilinear warp makes it ~0.9 % low vs the analogue (10/3000)²)
    r_w = np.tan(np.pi * 10 / fs) / np.tan(np.pi * 3000 / fs)
    assert abs(h_r[1]) == pytest.approx(r_w**2 / abs(1 - r_w**2 + 0.06j * r_w), rel=1e-9)
    assert abs(h_r[1]) == pytest.approx((10 / 3000) ** 2, rel=0.01)


@pytest.mark.parametrize("f_test", [500.0, 2500.0, 3000.0, 4200.0, 4800.0, 9000.0])
def test_housing_transfer_sine_measurement_two_modes(f_test):
    # Steady-state stepped-sine measurement through the public function: complex sum of modes.
    fs, fn, zeta, g = 80_000.0, (3000.0, 4800.0), (0.03, 0.04), (0.7, 0.3)
    t = np.arange(int(0.25 * fs)) / fs
    x = np.sin(2 * np.pi * f_test * t)
    y = housing_transfer(x, fs, fn, zeta, g)
    settle = int(0.1 * fs)  # 1/(ζω_n) ≈ 1.8 ms; 100 ms is > 50 time constants
    measured = tone_phasor(y, f_test, fs, settle) / tone_phasor(x, f_test, fs, settle)
    fw = lambda f_n: f_n * np.tan(np.pi * f_test / fs) / np.tan(np.pi * f_n / fs)  # noqa: E731
    expected = sum(gi * sdof_transmissibility(fw(fi), fi, zi) for fi, zi, gi in zip(fn, zeta, g))
    assert abs(measured) == pytest.approx(abs(expected), rel=1e-4)
    assert np.angle(measured / expected) == pytest.approx(0.0, abs=1e-4)


def test_housing_transfer_default_gains_unit_dc():
    fs = 80_000.0
    y = housing_transfer(np.ones(40_000), fs, (2500.0, 5000.0), 0.03)  # single ζ broadcast
    assert y[-1] == pytest.approx(1.0, rel=1e-6)


def test_housing_transfer_is_causal():
    x = np.zeros(2000)
    x[1000] = 1.0
    y = housing_transfer(x, 80_000.0, 3000.0, 0.03)
    assert np.all(y[:1000] == 0.0) and y[1000] != 0.0


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(resonances_hz=45_000.0, damping_ratios=0.03), "resonances_hz.*45000"),
        (dict(resonances_hz=3000.0, damping_ratios=-0.01), "damping_ratios.*-0.01"),
        (dict(resonances_hz=3000.0, damping_ratios=1.5), "damping_ratios.*1.5"),
        (dict(resonances_hz=(3000.0, 4000.0), damping_ratios=(0.03, 0.03, 0.03)), "damping_ratios"),
        (dict(resonances_hz=(3000.0, 4000.0), damping_ratios=0.03, gains=(1.0,)), "gains"),
    ],
)
def test_housing_transfer_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        housing_transfer(np.zeros(10), 80_000.0, **kwargs)


# --------------------------------------------------------------------------- decimation
@pytest.mark.parametrize("fs_in", [80_000.0, 160_000.0])
def test_antialias_fir_spec(fs_in):
    q = decimation_factor(fs_in, 10_000.0)
    h = antialias_fir(q)
    assert h.size % 2 == 1 and np.allclose(h, h[::-1])  # odd, symmetric → linear phase
    w, H = sg.freqz(h, worN=2**17, fs=fs_in)
    db = 20 * np.log10(np.abs(H) + 1e-300)
    assert np.max(np.abs(db[w <= 4000.0])) < 0.1
    assert np.max(db[w >= 5000.0]) < -60.0


@pytest.mark.parametrize("fs_in", [80_000.0, 160_000.0])
@pytest.mark.parametrize("f_tone", [50.0, 1234.5, 3000.0, 4000.0])
def test_decimate_passband_tone(fs_in, f_tone):
    fs_out = 10_000.0
    t = np.arange(int(1.0 * fs_in)) / fs_in
    x = 2.5 * np.cos(2 * np.pi * f_tone * t + 0.3)
    y = decimate_to_rate(x, fs_in, fs_out)
    assert y.size == math.ceil(x.size / (fs_in / fs_out))
    edge = 200  # skip the zero-padded edges
    a = tone_phasor(y, f_tone, fs_out, edge, -edge)
    assert abs(20 * np.log10(abs(a) / 2.5)) < 0.1
    # zero phase: the output sample n is the tone at time n / fs_out
    assert np.angle(a) == pytest.approx(0.3, abs=1e-3)
    n = np.arange(y.size)[edge:-edge]
    np.testing.assert_allclose(y[edge:-edge], 2.5 * np.cos(2 * np.pi * f_tone * n / fs_out + 0.3),
                               atol=2.5 * 0.012)


@pytest.mark.parametrize("fs_in", [80_000.0, 160_000.0])
@pytest.mark.parametrize("f_tone", [5000.0, 5030.0, 5600.0, 7300.0, 12_100.0, 33_333.0, 35_500.0,
                                    39_900.0, 44_000.0, 75_800.0])
def test_decimate_stopband_tone(fs_in, f_tone):
    if f_tone >= fs_in / 2:
        pytest.skip(f"{f_tone} Hz is above the {fs_in:g} Hz input's Nyquist")
    t = np.arange(int(0.5 * fs_in)) / fs_in
    x = np.sin(2 * np.pi * f_tone * t + 0.7)
    y = decimate_to_rate(x, fs_in, 10_000.0)[200:-200]
    ratio_db = 20 * np.log10(np.sqrt(np.mean(y**2)) / np.sqrt(np.mean(x**2)))
    assert ratio_db < -60.0


def test_decimate_identity_and_errors():
    x = np.arange(5.0)
    assert np.array_equal(decimate_to_rate(x, 10_000.0, 10_000.0), x)
    with pytest.raises(ValueError, match="44100"):
        decimate_to_rate(np.zeros(100), 44_100.0, 10_000.0)
    with pytest.raises(ValueError, match="fs_out_hz"):
        decimate_to_rate(np.zeros(100), 80_000.0, -10.0)
    with pytest.raises(ValueError):
        decimation_factor(10_000.0, 80_000.0)  # upsampling is not decimation


# --------------------------------------------------------------------------- noise
@pytest.mark.parametrize("snr_db", [-5.0, 0.0, 10.0, 30.0, 60.0])
def test_add_white_noise_snr(snr_db):
    t = np.arange(1_000_000) / 10_000.0
    x = 3.0 * np.sin(2 * np.pi * 123.0 * t) + 0.5 * np.sin(2 * np.pi * 1500.0 * t)
    y = add_white_noise(x, snr_db, np.random.default_rng(1))
    noise = y - x
    measured = 10 * np.log10(np.mean(x**2) / np.mean(noise**2))
    assert measured == pytest.approx(snr_db, abs=0.2)
    assert abs(np.mean(noise)) < 5 * np.std(noise) / np.sqrt(noise.size)
    # white: the first autocorrelation lags vanish
    c = np.array([np.dot(noise[: noise.size - k], noise[k:]) for k in range(4)])
    assert np.all(np.abs(c[1:] / c[0]) < 0.01)  # 1/sqrt(N) = 0.001


def test_add_white_noise_none_inf_and_seed():
    x = np.sin(np.arange(1000.0))
    assert np.array_equal(add_white_noise(x, None, 0), x)
    assert np.array_equal(add_white_noise(x, math.inf, 0), x)
    np.testing.assert_array_equal(add_white_noise(x, 10.0, 7), add_white_noise(x, 10.0, 7))
    assert not np.array_equal(add_white_noise(x, 10.0, 7), add_white_noise(x, 10.0, 8))
    with pytest.raises(ValueError, match="snr_db"):
        add_white_noise(x, float("nan"), 0)


# --------------------------------------------------------------------------- tach
def test_tach_constant_speed():
    fs, rpm, n_rev = 10_000.0, 300.0, 15
    f_rot = rpm / 60.0
    t = np.arange(int(n_rev / f_rot * fs)) / fs
    theta = 2 * np.pi * f_rot * t + 0.3  # boundaries fall between samples
    v = tach_pulses(theta, fs, pulse_width_s=1e-3)
    assert v.min() == 0.0 and v.max() == 5.0
    high = v > 2.5
    rising = np.flatnonzero(np.diff(np.concatenate([[False], high]).astype(int)) == 1)
    assert rising.size == n_rev - 1 or rising.size == n_rev
    np.testing.assert_allclose(np.diff(rising), fs / f_rot, atol=1)
    # each pulse is 1 ms = 10 samples wide (at the 2.5 V level)
    assert abs(int(np.sum(high)) - rising.size * 10) <= rising.size
    # the 2.5 V crossing, interpolated between samples, is the true boundary crossing
    lo, hi = rising - 1, rising
    t_cross = (lo + (2.5 - v[lo]) / (v[hi] - v[lo])) / fs
    k = np.round((2 * np.pi * f_rot * t_cross + 0.3) / (2 * np.pi))
    t_true = (2 * np.pi * k - 0.3) / (2 * np.pi * f_rot)
    np.testing.assert_allclose(t_cross, t_true, atol=1e-9)


def test_tach_speed_ramp_matches_closed_form_crossings():
    # f(t) = f0 + a t  →  θ = 2π (f0 t + a t²/2);  θ(t_k) = 2πk  →  t_k = (-f0 + sqrt(f0² + 2ak)) / a
    fs, f0, f1, dur = 10_000.0, 100 / 60, 500 / 60, 6.0
    a = (f1 - f0) / dur
    t = np.arange(int(dur * fs)) / fs
    theta = 2 * np.pi * (f0 * t + 0.5 * a * t**2)
    edges = tach_edges(theta)
    n_rev = f0 * dur + 0.5 * a * dur**2  # 30 revolutions
    k = np.arange(math.floor(n_rev - 1e-9) + 1)
    k = k[(-f0 + np.sqrt(f0**2 + 2 * a * k)) / a < t[-1]]
    t_k = (-f0 + np.sqrt(f0**2 + 2 * a * k)) / a
    assert edges.size == k.size == 30
    np.testing.assert_allclose(edges, np.ceil(t_k * fs), atol=1)
    # spacing ≈ 1 / f_rot at the mid-point of each revolution (exact for a linear ramp to O(a²))
    spacing_s = np.diff(edges) / fs
    t_mid = 0.5 * (t_k[1:] + t_k[:-1])
    np.testing.assert_allclose(spacing_s, 1 / (f0 + a * t_mid), rtol=2e-3, atol=1.5 / fs)
    v = tach_pulses(theta, fs, 5e-4, high_v=3.3)
    high = (v > 1.65).astype(int)
    rising = np.flatnonzero(np.diff(np.concatenate([[0], high])) == 1)
    assert np.all(np.abs(rising - edges) <= 1)


def test_tach_phase_and_errors():
    fs = 10_000.0
    theta = 2 * np.pi * 10.0 * np.arange(10_000) / fs  # 10 rev/s, 1 s
    e = tach_edges(theta, phase_rad=np.pi)
    assert e.size == 10 and e[0] == 500
    with pytest.raises(ValueError, match="non-decreasing"):
        tach_edges(theta[::-1])
    with pytest.raises(ValueError, match="pulse_width_s"):
        tach_pulses(theta, fs, pulse_width_s=0.2)  # revolution is 0.1 s
    with pytest.raises(ValueError, match="pulse_width_s"):
        tach_pulses(theta, fs, pulse_width_s=-1.0)


# --------------------------------------------------------------------------- SensorModel
def test_sensor_model_chain_closed_form():
    fs_in = 160_000.0
    m = SensorModel(resonances_hz=(3500.0,), damping_ratios=(0.03,), snr_db=None)
    t = np.arange(int(0.5 * fs_in)) / fs_in
    f = 1000.0
    y = m.apply(np.sin(2 * np.pi * f * t), fs_in)
    assert y.size == t.size // 16
    fw = 3500.0 * np.tan(np.pi * f / fs_in) / np.tan(np.pi * 3500.0 / fs_in)
    expected = sdof_transmissibility(fw, 3500.0, 0.03)
    a = tone_phasor(y, f, 10_000.0, 1000, -100) / (-1j)  # sin = Re(-j e^{jωt})
    assert abs(a) == pytest.approx(abs(expected), rel=2e-3)  # FIR passband ripple < 0.003 dB
    assert np.angle(a / expected) == pytest.approx(0.0, abs=2e-3)


def test_sensor_model_noise_after_decimation_and_seed():
    fs_in = 80_000.0
    t = np.arange(int(2.0 * fs_in)) / fs_in
    x = np.sin(2 * np.pi * 700.0 * t)
    clean = SensorModel(snr_db=None).apply(x, fs_in)
    m = SensorModel(snr_db=20.0, seed=3)
    y1, y2 = m.apply(x, fs_in), m.apply(x, fs_in)
    np.testing.assert_array_equal(y1, y2)  # seed → reproducible
    assert not np.array_equal(y1, m.apply(x, fs_in, rng=np.random.default_rng(4)))
    # noise is white at the OUTPUT rate, so the SNR is measured after decimation
    snr = 10 * np.log10(np.mean(clean**2) / np.mean((y1 - clean) ** 2))
    assert snr == pytest.approx(20.0, abs=0.2)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(damping_ratios=(-0.02,)), "damping_ratios.*-0.02"),
        (dict(resonances_hz=(3000.0, 4000.0), damping_ratios=(0.02, 0.03, 0.04)), "damping_ratios"),
        (dict(resonances_hz=(-3000.0,)), "resonances_hz.*-3000"),
        (dict(fs_out_hz=0.0), "fs_out_hz.*0.0"),
        (dict(snr_db=float("nan")), "snr_db"),
        (dict(gains=(1.0, 2.0)), "gains"),
        (dict(form="bogus"), "form.*bogus"),
    ],
)
def test_sensor_model_field_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensorModel(**kwargs)


def test_sensor_model_input_rate_validation():
    x = np.zeros(1000)
    with pytest.raises(ValueError, match="resonances_hz.*6000.*Nyquist"):
        SensorModel(resonances_hz=(6000.0,), fs_out_hz=5000.0).apply(x, 10_000.0)
    with pytest.raises(ValueError, match="fs_out_hz.*10000"):
        SensorModel().apply(x, 44_100.0)


def test_sensor_model_randomized_ranges():
    rng = np.random.default_rng(0)
    for _ in range(20):
        m = SensorModel.randomized(rng, n_modes=2)
        assert all(2000 <= f <= 6000 for f in m.resonances_hz)
        assert all(0.02 <= z <= 0.05 for z in m.damping_ratios)
        assert sum(m.gains) == pytest.approx(1.0)
        assert 10 <= m.snr_db <= 40
    a = SensorModel.randomized(np.random.default_rng(5))
    b = SensorModel.randomized(np.random.default_rng(5))
    assert a == b


# --------------------------------------------------------------------------- second-stage tone
def test_shaft_locked_tone_level_lines_and_am_sidebands():
    # 50 revolutions at 256 samples/rev: 19.2 and 0.3 orders are whole numbers of cycles
    # (960 and 15), so the DFT of an angle-sampled record puts each line on one bin.
    spr, revs = 256, 50
    theta = 2 * np.pi * np.arange(spr * revs) / spr
    x = np.random.default_rng(0).normal(0.0, 2.0, theta.size) + 3.0  # mean is removed
    tone = ShaftLockedTone(0.05, 19.2, (1.0, 0.5, 0.25), (0.3, 1.0, 2.0), 0.3, 0.2, 0.7)
    d = tone.add_to(x, theta) - x
    assert np.sqrt(np.mean(d**2)) == pytest.approx(0.05 * np.std(x), rel=1e-12)
    amp = np.abs(np.fft.rfft(d)) / (d.size / 2)
    # closed form: mean square of w = (1 + m²/2) Σ g²/2 (all lines distinct)
    scale = 0.05 * np.std(x) / np.sqrt((1 + 0.2**2 / 2) * (1 + 0.25 + 0.0625) / 2)
    for h, g in enumerate((1.0, 0.5, 0.25), start=1):
        k = int(round(19.2 * h * revs))
        assert amp[k] == pytest.approx(scale * g, rel=1e-9)
        assert amp[k - 15] == pytest.approx(scale * g * 0.2 / 2, rel=1e-9)  # AM sidebands
        assert amp[k + 15] == pytest.approx(scale * g * 0.2 / 2, rel=1e-9)
    lines = {int(round(19.2 * h * revs)) + s for h in (1, 2, 3) for s in (-15, 0, 15)}
    rest = np.delete(amp, sorted(lines))
    assert rest.max() < 1e-12 * amp.max()


def test_shaft_locked_tone_validation_and_randomized_ranges():
    for kw, match in [(dict(amplitude_ratio=-0.1), "amplitude_ratio"),
                      (dict(amplitude_ratio=0.1, order=0.0), "order"),
                      (dict(amplitude_ratio=0.1, harmonic_weights=(0.0, 0.0)), "harmonic_weights"),
                      (dict(amplitude_ratio=0.1, harmonic_weights=(1.0, 1.0), phases_rad=(0.0,)),
                       "phases_rad"),
                      (dict(amplitude_ratio=0.1, am_depth=1.0), "am_depth")]:
        with pytest.raises(ValueError, match=match):
            ShaftLockedTone(**kw)
    rng = np.random.default_rng(1)
    for _ in range(20):
        t = ShaftLockedTone.randomized(rng, amplitude_ratio_range=(0.01, 0.1), n_harmonics=3)
        assert 0.01 <= t.amplitude_ratio <= 0.1 and len(t.harmonic_weights) == 3
        assert all(0.1 <= g <= 1.0 for g in t.harmonic_weights) and 0 <= t.am_depth <= 0.3
        assert all(0 <= p < 2 * np.pi for p in t.phases_rad) and t.order == 19.2
    assert ShaftLockedTone.randomized(5) == ShaftLockedTone.randomized(5)
    with pytest.raises(ValueError, match="shaft_angle_rad"):
        t.add_to(np.zeros(10), np.zeros(9))


def test_sensor_model_second_stage_needs_the_angle_and_zero_level_is_bit_identical():
    fs_in = 80_000.0
    x = np.sin(2 * np.pi * 700.0 * np.arange(int(0.5 * fs_in)) / fs_in)
    n_out = x.size // 8
    theta = 2 * np.pi * 30.0 * np.arange(n_out) / 10_000.0
    with pytest.raises(ValueError, match="shaft_angle_rad"):
        SensorModel(second_stage=ShaftLockedTone(0.05)).apply(x, fs_in)
    plain = SensorModel(snr_db=20.0, seed=3)
    assert plain.second_stage is None  # off by default
    silent = SensorModel(snr_db=20.0, seed=3, second_stage=ShaftLockedTone(0.0))
    np.testing.assert_array_equal(plain.apply(x, fs_in), silent.apply(x, fs_in, shaft_angle_rad=theta))
    with pytest.raises(ValueError, match="second_stage"):
        SensorModel(second_stage=0.05)
