"""gearml.features.mesh_lines: mesh harmonics stand out in gear vibration, not in noise."""

import math

import numpy as np
import pytest

from gearml.features.mesh_lines import MESH_LINE_MIN_DB, mesh_line_contrast
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.signals.simulate import simulate_recording

PAIR = gear_pair_preset("seed_19_48")
Z = PAIR.pinion.teeth


@pytest.fixture(scope="module")
def healthy():
    """A healthy seed pair at 300 rpm, 2 s at 10 kHz, 10 dB SNR (the noisiest the
    generator's designs use)."""
    return simulate_recording(PAIR, speed_rpm=300.0, duration_s=2.0, snr_db=10.0, seed=3)


def test_simulated_gear_vibration_shows_lines_and_white_noise_does_not(healthy):
    x = healthy.signals["acceleration_m_s2"]
    m = mesh_line_contrast(x, 10_000.0, 300.0, Z)
    assert m.contrast_db > MESH_LINE_MIN_DB + 10            # measured ~22 dB
    assert m.mesh_hz == pytest.approx(Z * 5.0) and abs(m.speed_factor - 1) < 2e-3
    assert m.orders[0] == Z and m.orders[-1] * 5.0 < 0.45 * 10_000.0
    rng = np.random.default_rng(0)
    noise = [mesh_line_contrast(rng.normal(size=x.size), 10_000.0, 300.0, Z).contrast_db for _ in range(20)]
    assert max(noise) < MESH_LINE_MIN_DB - 1.0, noise     # white noise scatters about the floor


def test_a_slipping_stated_speed_is_found_and_a_tone_off_the_comb_is_not_a_mesh(healthy):
    x = healthy.signals["acceleration_m_s2"]
    slow = mesh_line_contrast(x, 10_000.0, 300.0 * 1.02, Z)    # stated 2 % fast
    assert slow.contrast_db > MESH_LINE_MIN_DB + 10
    assert slow.speed_factor == pytest.approx(1 / 1.02, abs=2e-3)
    # a tone at 237.5 Hz, midway between the 2nd and 3rd mesh harmonics (190, 285 Hz), 40 Hz
    # (ten bins) beyond the +-3 % search, on noise: no mesh
    t = np.arange(x.size) / 10_000.0
    tone = 3 * np.sin(2 * np.pi * 237.5 * t) + np.random.default_rng(2).normal(size=x.size)
    assert mesh_line_contrast(tone, 10_000.0, 300.0, Z).contrast_db < MESH_LINE_MIN_DB


def test_a_run_up_needs_the_per_sample_speed():
    rec = simulate_recording(PAIR, speed=SpeedProfile.ramp(200.0, 500.0, 4.0), duration_s=4.0,
                             snr_db=20.0, seed=1)
    x, rpm = rec.signals["acceleration_m_s2"], rec.signals["speed_rpm"]
    tracked = mesh_line_contrast(x, 10_000.0, rpm, Z)
    smeared = mesh_line_contrast(x, 10_000.0, float(rpm.mean()), Z)
    assert tracked.contrast_db > MESH_LINE_MIN_DB + 10
    assert tracked.contrast_db > smeared.contrast_db + 10


def test_too_short_is_nan_and_bad_arguments_raise():
    x = np.random.default_rng(1).normal(size=3000)
    assert math.isnan(mesh_line_contrast(x, 10_000.0, 30.0, Z).contrast_db)   # 0.15 revolutions
    assert math.isnan(mesh_line_contrast(x, 1_000.0, 3000.0, Z).contrast_db)  # mesh above 0.45 fs
    with pytest.raises(ValueError, match="speed_rpm"):
        mesh_line_contrast(x, 10_000.0, np.ones(10), Z)
    with pytest.raises(ValueError, match="speed_rpm"):
        mesh_line_contrast(x, 10_000.0, -300.0, Z)
    with pytest.raises(ValueError, match="teeth"):
        mesh_line_contrast(x, 10_000.0, 300.0, 0)
    with pytest.raises(ValueError, match="search_rel"):
        mesh_line_contrast(x, 10_000.0, 300.0, Z, search_rel=0.7)
