"""RK4 where a TVMS jump is crossed in less than a step: the SpectraQuest 32/80 pair at
1800 rpm (issue #14; ``gearml.physics.dynamics.rk4_jump_substeps``).

    .venv/bin/python benchmarks/bench_fast_engagement.py [--duration 0.03] [--batch 16]

The 32/80 pair's TVMS table (256 cells per mesh period) is crossed in 4.07 us per cell at
1800 rpm, 0.65 of the default RK4 step (6.25 us); y1'' jumps at each engagement. Two ways to
record it, at the default step, against ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-9)
sampled at 2.56 MHz; all decimated to 10 kHz by the sensor chain's anti-alias decimator
(``gearml.signals.sensor.decimate_to_rate``), the way a recording is made:

* ``point``: y1'' sampled at each step (what every recording had before; sub-steps off);
* ``hat`` (the default now): steps holding a jump retaken as 4 sub-steps, y1'' output as its
  hat-weighted mean (the second difference of y1).

Also with gear errors (ISO grade 5 on both gears, corner contact, 9 N m: no separation),
against the event-driven reference, both as recorded at 10 kHz. Accuracy = relative L2 of
the 10 kHz signal away from the decimator's edges; cost = batch throughput (signal-s per
wall-s, ``--batch`` recordings of 1 s at 1797-1803 rpm, best of 3), the two ways alternated
in the same run. Ends with one RESULT line.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import gearml.physics.dynamics as dyn
from gearml.physics.deviations import draw_pair_deviations
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import mesh_excitation, mesh_stiffness
from gearml.signals.sensor import decimate_to_rate

FS_REF = 2.56e6
FS_OUT = 1e4


def _rel(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _recorded(x, fs_in):
    return decimate_to_rate(x, fs_in, FS_OUT)


#: the library's setting, restored after each "point" run
_RAMP_STEPS = dyn.RK4_RAMP_STEPS


def _set_way(way: str) -> None:
    # "point": RK4_RAMP_STEPS so small that no recording gets sub-steps or the hat output
    dyn.RK4_RAMP_STEPS = 1e-9 if way == "point" else _RAMP_STEPS


def accuracy(pair, params, stiffness, torque, duration) -> dict:
    speed = SpeedProfile.constant(1800.0, 1.0, initial_angle_rad=0.3)
    t_ref = np.arange(int(round(duration * FS_REF)) + 1) / FS_REF
    t0 = time.perf_counter()
    ref = dyn.solve_reference(pair, params, stiffness, speed, torque, t_ref)
    ref_s = time.perf_counter() - t0
    x_ref = _recorded(ref.pinion_accel_m_s2, FS_REF)
    centre = slice(60, x_ref.size - 20)
    out = {"ref_s": ref_s}
    for way in ("point", "hat"):
        _set_way(way)
        res = dyn.simulate_dynamics(pair, params, stiffness, speed, torque, duration)
        x = _recorded(res.pinion_accel_m_s2, 1.0 / dyn.DEFAULT_STEP_S["rk4"])
        out[way] = _rel(x[centre], x_ref[centre])
    _set_way("hat")
    return out


def throughput(pair, params, batch: int, repeats: int) -> dict:
    rng = np.random.default_rng(0)
    speeds = [SpeedProfile.constant(float(rng.uniform(1797.0, 1803.0)), 1.0,
                                    fluctuation_rel=6e-4, seed=int(i),
                                    initial_angle_rad=float(rng.uniform(0, 2 * np.pi)))
              for i in range(batch)]
    torques = [float(t) for t in rng.uniform(1.0, 9.0, batch)]
    k = mesh_stiffness(pair)
    best = {"point": np.inf, "hat": np.inf}
    for _ in range(repeats):
        for way in ("point", "hat"):
            _set_way(way)
            t0 = time.perf_counter()
            dyn.simulate_dynamics_batch([pair] * batch, [params] * batch, [k] * batch, speeds,
                                        torques, duration_s=1.0)
            best[way] = min(best[way], time.perf_counter() - t0)
    _set_way("hat")
    return {w: batch / best[w] for w in best}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=0.03, help="seconds compared (default 0.03)")
    ap.add_argument("--batch", type=int, default=16, help="recordings per throughput batch")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    sq = gear_pair_preset("spectraquest_32_80")
    k = mesh_stiffness(sq)
    params = dyn.dynamic_preset("physical", sq, k.mean_n_per_m)
    print(f"32/80 pair, 1800 rpm: table cell {60 / (k.stiffness_n_per_m.size * 1800) * 1e6:.2f} us, "
          f"RK4 step {dyn.DEFAULT_STEP_S['rk4'] * 1e6:.2f} us, sub-steps "
          f"{dyn.rk4_jump_substeps(k, SpeedProfile.constant(1800.0, 1.0), dyn.DEFAULT_STEP_S['rk4'])}")
    # warm-up (numba compile), both ways
    for way in ("point", "hat"):
        _set_way(way)
        dyn.simulate_dynamics(sq, params, k, SpeedProfile.constant(1800.0, 1.0), 5.0, 0.002)
    lin = accuracy(sq, params, k, 5.0, args.duration)
    print(f"linear TVMS, 5 N m: reference {lin['ref_s']:.1f} s; relative L2 at 10 kHz: "
          f"point {lin['point']:.2%}, hat {lin['hat']:.2%}")
    exc = mesh_excitation(sq, (), draw_pair_deviations(sq, 5, 0), contact_extension="loaded")
    err = accuracy(sq, params, exc, 9.0, args.duration)
    print(f"ISO grade 5 + corner contact, 9 N m: reference {err['ref_s']:.1f} s; relative L2 "
          f"at 10 kHz: point {err['point']:.2%}, hat {err['hat']:.2%}")
    thr = throughput(sq, params, args.batch, args.repeats)
    print(f"batch of {args.batch} x 1 s (1797-1803 rpm, 1-9 N m): point {thr['point']:.0f}, "
          f"hat {thr['hat']:.0f} signal-s/s")
    load1 = os.getloadavg()[0]
    print(f"RESULT linear_err_point={lin['point']:.4f} linear_err_hat={lin['hat']:.4f} "
          f"errors_err_point={err['point']:.4f} errors_err_hat={err['hat']:.4f} "
          f"throughput_point={thr['point']:.0f} throughput_hat={thr['hat']:.0f} "
          f"throughput_ratio_hat_over_point={thr['hat'] / thr['point']:.2f} "
          f"load_before={load0:.2f} load_after={load1:.2f}")


if __name__ == "__main__":
    main()
