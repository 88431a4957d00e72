"""How well could any grader grade from what a pit does to the gear mesh?

In gearml's simulator a pit acts on the vibration only through the time-varying mesh
stiffness (the seed's potential-energy TVMS with the pit's width and depth removed at each
tooth height). The rest of a recording -- the unit's housing, the operating point, the
speed wobble, the noise -- is drawn independently of the pits. So the grade reaches the
vibration only through the stiffness change ``dk(theta) = k_pitted - k_healthy`` over the
pitted tooth's engagement, and no grader working from the vibration can know more about
the grade than one that sees ``dk`` exactly (the data-processing inequality:
grade -> pit layout -> dk -> vibration).

This script measures the grading that ``dk`` allows on a units dataset: for every pitted
state of every unit (one row per unit and state; the layout is the manifest's
``pits_json``), ``dk`` over the 1.75 mesh periods from the tooth's entry (the contact ratio
is 1.6-1.7), relative to the healthy mean stiffness, 4 table points a sample; then a
gradient-boosting grader and area regressor, and a 1-nearest-neighbour grader, cross-
validated over folds of whole units. The 1-NN error ``R_NN`` bounds the Bayes error from
below asymptotically (Cover & Hart 1967, "Nearest neighbor pattern classification",
IEEE Trans. Inf. Theory 13(1)): ``R* >= R_NN / 2`` for the small errors here. What it
leaves out (so it is a ceiling, not a target): the transfer path, the dynamics and the
noise between ``dk`` and the accelerometer.

    .venv/bin/python benchmarks/grading_ceiling.py [--dataset data/datasets/fleet] [--folds 5]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
from sklearn.metrics import f1_score
from sklearn.model_selection import GroupKFold
from sklearn.neighbors import KNeighborsClassifier

from gearml.datasets.store import open_dataset
from gearml.physics.faults import Pit, PittedTooth
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness

#: samples of dk kept: 1.75 mesh periods from the tooth's entry, every 4th of 256 a mesh
SPAN_MESH_PERIODS, STRIDE, POINTS_PER_MESH = 1.75, 4, 256


def stiffness_changes(manifest: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """One row per pitted (unit, state) and its ``dk`` profile relative to the healthy mean
    stiffness (the pits moved to tooth 0: which tooth is pitted says nothing of the grade)."""
    rows = manifest[manifest.fault_type == "pitting"].drop_duplicates(["unit_id", "state"]).reset_index(drop=True)
    pair = gear_pair_preset(rows.gear_pair.iloc[0])
    healthy = mesh_stiffness(pair, points_per_mesh=POINTS_PER_MESH).stiffness_n_per_m
    n = int(SPAN_MESH_PERIODS * POINTS_PER_MESH)
    dk = np.array([
        ((mesh_stiffness(pair, (PittedTooth(0, tuple(Pit(*p) for p in json.loads(pj))),),
                         points_per_mesh=POINTS_PER_MESH).stiffness_n_per_m - healthy) / healthy.mean())[:n:STRIDE]
        for pj in rows.pits_json])
    return rows, dk


def cross_validated(rows: pd.DataFrame, dk: np.ndarray, folds: int, seed: int = 0) -> dict:
    """Out-of-fold grade, area and 1-NN grade over folds of whole units."""
    y, a, g = rows.grade.to_numpy(), rows.pitted_area_fraction.to_numpy(), rows.unit_id.to_numpy()
    X = np.column_stack([dk, dk.sum(axis=1), dk.min(axis=1)])
    pg, pa, pn = np.zeros_like(y), np.zeros_like(a), np.zeros_like(y)
    for tr, te in GroupKFold(n_splits=folds).split(X, y, g):
        kw = dict(max_iter=300, learning_rate=0.05, random_state=seed)
        pg[te] = HistGradientBoostingClassifier(**kw).fit(X[tr], y[tr]).predict(X[te])
        pa[te] = HistGradientBoostingRegressor(**kw).fit(X[tr], a[tr]).predict(X[te])
        pn[te] = KNeighborsClassifier(1).fit(dk[tr], y[tr]).predict(dk[te])
    return {"macro_f1": float(f1_score(y, pg, average="macro")), "grade_mae": float(np.mean(np.abs(pg - y))),
            "area_mae_pts": float(100 * np.mean(np.abs(pa - a))), "nn_error": float(np.mean(pn != y)),
            "confusion": pd.crosstab(pd.Series(y, name="grade"), pd.Series(pg, name="predicted"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="data/datasets/fleet", help="a units dataset (generate design=units)")
    ap.add_argument("--folds", type=int, default=5, help="folds of whole units")
    args = ap.parse_args(argv)
    path = Path(args.dataset)
    try:
        ds = open_dataset(path)
    except (FileNotFoundError, ValueError) as exc:
        print(f"--dataset {str(path)!r}: {exc}", file=sys.stderr)
        return 2
    if "unit_id" not in ds.manifest:
        print(f"--dataset {str(path)!r}: not a units design (no unit_id column)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows, dk = stiffness_changes(ds.manifest)
    t1 = time.perf_counter()
    r = cross_validated(rows, dk, args.folds)
    t2 = time.perf_counter()
    print(f"{path.name}: {len(rows)} pitted states of {rows.unit_id.nunique()} units; dk tables {t1 - t0:.0f} s, "
          f"{args.folds}-fold cross-validation by unit {t2 - t1:.0f} s")
    print(f"grading from the exact stiffness change (pitted grades): macro-F1 {r['macro_f1']:.3f}, grade MAE "
          f"{r['grade_mae']:.3f}, area MAE {r['area_mae_pts']:.2f} points; 1-NN error {r['nn_error']:.3f} "
          f"(Bayes error >= {r['nn_error'] / 2:.4f})")
    print(r["confusion"].to_string())
    print(f"RESULT dataset={path.name} n_states={len(rows)} macro_f1={r['macro_f1']:.3f} grade_mae={r['grade_mae']:.3f} "
          f"area_mae_pts={r['area_mae_pts']:.2f} nn_error={r['nn_error']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
