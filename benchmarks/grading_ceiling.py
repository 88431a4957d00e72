"""How well could any grader grade from what a pit does to the gear mesh?

In gearml's simulator a pit acts on the vibration only through the time-varying mesh
stiffness (the seed's potential-energy TVMS with the pit's width and depth removed at each
tooth height). The rest of a recording -- the unit's housing, the operating point, the
speed wobble, the noise -- is drawn independently of the pits. So the grade reaches the
vibration only through the stiffness change ``dk(theta) = k_pitted - k_healthy`` over the
pitted tooth's engagement, and no grader working from the vibration can know more about
the grade than one that sees ``dk`` exactly (the data-processing inequality:
grade -> pit layout -> dk -> vibration).

This script measures the grading that ``dk`` allows on a units dataset
(:func:`gearml.validation.detectability.grading_ceiling`, which ``python -m
gearml.detectability`` also prints for units designs): for every pitted state of every unit
(one row per unit and state; the layout is the manifest's ``pits_json``), ``dk`` over the
1.75 mesh periods from the tooth's entry (the contact ratio is 1.6-1.7), relative to the
healthy mean stiffness; then a gradient-boosting grader and area regressor, and a
1-nearest-neighbour grader, cross-validated over folds of whole units, with the time each
part takes. The 1-NN error ``R_NN`` bounds the Bayes error from
below asymptotically (Cover & Hart 1967, "Nearest neighbor pattern classification",
IEEE Trans. Inf. Theory 13(1)): ``R* >= R_NN / 2`` for the small errors here. What it
leaves out (so it is a ceiling, not a target): the transfer path, the dynamics and the
noise between ``dk`` and the accelerometer.

    .venv/bin/python benchmarks/grading_ceiling.py [--dataset data/datasets/fleet] [--folds 5] [--representations]

``--representations`` also measures where the graders working from the vibration lose
what ``dk`` knows: three candidate routes from the vibration back towards ``dk``, on every
monitored pitted recording of the dataset against its own unit's baseline at its operating
point, at its **labelled** tooth (so localization errors are not counted against them):

1. **Mesh-order ratios.** ``D(mZ) / B(mZ)`` -- the TSA change at the mesh harmonics divided
   by the baseline's own mesh harmonics -- would cancel any linear path from the mesh to the
   sensor exactly. Printed: the median of ``|D(mZ)| / sqrt(N(mZ))`` (the change in units of
   the healthy recording-to-recording spread there) per grade, m = 1 .. 10. About 1 means
   the pit's change at the mesh orders is buried in the run-to-run spread of the strong mesh
   lines.
2. **Modulation coefficients** (:func:`gearml.features.modulation.modulation_coefficients`:
   the least-squares amplitude and phase modulation of the unit's own mesh waveform, 2 x 8
   bumps over the tooth's contact): a transfer-normalised estimate of what the pit does to the
   mesh, were the path memoryless. Graded alone by gradient boosting over folds of whole units.
3. **Excess energy against area**: ``rel_excess_db`` (the change's energy over the baseline's,
   :func:`gearml.features.baseline.baseline_statistics`) regressed on ``log10(area)`` with one
   slope; the scatter split into the spread of the unit x operating-point intercepts (the
   transfer path, fixed per unit) and the spread within them (the pit layout: where on the
   flank the same area sits).

They read every monitored pitted recording (about 1 min for ``demo_units`` on a 2-core
machine; the fleet's 11,520 take long). Each prints its ``RESULT`` line.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.datasets.feature_cache import OPERATING_POINT
from gearml.datasets.store import open_units_dataset
from gearml.datasets.feature_cache import stored_recording_tsas
from gearml.features.baseline import baseline_statistics, tsa_baseline, whitened_difference
from gearml.features.modulation import N_BUMPS, modulation_basis, modulation_coefficients
from gearml.physics.geometry import gear_pair_preset
from gearml.validation.detectability import grading_from_stiffness, stiffness_changes

MESH_HARMONICS = 10


def _rows(ds, teeth: tuple[int, int], tsa_angle: str) -> pd.DataFrame:
    """One row per monitored pitted recording: grade, area, unit, point, the 16 coefficients
    at its tooth, the mesh-order change ratios and ``rel_excess_db``."""
    m, ch = ds.manifest, list(ds.channels)
    z = teeth[0]

    def pinion(i):
        return stored_recording_tsas(ds.signals(int(i)), ch, ds.fs_hz, teeth, tsa_angle)[0]

    out = []
    for (unit, *point), mp in m.groupby(["unit_id", *OPERATING_POINT], sort=True):
        base_rows = mp.index[mp.baseline.astype(bool)]
        pitted = mp[(mp.fault_type == "pitting") & ~mp.baseline.astype(bool)]
        if not len(base_rows) or pitted.empty:
            continue
        base = tsa_baseline([t for t in (pinion(i) for i in base_rows) if t is not None])
        for i, r in pitted.iterrows():
            t = pinion(i)
            if t is None:
                continue
            wd = whitened_difference(t, base, z)
            basis = modulation_basis(base.spectrum, wd.noise, z, [int(r.faulty_tooth)])[0]
            row = {"recording_id": r.recording_id, "unit_id": unit, "point": tuple(point), "grade": int(r.grade),
                   "area": float(r.pitted_area_fraction),
                   "rel_excess_db": baseline_statistics(t, base, z)["rel_excess_db"]}
            row.update({f"c{j}": float(v) for j, v in enumerate(modulation_coefficients(wd.white, basis))})
            k = wd.white.size + 1
            for h in range(1, MESH_HARMONICS + 1):       # |D(mZ)| / sqrt(N(mZ)) = |white| there
                row[f"mesh{h}"] = float(np.abs(wd.white[h * z - 1])) if h * z < k else np.nan
            out.append(row)
    return pd.DataFrame(out)


def _grade_cv(df: pd.DataFrame, cols: list[str], folds: int) -> tuple[float, float, float]:
    from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
    from sklearn.metrics import f1_score
    from sklearn.model_selection import GroupKFold
    X, y, a = df[cols].to_numpy(float), df.grade.to_numpy(), df.area.to_numpy()
    pg, pa = np.zeros_like(y), np.zeros_like(a)
    for tr, te in GroupKFold(n_splits=min(folds, df.unit_id.nunique())).split(X, y, df.unit_id):
        kw = dict(max_iter=300, learning_rate=0.05, random_state=0)
        pg[te] = HistGradientBoostingClassifier(**kw).fit(X[tr], y[tr]).predict(X[te])
        pa[te] = HistGradientBoostingRegressor(**kw).fit(X[tr], a[tr]).predict(X[te])
    return float(f1_score(y, pg, average="macro")), float(np.mean(np.abs(pg - y))), float(np.mean(np.abs(pa - a)))


def _energy_scatter(df: pd.DataFrame) -> tuple[float, float, float]:
    """(slope dB per decade of area, sd of the unit x point intercepts, sd within them)."""
    d = df[np.isfinite(df.rel_excess_db) & (df.area > 0)].copy()
    la = np.log10(d.area.to_numpy())
    slope = float(np.polyfit(la, d.rel_excess_db.to_numpy(), 1)[0])
    d["r"] = d.rel_excess_db - slope * la
    group = d.groupby(["unit_id", "point"]).r
    return slope, float(group.mean().std()), float((d.r - group.transform("mean")).std())


def _representations(ds, path: Path, folds: int, tsa_angle: str) -> None:
    """The three routes of the module docstring, printed, with their ``RESULT`` line."""
    t0 = time.perf_counter()
    pair = gear_pair_preset(str(ds.manifest.gear_pair.iloc[0]))
    df = _rows(ds, (pair.pinion.teeth, pair.wheel.teeth), tsa_angle)
    t1 = time.perf_counter()
    snr = sorted(ds.manifest.snr_db.dropna().unique().tolist())
    print(f"{path.name} (SNR {snr} dB): {len(df)} monitored pitted recordings of {df.unit_id.nunique()} units, "
          f"read in {t1 - t0:.0f} s")
    mesh = [f"mesh{h}" for h in range(1, MESH_HARMONICS + 1)]
    print("1. median |D(mZ)| / sqrt(N(mZ)) at the mesh harmonics m = 1 .. 10, per grade "
          "(about 1: buried in the healthy run-to-run spread):")
    print(df.groupby("grade")[mesh].median().round(2).to_string())
    mesh_median = float(np.nanmedian(df[mesh].to_numpy()))
    coef = [f"c{j}" for j in range(2 * N_BUMPS)]
    f1, mae, amae = _grade_cv(df, coef, folds)
    print(f"2. grading from the 16 modulation coefficients at the labelled tooth: macro-F1 {f1:.3f}, "
          f"grade MAE {mae:.3f}, area MAE {100 * amae:.2f} points")
    slope, between, within = _energy_scatter(df)
    print(f"3. rel_excess_db against log10(area): {slope:.1f} dB per decade; scatter of the unit x point "
          f"intercepts {between:.2f} dB, within a unit and point {within:.2f} dB (one grade spans "
          f"{slope * np.log10(8 / 3):.1f} dB at this slope: slight, 3-8 %)")
    print(f"RESULT dataset={path.name} mesh_ratio_median={mesh_median:.2f} coef_macro_f1={f1:.3f} "
          f"coef_area_mae_pts={100 * amae:.2f} energy_slope_db_per_decade={slope:.1f} "
          f"energy_between_db={between:.2f} energy_within_db={within:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="data/datasets/fleet", help="a units dataset (generate design=units)")
    ap.add_argument("--folds", type=int, default=5, help="folds of whole units")
    ap.add_argument("--representations", action="store_true",
                    help="also the three routes from the vibration back towards dk (module docstring)")
    ap.add_argument("--tsa-angle", default="speed", choices=("speed", "tach"), help="TSA angle reference")
    args = ap.parse_args(argv)
    path = Path(args.dataset)
    try:
        ds = open_units_dataset(path, "grading studies")
    except (FileNotFoundError, ValueError) as exc:
        print(f"--dataset {str(path)!r}: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows, dk = stiffness_changes(ds.manifest)
    t1 = time.perf_counter()
    c = grading_from_stiffness(rows, dk, folds=args.folds)
    t2 = time.perf_counter()
    print(f"{path.name}: {c.n_states} pitted states of {c.n_units} units; dk tables {t1 - t0:.0f} s, "
          f"{c.n_folds}-fold cross-validation by unit {t2 - t1:.0f} s")
    print(f"grading from the exact stiffness change (pitted grades): macro-F1 {c.macro_f1:.3f}, grade MAE "
          f"{c.grade_mae:.3f}, area MAE {100 * c.area_mae:.2f} points; 1-NN error {c.nn_error:.3f} "
          f"(Bayes error >= {c.nn_error / 2:.4f})")
    print(c.confusion.to_string())
    print(f"RESULT dataset={path.name} n_states={c.n_states} macro_f1={c.macro_f1:.3f} grade_mae={c.grade_mae:.3f} "
          f"area_mae_pts={100 * c.area_mae:.2f} nn_error={c.nn_error:.3f}")
    if args.representations:
        _representations(ds, path, args.folds, args.tsa_angle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
