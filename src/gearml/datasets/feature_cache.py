"""Batch features over a whole dataset, computed once and cached.

* :func:`feature_table`: one row per window (or per recording) of scalar features
  (:func:`gearml.features.scalar.scalar_features`) plus the window's ``recording_id``,
  ``window`` index and the manifest labels: a Parquet table for gradient boosting.
* :func:`baseline_table` (units designs): one row per recording of baseline-relative
  statistics (:func:`gearml.features.baseline.baseline_statistics`) of its pinion and wheel
  TSAs against the mean TSA of its own unit's baseline recordings at the same operating
  point; a baseline recording is compared with the unit's other baseline recordings there.
* :func:`modulation_table` (units designs): one row per monitored recording of the learned
  matched-subspace statistic (:mod:`gearml.features.modulation`) against the same baseline,
  for a subspace fitted on training units' :func:`modulation_coefficient_table`.
* :func:`image_cache`: float32 ``(n_windows, 1, n_freq, n_time)`` spectrogram images in
  one ``.npy`` (memory-mapped on read) with an index table, for the CNN.

Both are keyed by the dataset's content hash and a hash of the feature config and kept
under ``<dataset>/features/<key>/``; a second call with the same inputs reads the cache.
They stream shard by shard (memory bounded by one shard), run shards in parallel on the
executor ``generate`` uses (local worker processes, or a Dask cluster: ``executor=`` as
:class:`~gearml.datasets.executors.ExecutorConfig`; default local with ``n_jobs``), show a
progress bar, and write atomically.

The feature config (the ``features`` group, :class:`gearml.features.config.FeatureConfig`)
may be given as that object, as its mapping (a model card's ``features``, partial mappings
take the defaults) or None (the defaults): each public function resolves it once.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.common.atomic import atomic_save_npy, atomic_write_json, atomic_write_parquet
from gearml.common.config import to_dict
from gearml.datasets.executors import ExecutorConfig, run_tasks
from gearml.datasets.store import Dataset, require_units_design
from gearml.features.baseline import (BASELINE_COLUMNS, baseline_columns, recording_tsas, tsa_baseline,
                                      whitened_difference)
from gearml.features.config import FeatureConfig
from gearml.features.modulation import (COLD_MODULATION_KEYS, MODULATION_KEYS, ModulationSubspace,
                                        cold_modulation_coefficients, cold_modulation_statistics, modulation_basis,
                                        modulation_coefficients, modulation_columns)
from gearml.features.scalar import scalar_features
from gearml.features.spectral import spectrogram_image
from gearml.features.tsa import reference_marks, time_synchronous_average, tsa_residual_image
from gearml.physics.geometry import gear_pair_preset

__all__ = ["BASELINE_COLUMNS", "OPERATING_POINT", "baseline_table", "modulation_coefficient_table",
           "modulation_table", "DEFAULT_FEATURES", "FeatureConfig", "cache_key", "feature_key", "feature_table", "image_cache", "recording_images",
           "recording_scalar_features", "iter_recording_images", "stored_recording_tsas", "window_bounds"]

#: The default ``features`` mapping (:class:`FeatureConfig`'s defaults).
DEFAULT_FEATURES = to_dict(FeatureConfig())
LABEL_COLUMNS = ("recording_id", "fault_type", "grade", "grade_name", "pitted_area_fraction",
                 "speed_rpm", "torque_nm", "snr_db", "replicate", "speed_profile",
                 # units designs only (absent from other manifests)
                 "unit_id", "state", "age")


#: what makes a baseline recording comparable with a recording of its unit
OPERATING_POINT = ("speed_profile", "speed_rpm", "torque_nm")


def _merged(cfg: dict | None) -> dict:
    """A ``features`` mapping with the defaults filled in (its values as given)."""
    out = json.loads(json.dumps(DEFAULT_FEATURES))
    for k, v in (cfg or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k].update(v)
        else:
            out[k] = v
    return out


def _resolve(cfg: FeatureConfig | dict | None) -> tuple[FeatureConfig, dict]:
    """``cfg`` as a :class:`FeatureConfig`, and the full mapping the cache key hashes.

    The mapping of a dict is the dict with the defaults filled in, its values as given (as
    before FeatureConfig, so existing cache keys hold: ``window_s: 2`` keeps hashing ``2``,
    not ``2.0``); that of a FeatureConfig is :meth:`FeatureConfig.to_dict`.
    """
    if isinstance(cfg, FeatureConfig):
        return cfg, cfg.to_dict()
    merged = _merged(cfg)
    return FeatureConfig.from_dict(merged), merged


# Bump when the feature code changes, so caches computed by older code are not reused.
FEATURE_VERSION = 4


def feature_key(dataset: Dataset, cfg: dict, kind: str) -> str:
    """``<kind>-<16 hex>``: the cache folder of features of ``kind`` on ``dataset``, a hash of
    its content hash, ``kind``, the feature settings ``cfg`` (a mapping, hashed as given:
    only the settings that change these features) and :data:`FEATURE_VERSION`."""
    blob = json.dumps({"dataset": dataset.card.get("content_hash"), "kind": kind, "cfg": cfg,
                       "version": FEATURE_VERSION}, sort_keys=True)
    return f"{kind}-{hashlib.sha256(blob.encode()).hexdigest()[:16]}"


def window_bounds(n_samples: int, fs_hz: float, window_s, hop_s) -> list[tuple[int, int]]:
    """Sample ranges of the analysis windows of one recording (drop a partial last one)."""
    if window_s is None:
        return [(0, n_samples)]
    w = int(round(window_s * fs_hz))
    h = int(round((hop_s or window_s) * fs_hz))
    if w < 256 or w > n_samples:
        raise ValueError(f"features.window_s = {window_s!r}: gives {w} samples; need 256 <= "
                         f"window <= recording length ({n_samples} samples)")
    if h < 1:
        raise ValueError(f"features.hop_s = {hop_s!r}: must be positive")
    return [(s, s + w) for s in range(0, n_samples - w + 1, h)]


def _teeth(dataset: Dataset) -> tuple[int, int]:
    pair = gear_pair_preset(dataset.card["gear_pair"]["preset"])
    return pair.pinion.teeth, pair.wheel.teeth


def recording_scalar_features(acc, fs_hz: float, cfg: FeatureConfig | dict | None,
                              teeth: tuple[int, int], *, tach_v=None, rpm=None) -> list[dict]:
    """Scalar features of every analysis window of one recording (``cfg``: the features
    config; its window_s, hop_s and tsa_angle are used).

    Speed from ``tach_v`` (revolution marks) and/or ``rpm`` (per sample or a scalar).
    Arrays may be memory-mapped: only one window at a time is converted and held."""
    feats, _ = _resolve(cfg)
    out = []
    for w, (a, b) in enumerate(window_bounds(len(acc), fs_hz, feats.window_s, feats.hop_s)):
        rw, tw = _window(rpm, a, b), _window(tach_v, a, b)
        values = scalar_features(np.asarray(acc[a:b], float), fs_hz, teeth=teeth[0],
                                 wheel_teeth=teeth[1], tach_v=tw, rpm=rw, tsa_angle=feats.tsa_angle)
        out.append({"window": w, **values})
    return out


def _window(v, a: int, b: int):
    """Samples a:b of a per-sample channel (array, memmap or a streamed channel); a scalar
    (a nominal speed) or None passes through."""
    if v is None or isinstance(v, (int, float, np.floating)):
        return v
    if isinstance(v, np.ndarray) and v.ndim == 0:
        return float(v)
    return np.asarray(v[a:b], float)


def _tsa_images(acc, fs_hz: float, feats: FeatureConfig, bounds, teeth, tach_v, rpm) -> np.ndarray:
    im = feats.image
    if teeth is None or (tach_v is None and rpm is None):
        raise ValueError("image.kind = 'tsa_residual' needs the pinion's teeth and a tach or speed "
                         "channel (the TSA is taken per pinion revolution)")
    out = []
    for a, b in bounds:
        rw, tw = _window(rpm, a, b), _window(tach_v, a, b)
        # a scalar (nominal) speed is integrated over the window's n samples; it is refused
        # as an encoder angle (tsa_angle="speed"), as in the scalar features
        marks, ppr = reference_marks(fs_hz, tach_v=tw, rpm=rw, tsa_angle=feats.tsa_angle, n=b - a)
        if marks.size < 2 * ppr + 1:
            raise ValueError(f"window of {(b - a) / fs_hz:g} s holds fewer than 2 pinion revolutions: "
                             "no TSA image")
        res = time_synchronous_average(np.asarray(acc[a:b], float), fs_hz, rev_times_s=marks,
                                       pulses_per_rev=ppr)
        out.append(tsa_residual_image(res, teeth, n_freq=im.n_freq, n_time=im.n_time,
                                      dynamic_range_db=im.dynamic_range_db))
    return np.stack(out)


def iter_recording_images(acc, fs_hz: float, cfg: FeatureConfig | dict | None, block_windows: int = 256, *,
                          teeth: int | None = None, tach_v=None, rpm=None):
    """CNN images of one recording, ``block_windows`` windows at a time
    ((n, 1, n_freq, n_time) float32 blocks); a memory-mapped ``acc`` is read block by block.

    ``cfg``: the features config. Its ``image.kind``: ``"stft"`` (default) the Kaiser STFT
    spectrogram of the signal; ``"tsa_residual"`` the whitened TSA residual of each window
    (:func:`gearml.features.tsa.tsa_residual_image`), which needs the pinion's ``teeth``
    and ``tach_v`` and/or ``rpm`` (angle reference per its ``tsa_angle``)."""
    feats, _ = _resolve(cfg)
    im = feats.image
    bounds = window_bounds(len(acc), fs_hz, feats.window_s, feats.hop_s)
    for i in range(0, len(bounds), block_windows):
        if im.kind == "tsa_residual":
            yield _tsa_images(acc, fs_hz, feats, bounds[i:i + block_windows], teeth, tach_v, rpm)[:, None]
            continue
        segs = np.stack([np.asarray(acc[a:b], dtype=np.float32) for a, b in bounds[i:i + block_windows]])
        images = spectrogram_image(segs, fs_hz, f_min_hz=im.f_min_hz, f_max_hz=im.f_max_hz,
                                   n_freq=im.n_freq, n_time=im.n_time,
                                   window_len=im.window_len, beta=im.beta,
                                   dynamic_range_db=im.dynamic_range_db, workers=1)
        yield images[:, None].astype(np.float32)


def recording_images(acc, fs_hz: float, cfg: FeatureConfig | dict | None, **kw) -> np.ndarray:
    """(n_windows, 1, n_freq, n_time) float32 CNN images of one recording
    (``kw``: teeth, tach_v, rpm for ``image.kind = 'tsa_residual'``)."""
    return np.concatenate(list(iter_recording_images(acc, fs_hz, _resolve(cfg)[0], **kw)))


def _scalar_shard(root: str, shard: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                  channels: list[str], fs: float) -> list[dict]:
    arr = np.load(Path(root) / shard, mmap_mode="r")
    ia, it = channels.index("acceleration_m_s2"), channels.index("tach_v")
    ir = channels.index("speed_rpm")
    out = []
    for row in rows:
        sig = np.asarray(arr[row["shard_row"]], dtype=float)
        labels = {k: row[k] for k in LABEL_COLUMNS if k in row}
        for values in recording_scalar_features(sig[ia], fs, feats, teeth, tach_v=sig[it], rpm=sig[ir]):
            out.append({**labels, **values})
    return out


def _image_shard(root: str, shard: str, rows: list[dict], feats: FeatureConfig, channels: list[str],
                 fs: float, teeth: tuple[int, int]) -> tuple[np.ndarray, list[dict]]:
    arr = np.load(Path(root) / shard, mmap_mode="r")
    ia, it, ir = (channels.index(c) for c in ("acceleration_m_s2", "tach_v", "speed_rpm"))
    images, index = [], []
    for row in rows:
        sig = arr[row["shard_row"]]
        kw = {}
        if feats.image.kind == "tsa_residual":
            kw = dict(teeth=teeth[0], tach_v=np.asarray(sig[it], float), rpm=np.asarray(sig[ir], float))
        im = recording_images(sig[ia], fs, feats, **kw)
        images.append(im)
        index += [{**{k: row[k] for k in LABEL_COLUMNS if k in row}, "window": w} for w in range(len(im))]
    return np.concatenate(images), index


def stored_recording_tsas(sig, channels: list[str], fs_hz: float, teeth: tuple[int, int], tsa_angle: str):
    """Pinion and wheel TSAs of one stored recording: ``sig`` its (n_channels, n_samples)
    array (``Dataset.signals``) with channel names ``channels`` (acceleration, tach and speed
    read from it), sampled at ``fs_hz``; :func:`gearml.features.baseline.recording_tsas`."""
    acc, tach, rpm = (np.asarray(sig[channels.index(c)], float) for c in ("acceleration_m_s2", "tach_v", "speed_rpm"))
    return recording_tsas(acc, fs_hz, teeth, tach_v=tach, rpm=rpm, tsa_angle=tsa_angle)


def _tsa_reader(root: str, feats: FeatureConfig, teeth: tuple[int, int], channels: list[str], fs: float):
    """``tsa_of(row)``: the (pinion, wheel) TSAs of a stored recording, each computed once and
    each shard memory-mapped once."""
    shards: dict[str, np.ndarray] = {}
    tsas: dict[str, tuple] = {}

    def tsa_of(r):
        if r["recording_id"] not in tsas:
            arr = shards.setdefault(r["shard"], np.load(Path(root) / r["shard"], mmap_mode="r"))
            tsas[r["recording_id"]] = stored_recording_tsas(arr[r["shard_row"]], channels, fs, teeth,
                                                               feats.tsa_angle)
        return tsas[r["recording_id"]]
    return tsa_of


def _unit_compared(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                   channels: list[str], fs: float, score_ids=None):
    """For each recording of one unit (``rows``; only those in ``score_ids`` if given): ``(row,
    tsas, shafts, n_base)`` -- its (pinion, wheel) TSAs, the (pinion, wheel)
    :class:`~gearml.features.baseline.TSABaseline` of the unit's *other* baseline recordings
    at its operating point (None for a shaft none covers) and how many there are. TSAs are
    computed once each, and only for the recordings used."""
    tsa_of = _tsa_reader(root, feats, teeth, channels, fs)

    means: dict[tuple, object] = {}     # one baseline per (shaft, recordings): the states share it
    for r in rows:
        if score_ids is not None and r["recording_id"] not in score_ids:
            continue
        point = tuple(r[k] for k in OPERATING_POINT)
        base = tuple(b for b in rows if b["baseline"] and b["recording_id"] != r["recording_id"]
                     and tuple(b[k] for k in OPERATING_POINT) == point)
        ids = tuple(b["recording_id"] for b in base)
        shafts = []
        for shaft in range(2):
            theirs = [t for t in (tsa_of(b)[shaft] for b in base) if t is not None]
            if theirs and (shaft, ids) not in means:
                means[shaft, ids] = tsa_baseline(theirs)
            shafts.append(means[shaft, ids] if theirs else None)
        yield r, tsa_of(r), shafts, len(base)


def _unit_baseline_rows(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                        channels: list[str], fs: float) -> list[dict]:
    """Baseline-relative statistics of every recording of one unit (``rows``)."""
    return [{"recording_id": r["recording_id"], "n_baseline": n, **baseline_columns(tsas, shafts, teeth)}
            for r, tsas, shafts, n in _unit_compared(root, rows, feats, teeth, channels, fs)]


def _unit_modulation_coefficient_rows(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                                      channels: list[str], fs: float, ids) -> list[dict]:
    """The modulation coefficients (``c0`` .. ``c15``) of the recordings ``ids`` of one unit
    (``rows``) at their labelled tooth, for fitting the subspace (no columns where a
    recording has no usable TSA or baseline)."""
    out = []
    for r, tsas, shafts, _ in _unit_compared(root, rows, feats, teeth, channels, fs, ids):
        row = {"recording_id": r["recording_id"]}
        if tsas[0] is not None and shafts[0] is not None:
            wd = whitened_difference(tsas[0], shafts[0], teeth[0])
            basis = modulation_basis(shafts[0].spectrum, wd.noise, teeth[0], [int(r["faulty_tooth"])])[0]
            row.update({f"c{i}": float(v) for i, v in enumerate(modulation_coefficients(wd.white, basis))})
        out.append(row)
    return out


def _own_tsas(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int], channels: list[str],
              fs: float, ids):
    """``(row, pinion TSA)`` of the recordings ``ids`` of one unit (``rows``), no baseline read."""
    tsa_of = _tsa_reader(root, feats, teeth, channels, fs)
    for r in rows:
        if r["recording_id"] in ids:
            yield r, tsa_of(r)[0]


def _unit_cold_coefficient_rows(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                                channels: list[str], fs: float, ids) -> list[dict]:
    """The cold modulation coefficients (``c0`` .. ``c15``,
    :func:`gearml.features.modulation.cold_modulation_coefficients`) of the recordings ``ids``
    of one unit at their labelled tooth (no columns where the TSA's noise cannot be estimated)."""
    out = []
    for r, tsa in _own_tsas(root, rows, feats, teeth, channels, fs, ids):
        row = {"recording_id": r["recording_id"]}
        c = cold_modulation_coefficients(tsa, teeth[0], int(r["faulty_tooth"])) if tsa is not None else None
        if c is not None:
            row.update({f"c{i}": float(v) for i, v in enumerate(c)})
        out.append(row)
    return out


def _unit_cold_modulation_rows(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                               channels: list[str], fs: float, subspace: dict, ids) -> list[dict]:
    """:data:`COLD_MODULATION_KEYS` of the recordings ``ids`` of one unit, from their own TSAs."""
    sub = ModulationSubspace.from_dict(subspace)
    return [{"recording_id": r["recording_id"], **cold_modulation_statistics(tsa, teeth[0], sub)}
            for r, tsa in _own_tsas(root, rows, feats, teeth, channels, fs, ids)]


def _unit_modulation_rows(root: str, rows: list[dict], feats: FeatureConfig, teeth: tuple[int, int],
                          channels: list[str], fs: float, subspace: dict, ids) -> list[dict]:
    """The matched-subspace statistics (:data:`MODULATION_KEYS`) of the recordings ``ids`` of
    one unit (``rows``)."""
    sub = ModulationSubspace.from_dict(subspace)
    return [{"recording_id": r["recording_id"], **modulation_columns(tsas[0], shafts[0], teeth[0], sub)}
            for r, tsas, shafts, _ in _unit_compared(root, rows, feats, teeth, channels, fs, ids)]


def _map_shards(fn, jobs, executor: ExecutorConfig, desc: str, progress: bool):
    """``fn(*job)`` for every job on ``executor`` (:func:`gearml.datasets.executors.run_tasks`),
    in job order, with a progress bar."""
    from tqdm.auto import tqdm
    with tqdm(total=len(jobs), desc=desc, unit="shard", disable=not progress) as bar:
        return run_tasks(fn, jobs, executor, lambda i, _: bar.update())


def _executor(n_jobs, executor: ExecutorConfig | None) -> ExecutorConfig:
    """The executor of a feature call: ``executor`` if given, else local with ``n_jobs``."""
    return ExecutorConfig(kind="local", n_jobs=n_jobs) if executor is None else executor


def _jobs(dataset: Dataset):
    for shard, rows in dataset.manifest.groupby("shard", sort=True):
        yield shard, rows.sort_values("shard_row").to_dict("records")


def _keyed(feats: FeatureConfig, kind: str) -> tuple[str, ...]:
    """The settings that change the features of ``kind`` (the ones its cache key hashes)."""
    if kind == "scalar":
        return ("window_s", "hop_s", "tsa_angle")
    # STFT images do not use the TSA angle reference: leave it out of their key, so a
    # tsa_angle change does not recompute identical images
    return ("window_s", "hop_s", "image") + (("tsa_angle",) if feats.image.kind != "stft" else ())


def cache_key(dataset: Dataset, cfg: FeatureConfig | dict | None, kind: str) -> str:
    """The cache folder (under ``<dataset>/features/``) of the ``kind`` (``"scalar"`` or
    ``"image"``) features of ``dataset`` with the features config ``cfg``."""
    return _cache_key(dataset, *_resolve(cfg), kind)


def _cache_key(dataset: Dataset, feats: FeatureConfig, settings: dict, kind: str) -> str:
    return feature_key(dataset, {k: settings[k] for k in _keyed(feats, kind)}, kind)


def feature_table(dataset: Dataset, cfg: FeatureConfig | dict | None = None, n_jobs: int | None = -1,
                  progress: bool = True, executor: ExecutorConfig | None = None) -> pd.DataFrame:
    """Scalar features per window (cached under ``<dataset>/features/``; ``cfg``: the
    features config, a :class:`FeatureConfig` or its mapping, None for the defaults)."""
    feats, settings = _resolve(cfg)
    path = dataset.root / "features" / _cache_key(dataset, feats, settings, "scalar") / "scalar.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    teeth, channels, fs = _teeth(dataset), list(dataset.channels), dataset.fs_hz
    jobs = [(str(dataset.root), shard, rows, feats, teeth, channels, fs) for shard, rows in _jobs(dataset)]
    parts = _map_shards(_scalar_shard, jobs, _executor(n_jobs, executor), "scalar features", progress)
    table = pd.DataFrame([r for part in parts for r in part])
    atomic_write_parquet(path, table)
    atomic_write_json(path.with_name("feature_config.json"), {"kind": "scalar", "config": settings})
    return table


def baseline_table(dataset: Dataset, cfg: FeatureConfig | dict | None = None, n_jobs: int | None = -1,
                   progress: bool = True, executor: ExecutorConfig | None = None) -> pd.DataFrame:
    """Baseline-relative statistics per recording of a units design (cached; ``cfg`` as in
    :func:`feature_table`, its ``tsa_angle`` is used): columns ``recording_id``,
    ``n_baseline`` (baseline recordings compared with) and :data:`BASELINE_COLUMNS`.

    Only the recording's own unit's recordings with ``baseline`` true at the same
    :data:`OPERATING_POINT` are used, never a later state: a model given these columns sees
    the unit's healthy start and the recording itself, nothing else.
    """
    man = require_units_design(dataset, "baseline-relative features")
    feats, settings = _resolve(cfg)
    key = feature_key(dataset, {"tsa_angle": settings["tsa_angle"]}, "baseline")
    path = dataset.root / "features" / key / "baseline.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    teeth, channels, fs = _teeth(dataset), list(dataset.channels), dataset.fs_hz
    cols = ["recording_id", "shard", "shard_row", "baseline", *OPERATING_POINT]
    jobs = [(str(dataset.root), g[cols].to_dict("records"), feats, teeth, channels, fs)
            for _, g in man.groupby("unit_id", sort=True)]
    parts = _map_shards(_unit_baseline_rows, jobs, _executor(n_jobs, executor), "baseline-relative features", progress)
    table = pd.DataFrame([r for part in parts for r in part])
    atomic_write_parquet(path, table)
    atomic_write_json(path.with_name("feature_config.json"), {"kind": "baseline", "config": settings})
    return table


def _unit_jobs(dataset: Dataset, man: pd.DataFrame, feats: FeatureConfig, *extra) -> list[tuple]:
    cols = ["recording_id", "shard", "shard_row", "baseline", "faulty_tooth", *OPERATING_POINT]
    teeth, channels, fs = _teeth(dataset), list(dataset.channels), dataset.fs_hz
    return [(str(dataset.root), g[cols].to_dict("records"), feats, teeth, channels, fs, *extra)
            for _, g in man.groupby("unit_id", sort=True)]


def modulation_coefficient_table(dataset: Dataset, recording_ids, cfg: FeatureConfig | dict | None = None,
                                 n_jobs: int | None = -1, progress: bool = True,
                                 executor: ExecutorConfig | None = None, cold: bool = False) -> pd.DataFrame:
    """The modulation coefficients (:func:`gearml.features.modulation.modulation_coefficients`,
    columns ``c0`` .. ``c15``) of the pitted recordings ``recording_ids`` of a units design at
    their labelled ``faulty_tooth``, each against its unit's baseline at its operating point
    (``cold``: of each recording's own TSA residual, no baseline:
    :func:`~gearml.features.modulation.cold_modulation_coefficients`): what
    :meth:`~gearml.features.modulation.ModulationSubspace.fit` learns from (cached, keyed also
    by the recordings asked for)."""
    man = require_units_design(dataset, "modulation coefficients")
    ids = set(recording_ids)
    sel = man[man.recording_id.isin(ids)]
    if sel.empty:
        return pd.DataFrame(columns=["recording_id"])
    bad = sel[sel.faulty_tooth.astype(int) < 0]
    if not bad.empty:
        raise ValueError(f"dataset {dataset.root}: recording {bad.recording_id.iloc[0]!r} has faulty_tooth "
                         f"{int(bad.faulty_tooth.iloc[0])}: modulation coefficients need a pitted tooth")
    feats, settings = _resolve(cfg)
    asked = hashlib.sha256("\n".join(sorted(ids)).encode()).hexdigest()[:16]
    key = feature_key(dataset, {"tsa_angle": settings["tsa_angle"], "recordings": asked, **({"cold": True} if cold else {})},
                      "modulation_fit")
    path = dataset.root / "features" / key / "modulation_fit.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    units = man[man.unit_id.isin(set(sel.unit_id))]
    jobs = _unit_jobs(dataset, units, feats, ids)
    parts = _map_shards(_unit_cold_coefficient_rows if cold else _unit_modulation_coefficient_rows, jobs,
                        _executor(n_jobs, executor), "modulation coefficients", progress)
    table = pd.DataFrame([r for part in parts for r in part])
    atomic_write_parquet(path, table)
    atomic_write_json(path.with_name("feature_config.json"),
                      {"kind": "modulation_fit", "config": settings, "cold": cold, "recordings": sorted(ids)})
    return table


def modulation_table(dataset: Dataset, subspace: ModulationSubspace, cfg: FeatureConfig | dict | None = None,
                     n_jobs: int | None = -1, progress: bool = True,
                     executor: ExecutorConfig | None = None, cold: bool = False) -> pd.DataFrame:
    """The learned matched-subspace statistics (:data:`MODULATION_KEYS`) of every monitored
    recording of a units design against its own unit's baseline at its operating point, as
    :func:`baseline_table` compares (``cold``: only :data:`COLD_MODULATION_KEYS`, from each
    recording's own TSA, no baseline read); cached, keyed also by the ``subspace``."""
    man = require_units_design(dataset, "modulation statistics")
    feats, settings = _resolve(cfg)
    # the columns are in the key: a cache written before a statistic was added is not read for it
    columns = COLD_MODULATION_KEYS if cold else MODULATION_KEYS
    key = feature_key(dataset, {"tsa_angle": settings["tsa_angle"], "subspace": subspace.to_dict(),
                                "columns": list(columns)}, "modulation")
    path = dataset.root / "features" / key / "modulation.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    ids = set(man.recording_id[~man.baseline.astype(bool)])
    jobs = _unit_jobs(dataset, man, feats, subspace.to_dict(), ids)
    parts = _map_shards(_unit_cold_modulation_rows if cold else _unit_modulation_rows, jobs,
                        _executor(n_jobs, executor), "modulation statistics", progress)
    table = pd.DataFrame([r for part in parts for r in part], columns=["recording_id", *columns])
    atomic_write_parquet(path, table)
    atomic_write_json(path.with_name("feature_config.json"),
                      {"kind": "modulation", "config": settings, "subspace": subspace.to_dict()})
    return table


def image_cache(dataset: Dataset, cfg: FeatureConfig | dict | None = None, n_jobs: int | None = -1,
                progress: bool = True, executor: ExecutorConfig | None = None) -> tuple[np.ndarray, pd.DataFrame]:
    """Spectrogram images (memory-mapped float32) and their index table, cached (``cfg``
    as in :func:`feature_table`)."""
    feats, settings = _resolve(cfg)
    folder = dataset.root / "features" / _cache_key(dataset, feats, settings, "image")
    img_path, idx_path = folder / "images.npy", folder / "index.parquet"
    if img_path.is_file() and idx_path.is_file():
        return np.load(img_path, mmap_mode="r"), pd.read_parquet(idx_path)
    channels, fs = list(dataset.channels), dataset.fs_hz
    jobs = [(str(dataset.root), shard, rows, feats, channels, fs, _teeth(dataset))
            for shard, rows in _jobs(dataset)]
    parts = _map_shards(_image_shard, jobs, _executor(n_jobs, executor), "CNN images", progress)
    images = np.concatenate([p[0] for p in parts])
    index = pd.DataFrame([r for p in parts for r in p[1]])
    atomic_save_npy(img_path, images)
    atomic_write_parquet(idx_path, index)
    atomic_write_json(folder / "feature_config.json", {"kind": "image", "config": settings})
    return np.load(img_path, mmap_mode="r"), index
