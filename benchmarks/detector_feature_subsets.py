"""Does boosting add to the learned matched-subspace statistic? (issue #15)

    .venv/bin/python benchmarks/detector_feature_subsets.py [--dataset data/datasets/fleet]

On the full-size design's cached feature tables (scalar, baseline-relative, modulation: run
``python -m gearml.train experiment=fleet`` once to build them), the test units of
``train experiment=fleet`` (``assign_unit_splits``: 0.15 / 0.15, seed 0), per recording and
SNR level: AUROC of each learned statistic alone (``rel_mod_z_max``, ``rel_mf_z_max`` and
their cold counterparts ``tsa_mod_z_max``, ``tsa_mf_z_max``; and the cold sector energy
``tsa_sector_band_z_max``: the obvious alternative, no model) against HistGradientBoosting
(the train config's settings, no calibration: AUROC does not need it) trained on the
training units with (a) every feature the fleet run uses, (b) the baseline-relative ones
only, (c) ``rel_mod_z_max`` and the noise level, (d) both learned statistics and the noise
level, (e) all four and the noise level; each on the validation units too (the data a
choice between them may be made on). The newest cache of each kind is read. Ends with one
RESULT line (10 dB figures).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import roc_auc_score

from gearml.datasets.splits import assign_unit_splits
from gearml.models.evaluation import feature_columns

REPO = Path(__file__).resolve().parents[1]


def _table(root: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The monitored model table as the trainer joins it (scalar, baseline-relative without
    ``n_baseline``, modulation) with the manifest's ``baseline`` flag, and the manifest."""
    feats = root / "features"
    parts = []
    for kind in ("scalar", "baseline", "modulation"):
        found = sorted(feats.glob(f"{kind}-*/{kind}.parquet"))
        if not found:
            raise SystemExit(f"{feats}: no cached {kind} table; run python -m gearml.train experiment=fleet first")
        parts.append(pd.read_parquet(max(found, key=lambda p: p.stat().st_mtime)))
    df = parts[0]
    for p in parts[1:]:
        df = df.merge(p.drop(columns=["n_baseline"], errors="ignore"), on="recording_id")
    man = pd.read_parquet(root / "manifest.parquet")
    df = df.merge(man[["recording_id", "baseline"]], on="recording_id")
    return df, man


def _per_snr(y, score, snr) -> dict:
    return {float(s): float(roc_auc_score(y[snr == s], score[snr == s])) for s in np.unique(snr)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default=str(REPO / "data/datasets/fleet"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    df, man = _table(Path(args.dataset))
    split = assign_unit_splits(man, test_fraction=0.15, val_fraction=0.15, seed=0)
    split_of = dict(zip(man["recording_id"], split))
    feats = feature_columns(df.drop(columns=["baseline"]))
    df = df[~df["baseline"].astype(bool)].copy()
    df["split"] = df["recording_id"].map(split_of)
    tr = df[df["split"] == "train"]
    parts = {name: df[df["split"] == name] for name in ("val", "test")}
    y_tr = (tr["grade"] > 0).to_numpy(int)
    rel = [c for c in feats if c.startswith("rel_")] + ["tsa_noise_db"]
    print(f"{len(tr)} training / {len(parts['val'])} validation / {len(parts['test'])} test recordings (monitored), "
          f"{len(feats)} features")

    def scored(score_of) -> dict:
        return {name: _per_snr((p["grade"] > 0).to_numpy(int), score_of(p), p["snr_db"].to_numpy(float))
                for name, p in parts.items()}

    rows = {f"{c} alone (no model)": scored(lambda p, c=c: p[c].fillna(-np.inf).to_numpy())
            for c in ("rel_mod_z_max", "rel_mf_z_max", "tsa_mod_z_max", "tsa_mf_z_max", "tsa_sector_band_z_max")
            if c in df}
    variants = [("hgb, every feature", feats), ("hgb, baseline-relative only", rel),
                ("hgb, rel_mod_z_max + noise", ["rel_mod_z_max", "tsa_noise_db"])]
    if "rel_mf_z_max" in df:
        variants.append(("hgb, both statistics + noise", ["rel_mod_z_max", "rel_mf_z_max", "tsa_noise_db"]))
    if "tsa_mf_z_max" in df:
        variants.append(("hgb, the four learned statistics + noise",
                         ["rel_mod_z_max", "rel_mf_z_max", "tsa_mod_z_max", "tsa_mf_z_max", "tsa_noise_db"]))
    for name, cols in variants:
        m = HistGradientBoostingClassifier(max_iter=300, learning_rate=0.05, max_leaf_nodes=31,
                                           random_state=0).fit(tr[cols], y_tr)
        rows[f"{name} ({len(cols)})"] = scored(lambda p, m=m, cols=cols: m.predict_proba(p[cols])[:, 1])
    levels = sorted(next(iter(rows.values()))["test"])
    for part in ("test", "val"):
        print(f"AUROC per recording, {part} units: " + " | ".join(f"{s:g} dB" for s in levels))
        for name, per in rows.items():
            print(f"  {name:40s} " + " | ".join(f"{per[part][s]:.3f}" for s in levels))
    alone = rows["rel_mod_z_max alone (no model)"]["test"][10.0]
    best = max(v["test"][10.0] for k, v in rows.items() if k.startswith("hgb"))
    print(f"RESULT auroc_10db_statistic_alone={alone:.3f} auroc_10db_best_hgb={best:.3f} "
          f"ratio_best_hgb_over_statistic={best / alone:.3f} wall_s={time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
