"""Batch inference on folders of recordings (the job of ``python -m gearml.predict``).

    python -m gearml.predict input=PATH_OR_GLOB model_uri=models:/gearml-detector@champion \\
        [grader_uri=models:/gearml-grader@champion] output=predictions.parquet

One output row per input file: ``status`` ``ok`` or ``error`` with the reason and message
(a bad file is reported and skipped, never dropped), P(faulty) and the verdict, grade
probabilities and the predicted grade when a grader is given, the operating point used
(sampling rate and its source, speed and its source, windows) and the model URIs and
versions. The output (Parquet or CSV, by extension) is rewritten atomically after every
``checkpoint_every`` files, so a killed run loses nothing it had finished; a re-run skips
files already in the output (same path and content hash) unless ``overwrite=true``.

A row is scored and still *warned* when the file is outside what the model was trained
on (``warnings``: :data:`~gearml.inference.recordings.WARNINGS`); ``fs_hz`` is the file's
rate, ``model_fs_hz`` the rate the model saw (they differ when ``resample=true`` resampled).

A setting every file needs (a sampling rate, a speed, a channel) is found missing on the
first :data:`PROBE_FILES` files, read before the rest: when they all fail alike for such a
reason (:data:`CONFIG_REASONS`), the run stops with one message saying which key to set
instead of reading every file to report the same thing.

Exit codes: 0 every file processed; 1 some files failed (their rows are written);
2 usage error (no input, unknown model, bad config, a setting all files lack).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pandas as pd

from gearml.common.atomic import atomic_write_parquet
from gearml.common.config import from_dict
from gearml.datasets.executors import ExecutorConfig as SharedExecutorConfig, run_tasks
from gearml.inference.conformal import conformal_columns
from gearml.plots.features import plot_tooth_scores_batch
from gearml.inference.recordings import (WARNINGS, FileError, RecordingSettings, channel_specs,
                                         predict_file, read_table, registry_hint, split_runtime)
from gearml.io.readers import RecordingReadError, collect_paths, detect_format, iter_recordings
from gearml.io.streaming import open_recording
from gearml.tracking.conventions import default_tracking_uri
from gearml.tracking.loading import load_model

__all__ = ["CONFIG_REASONS", "EXIT_SOME_FAILED", "PROBE_FILES", "ExecutorConfig", "PredictConfig",
           "PredictConfigError", "PredictRun", "predict", "predict_chunk"]

EXIT_SOME_FAILED = 1
#: Files read first, before the rest, to catch a setting that every file lacks.
PROBE_FILES = 3
#: Reasons that, shared by every probed file, are the configuration's, not the files':
#: reason -> which keys fix it (with an example).
CONFIG_REASONS: dict[str, str] = {
    "missing_fs": "give the rate: fs_hz=10000 (or manifest=FILE with an fs_hz column per file)",
    "fs_mismatch": "resample=true to resample to the model's rate, or fs_policy=file / fs_policy=config "
                   "when the file's rate and fs_hz disagree",
    "missing_speed": "give a speed: channels.tach=1 (a once-per-revolution pulse channel), "
                     "channels.speed=rpm (a speed channel), or speed_rpm=300 (nominal)",
    "unknown_channel": "name a channel the files have: channels.acceleration=accel (or an index, 0)",
    "channel_count": "the files have fewer channels: channels.acceleration=0, channels.tach=null",
}
#: Error messages shown per reason in the summary (the rest are in the output file).
_SHOWN_PER_REASON = 3


class PredictConfigError(ValueError):
    pass


@dataclass(frozen=True)
class ExecutorConfig(SharedExecutorConfig):
    """The ``executor`` mapping of ``conf/predict/config.yaml``: where chunks of files run
    (:class:`gearml.datasets.executors.ExecutorConfig`; a call without the key runs serially)."""

    n_jobs: int | None = 1        # local: worker processes, -1 or null = all cores (the config: -1)


@dataclass(frozen=True)
class PredictConfig(RecordingSettings):
    """``conf/predict/config.yaml``; the recording settings (``channels``, ``fs_hz``,
    ``speed_rpm``, ``resample``, ``manifest``) are :class:`RecordingSettings`'.

    Defaults are the config's, except where a call without the key always meant
    otherwise: ``large_file_bytes`` 0 (never stream) and ``executor.n_jobs`` 1 (serial).
    """

    input: str | tuple[str, ...] | None = None    # a file, a folder (recursive) or a glob, or a list
    model_uri: str = "models:/gearml-detector@champion"   # also models:/NAME/VERSION, runs:/ID/detector, a folder
    grader_uri: str | None = None                 # optional grader, e.g. models:/gearml-grader@champion
    output: str = "predictions.parquet"           # .parquet or .csv; resumed unless overwrite
    overwrite: bool = False
    checkpoint_every: int = 50                    # files between atomic rewrites of the output
    fs_policy: Literal["strict", "file", "config"] = "strict"   # file vs fs_hz: must agree, or which wins
    min_samples: int = 256
    large_file_bytes: int | None = 0              # files above this (bytes) are streamed; 0 or null: never
    spool_dir: str | None = None                  # where streamed text is spooled; null: the temp folder
    chunk_files: int = 8                          # files per task
    plots: bool = False                           # a spectrogram with the verdict per file in <output>_plots/
    # torch intra-op and OpenMP/BLAS threads in each process that scores files (the parent
    # when serial, each worker otherwise): 1, so workers x threads never exceeds the cores
    # asked for -- a CNN on 2 torch threads swung 23-105 recordings/s on a busy machine
    # where 1 thread held 98-110 (issue #16)
    threads_per_worker: int = 1
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    # a baseline-relative model (card monitoring: baseline): the machine's healthy baseline
    # recordings -- a folder, glob or file, or a table (.csv/.parquet: file[, fs_hz,
    # speed_rpm, torque_nm]); grouped by operating point (gearml.inference.baseline)
    baseline: str | None = None
    progress: bool = True
    data_root: str = "data"                       # where the default MLflow store lives
    tracking_uri: str | None = None               # null: $MLFLOW_TRACKING_URI, else <data_root>/mlflow.db

    @classmethod
    def from_dict(cls, d: dict) -> PredictConfig:
        """The typed config of a resolved ``predict`` config (less the runtime keys)."""
        cfg = from_dict(cls, d, error_cls=PredictConfigError)
        if cfg.threads_per_worker < 1:
            raise PredictConfigError(f"threads_per_worker = {cfg.threads_per_worker!r}: must be >= 1")
        return cfg


@dataclass(frozen=True)
class PredictRun:
    """What every chunk of a predict run needs: the config and the values resolved from it
    once, in the parent process (picklable: it travels to worker processes and Dask)."""

    cfg: PredictConfig
    tracking_uri: str                                   # the MLflow store the models load from
    manifest: dict = field(default_factory=dict)        # manifest rows by resolved path and unique file name
    plot_dir: str | None = None                         # where per-file plots go; None: no plots
    baseline: object | None = None                      # the MachineBaseline of baseline=, read once


def _manifest(m: str | None) -> dict[str, dict]:
    if not m:
        return {}
    p = Path(m)
    if not p.is_file():
        raise PredictConfigError(f"manifest = {m!r}: no such file")
    df = read_table(p)
    if "file" not in df.columns:
        raise PredictConfigError(f"manifest = {m!r}: needs a 'file' column (and fs_hz, speed_rpm, torque_nm)")
    # Keyed by resolved path (relative entries: to the manifest's folder) and, where unique,
    # by file name: published layouts repeat names across folders (PHM 2023 levels), and a
    # name shared by two entries must not silently pick one of them.
    out: dict[str, dict] = {}
    names: dict[str, list] = {}
    for f, row in zip(df.file, df.to_dict("records")):
        fp = Path(str(f))
        out[str((fp if fp.is_absolute() else p.parent / fp).resolve())] = row
        names.setdefault(fp.name, []).append(row)
    out.update({n: rows[0] for n, rows in names.items() if len(rows) == 1 and n not in out})
    return out


def _manifest_entry(run: PredictRun, path) -> dict | None:
    m = run.manifest
    return m.get(str(Path(path).resolve())) or m.get(Path(path).name)


_MODELS: dict = {}


def _models(run: PredictRun):
    """Detector and grader, loaded once per process (workers keep them between chunks)."""
    cfg = run.cfg
    key = (cfg.model_uri, cfg.grader_uri, run.tracking_uri)
    if key not in _MODELS:
        model = load_model(cfg.model_uri, run.tracking_uri)
        grader = load_model(cfg.grader_uri, run.tracking_uri) if cfg.grader_uri else None
        _MODELS.clear()
        _MODELS[key] = (model, grader)
    return _MODELS[key]


@contextlib.contextmanager
def _threads(n: int):
    """At most ``n`` torch intra-op and OpenMP/BLAS threads inside the block, restored after
    (a serial run scores files in the caller's process)."""
    from threadpoolctl import threadpool_limits
    torch = sys.modules.get("torch")   # only a CNN's pyfunc imports torch; none to set otherwise
    before = torch.get_num_threads() if torch is not None else None
    if torch is not None:
        torch.set_num_threads(n)
    try:
        with threadpool_limits(limits=n):
            yield
    finally:
        if torch is not None:
            torch.set_num_threads(before)


def _file_row(path: str, rec, model, grader, run: PredictRun) -> dict:
    row = {"file": path, "model_uri": run.cfg.model_uri, "model_version": model.version,
           "grader_uri": run.cfg.grader_uri, "grader_version": grader.version if grader else None}
    if isinstance(rec, RecordingReadError):
        row.update(status="error", error_reason=rec.reason, error=str(rec), sha256="")
        return row
    row["sha256"] = rec.metadata.get("sha256", "")
    try:
        res = predict_file(rec, model, grader, run.cfg, _manifest_entry(run, path), run.plot_dir,
                           baseline=run.baseline)
        res.pop("_proba")
        res.update(conformal_columns(res, grader))   # grade_set, pitted_area_low/high
        row.update(status="ok", error_reason="", error="", **res)
    except FileError as exc:
        row.update(status="error", error_reason=exc.reason, error=f"{path}: {exc}")
    except RecordingReadError as exc:   # a streamed file failing while it is read
        row.update(status="error", error_reason=exc.reason, error=str(exc), sha256="")
    return row


def _streamed_row(path: str, model, grader, run: PredictRun) -> dict:
    """Row for a file above ``large_file_bytes``: opened with gearml.io.streaming (channels
    read slice by slice, checked block by block, text spooled), predicted window block by
    window block, then checked unchanged and closed (which deletes any spool)."""
    cfg = run.cfg
    try:
        rec = open_recording(path, channels=channel_specs(cfg.channels), fs_hz=cfg.fs_hz,
                             fs_policy=cfg.fs_policy, min_samples=cfg.min_samples,
                             spool_dir=cfg.spool_dir)
    except RecordingReadError as exc:
        return _file_row(path, exc, model, grader, run)
    with rec:
        row = _file_row(path, rec, model, grader, run)
        if row["status"] == "ok":
            try:   # the answer is only good if the file stayed the same while it was read
                rec.check_unchanged()
            except RecordingReadError as exc:
                row = _file_row(path, exc, model, grader, run)
    return row


def predict_chunk(paths: list[str], run: PredictRun) -> list[dict]:
    """Rows for a list of files (runs in a worker process or on a Dask worker); files are
    read one at a time, so memory is bounded by the largest file -- and files above
    ``large_file_bytes`` (any format) are streamed, window block by window block."""
    cfg = run.cfg
    model, grader = _models(run)
    limit = cfg.large_file_bytes or 0
    big = [p for p in paths if limit and detect_format(Path(p)) and _stat(p)[0] > limit]
    with _threads(cfg.threads_per_worker):
        rows = [_streamed_row(p, model, grader, run) for p in big]
        rest = [p for p in paths if p not in big]
        if rest:
            items = iter_recordings(rest, channels=channel_specs(cfg.channels), fs_hz=cfg.fs_hz,
                                    fs_policy=cfg.fs_policy, min_samples=cfg.min_samples)
            rows += [_file_row(str(p), rec, model, grader, run) for p, rec in items]
    return rows


def _stat(path: str) -> tuple[int, int]:
    try:
        st = os.stat(path)
        return st.st_size, st.st_mtime_ns
    except OSError:
        return -1, -1


def _run_chunks(chunks, run: PredictRun, on_rows) -> None:
    """Every chunk through :func:`predict_chunk` on the configured executor, rows as they come."""
    run_tasks(predict_chunk, [(c, run) for c in chunks], run.cfg.executor, lambda _, rows: on_rows(rows))


def predict(raw: dict) -> int:
    """Score the files of ``raw["input"]`` into ``raw["output"]`` (``raw``: the resolved
    ``predict`` config, with ``_cwd``); returns the exit code (0, or 1 when some failed)."""
    from tqdm.auto import tqdm

    settings, cwd = split_runtime(raw)
    cfg = PredictConfig.from_dict(settings)
    if not cfg.input:
        raise PredictConfigError("input = None: give a file, folder or glob (input=PATH)")
    tracking_uri = cfg.tracking_uri or default_tracking_uri(cfg.data_root, cwd)
    try:
        model, grader = _models(PredictRun(cfg, tracking_uri))    # fail fast here, before any file is read
    except ValueError as exc:
        bad = ("grader_uri", cfg.grader_uri) if cfg.grader_uri and cfg.grader_uri in str(exc) \
            else ("model_uri", cfg.model_uri)
        raise PredictConfigError(str(exc) + registry_hint(bad[1], bad[0], tracking_uri)) from None
    if model.task != "detect":
        raise PredictConfigError(f"model_uri = {cfg.model_uri!r}: is a {model.task} model, not a detector")
    if grader is not None and grader.task != "grade":
        raise PredictConfigError(f"grader_uri = {cfg.grader_uri!r}: is a {grader.task} model")
    out_path = Path(cfg.output)
    out_path = out_path if out_path.is_absolute() else cwd / out_path
    if out_path.suffix.lower() not in (".parquet", ".csv"):
        raise PredictConfigError(f"output = {cfg.output!r}: must end in .parquet or .csv")
    absolute = lambda q: q if os.path.isabs(str(q)) else str(cwd / str(q))  # noqa: E731
    inp = [absolute(q) for q in cfg.input] if isinstance(cfg.input, tuple) else absolute(cfg.input)
    run = PredictRun(cfg, tracking_uri, _manifest(cfg.manifest),
                     str(out_path.with_name(out_path.stem + "_plots")) if cfg.plots else None)
    run = dataclasses.replace(run, baseline=_machine_baseline(run, model.card, cwd))
    try:
        files, walk_errors = collect_paths(inp)
    except RecordingReadError as exc:
        raise PredictConfigError(str(exc)) from None
    files = [str(f) for f in files if os.path.realpath(f) != os.path.realpath(out_path)]
    # resume: a file whose path, size and mtime match an ok row of the previous output
    done: dict[tuple, dict] = {}
    if out_path.is_file() and not cfg.overwrite:
        old = read_table(out_path)
        if "size_bytes" in old.columns:
            done = {(r["file"], int(r["size_bytes"]), int(r["mtime_ns"])): r
                    for r in old.to_dict("records") if r["status"] == "ok"}
    stats = {f: _stat(f) for f in files}
    rows = [done[(f, *stats[f])] for f in files if (f, *stats[f]) in done]
    skipped = len(rows)
    todo = [f for f in files if (f, *stats[f]) not in done]
    names: dict[str, int] = {}
    for f in files:
        names[Path(f).name.casefold()] = names.get(Path(f).name.casefold(), 0) + 1
    for err in walk_errors:
        rows.append(_file_row(str(err.path), err, model, grader, run))
    t0 = time.perf_counter()
    probe: list[dict] = []
    if len(todo) > PROBE_FILES:
        # the first files alone, before any worker starts: a setting they all lack is the
        # configuration's, and every other file would fail the same way
        probe = predict_chunk(todo[:PROBE_FILES], run)
        _stop_on_shared_config_error(probe, len(todo))
        todo = todo[PROBE_FILES:]
    size = max(1, cfg.chunk_files)
    chunks = [todo[i:i + size] for i in range(0, len(todo), size)]
    bar = tqdm(total=len(todo) + len(probe), desc="predicting", unit="file", disable=not cfg.progress)
    pending = [0]

    def on_rows(new: list[dict]) -> None:
        for r in new:
            r["size_bytes"], r["mtime_ns"] = stats.get(r["file"], (-1, -1))
            if names.get(Path(r["file"]).name.casefold(), 0) > 1:
                r["duplicate_name"] = True
        rows.extend(new)
        bar.update(len(new))
        pending[0] += len(new)
        if pending[0] >= cfg.checkpoint_every:
            atomic_write_parquet(out_path, pd.DataFrame(rows))
            pending[0] = 0

    if probe:
        on_rows(probe)
    _run_chunks(chunks, run, on_rows)
    bar.close()
    table = pd.DataFrame(rows)
    order = {f: i for i, f in enumerate(files)}
    table = table.sort_values("file", key=lambda c: c.map(lambda f: order.get(f, len(order)))).reset_index(drop=True)
    atomic_write_parquet(out_path, table)
    if cfg.plots:
        teeth_png = plot_tooth_scores_batch(table, out_path.with_name(out_path.stem + "_plots") / "faulty_teeth.png")
        if teeth_png is not None:
            print(f"faulty-tooth scores of the flagged files: {teeth_png}")
    n_ok = int((table.status == "ok").sum())
    failed = table[table.status == "error"]
    faulty = int(table["faulty"].fillna(False).astype(bool).sum()) if "faulty" in table else 0
    print(f"{len(table)} files: {n_ok} ok ({skipped} already done), {len(failed)} failed, "
          f"{faulty} faulty; {time.perf_counter() - t0:.1f} s -> {out_path}")
    for reason, group in failed.groupby("error_reason", sort=False):
        print(f"  failed: {len(group)} x {reason}")
        for msg in group.error.head(_SHOWN_PER_REASON):
            print(f"    {msg}")
        if len(group) > _SHOWN_PER_REASON:
            print(f"    ... and {len(group) - _SHOWN_PER_REASON} more: the rows with error_reason "
                  f"{reason!r} in {out_path.name}")
    if "warnings" in table:
        warned = table.warnings.fillna("").str.split(";").explode()
        for name, n in warned[warned != ""].value_counts().items():
            print(f"  warned: {n} x {name} ({WARNINGS.get(name, '')})")
    return EXIT_SOME_FAILED if len(failed) else 0


def _machine_baseline(run: PredictRun, card, cwd: Path):
    """The MachineBaseline of ``baseline=`` for a baseline-relative model (None for a cold
    one); PredictConfigError when the two do not go together or no baseline file is usable."""
    cfg = run.cfg
    if card.monitoring != "baseline":
        if cfg.baseline:
            raise PredictConfigError(f"baseline = {cfg.baseline!r}: model_uri = {cfg.model_uri!r} scores a "
                                     "recording on its own (card monitoring: cold) and takes no baseline")
        return None
    if not cfg.baseline:
        raise PredictConfigError(f"model_uri = {cfg.model_uri!r}: compares each recording with its machine's "
                                 "healthy baseline (card monitoring: baseline): give baseline=FOLDER_OR_TABLE, "
                                 "the machine's first healthy recordings")
    from gearml.inference.baseline import build_baseline
    try:
        base = build_baseline(cfg.baseline, cfg, card, cwd, lambda p: _manifest_entry(run, p))
    except ValueError as exc:
        raise PredictConfigError(str(exc)) from None
    pts = ", ".join(f"{p.speed_rpm:.1f} rpm x {len(p.files)}" for p in base.points)
    print(f"baseline {cfg.baseline}: {sum(len(p.files) for p in base.points)} recordings at "
          f"{len(base.points)} operating point(s) ({pts})"
          + (f"; {len(base.rejected)} not usable: " + "; ".join(f"{Path(f).name} ({r})" for f, r in base.rejected[:3])
             if base.rejected else ""))
    return base


def _stop_on_shared_config_error(rows: list[dict], n_files: int) -> None:
    """:class:`PredictConfigError` when every probed row failed for the same
    :data:`CONFIG_REASONS` reason: one message, with the key that fixes it."""
    reasons = {r.get("error_reason") for r in rows}
    if len(reasons) != 1 or (reason := reasons.pop()) not in CONFIG_REASONS:
        return
    raise PredictConfigError(
        f"the first {len(rows)} of {n_files} files all fail with {reason}, so the other "
        f"{n_files - len(rows)} were not read: a setting every file needs.\n  {rows[0]['error']}\n"
        f"  fix: {CONFIG_REASONS[reason]}")
