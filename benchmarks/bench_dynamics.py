"""6-DOF dynamics: compiled fixed-step solvers against scipy.integrate.solve_ivp.

    .venv/bin/python benchmarks/bench_dynamics.py [--duration 1.0] [--batch 64]
        [--pitch-um 1.0] [--errors-duration 0.1] [--repeats 3] [--errors-batch-only]

1 s of signal, ``physical`` preset on ``seed_19_48``, 500 rpm, 11.9 N m, output 20 kHz
(as in the physics notes Sec. 4). The mesh stiffness is the potential-energy table from
``gearml.physics.stiffness.mesh_stiffness``.

* Reference: DOP853 at rtol 1e-9 (atol scaled per component).
* Compared in the same run: solve_ivp RK45 (rtol 1e-6) and LSODA (rtol 1e-6, analytic
  Jacobian); compiled RK4 at 12.5 and 6.25 us; compiled generalized-alpha (default step).
* Error: relative L2 of the pinion bearing acceleration y1'' against the reference.
* Batch throughput: ``--batch`` recordings of ``--duration`` s (300-600 rpm, 5-12 N m,
  1 % speed fluctuation), all numba threads; dynamics alone, then dynamics plus the
  sensor chain (``gearml.signals.sensor.SensorModel``: housing, decimation to 10 kHz,
  noise) when that module is importable.
* Gear errors (issue #14): the same TVMS split into its tooth pairs (a
  ``MeshExcitation``, one-sided contact per pair) with a composite error per pair (a pitch
  error uniform in +-``--pitch-um`` per pinion tooth plus a profile slope of +-0.5 um over
  the contact). Accuracy of RK4 and generalized-alpha against the event-driven DOP853
  reference (rtol 1e-9) over ``--errors-duration`` s, at 11.9 N m (pairs change, no
  separation) and at 2 N m (pairs open, the teeth separate); then the batch above run
  with errors on (each recording its own errors) against the same batch with errors off
  (the MeshStiffness path), in the same run, interleaved, best of ``--repeats`` each:
  ``errors_throughput_ratio`` = on / off. ``--errors-batch-only`` runs only this
  comparison (no reference solves); ``--iso-grades 5 8`` draws ISO 1328 deviations of both gears per recording
  (hunting-period tables, as ``generate errors=iso1328``); ``--contact-extension loaded`` builds the errors batch
  with ``mesh_excitation(contact_extension="loaded")`` (pitch errors, corner contact in the
  one-sided contact). The 1-minute load average before and after is printed
  with it (``os.getloadavg``): the machine is shared.

Numba compile time is excluded: every compiled path is warmed up first. Wall times of
compiled paths are the best of 3 runs; solve_ivp runs once.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numba
import numpy as np

from gearml.physics import dynamics as dyn
from gearml.physics.excitation import MeshExcitation
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.deviations import GearDeviations, draw_pair_deviations
from gearml.physics.stiffness import mesh_excitation, mesh_stiffness, pair_compliance

OUT_HZ = 20_000.0


def get_table(pair):
    return mesh_stiffness(pair), "potential-energy mesh_stiffness(seed_19_48)"


def pair_excitation(pair, pitch_m, seed, points_per_mesh=256):
    """The healthy TVMS of ``mesh_stiffness`` split into its tooth pairs (slot = engagement
    mod n_slots), each pair with a pitch error and a profile slope. A stand-in for the
    gear-pair builder of the ISO 1328 branch, so that this benchmark stands alone."""
    z1, n, eps = pair.pinion.teeth, points_per_mesh, pair.contact_ratio
    n_local = int(math.ceil(eps * n))
    k_pair = pair_compliance(pair, pair.contact_start_m
                             + pair.base_pitch_m * np.arange(n_local) / n).stiffness_n_per_m
    rng = np.random.default_rng(seed)
    pitch = rng.uniform(-1, 1, z1) * pitch_m
    slope = rng.uniform(-1, 1, z1) * 0.5e-6
    ns = int(math.ceil(eps)) + 1
    i = np.arange(z1 * n)
    mesh_idx, phase = np.divmod(i, n)
    k = np.zeros((i.size, ns))
    e = np.zeros((i.size, ns))
    for back in range(ns):
        roll = phase + back * n
        ok = (roll < n_local) & (roll < eps * n)
        tooth = np.mod(mesh_idx - back, z1)
        slot = np.mod(mesh_idx - back, ns)
        k[i[ok], slot[ok]] = k_pair[roll[ok]]
        e[i[ok], slot[ok]] = pitch[tooth[ok]] + slope[tooth[ok]] * (roll[ok] / n - 0.8)
    return MeshExcitation(i * pair.mesh_period_rad / n, k, e, z1 * pair.mesh_period_rad)


def rel_err(a, ref):
    return float(np.linalg.norm(a - ref) / np.linalg.norm(ref))


def best_of(fn, n=3):
    best, out = np.inf, None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def batch_case(pair, params, table, B, dur):
    """The batch of the throughput figures: speeds, torques and the errors-off run."""
    rng = np.random.default_rng(0)
    speeds = [SpeedProfile.constant(float(rpm), dur, fluctuation_rel=0.01, seed=i)
              for i, rpm in enumerate(rng.uniform(300, 600, B))]
    torques = list(rng.uniform(5, 12, B))
    tables = [table] * B
    run_batch = lambda: dyn.simulate_dynamics_batch(pair, params, tables, speeds, torques, dur,
                                                    store_extras=False)
    return speeds, torques, run_batch


def errors_batch(pair, params, table, args):
    """Errors on vs off, same batch, same run (each recording its own errors), interleaved:
    on a shared machine the load drifts between runs. Returns the RESULT fields."""
    B, dur = args.batch, args.duration
    speeds, torques, run_batch = batch_case(pair, params, table, B, dur)
    if args.iso_grades:
        # ISO 1328 deviations of both gears drawn per recording (as errors=iso1328): the
        # table spans the hunting period (912 mesh periods for 19/48), not one revolution
        lo, hi = args.iso_grades
        t0 = time.perf_counter()
        excs = [mesh_excitation(pair, deviations=draw_pair_deviations(
                    pair, int(np.random.default_rng(b).integers(lo, hi + 1)), b),
                    contact_extension=args.contact_extension) for b in range(B)]
        print(f"mesh_excitation (hunting-period tables, {excs[0].pair_stiffness_n_per_m.shape[0]} rows): "
              f"{(time.perf_counter() - t0) / B * 1e3:.1f} ms per recording, deviations drawn included")
    elif args.contact_extension == "loaded":
        # the library's builder with corner contact in the one-sided contact (issue #14)
        excs = [mesh_excitation(pair, deviations=(GearDeviations.from_cumulative_pitch(
                    np.random.default_rng(b).uniform(-1, 1, pair.pinion.teeth) * args.pitch_um * 1e-6),
                    None), contact_extension="loaded") for b in range(B)]
    else:
        excs = [pair_excitation(pair, args.pitch_um * 1e-6, seed=b) for b in range(B)]
    run_batch_errors = lambda: dyn.simulate_dynamics_batch(pair, params, excs, speeds, torques,
                                                           dur, store_extras=False)
    run_batch()
    run_batch_errors()
    wall_off = wall_on = np.inf
    for _ in range(args.repeats):
        wall_off = min(wall_off, best_of(run_batch, 1)[0])
        wall_on = min(wall_on, best_of(run_batch_errors, 1)[0])
    thr_off, thr_on = B * dur / wall_off, B * dur / wall_on
    sep_frac = float(np.mean(dyn.simulate_dynamics_batch(
        pair, params, excs[:8], speeds[:8], torques[:8], 0.05).pairs_in_contact == 0))
    print(f"batch {B} x {dur:g} s, {numba.get_num_threads()} threads, best of {args.repeats} "
          f"interleaved: errors off (MeshStiffness) {wall_off:.3f} s -> {thr_off:.0f}, "
          f"errors on (MeshExcitation) {wall_on:.3f} s -> {thr_on:.0f} signal-s per wall-s: "
          f"ratio {thr_on / thr_off:.2f} (separated {sep_frac:.2%} of the time)")
    return (f"batch_errors_off_signal_s_per_s={thr_off:.0f} "
            f"batch_errors_signal_s_per_s={thr_on:.0f} errors_throughput_ratio={thr_on / thr_off:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--rpm", type=float, default=500.0)
    ap.add_argument("--pitch-um", type=float, default=1.0)
    ap.add_argument("--errors-duration", type=float, default=0.1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--errors-batch-only", action="store_true")
    ap.add_argument("--iso-grades", type=int, nargs=2, default=None, metavar=("LO", "HI"),
                    help="errors batch: ISO 1328 deviations of both gears, a grade in [LO, HI] "
                         "per recording (hunting-period tables, as generate errors=iso1328)")
    ap.add_argument("--contact-extension", choices=("none", "loaded"), default="none",
                    help="errors batch: pitch errors through mesh_excitation with corner contact")
    args = ap.parse_args()
    load_before = os.getloadavg()[0]

    pair = gear_pair_preset("seed_19_48")
    table, table_name = get_table(pair)
    params = dyn.dynamic_preset("physical", pair, table)
    speed = SpeedProfile.constant(args.rpm, args.duration)
    torque = 11.9
    dur = args.duration
    t_eval = np.arange(int(round(dur * OUT_HZ)) + 1) / OUT_HZ
    print(f"table: {table_name}; k min/mean/max = {table.stiffness_n_per_m.min():.4g} / "
          f"{table.mean_n_per_m:.4g} / {table.stiffness_n_per_m.max():.4g} N/m")
    modes = dyn.modal_analysis(params, pair, table)
    print("modes (Hz):", np.round(modes.natural_frequency_hz, 1), "damping:",
          np.round(modes.damping_ratio, 4))
    print(f"numba threads: {numba.get_num_threads()}; {dur:g} s at {args.rpm:g} rpm, "
          f"{torque} N m, output {OUT_HZ / 1e3:g} kHz")

    # warm-up (compile or load the numba cache): excluded from all timings
    for m in dyn.METHODS:
        dyn.simulate_dynamics(pair, params, table, speed, torque, 0.002, method=m)
    dyn.simulate_dynamics_batch(pair, params, table, [speed, speed], torque, 0.002,
                                store_extras=False)
    exc = pair_excitation(pair, args.pitch_um * 1e-6, seed=0)
    for m in dyn.METHODS:
        dyn.simulate_dynamics(pair, params, exc, speed, torque, 0.002, method=m)
    dyn.simulate_dynamics_batch(pair, params, exc, [speed, speed], torque, 0.002,
                                store_extras=False)

    if args.errors_batch_only:
        cmp = errors_batch(pair, params, table, args)
        print(f"\nRESULT {cmp} load_before={load_before:.2f} load_after={os.getloadavg()[0]:.2f}")
        return

    t0 = time.perf_counter()
    ref = dyn.solve_reference(pair, params, table, speed, torque, t_eval, "DOP853", rtol=1e-9)
    t_ref = time.perf_counter() - t0
    a_ref = ref.pinion_accel_m_s2
    print(f"reference DOP853 rtol 1e-9: {t_ref:.1f} s; rms y1'' = "
          f"{np.sqrt(np.mean(a_ref**2)):.4g} m/s^2")

    rows = {}
    for name, method in (("rk45", "RK45"), ("lsoda", "LSODA")):
        t0 = time.perf_counter()
        r = dyn.solve_reference(pair, params, table, speed, torque, t_eval, method, rtol=1e-6)
        rows[name] = (time.perf_counter() - t0, rel_err(r.pinion_accel_m_s2, a_ref))

    def compiled(method, step):
        every = int(round(1.0 / (OUT_HZ * step)))
        return lambda: dyn.simulate_dynamics(pair, params, table, speed, torque, dur,
                                             step_s=step, method=method, output_every=every)

    for name, method, step in (("rk4_12.5us", "rk4", 1 / 80e3), ("rk4_6.25us", "rk4", 1 / 160e3),
                               ("galpha", "generalized_alpha",
                                dyn.DEFAULT_STEP_S["generalized_alpha"])):
        wall, r = best_of(compiled(method, step))
        assert np.allclose(r.time_s, t_eval)
        rows[name] = (wall, rel_err(r.pinion_accel_m_s2, a_ref))

    print(f"\n{'method':<32}{'wall (s)':>10}{'error':>10}{'vs RK45':>10}{'vs LSODA':>10}")
    labels = {"rk45": "solve_ivp RK45 rtol 1e-6", "lsoda": "solve_ivp LSODA rtol 1e-6 +jac",
              "rk4_12.5us": "RK4 12.5 us (numba)", "rk4_6.25us": "RK4 6.25 us (numba, default)",
              "galpha": f"gen-alpha {dyn.DEFAULT_STEP_S['generalized_alpha'] * 1e6:.4g} us "
                        f"rho {dyn.DEFAULT_RHO_INF}"}
    for k, (w, e) in rows.items():
        print(f"{labels[k]:<32}{w:>10.4f}{e:>10.3%}{rows['rk45'][0] / w:>9.0f}x"
              f"{rows['lsoda'][0] / w:>9.0f}x")

    # batch throughput
    B = args.batch
    speeds, torques, run_batch = batch_case(pair, params, table, B, dur)
    wall_b, out = best_of(run_batch, 3)
    thr = B * dur / wall_b
    print(f"\nbatch {B} x {dur:g} s (RK4 6.25 us, {numba.get_num_threads()} threads): dynamics "
          f"{wall_b:.3f} s -> {thr:.0f} signal-s per wall-s")
    thr_chain = float("nan")
    try:
        from gearml.signals.sensor import SensorModel
        sensor = SensorModel(resonances_hz=(3500.0,), damping_ratios=(0.03,), snr_db=30.0, seed=0)
        fs_in = 1.0 / out.step_s

        def chain():
            o = run_batch()
            return [sensor.apply(o.pinion_accel_m_s2[b], fs_in) for b in range(B)]

        chain()
        wall_c, rec = best_of(chain, 3)
        thr_chain = B * dur / wall_c
        print(f"dynamics + sensor chain (housing, 160 -> 10 kHz, noise): {wall_c:.3f} s -> "
              f"{thr_chain:.0f} signal-s per wall-s ({rec[0].size} samples per recording)")
    except ImportError as exc:
        print(f"sensor chain not available ({exc}); dynamics alone timed")

    # errors on: accuracy against the event-driven reference, two loads
    de = args.errors_duration
    t_err = np.arange(int(round(de * OUT_HZ)) + 1) / OUT_HZ
    err_rows = {}
    for case, tq in (("errors", torque), ("separation", 2.0)):
        t0 = time.perf_counter()
        ref_e = dyn.solve_reference(pair, params, exc, speed, tq, t_err, "DOP853", rtol=1e-9)
        t_ref_e = time.perf_counter() - t0
        n_sep = int(np.sum(ref_e.pairs_in_contact == 0))
        errs = []
        for method in dyn.METHODS:
            step = dyn.DEFAULT_STEP_S[method]
            r = dyn.simulate_dynamics(pair, params, exc, speed, tq, de, method=method,
                                      output_every=int(round(1.0 / (OUT_HZ * step))))
            errs.append(rel_err(r.pinion_accel_m_s2, ref_e.pinion_accel_m_s2))
        err_rows[case] = (t_ref_e, n_sep, *errs)
        print(f"errors on (+-{args.pitch_um:g} um pitch), {tq:g} N m, {de:g} s: reference "
              f"{t_ref_e:.1f} s, {n_sep} of {t_err.size} samples separated; error RK4 "
              f"{errs[0]:.3%}, gen-alpha {errs[1]:.3%}")

    cmp = errors_batch(pair, params, table, args)

    r45, ls = rows["rk45"][0], rows["lsoda"][0]
    print("\nRESULT "
          f"ref_dop853_s={t_ref:.2f} rk45_s={r45:.2f} rk45_err={rows['rk45'][1]:.2e} "
          f"lsoda_s={ls:.2f} lsoda_err={rows['lsoda'][1]:.2e} "
          f"rk4_12us_s={rows['rk4_12.5us'][0]:.4f} rk4_12us_err={rows['rk4_12.5us'][1]:.2e} "
          f"rk4_6us_s={rows['rk4_6.25us'][0]:.4f} rk4_6us_err={rows['rk4_6.25us'][1]:.2e} "
          f"galpha_s={rows['galpha'][0]:.4f} galpha_err={rows['galpha'][1]:.2e} "
          f"speedup_rk4_vs_rk45={r45 / rows['rk4_6.25us'][0]:.0f} "
          f"speedup_rk4_vs_lsoda={ls / rows['rk4_6.25us'][0]:.0f} "
          f"batch_signal_s_per_s={thr:.0f} batch_with_sensor_signal_s_per_s={thr_chain:.0f} "
          f"ref_errors_s={err_rows['errors'][0]:.2f} rk4_errors_err={err_rows['errors'][2]:.2e} "
          f"galpha_errors_err={err_rows['errors'][3]:.2e} "
          f"ref_separation_s={err_rows['separation'][0]:.2f} "
          f"separated_samples={err_rows['separation'][1]} "
          f"rk4_separation_err={err_rows['separation'][2]:.2e} "
          f"galpha_separation_err={err_rows['separation'][3]:.2e} "
          f"{cmp} load_before={load_before:.2f} load_after={os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
