"""Print the TVMS validation figures quoted in README.md (not a timing benchmark).

    .venv/bin/python benchmarks/validate_stiffness.py

Compares the potential-energy TVMS with ROSS 2.3.0 and ISO 6336-1 Method B reference
values (../shared/docs/physics.md section 3) and the pitting effect with the
independent prototype figures quoted there. The tests in tests/physics assert the
tolerances; this script prints the exact deviations.
"""

from __future__ import annotations

import math

import numpy as np

from gearml.physics.faults import random_pitted_tooth
from gearml.physics.geometry import Gear, GearPair, gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness, pair_compliance


def _pair(z1, z2, m, b, bore1, bore2=None, E=2.068e11):
    g = dict(module_m=m, face_width_m=b, youngs_modulus_pa=E)
    return GearPair(Gear(teeth=z1, bore_radius_m=bore1 / 2, **g),
                    Gear(teeth=z2, bore_radius_m=(bore2 or bore1) / 2, **g))


def main() -> None:
    ross = [("19/48", _pair(19, 48, 3.2e-3, 16e-3, 26.4e-3), (2.952e8, 1.608e8, 2.453e8)),
            ("62/62", _pair(62, 62, 2e-3, 20e-3, 35e-3, E=211e9), (4.196e8, 2.349e8, 3.826e8)),
            ("25/25", _pair(25, 25, 2e-3, 20e-3, 13e-3), (4.090e8, 2.271e8, 3.353e8))]
    print("TVMS vs ROSS 2.3.0 (max / min / mean), deviation %")
    for name, pair, ref in ross:
        k = mesh_stiffness(pair).stiffness_n_per_m
        dev = [100 * (g / r - 1) for g, r in zip((k.max(), k.min(), k.mean()), ref)]
        print(f"  {name}: " + " / ".join(f"{d:+.1f}" for d in dev)
              + f"   (eps = {pair.contact_ratio:.3f})")
    print("TVMS vs ISO 6336-1 Method B (single-pair c'b at the pitch point; mean c_ga b), deviation %")
    for name, pair, single_ref, mean_ref in [
            ("19/48", _pair(19, 48, 3.2e-3, 16e-3, 26.4e-3), 2.05e8, 3.05e8),
            ("30/90", _pair(30, 90, 2e-3, 10e-3, 20e-3, 40e-3), 1.41e8, 2.20e8)]:
        pitch = pair.pinion.base_radius_m * math.tan(pair.pressure_angle_rad)
        single = pair_compliance(pair, [pitch]).stiffness_n_per_m[0]
        mean = mesh_stiffness(pair).mean_n_per_m
        print(f"  {name}: single {100 * (single / single_ref - 1):+.1f}, mean {100 * (mean / mean_ref - 1):+.1f}")
    pair = gear_pair_preset("seed_19_48")
    s = np.linspace(pair.contact_start_m, pair.contact_end_m, 500)[:-1]
    print("25 % random pitting, 19/48, single-pair stiffness loss (mean / worst position), 5 seeds")
    for fillet in (True, False):
        for r, d in ((0.5e-3, 0.3e-3), (0.8e-3, 0.4e-3), (1.0e-3, 0.5e-3)):
            L = []
            for seed in range(5):
                tooth = random_pitted_tooth(pair, 0.25, r, d, seed=seed)
                k0 = pair_compliance(pair, s, fillet=fillet).stiffness_n_per_m
                k1 = pair_compliance(pair, s, tooth.pits, fillet=fillet).stiffness_n_per_m
                loss = 1 - k1 / k0
                L.append((loss.mean(), loss.max()))
            m, w = np.mean(L, axis=0)
            print(f"  fillet={fillet!s:5} r={r * 1e3:.1f} mm depth={d * 1e3:.1f} mm: "
                  f"mean {100 * m:.1f} %, worst {100 * w:.1f} %")


if __name__ == "__main__":
    main()
