"""Compiled RK4 throughput with a wobbling speed profile: the batch path against one
recording at a time, best of 5 each. Quick enough (~10 s) for an A/B check of changes to
the compiled speed-profile / integrator loops: run it on both commits, alternating.

    .venv/bin/python benchmarks/bench_speed_profile_ab.py [--batch 64]

64 recordings of 1 s, seed_19_48, physical preset, 300-615 rpm with 1 % speed wobble,
8 N m; numba compile time excluded (warm-up run first).
"""

from __future__ import annotations

import argparse
import time

from gearml.physics import dynamics as dyn
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import mesh_stiffness


def _best(fn, repeats: int = 5) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=64)
    n = ap.parse_args().batch
    pair = gear_pair_preset("seed_19_48")
    k = mesh_stiffness(pair)
    p = dyn.dynamic_preset("physical", pair, k.mean_n_per_m)
    speeds = [SpeedProfile.constant(300 + 5 * i, duration_s=1.0, fluctuation_rel=0.01, seed=i) for i in range(n)]
    batch = _best(lambda: dyn.simulate_dynamics_batch([pair] * n, [p] * n, [k] * n, speeds, [8.0] * n,
                                                      duration_s=1.0, method="rk4", store_extras=False))
    m = min(n, 8)   # one at a time: 8 recordings, scaled
    single = _best(lambda: [dyn.simulate_dynamics(pair, p, k, speeds[i], 8.0, duration_s=1.0, method="rk4")
                            for i in range(m)]) * n / m
    print(f"batch of {n} x 1 s: {batch:.3f} s -> {n / batch:.0f} signal-s/s; one at a time: "
          f"{single:.3f} s -> {n / single:.0f} signal-s/s; batch / single {single / batch:.1f}x")
    print(f"RESULT batch_signal_s_per_s={n / batch:.0f} single_signal_s_per_s={n / single:.0f} "
          f"speedup_batch_vs_single={single / batch:.2f}")


if __name__ == "__main__":
    main()
