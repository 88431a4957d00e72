"""ShaftExcitation (sensor.shaft): closed forms of the unbalance / misalignment lines."""

import math

import numpy as np
import pytest

from gearml.signals.sensor import SensorModel, ShaftExcitation, mount_accelerance

FS = 10_000.0


def _line_amplitude(x, cycles_per_sample):
    """Amplitude of a tone at an exact bin (integer cycles over the record)."""
    X = np.fft.rfft(x)
    k = int(round(cycles_per_sample * x.size))
    return 2.0 * abs(X[k]) / x.size, np.angle(X[k])


def _record(rpm, n=20_000):
    w = rpm * math.pi / 30.0
    t = np.arange(n) / FS
    return w * t, np.full(n, w), w


def test_mount_accelerance_closed_forms():
    m, fn, z = 2.0, 5.0, 0.05
    assert abs(mount_accelerance(fn, m, fn, z)) == pytest.approx(1.0 / (2 * z * m), rel=1e-12)
    assert abs(mount_accelerance(1e4, m, fn, z) - 1.0 / m) < 1e-4 / m   # mass line


def test_unbalance_line_is_m_e_omega2_through_the_accelerance():
    m, e = 1.3, 20e-6
    exc = ShaftExcitation((1.0,), (m,), (e,), (0.7,), mount_mass_kg=1.5,
                          mount_frequency_hz=5.0, mount_damping_ratio=0.05)
    theta, w, w0 = _record(1800.0)                     # 30 Hz: 6000 samples over 20000
    a = exc.acceleration(theta, w)
    amp, ph = _line_amplitude(a, 30.0 / FS)
    A = mount_accelerance(30.0, 1.5, 5.0, 0.05)
    assert amp == pytest.approx(m * e * w0**2 * abs(A), rel=1e-9)
    assert np.angle(np.exp(1j * (ph - 0.7 - np.angle(A)))) == pytest.approx(0.0, abs=1e-9)


def test_unbalance_scales_with_speed_squared_and_grade_gives_m_G_omega():
    e = ShaftExcitation.eccentricity_from_grade(6.3, 1800.0)
    assert e * (1800 * math.pi / 30) == pytest.approx(6.3e-3, rel=1e-12)   # G = e Omega
    exc = ShaftExcitation((1.0,), (1.0,), (e,), mount_mass_kg=1.0, mount_frequency_hz=1e-3,
                          mount_damping_ratio=0.05)                       # mass line: A = 1/m
    amps = {}
    for rpm in (900.0, 1800.0):
        theta, w, w0 = _record(rpm)
        amps[rpm] = _line_amplitude(exc.acceleration(theta, w), rpm / 60.0 / FS)[0]
    assert amps[1800.0] == pytest.approx(1.0 * 6.3e-3 * (1800 * math.pi / 30), rel=1e-6)
    assert amps[1800.0] / amps[900.0] == pytest.approx(4.0, rel=1e-6)


def test_lines_sit_exactly_at_their_shaft_orders():
    """Order spectrum (one bin per order over whole input revolutions): all energy in the
    bins of the rotor orders and misalignment harmonics, none between."""
    exc = ShaftExcitation((1.0, 0.4), (1.0, 2.0), (30e-6, 10e-6), (0.1, 0.2), 1.0, (0.5, 2.0, 10.0),
                          (0.3, 0.4, 0.5), mount_mass_kg=1.0, mount_frequency_hz=4.0,
                          mount_damping_ratio=0.07)
    spr, n_rev = 400, 50                               # 1500 rpm at 10 kHz: 400 samples/rev
    theta = 2 * math.pi * np.arange(spr * n_rev) / spr
    a = exc.acceleration(theta, np.full(theta.size, 1500 * math.pi / 30))
    X = np.abs(np.fft.rfft(a)) / a.size                # bin k = order k / n_rev
    orders = np.arange(X.size) / n_rev
    expect = {1.0, 0.4, 2.0, 3.0}
    on = np.isin(np.round(orders, 6), list(expect))
    assert X[on].min() > 1e-3 and X[~on].max() < 1e-9 * X.max()


def test_off_is_bit_identical_and_on_adds_the_lines():
    rng = np.random.default_rng(0)
    x = rng.normal(size=32_000)
    theta = 2 * math.pi * 30.0 * np.arange(2000) / FS
    base = SensorModel(snr_db=20.0, seed=3)
    y0 = base.apply(x, 160_000.0)
    y1 = SensorModel(snr_db=20.0, seed=3, shaft=None).apply(x, 160_000.0, shaft_angle_rad=theta,
                                                            shaft_speed_rad_s=2 * math.pi * 30)
    assert np.array_equal(y0, y1)
    exc = ShaftExcitation((1.0,), (1.0,), (30e-6,), mount_mass_kg=1.0, mount_frequency_hz=4.0,
                          mount_damping_ratio=0.05)
    quiet = SensorModel(snr_db=None)
    y2 = SensorModel(snr_db=None, shaft=exc).apply(x, 160_000.0, shaft_angle_rad=theta,
                                                   shaft_speed_rad_s=2 * math.pi * 30)
    np.testing.assert_allclose(y2 - quiet.apply(x, 160_000.0),
                               exc.acceleration(theta, 2 * math.pi * 30), atol=1e-12)
    with pytest.raises(ValueError, match="shaft"):
        SensorModel(snr_db=None, shaft=exc).apply(x, 160_000.0)


def test_randomized_draws_in_ranges_and_grade_per_rotor_service_speed():
    exc, grades = ShaftExcitation.randomized(
        np.random.default_rng(1), rotor_orders=(1.0, 0.4), rotor_masses_kg=(1.0, 2.0),
        service_speed_rpm=1800.0, balance_grade_mm_s_range=(1.0, 6.3),
        misalignment_force_n_ranges=[(0.2, 0.8), (0.0, 0.0), (8.0, 35.0)],
        mount_mass_kg_range=(0.7, 2.0), mount_frequency_hz_range=(3.0, 6.0),
        mount_damping_range=(0.05, 0.1))
    assert all(1.0 <= g <= 6.3 for g in grades)
    for g, o, e in zip(grades, (1.0, 0.4), exc.eccentricities_m):
        assert e * 1800 * o * math.pi / 30 == pytest.approx(g * 1e-3, rel=1e-12)
    f = exc.misalignment_forces_n
    assert 0.2 <= f[0] <= 0.8 and f[1] == 0.0 and 8.0 <= f[2] <= 35.0
    assert 0.7 <= exc.mount_mass_kg <= 2.0 and 3.0 <= exc.mount_frequency_hz <= 6.0
