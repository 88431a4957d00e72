"""Evaluate any logged model on any labelled dataset, as an MLflow run (``python -m gearml.evaluate``).

    python -m gearml.evaluate model_uri=models:/gearml-detector@champion data=demo split=all

The model's own ``feature_config.json`` (logged with it) says how to build its inputs, so
the dataset's features are computed exactly as in training. Metrics are per recording
(window probabilities averaged), logged to the experiment ``logger.eval_experiment``
with the model URI, version and dataset hash as tags.
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.common.config import from_dict
from gearml.datasets.config import DataConfig
from gearml.datasets.store import open_dataset
from gearml.datasets.feature_cache import feature_table, image_cache
from gearml.models import metrics as M
from gearml.models.conformal import (NOISE_COLUMN, evaluate_conformal, grade_area_estimate, grade_area_spread,
                                     set_labels)
from gearml.tracking.loading import load_model
from gearml.inference.recordings import (FileError, RecordingSettings, channel_specs, predict_file, read_table,
                                         registry_hint, split_runtime)
from gearml.io.public import PublicLayoutError, build_manifest
from gearml.io.readers import RecordingReadError, read_recording
from gearml.plots.ml import confusion_figure, coverage_figure, roc_figure
from gearml.tracking.conventions import LoggerConfig, git_commit, setup_mlflow, ui_command, use_tracking_uri

__all__ = ["EvaluateConfig", "EvaluateConfigError", "EvaluateTrainerConfig", "RecordingsConfig", "evaluate"]


class EvaluateConfigError(ValueError):
    pass


@dataclass(frozen=True)
class RecordingsConfig(RecordingSettings):
    """The ``data`` mapping of ``conf/evaluate/recordings/*.yaml``: labelled recordings, listed in
    ``manifest`` (columns file, fault_type, grade; optional fs_hz, speed_rpm, torque_nm) or a
    public dataset in its published ``layout`` under ``root``; the reading settings are
    :class:`RecordingSettings`'."""

    layout: str | None = None                 # phm2023 | mcc5_thu | seu_gearset (gearml.io.public), or null
    root: str | None = None                   # that dataset's folder (with layout)
    grade_map: dict[int, int] | None = None   # {dataset grade: model grade}; unmapped grades are an error


@dataclass(frozen=True)
class EvaluateTrainerConfig:
    """The ``trainer`` mapping of ``conf/evaluate/config.yaml``: how a dataset's features are built."""

    n_jobs: int | None = -1     # feature extraction processes (-1: all cores)
    progress: bool = True


#: The keys that make evaluate's ``data`` mapping labelled recordings, not a generated dataset.
_RECORDINGS_KEYS = frozenset(f.name for f in dataclasses.fields(RecordingsConfig))


@dataclass(frozen=True)
class EvaluateConfig:
    """``conf/evaluate/config.yaml``: ``data`` is a generated dataset (the ``data`` group,
    :class:`~gearml.datasets.config.DataConfig`) or, with ``recordings=...``, labelled
    recordings (:class:`RecordingsConfig`)."""

    model_uri: str = "models:/gearml-detector@champion"   # or models:/NAME/VERSION, runs:/ID/detector, a folder
    split: str = "test"          # test: the data config's held-out conditions; all: every recording
    data_root: str = "data"
    trainer: EvaluateTrainerConfig = field(default_factory=EvaluateTrainerConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    data: DataConfig | RecordingsConfig = field(default_factory=DataConfig)

    def __post_init__(self):
        if self.split not in ("test", "all"):
            raise ValueError(f"split = {self.split!r}: must be test or all")

    @classmethod
    def from_dict(cls, d: dict) -> EvaluateConfig:
        """The typed config of a resolved ``evaluate`` config (less the runtime keys); ``data``
        is :class:`RecordingsConfig` when it holds any of its keys (manifest, layout, channels...)."""
        rest = {k: v for k, v in d.items() if k != "data"}
        cfg = from_dict(cls, rest, error_cls=EvaluateConfigError)
        if "data" not in d:
            return cfg
        data = d["data"]
        kind = RecordingsConfig if isinstance(data, dict) and _RECORDINGS_KEYS & set(data) else DataConfig
        return dataclasses.replace(cfg, data=from_dict(kind, data, owner="data", error_cls=EvaluateConfigError))


def _rows_and_inputs(model, ds, trainer: EvaluateTrainerConfig):
    feats = model.card.features
    if model.input_kind == "features":
        table = feature_table(ds, feats, n_jobs=trainer.n_jobs, progress=trainer.progress)
        return table, table
    images, index = image_cache(ds, feats, n_jobs=trainer.n_jobs, progress=trainer.progress)
    return index, images


def _labelled_table(d: RecordingsConfig, cwd: Path) -> tuple[pd.DataFrame, Path, str, str]:
    """``(manifest, folder its files are relative to, source, name)`` from ``data.layout``
    + ``data.root`` (a public dataset in its published layout, :mod:`gearml.io.public`)
    or ``data.manifest``; ``data.grade_map`` applied."""
    if d.layout:
        if not d.root:
            raise EvaluateConfigError(f"data.layout = {d.layout!r} needs data.root (the dataset's folder)")
        root = Path(d.root)
        root = root if root.is_absolute() else cwd / root
        try:
            m = build_manifest(d.layout, root)
        except PublicLayoutError as exc:
            raise EvaluateConfigError(str(exc)) from None
        if m.skipped:
            print(f"{len(m.skipped)} files under {root} are not {d.layout} recordings and are not "
                  f"evaluated, e.g. {m.skipped[0][0]}: {m.skipped[0][1]}")
        man, base, source, name = m.table, root, str(root), d.layout
    else:
        if not d.manifest:
            raise EvaluateConfigError("data.manifest = None: give the labelled recordings' manifest "
                                      "(data.manifest=PATH) or a published layout (recordings=phm2023 | "
                                      "mcc5_thu | seu_gearset with data.root=FOLDER)")
        mpath = Path(d.manifest)
        mpath = mpath if mpath.is_absolute() else cwd / mpath
        if not mpath.is_file():
            raise EvaluateConfigError(f"data.manifest = {str(mpath)!r}: no such file")
        man = read_table(mpath)
        base, source, name = mpath.parent, str(mpath), "manifest"
    gm = d.grade_map
    if gm and "grade" in man.columns:
        gm = {int(k): int(v) for k, v in dict(gm).items()}
        g = pd.to_numeric(man["grade"], errors="coerce")
        unmapped = sorted({int(v) for v in g.dropna()} - set(gm))
        if unmapped:
            raise EvaluateConfigError(f"data.grade_map = {gm}: no entry for the dataset's grades {unmapped}")
        man = man.assign(dataset_grade=man["grade"], grade=g.map(gm).astype("Int64"))
    return man, base, source, name


def _manifest_rows(model, d: RecordingsConfig, cwd: Path) -> tuple[pd.DataFrame, np.ndarray, str, str]:
    """Labelled real recordings (:func:`_labelled_table`): read each file, build the model's
    inputs exactly as ``gearml.inference.predict`` does, and return one row per recording (labels
    from the manifest) with the model's class probabilities, the source and its name."""
    man, base, source, name = _labelled_table(d, cwd)
    need = {"file", "fault_type"} | ({"grade"} if model.task == "grade" else set())
    if not need <= set(man.columns):
        raise EvaluateConfigError(f"data.manifest = {source!r}: needs columns {sorted(need)}, "
                                  f"has {list(man.columns)}")
    rows, probas = [], []
    for rec_meta in man.to_dict("records"):
        f = Path(str(rec_meta["file"]))
        f = f if f.is_absolute() else base / f
        fs = rec_meta.get("fs_hz")
        fs = d.fs_hz if fs is None or pd.isna(fs) else fs
        try:
            rec = read_recording(f, channels=channel_specs(d.channels), fs_hz=fs)
            row = predict_file(rec, model, None, d, rec_meta)
        except (RecordingReadError, FileError) as exc:
            # predict's messages name its own keys; say which data.* key sets it here
            hint = {"missing_fs": " (set data.fs_hz)", "fs_mismatch": " (set data.resample=true)",
                    "missing_speed": " (set data.speed_rpm or data.channels.tach/speed)"}.get(
                getattr(exc, "reason", ""), "")
            raise EvaluateConfigError(f"{source}: entry {str(f)!r}: {exc}{hint}") from None
        probas.append(row.pop("_proba"))
        rows.append({"recording_id": str(f), **{k: rec_meta[k] for k in man.columns if k != "file"}, **row})
    return pd.DataFrame(rows), np.stack(probas), source, name


def _conformal(model, grade_proba: np.ndarray, grade_true: np.ndarray, rec: pd.DataFrame):
    """The coverage of the grader's conformal sets and intervals on the scored recordings
    (:func:`gearml.models.conformal.evaluate_conformal`), None when it carries none: the
    intervals where the recordings' ``pitted_area_fraction`` is known (a generated dataset;
    a public one labels grades only), per ``snr_db`` where that is a column."""
    cp = model.conformal
    if cp is None:
        return None
    ranges = model.card.grade_area_fraction
    area_hat = grade_area_estimate(grade_proba, ranges) if ranges else None
    spread = grade_area_spread(grade_proba, ranges) if ranges else None
    area = (pd.to_numeric(rec["pitted_area_fraction"], errors="coerce").to_numpy(float)
            if "pitted_area_fraction" in rec else None)
    snr = pd.to_numeric(rec["snr_db"], errors="coerce").to_numpy(float) if "snr_db" in rec else None
    noise = (pd.to_numeric(rec[NOISE_COLUMN], errors="coerce").to_numpy(float)
             if NOISE_COLUMN in rec else None)
    if cp.mondrian and (noise is None or not np.all(np.isfinite(noise))):
        print(f"conformal: no {NOISE_COLUMN} for every recording: coverage of the marginal sets "
              "(all noise bins pooled)")
        cp, noise = cp.without_bins(), None
    return evaluate_conformal(cp, grade_proba, grade_true, area_hat, area, snr, spread, noise)


def evaluate(raw: dict) -> dict:
    """Score ``raw["model_uri"]`` on the configured data and log it as an MLflow run
    (``raw``: the resolved ``evaluate`` config, with ``_cwd``); returns run id, metrics, n."""
    import mlflow

    settings, cwd = split_runtime(raw)
    cfg = EvaluateConfig.from_dict(settings)
    uri = cfg.logger.uri(cfg.data_root, cwd)
    use_tracking_uri(uri)
    try:
        model = load_model(cfg.model_uri)
    except ValueError as exc:
        raise EvaluateConfigError(str(exc) + registry_hint(cfg.model_uri, "model_uri", uri)) from None
    split = cfg.split
    if isinstance(cfg.data, RecordingsConfig):
        rows, proba, source, ds_name = _manifest_rows(model, cfg.data, cwd)
        split, ds_path, ds_hash = "all", Path(source), "n/a"
    else:
        ds_path = cfg.data.path(cwd)
        try:
            ds = open_dataset(ds_path)
        except FileNotFoundError as exc:
            raise EvaluateConfigError(f"data.dataset = {str(ds_path)!r}: {exc}") from None
        ds_name, ds_hash = ds.card.get("name"), ds.card["content_hash"]
        rows, inputs = _rows_and_inputs(model, ds, cfg.trainer)
        keep = np.ones(len(rows), bool)
        if split == "test":
            s = cfg.data.split.assign(ds.manifest)
            test_ids = set(ds.manifest.recording_id[s == "test"])
            keep = rows.recording_id.isin(test_ids).to_numpy()
        rows = rows[keep].reset_index(drop=True)
        inputs = inputs[keep].reset_index(drop=True) if isinstance(inputs, pd.DataFrame) else inputs[np.flatnonzero(keep)]
        proba = model.predict_proba(inputs)
    ids, agg = M.aggregate_by_recording(rows.recording_id.to_numpy(), proba)
    rec = rows.drop_duplicates("recording_id").set_index("recording_id").loc[ids].reset_index()
    grades = model.card.grades
    n_unscored = 0
    if model.task == "detect":
        y = (rec.fault_type != "healthy").to_numpy().astype(int)
        thr = float(model.card.detect_threshold)
        metrics = M.detection_metrics(y, agg[:, 1], thr)
        pred = (agg[:, 1] >= thr).astype(int)
        labels = ["healthy", "faulty"]
        conformal = None      # the grader carries the conformal sets and intervals
    else:
        gi = {g: i for i, g in enumerate(grades)}
        y = pd.to_numeric(rec.grade, errors="coerce").map(gi)
        ok = y.notna().to_numpy()
        if not ok.any():
            raise EvaluateConfigError("the dataset has none of the model's grades "
                                      f"{list(model.card.grade_names)}")
        n_unscored = int((~ok).sum())
        if n_unscored:
            # ungraded recordings (no severity, or a level the model lacks): reported, not scored
            print(f"grading: {n_unscored} of {len(ok)} recordings have no grade among the "
                  f"model's {list(grades)} (data.grade_map maps a dataset's levels) and are not scored")
        y = y[ok].to_numpy().astype(int)
        agg, rec = agg[ok], rec[ok]
        pred = agg.argmax(1)
        metrics = M.grading_metrics(y, pred)
        labels = list(model.card.grade_names)
        conformal = _conformal(model, agg, y, rec)
        if conformal is not None:
            metrics.update({f"conformal_{k}": v for k, v in conformal.metrics.items()})
    from sklearn.metrics import confusion_matrix
    cm = confusion_matrix(y, pred, labels=list(range(len(labels))))
    setup_mlflow(uri, cfg.logger.eval_experiment, cfg.data_root, cwd)
    tags = {"model.uri": cfg.model_uri, "model.version": str(model.version),
            "model.run_id": str(model.run_id), "model.task": model.task,
            "dataset.hash": ds_hash, "dataset.path": str(ds_path),
            "git.commit": git_commit(), "split": split}
    name = f"eval|{cfg.model_uri}|{ds_name}|{split}"
    with mlflow.start_run(run_name=name, tags=tags) as run:
        mlflow.log_params({"model_uri": cfg.model_uri, "dataset": str(ds_path), "split": split,
                           "n_recordings": len(rec), "n_recordings_not_scored": n_unscored})
        mlflow.log_metrics({f"{model.task}_{k}": float(v) for k, v in metrics.items()})
        mlflow.log_figure(confusion_figure(cm, labels, f"{model.task}, {split} recordings"),
                          f"plots/confusion_{model.task}.png")
        if model.task == "detect" and len(np.unique(y)) == 2:
            from sklearn.metrics import roc_curve
            fpr, tpr, _ = roc_curve(y, agg[:, 1])
            mlflow.log_figure(roc_figure({"model": (fpr, tpr, metrics["auroc"])}), "plots/roc_detect.png")
        if conformal is not None:
            mlflow.log_figure(coverage_figure(conformal.table, model.conformal.coverage,
                                              f"{split} recordings of {ds_name}"),
                              "plots/conformal_coverage_by_snr.png")
        with tempfile.TemporaryDirectory() as tmp:
            p = Path(tmp) / "predictions.parquet"
            out = rec.assign(pred=[labels[i] for i in pred])
            for j in range(agg.shape[1]):
                out[f"p_{labels[j]}"] = agg[:, j]
            if conformal is not None:
                out["grade_set"] = set_labels(conformal.in_set, labels)
                out["pitted_area_low"], out["pitted_area_high"] = conformal.intervals[:, 0], conformal.intervals[:, 1]
            out.to_parquet(p, index=False)
            mlflow.log_artifact(str(p), "tables")
        run_id = run.info.run_id
    print(f"evaluated {cfg.model_uri} (v{model.version}, task {model.task}) on {ds_path} "
          f"[{split}, {len(rec)} recordings]: " + ", ".join(f"{k} {v:.3f}" for k, v in metrics.items()))
    print(f"MLflow run {run_id} in {cfg.logger.eval_experiment!r}: {ui_command(uri)}")
    return {"run_id": run_id, "metrics": metrics, "n": len(rec)}
