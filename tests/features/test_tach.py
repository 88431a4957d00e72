"""rpm_from_tach against the exact speed of constant and ramping runs (sensor tach convention)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearml.features.tach import rpm_from_tach, tach_edge_times
from gearml.signals.sensor import tach_pulses

FS = 10_000.0


def run(r0, r1, duration_s, phase_rad=0.3):
    t = np.arange(int(round(duration_s * FS))) / FS
    rpm = r0 + (r1 - r0) * t / duration_s
    theta = phase_rad + 2 * np.pi * (r0 / 60 * t + 0.5 * (r1 - r0) / 60 / duration_s * t**2)
    return t, rpm, theta


def true_rev_times(r0, r1, duration_s, theta, phase_rad=0.3):
    """Closed-form times where θ(t) = 2πk (roots of the quadratic angle)."""
    a = 0.5 * (r1 - r0) / 60 / duration_s
    b = r0 / 60
    ks = np.arange(math.ceil(theta[0] / (2 * np.pi)), math.floor(theta[-1] / (2 * np.pi)) + 1)
    c = phase_rad / (2 * np.pi) - ks
    if a == 0:
        return -c / b
    return (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)


@pytest.mark.parametrize("rpm0", [317.0, 100.0, 523.7])
def test_constant_speed_within_0p1_percent(rpm0):
    t, rpm, theta = run(rpm0, rpm0, 3.0)
    v = tach_pulses(theta, FS)
    for fit in ("smooth", "linear"):
        res = rpm_from_tach(v, FS, fit=fit)
        np.testing.assert_allclose(res.rpm, rpm0, rtol=1e-3)
    assert res.time_s.shape == t.shape


@pytest.mark.parametrize("r0,r1", [(100.0, 500.0), (500.0, 150.0)])
def test_ramp_within_0p1_percent_everywhere(r0, r1):
    t, rpm, theta = run(r0, r1, 2.0)
    res = rpm_from_tach(tach_pulses(theta, FS), FS)
    np.testing.assert_allclose(res.rpm, rpm, rtol=1e-3)


def test_edges_sub_sample_unbiased():
    t, rpm, theta = run(230.0, 470.0, 4.0)
    te = tach_edge_times(tach_pulses(theta, FS), FS)
    truth = true_rev_times(230.0, 470.0, 4.0, theta)
    truth = truth[truth > 0]  # an edge exactly at sample 0 cannot be located
    assert te.size == truth.size
    err = (te - truth) * FS
    assert np.max(np.abs(err)) <= 0.5 + 1e-9  # true crossing lies within half a sample
    assert abs(np.mean(err)) < 0.25


def test_noisy_tach_with_hysteresis():
    t, rpm, theta = run(300.0, 450.0, 2.0)
    v = tach_pulses(theta, FS, pulse_width_s=2e-3)
    v = v + np.random.default_rng(0).normal(0, 0.3, v.size)
    res = rpm_from_tach(v, FS, hysteresis_v=2.0)
    assert res.edge_times_s.size == true_rev_times(300.0, 450.0, 2.0, theta).size
    np.testing.assert_allclose(res.rpm, rpm, rtol=2e-3)


def test_pulses_per_rev():
    t, rpm, theta = run(200.0, 260.0, 2.0)
    v = tach_pulses(4 * theta, FS)  # 4 marks per revolution
    res = rpm_from_tach(v, FS, pulses_per_rev=4)
    np.testing.assert_allclose(res.rpm, rpm, rtol=1e-3)
    wrong = rpm_from_tach(v, FS, pulses_per_rev=1)
    np.testing.assert_allclose(wrong.rpm, 4 * rpm, rtol=1e-3)


@pytest.mark.parametrize(
    "args, kw, match",
    [
        ((np.r_[np.zeros(500), 5 * np.ones(5), np.zeros(500)], FS), {}, "at least 2"),
        ((np.zeros(1000), FS), {}, "constant"),
        ((np.r_[0.0, 5.0, 0.0, 5.0], 0.0), {}, "fs_hz"),
        ((np.r_[0.0, 5.0, 0.0, 5.0], -1.0), {}, "fs_hz"),
        ((np.r_[0.0, np.nan, 5.0], FS), {}, "finite"),
        ((np.r_[0.0, 5.0, 0.0, 5.0], FS), {"threshold_v": 7.0}, "threshold_v"),
        ((np.r_[0.0, 5.0, 0.0, 5.0], FS), {"pulses_per_rev": 0}, "pulses_per_rev"),
        ((np.r_[0.0, 5.0, 0.0, 5.0], FS), {"fit": "cubic"}, "fit"),
    ],
)
def test_invalid_arguments_raise(args, kw, match):
    with pytest.raises(ValueError, match=match):
        rpm_from_tach(*args, **kw)
