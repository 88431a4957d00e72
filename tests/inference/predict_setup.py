"""The ``predict`` config the inference tests share (``from predict_setup import _cfg``), and
a model trained on the session's ci_units with its recordings written as files."""

import shutil
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd


def _cfg(root, res, folder, out, **kw):
    cfg = {"input": folder if isinstance(folder, list) else str(folder), "model_uri": "models:/gearml-detector@candidate",
           "grader_uri": "models:/gearml-grader@candidate", "output": str(out), "overwrite": False,
           "checkpoint_every": 2, "channels": {"acceleration": 0, "tach": 1, "speed": None},
           "fs_hz": 10_000.0, "fs_policy": "strict", "resample": False, "speed_rpm": None,
           "manifest": None, "min_samples": 256, "progress": False, "data_root": str(root),
           "tracking_uri": res["tracking_uri"], "_cwd": str(root)}
    cfg.update(kw)
    return cfg


def units_model_files(ci_units_root, root: Path, overrides: list[str], folder_of):
    """Train boosting (20 trees, speed-channel TSA, ``overrides``) on a copy of ci_units in
    ``root``, write every recording as an NPZ file (accel, tach, speed channels) at
    ``root / "files" / folder_of(manifest row) / <recording_id>.npz``, and return ``(res, ds,
    test_pred)``: the train result, the dataset and the run's test predictions."""
    from gearml._app import compose_config
    from gearml.datasets.store import open_dataset
    from gearml.training.run import train
    shutil.copytree(ci_units_root, root, dirs_exist_ok=True)
    cfg = compose_config("train", ["data=demo_units", "data.dataset=${data_root}/datasets/ci_units",
                                   f"data_root={root}", f"logger.tracking_uri=sqlite:///{root}/mlflow.db",
                                   "features.tsa_angle=speed", "model.n_estimators=20", "trainer.progress=false",
                                   *overrides])
    cfg["_cwd"] = str(root)
    res = train(cfg)
    ds = open_dataset(root / "datasets" / "ci_units")
    for i, row in enumerate(ds.manifest.to_dict("records")):
        x = ds.signals(i)
        d = root / "files" / folder_of(row)
        d.mkdir(parents=True, exist_ok=True)
        np.savez(d / f"{row['recording_id']}.npz", accel=x[0], tach=x[1], speed=x[2], fs_hz=ds.fs_hz)
    local = mlflow.artifacts.download_artifacts(run_id=res["run_id"], artifact_path="tables",
                                                tracking_uri=res["tracking_uri"])
    return res, ds, pd.read_parquet(Path(local) / "test_predictions.parquet")
