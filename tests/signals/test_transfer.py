"""Force-driven housing path (gearml.signals.transfer) against its closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal as sg

from gearml.signals.sensor import SensorModel
from gearml.signals.transfer import ForcePath, ModalForcePath, force_path_preset

_freqz_sos = getattr(sg, "freqz_sos", None) or sg.sosfreqz
FS = 160_000.0


def sdof_closed_form(f, p: ForcePath):
    """H = (kb1 - m1 w^2 + j w cb1) / (k_h - m_h w^2 + j w c_h), c_h = 2 zeta sqrt(k_h m_h)."""
    w = 2 * math.pi * np.asarray(f, float)
    m1 = p.pinion_mass_kg if p.drive == "mesh_force" else 0.0
    c_h = 2 * p.damping_ratio * math.sqrt(p.mount_stiffness_n_per_m * p.housing_mass_kg)
    return ((p.bearing_stiffness_n_per_m - m1 * w**2 + 1j * w * p.bearing_damping_n_s_per_m)
            / (p.mount_stiffness_n_per_m - p.housing_mass_kg * w**2 + 1j * w * c_h))


def test_seed_rig_preset_is_what_its_docstring_states():
    p = force_path_preset("seed_rig")
    assert p.housing_mass_kg == 5.0 and p.damping_ratio == 0.02 and p.drive == "mesh_force"
    assert p.natural_frequency_hz == pytest.approx(600.0, rel=1e-12)
    assert p.mount_stiffness_n_per_m == pytest.approx(7.106e7, rel=1e-3)
    assert p.static_gain == pytest.approx(6.56e8 / p.mount_stiffness_n_per_m)


@pytest.mark.parametrize("drive", ["mesh_force", "bearing_force"])
def test_digital_response_matches_the_closed_form_magnitude_and_phase(drive):
    p = ForcePath(5.0, 5.0 * (2 * math.pi * 600.0) ** 2, 0.02, drive=drive)
    f = np.array([10.0, 100.0, 400.0, 600.0, 800.0, 2000.0, 5000.0])
    _, h = _freqz_sos(p.sos(FS), worN=f, fs=FS)
    ref = sdof_closed_form(f, p)
    np.testing.assert_allclose(p.response(f), ref, rtol=1e-12)
    # bilinear prewarped at f_h: exact at 600 Hz; elsewhere exactly the analogue response at
    # the warped frequency f_w = f_h tan(pi f / fs) / tan(pi f_h / fs) (< 0.4 % off below 5 kHz)
    assert abs(h[3] / ref[3] - 1) < 1e-9
    f_w = 600.0 * np.tan(np.pi * f / FS) / np.tan(np.pi * 600.0 / FS)
    np.testing.assert_allclose(h, sdof_closed_form(f_w, p), rtol=1e-7)
    lo = f <= 2000.0      # (near the mesh-force numerator's zero at 4.2 kHz the warp shows more)
    np.testing.assert_allclose(np.abs(h[lo]), np.abs(ref[lo]), rtol=2e-3)
    np.testing.assert_allclose(np.angle(h[lo]), np.angle(ref[lo]), atol=2e-3)


def test_resonance_static_gain_and_high_frequency_limit():
    p = force_path_preset("seed_rig")
    wn = 2 * math.pi * 600.0
    assert abs(p.response([1e-3])[0]) == pytest.approx(p.bearing_stiffness_n_per_m / p.mount_stiffness_n_per_m, rel=1e-6)
    # resonance at sqrt(k/m)/2pi: the denominator is purely imaginary there (phase of D = 90 deg)
    d = p.mount_stiffness_n_per_m - p.housing_mass_kg * wn**2 + 1j * wn * p.mount_damping_n_s_per_m
    assert abs(d.real) < 1e-6 * abs(d)
    peak = abs(p.response([600.0])[0])
    n = abs(p.bearing_stiffness_n_per_m - p.pinion_mass_kg * wn**2 + 1j * wn * p.bearing_damping_n_s_per_m)
    assert peak == pytest.approx(n / (wn * p.mount_damping_n_s_per_m), rel=1e-12)
    # the |H| maximum over a fine grid lies at f_h (within the grid step, for zeta 0.02)
    f = np.linspace(500.0, 700.0, 20001)
    assert f[np.argmax(np.abs(p.response(f)))] == pytest.approx(600.0, abs=1.0)
    # mesh-force drive: H -> m1/m_h far above every corner frequency
    assert abs(p.response([2e6])[0]) == pytest.approx(p.pinion_mass_kg / p.housing_mass_kg, rel=1e-3)


def test_known_force_gives_the_closed_form_housing_acceleration():
    """A steady tone of pinion acceleration of amplitude A at f: the housing mode's steady
    acceleration is |H(f)| A (closed form), for the mode driven at and off resonance."""
    p = force_path_preset("seed_rig")
    t = np.arange(int(0.6 * FS)) / FS
    for f in (300.0, 600.0, 1500.0):
        x = 2.0 * np.sin(2 * math.pi * f * t)
        y = p.apply(x, FS)
        tail = slice(int(0.4 * FS), None)        # transients decay as exp(-zeta w_n t): 1e-7 by 0.4 s
        basis = np.stack([np.sin(2 * math.pi * f * t[tail]), np.cos(2 * math.pi * f * t[tail])], 1)
        (b_s, b_c), *_ = np.linalg.lstsq(basis, y[tail], rcond=None)
        h = p.response([f])[0]
        assert math.hypot(b_s, b_c) == pytest.approx(2.0 * abs(h), rel=2e-3)
        assert math.atan2(b_c, b_s) == pytest.approx(np.angle(h), abs=3e-3)


def test_impulse_response_is_the_sdof_closed_form():
    """Bearing-force drive, cb1 = 0: a unit-area impulse of y1'' is a pinion velocity step,
    y1 = t u(t), so the bearing force is the ramp F = kb1 t and the housing acceleration is
    a_h = s^2 X_h = kb1 / (m_h s^2 + c_h s + k_h) applied to the impulse, i.e.
    (kb1 / m_h) e^{-zeta wn t} sin(wd t) / wd (the SDOF impulse response, closed form)."""
    p = ForcePath(5.0, 5.0 * (2 * math.pi * 600.0) ** 2, 0.05, bearing_damping_n_s_per_m=0.0,
                  drive="bearing_force")
    n = int(0.05 * FS)
    x = np.zeros(n)
    x[0] = FS          # unit-area impulse of y1'': y1' = u(t), y1 = t u(t)
    a_h = p.apply(x, FS)
    # a_h = kb1 * x_h'' with x_h the housing response to F = y1: a_h(t) = kb1/m_h * g(t),
    # g = impulse response of 1/(s^2 + 2 zeta wn s + wn^2): e^{-zeta wn t} sin(wd t) / wd
    t = np.arange(n) / FS
    wn = 2 * math.pi * 600.0
    z = 0.05
    wd = wn * math.sqrt(1 - z * z)
    ref = p.bearing_stiffness_n_per_m / p.housing_mass_kg * np.exp(-z * wn * t) * np.sin(wd * t) / wd
    # bilinear: the discrete impulse response is the analogue one within O((wn/fs)^2)
    assert np.max(np.abs(a_h[1:] - ref[1:])) < 2e-3 * np.max(np.abs(ref))


def test_force_path_runs_first_in_the_sensor_chain_and_default_is_unchanged():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(int(0.1 * FS))
    base = SensorModel(snr_db=None)
    assert base.path is None
    # bit for bit: a default SensorModel is the chain it was (housing modes, then decimation)
    from gearml.signals.sensor import decimate_to_rate, housing_transfer
    ref = decimate_to_rate(housing_transfer(x, FS, (3500.0,), (0.03,), (1.0,)), FS, 10_000.0)
    assert np.array_equal(base.apply(x, FS), ref)
    p = force_path_preset("seed_rig")
    with_path = SensorModel(snr_db=None, path=p)
    ref2 = decimate_to_rate(housing_transfer(p.apply(x, FS), FS, (3500.0,), (0.03,), (1.0,)), FS, 10_000.0)
    assert np.array_equal(with_path.apply(x, FS), ref2)


@pytest.mark.parametrize("kwargs, match", [
    (dict(housing_mass_kg=0.0), r"ForcePath.housing_mass_kg = 0.0"),
    (dict(mount_stiffness_n_per_m=-1.0), r"ForcePath.mount_stiffness_n_per_m = -1.0"),
    (dict(damping_ratio=1.0), r"ForcePath.damping_ratio = 1.0"),
    (dict(damping_ratio=float("nan")), r"ForcePath.damping_ratio = nan"),
    (dict(bearing_damping_n_s_per_m=-2.0), r"ForcePath.bearing_damping_n_s_per_m = -2.0"),
    (dict(drive="housing"), r"ForcePath.drive = 'housing'"),
])
def test_invalid_fields_name_owner_field_and_value(kwargs, match):
    args = dict(housing_mass_kg=5.0, mount_stiffness_n_per_m=7e7, damping_ratio=0.02) | kwargs
    with pytest.raises(ValueError, match=match):
        ForcePath(**args)


def test_boundary_errors_of_presets_and_sensor():
    with pytest.raises(ValueError, match="force path preset = 'nope'"):
        force_path_preset("nope")
    with pytest.raises(ValueError, match="SensorModel.path = 3"):
        SensorModel(path=3)
    fast = ForcePath(1.0, (2 * math.pi * 90_000.0) ** 2, 0.02)
    with pytest.raises(ValueError, match="SensorModel.path.natural_frequency_hz"):
        SensorModel(path=fast).apply(np.zeros(1600), FS)


def test_with_source_takes_the_dynamics_pinion_and_bearing():
    from gearml.physics.dynamics import dynamic_preset
    params = dynamic_preset("seed_table1")
    p = force_path_preset("seed_rig", params)
    assert (p.pinion_mass_kg, p.bearing_stiffness_n_per_m, p.bearing_damping_n_s_per_m) == \
        (params.m1_kg, params.kb1_n_per_m, params.cb1_n_s_per_m)


def _two_modes(drive="mesh_force"):
    return ModalForcePath((ForcePath(5.0, 5.0 * (2 * math.pi * 900.0) ** 2, 0.04, drive=drive),
                           ForcePath(2.0, 2.0 * (2 * math.pi * 3000.0) ** 2, 0.03, drive=drive)))


def test_modal_path_is_two_independent_housing_modes_integrated_by_solve_ivp():
    """Modal superposition against an independent solver: two SDOF housing modes
    m_r x_r'' + c_r x_r' + k_r x_r = F(t), F = kb1 y1 + cb1 y1' (bearing-force drive) for a
    smooth pinion motion from rest, integrated by solve_ivp (DOP853, rtol 1e-10); the
    accelerometer reads x_1'' + x_2''. ModalForcePath.apply gets only y1''."""
    from scipy.integrate import solve_ivp
    path = _two_modes("bearing_force")
    tau, f0 = 2e-3, 1200.0
    w0 = 2 * math.pi * f0

    def y1(t):           # t^2 e^{-t/tau} sin(w0 t): y1(0) = y1'(0) = 0, smooth
        return t**2 * np.exp(-t / tau) * np.sin(w0 * t)

    t_end = 0.02
    n = int(t_end * FS)
    t = np.arange(n) / FS
    h = 1.0 / FS
    acc = (y1(t + h) - 2 * y1(t) + y1(t - h)) / h**2   # y1'' (central difference, O(h^2) ~ 1e-7)
    kb, cb = path.modes[0].bearing_stiffness_n_per_m, path.modes[0].bearing_damping_n_s_per_m
    dy1 = lambda tt: (2 * tt - tt**2 / tau) * np.exp(-tt / tau) * np.sin(w0 * tt) \
        + tt**2 * np.exp(-tt / tau) * w0 * np.cos(w0 * tt)  # noqa: E731

    def rhs(tt, s):
        f = kb * y1(tt) + cb * dy1(tt)
        out = []
        for r, m in enumerate(path.modes):
            x, v = s[2 * r], s[2 * r + 1]
            out += [v, (f - m.mount_damping_n_s_per_m * v - m.mount_stiffness_n_per_m * x) / m.housing_mass_kg]
        return out

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(4), method="DOP853", t_eval=t, rtol=1e-10, atol=1e-20)
    f_t = kb * y1(t) + cb * dy1(t)
    ref = sum((f_t - m.mount_damping_n_s_per_m * sol.y[2 * r + 1] - m.mount_stiffness_n_per_m * sol.y[2 * r])
              / m.housing_mass_kg for r, m in enumerate(path.modes))
    got = path.apply(acc, FS)
    # bilinear at 160 kHz against the exact modes: O((w/fs)^2) for modes at 0.9 and 3 kHz
    assert np.max(np.abs(got - ref)) < 5e-3 * np.max(np.abs(ref))
    # and it is the sum of its modes, with the modal-sum response
    np.testing.assert_array_equal(got, path.modes[0].apply(acc, FS) + path.modes[1].apply(acc, FS))
    f = np.array([100.0, 900.0, 2000.0, 3000.0])
    np.testing.assert_allclose(path.response(f), sdof_closed_form(f, path.modes[0]) + sdof_closed_form(f, path.modes[1]),
                               rtol=1e-12)


def test_modal_path_of_one_mode_is_that_mode_and_binds_every_mode_to_the_source():
    from gearml.physics.dynamics import dynamic_preset
    rng = np.random.default_rng(3)
    x = rng.standard_normal(4000)
    one = force_path_preset("seed_rig")
    assert np.array_equal(ModalForcePath((one,)).apply(x, FS), one.apply(x, FS))
    two = _two_modes()
    assert two.natural_frequency_hz == pytest.approx(3000.0)
    params = dynamic_preset("seed_table1")
    bound = two.with_source(params)
    assert all((m.pinion_mass_kg, m.bearing_stiffness_n_per_m) == (params.m1_kg, params.kb1_n_per_m)
               for m in bound.modes)
    sensor = SensorModel(snr_db=None, path=two)
    from gearml.signals.sensor import decimate_to_rate, housing_transfer
    assert np.array_equal(sensor.apply(x, FS),
                          decimate_to_rate(housing_transfer(two.apply(x, FS), FS, (3500.0,), (0.03,), (1.0,)),
                                           FS, 10_000.0))


@pytest.mark.parametrize("modes, match", [
    ((), r"ModalForcePath.modes = \(\)"),
    ((3,), r"ModalForcePath.modes\[0\] = 3"),
    ((ForcePath(5.0, 7e7, 0.02), ForcePath(5.0, 7e7, 0.02, drive="bearing_force")),
     "must share one source side"),
])
def test_invalid_modal_paths_name_the_field_and_value(modes, match):
    with pytest.raises(ValueError, match=match):
        ModalForcePath(modes)
