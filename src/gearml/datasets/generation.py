"""Generate a labelled dataset of simulated recordings (the job of ``python -m gearml.generate``).

Configured by ``conf/generate/``. The design is expanded and
validated before anything is simulated; shards are simulated in parallel (local
processes or Dask) and each is written atomically, so a killed run resumes where it
stopped and gives the same content hash as an uninterrupted one.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.common.atomic import atomic_save_npy, atomic_write_json, atomic_write_parquet
from gearml.datasets.executors import ExecutorConfig, run_tasks
from gearml.datasets.store import CHANNELS, content_hash, shard_name
from gearml.datasets.design import (ConfigError, DynamicsConfig, GenerateConfig,
                                    as_dynamics_config, build_design, spec_input,
                                    spec_pair_and_dynamics)
from gearml import __version__
from gearml.plots.dataset import plot_dataset_overview
from gearml.signals.simulate import simulate_batch

log = logging.getLogger("gearml.datasets.generation")


# --- work ------------------------------------------------------------------------------

def simulate_shard(specs: list[dict], dynamics: DynamicsConfig | dict,
                   out_path: str | None = None) -> np.ndarray | dict:
    """Simulate the recordings of one shard; write it atomically if ``out_path`` is given.

    ``dynamics``: the dataset's :class:`DynamicsConfig` (or the group as a plain dict).
    Returns a small summary when writing (so workers ship no signals back), else the array.
    With gear errors, the simulated labels (``separation_fraction`` per row) go to a sidecar
    ``<shard>.json`` written just before the shard (:func:`shard_labels`), so a resumed run
    has them for every shard it finds.
    """
    dynamics = as_dynamics_config(dynamics)
    pair, params = spec_pair_and_dynamics(specs[0]["gear_pair"], dynamics)
    items = [spec_input(s, pair, params) for s in specs]
    recs = simulate_batch(items, specs[0]["duration_s"], specs[0]["fs_hz"],
                          method=dynamics.method, step_s=dynamics.step_s)
    arr = np.stack([r.as_array(CHANNELS) for r in recs])
    if out_path is None:
        return arr
    if any(it.deviations is not None for it in items):
        atomic_write_json(_labels_path(Path(out_path)),
                          {k: [r.metadata.get(k, float("nan")) for r in recs] for k in SIMULATED_LABELS})
    atomic_save_npy(Path(out_path), arr)
    return {"path": out_path, "n": len(specs)}


#: labels only the simulation knows (gear-error datasets): manifest columns from the sidecars
SIMULATED_LABELS = ("separation_fraction",)


def _labels_path(shard: Path) -> Path:
    return shard.with_suffix(".json")


def shard_labels(root: Path, manifest: pd.DataFrame) -> pd.DataFrame:
    """The manifest with the :data:`SIMULATED_LABELS` columns from each shard's sidecar
    (NaN for a shard without one)."""
    out = manifest.copy()
    for k in SIMULATED_LABELS:
        out[k] = np.nan
    for name, rows in out.groupby("shard", sort=True):
        path = _labels_path(root / name)
        if path.is_file():
            labels = json.loads(path.read_text())
            for k in SIMULATED_LABELS:
                out.loc[rows.index, k] = np.asarray(labels[k], dtype=float)[rows["shard_row"].to_numpy()]
    return out


def _worker_init() -> None:
    # one process per core: keep each process single-threaded
    import numba
    numba.set_num_threads(1)


# --- bookkeeping -----------------------------------------------------------------------

def _config_hash(raw: dict, errors_enabled: bool) -> str:
    """The hash of a config as resolved (``raw``: the plain dict the card records), less the
    settings that do not change the data, and less ``errors`` unless ``errors_enabled``
    (``errors: none`` is the model of the datasets made before the group existed: they still
    match). It hashes the record, not the typed config: the numbers as written and no
    defaults added."""
    import hashlib
    keep = {k: v for k, v in raw.items() if k not in ("executor", "overwrite", "plots", "hydra")}
    if not errors_enabled:
        keep.pop("errors", None)
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _versions() -> dict:
    import numba
    import scipy
    return {"gearml": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__, "pandas": pd.__version__}


def _manifest(specs: list[dict], shard_size: int) -> pd.DataFrame:
    rows = []
    for s in specs:
        row = {k: v for k, v in s.items() if k != "pits"}
        row["pits_json"] = json.dumps(s["pits"])
        row["shard"] = shard_name(s["index"] // shard_size)
        row["shard_row"] = s["index"] % shard_size
        rows.append(row)
    df = pd.DataFrame(rows)
    df["snr_db"] = df["snr_db"].astype(float)
    return df


def _run(todo, ex: ExecutorConfig, progress) -> None:
    run_tasks(simulate_shard, todo, ex, lambda i, _: progress(len(todo[i][0])),
              preload=["gearml.signals.simulate", "gearml.datasets.design"], initializer=_worker_init)


def generate(cfg: dict, show_progress: bool = True) -> dict:
    """Build (or resume, or confirm) the dataset described by ``cfg`` (a resolved generate
    config as a plain dict, with the runtime key ``_cwd`` where the command ran); returns
    the card."""
    raw = {k: v for k, v in cfg.items() if not k.startswith("_")}   # the record the card keeps
    cwd = cfg.get("_cwd", os.getcwd())
    return _generate(GenerateConfig.from_dict(raw), raw, cwd, show_progress)   # checks everything first


def _generate(cfg: GenerateConfig, raw: dict, cwd: str, show_progress: bool) -> dict:
    """:func:`generate` on the typed ``cfg``; ``raw`` is its resolved dict, which the design
    file and the card record (and the config hash hashes) as it was given."""
    pair, specs = build_design(cfg)
    if cfg.output_dir is None:
        raise ConfigError("output_dir = None: required setting is missing")
    out = Path(cfg.output_dir).expanduser()
    if not out.is_absolute():
        out = Path(cwd) / out
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output_dir = {str(out)!r}: exists and is a file, not a folder")
    chash = _config_hash(raw, cfg.errors.enabled)
    design_path = out / "design.json"
    if out.exists() and any(out.iterdir()):
        if cfg.overwrite:
            if not design_path.is_file():
                raise ConfigError(f"output_dir = {str(out)!r}: not a gearml dataset (no design.json); "
                                  "refusing to delete it with overwrite=true")
            shutil.rmtree(out)
        elif not design_path.is_file():
            raise ConfigError(f"output_dir = {str(out)!r}: exists, is not empty and is not a gearml "
                              "dataset; choose another name or data_root")
        else:
            old = json.loads(design_path.read_text())
            if old.get("config_hash") != chash:
                raise ConfigError(f"output_dir = {str(out)!r}: holds a dataset made from a different "
                                  f"config (hash {old.get('config_hash')} != {chash}); use "
                                  "overwrite=true or another name")
            card_path = out / "dataset.json"
            if card_path.is_file():
                card = json.loads(card_path.read_text())
                print(f"dataset {out} is already complete ({card['n_recordings']} recordings, "
                      f"hash {card['content_hash'][:16]}); nothing to do (overwrite=true regenerates)")
                return card
    out.mkdir(parents=True, exist_ok=True)
    for stale in list(out.glob(".*.tmp")) + list(out.glob("shards/.*.tmp")):
        stale.unlink()  # temp files of a killed run; never visible as shards
    atomic_write_json(design_path, {"config": raw, "config_hash": chash,
                                    "n_recordings": len(specs)})

    shard_size = int(cfg.shard_size)
    n_shards = (len(specs) + shard_size - 1) // shard_size
    todo = [(specs[i * shard_size:(i + 1) * shard_size], cfg.dynamics, str(out / shard_name(i)))
            for i in range(n_shards) if not (out / shard_name(i)).is_file()]
    done = n_shards - len(todo)
    n_todo = sum(len(t[0]) for t in todo)
    if done:
        print(f"resuming {out}: {done}/{n_shards} shards already written, {n_todo} recordings to go")
    t0 = time.perf_counter()
    from tqdm.auto import tqdm
    with tqdm(total=len(specs), initial=len(specs) - n_todo, unit="rec", desc="simulating",
              disable=not show_progress, dynamic_ncols=True) as bar:
        if todo:
            _run(todo, cfg.executor, bar.update)
    elapsed = time.perf_counter() - t0

    manifest = _manifest(specs, shard_size)
    if cfg.errors.enabled:
        manifest = shard_labels(out, manifest)
    atomic_write_parquet(out / "manifest.parquet", manifest)
    chash_content = content_hash(out, specs, n_shards)
    counts = manifest.groupby(["fault_type", "grade_name"]).size()
    card = {
        "name": cfg.name,
        "n_recordings": len(specs),
        "n_shards": n_shards,
        "channels": list(CHANNELS),
        "fs_hz": float(cfg.sensor.fs_hz),
        "duration_s": float(cfg.sensor.duration_s),
        "dtype": "float32",
        "counts": {f"{ft}/{g}": int(n) for (ft, g), n in counts.items()},
        "content_hash": chash_content,
        "config_hash": chash,
        "config": raw,
        "gear_pair": {"preset": pair.name, "source": pair.source},
        "versions": _versions(),
        "git_commit": _git_commit(),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "simulation_wall_s": round(elapsed, 3),
    }
    if cfg.plots:
        plot_dataset_overview(out, out / "overview.png")
    atomic_write_json(out / "dataset.json", card)
    rate = n_todo / elapsed if elapsed > 0 and n_todo else float("nan")
    print(f"wrote {out}: {len(specs)} recordings in {n_shards} shards; simulated {n_todo} in "
          f"{elapsed:.1f} s ({rate:.1f} rec/s, {rate * card['duration_s']:.1f} signal-s/s); "
          f"content hash {chash_content[:16]}")
    return card
