"""gearml.datasets.store: atomic writes, the content hash, and the memory-mapped reader."""

import hashlib
import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest

from gearml.common.atomic import atomic_save_npy, atomic_write_json, atomic_write_parquet
from gearml.datasets.store import CHANNELS, Dataset, content_hash, open_dataset, open_units_dataset, shard_name


def _fake_dataset(root, shards=((2, 3, 64), (1, 3, 64)), card=None, seed=0):
    """A dataset folder as gearml.generate lays it out, with random float32 shards and the
    manifest rows in shuffled order."""
    rng = np.random.default_rng(seed)
    arrays, rows = [], []
    for i, shape in enumerate(shards):
        a = rng.standard_normal(shape).astype(np.float32)
        atomic_save_npy(root / shard_name(i), a)
        arrays.append(a)
        rows += [{"recording_id": f"s{i}r{j}", "shard": shard_name(i), "shard_row": j, "fs_hz": 10_000.0}
                 for j in range(shape[0])]
    manifest = pd.DataFrame(rows).sample(frac=1.0, random_state=seed).reset_index(drop=True)
    atomic_write_parquet(root / "manifest.parquet", manifest)
    specs = [{"recording_id": r["recording_id"], "seed": k} for k, r in enumerate(rows)]
    atomic_write_json(root / "dataset.json", {"content_hash": content_hash(root, specs, len(shards)),
                                              **(card or {})})
    return arrays, manifest, specs


def test_content_hash_is_the_specs_and_shard_bytes_only(tmp_path):
    a = tmp_path / "a"
    arrays, manifest, specs = _fake_dataset(a)
    h = content_hash(a, specs, 2)
    # what it is: sha256 of the canonical JSON of the specs, then every shard's bytes in order
    ref = hashlib.sha256(json.dumps(specs, sort_keys=True, separators=(",", ":")).encode())
    for i in range(2):
        ref.update((a / shard_name(i)).read_bytes())
    assert h == ref.hexdigest()
    # not timestamps, the folder's place, the manifest's writer or the specs' key order
    os.utime(a / shard_name(0), ns=(1, 1))
    b = tmp_path / "elsewhere" / "b"
    shutil.copytree(a, b)
    atomic_write_parquet(b / "manifest.parquet", manifest.iloc[::-1])
    reordered = [dict(reversed(list(s.items()))) for s in specs]
    assert content_hash(a, specs, 2) == content_hash(b, reordered, 2) == h
    # one changed byte of a shard, one changed spec, or a shard left out changes it
    raw = bytearray((b / shard_name(1)).read_bytes())
    raw[-1] ^= 0x01
    (b / shard_name(1)).write_bytes(bytes(raw))
    assert content_hash(b, specs, 2) != h
    assert content_hash(a, [{**specs[0], "seed": 99}, *specs[1:]], 2) != h
    assert content_hash(a, specs, 1) != h
    with pytest.raises(FileNotFoundError):
        content_hash(a, specs, 3)


def test_open_dataset_reads_memory_mapped_shards_in_manifest_order(tmp_path):
    arrays, manifest, _ = _fake_dataset(tmp_path, card={"channels": ["acc", "tach", "rpm"]})
    ds = open_dataset(tmp_path)
    assert isinstance(ds, Dataset) and len(ds) == 3 and ds.fs_hz == 10_000.0
    assert ds.channels == ("acc", "tach", "rpm")
    pd.testing.assert_frame_equal(ds.manifest, manifest)
    for i, row in enumerate(manifest.itertuples()):
        x = ds.signals(i)
        assert isinstance(x, np.memmap)                                    # not loaded
        assert x.dtype == np.float32 and x.shape == (3, 64)
        np.testing.assert_array_equal(x, arrays[int(row.shard[-10:-4])][row.shard_row])
        np.testing.assert_array_equal(ds.channel(i, "tach"), x[1])
    with pytest.raises(ValueError):
        ds.channel(0, "acceleration_m_s2")                                 # not one of its channels
    seen = []
    for rows, arr in ds.iter_shards():
        assert isinstance(arr, np.memmap) and arr.shape[0] == len(rows)
        assert list(rows.shard_row) == list(range(len(rows))) and rows.shard.nunique() == 1
        np.testing.assert_array_equal(arr, arrays[len(seen)])
        seen.append(rows.shard.iloc[0])
    assert seen == [shard_name(0), shard_name(1)]
    # a card without channels: the simulator's three
    atomic_write_json(tmp_path / "dataset.json", {"content_hash": "x"})
    assert open_dataset(tmp_path).channels == CHANNELS


def test_open_units_dataset_names_the_dataset_and_the_missing_column(tmp_path):
    """A dataset without units (no unit_id, then no baseline column) is refused with its
    folder, the column and what needs it; one with both opens."""
    _fake_dataset(tmp_path)
    with pytest.raises(ValueError, match=rf"dataset {tmp_path}: manifest has no column 'unit_id': grading"):
        open_units_dataset(tmp_path, "grading")
    man = pd.read_parquet(tmp_path / "manifest.parquet").assign(unit_id=0)
    atomic_write_parquet(tmp_path / "manifest.parquet", man)
    with pytest.raises(ValueError, match="no column 'baseline'"):
        open_units_dataset(tmp_path)
    atomic_write_parquet(tmp_path / "manifest.parquet", man.assign(baseline=False))
    assert len(open_units_dataset(tmp_path)) == len(man)


def test_open_dataset_names_a_missing_or_incomplete_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"missing: does not exist; run python -m gearml.generate"):
        open_dataset(tmp_path / "missing")
    (tmp_path / "half" / "shards").mkdir(parents=True)
    with pytest.raises(FileNotFoundError, match=r"half: is incomplete \(no dataset.json\)"):
        open_dataset(tmp_path / "half")
    (tmp_path / "half" / "dataset.json").write_text('{"content_hash": ')   # cut short
    with pytest.raises(ValueError):
        open_dataset(tmp_path / "half")
    (tmp_path / "half" / "dataset.json").write_text("{}")                 # no manifest
    with pytest.raises(FileNotFoundError):
        open_dataset(tmp_path / "half")


def test_generated_dataset_hash_is_recomputed_from_its_card(ci_root):
    """The config a dataset card records rebuilds the design whose hash the card holds."""
    from gearml.datasets.design import build_design
    ds = open_dataset(ci_root / "datasets" / "ci")
    _, specs = build_design(ds.card["config"])
    n_shards = ds.manifest.shard.nunique()
    assert content_hash(ds.root, specs, n_shards) == ds.card["content_hash"]
    assert isinstance(ds.signals(len(ds) - 1), np.memmap)
