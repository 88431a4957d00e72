"""Batch inference: recordings per second for 8 s / 10 kHz NPY recordings on 2 cores,
and the measurement behind predict's ``no_mesh_lines`` threshold.

    .venv/bin/python benchmarks/bench_predict.py [N_FILES] [--repeats 5]
    .venv/bin/python benchmarks/bench_predict.py mesh-lines

Trains a CNN and a HistGradientBoosting detector on a small generated dataset in a
temporary MLflow store, writes N simulated 8 s recordings (acceleration + tach) as NPY
files, then times ``gearml.inference.predict.predict`` on the folder (model loading excluded: the
model is loaded once before timing, as in a long batch), against the obvious alternative,
a plain loop calling the logged pyfunc once per recording on features computed the same
way (which is what predict does, plus reading, validation and bookkeeping).
Target (issue): >= 50 recordings/s with the CNN.

On a shared machine one timing says more about the neighbours than about predict: each
figure is the best of ``--repeats`` timed runs (the run least disturbed), printed with the
median and worst, the 1-minute load average before and after, and the core count. The CNN
is timed with ``threads_per_worker`` 1 (predict's default) and 2 (torch's own default on
this 2-core machine), to show what the deliberate setting buys under load.

``mesh-lines``: :func:`gearml.features.mesh_lines.mesh_line_contrast` on white noise
(2,000 draws over rates, speeds, tooth counts and lengths), on simulated seed-pair
recordings (healthy and pitted, 100-500 rpm, 2-8 s, 10-30 dB SNR) and on the 14
SpectraQuest rig files (``../shared/data``, channels a1-a4, 32 teeth, 1800 rpm, the
assumed 12.9 kHz): the figures ``MESH_LINE_MIN_DB`` sits between.
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _load() -> str:
    return "load %.2f/%.2f/%.2f on %d cores" % (*os.getloadavg(), os.cpu_count() or 0)


def _timed(run, repeats: int) -> tuple[float, float, float, str]:
    """(best, median, worst) seconds of ``repeats`` calls, and the load before/after."""
    before = _load()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times)), max(times), f"{before} -> {_load()}"


def main(n_files: int = 64, repeats: int = 5) -> None:
    from gearml._app import compose_config
    from gearml.inference import predict as P
    from gearml.datasets.store import open_dataset
    from gearml.datasets.generation import generate
    from gearml.tracking.loading import load_model
    from gearml.training.run import train

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        g = compose_config("generate", ["experiment=ci", f"data_root={root}",
                                        "operating.speeds_rpm=[300.0,500.0]", "replicates=3",
                                        "sensor.duration_s=8.0"])
        results = {}
        for model in ("cnn", "hgb"):
            t = compose_config("train", [
                "experiment=train_ci", f"data_root={root}", f"model={model}",
                "features.window_s=null", f"logger.tracking_uri=sqlite:///{root}/mlflow.db",
                "logger.register=false"] + (["model.epochs=2"] if model == "cnn" else []))
            t["_cwd"] = str(root)
            if model == "cnn":
                generate(g, show_progress=False)
            results[model] = train(t)
        ds = open_dataset(root / "datasets" / "ci")
        folder = root / "npy"
        folder.mkdir()
        for i in range(n_files):
            x = ds.signals(i % len(ds))
            np.save(folder / f"rec{i:04d}.npy", np.stack([x[0], x[1]], axis=1).astype(np.float64))
        uri = f"sqlite:///{root}/mlflow.db"
        for model, threads in (("cnn", 1), ("cnn", 2), ("hgb", 1)):
            run_id = results[model]["run_id"]
            cfg = {"input": str(folder), "model_uri": f"runs:/{run_id}/detector", "grader_uri": None,
                   "output": str(root / f"pred_{model}.parquet"), "overwrite": True,
                   "checkpoint_every": 1000, "channels": {"acceleration": 0, "tach": 1, "speed": None},
                   "fs_hz": 10_000.0, "fs_policy": "strict", "resample": False, "speed_rpm": None,
                   "manifest": None, "min_samples": 256, "progress": False, "data_root": str(root),
                   "tracking_uri": uri, "_cwd": str(root), "threads_per_worker": threads}
            # warm-up: model download/cache, numba kernels, imports
            loaded = load_model(cfg["model_uri"], uri)
            orig = P.load_model
            P.load_model = lambda *_a, **_k: loaded     # exclude model loading from the timing
            codes = []
            try:
                P.predict({**cfg, "input": str(folder / "rec0000.npy")})
                best, median, worst, load = _timed(lambda: codes.append(P.predict(cfg)), repeats)
            finally:
                P.load_model = orig
            assert set(codes) == {0}
            wall = best
            # the plain alternative: features + pyfunc per recording, no reading/validation
            from gearml.datasets.feature_cache import recording_images, recording_scalar_features
            from gearml.physics.geometry import gear_pair_preset
            pair = gear_pair_preset(loaded.card.gear_pair)
            arrays = [np.load(f) for f in sorted(folder.glob("*.npy"))]
            t0 = time.perf_counter()
            for a in arrays:
                if loaded.family == "cnn":
                    inp = recording_images(a[:, 0], 10_000.0, loaded.card.features)
                else:
                    import pandas as pd
                    inp = pd.DataFrame(recording_scalar_features(a[:, 0], 10_000.0, loaded.card.features,
                                                                 (pair.pinion.teeth, pair.wheel.teeth),
                                                                 tach_v=a[:, 1]))
                loaded.predict_proba(inp)
            plain = time.perf_counter() - t0
            print(f"{model} ({threads} thread{'s' * (threads > 1)}): predict {n_files} x 8 s NPY, best of "
                  f"{repeats} {n_files / best:.1f} rec/s (median {n_files / median:.1f}, worst "
                  f"{n_files / worst:.1f}); plain loop {n_files / plain:.1f} rec/s (ratio {plain / wall:.2f}); "
                  f"{load}")
            results[f"{model}{threads}"] = {"rate": n_files / wall, "ratio": plain / wall}
    r = results
    print(f"RESULT cnn_rec_per_s={r['cnn1']['rate']:.1f} cnn_2threads_rec_per_s={r['cnn2']['rate']:.1f} "
          f"cnn_vs_plain={r['cnn1']['ratio']:.2f} hgb_rec_per_s={r['hgb1']['rate']:.1f} "
          f"hgb_vs_plain={r['hgb1']['ratio']:.2f} best_of={repeats} {_load()}")


def mesh_lines() -> None:
    """The contrast of white noise, simulated gears and the rig files (see the docstring)."""
    from gearml.features.mesh_lines import MESH_LINE_MIN_DB, mesh_line_contrast
    from gearml.io.spectraquest import read_spectraquest
    from gearml.physics.faults import random_pitted_tooth
    from gearml.physics.geometry import gear_pair_preset
    from gearml.signals.simulate import simulate_recording

    rng = np.random.default_rng(1)
    noise = []
    for fs, rpm, z, revs in itertools.product((10_000.0, 12_900.0, 25_600.0), (60.0, 300.0, 1800.0, 3000.0),
                                              (19, 32), (2.2, 4, 10, 40)):
        n = int(revs * fs * 60 / rpm)
        if n <= 1 << 20:
            noise += [mesh_line_contrast(rng.normal(size=n), fs, rpm, z).contrast_db for _ in range(20)]
    noise = np.array(noise)
    print(f"white noise: {noise.size} draws, median {np.median(noise):.1f} dB, 99.9 % "
          f"{np.percentile(noise, 99.9):.1f} dB, max {noise.max():.1f} dB")
    pair = gear_pair_preset("seed_19_48")
    pitted = random_pitted_tooth(pair, 0.2, radius_m=0.8e-3, depth_m=0.4e-3, seed=0)
    sims = []
    for faults, rpm, dur, snr in itertools.product(((), (pitted,)), (100.0, 300.0, 500.0), (2.0, 8.0),
                                                   (10.0, 20.0, 30.0)):
        rec = simulate_recording(pair, faults, speed_rpm=rpm, duration_s=dur, snr_db=snr, seed=1)
        sims.append(mesh_line_contrast(rec.signals["acceleration_m_s2"], rec.fs_hz, rpm,
                                       pair.pinion.teeth).contrast_db)
    print(f"simulated seed_19_48 (healthy + 20 % pitted, 100-500 rpm, 2-8 s, 10-30 dB): {len(sims)} "
          f"recordings, min {min(sims):.1f} dB, median {np.median(sims):.1f} dB")
    folder = REPO.parent / "shared" / "data" / "spectraquest-gfd"
    if not folder.is_dir():
        print(f"rig files: {folder} absent, skipped")
        return
    rig = {}
    for r in read_spectraquest(folder, channels=["a1", "a2", "a3", "a4"]):
        rig[r.path.name] = [mesh_line_contrast(r.channels[c], r.fs_hz, 1800.0, 32).contrast_db
                            for c in ("a1", "a2", "a3", "a4")]
    v = np.array(list(rig.values()))
    print(f"SpectraQuest rig ({len(rig)} files x a1-a4, 32 teeth, 1800 rpm, 12.9 kHz): min {v.min():.1f} dB "
          f"(a1 min {v[:, 0].min():.1f}), median {np.median(v):.1f} dB; below {MESH_LINE_MIN_DB:g} dB: "
          f"{int((v < MESH_LINE_MIN_DB).sum())}")
    print(f"RESULT noise_max_db={noise.max():.2f} sim_min_db={min(sims):.2f} rig_min_db={v.min():.2f} "
          f"threshold_db={MESH_LINE_MIN_DB:g}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", nargs="?", default="64", help="N_FILES (default 64), or mesh-lines")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per model; the best is reported")
    a = ap.parse_args()
    if a.what == "mesh-lines":
        mesh_lines()
    else:
        main(int(a.what), a.repeats)
