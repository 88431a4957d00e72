"""Does a simulated healthy gear look like a real healthy one? (issue #14)

    PYTHONPATH=src .venv/bin/python benchmarks/realism_vs_rig.py \
        [--sq-folder ../shared/data/spectraquest-gfd] \
        [--sim noerrors=data/datasets/rig_sim] [--sim errors=data/datasets/rig_sim_errors]

Label-free statistics (gearml.validation.realism: per-shaft non-mesh / mesh TSA energy of
the 32/80 stage, first 32x sidebands, shaft-order level, kurtosis, crest factor, 32x line
fraction) of the 7 healthy SpectraQuest files x 4 accelerometers, each as a percentile of
the healthy recordings of each generated dataset (make them with
``python -m gearml.generate experiment=rig_sim`` / ``experiment=rig_sim_errors``).
Healthy recordings only, real and simulated: the healthy/broken session confound cannot
enter. Prints per statistic the simulated 5/50/95 % quantiles, the real median and how
many real rows lie inside each 5-95 % band, then each real row's percentiles; ends with
one RESULT line. ``--mesh-lines`` also prints the median share of each healthy recording's
power in the 32x, 64x, 96x and 128x lines (real per channel, each simulated set) and, for a
set whose housing mode is drawn (``sensor.path`` ranges), the 32x line fraction and crest
factor per bin of the (first) mode's frequency over the mesh frequency.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import pandas as pd

from gearml.validation import realism as Rz

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sq-folder", default=str(REPO.parent / "shared" / "data" / "spectraquest-gfd"))
    ap.add_argument("--sim", action="append", default=None, metavar="NAME=PATH",
                    help="a generated dataset (repeatable); default noerrors=data/datasets/rig_sim "
                         "and errors=data/datasets/rig_sim_errors")
    ap.add_argument("--mesh-lines", action="store_true",
                    help="also print where the healthy recordings' power lies among the 32x..128x "
                         "lines, and, for a set with a drawn housing mode, the 32x line fraction "
                         "against the mode's frequency over the mesh frequency")
    args = ap.parse_args()
    t0 = time.perf_counter()
    specs = args.sim or [f"noerrors={REPO / 'data/datasets/rig_sim'}",
                         f"errors={REPO / 'data/datasets/rig_sim_errors'}"]
    sims = {}
    for spec in specs:
        name, _, path = spec.partition("=")
        if not Path(path).is_dir():
            raise SystemExit(f"{path}: no such dataset; make it first with python -m gearml.generate "
                             f"experiment={Path(path).name} executor.n_jobs=2")
        sims[name] = Rz.sim_realism_table(path)
        print(f"{name}: {len(sims[name])} healthy recordings from {path}")
    real = Rz.real_realism_table(args.sq_folder)
    stats = Rz.stat_names()
    pct = Rz.realism_percentiles(real, sims, stats)
    counts = Rz.band_counts(pct, sims)
    with pd.option_context("display.width", 250, "display.max_columns", 40, "display.max_rows", 500,
                           "display.float_format", lambda v: f"{v:.3g}"):
        print(f"\nPer statistic: simulated 5/50/95 % quantiles, real median, real rows inside the "
              f"5-95 % band (of {len(real)}: 7 healthy files x 4 channels)")
        print(counts.to_string(index=False))
        print("\nReal healthy values (rows: file, channel):")
        print(real.set_index(["file", "channel"])[stats].to_string())
        for name in sims:
            wide = pct.pivot_table(index=["file", "channel"], columns="statistic",
                                   values=f"pct_{name}", sort=False)[stats]
            print(f"\nPercentile of each real healthy row in {name} (5-95 % = inside):")
            print(wide.to_string(float_format=lambda v: f"{v:.0f}"))
    if args.mesh_lines:
        mesh_lines(args.sq_folder, {spec.partition("=")[0]: spec.partition("=")[2] for spec in specs})
    n = len(pct)
    parts = [f"inside_band_{name}={int(pct[f'in_5_95_{name}'].sum())}/{n}" for name in sims]
    allin = [f"stats_all_rows_inside_{name}="
             f"{int((counts[f'inside_{name}'] == counts['n_real']).sum())}/{len(counts)}" for name in sims]
    print(f"\nRESULT {' '.join(parts)} {' '.join(allin)} wall_s={time.perf_counter() - t0:.1f}")


HARMONICS = (1, 2, 3, 4)   # of the 32x mesh


def _line_powers(x, spr: float) -> dict:
    """Share of the recording's power in each mesh harmonic line (line fraction squared)."""
    from gearml.validation.levels import order_line_fraction
    return {f"{32 * h}x": order_line_fraction(x, spr, 32.0 * h) ** 2 for h in HARMONICS}


def mesh_lines(sq_folder: str, sims: dict) -> None:
    """``--mesh-lines``: median power shares of the mesh lines (real per channel, each
    simulated set), and the 32x line fraction and crest factor per bin of f_h / f_mesh for
    sets whose first housing mode is drawn (manifest ``path_*``)."""
    import numpy as np
    from gearml.features.order_domain import estimate_samples_per_rev
    from gearml.io.spectraquest import read_spectraquest
    from gearml.validation.levels import order_line_fraction
    from gearml.validation.rig_data import sim_recordings

    rows = []
    for rec in read_spectraquest(sq_folder, channels=["a1", "a2", "a3", "a4"]):
        if rec.metadata["label"] != "healthy":
            continue
        spr = estimate_samples_per_rev(rec.channels["a1"], 32, (400.0, 470.0))
        for ch in ("a1", "a2", "a3", "a4"):
            rows.append({"source": f"real {ch}", **_line_powers(np.asarray(rec.channels[ch], float), spr)})
    for name, path in sims.items():
        mode = []
        for m, x, spr in sim_recordings(path):
            if m.fault_type != "healthy":
                continue
            rows.append({"source": name, **_line_powers(x, spr)})
            if "path_mount_stiffness_n_per_m" in m.index:
                f_h = math.sqrt(m.path_mount_stiffness_n_per_m / m.path_housing_mass_kg) / (2 * math.pi)
                mode.append({"f_h / f_mesh": f_h / (32.0 * float(m.speed_rpm) / 60.0),
                             "line_fraction_32x": order_line_fraction(x, spr, 32.0),
                             "crest_factor": Rz.crest_factor(x)})
        if mode:
            d = pd.DataFrame(mode)
            d["bin"] = pd.cut(d["f_h / f_mesh"], [0.0, 0.6, 0.8, 1.2, 1.6, 2.5, np.inf])
            print(f"\n{name}: 32x line fraction and crest factor by the (first) housing mode's "
                  f"frequency over the mesh frequency ({len(d)} healthy recordings; "
                  f"{int((d.line_fraction_32x > 0.05).sum())} above 0.05, their mean crest "
                  f"{d.crest_factor[d.line_fraction_32x > 0.05].mean():.2f})")
            print(d.groupby("bin", observed=True).agg(n=("crest_factor", "size"),
                  line_median=("line_fraction_32x", "median"), line_max=("line_fraction_32x", "max"),
                  crest_median=("crest_factor", "median")).round(3).to_string())
    # the excitation and the drive line those sets share: the pair's TVMS harmonics and the
    # modes of its dynamics preset at the mean stiffness (the first set's card)
    from gearml.datasets.store import open_dataset
    from gearml.physics.dynamics import dynamic_preset, modal_analysis
    from gearml.physics.geometry import gear_pair_preset
    from gearml.physics.stiffness import mesh_stiffness
    card = open_dataset(next(iter(sims.values()))).card
    pair = gear_pair_preset(card["gear_pair"]["preset"])
    k = mesh_stiffness(pair)
    one = np.asarray(k.stiffness_n_per_m)[:round(2.0 * math.pi / pair.pinion.teeth / k.step_rad)]  # one mesh
    amp = 2.0 * np.abs(np.fft.rfft(one))[1:5] / one.size / one.mean()
    params = dynamic_preset(card["config"]["dynamics"]["preset"], pair, k)
    print(f"\n{pair.name}: contact ratio {pair.contact_ratio:.3f}; TVMS harmonics 1-4 over the mean "
          f"({k.mean_n_per_m:.3g} N/m): " + " / ".join(f"{a:.3f}" for a in amp)
          + f"; modes of the {params.name} preset there (Hz): "
          + " / ".join(f"{f:.0f}" for f in modal_analysis(params, pair, k).natural_frequency_hz))
    t = pd.DataFrame(rows)
    print("\nMedian share of the recording's power in each mesh line (healthy recordings):")
    print(t.groupby("source", sort=False).median().to_string(float_format=lambda v: f"{v:.4f}"))


if __name__ == "__main__":
    main()
