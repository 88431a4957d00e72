"""Validation on the real SpectraQuest recordings, in MLflow (``python -m gearml.rig``).

Experiments (experiment ``rig-validation``), each a run with per-window and per-recording
metrics beside the majority-class and RMS/kurtosis-threshold baselines:

0. ``indicators`` (:mod:`gearml.validation.indicators`): whole-recording TSA fault indicators per
   shaft and accelerometer, read in the direction a tooth fault gives them, beside the
   simulated fault, and models on those indicators alone (no windows).
1. ``real_to_real``: leave-one-load-out over the 7 loads (train on six loads' files, test
   on the healthy and broken file of the seventh), for each model.
2. ``sim_to_real``: trained only on a rig-matched simulated dataset
   (``generate experiment=rig_sim``), tested on all 14 real recordings.
3. ``sim_to_real_adapted``: the same, with each domain's features standardised by that
   domain's own (unlabelled) statistics, a feature-level AdaBN/CORAL; shown beside 2.
4. ``few_shot_k1``, ``few_shot_k3``: simulation plus k real recordings per class (their
   windows weighted 10x), tested on the other real files, beside the same model without
   them and the baselines; mean over 5 seeded draws of the k files.

Models: ``hgb`` and ``logreg`` on the order-domain feature rows; ``cnn``
(:class:`gearml.models.cnn.CNNEstimator`, detection head) on order spectrogram images of the
same windows (:mod:`gearml.features.order_images`). For the CNN, "adapted" is AdaBN (Li et
al. 2018, "Adaptive Batch Normalization for practical domain adaptation", Pattern
Recognition 80: BatchNorm statistics recomputed on the unlabelled real windows) and
few-shot is fine-tuning of the sim-trained network on the k real files for a fixed number
of epochs (no real file is left to early-stop on), shown beside AdaBN and the unadapted
network. Early stopping only ever looks at training-side files: in leave-one-load-out the
files of another training load, in sim -> real a fifth of the simulated recordings.

Everything uses order-domain windows (:mod:`gearml.features.order_domain`): the sampling
rate of the real files is undocumented, so their speed comes from the 32x mesh line and
everything is per revolution; simulated recordings carry their speed channel, which is
used instead (their 32x line is weak, 0.01 of the RMS against 0.06-0.33 in the real
files, and the mesh-line search locks onto other lines in most of them).
Splits are by file; a recording's verdict is the mean window probability (vote).
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.common.config import from_dict, to_dict, without_runtime
from gearml.validation.rig_data import (RigConfigError, RigDataConfig, RigFeaturesConfig, RigImageConfig,
                                       make_model, real_windows, sim_windows)
from gearml.models import metrics as M
from gearml.models.baselines import MajorityClassifier, ThresholdDetector
from gearml.models.cnn import CNNConfig, CNNEstimator
from gearml.plots.ml import confusion_figure
from gearml.tracking.conventions import LoggerConfig, git_commit, setup_mlflow, ui_command
from gearml.validation.indicators import IndicatorsConfig, run_indicators

EXPERIMENTS = ("indicators", "real_to_real", "sim_to_real", "sim_to_real_adapted")


def _features(df: pd.DataFrame) -> list[str]:
    return [c for c in df.columns if c.startswith(("order_", "tsa_", "time_"))
            and df[c].notna().all() and np.isfinite(df[c]).all()]


# --- the CNN family -------------------------------------------------------------------------


@dataclass(frozen=True)
class RigCNNConfig:
    """The ``cnn:`` block of ``conf/rig/config.yaml``: the detection-only network and its
    training (:attr:`network`, a :class:`~gearml.models.cnn.CNNConfig` without the area
    loss) plus the adaptation settings. A key left out takes the CNNConfig default, except
    ``num_threads`` (2: the rig's budget)."""

    channels: tuple[int, ...] = CNNConfig.channels   # per conv block
    epochs: int = CNNConfig.epochs
    patience: int = CNNConfig.patience               # epochs without a better val loss
    batch_size: int = CNNConfig.batch_size
    lr: float = CNNConfig.lr
    dropout: float = CNNConfig.dropout
    num_threads: int | None = 2                      # torch threads while training
    fine_tune_epochs: int = 10                       # few-shot fine-tuning: fixed epochs ...
    fine_tune_lr: float = 5e-4                       # ... at this learning rate
    val_fraction: float = 0.2     # of the simulated files: early stopping of the sim-trained CNN

    def __post_init__(self):
        try:
            self.network
        except ValueError as exc:                    # CNNConfig's checks, named as in the YAML
            raise ValueError(f"cnn.{exc}") from None

    @property
    def network(self) -> CNNConfig:
        """The network's :class:`~gearml.models.cnn.CNNConfig` (detection only: no area task)."""
        return CNNConfig(channels=self.channels, epochs=self.epochs, patience=self.patience,
                         batch_size=self.batch_size, lr=self.lr, dropout=self.dropout,
                         num_threads=self.num_threads, area_weight=0.0)

    def params(self) -> dict:
        """The resolved block as ``cnn.*`` run params (the YAML's spelling)."""
        return to_dict(self)


def _cnn_cfg(cnn: RigCNNConfig | dict | None) -> RigCNNConfig:
    """The typed ``cnn:`` block (a dict from the config, or already resolved)."""
    if isinstance(cnn, RigCNNConfig):
        return cnn
    return from_dict(RigCNNConfig, dict(cnn or {}), owner="cnn", error_cls=RigConfigError)


@dataclass(frozen=True)
class RigConfig:
    """``conf/rig/config.yaml`` resolved: what ``python -m gearml.rig`` runs (the module
    docstring describes the experiments and models)."""

    seed: int = 0
    data_root: str = "data"            # MLflow store (mlflow.db, mlartifacts) unless logger.tracking_uri
    data: RigDataConfig = field(default_factory=RigDataConfig)
    features: RigFeaturesConfig = field(default_factory=RigFeaturesConfig)
    # indicators, real_to_real, sim_to_real, sim_to_real_adapted, few_shot_k<N>; run in this order
    experiments: tuple[str, ...] = ("indicators", "real_to_real", "sim_to_real", "sim_to_real_adapted",
                                    "few_shot_k1", "few_shot_k3")
    models: tuple[str, ...] = ("hgb", "logreg", "cnn")   # hgb, logreg: feature rows; cnn: images
    indicators: IndicatorsConfig = field(default_factory=IndicatorsConfig)
    cnn: RigCNNConfig = field(default_factory=RigCNNConfig)
    image: RigImageConfig = field(default_factory=RigImageConfig)
    logger: LoggerConfig = field(default_factory=lambda: LoggerConfig(experiment="rig-validation"))

    def __post_init__(self):
        for model in self.models:                    # unknown names fail before any work
            if model != "cnn":
                make_model(model, 0)
        for e in self.experiments:
            if e not in EXPERIMENTS and not re.fullmatch(r"few_shot_k[1-9]\d*", e):
                raise RigConfigError(f"experiments entry {e!r}: {', '.join(EXPERIMENTS)} or few_shot_k<N>")

    @classmethod
    def from_dict(cls, raw: dict) -> RigConfig:
        """Typed from the resolved config (without gearml._app's runtime keys); a mistyped
        key or a value of the wrong type is a :class:`RigConfigError` naming it."""
        return from_dict(cls, raw, error_cls=RigConfigError)


def cnn_fit(images, y, images_val, y_val, cnn: RigCNNConfig | dict | None, seed: int) -> CNNEstimator:
    """Detection-only :class:`~gearml.models.cnn.CNNEstimator` (one dummy grade, no area
    loss), early-stopped on the validation images, which must come from files other than
    the test files."""
    c = _cnn_cfg(cnn)
    y, y_val = np.asarray(y, int), np.asarray(y_val, int)
    return CNNEstimator(c.network, n_grades=1, seed=seed).fit(
        images, y, np.zeros_like(y), np.zeros(len(y), np.float32),
        val=(images_val, y_val, np.zeros_like(y_val), np.zeros(len(y_val), np.float32)))


def cnn_predict(net: CNNEstimator, images) -> np.ndarray:
    return net.predict(images).p_faulty


def fine_tune(net: CNNEstimator, images, y, cnn: RigCNNConfig | dict | None, seed: int) -> CNNEstimator:
    """A copy of ``net`` trained further on labelled ``images`` for a fixed number of
    epochs (``cnn.fine_tune_epochs`` at ``cnn.fine_tune_lr``, class-weighted cross-entropy
    on the detection head). Fixed, not early-stopped: with k = 1 there is no real file to
    spare for validation, and the test files must not be used."""
    c = _cnn_cfg(cnn)
    return net.fine_tuned_detector(images, y, epochs=c.fine_tune_epochs, lr=c.fine_tune_lr, seed=seed)


def _split_recordings(df: pd.DataFrame, fraction: float, seed: int) -> np.ndarray:
    """Window mask of a seeded ``fraction`` of the recordings of each label (by file)."""
    rng = np.random.default_rng(seed)
    files = df.drop_duplicates("recording")[["recording", "label"]]
    pick = []
    for lab in sorted(files.label.unique()):
        f = files[files.label == lab].recording.to_numpy()
        pick += list(rng.choice(f, max(1, int(round(fraction * len(f)))), replace=False))
    return df.recording.isin(pick).to_numpy()


def cnn_fit_sim(sim: pd.DataFrame, sim_images, cnn: RigCNNConfig | dict | None, seed: int) -> CNNEstimator:
    """The sim-trained CNN: early-stopped on ``cnn.val_fraction`` of the simulated files."""
    va = _split_recordings(sim, _cnn_cfg(cnn).val_fraction, seed)
    y = sim.label.to_numpy()
    return cnn_fit(sim_images[~va], y[~va], sim_images[va], y[va], cnn, seed)


def order_band_occlusion(predict, images, test: pd.DataFrame, band_orders: float = 10.0,
                         order_step: float = 2.0, first_order: float = 2.0) -> pd.DataFrame:
    """What the CNN relies on: per band of ``band_orders`` orders, the per-window and
    per-recording AUROC when that band of every image is replaced by the image's mean
    (a flat, uninformative band), and the per-window AUROC when only that band is kept
    (everything else flattened; shows what suffices where bands are redundant).
    Reporting only; nothing is chosen with it."""
    base = _metrics(test, predict(images), "")
    n_rows = images.shape[2]
    rows = []
    per_band = max(1, int(round(band_orders / order_step)))
    for r0 in range(0, n_rows, per_band):
        occ = np.array(images, dtype=np.float32, copy=True)
        occ[:, :, r0:r0 + per_band, :] = occ.mean(axis=(2, 3), keepdims=True)
        m = _metrics(test, predict(occ), "")
        only = np.array(images, dtype=np.float32, copy=True)
        keep = only[:, :, r0:r0 + per_band, :].copy()
        only[:] = only.mean(axis=(2, 3), keepdims=True)
        only[:, :, r0:r0 + per_band, :] = keep
        rows.append({"order_low": first_order + r0 * order_step,
                     "order_high": first_order + (min(r0 + per_band, n_rows) - 1) * order_step,
                     "window_auroc": m["window_auroc"], "recording_auroc": m["recording_auroc"],
                     "window_auroc_drop": base["window_auroc"] - m["window_auroc"],
                     "window_auroc_band_only": _metrics(test, predict(only), "")["window_auroc"]})
    return pd.DataFrame(rows).sort_values(["window_auroc_drop", "window_auroc_band_only"],
                                          ascending=False, ignore_index=True)


def _metrics(test: pd.DataFrame, p: np.ndarray, prefix: str) -> dict:
    out = {f"{prefix}window_{k}": v for k, v in (M.detection_metrics(test.label, p)
                                                 | M.confusion_counts(test.label, p)).items()}
    ids, agg = M.aggregate_by_recording(test.recording.to_numpy(), p[:, None])
    y = test.drop_duplicates("recording").set_index("recording").loc[ids, "label"].to_numpy()
    out.update({f"{prefix}recording_{k}": v for k, v in (M.detection_metrics(y, agg[:, 0])
                                                         | M.confusion_counts(y, agg[:, 0])).items()})
    return out


def leave_load_out(real: pd.DataFrame, model: str, seed: int, images=None, cnn: RigCNNConfig | dict | None = None,
                   return_importances: bool = False):
    """Leave one load out. For ``model="cnn"`` (``images`` aligned with ``real``), the files
    of the next load in the cycle are the early-stopping set, never the test load.

    Returns ``(metrics, window predictions, feature columns)``, plus the importances
    (order-band occlusion for the CNN, each fold's network on its own test load; else
    None) with ``return_importances``.
    """
    cols = _features(real)
    preds, base_preds = np.zeros(len(real)), {"majority": np.zeros(len(real)),
                                              "threshold": np.zeros(len(real))}
    loads = sorted(real.load_percent.unique())
    nets = []
    for i, load in enumerate(loads):
        te = (real.load_percent == load).to_numpy()
        tr = ~te
        if model == "cnn":
            va = (real.load_percent == loads[(i + 1) % len(loads)]).to_numpy()
            y = real.label.to_numpy()
            net = cnn_fit(images[tr & ~va], y[tr & ~va], images[va], y[va], cnn, seed)
            nets.append((net, te))
            preds[te] = cnn_predict(net, images[te])
        else:
            est = make_model(model, seed).fit(real.loc[tr, cols], real.label[tr])
            preds[te] = est.predict_proba(real.loc[te, cols])[:, 1]
        maj = MajorityClassifier().fit(real[tr], real.label[tr])
        base_preds["majority"][te] = maj.predict_proba(real[te])[:, -1] * (maj.classes_[-1] == 1)
        thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(real[tr], real.label[tr])
        base_preds["threshold"][te] = thr.predict_proba(real[te])[:, 1]
    out = _metrics(real, preds, "test_")
    for k, p in base_preds.items():
        out.update(_metrics(real, p, f"baseline_{k}_"))
    if not return_importances:
        return out, preds, cols
    imp = None
    if nets:
        def predict(im):
            p = np.zeros(len(im))
            for net, te in nets:
                p[te] = cnn_predict(net, im[te])
            return p
        imp = order_band_occlusion(predict, images, real)
    return out, preds, cols, imp


def _domain_standardize(df: pd.DataFrame, cols: list[str]) -> pd.DataFrame:
    """Z-score features with the domain's own mean and std (no labels used): the
    feature-level analogue of AdaBN / a diagonal CORAL, aligning first and second moments
    of simulated and real features."""
    X = df[cols]
    return (X - X.mean()) / (X.std(ddof=0) + 1e-9)


def sim_to_real(sim: pd.DataFrame, real: pd.DataFrame, model: str, seed: int, adapt: bool = False,
                net=None, real_images=None):
    """Train on simulation only, test on every real file. For ``model="cnn"`` pass the
    sim-trained ``net`` (:func:`cnn_fit_sim`) and the real images; ``adapt`` is then AdaBN
    on the unlabelled real windows, and the importances are order-band occlusions."""
    cols = [c for c in _features(sim) if c in _features(real)]
    if model == "cnn":
        net = net.adapted_batchnorm(real_images) if adapt else net
        p = cnn_predict(net, real_images)
        importances = order_band_occlusion(lambda im: cnn_predict(net, im), real_images, real)
    else:
        Xs, Xr = (_domain_standardize(sim, cols), _domain_standardize(real, cols)) if adapt \
            else (sim[cols], real[cols])
        est = make_model(model, seed).fit(Xs, sim.label)
        p = est.predict_proba(Xr)[:, 1]
        importances = _permutation_weights(est, Xr, real.label, seed) if model == "hgb" else None
        if model == "logreg":
            coef = est[-1].coef_[0]
            importances = pd.DataFrame({"feature": cols, "weight": coef}).sort_values(
                "weight", key=np.abs, ascending=False)
    out = _metrics(real, p, "test_")
    thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(sim, sim.label)
    out.update(_metrics(real, thr.predict_proba(real)[:, 1], "baseline_threshold_"))
    out.update(_metrics(real, np.full(len(real), float(sim.label.mean() >= 0.5)), "baseline_majority_"))
    return out, p, cols, importances


def _permutation_weights(est, X: pd.DataFrame, y, seed: int) -> pd.DataFrame:
    """Per-window AUROC lost when one feature column is permuted (reporting only)."""
    from sklearn.inspection import permutation_importance
    r = permutation_importance(est, X, y, scoring="roc_auc", n_repeats=3, random_state=seed, n_jobs=1)
    return pd.DataFrame({"feature": list(X.columns), "weight": r.importances_mean}).sort_values(
        "weight", key=np.abs, ascending=False)


def few_shot(sim: pd.DataFrame, real: pd.DataFrame, model: str, seed: int, k: int,
             n_draws: int = 5, real_weight: float = 10.0, net=None, real_images=None,
             cnn: RigCNNConfig | dict | None = None):
    """Sim + k real recordings per class: fine-tune by adding their windows (weighted
    ``real_weight`` each) to the simulated training set; test on the remaining real files.

    Repeated over ``n_draws`` seeded draws of the k files; returns the mean metrics of the
    adapted model, of the same model trained on simulation only (same test files), and of
    the trivial baselines fitted on the k real files alone. For ``model="cnn"`` (``net``
    = the sim-trained CNN) the adapted model is ``net`` fine-tuned on the k files'
    windows (:func:`fine_tune`); ``adabn_`` metrics are ``net`` after AdaBN on the
    unlabelled windows of all real files.
    """
    cols = [c for c in _features(sim) if c in _features(real)]
    files = real.drop_duplicates("recording")[["recording", "label"]]
    rng = np.random.default_rng(seed)
    acc: dict[str, list[float]] = {}
    if model == "cnn":
        p_base = cnn_predict(net, real_images)
        p_adabn = cnn_predict(net.adapted_batchnorm(real_images), real_images)
    else:
        base = make_model(model, seed).fit(sim[cols], sim.label)
    for _ in range(n_draws):
        pick = [str(f) for lab in (0, 1)
                for f in rng.choice(files[files.label == lab].recording.to_numpy(), k, replace=False)]
        tr = real.recording.isin(pick).to_numpy()
        te = ~tr
        test = real[te]
        if model == "cnn":
            tuned = fine_tune(net, real_images[tr], real.label.to_numpy()[tr], cnn, seed)
            m = _metrics(test, cnn_predict(tuned, real_images[te]), "test_")
            m.update(_metrics(test, p_base[te], "unadapted_"))
            m.update(_metrics(test, p_adabn[te], "adabn_"))
            _few_shot_baselines(real, tr, test, m, acc)
            continue
        X = pd.concat([sim[cols], real.loc[tr, cols]])
        y = np.concatenate([sim.label.to_numpy(), real.label.to_numpy()[tr]])
        w = np.concatenate([np.ones(len(sim)), np.full(int(tr.sum()), real_weight)])
        est = make_model(model, seed)
        if hasattr(est, "steps"):
            est.fit(X, y, **{f"{est.steps[-1][0]}__sample_weight": w})
        else:
            est.fit(X, y, sample_weight=w)
        m = _metrics(test, est.predict_proba(test[cols])[:, 1], "test_")
        m.update(_metrics(test, base.predict_proba(test[cols])[:, 1], "unadapted_"))
        _few_shot_baselines(real, tr, test, m, acc)
    return {key: float(np.nanmean(v)) for key, v in acc.items()}


def _few_shot_baselines(real, tr, test, m: dict, acc: dict) -> None:
    """Add the baselines fitted on the k real files and accumulate the draw's metrics."""
    thr = ThresholdDetector(("time_rms", "time_kurtosis")).fit(real[tr], real.label[tr])
    m.update(_metrics(test, thr.predict_proba(test)[:, 1], "baseline_threshold_"))
    m.update(_metrics(test, np.full(len(test), 0.5), "baseline_majority_"))
    for key, v in m.items():
        acc.setdefault(key, []).append(float(v))


def _log_window_tables(real: pd.DataFrame, p: np.ndarray, imp, model: str, m: dict) -> str | None:
    """Log the window and recording predictions (and importances) of a run under
    ``tables/`` and its confusion matrices (``m``'s ``test_*_tn/fp/fn/tp``) under
    ``plots/``; returns the top importances as text, if any."""
    import mlflow

    with tempfile.TemporaryDirectory() as tmp:
        pr = real[["recording", "label", "load_percent", "window"]].assign(p_faulty=p)
        pr.to_csv(Path(tmp) / "window_predictions.csv", index=False)
        mlflow.log_artifact(str(Path(tmp) / "window_predictions.csv"), "tables")
        per_rec = pr.groupby(["recording", "label", "load_percent"]).p_faulty.mean().reset_index()
        per_rec.to_csv(Path(tmp) / "recording_predictions.csv", index=False)
        mlflow.log_artifact(str(Path(tmp) / "recording_predictions.csv"), "tables")
        for name in ("recording", "window"):
            cm = np.array([[m[f"test_{name}_tn"], m[f"test_{name}_fp"]],
                           [m[f"test_{name}_fn"], m[f"test_{name}_tp"]]])
            mlflow.log_figure(confusion_figure(cm, ["healthy", "broken"], f"{name}s, threshold 0.5"),
                              f"plots/confusion_{name}.png")
        if imp is None:
            return None
        name = "order_band_occlusion.csv" if model == "cnn" else "feature_weights.csv"
        imp.to_csv(Path(tmp) / name, index=False)
        mlflow.log_artifact(str(Path(tmp) / name), "tables")
    if model == "cnn":
        return ", ".join(f"orders {b.order_low:g}-{b.order_high:g}: AUROC drop {b.window_auroc_drop:+.3f}, "
                         f"alone {b.window_auroc_band_only:.3f}" for b in imp.head(3).itertuples())
    return ", ".join(f"{f.feature} {f.weight:+.3f}" for f in imp.head(5).itertuples())


def _summary(exp: str, model: str, m: dict) -> str:
    """One printed line per run: per-recording (and per-window or few-shot) figures beside
    the baselines."""
    head = (f"{exp:<13} {model:<7} per recording{' (mean of 5 draws)' if exp.startswith('few_shot') else ''}: "
            f"balanced acc {m['test_recording_balanced_accuracy']:.3f}, AUROC {m['test_recording_auroc']:.3f} | ")
    if not exp.startswith("few_shot"):
        cm = "[[{tn} {fp}] [{fn} {tp}]]".format(**{k: m[f"test_recording_{k}"] for k in ("tn", "fp", "fn", "tp")})
        return (head + f"confusion {cm} | per window: balanced acc {m['test_window_balanced_accuracy']:.3f}, "
                f"AUROC {m['test_window_auroc']:.3f} | threshold baseline (recording) "
                f"{m['baseline_threshold_recording_balanced_accuracy']:.3f}")
    extra = (f" | AdaBN {m['adabn_recording_balanced_accuracy']:.3f} / {m['adabn_recording_auroc']:.3f}"
             if model == "cnn" else "")
    return (head + f"unadapted {m['unadapted_recording_balanced_accuracy']:.3f} / "
            f"{m['unadapted_recording_auroc']:.3f}{extra} | threshold on the k files "
            f"{m['baseline_threshold_recording_balanced_accuracy']:.3f}")


def run(cfg: dict) -> dict:
    """The ``rig`` job on the plain resolved config (plus gearml._app's runtime keys): the
    config is typed once here (:class:`RigConfig`), then :func:`run_rig`."""
    cwd = cfg.get("_cwd")                        # where the command ran (None: the current directory)
    return run_rig(RigConfig.from_dict(without_runtime(cfg)), cwd)


def run_rig(cfg: RigConfig, cwd: str | Path | None = None) -> dict:
    """Every experiment of ``cfg`` for every model, one MLflow run each; returns
    ``{"experiment|model": metrics}`` and prints one summary line per run. Relative paths
    are taken from ``cwd``."""
    import mlflow

    base = Path(cwd if cwd is not None else ".")
    folder, sp = cfg.data.real_path(base), cfg.data.sim_path(base)
    kw = {"revs_per_window": cfg.features.revs_per_window, "max_order": cfg.features.max_order}
    models, exps, seed, cnn, channel = list(cfg.models), list(cfg.experiments), cfg.seed, cfg.cnn, cfg.data.channel
    uri = cfg.logger.uri(cfg.data_root, cwd)
    setup_mlflow(uri, cfg.logger.experiment, cfg.data_root, cwd)
    results = {}
    if "indicators" in exps:                     # whole-recording physics indicators, no windows
        results["indicators|physics"] = run_indicators(cfg.indicators, cfg.data, models, seed, folder, sp)
        exps = [e for e in exps if e != "indicators"]
    if not exps:
        print(f"MLflow experiment {cfg.logger.experiment!r}: {ui_command(uri)}")
        return results
    want_img = "cnn" in models
    image_kw = to_dict(cfg.image)
    real = real_windows(folder, channel, tuple(cfg.data.spr_range), with_images=want_img, image_kw=image_kw, **kw)
    real, real_img = real if want_img else (real, None)
    sim = None
    if any(e.startswith(("sim_to_real", "few_shot")) for e in exps):
        try:
            sim = sim_windows(sp, with_images=want_img, image_kw=image_kw, **kw)
        except FileNotFoundError as exc:
            raise RigConfigError(f"data.sim_dataset = {str(sp)!r}: {exc}") from None
        sim, sim_img = sim if want_img else (sim, None)
    sim_net = None
    for exp in exps:
        for model in models:
            if model == "cnn" and sim is not None and sim_net is None \
                    and exp.startswith(("sim_to_real", "few_shot")):
                sim_net = cnn_fit_sim(sim, sim_img, cnn, seed)   # shared by 2-4
            cnn_kw = {"net": sim_net, "real_images": real_img} if model == "cnn" else {}
            tags = {"experiment": exp, "model": model, "git.commit": git_commit(),
                    "real.folder": str(folder), "real.channel": channel}
            with mlflow.start_run(run_name=f"{exp}|{model}", tags=tags):
                mlflow.log_params({"revs_per_window": kw["revs_per_window"],
                                   "max_order": kw["max_order"], "channel": channel,
                                   "n_real_windows": len(real), "seed": seed})
                if model == "cnn":
                    mlflow.log_params({f"cnn.{k}": v for k, v in cnn.params().items()}
                                      | {f"image.{k}": v for k, v in image_kw.items()})
                if exp == "real_to_real":
                    m, p, _, imp = leave_load_out(real, model, seed, real_img, cnn, return_importances=True)
                elif exp.startswith("sim_to_real"):
                    m, p, _, imp = sim_to_real(sim, real, model, seed, adapt=exp.endswith("adapted"), **cnn_kw)
                    mlflow.log_params({"n_sim_windows": len(sim), "sim_dataset": str(cfg.data.sim_dataset)})
                else:                                                  # few_shot_k<N>
                    k = int(exp[len("few_shot_k"):])
                    m = few_shot(sim, real, model, seed, k, cnn=cnn, **cnn_kw)
                    mlflow.log_params({"k_real_per_class": k, "n_draws": 5, "real_weight": 10.0})
                    p = imp = None
                mlflow.log_metrics({kk: float(v) for kk, v in m.items()})
                if p is not None:
                    relies = _log_window_tables(real, p, imp, model, m)
                    if relies:
                        print(f"{'':<13} {model:<7} relies most on (per window, real files): {relies}")
                results[f"{exp}|{model}"] = m
                print(_summary(exp, model, m))
    print(f"MLflow experiment {cfg.logger.experiment!r}: {ui_command(uri)}")
    return results
