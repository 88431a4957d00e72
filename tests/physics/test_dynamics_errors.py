"""6-DOF dynamics driven by per-pair stiffness and composite errors, one-sided contact
(issue #14): against the linear model, the event-driven solve_ivp reference, closed-form
statics and the closed-form separation criterion."""

import math

import numpy as np
import pytest

from gearml.physics import dynamics as dyn
from gearml.physics.excitation import MeshExcitation
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.deviations import GearDeviations
from gearml.physics.stiffness import MeshStiffness, mesh_excitation, mesh_stiffness, pair_compliance

T_SEED = 11.9  # N m, the seed's operating torque


def pair_tables(pair, error=None, points_per_mesh=256):
    """Split the healthy TVMS of ``mesh_stiffness`` into its tooth pairs.

    Pair ``j`` (pinion tooth ``j mod Z1``) enters at pinion angle ``j * 2 pi / Z1`` and keeps
    slot ``j mod n_slots`` while in contact (``n_slots = ceil(eps) + 1``), so no slot ever
    holds two pairs at neighbouring grid angles. ``error(tooth, roll)`` gives its composite
    error (m) at ``roll`` mesh periods after entry (0 where omitted).
    """
    z1, n, eps = pair.pinion.teeth, points_per_mesh, pair.contact_ratio
    n_local = int(math.ceil(eps * n))
    local = np.arange(n_local)
    healthy = pair_compliance(pair, pair.contact_start_m
                              + pair.base_pitch_m * local / n).stiffness_n_per_m
    ns = int(math.ceil(eps)) + 1
    i = np.arange(z1 * n)
    mesh_idx, phase = np.divmod(i, n)
    k = np.zeros((i.size, ns))
    e = np.zeros((i.size, ns))
    for back in range(ns):  # the pair that entered `back` mesh periods ago
        roll = phase + back * n
        ok = (roll < n_local) & (roll < eps * n)
        engaged = mesh_idx - back
        slot = np.mod(engaged, ns)
        k[i[ok], slot[ok]] = healthy[roll[ok]]
        if error is not None:
            e[i[ok], slot[ok]] = error(np.mod(engaged[ok], z1), roll[ok] / n)
    return MeshExcitation(i * pair.mesh_period_rad / n, k, e, z1 * pair.mesh_period_rad)


def pitch_errors(pair, amplitude_m, seed=1):
    """A constant error per pinion tooth (pitch) plus a profile slope: ``error(tooth, roll)``."""
    rng = np.random.default_rng(seed)
    pitch = rng.uniform(-1, 1, pair.pinion.teeth) * amplitude_m
    slope = rng.uniform(-1, 1, pair.pinion.teeth) * 0.5e-6
    return lambda tooth, roll: pitch[tooth] + slope[tooth] * (roll - 0.8)


def one_slot(k, error_m, period_rad):
    e = np.asarray(error_m, dtype=float)
    return MeshExcitation(np.arange(e.size) * period_rad / e.size, np.full((e.size, 1), k),
                          e[:, None], period_rad)


def rel_l2(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def pair():
    return gear_pair_preset("seed_19_48")


@pytest.fixture(scope="module")
def tvms(pair):
    return mesh_stiffness(pair)


@pytest.fixture(scope="module")
def physical(pair, tvms):
    return dyn.dynamic_preset("physical", pair, tvms)


@pytest.fixture(scope="module")
def w_seed(pair):
    return T_SEED / pair.pinion.base_radius_m  # tooth force W = T / R1 (N)


# --------------------------------------------------------------------------- tables, statics


def test_pair_tables_sum_to_the_tvms(pair, tvms):
    exc = pair_tables(pair)
    assert exc.n_slots == 3
    np.testing.assert_allclose(exc.total_stiffness_n_per_m, tvms.stiffness_n_per_m, rtol=1e-14)
    # at most ceil(eps) = 2 pairs at a grid angle: single and double contact
    assert set(np.unique((exc.pair_stiffness_n_per_m > 0).sum(axis=1))) == {1, 2}


def test_excitation_at_interpolates_and_bridges_empty_slots():
    # slot 1 is out of contact at angles 2..4; its table holds junk (9) there
    k = np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 4.0]])
    e = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 9.0], [3.0, 9.0], [4.0, 9.0], [5.0, 5.0]])
    exc = MeshExcitation(np.arange(6.0), k, e, 6.0)
    kk, ee, slope = dyn.excitation_at(exc, np.array([0.5, 1.5, 2.5, 5.5]))
    np.testing.assert_allclose(kk[:, 0], 1.0)
    np.testing.assert_allclose(kk[:, 1], [2.0, 1.0, 0.0, 3.0])  # linear, periodic (5 -> 0)
    np.testing.assert_allclose(ee[:, 0], [0.5, 1.5, 2.5, 2.5])  # 5 -> 0 across the period
    np.testing.assert_allclose(slope[:, 0], [1.0, 1.0, 1.0, -5.0])
    # junk ignored: slot 1 runs straight from e = 1 (angle 1) to e = 5 (angle 5)
    np.testing.assert_allclose(ee[:, 1], [1.0, 1.5, 2.5, 3.0])


def test_static_mesh_deflection_closed_forms():
    k, e = np.array([1e8, 2e8, 0.0]), np.array([1e-6, 0.0, -7.0])  # slot 2 empty: ignored
    assert dyn.static_mesh_deflection(k, e, 0.0) == 0.0  # first pair to touch: min e in contact
    # only the 2e8 pair touches while delta <= 1e-6, i.e. W <= 200 N
    assert dyn.static_mesh_deflection(k, e, 100.0) == pytest.approx(100.0 / 2e8, rel=1e-12)
    # both touch: delta = (W + sum k e) / sum k
    assert dyn.static_mesh_deflection(k, e, 500.0) == pytest.approx((500.0 + 100.0) / 3e8,
                                                                     rel=1e-12)
    with pytest.raises(ValueError, match="force_n = -1.0"):
        dyn.static_mesh_deflection(k, e, -1.0)
    with pytest.raises(ValueError, match="no pair in contact"):
        dyn.static_mesh_deflection([0.0], [0.0], 1.0)


def test_static_deflection_with_errors_balances_the_forces(pair, physical, w_seed):
    p = physical
    r1 = pair.pinion.base_radius_m
    # zero errors: the linear static deflection
    q_lin = dyn.static_deflection(p, pair, 2.3e8, T_SEED)
    q = dyn.static_deflection_with_errors(p, pair, [1.5e8, 0.8e8], [0.0, 0.0], T_SEED)
    np.testing.assert_allclose(q, q_lin, rtol=1e-9, atol=1e-9 * np.abs(q_lin).max())
    # errors: K_s q + P w = F with w from the one-sided law at delta = P^T q
    for k, e, accel in (([1.5e8, 0.8e8], [2e-7, -1e-6], 0.0),    # both touch
                        ([1.5e8, 0.8e8], [-3e-6, 1e-6], 0.0),    # slot 1 open
                        ([1.5e8, 0.8e8], [2e-7, -1e-6], 300.0)):  # ramping up
        q = dyn.static_deflection_with_errors(p, pair, k, e, T_SEED, accel)
        P = dyn.mesh_vector(pair)
        d = P @ q
        w = float(np.sum(np.asarray(k) * np.maximum(d - np.asarray(e), 0.0)))
        f = (np.array([0, 0, 0, 0, T_SEED, -T_SEED * pair.wheel.base_radius_m / r1])
             + dyn._inertial_forcing(p, pair) * accel)
        resid = dyn.stiffness_matrix(p, pair, 0.0) @ q + P * w - f
        assert np.abs(resid).max() < 1e-9 * T_SEED / r1
        if accel == 0.0:
            assert w == pytest.approx(w_seed, rel=1e-10)


def test_generalized_alpha_step_contact_solve_is_exact():
    """The scalar contact problem of one generalized-alpha step, against its definition:
    w = sum_{delta1 > e_i} k_i [(delta1 - e_i) + mu (delta1' - e_i')] with delta1 = D - b w,
    delta1' = V - cc w; or, where no such w exists, delta1 on a contact edge e_j with w
    between the forces just below and just above it (the Filippov value)."""
    rng = np.random.default_rng(5)
    ns = dyn._SLOTS
    order = np.empty(ns, dtype=np.int64)
    kinds = {"predicted": 0, "scanned": 0, "edge": 0}
    for trial in range(3000):
        k = rng.uniform(0.5e8, 2e8, ns) * (rng.random(ns) < 0.75)
        k[0] = max(k[0], 1e8)
        e = rng.normal(0.0, 1e-6, ns)
        edot = rng.normal(0.0, 0.05, ns)
        mu = 5.4e-6
        tb = np.concatenate([k, e, k * (e + mu * edot)])[None, :]
        b, cc = 10 ** rng.uniform(-10, -8), 10 ** rng.uniform(-5, -3)
        D, V = rng.normal(0.0, 2e-6), rng.normal(0.0, 0.2)
        w_guess = rng.uniform(-100.0, 800.0)
        w = dyn._galpha_mesh_force(0, D, V, b, cc, mu, w_guess, tb, order)
        d1, v1 = D - b * w, V - cc * w

        def force(on):
            return float(np.sum(np.where(on, k * ((d1 - e) + mu * (v1 - edot)), 0.0)))

        on = (k > 0) & (d1 > e)
        if abs(w - force(on)) <= 1e-9 * (abs(w) + 1.0):
            dp = D - b * w_guess
            kinds["predicted" if np.array_equal(on, (k > 0) & (dp > e)) else "scanned"] += 1
            continue
        j = int(np.argmin(np.where(k > 0, np.abs(d1 - e), np.inf)))
        assert abs(d1 - e[j]) <= 1e-12 * (abs(e[j]) + 1e-9), trial
        below, above = on.copy(), on.copy()
        below[j], above[j] = False, True
        assert force(below) - 1e-9 <= w <= force(above) + 1e-9, trial
        kinds["edge"] += 1
    assert min(kinds.values()) > 0, kinds  # every branch exercised


# --------------------------------------------------------------------------- vs the linear path


# generalized-alpha's run takes 7 s: slow (CI runs it); RK4 keeps the check in the fast set
@pytest.mark.parametrize("method", ["rk4", pytest.param("generalized_alpha", marks=pytest.mark.slow)])
def test_zero_errors_match_the_mesh_stiffness_path(pair, physical, tvms, method):
    speed = SpeedProfile.ramp(350.0, 450.0, 0.03, fluctuation_rel=0.01,
                              fluctuation_band_hz=(50.0, 300.0), seed=2)
    exc = pair_tables(pair)
    lin = dyn.simulate_dynamics(pair, physical, tvms, speed, T_SEED, 0.03, method=method)
    res = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 0.03, method=method)
    assert lin.mesh_force_n is None and lin.pairs_in_contact is None
    assert rel_l2(res.pinion_accel_m_s2, lin.pinion_accel_m_s2) < 1e-9
    np.testing.assert_allclose(res.q, lin.q, rtol=0, atol=1e-9 * np.abs(lin.q).max())
    np.testing.assert_allclose(res.mesh_stiffness_n_per_m, lin.mesh_stiffness_n_per_m, rtol=1e-12)
    # never separates; the force is the linear k (delta + mu delta')
    assert set(np.unique(res.pairs_in_contact)) == {1, 2}
    d, dd = lin.q @ dyn.mesh_vector(pair), lin.qdot @ dyn.mesh_vector(pair)
    np.testing.assert_allclose(res.mesh_force_n,
                               lin.mesh_stiffness_n_per_m * (d + physical.mesh_damping_s * dd),
                               rtol=1e-7)


def test_reference_zero_errors_matches_the_linear_reference(pair, physical, tvms):
    speed = SpeedProfile.constant(450.0)
    t = np.arange(0, 161) / 16e3
    lin = dyn.solve_reference(pair, physical, tvms, speed, T_SEED, t)
    res = dyn.solve_reference(pair, physical, pair_tables(pair), speed, T_SEED, t)
    assert rel_l2(res.pinion_accel_m_s2, lin.pinion_accel_m_s2) < 2e-5  # both at rtol 1e-9


# --------------------------------------------------------------------------- vs solve_ivp

CASES = {
    # pitch errors ~1 um at the seed torque (static deflection 1.7 um): contact changes
    # between pairs but the mesh never separates
    "errors_loaded": (1e-6, T_SEED),
    # the same errors at 2 N m (static deflection 0.3 um): pairs open, and the teeth
    # separate completely (free flight, then impact)
    "errors_separation": (1e-6, 2.0),
    # 3 um pitch errors with corner contact in the one-sided contact (mesh_excitation
    # contact_extension="loaded"): advanced teeth touch early on their tip corners
    "corner_contact": (3e-6, T_SEED),
}


def case_excitation(pair, name, amp):
    if name != "corner_contact":
        return pair_tables(pair, pitch_errors(pair, amp))
    f = np.random.default_rng(1).uniform(-1, 1, pair.pinion.teeth) * amp / math.cos(pair.pressure_angle_rad)
    dev = GearDeviations.from_cumulative_pitch(f)
    return mesh_excitation(pair, deviations=(dev, None), contact_extension="loaded")


@pytest.fixture(scope="module")
def reference_runs(pair, physical):
    """The DOP853 (rtol 1e-9) reference per case, computed once for both compiled solvers."""
    out = {}
    speed = SpeedProfile.constant(400.0)
    t = np.arange(6401) / 160e3  # 0.04 s: five mesh periods
    for name, (amp, torque) in CASES.items():
        exc = case_excitation(pair, name, amp)
        out[name] = exc, speed, torque, dyn.solve_reference(pair, physical, exc, speed, torque, t)
    return out


@pytest.mark.slow   # its DOP853 references take 9 s; test_separation_agrees_with_the_reference stays fast
@pytest.mark.parametrize("method", ["rk4", "generalized_alpha"])
@pytest.mark.parametrize("case", list(CASES))
def test_solvers_match_solve_ivp_with_errors(pair, physical, reference_runs, method, case):
    exc, speed, torque, ref = reference_runs[case]
    every = 1 if method == "rk4" else 4  # both on the 160 kHz grid of the reference
    res = dyn.simulate_dynamics(pair, physical, exc, speed, torque, 0.04, method=method,
                                output_every=every)
    np.testing.assert_allclose(res.time_s, ref.time_s, atol=1e-12)
    # the same tolerance as the linear model's tests (tests/physics/test_dynamics.py)
    err = rel_l2(res.pinion_accel_m_s2, ref.pinion_accel_m_s2)
    assert err <= 0.005, f"{method}/{case}: relative L2 error of y1'' {err:.3%}"
    assert rel_l2(res.mesh_force_n, ref.mesh_force_n) <= 0.005
    np.testing.assert_allclose(res.mesh_deflection_m, ref.mesh_deflection_m, rtol=0,
                               atol=0.01 * np.abs(ref.mesh_deflection_m).max())
    assert np.mean(res.pairs_in_contact == ref.pairs_in_contact) > 0.995
    counts = np.bincount(ref.pairs_in_contact, minlength=3)
    if case == "errors_separation":
        assert counts[0] > 10, counts  # the teeth separate ...
        assert np.abs(ref.mesh_force_n[ref.pairs_in_contact == 0]).max() == 0.0  # ... F = 0
        assert np.all(res.mesh_force_n[res.pairs_in_contact == 0] == 0.0)
    else:
        assert counts[0] == 0 and counts[2] > 0, counts


@pytest.mark.slow   # a Radau solve through separation: 6 s
def test_reference_dop853_agrees_with_radau_through_separation(pair, physical, reference_runs):
    """The reference is trustworthy: two unrelated integrators agree through the contact
    changes (a free flight and impact lies in this window)."""
    exc, speed, torque, ref = reference_runs["errors_separation"]
    sel = slice(3200, 4801)  # 20-30 ms
    first = np.flatnonzero(ref.pairs_in_contact == 0)
    assert np.any((first >= sel.start) & (first < sel.stop))
    # the Radau run starts from the DOP853 state at 20 ms
    t = ref.time_s[sel]
    speed2 = SpeedProfile.constant(400.0, initial_angle_rad=float(speed.angle_rad(t[0])))
    model = dyn.ContactGearModel(pair, physical, exc, speed2, torque)
    x0 = np.concatenate([ref.q[sel.start], ref.qdot[sel.start]])
    atol = 1e-9 * np.concatenate([np.full(6, 1e-7), np.full(6, 1e-7 * 2 * np.pi * 6e3)])
    rad = dyn._solve_contact(model, x0, t - t[0], "Radau", 1e-9, atol, True)
    assert rel_l2(rad.pinion_accel_m_s2, ref.pinion_accel_m_s2[sel]) < 1e-4
    np.testing.assert_array_equal(rad.pairs_in_contact[1:], ref.pairs_in_contact[sel][1:])


# --------------------------------------------------------------------------- quasi-static TE


@pytest.fixture(scope="module")
def slow_grid(pair):
    """A speed at which one table cell lasts 1600 RK4 steps (10 ms): output samples every
    1600 steps fall on the table's grid angles; 2.56 s per mesh period, so the errors vary
    at 0.4 Hz, far below the 370 Hz first mode (quasi-static)."""
    cell_rad = pair.mesh_period_rad / 256
    omega = cell_rad / (1600 * dyn.DEFAULT_STEP_S["rk4"])
    return SpeedProfile.constant(omega / (2 * np.pi / 60.0), 10.0), 1600


def static_te_on_grid(exc, idx, force):
    """Independent quasi-static TE at table rows ``idx``: bisection on
    sum_i k_i max(delta - e_i, 0) = force over the raw table rows."""
    k = exc.pair_stiffness_n_per_m[idx]
    e = exc.pair_error_m[idx]
    lo = np.min(np.where(k > 0, e, np.inf), axis=1)
    hi = lo + force / k.sum(axis=1) + np.ptp(e, axis=1) + 1e-6
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        f = np.sum(k * np.maximum(mid[:, None] - e, 0.0), axis=1)
        lo, hi = np.where(f < force, mid, lo), np.where(f < force, hi, mid)
    return 0.5 * (lo + hi)


def test_quasi_static_te_unloaded_is_the_first_touching_pairs_error(pair, physical, slow_grid):
    speed, every = slow_grid
    err = lambda tooth, roll: (0.8e-6 * np.sin(2 * np.pi * (roll + 0.1 * tooth))
                               + 0.3e-6 * np.cos(tooth))
    exc = pair_tables(pair, err)
    torque = 1e-3  # W = 0.035 N: static deflection ~2e-10 m against errors ~1e-6 m
    res = dyn.simulate_dynamics(pair, physical, exc, speed, torque, 2.6, output_every=every)
    idx = np.rint(speed.angle_rad(res.time_s) / exc.step_rad).astype(int) % exc.pinion_angle_rad.size
    k, e = exc.pair_stiffness_n_per_m[idx], exc.pair_error_m[idx]
    first = np.min(np.where(k > 0, e, np.inf), axis=1)  # the first pair to touch
    np.testing.assert_allclose(res.mesh_deflection_m, first, rtol=0, atol=2e-9)
    # and double contact really is single contact here: one pair carries the tiny load
    double = (k > 0).sum(axis=1) == 2
    assert double.sum() > 50 and np.all(res.pairs_in_contact[double] >= 1)
    assert np.mean(res.pairs_in_contact[double] == 1) > 0.9


def test_quasi_static_te_loaded_is_deflection_plus_load_shared_error(pair, physical, slow_grid,
                                                                      w_seed):
    speed, every = slow_grid
    err = lambda tooth, roll: 0.3e-6 * np.sin(2 * np.pi * (roll + 0.1 * tooth))
    exc = pair_tables(pair, err)
    res = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 2.6, output_every=every)
    idx = np.rint(speed.angle_rad(res.time_s) / exc.step_rad).astype(int) % exc.pinion_angle_rad.size
    k, e = exc.pair_stiffness_n_per_m[idx], exc.pair_error_m[idx]
    expected = static_te_on_grid(exc, idx, w_seed)
    np.testing.assert_allclose(res.mesh_deflection_m, expected, rtol=0, atol=2e-9)
    # while every pair touches: W / sum k + sum k e / sum k
    ks = k.sum(axis=1)
    all_touch = np.all((k == 0) | (expected[:, None] > e), axis=1)
    assert all_touch.mean() > 0.99
    shared = w_seed / ks + (k * e).sum(axis=1) / ks
    np.testing.assert_allclose(res.mesh_deflection_m[all_touch], shared[all_touch], rtol=0,
                               atol=2e-9)
    np.testing.assert_allclose(res.mesh_force_n, w_seed, rtol=2e-3)
    # every pair in the zone touches (a sample exactly on an entry or exit angle may see the
    # leaving pair's last 1e-12 of a cell: skip those)
    n = exc.pinion_angle_rad.size
    on = exc.pair_stiffness_n_per_m > 0
    steady = np.all(on[(idx - 1) % n] == on[idx], axis=1) & np.all(on[(idx + 1) % n] == on[idx], axis=1)
    assert steady.mean() > 0.95
    np.testing.assert_array_equal(res.pairs_in_contact[steady], on[idx][steady].sum(axis=1))


@pytest.mark.parametrize("gap_ratio, touching", [(0.7, 2), (1.3, 1)])
def test_pair_opens_when_its_extra_error_exceeds_the_other_pairs_deflection(
        pair, physical, w_seed, gap_ratio, touching):
    """Two constant pairs, errors 0 and g: pair b stays closed iff g < W / k_a."""
    ka, kb = 1.5e8, 1.0e8
    g = gap_ratio * w_seed / ka
    n = 64
    exc = MeshExcitation(np.arange(n) * 0.1 / n, np.tile([ka, kb], (n, 1)),
                         np.tile([0.0, g], (n, 1)), 0.1)
    for method in dyn.METHODS:
        res = dyn.simulate_dynamics(pair, physical, exc, SpeedProfile.constant(500.0), T_SEED,
                                    0.01, method=method, output_every=8)
        assert np.all(res.pairs_in_contact == touching)
        d = w_seed / ka if touching == 1 else (w_seed + kb * g) / (ka + kb)
        np.testing.assert_allclose(res.mesh_deflection_m, d, rtol=1e-9)
        np.testing.assert_allclose(res.mesh_force_n, w_seed, rtol=1e-9)


# --------------------------------------------------------------------------- separation


def step_error(n, step_m):
    """Error over one table period: 0, a sharp step of ``step_m`` (one grid cell) at cell
    n/8, held to 3n/8, then a slow return to 0 by 7n/8 (quasi-static: no rebound)."""
    e = np.zeros(n)
    a, b, c = n // 8, 3 * n // 8, 7 * n // 8
    e[a + 1:b] = step_m
    e[b:c] = step_m * (1.0 - np.arange(c - b) / (c - b))
    return e, a


# one pinion revolution, 19 x 256 cells: a cell lasts 24.7 us at 500 rpm (a fraction of the
# 3-6 kHz mesh modes' periods: the step is sharp), the step comes at 15 ms, holds to 45 ms
SEP_N, SEP_K, SEP_RPM = 19 * 256, 2.45e8, 500.0


@pytest.mark.parametrize("method", ["rk4", "generalized_alpha"])
@pytest.mark.parametrize("ratio, separates", [(1.5, True), (0.5, False), (0.0, False)])
def test_separation_exactly_where_the_closed_form_says(pair, physical, w_seed, method, ratio,
                                                       separates):
    """An error step s (material missing) takes s off the compression W/k at once: the pair
    opens iff s > W/k; the dynamic response only restores the compression afterwards."""
    e, a = step_error(SEP_N, ratio * w_seed / SEP_K)
    exc = one_slot(SEP_K, e, 2 * np.pi)
    speed = SpeedProfile.constant(SEP_RPM)
    every = 1 if method == "rk4" else 4
    res = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 0.12, method=method,
                                output_every=every)
    cell = speed.angle_rad(res.time_s) / exc.step_rad
    cell_s = exc.step_rad / speed.start_rad_s
    open_ = res.pairs_in_contact == 0
    assert open_.any() == separates
    if separates:
        # only just after the step (within a few periods of the 3-6 kHz mesh modes: 1 ms)
        assert np.all((cell[open_] > a) & (cell[open_] < a + 1e-3 / cell_s))
        assert np.all(res.mesh_force_n[open_] == 0.0)
    else:
        assert res.mesh_force_n.min() > 0.3 * w_seed
    # the compression W/k returns once the transient has decayed (20-28 ms after the step)
    late = (cell > a + 0.020 / cell_s) & (cell < a + 0.028 / cell_s)
    np.testing.assert_allclose(res.mesh_deflection_m[late] - ratio * w_seed / SEP_K,
                               w_seed / SEP_K, rtol=0.02)


def test_separation_agrees_with_the_reference(pair, physical, w_seed):
    e, a = step_error(SEP_N, 1.5 * w_seed / SEP_K)
    exc = one_slot(SEP_K, e, 2 * np.pi)
    speed = SpeedProfile.constant(SEP_RPM, initial_angle_rad=(a - 40) * exc.step_rad)
    ref = None
    for method, every in (("rk4", 1), ("generalized_alpha", 4)):
        res = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 4e-3, method=method,
                                    output_every=every)
        if ref is None:
            ref = dyn.solve_reference(pair, physical, exc, speed, T_SEED, res.time_s)
            assert (ref.pairs_in_contact == 0).sum() >= 3  # a free flight of ~20 us
        assert rel_l2(res.pinion_accel_m_s2, ref.pinion_accel_m_s2) <= 0.005
        np.testing.assert_allclose(res.mesh_deflection_m, ref.mesh_deflection_m, rtol=0,
                                   atol=0.005 * np.abs(ref.mesh_deflection_m).max())
        np.testing.assert_array_equal(res.pairs_in_contact, ref.pairs_in_contact)


# --------------------------------------------------------------------------- batch, validation


def test_batch_with_errors_matches_single_runs(pair, physical):
    excs = [pair_tables(pair, pitch_errors(pair, 1e-6, seed=s)) for s in (3, 4)]
    speeds = [SpeedProfile.constant(420.0), SpeedProfile.ramp(300.0, 400.0, 0.01, seed=1,
                                                              fluctuation_rel=0.01,
                                                              fluctuation_band_hz=(100, 400))]
    torques = [3.0, 8.0]
    out = dyn.simulate_dynamics_batch(pair, physical, excs, speeds, torques, 0.01)
    for b in range(2):
        one = dyn.simulate_dynamics(pair, physical, excs[b], speeds[b], torques[b], 0.01)
        np.testing.assert_array_equal(out.pinion_accel_m_s2[b], one.pinion_accel_m_s2)
        np.testing.assert_array_equal(out.mesh_force_n[b], one.mesh_force_n)
        np.testing.assert_array_equal(out.pairs_in_contact[b], one.pairs_in_contact)
        # (one run's is q @ P in numpy, the batch's from the kernel: rounding only)
        np.testing.assert_allclose(out.mesh_deflection_m[b], one.mesh_deflection_m, rtol=0,
                                   atol=1e-12 * np.abs(one.mesh_deflection_m).max())
    bare = dyn.simulate_dynamics_batch(pair, physical, excs, speeds, torques, 0.01,
                                       store_extras=False)
    assert bare.mesh_force_n is None and bare.pairs_in_contact is None
    np.testing.assert_array_equal(bare.pinion_accel_m_s2, out.pinion_accel_m_s2)


def test_validation(pair, physical, tvms):
    exc = pair_tables(pair)
    sp = SpeedProfile.constant(400.0)
    with pytest.raises(ValueError, match="one kind"):
        dyn.simulate_dynamics_batch(pair, physical, [tvms, exc], sp, T_SEED, 0.01)
    n = 8
    five = MeshExcitation(np.arange(n) / n, np.ones((n, 5)), np.zeros((n, 5)), 1.0)
    with pytest.raises(ValueError, match="1 to 4 slots"):
        dyn.simulate_dynamics(pair, physical, five, sp, T_SEED, 0.01)
    gap = MeshExcitation(np.arange(n) / n, np.r_[np.ones(7), 0.0][:, None], np.zeros((n, 1)), 1.0)
    with pytest.raises(ValueError, match="a pair in contact"):
        dyn.simulate_dynamics(pair, physical, gap, sp, T_SEED, 0.01)
    with pytest.raises(ValueError, match="MeshStiffness or a MeshExcitation"):
        dyn.simulate_dynamics(pair, physical, 2.45e8, sp, T_SEED, 0.01)
    assert isinstance(tvms, MeshStiffness)


@pytest.mark.parametrize("ratio", [2.0, 2.5, 3.0])
def test_rk4_hard_impact_with_contact_substeps(pair, physical, w_seed, ratio, monkeypatch):
    """A one-pair mesh opened by a sharp error step of 2-3 W/k (free flight, then impact):
    RK4 at the default step retakes as sub-steps the steps over which the contact changes
    or the error's slope jumps (the damping force jumps at both), and stays within the
    linear model's 0.5 %. Without the sub-steps it is locally first order there (up to
    3.5 % here at 2.5 W/k)."""
    e, a = step_error(SEP_N, ratio * w_seed / SEP_K)
    exc = one_slot(SEP_K, e, 2 * np.pi)
    speed = SpeedProfile.constant(SEP_RPM, initial_angle_rad=(a - 40) * exc.step_rad)
    res = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 4e-3)
    ref = dyn.solve_reference(pair, physical, exc, speed, T_SEED, res.time_s)
    assert (ref.pairs_in_contact == 0).sum() >= 5
    err = rel_l2(res.pinion_accel_m_s2, ref.pinion_accel_m_s2)
    assert err <= 0.005, f"{ratio} W/k: relative L2 error of y1'' {err:.3%}"
    np.testing.assert_allclose(res.mesh_deflection_m, ref.mesh_deflection_m, rtol=0,
                               atol=0.002 * np.abs(ref.mesh_deflection_m).max())
    monkeypatch.setattr(dyn, "RK4_CONTACT_SUBSTEPS", 1)
    plain = dyn.simulate_dynamics(pair, physical, exc, speed, T_SEED, 4e-3)
    assert rel_l2(plain.pinion_accel_m_s2, ref.pinion_accel_m_s2) > 1.5 * err


@pytest.mark.slow
def test_a_recording_with_errors_does_not_depend_on_its_batch_neighbours(tmp_path):
    """A recording is a function of its own spec: rig_sim_errors recording 13 simulated alone
    and after its shard neighbour 12 gives the same bits. (The RK4 cell tables of a batch were once
    packed end to end, and the first cell's slope jump of one recording read the previous
    recording's last row: this recording came out differently in its shard.)"""
    import hashlib

    from gearml._app import compose_config
    from gearml.datasets.design import build_design
    from gearml.datasets.generation import simulate_shard

    cfg = compose_config("generate", ["experiment=rig_sim_errors", f"data_root={tmp_path}"])
    _, specs = build_design(cfg)
    alone = simulate_shard(specs[13:14], cfg["dynamics"])[0]
    in_shard = simulate_shard(specs[12:14], cfg["dynamics"])[1]   # after recording 12, as in its shard
    digest = lambda a: hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()  # noqa: E731
    assert digest(alone) == digest(in_shard)


@pytest.mark.slow   # an event-driven DOP853 solve of 2 ms at 1800 rpm: about 6 s
def test_rk4_with_errors_records_fast_engagement_jumps_like_solve_ivp(monkeypatch):
    """The contact path at the 32/80 pair's 1800 rpm (tables crossed in 0.65 RK4 steps per
    cell): ISO grade-5 deviations with corner contact at 9 N m (no separation). Its y1''
    output is the hat-weighted mean (:func:`gearml.physics.dynamics.rk4_jump_substeps`):
    against the same mean of the event-driven reference's y1 within 1 %; the point samples
    (sub-steps off) are 4 % off it, a jump per engagement placed on the step grid."""
    from gearml.physics.deviations import draw_pair_deviations

    sq = gear_pair_preset("spectraquest_32_80")
    params = dyn.dynamic_preset("physical", sq, mesh_stiffness(sq).mean_n_per_m)
    exc = mesh_excitation(sq, (), draw_pair_deviations(sq, 5, 0), contact_extension="loaded")
    speed = SpeedProfile.constant(1800.0, 1.0)
    res = dyn.simulate_dynamics(sq, params, exc, speed, 9.0, 0.002)
    assert res.pairs_in_contact.min() >= 1
    ref = dyn.solve_reference(sq, params, exc, speed, 9.0, res.time_s)
    y, h = ref.q[:, 0], res.time_s[1] - res.time_s[0]
    hat_ref = (y[2:] - 2 * y[1:-1] + y[:-2]) / h**2
    err = rel_l2(res.pinion_accel_m_s2[1:-1], hat_ref)
    assert err <= 0.01, f"relative L2 error {err:.3%}"
    assert rel_l2(res.mesh_deflection_m, ref.mesh_deflection_m) <= 0.005
    monkeypatch.setattr(dyn, "RK4_RAMP_STEPS", 1e-9)
    old = dyn.simulate_dynamics(sq, params, exc, speed, 9.0, 0.002)
    assert rel_l2(old.pinion_accel_m_s2[1:-1], hat_ref) > 0.02


def test_table_windows_give_the_whole_tables_results_bit_for_bit(monkeypatch):
    """RK4 builds only the rows of a hunting-period table that a recording visits
    (``dynamics._TABLE_WINDOWS``): the same signals, forces and contact counts, bit for bit,
    as the whole table -- constant and ramped speed, a window that wraps round the period,
    corner contact, and a recording longer than the table (whole table)."""
    from gearml.physics.deviations import draw_pair_deviations

    pair = gear_pair_preset("seed_19_48")
    params = dyn.dynamic_preset("physical", pair, mesh_stiffness(pair).mean_n_per_m)
    hunting = 2 * math.pi * pair.wheel.teeth  # the table's period: 48 pinion revolutions
    cases = [
        (mesh_excitation(pair, (), draw_pair_deviations(pair, 6, 0)),
         SpeedProfile.constant(400.0, 1.0, fluctuation_rel=0.01, seed=1, initial_angle_rad=0.3), 0.2),
        (mesh_excitation(pair, (), draw_pair_deviations(pair, 8, 1), contact_extension="loaded"),
         SpeedProfile.ramp(200.0, 600.0, 0.3, initial_angle_rad=hunting - 0.05), 0.3),
        (mesh_excitation(pair, (), draw_pair_deviations(pair, 5, 2)),
         SpeedProfile.constant(600.0, 1.0), 0.2),
    ]
    excs, speeds, durs = zip(*cases)
    rows = [np.shape(x.pair_stiffness_n_per_m)[0] for x in excs]
    wins = [dyn._table_window(r, np.shape(x.pair_stiffness_n_per_m)[1], x.period_rad,
                              pair.mesh_period_rad, sp, d) for r, x, sp, d in zip(rows, excs, speeds, durs)]
    assert all(w[1] < r for w, r in zip(wins, rows))            # windows, not whole tables
    assert wins[1][0] + wins[1][1] > rows[1]                     # ... one of them wraps
    # a recording longer than its table's period takes the whole table
    assert dyn._table_window(rows[0], 3, excs[0].period_rad, pair.mesh_period_rad,
                             SpeedProfile.constant(600.0, 1.0), 5.0) == (0, rows[0])
    for exc, sp, d in cases:
        monkeypatch.setattr(dyn, "_TABLE_WINDOWS", True)
        a = dyn.simulate_dynamics(pair, params, exc, sp, 8.0, d)
        monkeypatch.setattr(dyn, "_TABLE_WINDOWS", False)
        b = dyn.simulate_dynamics(pair, params, exc, sp, 8.0, d)
        np.testing.assert_array_equal(a.pinion_accel_m_s2, b.pinion_accel_m_s2)
        np.testing.assert_array_equal(a.mesh_force_n, b.mesh_force_n)
        np.testing.assert_array_equal(a.pairs_in_contact, b.pairs_in_contact)


def test_store_force_alone_is_the_extras_force_and_zero_exactly_where_separated():
    """``store_force`` keeps the mesh force without the per-step contact count; the force is
    that of the full extras, bit for bit, and 0 exactly at the steps where no pair touches
    (what simulate_batch's separated share counts)."""
    from gearml.physics.deviations import draw_pair_deviations

    pair = gear_pair_preset("seed_19_48")
    params = dyn.dynamic_preset("physical", pair, mesh_stiffness(pair).mean_n_per_m)
    excs = [mesh_excitation(pair, (), draw_pair_deviations(pair, g, g)) for g in (6, 9)]
    speeds = [SpeedProfile.constant(r, 1.0) for r in (300.0, 500.0)]
    full = dyn.simulate_dynamics_batch(pair, params, excs, speeds, [2.0, 2.0], 0.1)
    lite = dyn.simulate_dynamics_batch(pair, params, excs, speeds, [2.0, 2.0], 0.1,
                                       store_extras=False, store_force=True)
    assert lite.pairs_in_contact is None and lite.mesh_deflection_m is None
    np.testing.assert_array_equal(lite.mesh_force_n, full.mesh_force_n)
    np.testing.assert_array_equal(lite.pinion_accel_m_s2, full.pinion_accel_m_s2)
    separated = full.pairs_in_contact == 0
    assert separated.sum() > 10                      # the case separates ...
    np.testing.assert_array_equal(lite.mesh_force_n == 0.0, separated)
