"""TVMS table cost: the cumulative-quadrature implementation against the obvious
alternative, one ``scipy.integrate.quad`` per contact position and compliance term.

Prints the table time for the seed_19_48 pair with a 25 % pitted tooth (target <= 50 ms)
and the speed-up over quad on the same contact positions, plus the largest relative
difference between the two (they integrate the same equations).

    .venv/bin/python benchmarks/bench_stiffness.py
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import quad

from gearml.physics.faults import random_pitted_tooth
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness, pair_compliance


def _quad_tooth_bending_shear_axial(gear, a1, pits):
    """Reference per-contact quadrature of the same integrands (healthy if no pits)."""
    from gearml.physics.faults import flank_x_at_radius_m
    rb, a2 = gear.base_radius_m, gear.half_base_tooth_angle_rad
    E, nu, L = gear.youngs_modulus_pa, gear.poisson_ratio, gear.face_width_m
    pits_x = [(float(flank_x_at_radius_m(gear, p.center_radius_m)), p.radius_m, p.depth_m) for p in pits]

    def losses(al):
        roll = a2 - al
        x = rb * (math.cos(al) - roll * math.sin(al))
        h = math.sin(al) + roll * math.cos(al)
        dL = dA = dI = 0.0
        for xc, r, d in pits_x:
            if abs(x - xc) < r:
                c = 2 * math.sqrt(r * r - (x - xc) ** 2)
                hx = rb * h
                arm = hx - d / 2
                dA_i = c * d
                dL += c
                dA += dA_i
                dI += c * d**3 / 12 + dA_i * arm**2 + (dA_i * arm) ** 2 / (2 * hx * L - dA_i)
        return roll, h, dA, dI

    def fb(al):
        roll, h, dA, dI = losses(al)
        g = roll * math.sin(al) - math.cos(al)
        return 3 * (1 + math.cos(a1) * g) ** 2 * roll * math.cos(al) / (E * (2 * L * h**3 - 3 * dI / rb**3))

    def fs(al):
        roll, h, dA, dI = losses(al)
        return 1.2 * (1 + nu) * math.cos(a1) ** 2 * roll * math.cos(al) / (E * (L * h - dA / (2 * rb)))

    def fa(al):
        roll, h, dA, dI = losses(al)
        return math.sin(a1) ** 2 * roll * math.cos(al) / (E * (2 * L * h - dA / rb))

    hi = a2 if gear.root_below_base else a2 - math.sqrt((gear.root_radius_m / rb) ** 2 - 1)
    pts = [a2 - math.sqrt(max((p.center_radius_m / rb) ** 2 - 1, 0)) for p in pits]
    opts = dict(limit=200, points=[p for p in pts if -a1 < p < hi] or None)
    return sum(quad(f, -a1, hi, **opts)[0] for f in (fb, fs, fa))


def main() -> None:
    pair = gear_pair_preset("seed_19_48")
    tooth = random_pitted_tooth(pair, 0.25, 0.8e-3, 0.4e-3, seed=0)
    mesh_stiffness(pair, [tooth])  # warm-up (imports, caches)
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        table = mesh_stiffness(pair, [tooth], points_per_mesh=256)
    t_table = (time.perf_counter() - t0) / reps

    # Same contact positions for one engagement of the pitted tooth, both ways.
    n = 64
    s = np.linspace(pair.contact_start_m, pair.contact_end_m, n, endpoint=False)
    a1 = s / pair.pinion.base_radius_m - pair.pinion.half_base_tooth_angle_rad
    t0 = time.perf_counter()
    ref = np.array([_quad_tooth_bending_shear_axial(pair.pinion, a, tooth.pits) for a in a1])
    t_quad = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours = pair_compliance(pair, s, tooth.pits)
    t_ours = time.perf_counter() - t0
    ours_bsa = ours.pinion_bending + ours.pinion_shear + ours.pinion_axial
    # the straight root segment is added in closed form by gearml; add it to quad's result
    from gearml.physics.stiffness import tooth_compliance
    seg = (tooth_compliance(pair.pinion, a1, (), fillet=False))
    healthy_quad = np.array([_quad_tooth_bending_shear_axial(pair.pinion, a, ()) for a in a1])
    seg_only = seg["bending"] + seg["shear"] + seg["axial"] - healthy_quad
    err = np.max(np.abs((ref + seg_only) - ours_bsa) / ours_bsa)
    print(f"TVMS table, 19 teeth x 256 points, 25 % pitted tooth: {t_table * 1e3:.2f} ms (target <= 50 ms)")
    print(f"{n} contact positions of the pitted tooth: gearml {t_ours * 1e3:.2f} ms, "
          f"scipy quad {t_quad * 1e3:.1f} ms, ratio {t_quad / t_ours:.0f}x, max rel diff {err:.2e}")
    print(f"mean k_t = {table.mean_n_per_m:.4g} N/m")
    print(f"RESULT tvms_table_ms={t_table * 1e3:.2f} quad_ratio={t_quad / t_ours:.0f} "
          f"max_rel_diff={err:.2e}")


if __name__ == "__main__":
    main()
