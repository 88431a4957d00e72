"""Scoring one recording with a logged model: what ``predict`` and ``evaluate`` share.

:func:`predict_file` builds a loaded model's inputs from a recording exactly as in
training -- the scalar feature rows or the images its :class:`~gearml.models.card.ModelCard`
describes, window by window (a streamed channel is read window block by window block)
-- and returns the prediction row. A problem with one file is a :class:`FileError` with
a short ``reason`` (the row's ``error_reason``). Each row carries ``warnings``
(:data:`WARNINGS`: a file outside the model's training range, or without mesh lines) and
their ``warning_details``. The settings both commands read
recordings with are :class:`RecordingSettings` (channels by role, :class:`ChannelsConfig`;
the fallback sampling rate and speed; resampling; the manifest), the base of
``PredictConfig`` and of evaluate's ``RecordingsConfig``; :func:`channel_specs` and
:func:`read_table` are the channel request and the manifest/output reader both commands
use; :func:`registry_hint` is what both say when a ``models:/`` URI does not resolve (the
aliases and versions there are, and the promote command).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.common.config import without_runtime
from gearml.datasets.feature_cache import iter_recording_images, recording_scalar_features
from gearml.features.baseline import recording_tsas
from gearml.features.modulation import ModulationSubspace, cold_modulation_statistics
from gearml.features.mesh_lines import MESH_LINE_MIN_DB, mesh_line_contrast
from gearml.features.tach import rpm_from_tach
from gearml.inference.localization import tooth_columns
from gearml.io.readers import RecordingReadError
from gearml.models.conformal import NOISE_COLUMN
from gearml.io.streaming import resampled
from gearml.physics.geometry import gear_pair_preset
from gearml.plots.features import plot_spectrograms, plot_tooth_localization

__all__ = ["RANGE_MARGIN", "WARNINGS", "ChannelsConfig", "FileError", "RecordingSettings", "Signals",
           "channel_specs", "per_sample_rpm", "predict_file", "recording_signals", "read_table", "registry_hint", "split_runtime"]

#: The names a row's ``warnings`` may hold (";"-separated), with what each means. A warned
#: row is still scored: the verdict is there, and the warning says why not to trust it.
WARNINGS: dict[str, str] = {
    "speed_out_of_range": "the speed used is outside the training recordings' speeds",
    "torque_out_of_range": "the manifest's torque is outside the training recordings' torques",
    "fs_out_of_range": "the file's sampling rate is not the training rate (resampled: another sensor chain)",
    "shorter_than_training": "a whole-recording model given a file shorter than its training recordings",
    "no_mesh_lines": f"no mesh harmonics {MESH_LINE_MIN_DB:g} dB above the neighbouring spectrum at the "
                     "speed used: noise, a dead or wrong channel, or a wrong speed or rate",
}
#: A value this far (relative) beyond a training range's ends is outside it: the speed a
#: tach measures scatters by well under this, and a nominal speed is rarely further off.
RANGE_MARGIN = 0.05
#: Samples (from the start) the mesh-line check reads: bounded time on long files.
_MESH_CHECK_SAMPLES = 1 << 20
# the most samples the faulty-tooth TSA reads from a file: 13 s at 10 kHz (65 revolutions
# at 300 rpm). The TSA's 4x oversampled spline takes about 0.5 kB per sample (1.9 GB for
# 4 M samples, measured), so this bounds a streamed file's extra memory to ~60 MB.
_LOCALIZE_MAX_SAMPLES = 1 << 17

def split_runtime(raw: dict) -> tuple[dict, Path]:
    """``(settings, cwd)``: the resolved config less the runtime keys
    (:func:`gearml.common.config.without_runtime`), and the directory the command was started
    in (``_cwd``; ``.`` when called without it)."""
    return without_runtime(raw), Path(raw.get("_cwd", "."))


@dataclass(frozen=True)
class ChannelsConfig:
    """The ``channels`` mapping of ``conf/predict/config.yaml`` and of
    ``conf/evaluate/recordings/*.yaml``: which channel of a file plays which role."""

    acceleration: int | str = 0          # vibration channel: name or index among the numeric channels
    tach: int | str | None = None        # once-per-revolution tach channel (volts), name or index
    speed: int | str | None = None       # pinion speed channel (rpm), name or index


@dataclass(frozen=True)
class RecordingSettings:
    """How recordings are read and scored: the keys ``conf/predict/config.yaml`` and the
    ``data`` mapping of ``conf/evaluate/recordings/*.yaml`` share."""

    channels: ChannelsConfig = field(default_factory=ChannelsConfig)
    fs_hz: float | None = None        # sampling rate when neither the file nor the manifest gives one
    speed_rpm: float | None = None    # nominal pinion speed when no tach/speed channel or manifest gives one
    resample: bool = False            # resample recordings whose rate differs from the model's training rate
    manifest: str | None = None       # CSV/Parquet table: file and, per file, fs_hz, speed_rpm, torque_nm


class FileError(Exception):
    """One input file cannot be scored; ``reason`` is a short code (``missing_fs``,
    ``fs_mismatch``, ``missing_speed``, ``too_large``, ``too_short``, ``features``)."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def registry_hint(uri: str, key: str, tracking_uri: str) -> str:
    """What to do about a ``models:/NAME@ALIAS`` or ``models:/NAME/VERSION`` that does not
    resolve: the aliases and versions the store has, and the command that makes an alias."""
    if not uri.startswith("models:/"):
        return ""
    spec = uri[len("models:/"):]
    name, sep, _ = spec.partition("@") if "@" in spec else spec.rpartition("/")
    name = name or spec
    try:
        from mlflow import MlflowClient
        client = MlflowClient(tracking_uri)
        names = sorted(m.name for m in client.search_registered_models())
        if name not in names:
            return (f"\n  no registered model {name!r} in {tracking_uri} (registered: "
                    f"{', '.join(names) or 'none'}); python -m gearml.train registers gearml-detector "
                    "and gearml-grader versions")
        aliases = client.get_registered_model(name).aliases or {}
        versions = sorted(int(v.version) for v in client.search_model_versions(f"name='{name}'"))
    except Exception as exc:   # the store itself is unreadable: say so, not a hint
        return f"\n  (the registry at {tracking_uri} could not be listed: {type(exc).__name__}: {exc})"
    shown = ", ".join(f"@{a} -> v{v}" for a, v in sorted(aliases.items())) or "none"
    alias = spec.partition("@")[2] or "champion"
    src = next(iter(sorted(aliases)), None)
    cmd = f"MLFLOW_TRACKING_URI={tracking_uri} python -m gearml.registry"
    how = (f"{cmd} promote {name} @{src} --alias {alias}" if src else
           f"{cmd} promote {name} {versions[-1]} --alias {alias}" if versions else
           "python -m gearml.train")
    return (f"\n  {name} has aliases {shown} and versions {versions or 'none'}; point @{alias} at "
            f"one with\n    {how}\n  or pass {key}=models:/{name}@{src or 'ALIAS'}"
            + (f" or {key}=models:/{name}/{versions[-1]}" if versions else "")
            + f" (`{cmd} list` lists them)")


def read_table(path: Path) -> pd.DataFrame:
    """A CSV or Parquet table (by extension)."""
    return pd.read_csv(path) if path.suffix.lower() == ".csv" else pd.read_parquet(path)


def channel_specs(channels: ChannelsConfig) -> list:
    """Channels to read, in role order: acceleration, then tach and speed when configured."""
    return [channels.acceleration] + [c for c in (channels.tach, channels.speed) if c is not None]


def _roles(rec, channels: ChannelsConfig):
    """(acceleration, tach, speed) arrays; the reader returns channels in request order."""
    arrays = list(rec.channels.values())
    acc = arrays[0]
    i = 1
    tach = speed = None
    if channels.tach is not None:
        tach, i = arrays[i], i + 1
    if channels.speed is not None:
        speed = arrays[i]
    return acc, tach, speed


def _resample(x, fs_in: float, fs_out: float):
    if not isinstance(x, np.ndarray):   # a streamed channel: resampled slice by slice
        return resampled(x, fs_in, fs_out)
    from scipy.signal import resample_poly
    r = Fraction(fs_out / fs_in).limit_denominator(1000)
    return resample_poly(x, r.numerator, r.denominator)


#: Samples of signal per block when features are computed on a streamed recording.
_STREAM_BLOCK_SAMPLES = 1 << 21
#: A plot shows at most this much of a recording (a spectrogram of hours is unreadable).
_PLOT_MAX_SAMPLES = 1 << 22


def _mean(x) -> float:
    """Mean of an array or of a streamed channel (block by block)."""
    if isinstance(x, np.ndarray) or np.isscalar(x):
        return float(np.mean(x))
    n = len(x)
    return float(sum(float(np.sum(x[i:i + _STREAM_BLOCK_SAMPLES])) for i in range(0, n, _STREAM_BLOCK_SAMPLES)) / n)


def _mesh_db(acc, fs: float, speed, card, head: int) -> float:
    """Mesh-line contrast (dB) of the first ``head`` samples at ``speed`` (rpm: a number
    or one per sample) for the model's pinion; NaN when it cannot be told (too short,
    no speed, a stopped shaft)."""
    if not np.all(np.isfinite(speed)):
        return float("nan")
    try:
        return mesh_line_contrast(np.asarray(acc[:head], float), fs, speed,
                                  gear_pair_preset(card.gear_pair).pinion.teeth).contrast_db
    except ValueError:
        return float("nan")


def _range_warnings(warned: dict, card, rpm: float, torque: float, fs_file: float, fs_model: float,
                    duration_s: float, feats_whole: bool) -> None:
    """Add the training-range warnings of one recording to ``warned`` (name -> message)."""
    ranges = card.training_ranges or {}

    def outside(key: str, v: float) -> tuple[float, float] | None:
        lo, hi = ranges.get(key, (None, None))
        if lo is None or not np.isfinite(v):
            return None
        return (lo, hi) if v < lo * (1 - RANGE_MARGIN) or v > hi * (1 + RANGE_MARGIN) else None

    if (r := outside("speed_rpm", rpm)) is not None:
        warned["speed_out_of_range"] = f"speed {rpm:g} rpm, the model was trained on {r[0]:g}-{r[1]:g} rpm"
    if (r := outside("torque_nm", torque)) is not None:
        warned["torque_out_of_range"] = f"torque {torque:g} N m, the model was trained on {r[0]:g}-{r[1]:g} N m"
    if abs(fs_file / fs_model - 1) > 1e-3:
        warned["fs_out_of_range"] = (f"recorded at {fs_file:g} Hz and resampled to the model's {fs_model:g} Hz: "
                                     "another sensor chain (bandwidth, anti-alias filter) than in training")
    lo = ranges.get("duration_s", (None,))[0]
    if feats_whole and lo is not None and duration_s < lo * (1 - RANGE_MARGIN):
        warned["shorter_than_training"] = (f"{duration_s:g} s, the model takes a whole recording and was "
                                           f"trained on {lo:g} s or longer")


@dataclass(frozen=True)
class Signals:
    """A read recording's channels by role, at the model's rate (:func:`recording_signals`)."""

    acc: object                 # acceleration (an array, or a streamed channel)
    tach: object | None         # once-per-revolution pulses, or None
    rpm: object | None          # speed channel (per sample) or a nominal speed (float), or None
    fs_hz: float                # the rate of the channels above (the model's)
    fs_file_hz: float           # the recording's own rate
    fs_source: str              # file, manifest or config
    resampled: bool
    speed_source: str | None    # speed_channel, manifest, config, tach (+tach)


def recording_signals(rec, settings: RecordingSettings, meta: dict, fs_model_hz: float) -> Signals:
    """The channels of ``rec`` by role, the sampling rate (file, else the manifest row
    ``meta``, else ``settings.fs_hz``), resampled to ``fs_model_hz`` when ``settings.resample``
    (else a rate mismatch is a FileError), and the speed (speed channel, manifest, nominal
    ``speed_rpm``; a tach is used too). Raises FileError ``missing_fs``, ``fs_mismatch``,
    ``missing_speed``."""
    acc, tach, speed = _roles(rec, settings.channels)
    streamed = not isinstance(acc, np.ndarray)
    fs, fs_src = rec.fs_hz, rec.metadata.get("fs_source", "file")
    if meta.get("fs_hz") is not None and not pd.isna(meta.get("fs_hz")):
        fs, fs_src = float(meta["fs_hz"]), "manifest"
    if fs is None:
        if settings.fs_hz is None:
            raise FileError("missing_fs", "no sampling rate in the file, the manifest or fs_hz=")
        fs, fs_src = float(settings.fs_hz), "config"
    fs_file = fs
    resampled = False
    if abs(fs / fs_model_hz - 1) > 1e-3:
        if not settings.resample:
            raise FileError("fs_mismatch", f"sampling rate {fs:g} Hz differs from the model's "
                                            f"training rate {fs_model_hz:g} Hz; set resample=true to resample")
        acc = _resample(acc, fs, fs_model_hz)
        tach = None if tach is None else _resample(tach, fs, fs_model_hz)
        speed = None if speed is None else _resample(speed, fs, fs_model_hz)
        fs, resampled = fs_model_hz, True
    rpm, speed_src = None, None
    if speed is not None:
        rpm, speed_src = (speed if streamed else np.asarray(speed, float)), "speed_channel"
    elif meta.get("speed_rpm") is not None and not pd.isna(meta.get("speed_rpm")):
        rpm, speed_src = float(meta["speed_rpm"]), "manifest"
    elif settings.speed_rpm is not None:
        rpm, speed_src = float(settings.speed_rpm), "config"
    if tach is not None:
        speed_src = "tach" if speed_src is None else speed_src + "+tach"
    if rpm is None and tach is None:
        raise FileError("missing_speed", "no tach or speed channel, manifest speed_rpm or speed_rpm=")
    return Signals(acc, tach, rpm, float(fs), float(fs_file), fs_src, resampled, speed_src)


def per_sample_rpm(sig, n: int) -> np.ndarray:
    """The speed at every sample: the speed channel, a nominal speed repeated, or the tach's
    (the TSA's angle reference of a ``tsa_angle: speed`` model)."""
    if sig.rpm is not None:
        return np.full(n, float(sig.rpm)) if np.isscalar(sig.rpm) else np.asarray(sig.rpm, float)
    return np.asarray(rpm_from_tach(np.asarray(sig.tach, float), sig.fs_hz).rpm, float)


def _recording_tsas(sig: Signals, teeth: tuple[int, int], tsa_angle: str, n: int, rpm_s=None):
    """``((pinion, wheel) TSAs, mean speed rpm)`` of the first ``n`` samples of a recording,
    revolutions from its tach (the TSA's origin) where it has one; ``rpm_s``: its speed per
    sample if already known (:func:`per_sample_rpm`), else derived here."""
    a = np.asarray(sig.acc[:n], float)
    tach = None if sig.tach is None else np.asarray(sig.tach[:n], float)
    if rpm_s is None:
        rpm = sig.rpm if sig.rpm is None or np.isscalar(sig.rpm) else sig.rpm[:n]
        rpm_s = per_sample_rpm(replace(sig, acc=a, tach=tach, rpm=rpm), n)
    rpm_s = np.asarray(rpm_s, float)[:n]
    return recording_tsas(a, sig.fs_hz, teeth, tach_v=tach, rpm=rpm_s, tsa_angle=tsa_angle), float(np.mean(rpm_s))


def predict_file(rec, model, grader, settings: RecordingSettings, meta: dict | None,
                 plot_dir: str | Path | None = None, baseline=None) -> dict:
    """Prediction row for one successfully read recording (raises FileError, or
    RecordingReadError when a streamed file fails while it is read).

    ``meta``: the recording's manifest row (its ``fs_hz``, ``speed_rpm``, ``torque_nm``
    come before ``settings``'); ``plot_dir``: a folder for a spectrogram with the verdict
    (None: no plot); ``baseline``: the machine's :class:`~gearml.inference.baseline.MachineBaseline`
    (a ``monitoring: baseline`` model needs it: FileError ``needs_baseline`` without)."""
    card = model.card
    pair = gear_pair_preset(card.gear_pair)
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    tsas, shafts = None, (None, None)   # (pinion, wheel) TSAs and baselines, where computed
    noise_info = {}
    modulation = ModulationSubspace.from_dict(card.modulation) if card.modulation is not None else None
    if card.monitoring == "baseline" and baseline is None:
        raise FileError("needs_baseline", "the model compares each recording with its machine's "
                                          "healthy baseline (card monitoring: baseline): give baseline=FOLDER_OR_TABLE")
    meta = meta or {}
    sig = recording_signals(rec, settings, meta, float(card.fs_hz))
    acc, tach, rpm, fs = sig.acc, sig.tach, sig.rpm, sig.fs_hz
    fs_file, fs_src, resampled, speed_src = sig.fs_file_hz, sig.fs_source, sig.resampled, sig.speed_source
    streamed = not isinstance(acc, np.ndarray)
    torque = float(meta["torque_nm"]) if meta.get("torque_nm") is not None else float("nan")
    base_info = {}      # n_baseline, baseline_speed_rpm of a baseline-relative model's row
    feats = card.features
    train_s = card.recording_duration_s
    if feats.get("window_s") is None and train_s and len(acc) / fs > 1.5 * float(train_s):
        # A whole-recording model sees recordings as long as its training ones: a longer file
        # is cut into windows of that length (one image of an hour is not what it learnt)
        # and the window probabilities are averaged -- which also bounds memory.
        feats = {**feats, "window_s": float(train_s), "hop_s": None}
    elif streamed and feats.get("window_s") is None:
        raise FileError("too_large", "the model's features take the whole recording as "
                                      f"one window (features.window_s = null), which would load all "
                                      f"{len(acc)} samples of this streamed file, and its card has no "
                                      "training recording length to window it by; use a model trained "
                                      "with windows (features.window_s) or raise large_file_bytes")
    try:
        if model.input_kind == "features":
            # one window at a time: a streamed channel is read window by window
            rpm_feat = rpm
            if feats.get("tsa_angle") == "speed" and not streamed and (rpm is None or np.isscalar(rpm)):
                # the encoder-grade angle wants a speed per sample: the tach's, or the
                # nominal speed repeated (the TSA still starts at a tach edge if there is one)
                rpm_feat = per_sample_rpm(sig, len(acc))
            rows = recording_scalar_features(acc, fs, feats, teeth, tach_v=tach, rpm=rpm_feat)
            inputs = pd.DataFrame(rows)
            if baseline is not None or modulation is not None:
                # the per-sample speed the features used, when they derived one
                known = rpm_feat if rpm_feat is not rpm else None
                tsas, speed_mean = _recording_tsas(sig, teeth, feats.get("tsa_angle", "speed"), len(acc), known)
                if baseline is not None:
                    rel, shafts = baseline.columns(rec.path, tsas, teeth, speed_mean, torque, modulation)
                    base_info = {"n_baseline": rel.pop("n_baseline"), "baseline_speed_rpm": rel.pop("baseline_speed_rpm")}
                else:   # a cold model with the learned statistics: the recording's own TSA residual
                    rel = cold_modulation_statistics(tsas[0], teeth[0], modulation)
                for k, v in rel.items():
                    inputs[k] = v
            proba = model.predict_proba(inputs)
            pg_all = grader.predict_proba(inputs) if grader is not None else None
            if NOISE_COLUMN in inputs:   # the TSA's SNR estimate: the conformal noise bin
                noise_info = {NOISE_COLUMN: float(np.nanmean(inputs[NOISE_COLUMN].to_numpy(float)))}
        else:
            # block by block: neither the signal nor all its images need to be in memory
            parts, gparts = [], []
            kw = {}
            if feats.get("image", {}).get("kind", "stft") == "tsa_residual":
                kw = dict(teeth=teeth[0], tach_v=tach, rpm=rpm)
            for block in iter_recording_images(acc, fs, feats, **kw):
                parts.append(model.predict_proba(block))
                if grader is not None:
                    gparts.append(grader.predict_proba(block))
            proba = np.concatenate(parts)
            pg_all = np.concatenate(gparts) if grader is not None else None
    except RecordingReadError:
        raise
    except ValueError as exc:
        raise FileError("too_short" if "window" in str(exc) else "features", str(exc)) from None
    p = proba[:, 1] if model.task == "detect" else np.zeros(len(proba))
    thr = float(card.detect_threshold)
    head = min(len(acc), _MESH_CHECK_SAMPLES)
    speed_head = None     # per-sample speed of the first samples (speed channel or tach)
    if isinstance(rpm, (float, int)):
        rpm_used = float(rpm)
    elif rpm is not None:
        rpm_used, speed_head = _mean(rpm), np.asarray(rpm[:head], float)
    if rpm is None or tach is not None and speed_head is None:
        try:  # at most the first 1 M samples: enough for a mean speed, bounded memory
            speed_head = rpm_from_tach(np.asarray(tach[:head], float), fs).rpm
        except ValueError:
            speed_head = None
        if rpm is None:  # the operating point reported is the mean speed from the tach
            rpm_used = float(np.mean(speed_head)) if speed_head is not None else float("nan")
    mesh_db, warned = _mesh_db(acc, fs, speed_head if speed_head is not None else rpm_used, card, head), {}
    _range_warnings(warned, card, rpm_used, torque, fs_file, float(card.fs_hz), len(acc) / fs, feats_whole=
                    card.features.get("window_s") is None)
    if mesh_db < MESH_LINE_MIN_DB:
        warned["no_mesh_lines"] = (f"mesh harmonics ({teeth[0]} x "
                                   f"{rpm_used:g} rpm / 60 and multiples, +-3 %) stand {mesh_db:.1f} dB above "
                                   f"the neighbouring spectrum, below {MESH_LINE_MIN_DB:g} dB: no gear mesh "
                                   "of the model's pair at this speed; the verdict is not to be trusted")
    out = {"p_faulty": float(np.mean(p)), "faulty": bool(np.mean(p) >= thr), "threshold": thr,
           "n_windows": int(len(p)), "window_s": feats.get("window_s") or len(acc) / fs,
           "fs_hz": fs_file, "model_fs_hz": fs, "fs_source": fs_src, "resampled": resampled,
           "speed_rpm": rpm_used, "speed_source": speed_src, "torque_nm": torque,
           "mesh_line_db": mesh_db, **base_info, **noise_info,
           "warnings": ";".join(warned),
           "warning_details": "; ".join(f"{k}: {v}" for k, v in warned.items())}
    if out["faulty"] and tach is not None and tsas is None:
        tsas, _ = _recording_tsas(sig, teeth, feats.get("tsa_angle", "speed"), min(len(acc), _LOCALIZE_MAX_SAMPLES))
    located, location = tooth_columns(out["faulty"], tach is not None, tsas[0] if tsas else None, shafts[0],
                                      teeth[0], modulation)
    out.update(located)
    if plot_dir and location is not None:
        Path(plot_dir).mkdir(parents=True, exist_ok=True)
        plot_tooth_localization(tsas[0], location, teeth[0], Path(plot_dir) / f"{Path(rec.path).stem}_tooth.png",
                                title=f"{Path(rec.path).name}: P(faulty) {out['p_faulty']:.2f}",
                                baseline=shafts[0])
    out["_proba"] = proba.mean(0)   # mean class probabilities (used by gearml.inference.evaluate)
    if plot_dir:
        verdict = (f"{'FAULTY' if out['faulty'] else 'healthy'} (P(faulty) {out['p_faulty']:.2f}"
                   + (f", grade {out.get('grade')}" if grader is not None else "") + ")")
        Path(plot_dir).mkdir(parents=True, exist_ok=True)
        shown = min(len(acc), _PLOT_MAX_SAMPLES)
        if shown < len(acc):
            verdict += f"; first {shown / fs:.0f} s shown"
        plot_spectrograms([(f"{Path(rec.path).name}: {verdict}", np.asarray(acc[:shown], float), fs,
                            rpm_used if np.isfinite(rpm_used) else 1.0)],
                          Path(plot_dir) / f"{Path(rec.path).stem}.png", ncols=1)
    if grader is not None:
        pg = pg_all.mean(0)
        names = grader.card.grade_names
        out.update({f"p_grade_{n}": float(v) for n, v in zip(names, pg)})
        out["grade"] = names[int(np.argmax(pg))]
        ranges = grader.card.grade_area_fraction
        if ranges:
            mid = np.array([np.mean(r) for r in ranges])
            mean = float(np.sum(pg * mid))
            # mixture of uniform grade ranges: variance = within-range + between-grade
            var = float(np.sum(pg * ((np.array([r[1] - r[0] for r in ranges]) ** 2) / 12 + mid**2)) - mean**2)
            out["pitted_area_fraction"] = mean
            out["pitted_area_fraction_std"] = float(np.sqrt(max(var, 0.0)))
    return out
