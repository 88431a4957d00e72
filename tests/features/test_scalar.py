"""scalar_features: stable flat keys, closed-form values on synthetic gear signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearml.features.scalar import scalar_features
from gearml.signals.sensor import tach_pulses

FS = 10_000.0
Z1, Z2 = 19, 48


def gear_signal(r0, r1, duration_s=2.0, impulse=0.0, seed=0):
    t = np.arange(int(duration_s * FS)) / FS
    rpm = r0 + (r1 - r0) * t / duration_s
    theta = 2 * np.pi * (r0 / 60 * t + 0.5 * (r1 - r0) / 60 / duration_s * t**2)
    x = np.sin(Z1 * theta) + 0.3 * np.sin(2 * Z1 * theta)
    x = x + 0.02 * np.random.default_rng(seed).standard_normal(t.size)
    if impulse:
        # a short burst once per pinion revolution (a pitted tooth entering mesh)
        x = x + impulse * np.exp(-(((np.mod(theta, 2 * np.pi) - 2.0) / 0.01) ** 2))
    return x, rpm, theta


def test_keys_stable_and_all_float():
    ref_keys = None
    for r0, r1 in [(100, 100), (300, 300), (500, 500), (300, 600)]:
        x, rpm, theta = gear_signal(r0, r1)
        for kw in (dict(rpm=rpm), dict(tach_v=tach_pulses(theta, FS)), dict(rpm=float(r0)) if r0 == r1 else dict(rpm=rpm)):
            d = scalar_features(x, FS, teeth=Z1, wheel_teeth=Z2, **kw)
            assert all(type(v) is float for v in d.values())
            keys = list(d)
            if ref_keys is None:
                ref_keys = keys
            assert keys == ref_keys
    assert len(ref_keys) == len(set(ref_keys)) > 80
    # wheel TSA impossible at 100 rpm over 1.5 s (2 pinion revolutions < 1 wheel revolution):
    # NaN, same keys
    x, rpm, _ = gear_signal(100, 100, duration_s=1.5)
    d = scalar_features(x, FS, teeth=Z1, wheel_teeth=Z2, rpm=rpm)
    assert list(d) == ref_keys
    assert d["tsa_wheel_n_averages"] == 0.0 and math.isnan(d["tsa_wheel_fm4"])
    assert not math.isnan(d["tsa_fm4"])


def test_closed_form_values():
    x, rpm, theta = gear_signal(300, 300)
    d = scalar_features(x, FS, teeth=Z1, rpm=300.0)
    rms = math.sqrt(0.5 + 0.3**2 / 2 + 0.02**2)
    assert d["time_rms"] == pytest.approx(rms, rel=5e-3)
    assert d["speed_rpm_mean"] == 300.0 and d["speed_rpm_std"] == 0.0
    assert d["order_mesh1_amp"] == pytest.approx(1 / math.sqrt(2), rel=0.01)  # rms order spectrum
    assert d["order_mesh2_amp"] == pytest.approx(0.3 / math.sqrt(2), rel=0.01)
    assert d["tsa_mesh1_amplitude"] == pytest.approx(1.0, rel=0.01)
    assert d["tsa_mesh2_amplitude"] == pytest.approx(0.3, rel=0.01)
    assert d["tsa_n_averages"] == 9.0  # marks at 0, 0.2, ..., 1.8 s within the 2 s record
    assert sum(d[f"spec_band{i}_frac"] for i in range(8)) == pytest.approx(1.0, rel=1e-9)
    assert d["spec_band0_frac"] > 0.99  # 95 and 190 Hz lie in the lowest band (0-625 Hz)


def test_pitting_impulse_raises_fm4():
    x_h, rpm, theta = gear_signal(500, 500)
    x_p, _, _ = gear_signal(500, 500, impulse=0.5)
    v = tach_pulses(theta, FS)
    h = scalar_features(x_h, FS, teeth=Z1, tach_v=v)
    p = scalar_features(x_p, FS, teeth=Z1, tach_v=v)
    assert h["tsa_fm4"] == pytest.approx(3.0, abs=0.5)
    assert p["tsa_fm4"] > 2 * h["tsa_fm4"]
    assert p["env_order1_amp"] > 5 * h["env_order1_amp"]


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(), "rpm or tach_v"),
        (dict(rpm=300.0, tach_v=np.zeros(10)), "tach_v"),
        (dict(rpm=-1.0), "rpm"),
        (dict(rpm=300.0, band_edges_hz=[0, 6000]), "band_edges_hz"),
        (dict(rpm=300.0, tsa_angle="encoder"), "tsa_angle"),
        (dict(rpm=300.0, tsa_angle="speed"), "one value per sample"),
    ],
)
def test_invalid_arguments_raise(kw, match):
    x, _, _ = gear_signal(300, 300)
    with pytest.raises(ValueError, match=match):
        scalar_features(x, FS, teeth=Z1, **kw)


def test_speed_angle_tsa_has_the_same_keys_and_finds_the_impulse():
    # tsa_angle="speed": the TSA follows the speed channel with 64 marks a revolution
    x, rpm, theta = gear_signal(300, 600, impulse=0.5)
    h, _, _ = gear_signal(300, 600)
    tach = tach_pulses(theta, FS)
    d_tach = scalar_features(x, FS, teeth=Z1, wheel_teeth=Z2, rpm=rpm, tach_v=tach)
    d_enc = scalar_features(x, FS, teeth=Z1, wheel_teeth=Z2, rpm=rpm, tach_v=tach, tsa_angle="speed")
    d_h = scalar_features(h, FS, teeth=Z1, wheel_teeth=Z2, rpm=rpm, tach_v=tach, tsa_angle="speed")
    assert list(d_enc) == list(d_tach)
    assert d_enc["tsa_n_averages"] == d_tach["tsa_n_averages"]
    assert d_enc["tsa_sector_z_max"] > 10 * max(d_h["tsa_sector_z_max"], 1.0)
