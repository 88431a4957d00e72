"""``python -m gearml.rig``: validation on the real SpectraQuest recordings, in MLflow.

Experiments (experiment ``rig-validation``), each a run with per-window and per-recording
metrics beside the majority-class and RMS/kurtosis-threshold baselines:

1. ``real_to_real``: leave-one-load-out over the 7 loads (train on six loads' files, test
   on the healthy and broken file of the seventh), for each model.
2. ``sim_to_real``: trained only on a rig-matched simulated dataset
   (``generate experiment=rig_sim``), tested on all 14 real recordings.
3. ``sim_to_real_adapted``: the same, with each domain's features standardised by that
   domain's own (unlabelled) statistics, a feature-level AdaBN/CORAL; shown beside 2.
4. ``few_shot_k1``, ``few_shot_k3``: simulation plus k real recordings per class (their
   windows weighted 10x), tested on the other real files, beside the same model without
   them and the baselines; mean over 5 seeded draws of the k files.

Both use order-domain windows (:mod:`gearml.features.order_domain`): the sampling rate is
undocumented, so speed comes from the 32x mesh line and everything is per revolution.
Splits are by file; a recording's verdict is the mean window probability (vote).
"""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from .features.order_domain import estimate_samples_per_rev, order_window_features
from .models import metrics as M
from .models.baselines import MajorityClassifier, ThresholdDetector

FILE_RE = re.compile(r"^([hb])30hz(\d+)\.csv\.gz$")


class RigConfigError(ValueError):
    pass


def real_windows(folder, channel: str = "a1", spr_range=(400.0, 470.0), **kw) -> pd.DataFrame:
    """Order-domain feature rows of every ``{h|b}30hz{load}.csv.gz`` in ``folder``."""
    folder = Path(folder)
    files = sorted(p for p in folder.glob("*.csv.gz") if FILE_RE.match(p.name)) if folder.is_dir() else []
    if not files:
        raise RigConfigError(f"data.real_folder = {str(folder)!r}: no {{h|b}}30hz{{load}}.csv.gz files")
    rows = []
    for p in files:
        kind, load = FILE_RE.match(p.name).groups()
        x = pd.read_csv(p, usecols=[channel])[channel].to_numpy(dtype=float)
        spr = estimate_samples_per_rev(x, 32, spr_range)
        for r in order_window_features(x, spr, 32, **kw):
            rows.append({"recording": p.name, "label": int(kind == "b"), "load_percent": int(load),
                         "samples_per_rev": spr, "source": "real", **r})
    return pd.DataFrame(rows)


def sim_windows(dataset_path, spr_range=(250.0, 450.0), **kw) -> pd.DataFrame:
    """The same rows for a generated dataset (acceleration channel; label = not healthy)."""
    from .data.dataset import open_dataset
    ds = open_dataset(dataset_path)
    rows = []
    for rows_m, arr in ds.iter_shards():
        for (_, m), sig in zip(rows_m.iterrows(), arr):
            x = np.asarray(sig[0], dtype=float)
            spr = estimate_samples_per_rev(x, 32, spr_range)
            for r in order_window_features(x, spr, 32, **kw):
                rows.append({"recording": m.recording_id, "label": int(m.fault_type != "healthy"),
                             "load_percent": float(m.torque_nm), "samples_per_rev": spr,
                             "source": "sim", **r})
    return pd.DataFrame(rows)


def _features(df: pd.DataFrame) -> list[str]:
    return [c for c in df.columns if c.startswith(("order_", "tsa_", "time_"))
            and df[c].notna().all() and np.isfinite(df[c]).all()]


def make_model(name: str, seed: int):
    if name == "hgb":
        from sklearn.ensemble import HistGradientBoostingClassifier
        return HistGradientBoostingClassifier(max_iter=200, learning_rate=0.05, random_state=seed,
                                              class_weight="balanced")
    if name == "logreg":
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        return make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000,
                                                                  class_weight="balanced"))
    raise RigConfigError(f"models entry {name!r}: choose hgb or logreg")


def _metrics(test: pd.DataFrame, p: np.ndarray, prefix: str) -> dict:
    out = {f"{prefix}window_{k}": v for k, v in M.detection_metrics(test.label, p).items()}
    ids, agg = M.aggregate_by_recording(test.recording.to_numpy(), p[:, None])
    y = test.drop_duplicates("recording").set_index("recording").loc[ids, "label"].to_numpy()
    out.update({f"{prefix}recording_{k}": v for k, v in M.detection_metrics(y, agg[:, 0]).items()})
    return out


def leave_load_out(real: pd.DataFrame, model: str, seed: int):
    cols = _features(real)
    preds, base_preds = np.zeros(len(real)), {"majority": np.zeros(len(real)),
                                              "threshold": np.zeros(len(real))}
    for load in sorted(real.load_percent.unique()):
        te = (real.load_percent == load).to_numpy()
        tr = ~te
        est = make_model(model, seed).fit(real.loc[tr, cols], real.label[tr])
        preds[te] = est.predict_proba(real.loc[te, cols])[:, 1]
        maj = MajorityClassifier().fit(real[tr], real.label[tr])
        base_preds["majority"][te] = maj.predict_proba(real[te])[:, -1] * (maj.classes_[-1] == 1)
        thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(real[tr], real.label[tr])
        base_preds["threshold"][te] = thr.predict_proba(real[te])[:, 1]
    out = _metrics(real, preds, "test_")
    for k, p in base_preds.items():
        out.update(_metrics(real, p, f"baseline_{k}_"))
    return out, preds, cols


def _domain_standardize(df: pd.DataFrame, cols: list[str]) -> pd.DataFrame:
    """Z-score features with the domain's own mean and std (no labels used): the
    feature-level analogue of AdaBN / a diagonal CORAL, aligning first and second moments
    of simulated and real features."""
    X = df[cols]
    return (X - X.mean()) / (X.std(ddof=0) + 1e-9)


def sim_to_real(sim: pd.DataFrame, real: pd.DataFrame, model: str, seed: int, adapt: bool = False):
    cols = [c for c in _features(sim) if c in _features(real)]
    Xs, Xr = (_domain_standardize(sim, cols), _domain_standardize(real, cols)) if adapt \
        else (sim[cols], real[cols])
    est = make_model(model, seed).fit(Xs, sim.label)
    p = est.predict_proba(Xr)[:, 1]
    out = _metrics(real, p, "test_")
    thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(sim, sim.label)
    out.update(_metrics(real, thr.predict_proba(real)[:, 1], "baseline_threshold_"))
    out.update(_metrics(real, np.full(len(real), float(sim.label.mean() >= 0.5)), "baseline_majority_"))
    importances = None
    if model == "logreg":
        coef = est[-1].coef_[0]
        importances = pd.DataFrame({"feature": cols, "weight": coef}).sort_values(
            "weight", key=np.abs, ascending=False)
    return out, p, cols, importances


def few_shot(sim: pd.DataFrame, real: pd.DataFrame, model: str, seed: int, k: int,
             n_draws: int = 5, real_weight: float = 10.0):
    """Sim + k real recordings per class: fine-tune by adding their windows (weighted
    ``real_weight`` each) to the simulated training set; test on the remaining real files.

    Repeated over ``n_draws`` seeded draws of the k files; returns the mean metrics of the
    adapted model, of the same model trained on simulation only (same test files), and of
    the trivial baselines fitted on the k real files alone.
    """
    cols = [c for c in _features(sim) if c in _features(real)]
    files = real.drop_duplicates("recording")[["recording", "label"]]
    rng = np.random.default_rng(seed)
    acc: dict[str, list[float]] = {}
    base = make_model(model, seed).fit(sim[cols], sim.label)
    for _ in range(n_draws):
        pick = [str(f) for lab in (0, 1)
                for f in rng.choice(files[files.label == lab].recording.to_numpy(), k, replace=False)]
        tr = real.recording.isin(pick).to_numpy()
        te = ~tr
        X = pd.concat([sim[cols], real.loc[tr, cols]])
        y = np.concatenate([sim.label.to_numpy(), real.label.to_numpy()[tr]])
        w = np.concatenate([np.ones(len(sim)), np.full(int(tr.sum()), real_weight)])
        est = make_model(model, seed)
        if hasattr(est, "steps"):
            est.fit(X, y, **{f"{est.steps[-1][0]}__sample_weight": w})
        else:
            est.fit(X, y, sample_weight=w)
        test = real[te]
        m = _metrics(test, est.predict_proba(test[cols])[:, 1], "test_")
        m.update(_metrics(test, base.predict_proba(test[cols])[:, 1], "unadapted_"))
        thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(real[tr], real.label[tr])
        m.update(_metrics(test, thr.predict_proba(test)[:, 1], "baseline_threshold_"))
        m.update(_metrics(test, np.full(len(test), 0.5), "baseline_majority_"))
        for key, v in m.items():
            acc.setdefault(key, []).append(float(v))
    return {key: float(np.nanmean(v)) for key, v in acc.items()}


def run(cfg: dict) -> dict:
    import mlflow

    from .tracking import default_tracking_uri, git_commit, setup_mlflow, ui_command
    cwd = Path(cfg.get("_cwd", "."))
    folder = Path(cfg["data"]["real_folder"])
    folder = folder if folder.is_absolute() else cwd / folder
    kw = {"revs_per_window": int(cfg["features"]["revs_per_window"]),
          "max_order": int(cfg["features"]["max_order"])}
    real = real_windows(folder, cfg["data"]["channel"], tuple(cfg["data"]["spr_range"]), **kw)
    uri = cfg["logger"].get("tracking_uri") or default_tracking_uri(cfg["data_root"], cfg.get("_cwd"))
    setup_mlflow(uri, cfg["logger"]["experiment"], cfg["data_root"], cfg.get("_cwd"))
    results = {}
    sim = None
    if any(e.startswith(("sim_to_real", "few_shot")) for e in cfg["experiments"]):
        sp = Path(cfg["data"]["sim_dataset"])
        sp = sp if sp.is_absolute() else cwd / sp
        try:
            sim = sim_windows(sp, **kw)
        except FileNotFoundError as exc:
            raise RigConfigError(f"data.sim_dataset = {str(sp)!r}: {exc}") from None
    for exp in cfg["experiments"]:
        for model in cfg["models"]:
            tags = {"experiment": exp, "model": model, "git.commit": git_commit(),
                    "real.folder": str(folder), "real.channel": cfg["data"]["channel"]}
            with mlflow.start_run(run_name=f"{exp}|{model}", tags=tags) as r:
                mlflow.log_params({"revs_per_window": kw["revs_per_window"],
                                   "max_order": kw["max_order"], "channel": cfg["data"]["channel"],
                                   "n_real_windows": len(real), "seed": cfg["seed"]})
                if exp == "real_to_real":
                    m, p, cols = leave_load_out(real, model, int(cfg["seed"]))
                    imp = None
                elif exp in ("sim_to_real", "sim_to_real_adapted"):
                    m, p, cols, imp = sim_to_real(sim, real, model, int(cfg["seed"]),
                                                  adapt=exp.endswith("adapted"))
                    mlflow.log_params({"n_sim_windows": len(sim), "sim_dataset": str(cfg["data"]["sim_dataset"])})
                elif exp.startswith("few_shot_k"):
                    k = int(exp[len("few_shot_k"):])
                    m = few_shot(sim, real, model, int(cfg["seed"]), k)
                    mlflow.log_params({"k_real_per_class": k, "n_draws": 5, "real_weight": 10.0})
                    mlflow.log_metrics({kk: float(v) for kk, v in m.items()})
                    results[f"{exp}|{model}"] = m
                    print(f"{exp:<13} {model:<7} per recording (mean of 5 draws): balanced acc "
                          f"{m['test_recording_balanced_accuracy']:.3f}, AUROC {m['test_recording_auroc']:.3f} | "
                          f"unadapted {m['unadapted_recording_balanced_accuracy']:.3f} / "
                          f"{m['unadapted_recording_auroc']:.3f} | threshold on the k files "
                          f"{m['baseline_threshold_recording_balanced_accuracy']:.3f}")
                    continue
                else:
                    raise RigConfigError(f"experiments entry {exp!r}: real_to_real, sim_to_real, "
                                         "sim_to_real_adapted or few_shot_k<N>")
                mlflow.log_metrics({k: float(v) for k, v in m.items()})
                with tempfile.TemporaryDirectory() as tmp:
                    pr = real[["recording", "label", "load_percent", "window"]].assign(p_faulty=p)
                    pr.to_csv(Path(tmp) / "window_predictions.csv", index=False)
                    mlflow.log_artifact(str(Path(tmp) / "window_predictions.csv"), "tables")
                    per_rec = pr.groupby(["recording", "label", "load_percent"]).p_faulty.mean().reset_index()
                    per_rec.to_csv(Path(tmp) / "recording_predictions.csv", index=False)
                    mlflow.log_artifact(str(Path(tmp) / "recording_predictions.csv"), "tables")
                    if imp is not None:
                        imp.to_csv(Path(tmp) / "feature_weights.csv", index=False)
                        mlflow.log_artifact(str(Path(tmp) / "feature_weights.csv"), "tables")
                results[f"{exp}|{model}"] = m
                print(f"{exp:<13} {model:<7} per recording: balanced acc "
                      f"{m['test_recording_balanced_accuracy']:.3f}, AUROC {m['test_recording_auroc']:.3f} | "
                      f"per window: balanced acc {m['test_window_balanced_accuracy']:.3f}, AUROC "
                      f"{m['test_window_auroc']:.3f} | threshold baseline (recording) "
                      f"{m['baseline_threshold_recording_balanced_accuracy']:.3f}")
    print(f"MLflow experiment {cfg['logger']['experiment']!r}: {ui_command(uri)}")
    return results


if __name__ == "__main__":
    from ._app import run_hydra_app
    run_hydra_app("rig", run, (RigConfigError,))
