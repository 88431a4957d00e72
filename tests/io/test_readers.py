"""gearml.io.readers: the one snapshot of a file, format dispatch, batches, the
SpectraQuest set (real data, by path) and the simulator's form."""

from __future__ import annotations

import gzip
import os
from pathlib import Path

import numpy as np
import pytest

from gearml.io import readers
from gearml.io.readers import (
    RawRecording,
    RecordingReadError,
    iter_recordings,
    read_recording,
    to_recording,
)
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.signals.simulate import simulate_recording
from recording_files import COS, N, SINE, csv_text, fails, good_csv, write


# --------------------------------------------------------------------------------------
# The snapshot: what is hashed is what is parsed
# --------------------------------------------------------------------------------------

def test_permission_denied(tmp_path, monkeypatch):
    p = good_csv(tmp_path)

    def deny(path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(readers, "open_binary", deny)
    fails("permission", p, "Permission denied")


def test_file_growing_while_read(tmp_path, monkeypatch):
    p = good_csv(tmp_path)
    real = readers.read_all

    def appending(fh, limit):
        with open(p, "ab") as g:  # the DAQ writes another row mid-read
            g.write(b"0.1,0.2\n")
        return real(fh, limit)

    monkeypatch.setattr(readers, "read_all", appending)
    err = fails("changed_while_reading", p, "still being written")
    assert err.details["before"][0] == len(csv_text({"a1": SINE, "a2": COS}))


def test_file_rewritten_same_size_while_read(tmp_path, monkeypatch):
    p = good_csv(tmp_path)
    real = readers.read_all

    def touching(fh, limit):
        st = p.stat()
        os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))
        return real(fh, limit)

    monkeypatch.setattr(readers, "read_all", touching)
    fails("changed_while_reading", p, "mtime")


def test_max_bytes(tmp_path):
    p = good_csv(tmp_path)
    size = p.stat().st_size
    fails("too_large", p, str(size), f"max_bytes={size - 1}", max_bytes=size - 1)
    assert read_recording(p, max_bytes=size).n_samples == N
    g = write(tmp_path / "rec.csv.gz", gzip.compress(p.read_bytes()))
    fails("too_large", g, "decompresses", max_bytes=g.stat().st_size + 10)


# --------------------------------------------------------------------------------------
# Formats
# --------------------------------------------------------------------------------------

def test_unknown_extension(tmp_path):
    fails("unknown_extension", write(tmp_path / "rec.xyz", "1,2\n"), "'.xyz'")


@pytest.mark.parametrize("name", ["rec.mat", "rec.tdms", "rec.npy", "rec.npz", "rec.parquet",
                                  "rec.wav"])
def test_corrupt_containers(tmp_path, name):
    p = write(tmp_path / name, b"this is not a recording \x00\x01\x02" * 20)
    err = fails("corrupt", p)
    assert isinstance(err.value, bytes) and repr(err.value)[:12] in str(err)  # offending bytes


def test_unexpected_reader_failure_is_wrapped(tmp_path, monkeypatch):
    np.save(tmp_path / "rec.npy", SINE)

    def broken(path, data, opts):
        raise KeyError("bug")

    monkeypatch.setitem(readers.READERS, "npy", broken)
    err = fails("unexpected", tmp_path / "rec.npy", "KeyError")
    assert isinstance(err.__cause__, KeyError)


def test_raw_recording_guards_its_invariants():
    with pytest.raises(ValueError):
        RawRecording(Path("x"), {"a": np.zeros(3), "b": np.zeros(4)})
    with pytest.raises(ValueError):
        RawRecording(Path("x"), {"a": np.zeros(3, dtype=np.float32)})
    rec = RawRecording(Path("x"), {"a": np.arange(4.0)}, fs_hz=2.0)
    assert rec.duration_s == 2.0 and rec.to_array().shape == (1, 4)


# --------------------------------------------------------------------------------------
# Batches
# --------------------------------------------------------------------------------------

def make_batch(tmp_path: Path) -> Path:
    root = tmp_path / "batch"
    (root / "rig_a").mkdir(parents=True)
    (root / "rig_b").mkdir()
    (root / ".cache").mkdir()
    good_csv(root, "good.csv")
    np.save(root / "rig_a" / "run1.npy", SINE)
    np.save(root / "rig_b" / "run1.npy", COS)
    write(root / "bad.csv", csv_text({"a1": SINE}).replace(repr(float(SINE[3])), "x!", 1))
    write(root / "notes.md", "# notes\n")
    write(root / ".DS_Store", b"\x00")
    np.save(root / ".cache" / "hidden.npy", SINE)
    return root


def test_iter_recordings_folder_yields_errors_and_flags_duplicates(tmp_path):
    root = make_batch(tmp_path)
    got = {p.relative_to(root).as_posix(): r for p, r in iter_recordings(root)}
    assert sorted(got) == ["bad.csv", "good.csv", "notes.md", "rig_a/run1.npy", "rig_b/run1.npy"]
    assert got["bad.csv"].reason == "non_numeric" and "'x!'" in str(got["bad.csv"])
    assert got["notes.md"].reason == "unknown_extension"
    assert isinstance(got["good.csv"], RawRecording)
    assert "duplicate_name" not in got["good.csv"].metadata
    for name, other in (("rig_a/run1.npy", "rig_b"), ("rig_b/run1.npy", "rig_a")):
        md = got[name].metadata
        assert md["duplicate_name"] is True and other in md["duplicate_paths"][0]
    np.testing.assert_array_equal(got["rig_b/run1.npy"].channels["ch0"], COS)


def test_iter_recordings_glob_and_list(tmp_path):
    root = make_batch(tmp_path)
    names = [p.name for p, _ in iter_recordings(str(root / "**" / "*.npy"))]
    assert names == ["run1.npy", "run1.npy"]  # hidden folder's file: glob skips it too
    out = list(iter_recordings([root / "good.csv", root / "missing.csv", root / "rig_a"],
                               channels=[0]))
    assert [p.name for p, _ in out] == ["good.csv", "missing.csv", "run1.npy"]
    assert out[1][1].reason == "missing_path"  # a missing list entry is yielded, not raised
    assert out[0][1].channel_names == ["a1"]


def test_iter_recordings_flags_duplicate_names_on_errors_too(tmp_path):
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        write(tmp_path / sub / "X.csv", csv_text({"a1": SINE}).replace(repr(float(SINE[9])), "zz"))
    got = list(iter_recordings(tmp_path))
    assert [r.reason for _, r in got] == ["non_numeric", "non_numeric"]
    assert all(r.details["duplicate_name"] is True for _, r in got)


def test_iter_recordings_top_level_problems_raise(tmp_path):
    with pytest.raises(RecordingReadError) as info:
        iter_recordings(tmp_path / "nowhere")
    assert info.value.reason == "missing_path" and "nowhere" in str(info.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingReadError) as info:
        iter_recordings(tmp_path / "empty")
    assert info.value.reason == "empty_folder" and "empty" in str(info.value)
    with pytest.raises(RecordingReadError) as info:
        iter_recordings(str(tmp_path / "*.tdms"))
    assert info.value.reason == "empty_folder" and "*.tdms" in str(info.value)


# --------------------------------------------------------------------------------------
# The simulator's form
# --------------------------------------------------------------------------------------

def test_to_recording_gives_the_simulated_form(tmp_path):
    """A simulated recording written to CSV and read back comes out in the simulator's
    form: the same channel names, samples and rate, with the file's provenance."""
    import pandas as pd

    run_up = SpeedProfile.ramp(300.0, 360.0, duration_s=0.3)     # a varying speed channel (a constant one is refused)
    sim = simulate_recording(gear_pair_preset("seed_19_48"), speed=run_up, duration_s=0.3, snr_db=20, seed=0)
    path = tmp_path / "rec.csv"
    pd.DataFrame({"acc": sim.signals["acceleration_m_s2"], "tach": sim.signals["tach_v"],
                  "rpm": sim.signals["speed_rpm"]}).to_csv(path, index=False, float_format="%.17g")
    raw = read_recording(path, fs_hz=sim.fs_hz)
    rec = to_recording(raw, "acc", tach=1, speed="rpm")
    assert set(rec.signals) == set(sim.signals) and rec.fs_hz == sim.fs_hz
    for k in sim.signals:
        np.testing.assert_allclose(rec.signals[k], sim.signals[k], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.as_array(), sim.as_array())
    assert rec.metadata["channel"] == "acc" and rec.metadata["tach_channel"] == "tach"
    assert rec.metadata["file"] == str(path) and rec.metadata["sha256"] == raw.metadata["sha256"]
    nominal = to_recording(raw, 0, speed_rpm=300.0)
    assert set(nominal.signals) == {"acceleration_m_s2", "speed_rpm"}
    assert np.all(nominal.signals["speed_rpm"] == 300.0) and nominal.metadata["speed_channel"] == "nominal"
    with pytest.raises(RecordingReadError, match=r"tach = 'tacho'.*\['acc', 'tach', 'rpm'\]") as e:
        to_recording(raw, "acc", tach="tacho")
    assert e.value.reason == "unknown_channel"
    with pytest.raises(RecordingReadError, match="acceleration = 5") as e:
        to_recording(raw, 5)
    assert e.value.reason == "channel_count"
    with pytest.raises(RecordingReadError, match="no sampling rate") as e:
        to_recording(read_recording(path), "acc")
    assert e.value.reason == "missing_fs"


# --------------------------------------------------------------------------------------
# The odd files of issue #16 that got no named reason
# --------------------------------------------------------------------------------------

def test_a_wav_with_zero_frames_is_an_empty_file(tmp_path):
    from scipy.io import wavfile
    from recording_files import reasons
    p = tmp_path / "zero.wav"
    wavfile.write(p, 10_000, np.zeros((0, 2), np.int16))
    fails("empty_file", p, "no frames")
    assert reasons(p)[:2] == ("empty_file", "empty_file")


@pytest.mark.parametrize("n", [40_000, 70])
def test_a_signal_written_as_one_row_is_named_with_a_transpose_hint(tmp_path, n):
    """One line of 40,000 values (longer than the 64 KiB sniffed head) used to be "ragged"
    against its own cut copy; a row of more values than channels is a transposed signal."""
    from recording_files import reasons
    p = write(tmp_path / "row.csv", ",".join(repr(float(v)) for v in np.sin(np.arange(n))) + "\n")
    fails("bad_shape", p, f"of {n} values", "transpose")
    assert reasons(p)[:2] == ("bad_shape", "bad_shape")


def test_a_header_longer_than_the_sniffed_head_is_read(tmp_path):
    """60 channels named with 1,500 characters each: the first line alone exceeds the 64 KiB
    sniffed head, and the file is still read whole and streamed alike."""
    from recording_files import same
    cols = {("c%02d" % i) * 500: SINE * (i + 1) for i in range(60)}
    p = write(tmp_path / "wide.csv", csv_text(cols))
    assert len(p.read_bytes().split(b"\n", 1)[0]) > 64 * 1024
    rec, _ = same(p)
    assert rec.n_samples == N and len(rec.channels) == 60
    np.testing.assert_allclose(rec.channels["c59" * 500], SINE * 60)
