"""python -m gearml.predict on a folder of good and bad recordings."""

import gzip
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearml.data.dataset import open_dataset
from gearml.generate import generate

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    from gearml.train import train
    root = tmp_path_factory.mktemp("predict")
    with initialize_config_dir(version_base="1.3", config_dir=str(REPO / "conf")):
        gcfg = OmegaConf.to_container(compose("generate", [
            "experiment=ci", f"data_root={root}", "operating.speeds_rpm=[300.0,500.0]",
            "replicates=3"]), resolve=True)
        tcfg = OmegaConf.to_container(compose("train", [
            "experiment=train_ci", f"data_root={root}",
            f"logger.tracking_uri=sqlite:///{root}/mlflow.db"]), resolve=True)
    generate(gcfg, show_progress=False)
    tcfg["_cwd"] = str(root)
    res = train(tcfg)
    ds = open_dataset(root / "datasets" / "ci")
    folder = root / "recordings"
    (folder / "sub").mkdir(parents=True)
    for i in range(3):
        x = ds.signals(i)
        pd.DataFrame({"accel": x[0], "tach": x[1]}).to_csv(folder / f"rec{i}.csv", index=False)
    x = ds.signals(3)
    np.savez(folder / "rec3.npz", accel=x[0], tach=x[1], fs_hz=10_000.0)
    # bad files
    (folder / "empty.csv").write_text("")
    (folder / "text.csv").write_text("accel,tach\n1.0,0\nabc,0\n" + "0.5,0\n" * 400)
    bad = np.asarray(x[:2], float).T.copy()
    bad[100, 0] = np.nan
    np.save(folder / "nan.npy", bad)  # an NPY keeps the NaN (a CSV would write an empty cell)
    pd.DataFrame({"accel": np.ones(4000), "tach": x[1][:4000]}).to_csv(folder / "constant.csv", index=False)
    pd.DataFrame({"accel": x[0][:100], "tach": x[1][:100]}).to_csv(folder / "short.csv", index=False)
    (folder / "notes.xyz").write_text("hello")
    raw = (folder / "rec0.csv").read_bytes()
    (folder / "trunc.csv.gz").write_bytes(gzip.compress(raw)[:-200])
    shutil.copy(folder / "rec1.csv", folder / "sub" / "rec1.csv")  # duplicate name
    return root, res, folder


def _cfg(root, res, folder, out, **kw):
    cfg = {"input": folder if isinstance(folder, list) else str(folder), "model_uri": "models:/gearml-detector@candidate",
           "grader_uri": "models:/gearml-grader@candidate", "output": str(out), "overwrite": False,
           "checkpoint_every": 2, "channels": {"acceleration": 0, "tach": 1, "speed": None},
           "fs_hz": 10_000.0, "fs_policy": "strict", "resample": False, "speed_rpm": None,
           "manifest": None, "min_samples": 256, "progress": False, "data_root": str(root),
           "tracking_uri": res["tracking_uri"], "_cwd": str(root)}
    cfg.update(kw)
    return cfg


def test_every_file_gets_a_row_and_bad_files_a_reason(trained, capsys):
    from gearml.predict import predict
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
    from gearml.predict import predict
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
    from gearml.predict import predict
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


def test_evaluate_on_a_labelled_folder_with_a_manifest(trained):
    """Users who own graded rig data: a folder of CSV files plus a manifest with a
    severity column, evaluated with the same feature path as predict."""
    from sklearn.metrics import balanced_accuracy_score
    from gearml.evaluate import evaluate
    from gearml.predict import predict
    root, res, folder = trained
    ds = open_dataset(root / "datasets" / "ci")
    m = ds.manifest.iloc[:4]
    files = ["rec0.csv", "rec1.csv", "rec2.csv", "rec3.npz"]
    man = pd.DataFrame({"file": files, "fault_type": m.fault_type.to_numpy(),
                        "grade": m.grade.to_numpy(), "fs_hz": 10_000.0})
    man.to_csv(folder / "manifest.csv", index=False)
    data = {"manifest": str(folder / "manifest.csv"), "channels": {"acceleration": 0, "tach": 1, "speed": None},
            "fs_hz": None, "speed_rpm": None, "resample": False}
    base = {"data": data, "split": "all", "data_root": str(root), "_cwd": str(root),
            "trainer": {"n_jobs": 1, "progress": False},
            "logger": {"tracking_uri": res["tracking_uri"], "eval_experiment": "gearml-evaluation"}}
    ev_d = evaluate({**base, "model_uri": "models:/gearml-detector@candidate"})
    ev_g = evaluate({**base, "model_uri": "models:/gearml-grader@candidate"})
    assert ev_d["n"] == ev_g["n"] == 4
    # the same files through predict give the same verdicts
    out = root / "pred_manifest.parquet"
    predict(_cfg(root, res, [str(folder / f) for f in files], out, overwrite=True))
    pr = pd.read_parquet(out)
    pr["name"] = pr.file.map(lambda p: Path(p).name)
    pr = pr.set_index("name").loc[files]
    y = (man.fault_type != "healthy").astype(int).to_numpy()
    thr = pr.threshold.iloc[0]
    assert ev_d["metrics"]["balanced_accuracy"] == pytest.approx(
        balanced_accuracy_score(y, (pr.p_faulty.to_numpy() >= thr).astype(int)))
    assert set(ev_g["metrics"]) >= {"macro_f1", "grade_mae"}


@pytest.mark.slow
@pytest.mark.parametrize("executor", [{"kind": "local", "n_jobs": 2},
                                      {"kind": "dask", "address": None, "n_workers": 2}])
def test_parallel_executors_give_the_same_rows(trained, executor):
    from gearml.predict import predict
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
    from gearml.predict import predict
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


@pytest.mark.slow
def test_large_npy_is_streamed_with_bounded_memory(trained, compose):
    from gearml.train import train
    root, res, folder = trained
    cfg = compose("train", ["experiment=train_ci", f"data_root={root}", "model=cnn", "model.epochs=2",
                            f"logger.tracking_uri={res['tracking_uri']}", "logger.register=false"])
    cfg["_cwd"] = str(root)
    cnn = train(cfg)
    x = open_dataset(root / "datasets" / "ci").signals(0)
    big = root / "big"
    small = root / "small"
    for d, reps in ((big, 5000), (small, 120)):   # 25 M samples x 2 channels = 400 MB, and 9.6 MB
        d.mkdir(exist_ok=True)
        np.save(d / "rec.npy", np.tile(np.asarray(x[:2], float), reps).T.copy())
    common = [f"model_uri=runs:/{cnn['run_id']}/detector", f"tracking_uri={res['tracking_uri']}",
              "channels.acceleration=0", "channels.tach=1", "fs_hz=10000", "executor.n_jobs=1",
              "progress=false", "overwrite=true"]
    code_s, rss_small = _cli_rss(common + [f"input={small}", f"output={root / 'small.parquet'}",
                                           "large_file_bytes=1000000"], root)
    code_b, rss_big = _cli_rss(common + [f"input={big}", f"output={root / 'big.parquet'}",
                                         "large_file_bytes=1000000"], root)
    code_r, rss_read = _cli_rss(common + [f"input={big}", f"output={root / 'read.parquet'}",
                                          "large_file_bytes=0"], root)
    assert code_s == code_b == code_r == 0
    out = pd.read_parquet(root / "big.parquet")
    assert out.status.iloc[0] == "ok" and out.n_windows.iloc[0] == 5000
    assert pd.read_parquet(root / "read.parquet").p_faulty.iloc[0] == pytest.approx(out.p_faulty.iloc[0], rel=1e-5)
    # measured: streamed, a 400 MB file adds ~110-130 MB to the peak RSS (one block of
    # windows and check buffers); read whole by the ordinary reader it adds ~970 MB
    print(f"peak RSS MiB: small {rss_small:.0f}, 400 MB streamed {rss_big:.0f}, read whole {rss_read:.0f}")
    assert rss_big - rss_small < 160, (rss_small, rss_big, rss_read)
    assert rss_read - rss_small > 600, (rss_small, rss_big, rss_read)
