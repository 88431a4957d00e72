"""Conformal columns of gearml.predict and gearml.evaluate: a grade set and a pitted-area
interval per recording from the grader's logged conformal calibration, and their coverage
on labelled recordings."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from gearml._app import compose_config
from gearml.inference.conformal import CONFORMAL_COLUMNS, conformal_columns
from gearml.models.conformal import ConformalPredictor
from gearml.tracking.loading import load_model
from predict_setup import _cfg


def test_predict_writes_a_grade_set_and_an_area_interval_per_recording(trained):
    from gearml.inference.predict import predict
    root, res, folder = trained
    grader = load_model("models:/gearml-grader@candidate", res["tracking_uri"])
    assert grader.conformal is not None and grader.card.conformal is not None
    assert grader.card.conformal.coverage == grader.conformal.coverage == 0.9
    out = root / "pred_conformal.parquet"
    predict(_cfg(root, res, [str(folder / f) for f in ("rec0.csv", "rec1.csv", "rec3.npz")], out,
                 overwrite=True))
    t = pd.read_parquet(out)
    assert (t.status == "ok").all() and set(CONFORMAL_COLUMNS) <= set(t.columns)
    names = list(grader.card.grade_names)
    for r in t.itertuples():
        members = r.grade_set.split("|")
        assert members and set(members) <= set(names) and len(members) == r.grade_set_size
        assert members == [n for n in names if n in members]            # grade order
        assert 0.0 <= r.pitted_area_low <= r.pitted_area_fraction <= r.pitted_area_high <= 1.0
    assert (t.conformal_coverage == 0.9).all()


def test_columns_follow_the_calibration_and_need_a_grader():
    """A grader whose calibration recordings were confidently right: small sets, the top
    grade in them, narrow intervals around the estimate."""
    rng = np.random.default_rng(0)
    n = 400
    y = rng.integers(0, 2, n)
    p = np.where(y[:, None] == np.arange(2), 0.97, 0.03)
    cp = ConformalPredictor.fit(p, y, np.full(n, 0.1), 0.1 + rng.normal(0, 0.01, n), coverage=0.9)

    class Grader:   # what conformal_columns reads of a LoadedModel
        conformal = cp
        card = type("Card", (), {"grade_names": ("healthy", "severe")})()

    row = {"p_grade_healthy": 0.02, "p_grade_severe": 0.98, "pitted_area_fraction": 0.2}
    cols = conformal_columns(row, Grader())
    assert cols["grade_set"] == "severe" and cols["grade_set_size"] == 1
    assert cols["pitted_area_low"] == pytest.approx(0.2 - 0.0165, abs=0.005)
    assert cols["pitted_area_high"] - cols["pitted_area_low"] < 0.05
    assert conformal_columns(row, None) == {}
    Grader.conformal = None
    assert conformal_columns(row, Grader()) == {}
    assert replace(cp, coverage=0.5).grade_sets(np.array([[0.5, 0.5]])).sum() == 0   # both too unlikely


def test_evaluate_reports_coverage_on_a_generated_dataset_and_a_public_layout(trained):
    """gearml.evaluate of the grader: coverage of the sets and intervals on every recording
    of the generated dataset, and of the sets alone on the recordings written in the PHM 2023
    challenge's published layout (which labels grades, not areas)."""
    from gearml.inference.evaluate import evaluate
    from gearml.datasets.store import open_dataset
    root, res, folder = trained
    common = [f"data_root={root}", f"logger.tracking_uri={res['tracking_uri']}", "trainer.n_jobs=1",
              "trainer.progress=false", "model_uri=models:/gearml-grader@candidate"]
    cfg = compose_config("evaluate", ["data=demo",
                                      f"data.dataset={root / 'datasets' / 'ci'}", "split=all", *common])
    cfg["_cwd"] = str(root)
    m = evaluate(cfg)["metrics"]
    for k in ("conformal_set_coverage", "conformal_mean_set_size", "conformal_area_coverage",
              "conformal_mean_area_width"):
        assert k in m and np.isfinite(m[k]), k
    assert 0.0 <= m["conformal_set_coverage"] <= 1.0 and 1.0 <= m["conformal_mean_set_size"] <= 2.0
    # PHM 2023 layout: level folders of whitespace text at 20480 Hz
    from scipy.signal import resample_poly
    ds = open_dataset(root / "datasets" / "ci")
    man = ds.manifest
    phm = root / "phm2023_conformal"
    for i in list(man.index[man.grade == 0][:2]) + list(man.index[man.grade != 0][:2]):
        r = man.loc[i]
        x = ds.signals(int(i))
        up = [resample_poly(np.asarray(x[c], float), 256, 125) for c in (0, 0, 0, 1)]
        d = phm / (f"Pitting_degradation_level_{int(r.grade)}" + (" (Healthy)" if r.grade == 0 else ""))
        d.mkdir(parents=True, exist_ok=True)
        np.savetxt(d / f"V{int(r.speed_rpm)}_{int(r.torque_nm)}N_{i}.txt", np.column_stack(up), fmt="%.6g")
    levels = sorted({int(g) for g in man.grade})
    cfg = compose_config("evaluate", ["recordings=phm2023", f"data.root={phm}", "data.resample=true",
                                      "data.channels.tach=3",
                                      f"data.grade_map={{{','.join(f'{g}:{g}' for g in levels)}}}", *common])
    cfg["_cwd"] = str(root)
    ev = evaluate(cfg)
    assert ev["n"] == 4 and 0.0 <= ev["metrics"]["conformal_set_coverage"] <= 1.0
    assert "conformal_area_coverage" not in ev["metrics"]
