"""Batch features over a generated dataset: windows, cache reuse, labels kept; the features
config as a FeatureConfig, and the cache keys it gives (those of before it)."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from gearml._app import compose_config, config_groups
from gearml.common.config import to_dict
from gearml.datasets.store import open_dataset
from gearml.datasets.feature_cache import (DEFAULT_FEATURES, cache_key, feature_table, image_cache,
                                           recording_images, recording_scalar_features, window_bounds)
from gearml.datasets.generation import generate
from gearml.features.config import FeatureConfig, FeatureConfigError, ImageConfig


@pytest.fixture(scope="module")
def ci_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("feat")
    cfg = compose_config("generate", ["experiment=ci", f"data_root={root}", "sensor.duration_s=1.0"])
    generate(cfg, show_progress=False)
    return open_dataset(root / "datasets" / "ci")


def test_window_bounds():
    assert window_bounds(10_000, 10_000.0, None, None) == [(0, 10_000)]
    assert window_bounds(10_000, 10_000.0, 0.4, None) == [(0, 4000), (4000, 8000)]
    assert window_bounds(10_000, 10_000.0, 0.4, 0.3) == [(0, 4000), (3000, 7000), (6000, 10000)]
    with pytest.raises(ValueError, match="features.window_s = 2.0"):
        window_bounds(10_000, 10_000.0, 2.0, None)


def test_feature_table_windows_labels_and_cache(ci_dataset):
    t = feature_table(ci_dataset, {"window_s": 0.5}, n_jobs=1, progress=False)
    assert len(t) == 2 * len(ci_dataset)                  # two windows per 1 s recording
    assert set(t.window) == {0, 1}
    assert t.groupby("recording_id").size().eq(2).all()
    for col in ("fault_type", "grade", "speed_rpm", "torque_nm", "time_rms", "tsa_fm4"):
        assert col in t.columns
    # the labels come from the manifest, row for row
    m = ci_dataset.manifest.set_index("recording_id")
    assert (t.grade.to_numpy() == m.loc[t.recording_id, "grade"].to_numpy()).all()
    # the RMS of each window is that of the stored samples
    x = np.asarray(ci_dataset.channel(0), float)
    row = t[(t.recording_id == ci_dataset.manifest.recording_id.iloc[0]) & (t.window == 1)].iloc[0]
    assert row.time_rms == pytest.approx(np.sqrt(np.mean(x[5000:10000] ** 2)), rel=1e-5)
    folders = list((ci_dataset.root / "features").iterdir())
    t2 = feature_table(ci_dataset, {"window_s": 0.5}, n_jobs=1, progress=False)
    assert t2.equals(t) and list((ci_dataset.root / "features").iterdir()) == folders
    # another config is another cache entry
    t3 = feature_table(ci_dataset, {"window_s": 1.0}, n_jobs=1, progress=False)
    assert len(t3) == len(ci_dataset)
    assert len(list((ci_dataset.root / "features").iterdir())) == len(folders) + 1
    # every option that changes a value is part of the key: the TSA angle reference too
    t4 = feature_table(ci_dataset, {"window_s": 1.0, "tsa_angle": "speed"}, n_jobs=1, progress=False)
    assert len(list((ci_dataset.root / "features").iterdir())) == len(folders) + 2
    assert not np.allclose(t4.tsa_sector_z_max, t3.tsa_sector_z_max)


def test_image_cache_shape_and_parallel_equals_serial(ci_dataset):
    cfg = {"window_s": 0.5, "image": {"n_freq": 32, "n_time": 16}}
    images, index = image_cache(ci_dataset, cfg, n_jobs=1, progress=False)
    assert images.shape == (2 * len(ci_dataset), 1, 32, 16) and images.dtype == np.float32
    assert isinstance(images, np.memmap)
    assert list(index.columns[:2]) == ["recording_id", "fault_type"] and "window" in index
    import shutil
    shutil.rmtree(ci_dataset.root / "features")
    again, _ = image_cache(ci_dataset, cfg, n_jobs=2, progress=False)
    np.testing.assert_array_equal(np.asarray(again), np.asarray(images))
    # STFT images ignore the TSA angle reference: one cache entry for both; TSA images don't
    image_cache(ci_dataset, {**cfg, "tsa_angle": "speed"}, n_jobs=1, progress=False)
    assert len(list((ci_dataset.root / "features").iterdir())) == 1
    tsa = {"window_s": None, "image": {"kind": "tsa_residual", "n_freq": 32, "n_time": 38}}
    image_cache(ci_dataset, {**tsa, "tsa_angle": "speed"}, n_jobs=1, progress=False)
    image_cache(ci_dataset, {**tsa, "tsa_angle": "tach"}, n_jobs=1, progress=False)
    assert len(list((ci_dataset.root / "features").iterdir())) == 3


def test_tsa_residual_images_need_a_speed_reference_and_find_the_pit():
    from gearml.datasets.feature_cache import _merged, recording_images
    from gearml.physics.faults import random_pitted_tooth
    from gearml.physics.geometry import gear_pair_preset
    from gearml.signals.simulate import simulate_recording
    pair = gear_pair_preset("seed_19_48")
    cfg = _merged({"tsa_angle": "speed", "image": {"kind": "tsa_residual", "n_freq": 32, "n_time": 38}})
    ims = {}
    for name, faults in (("healthy", []), ("pitted", [random_pitted_tooth(pair, 0.3, 0.6e-3, 0.3e-3,
                                                                            seed=1, tooth=7)])):
        rec = simulate_recording(pair, faults, speed_rpm=500.0, torque_nm=8.0, duration_s=2.0,
                                 snr_db=20.0, seed=3)
        s = rec.signals
        ims[name] = recording_images(s["acceleration_m_s2"], rec.fs_hz, cfg, teeth=19,
                                     tach_v=s["tach_v"], rpm=s["speed_rpm"])
    assert ims["healthy"].shape == (1, 1, 32, 38)
    assert ims["pitted"].max() > ims["healthy"].max() + 3.0
    with pytest.raises(ValueError, match="tach or speed"):
        recording_images(np.ones(20_000), 1e4, cfg)
    with pytest.raises(ValueError, match="image.kind"):
        recording_images(np.ones(20_000), 1e4, _merged({"image": {"kind": "wavelet"}}))


# --- the features config: typed, and the cache keys it gives ------------------------------

# a dataset as feature_key sees it: its content hash
STUB = SimpleNamespace(card={"content_hash": "0123456789abcdef"})


@pytest.mark.parametrize("overrides", [[f"features={o}"] for o in config_groups("train")["features"]]
                         + [[f"experiment={e}"] for e in config_groups("train")["experiment"]])
def test_every_features_option_converts_without_loss(compose, overrides):
    raw = compose("train", overrides)["features"]
    feats = FeatureConfig.from_dict(raw)
    assert to_dict(feats) == raw and feats.to_dict() == raw
    assert isinstance(feats.image, ImageConfig)
    # a dict and its FeatureConfig are one cache entry
    for kind in ("scalar", "image"):
        assert cache_key(STUB, raw, kind) == cache_key(STUB, feats, kind)


def test_defaults_are_the_default_yaml(compose):
    assert DEFAULT_FEATURES == compose("train")["features"] == FeatureConfig().to_dict()
    partial = FeatureConfig.from_dict({"window_s": 0.5, "image": {"n_freq": 32}})
    assert partial == FeatureConfig(window_s=0.5, image=ImageConfig(n_freq=32))


@pytest.mark.parametrize("cfg, scalar, image", [
    # computed by the code before FeatureConfig: existing feature caches stay valid
    (None, "scalar-2d73a3b971a1570c", "image-1fec4a244d4b1c1e"),
    ({"window_s": 0.5}, "scalar-7633959d0ad8693c", "image-9075eca41806aadb"),
    ({"window_s": 2}, "scalar-5fc384c0c8692288", "image-f372916c256db93f"),      # an int stays an int
    ({"tsa_angle": "speed", "image": {"kind": "tsa_residual", "dynamic_range_db": 40.0}},
     "scalar-79ee75f28e0097c6", "image-820a685290cd98e8"),
    ({"image": {"n_freq": 32, "n_time": 32}}, "scalar-2d73a3b971a1570c", "image-f064298b792a6f24"),
])
def test_cache_keys_are_those_of_before(cfg, scalar, image):
    assert (cache_key(STUB, cfg, "scalar"), cache_key(STUB, cfg, "image")) == (scalar, image)
    typed = FeatureConfig.from_dict(cfg or {})
    if cfg != {"window_s": 2}:       # 2 as a FeatureConfig is 2.0: another (equally valid) key
        assert (cache_key(STUB, typed, "scalar"), cache_key(STUB, typed, "image")) == (scalar, image)


def test_the_cache_folder_is_the_cache_key(ci_dataset):
    feature_table(ci_dataset, {"window_s": 0.5}, n_jobs=1, progress=False)
    assert (ci_dataset.root / "features" / cache_key(ci_dataset, {"window_s": 0.5}, "scalar")
            / "scalar.parquet").is_file()


def test_mistyped_features_key_names_the_closest():
    with pytest.raises(FeatureConfigError,
                       match=r"^features\.windows_s = 1: unknown setting \(did you mean 'window_s'\?\)"):
        feature_table(STUB, {"windows_s": 1})
    with pytest.raises(FeatureConfigError,
                       match=r"^features\.image\.nfreq = 32: unknown setting \(did you mean 'n_freq'\?\)"):
        image_cache(STUB, {"image": {"nfreq": 32}})


@pytest.mark.parametrize("cfg, message", [
    ({"window_s": "long"}, r"^features\.window_s = 'long': must be a number"),
    ({"tsa_angle": "encoder"}, r"^features\.tsa_angle = 'encoder': must be one of \['tach', 'speed'\]"),
    ({"image": {"n_freq": 32.5}}, r"^features\.image\.n_freq = 32\.5: must be an integer"),
    ({"image": None}, r"^features\.image = None: must be a mapping"),
])
def test_wrong_typed_features_value_names_field_and_value(cfg, message):
    with pytest.raises(FeatureConfigError, match=message):
        cache_key(STUB, cfg, "scalar")


def test_dict_and_typed_config_compute_the_same_features():
    rng = np.random.default_rng(0)
    acc = rng.normal(size=20_000)
    t = np.arange(acc.size) / 1e4
    tach = (np.sin(2 * np.pi * 5.0 * t) > 0.99).astype(float)
    raw = {"window_s": 1.0, "image": {"n_freq": 16, "n_time": 8}}
    feats = FeatureConfig.from_dict(raw)
    a = recording_scalar_features(acc, 1e4, raw, (19, 48), tach_v=tach, rpm=300.0)
    b = recording_scalar_features(acc, 1e4, feats, (19, 48), tach_v=tach, rpm=300.0)
    assert len(a) == 2 and pd.DataFrame(a).equals(pd.DataFrame(b))     # NaN where no TSA
    np.testing.assert_array_equal(recording_images(acc, 1e4, raw), recording_images(acc, 1e4, feats))


def _rewrite(ds, recording_id, rng):
    """Replace one recording's acceleration in its shard with new noise (in a copy)."""
    row = ds.manifest.set_index("recording_id").loc[recording_id]
    arr = np.load(ds.root / row.shard)
    ia = list(ds.channels).index("acceleration_m_s2")
    arr[row.shard_row, ia] = rng.normal(0.0, 50.0, arr.shape[-1]).astype(arr.dtype)
    np.save(ds.root / row.shard, arr)


def test_baseline_features_see_only_the_units_own_baseline(ci_units_root, tmp_path):
    """Changing a later state's recording changes no other recording's baseline-relative
    features; changing a baseline recording changes only its own unit's."""
    import shutil
    from gearml.datasets.feature_cache import BASELINE_COLUMNS, baseline_table
    from gearml.datasets.store import open_dataset
    src = ci_units_root / "datasets" / "ci_units"
    ref = baseline_table(open_dataset(src), {"tsa_angle": "speed"}, n_jobs=1, progress=False)
    man = open_dataset(src).manifest
    assert list(ref.columns) == ["recording_id", "n_baseline", *BASELINE_COLUMNS]
    assert (ref.set_index("recording_id").n_baseline == man.set_index("recording_id").n_baseline).all()
    rng = np.random.default_rng(0)
    later = man[(man.unit_id == "u0001") & (man.state == man.state.max())].recording_id.iloc[0]
    first = man[(man.unit_id == "u0002") & man.baseline].recording_id.iloc[0]
    for changed, affected in ((later, {later}), (first, set(man.recording_id[man.unit_id == "u0002"]))):
        copy = tmp_path / f"ds_{changed}"
        shutil.copytree(src, copy, ignore=shutil.ignore_patterns("features"))
        ds = open_dataset(copy)
        _rewrite(ds, changed, rng)
        new = baseline_table(ds, {"tsa_angle": "speed"}, n_jobs=1, progress=False).set_index("recording_id")
        old = ref.set_index("recording_id")
        moved = {r for r in old.index if not np.allclose(old.loc[r, list(BASELINE_COLUMNS)].astype(float),
                                                           new.loc[r, list(BASELINE_COLUMNS)].astype(float),
                                                           equal_nan=True)}
        assert moved and moved <= affected, (changed, moved - affected)


def test_baseline_features_need_a_units_design(ci_dataset):
    from gearml.datasets.feature_cache import baseline_table
    with pytest.raises(ValueError, match="manifest has no column 'unit_id'.*design=units"):
        baseline_table(ci_dataset, None, n_jobs=1, progress=False)


@pytest.mark.slow   # a Dask LocalCluster starts in a few seconds
def test_dask_local_cluster_gives_the_same_features(ci_units_root, tmp_path):
    """Feature extraction for training on the executor generate uses: a Dask LocalCluster
    gives the scalar and baseline-relative tables of the local worker processes exactly."""
    import shutil
    from gearml.datasets.executors import ExecutorConfig
    from gearml.datasets.feature_cache import baseline_table, feature_table
    from gearml.datasets.store import open_dataset
    tables = {}
    for kind, ex in (("local", ExecutorConfig(kind="local", n_jobs=2)),
                     ("dask", ExecutorConfig(kind="dask", n_workers=2))):
        copy = tmp_path / kind
        shutil.copytree(ci_units_root / "datasets" / "ci_units", copy, ignore=shutil.ignore_patterns("features"))
        ds = open_dataset(copy)
        tables[kind] = (feature_table(ds, {"tsa_angle": "speed"}, progress=False, executor=ex),
                        baseline_table(ds, {"tsa_angle": "speed"}, progress=False, executor=ex))
    for a, b in zip(tables["local"], tables["dask"]):
        pd.testing.assert_frame_equal(a, b)
