"""python -m gearml.predict on a folder of good and bad recordings."""

import gzip
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearml._app import compose_config
from gearml.datasets.store import open_dataset
from predict_setup import _cfg

REPO = Path(__file__).resolve().parents[2]


def test_every_file_gets_a_row_and_bad_files_a_reason(trained, capsys):
    from gearml.inference.predict import predict
    root, res, folder = trained
    out = root / "pred.parquet"
    code = predict(_cfg(root, res, folder, out))
    assert code == 1                                   # some files failed
    t = pd.read_parquet(out).set_index(pd.read_parquet(out).file.map(lambda p: Path(p).relative_to(folder).as_posix()))
    assert len(t) == len(list(p for p in folder.rglob("*") if p.is_file()))
    ok = t[t.status == "ok"]
    assert set(ok.index) == {"rec0.csv", "rec1.csv", "rec2.csv", "rec3.npz", "sub/rec1.csv"}
    assert ok.p_faulty.between(0, 1).all() and ok.grade.notna().all()
    # area estimate from the grade probabilities (ci grades: healthy [0, 0], severe [0.18, 0.26])
    p_sev = ok["p_grade_severe"]
    np.testing.assert_allclose(ok.pitted_area_fraction, p_sev * 0.22, rtol=1e-9)
    assert (ok.pitted_area_fraction_std >= 0).all()
    assert (ok.speed_source == "tach").all() and (ok.model_version == "1").all()
    assert ok.loc["rec3.npz", "fs_source"] != "config"     # the NPZ carries its own rate
    reasons = t.error_reason.to_dict()
    assert reasons["empty.csv"] == "empty_file"
    assert reasons["text.csv"] == "non_numeric" and "abc" in t.loc["text.csv", "error"]
    assert reasons["nan.npy"] == "non_finite"
    assert reasons["constant.csv"] == "constant"
    assert reasons["short.csv"] == "too_short"
    assert reasons["notes.xyz"] == "unknown_extension"
    assert reasons["trunc.csv.gz"] == "truncated_gzip"
    for f, row in t[t.status == "error"].iterrows():
        assert Path(f).name in row.error
    said = capsys.readouterr().out
    assert "7 failed" in said and "faulty" in said


def test_rerun_resumes_and_overwrite_recomputes(trained, capsys):
    from gearml.inference.predict import predict
    root, res, folder = trained
    out = root / "pred2.csv"
    predict(_cfg(root, res, folder, out))
    first = pd.read_csv(out)
    capsys.readouterr()
    predict(_cfg(root, res, folder, out))
    assert "(5 already done)" in capsys.readouterr().out
    again = pd.read_csv(out)
    pd.testing.assert_frame_equal(first.sort_values("file").reset_index(drop=True),
                                  again.sort_values("file").reset_index(drop=True))
    predict(_cfg(root, res, folder, out, overwrite=True))
    assert "(0 already done)" in capsys.readouterr().out


def test_rate_and_speed_problems(trained):
    from gearml.inference.predict import predict
    root, res, folder = trained
    one = root / "one"
    one.mkdir(exist_ok=True)
    shutil.copy(folder / "rec0.csv", one / "rec0.csv")
    out = root / "pred3.parquet"
    # an 8 kHz rate is refused unless resampling is allowed
    assert predict(_cfg(root, res, one, out, fs_hz=8_000.0, overwrite=True)) == 1
    assert pd.read_parquet(out).error_reason.iloc[0] == "fs_mismatch"
    code = predict(_cfg(root, res, one, out, fs_hz=8_000.0, resample=True, overwrite=True))
    assert code == 0, pd.read_parquet(out).error.iloc[0]
    assert bool(pd.read_parquet(out).resampled.iloc[0])
    # no tach: needs a nominal speed
    no_tach = dict(acceleration=0, tach=None, speed=None)
    assert predict(_cfg(root, res, one, out, channels=no_tach, overwrite=True)) == 1
    assert pd.read_parquet(out).error_reason.iloc[0] == "missing_speed"
    assert predict(_cfg(root, res, one, out, channels=no_tach, speed_rpm=300.0, overwrite=True)) == 0
    assert pd.read_parquet(out).speed_source.iloc[0] == "config"


@pytest.mark.slow   # three command runs (each imports torch and MLflow)
def test_usage_errors_exit_2(trained, tmp_path):
    root, res, folder = trained
    r = subprocess.run([sys.executable, "-m", "gearml.predict", f"input={tmp_path / 'missing'}",
                        f"tracking_uri={res['tracking_uri']}", "model_uri=models:/gearml-detector@candidate"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "missing" in r.stderr
    r = subprocess.run([sys.executable, "-m", "gearml.predict", f"input={folder}",
                        f"tracking_uri={res['tracking_uri']}", "model_uri=models:/nope@champion"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "nope" in r.stderr
    h = subprocess.run([sys.executable, "-m", "gearml.predict", "--help"], capture_output=True,
                       text=True, cwd=REPO, timeout=120)
    assert h.returncode == 0 and "Exit codes" in h.stdout


@pytest.mark.slow
@pytest.mark.parametrize("executor", [{"kind": "local", "n_jobs": 2},
                                      {"kind": "dask", "address": None, "n_workers": 2}])
def test_parallel_executors_give_the_same_rows(trained, executor):
    from gearml.inference.predict import predict
    root, res, folder = trained
    serial = root / f"serial_{executor['kind']}.parquet"
    par = root / f"par_{executor['kind']}.parquet"
    predict(_cfg(root, res, folder, serial, overwrite=True, chunk_files=3))
    predict(_cfg(root, res, folder, par, overwrite=True, chunk_files=3, executor=executor))
    a, b = pd.read_parquet(serial), pd.read_parquet(par)
    assert list(a.file) == list(b.file)
    pd.testing.assert_frame_equal(a.drop(columns=["error"]), b.drop(columns=["error"]))


def test_optional_plot_per_recording(trained):
    from PIL import Image
    from gearml.inference.predict import predict
    root, res, folder = trained
    out = root / "pred_plots.parquet"
    assert predict(_cfg(root, res, [str(folder / "rec0.csv")], out, overwrite=True, plots=True)) == 0
    png = root / "pred_plots_plots" / "rec0.png"
    assert png.is_file() and Image.open(png).size[0] > 100


_HWM_WRAPPER = """
import atexit, runpy, sys
out = sys.argv.pop(1)
def dump():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            open(out, "w").write(line.split()[1])
atexit.register(dump)
runpy.run_module("gearml.predict", run_name="__main__", alter_sys=True)
"""


def _cli_rss(args, tmp: Path) -> tuple[int, float]:
    """(exit code, peak resident memory in MiB) of a predict run in a fresh process. The
    peak is the new program's own VmHWM (ru_maxrss would include the forking parent)."""
    hwm = tmp / "hwm.txt"
    r = subprocess.run([sys.executable, "-c", _HWM_WRAPPER, str(hwm), *args], cwd=REPO,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600)
    return r.returncode, int(hwm.read_text()) / 1024.0


def test_streamed_files_give_the_rows_of_files_read_whole(trained):
    """large_file_bytes=1 streams every file: the same verdicts, reasons and figures as
    reading each file whole (boosting models, computed block of windows by block)."""
    from gearml.inference.predict import predict
    root, res, folder = trained
    whole, streamed = root / "whole.parquet", root / "streamed.parquet"
    assert predict(_cfg(root, res, folder, whole, overwrite=True, large_file_bytes=0)) == 1
    assert predict(_cfg(root, res, folder, streamed, overwrite=True, large_file_bytes=1)) == 1
    a, b = (pd.read_parquet(f).set_index("file") for f in (whole, streamed))
    assert list(a.index) == list(b.index)
    assert (a.status == b.status).all() and (a.error_reason == b.error_reason).all(), \
        b[a.error_reason != b.error_reason][["error_reason", "error"]]
    ok = a.status == "ok"
    for col in ("p_faulty", "p_grade_severe", "speed_rpm", "fs_hz", "n_windows"):
        np.testing.assert_allclose(b.loc[ok, col].astype(float), a.loc[ok, col].astype(float), rtol=1e-9)
    assert (a.loc[ok, "sha256"] == b.loc[ok, "sha256"]).all()
    assert (a.loc[ok, "fs_source"] == b.loc[ok, "fs_source"]).all()
    for f, row in b[~ok].iterrows():
        assert Path(f).name in row.error


def test_streamed_speed_channel_resampling_and_many_feature_blocks(trained, monkeypatch):
    """A per-sample speed channel, an 8 kHz file resampled to the model's 10 kHz and
    feature blocks much shorter than the recording: streamed rows equal whole-file rows."""
    import gearml.inference.predict as gp
    import gearml.inference.recordings as recordings
    root, res, folder = trained
    x = open_dataset(root / "datasets" / "ci").signals(1)   # acceleration, tach, speed_rpm
    d = root / "speed"
    d.mkdir(exist_ok=True)
    pd.DataFrame({"accel": np.tile(x[0], 8), "rpm": np.tile(x[2], 8)}).to_csv(d / "speed.csv", index=False)
    from scipy.signal import resample_poly
    pd.DataFrame({"accel": resample_poly(np.tile(x[0], 8), 4, 5), "tach": resample_poly(np.tile(x[1], 8), 4, 5)}
                 ).to_csv(d / "slow.csv", index=False)
    monkeypatch.setattr(recordings, "_STREAM_BLOCK_SAMPLES", 12_000)   # 2 windows of 0.5 s per block
    runs = {}
    for name, kw in {"speed": dict(channels={"acceleration": 0, "tach": None, "speed": 1}),
                     "slow": dict(fs_hz=8_000.0, resample=True)}.items():
        for limit in (0, 1):
            out = root / f"{name}_{limit}.parquet"
            code = gp.predict(_cfg(root, res, [str(d / f"{name}.csv")], out, overwrite=True,
                                   large_file_bytes=limit, **kw))
            runs[name, limit] = pd.read_parquet(out).iloc[0]
            assert code == 0, runs[name, limit].error
    for name in ("speed", "slow"):
        a, b = runs[name, 0], runs[name, 1]
        assert a.n_windows == b.n_windows == 8
        assert b.p_faulty == pytest.approx(a.p_faulty, rel=1e-6)
        assert b.speed_rpm == pytest.approx(a.speed_rpm, rel=1e-9)
    assert runs["speed", 1].speed_source == "speed_channel" and runs["slow", 1].resampled


@pytest.fixture(scope="module")
def cnn(trained):
    """A windowed CNN detector and the peak RSS of predict on a small (24 MB) file: 300
    windows, so its CNN batches (256 windows) are as large as the big files' and the
    difference in peak memory is what reading the file costs."""
    from gearml.training.run import train
    root, res, folder = trained
    cfg = compose_config("train", [
        "experiment=train_ci", f"data_root={root}", "model=cnn", "model.epochs=2",
        f"logger.tracking_uri={res['tracking_uri']}", "logger.register=false"])
    cfg["_cwd"] = str(root)
    run = train(cfg)
    common = [f"model_uri=runs:/{run['run_id']}/detector", f"tracking_uri={res['tracking_uri']}",
              "channels.acceleration=0", "channels.tach=1", "fs_hz=10000", "executor.n_jobs=1",
              "progress=false", "overwrite=true", "large_file_bytes=1000000"]
    x = np.asarray(open_dataset(root / "datasets" / "ci").signals(0)[:2], float)
    small = root / "small"
    small.mkdir(exist_ok=True)
    np.save(small / "rec.npy", np.tile(x, 300).T.copy())
    code, rss = _cli_rss(common + [f"input={small}", f"output={root / 'small.parquet'}"], root)
    assert code == 0
    return common, x, rss


def _write_big(x: np.ndarray, fmt: str, folder: Path, reps: int) -> Path:
    """``x`` (2, n) tiled ``reps`` times into one file of the given format."""
    folder.mkdir(exist_ok=True)
    p = folder / f"rec.{fmt}"
    if fmt == "npy":
        np.save(p, np.tile(x, reps).T.copy())
    elif fmt == "csv.gz":   # the text of one tile, repeated: pandas would take minutes here
        tile = pd.DataFrame({"accel": x[0], "tach": x[1]}).to_csv(index=False, header=False).encode()
        with gzip.open(p, "wb", compresslevel=1) as f:
            f.write(b"accel,tach\n")
            for _ in range(reps):
                f.write(tile)
    elif fmt == "wav":   # a 12-channel 16-bit rig recording; predict uses channels 0 and 1
        from scipy.io import wavfile
        pcm = np.round(x / np.abs(x).max(axis=1, keepdims=True) * 32000).astype(np.int16)
        wavfile.write(p, 10_000, np.tile(np.concatenate([pcm] * 6), reps).T.copy())
    return p


# (format, tiles of 5000 samples = windows, MiB the streamed run may add to the small
# run's peak, MiB reading the file whole must add at least). Measured (2-core machine):
# npy 400 MB +52 streamed / +910 whole; csv.gz 42 MB (92 MB of text) +25 / +425;
# wav 150 MB (12 channels, 16 bit) +45 / +577. Other formats: benchmarks/bench_streaming.py.
_BIG = [("npy", 5000, 100, 600), ("csv.gz", 800, 100, 300), ("wav", 1250, 100, 400)]


@pytest.mark.slow
@pytest.mark.parametrize("fmt,reps,limit_mib,whole_min_mib", _BIG, ids=[b[0] for b in _BIG])
def test_large_file_is_streamed_with_bounded_memory(trained, cnn, fmt, reps, limit_mib, whole_min_mib):
    root, res, folder = trained
    common, x, rss_small = cnn
    big = _write_big(x, fmt, root / f"big_{fmt}", reps)
    size_mb = big.stat().st_size / 1e6
    spool = root / f"spool_{fmt}"
    spool.mkdir(exist_ok=True)
    code_b, rss_big = _cli_rss(common + [f"input={big}", f"output={root / f'big_{fmt}.parquet'}",
                                         f"spool_dir={spool}"], root)
    code_r, rss_read = _cli_rss(common + [f"input={big}", f"output={root / f'read_{fmt}.parquet'}",
                                          "large_file_bytes=0"], root)
    assert code_b == code_r == 0
    out = pd.read_parquet(root / f"big_{fmt}.parquet")
    assert out.status.iloc[0] == "ok" and out.n_windows.iloc[0] == reps
    whole = pd.read_parquet(root / f"read_{fmt}.parquet")
    assert whole.p_faulty.iloc[0] == pytest.approx(out.p_faulty.iloc[0], rel=1e-5)
    print(f"{fmt} {size_mb:.0f} MB: peak RSS MiB small {rss_small:.0f}, streamed {rss_big:.0f} "
          f"(+{rss_big - rss_small:.0f}), read whole {rss_read:.0f} (+{rss_read - rss_small:.0f})")
    assert rss_big - rss_small < limit_mib, (rss_small, rss_big, rss_read)
    assert rss_read - rss_small > whole_min_mib, (rss_small, rss_big, rss_read)
    assert list(spool.iterdir()) == [], "the spool was not deleted"


def test_predict_manifest_entries_are_matched_by_path_when_names_repeat(trained):
    """Published layouts repeat file names across folders (PHM 2023: one
    V<rpm>_<torque>N_<rep>.txt per level): each file gets its own manifest row."""
    from gearml.io.public import main as write_manifest
    from gearml.inference.predict import predict
    root, res, folder = trained
    ds = open_dataset(root / "datasets" / "ci")
    layout = root / "phm_same_names"
    for level, i in ((0, 0), (3, 1)):
        d = layout / f"Pitting_degradation_level_{level}"
        d.mkdir(parents=True)
        x = ds.signals(i)
        # same name in both folders; the speed in the name differs per folder below
        np.savetxt(d / "V300_200N_1.txt", np.column_stack([x[0], x[0], x[0], x[1]]), fmt="%.6g")
    man_path = root / "phm_same_names.csv"
    assert write_manifest(["phm2023", str(layout), str(man_path)]) == 0
    man = pd.read_csv(man_path)
    man.loc[man.file.str.contains("level_3"), "speed_rpm"] = 500.0
    man["fs_hz"] = 10_000.0                  # these copies are at the model's rate
    man.to_csv(man_path, index=False)
    out = root / "pred_same_names.parquet"
    predict(_cfg(root, res, str(layout), out, manifest=str(man_path), fs_hz=None,
                 channels={"acceleration": 0, "tach": None, "speed": None}))
    t = pd.read_parquet(out)
    t["level"] = t.file.str.extract(r"level_(\d)")[0].astype(int)
    t = t.set_index("level")
    assert (t.status == "ok").all(), t.error.tolist()
    assert t.loc[0, "speed_rpm"] == 300.0 and t.loc[3, "speed_rpm"] == 500.0
    assert (t.speed_source == "manifest").all()



def test_a_missing_champion_says_how_to_promote_and_the_command_works(trained, store_copy, monkeypatch):
    """@champion is what nothing creates until someone promotes: the error lists the aliases
    and versions there are and gives the promote command, which then makes it resolve."""
    import shlex
    from gearml.inference.predict import PredictConfigError, predict
    from gearml.registry import main as registry
    root, res, folder = trained
    out = root / "champion.parquet"
    cfg = _cfg(root, res, [str(folder / "rec0.csv")], out, overwrite=True, tracking_uri=store_copy,
               model_uri="models:/gearml-detector@champion", grader_uri=None)
    with pytest.raises(PredictConfigError) as e:
        predict(cfg)
    msg = str(e.value)
    assert "@candidate -> v1" in msg and "model_uri=models:/gearml-detector/1" in msg
    line = next(ln.strip() for ln in msg.splitlines() if "gearml.registry promote" in ln)
    env, _, _, _, *args = shlex.split(line)      # MLFLOW_TRACKING_URI=... python -m gearml.registry ...
    assert env == f"MLFLOW_TRACKING_URI={store_copy}" and args[:2] == ["promote", "gearml-detector"]
    monkeypatch.setenv("MLFLOW_TRACKING_URI", store_copy)
    assert registry(args) == 0
    assert predict(cfg) == 0 and pd.read_parquet(out).model_version.iloc[0] == "1"
    with pytest.raises(PredictConfigError, match=r"no registered model 'gearml-detectr'.*registered: "
                                                 r"gearml-detector, gearml-grader"):
        predict({**cfg, "model_uri": "models:/gearml-detectr@champion"})


def test_a_setting_every_file_lacks_stops_after_the_first_files(trained, capsys):
    """Five CSVs without a rate and no fs_hz: one message after three files, the key that
    fixes it, no output; when the first files are fine the rest are read as usual."""
    from gearml.inference.predict import PredictConfigError, predict
    root, res, folder = trained
    d = root / "no_rate"
    d.mkdir(exist_ok=True)
    for i in range(5):
        shutil.copy(folder / "rec0.csv", d / f"r{i}.csv")
    out = root / "no_rate.parquet"
    with pytest.raises(PredictConfigError, match=r"first 3 of 5 files all fail with missing_fs.*"
                                                 r"the other 2 were not read(.|\n)*fix: .*fs_hz=10000"):
        predict(_cfg(root, res, d, out, fs_hz=None, overwrite=True))
    assert not out.exists()
    no_tach = dict(acceleration=0, tach=None, speed=None)
    with pytest.raises(PredictConfigError, match=r"missing_speed(.|\n)*channels.tach=1.*speed_rpm=300"):
        predict(_cfg(root, res, d, out, channels=no_tach, overwrite=True))
    # mixed: the NPZ carries its rate, so not every file lacks one -- every file gets a row
    shutil.copy(folder / "rec3.npz", d / "a.npz")
    capsys.readouterr()
    assert predict(_cfg(root, res, d, out, fs_hz=None, overwrite=True)) == 1
    t = pd.read_parquet(out)
    assert len(t) == 6 and (t.status == "ok").sum() == 1 and set(t.error_reason) == {"", "missing_fs"}
    said = capsys.readouterr().out
    assert "5 x missing_fs" in said and "... and 2 more" in said   # 3 messages shown, the rest counted


def test_rows_warn_outside_the_training_range_and_without_mesh_lines(trained):
    """The session's detector was trained on 300 rpm, 8 N m, 10 kHz recordings: white noise,
    a stated 1800 rpm and an 8 kHz file get their warnings (and are still scored); a
    training-like recording gets none; fs_hz is the file's rate, model_fs_hz the model's."""
    from scipy.signal import resample_poly
    from gearml.inference.predict import predict
    from gearml.inference.recordings import WARNINGS
    root, res, folder = trained
    ds = open_dataset(root / "datasets" / "ci")
    i300 = int(np.flatnonzero(ds.manifest.speed_rpm.to_numpy() == 300.0)[0])
    x = np.asarray(ds.signals(i300)[0], float)
    d = root / "warn"
    d.mkdir(exist_ok=True)
    np.save(d / "sim.npy", x)
    np.save(d / "noise.npy", np.random.default_rng(0).normal(size=4 * x.size))
    np.savez(d / "slow.npz", accel=resample_poly(np.tile(x, 2), 4, 5), fs_hz=8_000.0)
    no_tach = dict(acceleration=0, tach=None, speed=None)
    out = root / "warn.parquet"
    man = root / "warn_manifest.csv"
    pd.DataFrame({"file": ["sim.npy", "noise.npy", "slow.npz"], "torque_nm": [8.0, 8.0, 20.0],
                  "speed_rpm": [300.0, 300.0, 300.0]}).to_csv(man, index=False)
    # the NPZ's own 8 kHz wins over fs_hz (fs_policy=file) and is resampled to the model's rate
    assert predict(_cfg(root, res, d, out, channels=no_tach, fs_hz=10_000.0, fs_policy="file",
                        resample=True, overwrite=True, grader_uri=None, manifest=str(man))) == 0
    t = pd.read_parquet(out).set_index(pd.read_parquet(out).file.map(lambda p: Path(p).name))
    assert t.loc["sim.npy", "warnings"] == "" and t.loc["sim.npy", "mesh_line_db"] > 15
    assert t.loc["noise.npy", "warnings"] == "no_mesh_lines" and t.loc["noise.npy", "mesh_line_db"] < 5
    assert set(t.loc["slow.npz", "warnings"].split(";")) == {"fs_out_of_range", "torque_out_of_range"}
    assert t.loc["slow.npz", "fs_hz"] == 8_000.0 and t.loc["slow.npz", "model_fs_hz"] == 10_000.0
    assert "20 N m" in t.loc["slow.npz", "warning_details"] and "8-8 N m" in t.loc["slow.npz", "warning_details"]
    assert t.p_faulty.notna().all()                        # warned rows are still scored
    # a stated speed far from the training one (and from the truth)
    assert predict(_cfg(root, res, [str(d / "sim.npy")], out, channels=no_tach, speed_rpm=1800.0,
                        overwrite=True, grader_uri=None)) == 0
    row = pd.read_parquet(out).iloc[0]
    assert row.warnings == "speed_out_of_range" and "1800 rpm" in row.warning_details
    assert "300-300 rpm" in row.warning_details
    assert set(WARNINGS) >= {"speed_out_of_range", "no_mesh_lines", "fs_out_of_range"}


def test_threads_are_set_per_scoring_process_and_restored():
    import torch
    from threadpoolctl import threadpool_info
    from gearml.inference.predict import _threads
    before = torch.get_num_threads()
    with _threads(1):
        assert torch.get_num_threads() == 1
        assert all(p["num_threads"] == 1 for p in threadpool_info())
    assert torch.get_num_threads() == before
