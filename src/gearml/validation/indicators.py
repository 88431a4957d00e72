"""The ``indicators`` experiment of ``python -m gearml.rig``: do the real broken-tooth files
carry the signature a broken tooth produces?

A sim -> real model can only transfer a fault cue that both domains share. The cue the
physics gives a broken tooth is localised: energy outside the mesh harmonics in the
time-synchronous average (TSA) of the shaft whose gear carries it, concentrated in that
tooth's sectors, and a once-per-revolution modulation of the mesh
(:mod:`gearml.features.shaft_indicators`). This experiment measures, per recording, the
standard indicators of that signature on both shafts of the rig's 32/80 stage (input:
32-tooth pinion; intermediate, 0.4 orders: 80-tooth wheel):

- on the simulated recordings (``data.sim_dataset``), where the fault is known to be in
  the signal: the AUROC of each indicator for a broken pinion tooth and for a broken wheel
  tooth against the healthy recordings;
- on the 14 real recordings, for each accelerometer (``indicators.channels``): the AUROC of
  each indicator read in the direction the physics gives (a fault raises every one of
  them), and the balanced accuracy of that indicator at the threshold fitted on the
  simulated recordings (the simplest possible sim -> real detector);
- models on the indicator rows only, per recording: trained on simulation and tested on
  the real files of ``data.channel``; and real -> real leave-one-load-out on the same rows,
  beside the majority and the one-indicator threshold baselines.

The AUROC table looks at the test files, so it is a diagnosis, not a model: its maximum
over indicators and channels is an optimistic figure for what any single physical
indicator could reach, and nothing is selected with it.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.features.order_domain import estimate_samples_per_rev
from gearml.features.shaft_indicators import FAULT_RAISES, Shaft, indicator_names, shaft_indicators
from gearml.models import metrics as M
from gearml.models.baselines import ThresholdDetector
from gearml.plots.ml import indicator_auroc_figure
from gearml.tracking.conventions import git_commit
from gearml.validation.rig_data import (RigConfigError, RigDataConfig, make_model, real_recordings,
                                       sim_recordings)

__all__ = ["IndicatorsConfig", "indicator_auroc_table", "indicator_models", "real_indicator_rows",
           "run_indicators", "sim_indicator_rows"]


@dataclass(frozen=True)
class IndicatorsConfig:
    """The ``indicators:`` block of ``conf/rig/config.yaml``: which accelerometers and shafts
    the experiment reads, and which shafts' indicators the models see."""

    channels: tuple[str, ...] = ()     # accelerometers read (empty: data.channel only)
    shafts: tuple[Shaft, ...] = ()     # {name, order, teeth, samples_per_rev}: TSA per shaft (at least one)
    model_shafts: tuple[str, ...] = ()  # names of the shafts whose indicators feed the models (empty: all)


def real_indicator_rows(folder, channels, speed_channel: str, spr_range, shafts) -> pd.DataFrame:
    """One row per real file and channel. The speed (samples per input revolution) is a
    property of the file: estimated once, from ``speed_channel``'s 32x mesh line."""
    rows = []
    for rec in real_recordings(folder, list(dict.fromkeys([speed_channel, *channels]))):
        spr = estimate_samples_per_rev(rec.channels[speed_channel], 32, spr_range)
        for ch in channels:
            rows.append({"recording": rec.path.name, "channel": ch,
                         "label": int(rec.metadata["label"] != "healthy"),
                         "load_percent": int(rec.metadata["load_percent"]), "samples_per_rev": spr,
                         **shaft_indicators(rec.channels[ch], spr, shafts)})
    return pd.DataFrame(rows)


def sim_indicator_rows(dataset_path, shafts) -> pd.DataFrame:
    """One row per simulated recording (:func:`gearml.validation.rig_data.sim_recordings`)."""
    return pd.DataFrame([{"recording": m.recording_id, "label": int(m.fault_type != "healthy"),
                          "faulty_gear": str(m.faulty_gear or "none"), "torque_nm": float(m.torque_nm),
                          "snr_db": float(m.snr_db), "samples_per_rev": spr,
                          **shaft_indicators(x, spr, shafts)} for m, x, spr in sim_recordings(dataset_path)])


def _auroc(y, v) -> float:
    v = np.asarray(v, dtype=float)
    ok = np.isfinite(v)
    y = np.asarray(y)[ok]
    return float(M.detection_metrics(y, v[ok])["auroc"]) if len(np.unique(y)) == 2 else float("nan")


def indicator_auroc_table(real: pd.DataFrame, sim: pd.DataFrame, cols, channel: str) -> pd.DataFrame:
    """Per indicator: sim AUROC for a broken pinion / wheel tooth vs healthy; real AUROC per
    channel in the physics direction (``FAULT_RAISES``), their minimum over channels; and
    on ``channel`` the balanced accuracy at the threshold fitted on the simulated files."""
    healthy = sim[sim.label == 0]
    rows = []
    for c in cols:
        sign = FAULT_RAISES[max((k for k in FAULT_RAISES if c.endswith("_" + k)), key=len)]
        r = {"indicator": c}
        for gear in ("pinion", "wheel"):
            d = pd.concat([healthy, sim[(sim.label == 1) & (sim.faulty_gear == gear)]])
            r[f"sim_{gear}_auroc"] = _auroc(d.label, sign * d[c])
        for ch, d in real.groupby("channel", sort=True):
            r[f"real_{ch}_auroc"] = _auroc(d.label, sign * d[c])
        r["real_min_channel_auroc"] = min(v for k, v in r.items() if k.startswith("real_") and k.endswith("_auroc"))
        ok = sim[c].notna()
        thr = ThresholdDetector((c,)).fit(sim[ok], sim.label[ok])
        d = real[real.channel == channel]
        pred = (thr.predict_proba(d)[:, 1] >= 0.5).astype(int)
        r[f"real_{channel}_balanced_accuracy_at_sim_threshold"] = float(
            M.classification_metrics(d.label.to_numpy(), pred)["balanced_accuracy"])
        r["sim_threshold_direction"] = "higher = faulty" if thr.sign_ > 0 else "lower = faulty"
        rows.append(r)
    return pd.DataFrame(rows)


def _recording_metrics(y, p, prefix: str) -> dict:
    return {f"{prefix}recording_{k}": v for k, v in (M.detection_metrics(y, p) | M.confusion_counts(y, p)).items()}


def indicator_models(sim: pd.DataFrame, real: pd.DataFrame, cols, models, seed: int) -> dict:
    """Per-recording models on the indicator columns: ``sim_to_real_{model}_...`` (trained on
    ``sim``, tested on every row of ``real``, one channel) and ``real_to_real_{model}_...``
    (leave one load out on ``real``), each beside ``..._baseline_majority_`` and
    ``..._baseline_threshold_`` (best single indicator and threshold on the training side)."""
    out: dict[str, float] = {}
    y_real = real.label.to_numpy()
    thr = ThresholdDetector(tuple(cols)).fit(sim, sim.label)
    out.update(_recording_metrics(y_real, thr.predict_proba(real)[:, 1], "sim_to_real_baseline_threshold_"))
    out.update(_recording_metrics(y_real, np.full(len(real), float(sim.label.mean() >= 0.5)),
                                  "sim_to_real_baseline_majority_"))
    loads = sorted(real.load_percent.unique())
    for model in models:
        est = make_model(model, seed).fit(sim[cols], sim.label)
        out.update(_recording_metrics(y_real, est.predict_proba(real[cols])[:, 1], f"sim_to_real_{model}_"))
        p = np.zeros(len(real))
        for load in loads:
            te = (real.load_percent == load).to_numpy()
            p[te] = make_model(model, seed).fit(real.loc[~te, cols], real.label[~te]).predict_proba(
                real.loc[te, cols])[:, 1]
        out.update(_recording_metrics(y_real, p, f"real_to_real_{model}_"))
    p_thr, p_maj = np.zeros(len(real)), np.zeros(len(real))
    for load in loads:
        te = (real.load_percent == load).to_numpy()
        p_thr[te] = ThresholdDetector(tuple(cols)).fit(real[~te], real.label[~te]).predict_proba(real[te])[:, 1]
        p_maj[te] = 0.5
    out.update(_recording_metrics(y_real, p_thr, "real_to_real_baseline_threshold_"))
    out.update(_recording_metrics(y_real, p_maj, "real_to_real_baseline_majority_"))
    return out


def run_indicators(ic: IndicatorsConfig, data: RigDataConfig, models, seed: int, folder: Path,
                   sim_path: Path) -> dict:
    """The experiment, as one MLflow run ``indicators|physics`` in the active experiment;
    returns its metrics (the AUROC table is logged under ``tables/``). ``models``: the
    rig's ``models`` (the CNN is left out: no images here); ``folder``, ``sim_path``: the
    real recordings and the simulated dataset of ``data``, resolved."""
    import mlflow

    shafts = list(ic.shafts)
    if not shafts:
        raise RigConfigError("indicators.shafts: empty; give at least one shaft")
    channels = list(ic.channels or [data.channel])
    channel = data.channel
    if channel not in channels:
        raise RigConfigError(f"data.channel = {channel!r} is not in indicators.channels = {channels}")
    real = real_indicator_rows(folder, channels, channel, tuple(data.spr_range), shafts)
    try:
        sim = sim_indicator_rows(sim_path, shafts)
    except FileNotFoundError as exc:
        raise RigConfigError(f"data.sim_dataset = {str(sim_path)!r}: {exc}") from None
    cols = [c for c in indicator_names(shafts) if real[c].notna().all() and sim[c].notna().all()]
    names = {s.name for s in shafts}
    model_shafts = list(ic.model_shafts or sorted(names))
    if not set(model_shafts) <= names:
        raise RigConfigError(f"indicators.model_shafts = {model_shafts}: not all in indicators.shafts "
                             f"({sorted(names)})")
    model_cols = [c for c in indicator_names([s for s in shafts if s.name in model_shafts]) if c in cols]
    table = indicator_auroc_table(real, sim, cols, channel)
    models = [m for m in models if m != "cnn"]
    m = indicator_models(sim, real[real.channel == channel].reset_index(drop=True), model_cols, models,
                         int(seed))
    best = table.loc[table.real_min_channel_auroc.idxmax()]
    best_ch = table.loc[table[f"real_{channel}_auroc"].idxmax()]
    m.update({"indicators_best_min_channel_auroc": float(best.real_min_channel_auroc),
              f"indicators_best_{channel}_auroc": float(best_ch[f"real_{channel}_auroc"]),
              "indicators_sim_median_auroc": float(np.median(
                  table[["sim_pinion_auroc", "sim_wheel_auroc"]].max(axis=1))),
              "indicators_best_balanced_accuracy_at_sim_threshold": float(
                  table[f"real_{channel}_balanced_accuracy_at_sim_threshold"].max())})
    tags = {"experiment": "indicators", "model": "physics", "git.commit": git_commit(),
            "real.folder": str(folder), "real.channel": channel}
    with mlflow.start_run(run_name="indicators|physics", tags=tags):
        mlflow.log_params({"channels": ",".join(channels), "shafts": ";".join(
            f"{s.name}:{s.order:g}x:{s.teeth}t:{s.samples_per_rev}" for s in shafts),
            "n_sim_recordings": len(sim), "sim_dataset": str(data.sim_dataset),
            "n_indicators": len(cols), "model_shafts": ",".join(model_shafts),
            "n_model_indicators": len(model_cols), "seed": seed})
        mlflow.log_metrics({k: float(v) for k, v in m.items()})
        with tempfile.TemporaryDirectory() as tmp:
            for name, df in (("indicator_auroc.csv", table), ("real_indicators.csv", real),
                             ("sim_indicators.csv", sim)):
                df.to_csv(Path(tmp) / name, index=False)
                mlflow.log_artifact(str(Path(tmp) / name), "tables")
            mlflow.log_figure(indicator_auroc_figure(table), "plots/indicator_auroc.png")
    print(f"indicators    physics  {len(cols)} indicators x {len(channels)} channels, 14 real files, "
          f"{len(sim)} simulated")
    print(f"{'':<13} {'':<8} simulated fault: median AUROC {m['indicators_sim_median_auroc']:.3f} | real, "
          f"physics direction: best {channel} {best_ch.indicator} "
          f"{best_ch[f'real_{channel}_auroc']:.3f}, best min over channels {best.indicator} "
          f"{best.real_min_channel_auroc:.3f} | best balanced acc at the sim threshold "
          f"{m['indicators_best_balanced_accuracy_at_sim_threshold']:.3f}")
    for model in models:
        print(f"{'':<13} {model:<8} on indicators, per recording: sim->real balanced acc "
              f"{m[f'sim_to_real_{model}_recording_balanced_accuracy']:.3f}, AUROC "
              f"{m[f'sim_to_real_{model}_recording_auroc']:.3f} | real->real (leave load out) "
              f"{m[f'real_to_real_{model}_recording_balanced_accuracy']:.3f} / "
              f"{m[f'real_to_real_{model}_recording_auroc']:.3f}")
    print(f"{'':<13} {'baseline':<8} threshold: sim->real "
          f"{m['sim_to_real_baseline_threshold_recording_balanced_accuracy']:.3f}, real->real "
          f"{m['real_to_real_baseline_threshold_recording_balanced_accuracy']:.3f}; majority 0.500")
    return m
