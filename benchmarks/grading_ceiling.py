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

    .venv/bin/python benchmarks/grading_ceiling.py [--dataset data/datasets/fleet] [--folds 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gearml.datasets.store import open_dataset
from gearml.validation.detectability import grading_from_stiffness, stiffness_changes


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
    return 0


if __name__ == "__main__":
    sys.exit(main())
