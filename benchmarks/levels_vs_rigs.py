"""Simulated levels, band and resonance against the two real rigs (issue #14).

    .venv/bin/python benchmarks/levels_vs_rigs.py [--sq-folder ../shared/data/spectraquest-gfd] [--no-sq]
        [--errors-grades 5 8] [--coupling-stiffness 4.4e4 1e4 5e3 1.3e3 4e2]

1. Seed rig: healthy seed_19_48, 11.9 N m, 100/300/500 rpm, 2 s, noiseless, for three
   sensors (the current rig_10khz-like default: one 3.5 kHz base-excited mode; no housing:
   y1'' decimated only; seed_rig: the force path of gearml.signals.transfer plus an 8.5 kHz
   accelerometer-mount mode) and three TVMS tables (contact_fraction 0: steps in one table
   sample; 0.025: steps spread over 2.5 % of a mesh period by a moving average, the first
   estimate; contact_extension "loaded": mesh_stiffness(contact_extension="loaded") at the
   recording's torque, what generate dynamics.contact_extension=loaded / experiment=seed_rig
   simulates). Peak / seed figure, dominant frequency (Welch, Kaiser 256, beta 5), power in
   50-800 Hz, mesh harmonics. RESULT on the "loaded" seed_rig rows.
2. SpectraQuest: 32x line RMS / RMS of every healthy file and accelerometer, as a
   percentile of 24 healthy experiment=rig_sim recordings (2 s), with the current sensor and
   with the seed_rig force path (label-free: samples/rev from the line / the speed channel).
3. The seed rig as `generate experiment=seed_rig` configures it (its dynamics preset, the
   seed's plain bearings, and its housing path), corner contact, healthy, 11.9 N m: the
   RESULT's experiment_* fields.
4. (--coupling-stiffness) the seed_rig rows (corner contact, healthy, 11.9 N m) with both
   couplings' torsional stiffness set to each value (5 % damping;
   gearml.physics.dynamics.with_coupling_stiffness): what moves the ~1 kHz motor-coupling
   mode that dominates 300 rpm.
Ends with one RESULT line.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gearml._app import compose_config
from gearml.physics.geometry import gear_pair_preset
from gearml.datasets.design import PathConfig
from gearml.signals.sensor import SensorModel
from gearml.signals.transfer import ForcePath, force_path_preset
from gearml.validation import levels as L

REPO = Path(__file__).resolve().parents[1]


def _cells(recs) -> str:
    """'<rpm> rpm <peak / seed figure> @ <dominant Hz>' per recording, joined."""
    cells = []
    for rec in recs:
        x = rec.signals["acceleration_m_s2"]
        s = float(rec.metadata["speed_rpm"])
        cells.append(f"{s:.0f} rpm {float(np.max(np.abs(x))) / L.SEED_RIG['peaks_m_s2'][s]:.2f}"
                     f" @ {L.dominant_frequency_hz(x, rec.fs_hz):.0f} Hz")
    return " | ".join(cells)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sq-folder", default=str(REPO.parent / "shared" / "data" / "spectraquest-gfd"))
    ap.add_argument("--n-sim", type=int, default=24)
    ap.add_argument("--no-sq", action="store_true", help="skip the SpectraQuest comparison (quick)")
    ap.add_argument("--errors-grades", type=int, nargs="*", default=[],
                    help="also the seed_rig rows with ISO 1328 deviations of these grades (both gears, "
                         "seeds 0 and 1, corner contact on)")
    ap.add_argument("--coupling-stiffness", type=float, nargs="*", default=[],
                    help="also the seed_rig rows with both couplings at these torsional "
                         "stiffnesses (N m/rad; the seed's Table 1: 4.4e4)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    pair = gear_pair_preset("seed_19_48")
    ext = L.extended_contact_fraction(pair, 11.9)
    print(f"extended contact at 11.9 N m (no tip relief; physics.stiffness): start {ext['start_mesh_periods']:.4f}, "
          f"end {ext['end_mesh_periods']:.4f} mesh periods "
          f"(deflections {ext['start_deflection_m'] * 1e6:.2f} / {ext['end_deflection_m'] * 1e6:.2f} um)")
    path = force_path_preset("seed_rig")
    print(f"seed_rig path: m_h {path.housing_mass_kg} kg, k_h {path.mount_stiffness_n_per_m:.4g} N/m, "
          f"f_h {path.natural_frequency_hz:.1f} Hz, zeta {path.damping_ratio}, drive {path.drive}\n")
    sensors = {"current": SensorModel(snr_db=None), "no_housing": None,
               "seed_rig": L.seed_rig_sensor(path)}
    demo = L.seed_demo_table(sensors, (0.0, 0.025, "loaded"))
    if args.no_sq:
        pct, sims = None, None
    else:
        rig_sim = compose_config("generate", ["experiment=rig_sim", "sensor.duration_s=2.0"])
        sims = {"current": L.sim_rig_line_fractions(rig_sim, args.n_sim),
                "seed_rig_path": L.sim_rig_line_fractions(rig_sim, args.n_sim, with_path=True)}
        real = L.real_line_fractions(args.sq_folder)
        pct = L.percentile_table(real, sims)
    L.print_comparison(demo, pct, sims)
    exp = compose_config("generate", ["experiment=seed_rig"])
    exp_path = PathConfig(**exp["sensor"]["path"]).resolved()
    exp_rows = L.seed_demo_table({"experiment_seed_rig": L.seed_rig_sensor(ForcePath(**exp_path))},
                                 ("loaded",), dynamics=exp["dynamics"]["preset"])
    print(f"\nexperiment=seed_rig (dynamics {exp['dynamics']['preset']}, path {exp_path}), "
          "corner contact, healthy, 11.9 N m:")
    print(exp_rows[["speed_rpm", "peak_m_s2", "peak_over_seed", "dominant_hz"]].to_string(index=False))
    if args.errors_grades:
        from gearml.physics.deviations import draw_pair_deviations
        print("\nseed_rig with gear errors (corner contact on, 11.9 N m): peak / seed figure @ dominant Hz")
        for grade in args.errors_grades:
            for seed in (0, 1):
                recs = L.seed_demo_recordings(sensors["seed_rig"], contact_extension="loaded", seed=seed,
                                              deviations=draw_pair_deviations(pair, grade, seed))
                print(f"  ISO grade {grade}, seed {seed}: " + _cells(recs))
    if args.coupling_stiffness:
        from gearml.physics.dynamics import dynamic_preset, modal_analysis, with_coupling_stiffness
        from gearml.physics.stiffness import mesh_stiffness
        print("\nseed_rig with both couplings at another torsional stiffness (5 % damping; corner contact, "
              "11.9 N m): modes | peak / seed figure @ dominant Hz")
        base = dynamic_preset("physical", pair, mesh_stiffness(pair).mean_n_per_m)
        for kc in args.coupling_stiffness:
            params = with_coupling_stiffness(base, pair, kc)
            modes = modal_analysis(params, pair, mesh_stiffness(pair)).natural_frequency_hz
            recs = L.seed_demo_recordings(sensors["seed_rig"], contact_extension="loaded", dynamics=params)
            print(f"  k_c {kc:.3g} N m/rad: modes {', '.join(f'{f:.0f}' for f in modes)} Hz | " + _cells(recs))
    sr = demo[(demo["sensor"] == "seed_rig") & (demo["contact_extension"] == "loaded")]
    ratio = sr["peak_over_seed"].to_numpy()
    dom = sr["dominant_hz"].to_numpy()
    er, ed = exp_rows["peak_over_seed"].to_numpy(), exp_rows["dominant_hz"].to_numpy()
    print(f"\nRESULT seed_rig_peak_over_seed_100_300_500={ratio[0]:.2f},{ratio[1]:.2f},{ratio[2]:.2f} "
          f"seed_rig_dominant_hz_100_300_500={dom[0]:.0f},{dom[1]:.0f},{dom[2]:.0f} "
          f"levels_within_x2={bool(np.all((ratio > 0.5) & (ratio < 2)))} "
          f"resonance_within_10pct={int(np.sum(np.abs(dom / 600 - 1) < 0.1))}/3 "
          f"experiment_peak_over_seed_100_300_500={er[0]:.2f},{er[1]:.2f},{er[2]:.2f} "
          f"experiment_dominant_hz_100_300_500={ed[0]:.0f},{ed[1]:.0f},{ed[2]:.0f} "
          f"experiment_levels_within_x2={bool(np.all((er > 0.5) & (er < 2)))} "
          f"experiment_resonance_within_10pct={int(np.sum(np.abs(ed / 600 - 1) < 0.1))}/3 "
          + ("" if pct is None else
             f"sq_in_5_95_current={int(pct['in_5_95_current'].sum())}/{len(pct)} "
             f"sq_in_5_95_seed_rig_path={int(pct['in_5_95_seed_rig_path'].sum())}/{len(pct)} ") +
          f"wall_s={time.perf_counter() - t0:.1f}")


if __name__ == "__main__":
    main()
