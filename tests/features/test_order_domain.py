import numpy as np
import pytest

from gearml.features.order_domain import (estimate_samples_per_rev, order_window_features,
                                          to_angle_domain)


def _gear_signal(spr, n, teeth=32, seed=0):
    k = np.arange(n)
    rng = np.random.default_rng(seed)
    x = np.cos(2 * np.pi * teeth * k / spr) + 0.3 * np.cos(2 * np.pi * 2 * teeth * k / spr + 1)
    return x + 0.1 * rng.standard_normal(n)


@pytest.mark.parametrize("spr", [333.3, 430.2, 431.6])
def test_samples_per_rev_from_the_mesh_line(spr):
    x = _gear_signal(spr, 90_000)
    assert estimate_samples_per_rev(x, 32, (250, 700)) == pytest.approx(spr, rel=2e-4)


def test_angle_domain_puts_the_mesh_at_order_32():
    x = _gear_signal(430.2, 60_000)
    a = to_angle_domain(x, 430.2, 256)
    n = (a.size // 256) * 256
    spec = np.abs(np.fft.rfft(a[:n] * np.hanning(n)))
    revs = n // 256
    assert np.argmax(spec[1:]) + 1 == pytest.approx(32 * revs, abs=1)


def test_window_features_are_level_invariant_and_peak_at_mesh():
    x = _gear_signal(430.2, 60_000)
    a = order_window_features(x, 430.2, 32)
    b = order_window_features(1000.0 * x, 430.2, 32)
    # 60 000 samples / 430.2 per revolution = 139.5 revolutions -> 8 windows of 16
    assert len(a) == 8
    for ra, rb in zip(a, b):
        assert ra["order_032"] == pytest.approx(rb["order_032"], abs=1e-6)
    orders = {k: v for k, v in a[0].items() if k.startswith("order_")}
    assert max(orders, key=orders.get) == "order_032"


def test_bad_inputs():
    with pytest.raises(ValueError, match="at least 4096"):
        estimate_samples_per_rev(np.zeros(100), 32)
    with pytest.raises(ValueError, match="spr_range"):
        estimate_samples_per_rev(np.ones(5000), 32, (500, 400))
