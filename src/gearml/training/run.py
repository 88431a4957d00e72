"""Train detectors and graders of pitting, tracked in MLflow (the job of ``python -m gearml.train``).

Configured by ``conf/train/``. Tasks: detection (healthy vs faulty), severity
grading (ordinal grades) and pitted-area regression. Model families
(:data:`gearml.models.families.FAMILIES`, chosen by ``model.family``): gradient boosting
on the scalar feature table (one estimator per task) and a multi-task CNN on
spectrogram images. Splits are by recording and operating condition (see
:mod:`gearml.datasets.splits`); metrics are computed on the test split only, per recording
(window probabilities averaged) and per window, always beside two trivial baselines.

:func:`train` orchestrates: config resolved to typed objects -> dataset -> splits ->
features -> ``family.fit`` -> calibration of P(faulty) on the validation split
(``model.calibration``, :mod:`gearml.models.calibration`) -> detection threshold on the
calibrated validation probabilities -> test metrics (calibration error before and after)
beside the baselines -> MLflow (params, metrics, plots, the models with their
:class:`~gearml.models.card.ModelCard`) -> registry.
"""

from __future__ import annotations

import json
import logging
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from gearml.common.config import from_dict
from gearml.datasets.config import DataConfig
from gearml.datasets.executors import ExecutorConfig
from gearml.datasets.store import open_dataset
from gearml.datasets.splits import CALIBRATION, check_no_leak
from gearml.datasets.feature_cache import (baseline_table, feature_table, image_cache, modulation_coefficient_table,
                                           modulation_table)
from gearml.features.config import FeatureConfig
from gearml.physics.geometry import gear_pair_preset
from gearml.features.modulation import ModulationSubspace
from gearml.training.modulation import fit_recordings, fit_subspace
from gearml.models.calibration import CALIBRATION_SETTINGS
from gearml.models.card import CARD_FILE, TASKS, ConformalSummary, ModelCard, operating_ranges
from gearml.models.conformal import (CONFORMAL_FILE, NOISE_COLUMN, ConformalConfig, ConformalEvaluation,
                                     ConformalPredictor, evaluate_conformal, grade_area_estimate, grade_area_spread)
from gearml.models import metrics as M
from gearml.models.evaluation import (baseline_metrics, choose_threshold, evaluate_predictions, flat_metrics,
                                      task_labels)
from gearml.models.families import FAMILIES
from gearml.models.family import ModelFamily, Split
from gearml.tracking.artifacts import log_evaluation_artifacts
from gearml.tracking.conventions import (LoggerConfig, describe_run, flatten, git_commit, headline_metrics,
                                        log_dataset_input, register_model, setup_mlflow, ui_command)

log = logging.getLogger("gearml.training.run")

SPLITS = ("train", "val", "test")
#: The registered model name of each task model.
REGISTERED_NAMES = {"detect": "gearml-detector", "grade": "gearml-grader"}


class TrainConfigError(ValueError):
    """A ``train`` config that cannot run; the message names the setting and its value."""


@dataclass(frozen=True)
class TrainerConfig:
    """The ``trainer`` config group (``conf/train/trainer/default.yaml``)."""

    n_jobs: int | None = -1      # feature extraction processes (-1: all cores)
    num_threads: int = 2         # torch / boosting threads
    progress: bool = True        # progress bars for feature extraction and CNN epochs
    # where the CNN trains: auto = cuda when torch sees a GPU, else cpu; cuda without one is
    # a config error; boosting trains on the CPU whatever the setting (cuda: an error)
    device: Literal["auto", "cpu", "cuda"] = "cpu"

    @classmethod
    def from_dict(cls, d: dict) -> TrainerConfig:
        return from_dict(cls, d, owner="trainer", error_cls=TrainConfigError)


@dataclass(frozen=True)
class TrainConfig:
    """The resolved config of ``python -m gearml.train`` (``conf/train/config.yaml``)."""

    # the model group: ``name``, ``family`` (a key of models.families.FAMILIES) and the
    # family's own settings, which its ``from_config`` types (CNNConfig, BoostingConfig)
    model: dict[str, Any]
    # the features group, as feature_table / image_cache read it and the model card keeps it
    features: dict[str, Any]
    data: DataConfig = field(default_factory=DataConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    # where features are computed: the executor generate uses (None: local, trainer.n_jobs)
    executor: ExecutorConfig | None = None
    # conformal grade sets and area intervals, fitted after the model on calibration units
    conformal: ConformalConfig = field(default_factory=ConformalConfig)
    seed: int = 0                # seeds the model family
    data_root: str = "data"      # where the default MLflow store and its artifacts go

    def __post_init__(self):
        family = self.model.get("family")
        if family not in FAMILIES:
            raise TrainConfigError(f"model.family = {family!r}: must be {' or '.join(sorted(FAMILIES))}")
        if not isinstance(self.model.get("name"), str):
            raise TrainConfigError(f"model.name = {self.model.get('name')!r}: must be a string")
        if self.model.get("calibration") not in CALIBRATION_SETTINGS:
            raise TrainConfigError(f"model.calibration = {self.model.get('calibration')!r}: must be "
                                   f"{', '.join(CALIBRATION_SETTINGS[:-1])} or {CALIBRATION_SETTINGS[-1]}")

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        """Typed from the resolved config (runtime ``_`` keys stripped, see :class:`RunContext`)."""
        return from_dict(cls, d, error_cls=TrainConfigError)

    @property
    def model_family(self) -> str:
        """``model.family``: which model family trains."""
        return self.model["family"]

    @property
    def model_name(self) -> str:
        """``model.name``: the configured model, e.g. ``hgb``."""
        return self.model["name"]

    @property
    def calibration(self) -> str:
        """``model.calibration``: the post-hoc calibration of P(faulty) fitted on the
        validation split (:data:`gearml.models.calibration.CALIBRATION_SETTINGS`: a map, or
        ``auto``, chosen on the validation units; every family has it)."""
        return self.model["calibration"]


@dataclass(frozen=True)
class RunContext:
    """Where and how the command ran: the runtime keys ``gearml._app`` adds to the config."""

    cwd: str | None = None                  # the directory the command was started in
    overrides: tuple[str, ...] = ()         # the command-line overrides
    hydra_dir: str | None = None            # this run's ``.hydra`` folder, logged with the run

    @classmethod
    def split(cls, raw: dict) -> tuple[dict, RunContext]:
        """``raw`` without its runtime ``_`` keys, and those keys as a context."""
        public = {k: v for k, v in raw.items() if not k.startswith("_")}
        return public, cls(cwd=raw.get("_cwd"), overrides=tuple(raw.get("_overrides", ())),
                           hydra_dir=raw.get("_hydra_dir"))


def _family(cfg: TrainConfig) -> ModelFamily:
    """The configured, unfitted model family of ``cfg.model``."""
    try:
        return FAMILIES[cfg.model_family].from_config(cfg.model, cfg.seed, cfg.trainer.num_threads,
                                                      cfg.trainer.device)
    except ValueError as exc:
        raise TrainConfigError(str(exc)) from None


def _split(rows: pd.DataFrame, inputs, name: str, grades) -> Split:
    """The ``name`` split of a family's ``rows`` and ``inputs`` (aligned row by row)."""
    idx = np.flatnonzero(rows.split.to_numpy() == name)
    part = rows.iloc[idx].reset_index(drop=True)
    # a feature table is its own inputs; images are read lazily, only the rows asked for
    x = part if inputs is rows else _Rows(inputs, idx)
    return Split(part, x, task_labels(part, grades))


def _card(cfg: TrainConfig, ds, grades: list[int], grade_names: list[str], threshold: float,
          monitoring: str, train_manifest, calibration: str, conformal: ConformalSummary | None = None,
          modulation: ModulationSubspace | None = None) -> ModelCard:
    """What a user of the logged models needs to rebuild their inputs from recordings;
    ``calibration`` is the map the detector carries (``auto`` resolved)."""
    return ModelCard(
        family=cfg.model_family, model=cfg.model_name, features=cfg.features,
        grades=tuple(grades), grade_names=tuple(grade_names),
        # pitted-area range of each grade, for an area estimate from the grade
        # probabilities (its spread is the model's uncertainty)
        grade_area_fraction=_grade_area_fraction(ds, grades),
        gear_pair=ds.card["gear_pair"]["preset"], fs_hz=ds.fs_hz,
        # predict windows longer files by this when features.window_s is null
        recording_duration_s=float(ds.manifest["duration_s"].iloc[0]),
        dataset_hash=ds.card["content_hash"], task="detect", detect_threshold=threshold,
        monitoring=monitoring, calibration=calibration,
        # the training split's operating range: predict warns on recordings outside it
        training_ranges=operating_ranges(train_manifest), conformal=conformal,
        modulation=modulation.to_dict() if modulation is not None else None)


def _grade_area_fraction(ds, grades: list[int]) -> tuple[tuple[float, float], ...]:
    """The dataset's pitted-area fraction range [low, high] of each of ``grades`` (NaN for a
    grade its card does not list)."""
    ranges = {int(g["grade"]): [float(v) for v in g["area_fraction"]]
              for g in ds.card["config"]["faults"]["grades"]}
    return tuple(tuple(ranges.get(g, [float("nan")] * 2)) for g in grades)


def _card_files(card: ModelCard, folder: Path, conformal: ConformalPredictor | None = None) -> dict[str, list[str]]:
    """One card per task model, written under ``folder``: the ``extra_files`` of each; the
    grader's also holds the conformal calibration scores (``conformal.json``)."""
    out = {}
    for task in TASKS:
        (folder / task).mkdir(exist_ok=True)
        out[task] = [str(card.for_task(task).write(folder / task / CARD_FILE))]
    if conformal is not None:
        out["grade"].append(str(conformal.write(folder / "grade" / CONFORMAL_FILE)))
    return out


# --- the app ----------------------------------------------------------------------------

def train(raw: dict) -> dict:
    """Run one training job from a resolved config (Hydra's plain dict, runtime ``_`` keys
    included); returns metrics and run ids."""
    t0 = time.perf_counter()
    public, ctx = RunContext.split(raw)
    cfg = TrainConfig.from_dict(public)
    import mlflow   # lazy: about 2 s to import, and `--help` or a config error need none of it

    trainer = cfg.trainer
    family = _family(cfg)
    ds_path = cfg.data.path(ctx.cwd or ".")
    try:
        ds = open_dataset(ds_path)
    except FileNotFoundError as exc:
        raise TrainConfigError(f"data.dataset = {str(ds_path)!r}: {exc}") from None
    manifest = ds.manifest
    try:
        split = cfg.data.split.assign(manifest)
    except ValueError as exc:
        raise TrainConfigError(str(exc)) from None
    split_of = dict(zip(manifest.recording_id, split))
    grades = sorted(int(g) for g in manifest.grade.unique() if g >= 0)
    grade_names = [manifest.loc[manifest.grade == g, "grade_name"].iloc[0] for g in grades]
    feats = FeatureConfig.from_dict(cfg.features)
    table, subspace = _model_table(ds, feats, trainer, cfg.executor, split_of, cfg.seed)
    if family.input_kind == "images" and feats.baseline:
        raise TrainConfigError("features.baseline = true: baseline-relative inputs are scalar "
                               f"features, for the boosting family (model.family = {family.name!r})")
    table["split"] = table.recording_id.map(split_of)
    check_no_leak(table.recording_id, table.split)
    test_rows = table[table.split == "test"].reset_index(drop=True)

    uri = cfg.logger.uri(cfg.data_root, ctx.cwd)
    setup_mlflow(uri, cfg.logger.experiment, cfg.data_root, ctx.cwd)
    run_name = (f"{cfg.model_name}|{ds.card.get('name')}|{cfg.data.split.by}-split"
                + ("|baseline" if feats.baseline else ""))
    tags = {"model.family": family.name, "model.name": cfg.model_name,
            "dataset.name": str(ds.card.get("name")), "dataset.hash": ds.card["content_hash"],
            "dataset.path": str(ds_path.resolve()), "git.commit": git_commit(),
            "hydra.overrides": " ".join(ctx.overrides), "task": "detect+grade+area",
            "monitoring": "baseline" if feats.baseline else "cold", "split.by": cfg.data.split.by,
            "device": family.device, "calibration": cfg.calibration}
    results: dict = {}
    with mlflow.start_run(run_name=run_name, tags=tags) as run:
        log_dataset_input(manifest, name=str(ds.card.get("name")), content_hash=ds.card["content_hash"],
                          path=ds_path)
        # params and config/resolved_config.yaml: the config as Hydra resolved it
        mlflow.log_params(flatten(public))
        mlflow.log_params({"n_train_recordings": int((split == "train").sum()),
                           "n_val_recordings": int((split == "val").sum()),
                           "n_test_recordings": int((split == "test").sum()),
                           "n_calibration_recordings": int((split == CALIBRATION).sum()),
                           "grades": json.dumps(dict(zip(grades, grade_names)))})
        if subspace is not None:      # the learned modulation subspace: fitted on training units only
            mlflow.log_params({"modulation.n_fitted": subspace.n_fitted, "modulation.dims": subspace.dims,
                               "modulation.fitted_on": "baseline difference" if feats.baseline else "own residual"})
            mlflow.log_metrics({f"modulation_variance_fraction_{i}": v
                                for i, v in enumerate(subspace.variance_fraction)})
            if subspace.mean_resultant_length is not None:
                mlflow.log_metric("modulation_mean_resultant_length", subspace.mean_resultant_length)
            mlflow.log_dict(subspace.to_dict(), "modulation_subspace.json")
            from gearml.plots.ml import modulation_subspace_figure
            mlflow.log_figure(modulation_subspace_figure(subspace, _contact_ratio(ds)), "plots/modulation_subspace.png")
        base = baseline_metrics(table[table.split == "train"], test_rows, grades, grade_names)
        thr_feature = base.pop("baseline_threshold_feature")
        baseline_roc = base.pop("baseline_threshold_roc")
        mlflow.set_tag("baseline.threshold_feature", thr_feature)

        if family.input_kind == "images":
            images, rows = image_cache(ds, cfg.features, n_jobs=trainer.n_jobs, progress=trainer.progress,
                                         executor=cfg.executor)
            keep = ~rows.recording_id.isin(_baseline_ids(ds)).to_numpy()
            if not keep.all():
                images, rows = _Rows(images, np.flatnonzero(keep)), rows[keep].reset_index(drop=True)
            rows["split"] = rows.recording_id.map(split_of)
            check_no_leak(rows.recording_id, rows.split)
            inputs = images
        else:
            rows = inputs = table
        parts = {s: _split(rows, inputs, s, grades) for s in SPLITS}
        if (rows.split == CALIBRATION).any():
            parts[CALIBRATION] = _split(rows, inputs, CALIBRATION, grades)
        family.fit(parts["train"], parts["val"], len(grades),
                   on_epoch=lambda e, r: mlflow.log_metrics(r, step=e), progress=trainer.progress)
        # the raw test probabilities, for the calibration error before calibration
        pred_raw = family.predict(parts["test"].inputs) if cfg.calibration != "none" else None
        try:
            family.calibrate(parts["val"], cfg.calibration)      # validation rows only
        except ValueError as exc:
            raise TrainConfigError(str(exc)) from None
        choice = family.calibration_choice_               # auto resolved to a map
        mlflow.set_tag("calibration.method", choice.method)
        for score, values in (("brier", choice.cv_brier), ("ece", choice.cv_ece)):
            mlflow.log_metrics({f"val_cv_{score}_{m}": v for m, v in values.items() if np.isfinite(v)})
        pred_val = family.predict(parts["val"].inputs)
        # on the calibrated probabilities: the threshold the card and the logged model share
        threshold = choose_threshold(parts["val"].rows, pred_val.p_faulty)
        pred = family.predict(parts["test"].inputs)
        pred_raw = pred if pred_raw is None else pred_raw
        val_rows = table[table.split == "val"].reset_index(drop=True)
        if rows is not table:
            # the family's rows (the image index) in their own order: the table's rows
            # (every label and condition column) in that order, for the evaluation
            test_rows = _in_order(test_rows, parts["test"].rows)
            val_rows = _in_order(val_rows, parts["val"].rows)
        # validation scores: what the registry's alias choice compares (never the test's)
        val_metrics = flat_metrics(evaluate_predictions(val_rows, pred_val, grades, grade_names, threshold), "val_")
        family.log_diagnostics(parts["val"], parts["test"], pred, grade_names)
        conformal = _fit_conformal(cfg.conformal, family, parts, pred, _grade_area_fraction(ds, grades))
        with tempfile.TemporaryDirectory() as tmp:
            card = _card(cfg, ds, grades, grade_names, threshold, "baseline" if feats.baseline else "cold",
                         manifest[split == "train"], choice.method, conformal.summary if conformal else None,
                         subspace)
            infos = family.log_models(parts["test"].inputs,
                                      _card_files(card, Path(tmp), conformal.predictor if conformal else None))

        ev = evaluate_predictions(test_rows, pred, grades, grade_names, threshold)
        metrics = flat_metrics(ev, "test_")
        raw_metrics, raw_reliability = _raw_calibration(test_rows, pred_raw, grades, grade_names)
        metrics.update(raw_metrics)
        if cfg.calibration != "none":    # the reliability diagram shows both
            ev["reliability_raw"] = raw_reliability
        mlflow.log_param("detect_threshold", round(threshold, 6))
        metrics.update(base)
        if conformal is not None:
            metrics.update({f"test_conformal_{k}": v for k, v in conformal.test.metrics.items()})
            metrics.update({f"cal_conformal_{k}": v for k, v in conformal.calibration.metrics.items()})
        mlflow.log_metrics(metrics)
        mlflow.log_metrics({k: v for k, v in val_metrics.items() if k in _VAL_SCORES.values()})
        log_evaluation_artifacts(ev, grade_names, baseline_roc)
        if conformal is not None:
            _log_conformal(conformal)
        mlflow.log_dict(public, "config/resolved_config.yaml")
        if ctx.hydra_dir and Path(ctx.hydra_dir).is_dir():
            mlflow.log_artifacts(ctx.hydra_dir, ".hydra")
        describe_run(tags["task"], f"{family.name} ({cfg.model_name})",
                     f"{ds.card.get('name')} ({ds.card['content_hash'][:16]})", metrics)
        registered, aliases = {}, {}
        if cfg.logger.register:
            for task in TASKS:
                key = _VAL_SCORES[task]
                mv, moved = register_model(
                    infos[task].model_uri, REGISTERED_NAMES[task], cfg.logger.alias,
                    score=val_metrics.get(key), score_name=key, dataset_hash=ds.card["content_hash"],
                    tags={"family": family.name, "model": cfg.model_name, "task": task},
                    metrics=headline_metrics(metrics, task))
                registered[REGISTERED_NAMES[task]] = int(mv.version)
                aliases[REGISTERED_NAMES[task]] = moved
            mlflow.set_tag("registered", json.dumps(registered))
        results = {"run_id": run.info.run_id, "experiment": cfg.logger.experiment,
                   "metrics": metrics, "val_metrics": val_metrics, "registered": registered,
                   "alias": cfg.logger.alias, "alias_moved": aliases, "tracking_uri": uri,
                   "calibration": choice.method, "calibration_setting": cfg.calibration,
                   "calibration_cv_brier": choice.cv_brier, "calibration_cv_ece": choice.cv_ece,
                   "device": family.device,
                   "conformal": conformal.summary if conformal else None,
                   "wall_s": time.perf_counter() - t0}
    _print_summary(results, run_name)
    return results


@dataclass(frozen=True)
class _Conformal:
    """A run's fitted conformal predictor, its card summary and its coverage on the
    calibration and test recordings."""

    predictor: ConformalPredictor
    summary: ConformalSummary
    calibration: ConformalEvaluation     # on the calibration (or validation) recordings
    test: ConformalEvaluation            # on the test recordings


def _per_recording(part: Split, pred, area_ranges):
    """A split's recordings: their label rows and, from ``pred`` (its windows'
    Predictions), the mean grade probabilities and the grade-mixture area estimate and spread."""
    ids, agg = M.aggregate_by_recording(part.rows.recording_id.to_numpy(), pred.grade_proba)
    rec = part.rows.drop_duplicates("recording_id").set_index("recording_id").loc[ids].reset_index()
    return rec, agg, grade_area_estimate(agg, area_ranges), grade_area_spread(agg, area_ranges)


def _fit_conformal(conf: ConformalConfig, family: ModelFamily, parts: dict, test_pred,
                   area_ranges) -> _Conformal | None:
    """Fit the conformal grade sets and area intervals (``conf``) on the calibration units
    -- or the validation units (``conformal.split``) -- after the model and its detector
    calibration, and measure their coverage there and on the test recordings; None with
    ``conformal.coverage`` null."""
    if conf.coverage is None:
        return None
    which = conf.split if conf.split != "auto" else (CALIBRATION if CALIBRATION in parts else "val")
    if which == CALIBRATION and CALIBRATION not in parts:
        raise TrainConfigError("conformal.split = 'calibration': the data split has no calibration units "
                               "(set data.split.calibration_fraction, e.g. 0.2, with data.split.by=unit; "
                               "or conformal.split=val)")
    if which == "val":
        log.warning("conformal: calibrated on the validation units (no data.split.calibration_fraction): they "
                    "also chose the early stopping, the detector calibration and the threshold, so coverage "
                    "on new units is approximate")
    part = parts[which]
    rec, proba, area_hat, spread = _per_recording(part, family.predict(part.inputs), area_ranges)
    y = _grade_index(rec, part)
    area = rec.pitted_area_fraction.to_numpy(float)
    noise = _noise_db(part, rec)
    cp = ConformalPredictor.fit(proba, y, area_hat, area, spread if conf.area_normalized else None,
                                coverage=conf.coverage, split=which,
                                n_units=int(rec.unit_id.nunique()) if "unit_id" in rec else None,
                                noise_db=noise, noise_bins=conf.noise_bins)
    snr = lambda r: r.snr_db.to_numpy(float) if "snr_db" in r else None  # noqa: E731
    cal = evaluate_conformal(cp, proba, y, area_hat, area, snr(rec), spread, noise)
    trec, tproba, tarea_hat, tspread = _per_recording(parts["test"], test_pred, area_ranges)
    test = evaluate_conformal(cp, tproba, _grade_index(trec, parts["test"]), tarea_hat,
                              trec.pitted_area_fraction.to_numpy(float), snr(trec), tspread,
                              _noise_db(parts["test"], trec))
    summary = ConformalSummary(
        coverage=float(conf.coverage), split=which, n_units=cp.n_units, n_recordings=cp.n_recordings,
        calibration_set_coverage=cal.metrics["set_coverage"],
        calibration_area_coverage=cal.metrics.get("area_coverage"),
        test_set_coverage=test.metrics.get("set_coverage"), test_area_coverage=test.metrics.get("area_coverage"),
        date=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        method="crepes split conformal: grade sets (hinge score), area intervals ("
               + (f"residual / (grade spread + {cp.area_sigma_floor:g})" if cp.area_normalized
                  else "absolute residual") + ")"
               + (f"; Mondrian over {len(cp.noise_edges_db) + 1} bins of {NOISE_COLUMN} (edges "
                  + ", ".join(f"{e:.1f}" for e in cp.noise_edges_db) + " dB)" if cp.mondrian else ""))
    return _Conformal(cp, summary, cal, test)


def _noise_db(part: Split, rec: pd.DataFrame) -> np.ndarray | None:
    """Each recording's (of ``rec``) noise estimate, the mean of its windows' ``tsa_noise_db``
    feature; None when the family's inputs have no such column (images)."""
    inputs = part.inputs
    if not isinstance(inputs, pd.DataFrame) or NOISE_COLUMN not in inputs:
        return None
    per = pd.Series(inputs[NOISE_COLUMN].to_numpy(float), index=part.rows.recording_id.to_numpy())
    values = per.groupby(level=0).mean().loc[rec.recording_id].to_numpy()
    return values if np.all(np.isfinite(values)) else None


def _grade_index(rec: pd.DataFrame, part: Split) -> np.ndarray:
    """The grade index (into the run's grades, -1: none) of each recording of ``rec``."""
    first = pd.Series(part.labels.grade, index=part.rows.recording_id.to_numpy())
    return first.groupby(level=0).first().loc[rec.recording_id].to_numpy().astype(int)


def _log_conformal(conformal: _Conformal) -> None:
    """The coverage-by-SNR table and figure of the test recordings into the active run."""
    import mlflow
    from gearml.plots.ml import coverage_figure
    s = conformal.summary
    mlflow.log_params({"conformal_coverage": s.coverage, "conformal_split": s.split,
                       "n_conformal_units": s.n_units if s.n_units is not None else "n/a",
                       "n_conformal_recordings": s.n_recordings})
    mlflow.log_figure(coverage_figure(conformal.test.table, s.coverage,
                                      f"test recordings, calibrated on the {s.split} split "
                                      f"({s.n_recordings} recordings)"),
                      "plots/conformal_coverage_by_snr.png")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "conformal_coverage.csv"
        pd.concat([conformal.test.table.assign(split="test"),
                   conformal.calibration.table.assign(split=s.split)]).to_csv(path, index=False)
        mlflow.log_artifact(str(path), "tables")


def _contact_ratio(ds) -> float | None:
    """The dataset's gear pair's transverse contact ratio (for the subspace figure), if known."""
    try:
        return float(gear_pair_preset(ds.card["gear_pair"]["preset"]).contact_ratio)
    except (KeyError, AttributeError, ValueError):
        return None


def _baseline_ids(ds) -> set[str]:
    """The recordings of a units design's baselines: each unit's reference, never a model's
    training or test row (none for other designs)."""
    man = ds.manifest
    return set(man.recording_id[man.baseline.astype(bool)]) if "baseline" in man else set()


def _learned_statistics(ds, feats: FeatureConfig, trainer: TrainerConfig, executor, split_of, seed: int,
                        cold: bool) -> tuple[ModulationSubspace, pd.DataFrame]:
    """The modulation subspace fitted on the training units' pitted recordings
    (:func:`~gearml.training.modulation.fit_recordings`) and its statistics table: against each
    unit's baseline, or (``cold``) on each recording's own TSA residual. ValueError as the
    feature cache raises it."""
    kw = dict(n_jobs=trainer.n_jobs, progress=trainer.progress, executor=executor, cold=cold)
    ids = fit_recordings(ds.manifest, split_of, seed)
    subspace = fit_subspace(modulation_coefficient_table(ds, ids, feats, **kw))
    return subspace, modulation_table(ds, subspace, feats, **kw)


def _model_table(ds, feats: FeatureConfig, trainer: TrainerConfig, executor=None, split_of=None,
                 seed: int = 0) -> tuple[pd.DataFrame, ModulationSubspace | None]:
    """The scalar feature table the models see: one row per window, a units design's
    baseline recordings left out (they are each unit's reference, never scored), and with
    ``features.baseline`` the recording's baseline-relative statistics as more columns; with
    ``features.modulation`` also the learned matched-subspace statistics, their subspace
    fitted on the training units of ``split_of`` (returned, for the card; None without) --
    without ``features.baseline`` (a cold model) on each recording's own TSA residual, so
    neither the fit nor the scoring reads a baseline."""
    if feats.modulation and "unit_id" not in ds.manifest:     # before any feature is computed
        raise TrainConfigError(f"features.modulation = true: dataset {ds.root} is not a units design (the "
                               "subspace is fitted on the training units' pitted recordings; generate design=units)")
    table = feature_table(ds, feats, n_jobs=trainer.n_jobs, progress=trainer.progress, executor=executor)
    base_ids = _baseline_ids(ds)
    if base_ids:
        table = table[~table.recording_id.isin(base_ids)].reset_index(drop=True)
    subspace = None
    if feats.modulation and not feats.baseline:
        try:
            subspace, mod = _learned_statistics(ds, feats, trainer, executor, split_of, seed, cold=True)
        except ValueError as exc:
            raise TrainConfigError(f"features.modulation = true: {exc}") from None
        table = table.merge(mod, on="recording_id", how="left")
    if feats.baseline:
        try:
            rel = baseline_table(ds, feats, n_jobs=trainer.n_jobs, progress=trainer.progress,
                                 executor=executor)
            if feats.modulation:
                subspace, mod = _learned_statistics(ds, feats, trainer, executor, split_of, seed, cold=False)
                rel = rel.merge(mod, on="recording_id", how="left")
        except ValueError as exc:
            raise TrainConfigError(f"features.baseline = true: {exc}") from None
        table = table.merge(rel.drop(columns=["n_baseline"]), on="recording_id", how="left")
    return table, subspace


def _raw_calibration(test_rows: pd.DataFrame, pred_raw, grades, grade_names) -> tuple[dict, tuple]:
    """The test detection before calibration: its metrics ``test_detect_ece_raw``,
    ``test_window_detect_ece_raw`` and ``test_detect_auroc_raw`` (equal to the calibrated
    ones with ``model.calibration=none``), and its per-recording reliability table with
    its ECE (for the reliability diagram)."""
    raw = evaluate_predictions(test_rows, pred_raw, grades, grade_names)
    rec, win = raw["recording"]["detect"], raw["window"]["detect"]
    return ({"test_detect_ece_raw": rec["ece"], "test_window_detect_ece_raw": win["ece"],
             "test_detect_auroc_raw": rec["auroc"]}, (raw["reliability"], rec["ece"]))


#: the validation score each task model's registry alias is chosen by (larger is better)
_VAL_SCORES = {"detect": "val_detect_auroc", "grade": "val_grade_macro_f1"}


def _in_order(table_rows: pd.DataFrame, family_rows: pd.DataFrame) -> pd.DataFrame:
    """``table_rows`` (one per recording window) in the order of ``family_rows``."""
    return table_rows.set_index(["recording_id", "window"]).loc[
        list(zip(family_rows.recording_id, family_rows.window))].reset_index()


class _Rows:
    """Lazy row subset of a (memory-mapped) array: ``rows[idx]`` reads only those rows."""

    def __init__(self, array, rows):
        self.array, self.rows = array, np.asarray(rows)

    def __len__(self):
        return len(self.rows)

    def __getitem__(self, idx):
        return self.array[self.rows[idx]]


def _print_summary(res: dict, run_name: str) -> None:
    m = res["metrics"]
    line = lambda p: (f"balanced acc {m.get(p + 'detect_balanced_accuracy', float('nan')):.3f}, "
                      f"AUROC {m.get(p + 'detect_auroc', float('nan')):.3f} | grading macro-F1 "
                      f"{m.get(p + 'grade_macro_f1', float('nan')):.3f}, MAE "
                      f"{m.get(p + 'grade_grade_mae', float('nan')):.2f}")
    print(f"\n{run_name}  (test split, per recording)")
    print(f"  model                 detection {line('test_')} | area MAE {m['test_area_area_mae']:.3f}")
    print(f"                        detection ECE {m['test_detect_ece_raw']:.3f} raw -> "
          f"{m['test_detect_ece']:.3f} calibrated ({res['calibration']}"
          + (", chosen on the validation units by out-of-fold Brier score / ECE: "
             + ", ".join(f"{k} {v:.4f} / {res['calibration_cv_ece'][k]:.3f}"
                         for k, v in res["calibration_cv_brier"].items())
             if res.get("calibration_cv_brier") else "") + ")")
    c = res.get("conformal")
    if c is not None:
        print(f"  conformal {c.coverage:.0%} ({c.split}: {c.n_recordings} recordings"
              + (f", {c.n_units} units" if c.n_units else "") + ") test coverage: grade sets "
              f"{m.get('test_conformal_set_coverage', float('nan')):.3f} (mean size "
              f"{m.get('test_conformal_mean_set_size', float('nan')):.2f}), area intervals "
              f"{m.get('test_conformal_area_coverage', float('nan')):.3f} (mean width "
              f"{m.get('test_conformal_mean_area_width', float('nan')):.3f})")
    print(f"  majority baseline     detection {line('baseline_majority_')}")
    print(f"  RMS/kurtosis baseline detection balanced acc "
          f"{m['baseline_threshold_detect_balanced_accuracy']:.3f}, AUROC "
          f"{m['baseline_threshold_detect_auroc']:.3f}")
    if res["registered"]:
        print("  registered: " + ", ".join(
            f"{k} v{v}" + (f" @{res['alias']}" if res["alias_moved"].get(k) else
                           f" (@{res['alias']} stays on a version with a better validation score)")
            for k, v in res["registered"].items()))
    print(f"  MLflow run {res['run_id']} in experiment {res['experiment']!r}; review with:\n"
          f"    {_ui(res['tracking_uri'], res['experiment'])}")


def _ui(uri: str, experiment: str | None = None) -> str:
    return ui_command(uri, experiment)
