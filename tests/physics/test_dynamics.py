"""6-DOF dynamics: matrices from the Lagrangian, closed forms, modes, solvers vs scipy."""

import math

import numpy as np
import pytest
import scipy.linalg

from gearml.physics import dynamics as dyn
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import MeshStiffness

# physics notes Sec. 1: modes of the physical set and their damping range
PHYSICS_MODES_HZ = np.array([370.0, 990.0, 2300.0, 3200.0, 5000.0])


def trapezoid_table(pair, kmin=1.6e8, kmax=2.9e8, double_fraction=0.65, edge=0.05,
                    n_per_mesh=200, level=None):
    """Smooth trapezoidal k(theta) over one pinion revolution, period 2 pi / Z1.

    Double contact (kmax) for ``double_fraction`` of each mesh period, raised-cosine
    edges ``edge`` (fraction of a mesh period) wide; mean = kmin + (kmax-kmin)*fraction.
    """
    z = pair.pinion.teeth
    n = z * n_per_mesh
    theta = np.arange(n) * 2 * np.pi / n
    if level is not None:
        return MeshStiffness(theta, np.full(n, float(level)), 2 * np.pi)
    x = (np.arange(n) % n_per_mesh) / n_per_mesh
    y = np.mod(x + edge / 2, 1.0)

    def s(u):
        return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))

    k = kmin + (kmax - kmin) * (s(y / edge) - s((y - double_fraction) / edge))
    return MeshStiffness(theta, k, 2 * np.pi)


@pytest.fixture(scope="module")
def pair():
    return gear_pair_preset("seed_19_48")


@pytest.fixture(scope="module")
def table(pair):
    return trapezoid_table(pair)


@pytest.fixture(scope="module")
def physical(pair, table):
    return dyn.dynamic_preset("physical", pair, table)


@pytest.fixture(scope="module")
def seed_set(pair):
    return dyn.dynamic_preset("seed_table1", pair)


def rel_l2(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


# --------------------------------------------------------------------------- presets


def test_table_mean_near_target(table):
    assert table.mean_n_per_m == pytest.approx(1.6e8 + 1.3e8 * 0.65, rel=1e-3)
    assert table.stiffness_n_per_m.min() == pytest.approx(1.6e8)
    assert table.stiffness_n_per_m.max() == pytest.approx(2.9e8)


def test_seed_table1_values_as_printed(pair, seed_set):
    p = seed_set
    assert (p.m1_kg, p.m2_kg) == (0.96, 2.88)
    assert (p.kb1_n_per_m, p.kb2_n_per_m) == (6.56e7, 6.56e7)
    assert (p.cb1_n_s_per_m, p.cb2_n_s_per_m) == (1.8e5, 1.8e5)
    assert (p.kp_n_m_per_rad, p.kg_n_m_per_rad) == (4.4e4, 4.4e4)
    assert (p.cp_n_m_s_per_rad, p.cg_n_m_s_per_rad) == (5e5, 5e5)
    assert p.mesh_damping_s == 1.6858e-5
    assert p.j1_kg_m2 == pytest.approx(0.5 * 0.96 * pair.pinion.base_radius_m**2)
    assert set(p.sources) >= {"jm_kg_m2", "jl_kg_m2", "mesh_damping_s"}


def test_physical_preset_sources_and_mesh_damping(pair, physical, table):
    p = physical
    assert p.kb1_n_per_m == 6.56e8 and p.cb1_n_s_per_m == 1.8e3
    assert p.kp_n_m_per_rad == 4.4e4
    r1, r2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    me = p.j1_kg_m2 * p.j2_kg_m2 / (p.j1_kg_m2 * r2**2 + p.j2_kg_m2 * r1**2)
    # J = m R^2/2 on both gears makes m_e = m1 m2 / (2 (m1 + m2)) = 0.36 kg
    assert me == pytest.approx(0.96 * 2.88 / (2 * (0.96 + 2.88)))
    assert p.mesh_damping_s == pytest.approx(2 * 0.07 * math.sqrt(me / table.mean_n_per_m))
    for f in ("jm_kg_m2", "jl_kg_m2", "cp_n_m_s_per_rad", "mesh_damping_s"):
        assert p.sources[f]
    assert "ASSUMPTION" in p.sources["jm_kg_m2"]


def test_seed_rig_preset_is_physical_on_the_seeds_plain_bearings(pair, physical, table):
    """seed_rig: the seed's Table 1 bearing stiffness (its rig runs on friction bearings) at
    0.3 of critical; everything else as physical. With the mesh spring removed (k_t = 0)
    each gear's lateral motion is an SDOF on its bearing: the eigenvalues of the state
    matrix hold -zeta w +- i w sqrt(1 - zeta^2), w = sqrt(kb / m), zeta = 0.3."""
    p = dyn.dynamic_preset("seed_rig", pair, table)
    assert p.kb1_n_per_m == p.kb2_n_per_m == 6.56e7
    assert "friction" in p.sources["kb1_n_per_m"] and "ASSUMPTION" in p.sources["cb1_n_s_per_m"]
    same = ("m1_kg", "m2_kg", "j1_kg_m2", "j2_kg_m2", "jm_kg_m2", "jl_kg_m2", "kp_n_m_per_rad",
            "kg_n_m_per_rad", "cp_n_m_s_per_rad", "cg_n_m_s_per_rad", "mesh_damping_s")
    assert all(getattr(p, f) == getattr(physical, f) for f in same)
    lam = np.linalg.eigvals(dyn.state_matrix(p, pair, 0.0))
    for m in (p.m1_kg, p.m2_kg):
        w = math.sqrt(p.kb1_n_per_m / m)
        want = complex(-0.3 * w, w * math.sqrt(1 - 0.3**2))
        assert np.min(np.abs(lam - want)) < 1e-9 * w


def test_other_pairs_use_geometry_estimates():
    pair = gear_pair_preset("spectraquest_32_80")
    p = dyn.dynamic_preset("physical", pair)
    assert p.m1_kg == pytest.approx(pair.pinion.disc_mass_kg)
    assert p.j2_kg_m2 == pytest.approx(pair.wheel.disc_polar_inertia_kg_m2)


def test_preset_validation(pair):
    with pytest.raises(ValueError, match="'nope'"):
        dyn.dynamic_preset("nope", pair)
    with pytest.raises(ValueError, match="mean_stiffness = -1"):
        dyn.dynamic_preset("physical", pair, -1.0)
    with pytest.raises(ValueError, match=r"DynamicParams.m1_kg = -1"):
        dyn.dynamic_preset("physical", pair).replace(m1_kg=-1.0)


# --------------------------------------------------------------------------- matrices


def test_matrices_reproduce_the_lagrangian_energies(pair, physical):
    """q^T K q / 2, q'^T C q' / 2, q'^T M q' / 2 equal Eqs. 24, 25, 23 written out."""
    p = physical
    r1, r2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    kt = 2.3e8
    ct = p.mesh_damping_s * kt
    K = dyn.stiffness_matrix(p, pair, kt)
    C = dyn.damping_matrix(p, pair, kt)
    M = dyn.mass_matrix(p)
    rng = np.random.default_rng(0)
    for _ in range(5):
        y1, y2, t1, t2, tm, tl = q = rng.normal(size=6) * [1e-5, 1e-5, 1e-3, 1e-3, 1e-3, 1e-3]
        u = (0.5 * p.kb1_n_per_m * y1**2 + 0.5 * p.kb2_n_per_m * y2**2
             + 0.5 * p.kp_n_m_per_rad * (tm - t1) ** 2 + 0.5 * p.kg_n_m_per_rad * (t2 - tl) ** 2
             + 0.5 * kt * ((y1 + r1 * t1) - (y2 + r2 * t2)) ** 2)
        d = (0.5 * p.cb1_n_s_per_m * y1**2 + 0.5 * p.cb2_n_s_per_m * y2**2
             + 0.5 * p.cp_n_m_s_per_rad * (tm - t1) ** 2 + 0.5 * p.cg_n_m_s_per_rad * (t2 - tl) ** 2
             + 0.5 * ct * ((y1 + r1 * t1) - (y2 + r2 * t2)) ** 2)
        kin = 0.5 * (p.m1_kg * y1**2 + p.m2_kg * y2**2 + p.j1_kg_m2 * t1**2 + p.j2_kg_m2 * t2**2
                     + p.jm_kg_m2 * tm**2 + p.jl_kg_m2 * tl**2)
        assert 0.5 * q @ K @ q == pytest.approx(u, rel=1e-12)
        assert 0.5 * q @ C @ q == pytest.approx(d, rel=1e-12)
        assert 0.5 * q @ M @ q == pytest.approx(kin, rel=1e-12)
    # the entries the printed Eq. 27 gets wrong
    assert C[1, 0] == pytest.approx(-ct)
    assert K[0, 1] == pytest.approx(-kt) and K[0, 3] == pytest.approx(-r2 * kt)
    assert K[1, 2] == pytest.approx(-r1 * kt)


def test_matrix_structure(pair, physical):
    p = physical
    K = dyn.stiffness_matrix(p, pair, 2.45e8)
    C = dyn.damping_matrix(p, pair, 2.45e8)
    M = dyn.mass_matrix(p)
    for a in (K, C, M):
        np.testing.assert_array_equal(a, a.T)
    P = dyn.mesh_vector(pair)
    assert np.linalg.matrix_rank(np.outer(P, P)) == 1
    r = dyn.rigid_body_mode(pair)
    assert abs(P @ r) < 1e-15
    np.testing.assert_allclose(K @ r, 0.0, atol=1e-9 * np.abs(K).max())
    np.testing.assert_allclose(C @ r, 0.0, atol=1e-12 * np.abs(C).max())
    # exactly one zero eigenvalue: the rigid-body rotation
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert np.sum(np.abs(w2) < 1e-6 * w2.max()) == 1
    assert np.all(np.linalg.eigvalsh(C) > -1e-9 * np.abs(C).max())


def test_static_deflection_closed_form(pair, physical):
    p = physical
    T, kt = 11.9, 2.2e8
    r1, r2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    q = dyn.static_deflection(p, pair, kt, T)
    W = T / r1
    assert dyn.mesh_vector(pair) @ q == pytest.approx(W / kt, rel=1e-9)
    assert q[0] == pytest.approx(-W / p.kb1_n_per_m, rel=1e-9)
    assert q[1] == pytest.approx(W / p.kb2_n_per_m, rel=1e-9)
    assert q[4] - q[2] == pytest.approx(T / p.kp_n_m_per_rad, rel=1e-9)
    assert q[3] - q[5] == pytest.approx(T * (r2 / r1) / p.kg_n_m_per_rad, rel=1e-9)
    # no rigid-body component
    assert abs(dyn.rigid_body_mode(pair) @ dyn.mass_matrix(p) @ q) < 1e-12


# --------------------------------------------------------------------------- modes


@pytest.mark.parametrize("preset", ["physical", "seed_table1", "seed_rig"])
def test_modal_frequencies_match_state_matrix_eig(pair, preset):
    p = dyn.dynamic_preset(preset, pair)
    m = dyn.modal_analysis(p, pair, 2.45e8)
    lam = scipy.linalg.eig(dyn.state_matrix(p, pair, 2.45e8, damped=False), right=False)
    f = np.sort(np.abs(lam.imag[lam.imag > 1.0])) / (2 * math.pi)
    np.testing.assert_allclose(m.natural_frequency_hz, f, rtol=1e-8)
    assert m.mode_shapes.shape == (6, 5)


def test_physical_modes_match_physics_notes(pair, physical):
    # The notes' figures (0.37, 0.99, 2.3, 3.2, 5.0 kHz; 3-8 % damping) are those of the
    # seed's quoted k_t = 1.5e8 N/m (seed Sec. 2.2).
    m = dyn.modal_analysis(dyn.dynamic_preset("physical", pair, 1.5e8), pair, 1.5e8)
    np.testing.assert_allclose(m.natural_frequency_hz, PHYSICS_MODES_HZ, rtol=0.05)
    assert np.all((m.damping_ratio > 0.03) & (m.damping_ratio < 0.08))
    # With the realistic mean 2.45e8 N/m the upper modes rise (3.44 / 5.84 kHz).
    m = dyn.modal_analysis(physical, pair, 2.45e8)
    np.testing.assert_allclose(m.natural_frequency_hz[:4], PHYSICS_MODES_HZ[:4], rtol=0.15)
    np.testing.assert_allclose(m.natural_frequency_hz[4], PHYSICS_MODES_HZ[4], rtol=0.20)
    assert np.all((m.damping_ratio > 0.025) & (m.damping_ratio < 0.095))


def test_seed_table1_is_stiff_with_one_oscillating_mode(pair):
    # physics notes Sec. 1: one oscillating mode near 1.55 kHz, eigenvalues near -1.4e9 1/s
    p = dyn.dynamic_preset("seed_table1", pair, 1.5e8)
    m = dyn.modal_analysis(p, pair, 1.5e8)
    assert np.sum(np.isfinite(m.damped_frequency_hz)) == 1
    assert m.damped_frequency_hz[0] == pytest.approx(1550.0, rel=0.08)
    lam = np.linalg.eigvals(dyn.state_matrix(p, pair, 1.5e8))
    assert lam.real.min() == pytest.approx(-1.4e9, rel=0.1)


# --------------------------------------------------------------------------- solvers


# the ramp cases are long DOP853 reference solves, and generalized-alpha's 1.5625 us implicit
# steps take 9 s here: the fast set keeps RK4 at constant speed (generalized-alpha's fast
# check is test_generalized_alpha_seed_table1_vs_radau); CI runs them all
@pytest.mark.parametrize("method", ["rk4", pytest.param("generalized_alpha", marks=pytest.mark.slow)])
@pytest.mark.parametrize("case", ["constant_400rpm", pytest.param("ramp_fluct_300_500rpm", marks=pytest.mark.slow)])
def test_solver_matches_dop853(pair, physical, table, method, case):
    if case == "constant_400rpm":
        speed, duration = SpeedProfile.constant(400.0, 1.0), 0.04  # 5 mesh periods
    else:
        speed = SpeedProfile.ramp(300.0, 500.0, 0.05, fluctuation_rel=0.01,
                                  fluctuation_band_hz=(20.0, 200.0), seed=4)
        duration = 0.03
    res = dyn.simulate_dynamics(pair, physical, table, speed, 11.9, duration, method=method)
    ref = dyn.solve_reference(pair, physical, table, speed, 11.9, res.time_s, method="DOP853",
                              rtol=1e-9)
    err = rel_l2(res.pinion_accel_m_s2, ref.pinion_accel_m_s2)
    assert err <= 0.005, f"{method}: relative L2 error of y1'' {err:.3%}"
    assert np.abs(ref.pinion_accel_m_s2).max() > 1.0  # a real signal, not zeros
    np.testing.assert_allclose(res.pinion_angle_rad, speed.angle_rad(res.time_s), atol=1e-9)
    np.testing.assert_allclose(res.mesh_stiffness_n_per_m, table.at(speed.angle_rad(res.time_s)),
                               rtol=1e-9)


def test_rk4_sharp_engagement_table(pair, physical):
    """Near-instant engagement jumps (one table cell) still meet 0.5 % at the default step."""
    table = trapezoid_table(pair, edge=0.005)
    speed = SpeedProfile.constant(500.0, 1.0)
    res = dyn.simulate_dynamics(pair, physical, table, speed, 11.9, 0.025)
    ref = dyn.solve_reference(pair, physical, table, speed, 11.9, res.time_s)
    assert rel_l2(res.pinion_accel_m_s2, ref.pinion_accel_m_s2) <= 0.005


def test_generalized_alpha_seed_table1_vs_radau(pair, seed_set, table):
    speed = SpeedProfile.constant(500.0, 1.0)
    res = dyn.simulate_dynamics(pair, seed_set, table, speed, 11.9, 0.012,
                                method="generalized_alpha")
    ref = dyn.solve_reference(pair, seed_set, table, speed, 11.9, res.time_s[::4],
                              method="Radau", rtol=1e-9)
    err = rel_l2(res.pinion_accel_m_s2[::4], ref.pinion_accel_m_s2)
    assert err <= 0.005, f"relative L2 error {err:.3%}"


def test_rk4_refuses_the_stiff_seed_set(pair, seed_set, table):
    with pytest.raises(ValueError, match="generalized_alpha"):
        dyn.simulate_dynamics(pair, seed_set, table, SpeedProfile.constant(300.0), 11.9, 0.01)


def test_accel_output_is_second_derivative_of_y1(pair, physical, table):
    res = dyn.simulate_dynamics(pair, physical, table, SpeedProfile.constant(500.0), 11.9, 0.02,
                                step_s=1 / 640e3)
    y, h = res.q[:, 0], res.time_s[1] - res.time_s[0]
    dd = (y[2:] - 2 * y[1:-1] + y[:-2]) / h**2
    assert rel_l2(dd, res.pinion_accel_m_s2[1:-1]) < 2e-3


@pytest.mark.parametrize("method", ["rk4", "generalized_alpha"])
def test_constant_stiffness_stays_at_static_deflection(pair, physical, method):
    table = trapezoid_table(pair, level=2.45e8)
    res = dyn.simulate_dynamics(pair, physical, table, SpeedProfile.constant(500.0), 11.9, 0.05,
                                method=method, output_every=8)
    q0 = dyn.static_deflection(physical, pair, 2.45e8, 11.9)
    np.testing.assert_allclose(res.q, np.broadcast_to(q0, res.q.shape), rtol=0,
                               atol=1e-9 * np.abs(q0).max())
    assert np.abs(res.qdot).max() < 1e-9
    assert np.abs(res.pinion_accel_m_s2).max() < 1e-6


@pytest.mark.parametrize("method", ["rk4", "generalized_alpha"])
def test_constant_stiffness_ramp_and_step_speed_stay_bounded(pair, physical, method):
    kt = 2.45e8
    table = trapezoid_table(pair, level=kt)
    r = dyn.rigid_body_mode(pair)
    M = dyn.mass_matrix(physical)
    K = dyn.stiffness_matrix(physical, pair, kt)
    q0 = dyn.static_deflection(physical, pair, kt, 11.9)

    def quasi_static(alpha):  # least squares on the singular K, rigid component removed
        f = np.array([0, 0, 0, 0, 11.9, -11.9 * r[5] ** -1])
        g = -M @ r
        g[4] += r @ M @ r
        q = np.linalg.lstsq(K, f + g * alpha, rcond=None)[0]
        return q - r * (r @ M @ q) / (r @ M @ r)

    # slow run-up 300 -> 500 rpm in 0.05 s (accel 419 rad/s^2), then hold
    speed = SpeedProfile.ramp(300.0, 500.0, 0.05)
    res = dyn.simulate_dynamics(pair, physical, table, speed, 11.9, 0.12, method=method)
    t = res.time_s
    mid = (t > 0.035) & (t < 0.049)
    end = t > 0.11
    np.testing.assert_allclose(res.q[mid], np.broadcast_to(quasi_static(speed.ramp_rate_rad_s2),
                                                           res.q[mid].shape),
                               atol=0.02 * np.abs(q0).max())
    np.testing.assert_allclose(res.q[end], np.broadcast_to(q0, res.q[end].shape),
                               atol=0.02 * np.abs(q0).max())
    # rigid-body component never excited
    assert np.abs(res.q @ M @ r).max() < 1e-9 * np.abs(q0 @ M @ q0) ** 0.5 + 1e-15
    # near-step: 300 -> 500 rpm in 2 ms; bounded, and back to the static deflection
    step = SpeedProfile.ramp(300.0, 500.0, 0.002)
    res = dyn.simulate_dynamics(pair, physical, table, step, 11.9, 0.1, method=method)
    assert np.all(np.isfinite(res.q))
    assert np.abs(res.q - q0).max() < 20 * np.abs(q0).max()
    late = res.q[res.time_s > 0.09]
    np.testing.assert_allclose(late, np.broadcast_to(q0, late.shape), atol=0.01 * np.abs(q0).max())


def test_rigid_mode_not_excited_under_tvms(pair, physical, table):
    speed = SpeedProfile.ramp(200.0, 600.0, 0.1, fluctuation_rel=0.01, seed=1)
    res = dyn.simulate_dynamics(pair, physical, table, speed, 11.9, 0.1)
    r = dyn.rigid_body_mode(pair)
    M = dyn.mass_matrix(physical)
    scale = np.abs(res.q).max() * np.sqrt(r @ M @ r)
    assert np.abs(res.q @ M @ r).max() < 1e-9 * scale
    assert np.abs(res.qdot @ M @ r).max() < 1e-9 * np.abs(res.qdot).max() * np.sqrt(r @ M @ r)


def test_batch_items_match_reference(pair, physical, table):
    tables = [table, trapezoid_table(pair, kmin=1.4e8, edge=0.1), table]
    speeds = [SpeedProfile.constant(350.0), SpeedProfile.constant(500.0, initial_angle_rad=0.1),
              SpeedProfile.ramp(400.0, 450.0, 0.02, fluctuation_rel=0.01,
                                fluctuation_band_hz=(50.0, 500.0), seed=3)]
    torques = [11.9, 5.0, 8.0]
    out = dyn.simulate_dynamics_batch(pair, physical, tables, speeds, torques, 0.015,
                                      output_every=2)
    assert out.pinion_accel_m_s2.shape == (3, out.time_s.size)
    np.testing.assert_allclose(np.diff(out.time_s), 2 / 160e3, rtol=1e-12)
    for b in range(3):
        ref = dyn.solve_reference(pair, physical, tables[b], speeds[b], torques[b], out.time_s)
        assert rel_l2(out.pinion_accel_m_s2[b], ref.pinion_accel_m_s2) <= 0.005
        np.testing.assert_allclose(out.mesh_deflection_m[b], ref.q @ dyn.mesh_vector(pair),
                                   rtol=1e-4)
        np.testing.assert_allclose(out.mesh_stiffness_n_per_m[b], ref.mesh_stiffness_n_per_m,
                                   rtol=1e-9)


def test_output_grid_divides_10khz(pair, physical, table):
    res = dyn.simulate_dynamics(pair, physical, table, SpeedProfile.constant(500.0), 11.9, 0.01,
                                output_every=16)
    np.testing.assert_allclose(res.time_s, np.arange(101) * 1e-4, atol=1e-15)
    assert dyn.DEFAULT_STEP_S["rk4"] * 16 == pytest.approx(1e-4, rel=1e-15)
    assert (1e-4 / dyn.DEFAULT_STEP_S["generalized_alpha"]) % 1 == 0


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="euler"), r"method = 'euler'"),
    (dict(torque_nm=-1.0), r"torque_nm = -1.0"),
    (dict(step_s=0.0), r"step_s = 0.0"),
    (dict(step_s=1.0), r"step_s = 1.0"),
    (dict(duration_s=-0.1), r"duration_s = -0.1"),
    (dict(output_every=0), r"output_every = 0"),
    (dict(rho_inf=1.5), r"rho_inf = 1.5"),
    (dict(speed=500.0), r"speed = 500.0"),
    (dict(stiffness=2.45e8), r"stiffness = 245000000.0"),
])
def test_simulate_validation(pair, physical, table, kwargs, match):
    args = dict(pair=pair, params=physical, stiffness=table, speed=SpeedProfile.constant(500.0),
                torque_nm=11.9, duration_s=0.01)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dyn.simulate_dynamics(**args)


def test_batch_validation(pair, physical, table):
    with pytest.raises(ValueError, match="different lengths"):
        dyn.simulate_dynamics_batch(pair, physical, [table, table],
                                    [SpeedProfile.constant(300.0)] * 3, 11.9, 0.01)
    bad = MeshStiffness(np.arange(4.0), np.array([1.0, 2.0, -3.0, 4.0]), 4.0)
    with pytest.raises(ValueError, match=r"stiffness\[1\]\.stiffness_n_per_m"):
        dyn.simulate_dynamics_batch(pair, physical, [table, bad], SpeedProfile.constant(300.0),
                                    11.9, 0.01)


# --------------------------------------------------------------------------- fast engagement
def test_rk4_jump_substeps_closed_form(pair):
    """tau = (2 pi / n) / Omega against RK4_RAMP_STEPS h (h = 1/160 kHz, 256 cells/mesh)."""
    from gearml.physics.stiffness import mesh_stiffness

    h = dyn.DEFAULT_STEP_S["rk4"]
    seed_k = mesh_stiffness(pair)
    # seed pair: tau = 60 / (19 * 256 * rpm) s crosses 2.5 h at 789.5 rpm
    assert dyn.rk4_jump_substeps(seed_k, SpeedProfile.constant(789.0, 1.0), h) == 1
    assert dyn.rk4_jump_substeps(seed_k, SpeedProfile.constant(600.0, 1.0), h) == 1
    assert dyn.rk4_jump_substeps(seed_k, SpeedProfile.ramp(200.0, 750.0, 1.0), h) == 1
    assert dyn.rk4_jump_substeps(seed_k, SpeedProfile.constant(800.0, 1.0), h) == 2
    sq = gear_pair_preset("spectraquest_32_80")
    # 32/80 at 1800 rpm: tau = 60 / (32 * 256 * 1800) = 0.651 h -> ceil(2.5 / 0.651) = 4
    assert dyn.rk4_jump_substeps(mesh_stiffness(sq), SpeedProfile.constant(1800.0, 1.0), h) == 4
    assert dyn.rk4_jump_substeps(mesh_stiffness(sq), SpeedProfile.constant(1800.0, 1.0), h / 2) == 2


@pytest.mark.slow
def test_rk4_records_fast_engagement_jumps_like_solve_ivp(monkeypatch):
    """The 32/80 pair at 1800 rpm crosses a TVMS jump (one table cell) in 0.65 RK4 steps;
    y1'' jumps there. Recorded at 10 kHz (the sensor's decimation), RK4 must match a DOP853
    reference sampled at 2.56 MHz and decimated the same way. Point samples of y1'' at the
    step place each jump on the step grid and alias it into the band: 60 % error (the
    check below fails on them); the hat-weighted output meets 1 %."""
    from gearml.physics.stiffness import mesh_stiffness
    from gearml.signals.sensor import decimate_to_rate

    sq = gear_pair_preset("spectraquest_32_80")
    k = mesh_stiffness(sq)
    params = dyn.dynamic_preset("physical", sq, k.mean_n_per_m)
    speed = SpeedProfile.constant(1800.0, 1.0, initial_angle_rad=0.3)
    duration = 0.02
    t_ref = np.arange(int(round(duration * 2.56e6)) + 1) / 2.56e6
    ref = dyn.solve_reference(sq, params, k, speed, 5.0, t_ref)
    x_ref = decimate_to_rate(ref.pinion_accel_m_s2, 2.56e6, 1e4)
    centre = slice(60, x_ref.size - 20)  # away from the FIR's edges and the start

    def recorded():
        res = dyn.simulate_dynamics(sq, params, k, speed, 5.0, duration)
        return decimate_to_rate(res.pinion_accel_m_s2, 1.0 / dyn.DEFAULT_STEP_S["rk4"], 1e4)

    err = rel_l2(recorded()[centre], x_ref[centre])
    assert err <= 0.01, f"relative L2 error at 10 kHz {err:.3%}"
    monkeypatch.setattr(dyn, "RK4_RAMP_STEPS", 1e-9)  # point samples, no sub-steps
    assert rel_l2(recorded()[centre], x_ref[centre]) > 0.2


def test_rk4_hat_output_is_the_second_difference_of_y1():
    """With sub-steps on, y1'' is output as (y1(t+h) - 2 y1(t) + y1(t-h)) / h^2 exactly."""
    from gearml.physics.stiffness import mesh_stiffness

    sq = gear_pair_preset("spectraquest_32_80")
    k = mesh_stiffness(sq)
    params = dyn.dynamic_preset("physical", sq, k.mean_n_per_m)
    res = dyn.simulate_dynamics(sq, params, k, SpeedProfile.constant(1800.0, 1.0), 5.0, 0.005)
    y, h = res.q[:, 0], res.time_s[1] - res.time_s[0]
    dd = (y[2:] - 2 * y[1:-1] + y[:-2]) / h**2
    np.testing.assert_allclose(res.pinion_accel_m_s2[1:-1], dd, rtol=0, atol=1e-9 * np.abs(dd).max())


def test_with_coupling_stiffness_matches_the_preset_and_the_rigid_mesh_chain(pair, physical):
    """k_c = 4.4e4 reproduces the physical preset's couplings; a soft coupling (400 N m/rad)
    leaves the mesh rigid against it, so the two lowest modes are those of the three-inertia
    torsional chain motor - gear pair (referred to the pinion) - load."""
    from gearml.physics.stiffness import mesh_stiffness

    same = dyn.with_coupling_stiffness(physical, pair, 4.4e4)
    assert (same.kp_n_m_per_rad, same.cp_n_m_s_per_rad, same.cg_n_m_s_per_rad) == \
        (physical.kp_n_m_per_rad, physical.cp_n_m_s_per_rad, physical.cg_n_m_s_per_rad)
    k = 400.0
    soft = dyn.with_coupling_stiffness(physical, pair, k)
    n = pair.wheel.teeth / pair.pinion.teeth
    j_gear = soft.j1_kg_m2 + soft.j2_kg_m2 / n**2          # the pair, at the pinion
    jl = soft.jl_kg_m2 / n**2                               # the load, at the pinion
    kg = k / n**2
    M = np.diag([soft.jm_kg_m2, j_gear, jl])
    K = np.array([[k, -k, 0.0], [-k, k + kg, -kg], [0.0, -kg, kg]])
    w2 = np.sort(scipy.linalg.eigh(K, M, eigvals_only=True))[1:]
    chain_hz = np.sqrt(w2) / (2 * math.pi)
    fn = dyn.modal_analysis(soft, pair, mesh_stiffness(pair)).natural_frequency_hz[:2]
    np.testing.assert_allclose(fn, chain_hz, rtol=0.01)
    with pytest.raises(ValueError, match="stiffness_n_m_per_rad"):
        dyn.with_coupling_stiffness(physical, pair, -1.0)
