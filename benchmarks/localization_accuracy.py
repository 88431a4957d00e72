"""Faulty-tooth localization on the held-out units of a dataset (issue #17).

    .venv/bin/python benchmarks/localization_accuracy.py [--experiment fleet] [--split test]
        [--max-units N] [--no-oracle] [--no-subspace] [--detection] [-- extra train overrides]

Composes ``python -m gearml.train experiment=<experiment>`` (its dataset and its split by
unit), takes the units of ``--split``, names the pitted tooth of every pitting recording of
them (:func:`gearml.validation.localization.localization_table`: baseline-relative against
the unit's healthy baseline at the same operating point, cold, and the two simple
baselines; and, unless ``--no-oracle``, the matched filter that knows each pit's signature
from the recording's noiseless twins: what the data allow; and, unless ``--no-subspace``,
the teeth scored by the learned modulation subspace of ``features.modulation``, fitted on
the split's *training* units as ``gearml.train`` fits it), prints top-1 accuracy per SNR
and grade, writes the per-recording table to
``data/localization/<dataset>_<split>.parquet`` and ends with one ``RESULT`` line (top-1 of
the baseline-relative method for moderate-and-worse pits at >= 10 dB and slight pits at
20 dB: the issue's goals). ``--detection`` instead scores the localizer as a detector: AUROC
per SNR of the highest tooth score over every monitored recording of the split, beside the
plain-sector statistic ``rel_band_sector_z_max``, the learned subspace's ``rel_mod_z_max`` and its
mean direction's one-sided matched filter ``rel_mf_z_max``
(:func:`gearml.validation.localization.detection_scores`).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", default="fleet")
    ap.add_argument("--split", default="test", choices=("train", "val", "test", "all"))
    ap.add_argument("--max-units", type=int, default=None, help="the first N units of the split (quick look)")
    ap.add_argument("--no-oracle", action="store_true", help="skip the signature-knowing reference (no simulation)")
    ap.add_argument("--detection", action="store_true", help="AUROC per SNR of the highest tooth score")
    ap.add_argument("--no-subspace", action="store_true",
                    help="skip the learned modulation subspace (fitted on the split's training units)")
    ap.add_argument("extra", nargs="*", help="further train overrides (after --)")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    from gearml._app import compose_config
    from gearml.datasets.store import open_dataset
    from gearml.training.run import RunContext, TrainConfig
    from gearml.validation.localization import accuracy_table, localization_table

    t0 = time.perf_counter()
    public, _ = RunContext.split(compose_config("train", [f"experiment={args.experiment}", *args.extra]))
    cfg = TrainConfig.from_dict(public)
    ds = open_dataset(cfg.data.path(ROOT))
    split = cfg.data.split.assign(ds.manifest)
    pick = np.ones(len(split), bool) if args.split == "all" else split.to_numpy() == args.split
    units = sorted(ds.manifest.unit_id[pick].unique())
    if args.max_units:
        units = units[:args.max_units]
    subspace = None if args.no_subspace else _subspace(ds, cfg, split)
    if args.detection:
        _detection(ds, units, cfg.features.get("tsa_angle", "speed"), t0, subspace)
        return
    table = localization_table(ds, units, tsa_angle=cfg.features.get("tsa_angle", "speed"), progress=True,
                               dynamics=None if args.no_oracle else ds.card["config"]["dynamics"],
                               subspace=subspace)
    acc = accuracy_table(table)
    print(f"{Path(cfg.data.dataset).name}, {args.split} units: {len(units)}, pitted recordings: {len(table)}")
    print(acc.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    out = ROOT / "data" / "localization"
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{Path(cfg.data.dataset).name}_{args.split}.parquet"
    table.to_parquet(path)
    print(f"per-recording table: {path}")
    big = table[table.grade >= 2].event_mesh_periods.dropna()
    nxt = ((table.tooth_rel_sector - table.faulty_tooth) % table.teeth).isin((0, 1)).mean()
    print(f"energy peak of the baseline difference, moderate and worse: median {big.median():.2f}, "
          f"quartiles {big.quantile(0.25):.2f} / {big.quantile(0.75):.2f} mesh periods after the pitted "
          f"tooth's engagement; the plain sector (rel_sector_argmax) names tooth k or k+1 in "
          f"{nxt:.3f} of the pitted recordings")

    def top1(mask, col="tooth_baseline") -> float:
        g = table[mask]
        return float(np.mean(g[col] == g.faulty_tooth)) if len(g) and col in g else float("nan")

    hi, slight = (table.grade >= 2) & (table.snr_db >= 10), (table.grade == 1) & (table.snr_db == 20)
    print(f"RESULT top1_moderate_plus_ge10db={top1(hi):.3f} top1_slight_20db={top1(slight):.3f} "
          f"oracle_moderate_plus_ge10db={top1(hi, 'tooth_oracle'):.3f} "
          f"oracle_slight_20db={top1(slight, 'tooth_oracle'):.3f} "
          f"subspace_moderate_plus_ge10db={top1(hi, 'tooth_subspace'):.3f} "
          f"subspace_slight_20db={top1(slight, 'tooth_subspace'):.3f} "
          f"n={len(table)} wall_s={time.perf_counter() - t0:.0f}")


def _subspace(ds, cfg, split):
    """The learned modulation subspace, fitted as ``train features.modulation=true`` fits it:
    on the training units of this split (never the units scored here unless --split train/all)."""
    from gearml.datasets.feature_cache import modulation_coefficient_table
    from gearml.training.modulation import fit_recordings, fit_subspace
    ids = fit_recordings(ds.manifest, dict(zip(ds.manifest.recording_id, split)), cfg.seed)
    sub = fit_subspace(modulation_coefficient_table(ds, ids, cfg.features, progress=True))
    print(f"modulation subspace: {sub.n_fitted} training recordings, variance fractions "
          + " / ".join(f"{v:.3f}" for v in sub.variance_fraction))
    return sub


def _detection(ds, units, tsa_angle: str, t0: float, subspace=None) -> None:
    from sklearn.metrics import roc_auc_score

    from gearml.validation.localization import detection_scores
    d = detection_scores(ds, units, tsa_angle, progress=True, subspace=subspace)
    y = (d.grade > 0).to_numpy()
    out = {}
    for col in ("tooth_z_max", "rel_band_sector_z_max", "rel_mod_z_max", "rel_mf_z_max", "tsa_mod_z_max", "tsa_mf_z_max"):
        if col not in d:
            continue
        for snr, g in d.groupby(d.snr_db.fillna(np.inf)):
            yy = (g.grade > 0).to_numpy()
            if 0 < yy.sum() < len(yy):
                out[f"{col}_auroc_snr{snr:g}"] = roc_auc_score(yy, g[col].fillna(-np.inf))
    print(f"{len(d)} monitored recordings ({int(y.sum())} pitted)")
    _slight_by_radius(ds, d)
    print("RESULT " + " ".join(f"{k}={v:.3f}" for k, v in out.items()) + f" wall_s={time.perf_counter() - t0:.0f}")


def _slight_by_radius(ds, d) -> None:
    """Where on the flank the slight pits that the statistics miss sit: each slight
    recording's mean pit-centre radius (the manifest's pits, mm) beside its highest
    statistic, against the healthy recordings' maximum (README, *Where the pitting starts*)."""
    import json

    col = "rel_mod_z_max" if "rel_mod_z_max" in d else "tooth_z_max"
    pits = dict(zip(ds.manifest.recording_id, ds.manifest.pits_json))
    slight = d[d.grade == 1].copy()
    if slight.empty:
        return
    slight["radius_mm"] = [1e3 * float(np.mean([p[2] for p in json.loads(pits[r])])) for r in slight.recording_id]
    top = d[d.grade == 0][col].max()
    print(f"slight pits: mean pit-centre radius and {col} (healthy maximum {top:.1f}):")
    for lo, hi in ((0.0, 31.0), (31.0, 31.5), (31.5, np.inf)):
        g = slight[(slight.radius_mm >= lo) & (slight.radius_mm < hi)][col]
        if len(g):
            print(f"  {lo:4.1f}-{hi:4.1f} mm: {len(g):3d} recordings, {col} {g.min():.1f} .. {g.max():.1f}, "
                  f"{int((g <= top).sum())} at or below the healthy maximum")


if __name__ == "__main__":
    main()
