"""TSA and gear condition metrics against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearml.features.tsa import (
    envelope_spectrum,
    fm4,
    gear_condition_metrics,
    m6a,
    m8a,
    na4,
    rev_times_from_rpm,
    time_synchronous_average,
    tsa_signals,
)
from gearml.signals.sensor import tach_pulses

FS = 10_000.0
Z = 19


def periodic(theta):
    """A pinion-locked waveform: mesh order, its 2nd harmonic, a shaft order."""
    return np.sin(Z * theta) + 0.5 * np.sin(2 * Z * theta + 0.3) + 0.2 * np.sin(3 * theta)


# --------------------------------------------------------------------------------------------
# TSA
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_revs", [10, 40])
def test_tsa_reduces_noise_power_by_number_of_averages(n_revs):
    period_s = 0.2  # 300 rpm: exactly 2000 samples per revolution
    n = int(n_revs * period_s * FS) + 1
    theta = 2 * np.pi * np.arange(n) / FS / period_s
    sigma = 0.5
    rng = np.random.default_rng(n_revs)
    x = periodic(theta) + sigma * rng.standard_normal(n)
    res = time_synchronous_average(x, FS, rev_times_s=np.arange(n_revs + 1) * period_s)
    assert res.n_averages == n_revs and res.samples_per_rev == 2000
    noise_power = np.var(res.tsa - periodic(res.angle_rad))
    assert noise_power == pytest.approx(sigma**2 / n_revs, rel=0.15)
    # each single revolution keeps the full noise power
    assert np.var(res.revolutions[0] - periodic(res.angle_rad)) == pytest.approx(sigma**2, rel=0.15)


def test_tsa_from_tach_through_speed_ramp():
    t = np.arange(int(3 * FS)) / FS
    r0, r1 = 300.0, 600.0
    theta = 2 * np.pi * (r0 / 60 * t + 0.5 * (r1 - r0) / 60 / 3 * t**2)
    x = periodic(theta)
    res = time_synchronous_average(x, FS, tach_v=tach_pulses(theta, FS))
    assert res.n_averages == math.floor(theta[-1] / (2 * np.pi)) - 1  # edge at t=0 is not located
    np.testing.assert_allclose(res.tsa, periodic(res.angle_rad), atol=0.03)  # tach jitter ≤ ½ sample
    # exact revolution marks remove the jitter
    marks = rev_times_from_rpm(r0 + (r1 - r0) * t / 3, FS)
    exact = time_synchronous_average(x, FS, rev_times_s=marks, samples_per_rev=1024)
    np.testing.assert_allclose(exact.tsa, periodic(exact.angle_rad), atol=2e-3)
    # constant speed per revolution (MATLAB tsa) smears the mesh order on a ramp
    lin = time_synchronous_average(x, FS, rev_times_s=marks, samples_per_rev=1024, angle_interp="linear")
    assert np.max(np.abs(lin.tsa - periodic(lin.angle_rad))) > 0.3


def test_tsa_of_wheel_with_tach_on_pinion():
    z1, z2 = 19, 48
    n = int(12 * FS)
    t = np.arange(n) / FS
    theta_p = 2 * np.pi * (500 / 60) * t  # 100 pinion revolutions
    theta_w = theta_p * z1 / z2
    x = 0.8 * np.sin(3 * theta_w + 0.5) + np.sin(theta_p)  # a wheel order and a pinion order
    marks = np.arange(0, 12, 0.12)
    res = time_synchronous_average(x, FS, rev_times_s=marks, shaft_ratio=z1 / z2)
    assert res.n_averages == math.floor(99 * z1 / z2)
    phi = res.angle_rad
    resid = res.tsa - 0.8 * np.sin(3 * phi + 0.5)
    # the pinion order (48/19 = 2.53 wheel orders) is not synchronous and averages down
    assert np.max(np.abs(resid)) < 0.1
    assert np.max(np.abs(np.sin(phi * z2 / z1))) > 0.99  # ... though it is as large as the wheel order


def test_rev_times_from_rpm_constant():
    marks = rev_times_from_rpm(300.0, FS, 20_001)
    np.testing.assert_allclose(marks, np.arange(11) * 0.2, atol=1e-12)


# --------------------------------------------------------------------------------------------
# regular / residual / difference
# --------------------------------------------------------------------------------------------
def test_tsa_signals_exact_decomposition():
    n = 1024
    a = 2 * np.pi * np.arange(n) / n
    mesh = np.sin(Z * a) + 0.4 * np.cos(2 * Z * a)
    shaft = 0.3 * np.sin(a) + 0.2 * np.sin(3 * a)
    sb = 0.1 * np.sin((Z - 1) * a) + 0.1 * np.sin((2 * Z + 1) * a)
    other = 0.05 * np.sin(7 * a) + 0.02 * np.sin((Z + 2) * a)
    s = tsa_signals(2.0 + mesh + shaft + sb + other, Z)
    np.testing.assert_allclose(s.regular, mesh + shaft, atol=1e-12)
    np.testing.assert_allclose(s.residual, sb + other, atol=1e-12)
    np.testing.assert_allclose(s.difference, other, atol=1e-12)
    s2 = tsa_signals(2.0 + mesh + shaft + sb + other, Z, n_sidebands=2)
    np.testing.assert_allclose(s2.difference, 0.05 * np.sin(7 * a), atol=1e-12)


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def test_moments_of_gaussian_noise():
    g = np.random.default_rng(0).standard_normal(2**17)
    assert fm4(g) == pytest.approx(3.0, abs=0.3)
    assert m6a(g) == pytest.approx(15.0, rel=0.15)
    assert m8a(g) == pytest.approx(105.0, rel=0.35)


def test_fm4_gaussian_then_once_per_rev_impulse():
    n = 8192
    a = 2 * np.pi * np.arange(n) / n
    rng = np.random.default_rng(1)
    noise = 0.05 * rng.standard_normal(n)
    healthy = np.sin(Z * a) + 0.3 * np.sin(2 * Z * a) + noise
    m_h = gear_condition_metrics(healthy, Z)
    assert m_h["fm4"] == pytest.approx(3.0, abs=0.3)
    assert m_h["na4"] == pytest.approx(3.0, abs=0.3)  # Gaussian residual, single recording
    pitted = healthy.copy()
    pitted[1000:1008] += 1.0  # one short impulse per revolution
    m_p = gear_condition_metrics(pitted, Z)
    assert m_p["fm4"] > 10.0 and m_p["na4"] > 10.0
    assert m_p["m6a"] > 5 * m_h["m6a"]
    # NA4 against the healthy run variance grows further
    ref = m_h["residual_variance"]
    assert gear_condition_metrics(pitted, Z, reference_residual_variance=ref)["na4"] > m_p["na4"]


def test_closed_form_metrics():
    n = 2048
    a = 2 * np.pi * np.arange(n) / n
    A = 2.0
    m = gear_condition_metrics(A * np.sin(Z * a), Z)
    assert m["fm0"] == pytest.approx(2.0, rel=1e-9)  # PP = 2A over Σ P = A
    assert m["rms"] == pytest.approx(A / math.sqrt(2), rel=1e-9)
    assert m["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-6)
    assert m["kurtosis"] == pytest.approx(1.5, rel=1e-9)
    assert m["skewness"] == pytest.approx(0.0, abs=1e-9)
    assert m["mesh1_amplitude"] == pytest.approx(A, rel=1e-12)
    # energy ratio: difference = B sin(7a) (not a shaft, mesh or sideband order)
    B = 0.3
    m = gear_condition_metrics(A * np.sin(Z * a) + B * np.sin(7 * a), Z)
    assert m["energy_ratio"] == pytest.approx(B / A, rel=1e-9)
    # SER and sideband level: A_Z = 1, A_{Z±1} = 0.1, A_{Z±2} = 0.05
    y = np.sin(Z * a) + sum(c * np.sin((Z + s) * a) for s, c in ((1, .1), (-1, .1), (2, .05), (-2, .05)))
    m = gear_condition_metrics(y, Z)
    assert m["ser"] == pytest.approx(0.3, rel=1e-9)
    assert m["mesh1_sb_minus1"] == pytest.approx(0.1, rel=1e-9)
    assert m["mesh1_sideband_level_db"] == pytest.approx(20 * math.log10(0.2), rel=1e-9)
    # NB4: envelope of an AM mesh tone is 1 + mu cos(a), a sinusoid: kurtosis 1.5
    m = gear_condition_metrics((1 + 0.5 * np.cos(a)) * np.sin(Z * a), Z)
    assert m["nb4"] == pytest.approx(1.5, rel=1e-6)


def test_na4_reference_variance():
    a = 2 * np.pi * np.arange(1000) / 1000
    r = 0.4 * np.sin(5 * a)
    assert na4(r) == pytest.approx(1.5, rel=1e-9)
    assert na4(r, reference_variance=2 * 0.4**2 / 2) == pytest.approx(1.5 / 4, rel=1e-9)


def test_envelope_spectrum_of_am_signal():
    n = 10_000
    t = np.arange(n) / FS
    x = (1 + 0.5 * np.cos(2 * np.pi * 10 * t)) * np.cos(2 * np.pi * 1000 * t)
    x = x + 0.7 * np.sin(2 * np.pi * 3000 * t)  # outside the band: ignored
    f, E = envelope_spectrum(x, FS, band_hz=(900, 1100))
    k = np.argmax(E)
    assert f[k] == pytest.approx(10.0)
    assert E[k] == pytest.approx(0.5, rel=1e-6)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: time_synchronous_average(np.ones(5000), FS, rev_times_s=[0.1]), "at least 2"),
        (lambda: time_synchronous_average(np.ones(5000), FS, rev_times_s=[0.1, 0.05]), "increasing"),
        (lambda: time_synchronous_average(np.ones(5000), FS, rev_times_s=[0.1, 0.9]), "within the recording"),
        (lambda: time_synchronous_average(np.ones(5000), FS), "exactly one"),
        (lambda: time_synchronous_average(np.ones(5000), 0.0, rev_times_s=[0.0, 0.1]), "fs_hz"),
        (lambda: time_synchronous_average(np.r_[np.ones(5000), np.inf], FS, rev_times_s=[0, .1]), "finite"),
        (lambda: time_synchronous_average(np.ones(5000), FS, rev_times_s=[0, .1], shaft_ratio=0.2),
         "whole revolution"),
        (lambda: time_synchronous_average(np.ones(5000), FS, tach_v=np.zeros(5000)), "constant"),
        (lambda: gear_condition_metrics(np.ones(30), 19), "teeth"),
        (lambda: tsa_signals(np.ones(64), 0), "teeth"),
        (lambda: envelope_spectrum(np.ones(100), FS, band_hz=(100, 9000)), "band_hz"),
    ],
)
def test_invalid_arguments_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_tooth_energy_ratio_localises_a_single_tooth_fault():
    # A TSA of Z = 19 mesh cycles plus a burst confined to one tooth sector: the residual
    # energy of that sector dominates (ratio >> 1); without the burst all sectors match.
    from gearml.features.tsa import gear_condition_metrics
    z, n = 19, 19 * 64
    a = 2 * np.pi * np.arange(n) / n
    healthy = np.sin(z * a) + 0.2 * np.sin(2 * z * a)
    rng = np.random.default_rng(0)
    noise = 0.01 * rng.standard_normal(n)
    burst = np.zeros(n)
    burst[5 * 64 + 10:5 * 64 + 40] = 0.3 * np.sin(np.arange(30) * 2.1)
    m0 = gear_condition_metrics(healthy + noise, z)
    m1 = gear_condition_metrics(healthy + noise + burst, z)
    assert m0["tooth_energy_max_ratio"] < 3.0
    assert m1["tooth_energy_max_ratio"] > 20 * m0["tooth_energy_max_ratio"]
    assert m1["tooth_energy_cv"] > 3 * m0["tooth_energy_cv"]


# --------------------------------------------------------------------------------------------
# noise-normalised sector statistics and encoder-grade angle marks
# --------------------------------------------------------------------------------------------
def _revolutions(n_revs, spr, extra=None, sigma=0.3, seed=0):
    a = 2 * np.pi * np.arange(spr) / spr
    rng = np.random.default_rng(seed)
    clean = np.sin(Z * a) + 0.4 * np.sin(2 * Z * a + 0.2) + (0 if extra is None else extra)
    revs = clean + sigma * rng.standard_normal((n_revs, spr))
    from gearml.features.tsa import TSAResult
    return TSAResult(revs.mean(0), a, n_revs, spr, np.arange(n_revs + 1.0), revs)


def test_sector_statistics_are_noise_calibrated_and_localise_a_tooth():
    from gearml.features.tsa import tooth_sector_statistics
    spr = Z * 64
    # healthy: mesh harmonics + noise only -> z-scores of order 1 at any noise level
    for sigma in (0.05, 0.3, 2.0):
        h = tooth_sector_statistics(_revolutions(40, spr, sigma=sigma, seed=1), Z)
        assert abs(h["nonmesh_z"]) < 4 and h["sector_z_max"] < 5 and h["sector_band_z_max"] < 5
        # noise power in the average: sigma² / 40 per sample against the TSA's 0.58 + sigma²/40
        expect = 10 * math.log10((sigma**2 / 40) / (0.5 + 0.08 + sigma**2 / 40))
        assert h["noise_db"] == pytest.approx(expect, abs=0.5)
    # a transient confined to one tooth sector, half the per-sample noise of one revolution
    burst = np.zeros(spr)
    burst[7 * 64 + 5:7 * 64 + 45] = 0.15 * np.sin(np.arange(40) * 1.3)
    f = tooth_sector_statistics(_revolutions(40, spr, burst, sigma=0.3, seed=1), Z)
    # burst energy 40 * 0.15**2 / 2 = 0.45 against sector noise energy 64 * 0.09 / 40 with
    # standard deviation sqrt(2 * 64) * 0.09 / 40 = 0.025: z ~ 18
    assert 10 < f["sector_z_max"] < 30
    # nonmesh_z weights orders by the mesh-harmonic (transfer) shape: a tooth whose mesh
    # tone is 30 % weaker puts its energy beside the mesh orders, where the weight is high
    a = 2 * np.pi * np.arange(spr) / spr
    gate = np.zeros(spr)
    gate[7 * 64:8 * 64] = 1.0
    weak = -0.3 * gate * np.sin(Z * a)
    g = tooth_sector_statistics(_revolutions(40, spr, weak, sigma=0.3, seed=1), Z)
    assert g["nonmesh_z"] > 10 and g["sector_band_z_max"] > 10
    # fewer than 2 revolutions: no noise estimate
    one = _revolutions(1, spr)
    assert all(math.isnan(v) for v in tooth_sector_statistics(one, Z).values())


def test_encoder_marks_follow_a_speed_wobble_that_tach_marks_smear():
    from gearml.features.tsa import angle_marks_from_rpm
    n = int(4 * FS)
    t = np.arange(n) / FS
    # 300 rpm with a 2 % wobble at 13 Hz (several cycles per revolution)
    rpm = 300.0 * (1 + 0.02 * np.sin(2 * np.pi * 13.0 * t))
    theta = 2 * np.pi / 60 * np.concatenate([[0.0], np.cumsum((rpm[1:] + rpm[:-1]) / 2 / FS)])
    x = np.sin(36 * Z * theta)          # the 36th mesh harmonic (3.4 kHz), unit amplitude
    marks_tach = rev_times_from_rpm(rpm, FS)
    marks_enc = angle_marks_from_rpm(rpm, FS, 64)
    np.testing.assert_allclose(marks_enc[::64], marks_tach, atol=1e-9)
    tach = time_synchronous_average(x, FS, rev_times_s=marks_tach)
    enc = time_synchronous_average(x, FS, rev_times_s=marks_enc, pulses_per_rev=64)
    assert enc.n_averages == tach.n_averages
    amp = lambda r: 2 * abs(np.fft.rfft(r.tsa)[36 * Z]) / r.samples_per_rev  # noqa: E731
    assert amp(enc) == pytest.approx(1.0, abs=0.01)
    assert amp(tach) < 0.5          # smeared between once-per-rev marks (0.06 measured)
    # marks counted from a given start time (a tach edge): the first one is at that time
    m = angle_marks_from_rpm(rpm, FS, 64, start_time_s=0.1234)
    assert m[0] == pytest.approx(0.1234, abs=1e-9)
    np.testing.assert_allclose(np.diff(m[:10]), 60 / (300 * 64), rtol=0.03)


def test_tsa_residual_image_is_noise_referenced_and_shows_the_faulty_tooth():
    from gearml.features.tsa import tsa_residual_image
    spr = Z * 64
    h = tsa_residual_image(_revolutions(40, spr, sigma=0.3, seed=2), Z, n_freq=32, n_time=38)
    assert h.shape == (32, 38) and h.dtype == np.float32
    # whitened noise only: the median cell is 0 dB and nothing stands far above it
    assert np.median(h) == pytest.approx(0.0, abs=1e-6) and h.max() < 12.0
    a = 2 * np.pi * np.arange(spr) / spr
    gate = np.zeros(spr)
    gate[7 * 64:8 * 64] = 1.0
    f = tsa_residual_image(_revolutions(40, spr, -0.3 * gate * np.sin(Z * a), sigma=0.3, seed=2), Z,
                           n_freq=32, n_time=38)
    # tooth 7 of 19 spans columns 14-15 of 38: the brightest column is there
    col = int(np.argmax(f.max(axis=0)))
    assert 13 <= col <= 16 and f.max() > h.max() + 10
    # no noise estimate (one revolution): zeros, not an error
    assert not tsa_residual_image(_revolutions(1, spr), Z, n_freq=8, n_time=8).any()


def test_white_orders_is_the_residual_in_noise_units_whatever_the_scaling():
    """white_orders: Y_k / sqrt(N_k) on the non-mesh orders and 0 at order 0, the mesh orders
    and Nyquist; the same from residual_spectrum's scaled spectrum (rfft / spr, noise / spr²)
    as whitened_residual's, and noise-like (unit mean power) for a healthy perfect gear."""
    from gearml.features.tsa import residual_spectrum, white_orders, whitened_residual
    spr = Z * 64
    tsa = _revolutions(40, spr, sigma=0.3, seed=4)
    spec = residual_spectrum(tsa, Z)
    w = white_orders(spec.spectrum, spec.noise, spec.nonmesh)
    np.testing.assert_allclose(w, whitened_residual(tsa, Z).white, rtol=1e-12, atol=1e-12)
    k = np.arange(w.size)
    assert np.all(w[(k == 0) | (k % Z == 0) | (k == spr // 2)] == 0)
    assert np.mean(np.abs(w[spec.nonmesh]) ** 2) == pytest.approx(1.0, rel=0.1)
    np.testing.assert_allclose(white_orders(7.0 * spec.spectrum, 49.0 * spec.noise, spec.nonmesh), w, rtol=1e-12)
