"""``gearml.predict baseline=...``: a baseline-relative model scores real files of one
machine against that machine's healthy baseline, with the inputs it was trained on."""

from __future__ import annotations

import shutil
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest

from gearml.inference.predict import PredictConfigError, predict
from predict_setup import _cfg, units_model_files


@pytest.fixture(scope="module")
def units_model(ci_units_root, tmp_path_factory):
    """A baseline-relative boosting model (with the learned modulation statistic) trained on a
    copy of the session's ci_units (4 gearboxes: 2 baseline, 1 healthy, 1 severe state at
    300 rpm), and each unit's
    recordings written as NPZ files (accel, tach, speed channels): ``<root>/files/<unit>/
    {baseline,monitored}/<recording_id>.npz``."""
    root = tmp_path_factory.mktemp("units_predict")
    res, ds, test_pred = units_model_files(
        ci_units_root, root, ["features.baseline=true", "features.modulation=true"],
        lambda row: Path(row["unit_id"]) / ("baseline" if row["baseline"] else "monitored"))
    return root, res, ds, test_pred


def _run(root, res, folder, out, **kw):
    cfg = _cfg(root, res, folder, out, model_uri=f"models:/gearml-detector/{res['registered']['gearml-detector']}",
               grader_uri=None, channels={"acceleration": "accel", "tach": "tach", "speed": "speed"}, **kw)
    code = predict(cfg)
    return code, pd.read_parquet(out)


def test_files_of_a_held_out_unit_score_as_in_training(units_model, tmp_path):
    """The held-out unit's monitored files, against its baseline folder: every row ok, its
    baseline point found (2 recordings at 300 rpm), and P(faulty) the training run's test
    prediction for the same recording -- the inputs are the training inputs."""
    root, res, ds, test_pred = units_model
    unit = ds.manifest.set_index("recording_id").loc[test_pred.recording_id.iloc[0], "unit_id"]
    files = root / "files" / unit
    code, out = _run(root, res, files / "monitored", tmp_path / "p.parquet", baseline=str(files / "baseline"))
    assert code == 0 and (out.status == "ok").all(), out[["file", "error"]]
    assert (out.n_baseline == 2).all() and np.allclose(out.baseline_speed_rpm, 300.0, rtol=0.01)
    out["recording_id"] = out.file.map(lambda f: Path(f).stem)
    both = out.merge(test_pred[["recording_id", "p_faulty"]], on="recording_id", suffixes=("", "_train"))
    assert len(both) == len(out) == 2
    np.testing.assert_allclose(both.p_faulty, both.p_faulty_train, rtol=1e-6, atol=1e-9)


def test_the_learned_modulation_statistic_is_an_input_rebuilt_from_the_card(units_model):
    """features.modulation: the subspace fitted on the training units' severe recordings only
    (2 units here), carried in the card with its mean direction, and its rel_mod_z_max and the
    matched filter's rel_mf_z_max, and their cold counterparts tsa_mod_z_max and tsa_mf_z_max,
    among the detector's inputs (the teeth they name are not)."""
    from gearml.models.card import ModelCard
    root, res, ds, _ = units_model
    det = mlflow.pyfunc.load_model(f"models:/gearml-detector/{res['registered']['gearml-detector']}")
    cols = [c.name for c in det.metadata.get_input_schema().inputs]
    assert {"rel_mod_z_max", "rel_mf_z_max", "tsa_mod_z_max", "tsa_mf_z_max"} <= set(cols)
    assert not {"rel_mod_tooth", "rel_mf_tooth", "tsa_mod_tooth", "tsa_mf_tooth"} & set(cols)
    card = ModelCard.read(Path(mlflow.artifacts.download_artifacts(
        f"models:/gearml-detector/{res['registered']['gearml-detector']}")) / "extra_files" / "feature_config.json")
    run = mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"])
    assert card.modulation is not None and card.modulation["n_fitted"] == int(run.data.params["modulation.n_fitted"])
    assert card.modulation["n_fitted"] == 2 and len(card.modulation["mean_direction"]) == 16
    assert float(run.data.metrics["modulation_mean_resultant_length"]) == card.modulation["mean_resultant_length"]
    client = mlflow.MlflowClient(res["tracking_uri"])
    logged = {a.path for a in client.list_artifacts(res["run_id"], "plots")} | {
        a.path for a in client.list_artifacts(res["run_id"])}
    assert {"plots/modulation_subspace.png", "modulation_subspace.json"} <= logged


def test_a_baseline_table_and_a_baseline_file_scored_against_the_others(units_model, tmp_path):
    """A table of baseline files (relative to the table) works like the folder; a baseline
    file scored itself is compared with the other baseline file only (leave one out, as in
    training)."""
    root, res, ds, _ = units_model
    files = root / "files" / "u0001"
    table = files / "baseline.csv"
    pd.DataFrame({"file": [f"baseline/{p.name}" for p in sorted((files / "baseline").glob("*.npz"))]}).to_csv(table, index=False)
    code, out = _run(root, res, files / "baseline", tmp_path / "b.parquet", baseline=str(table))
    assert code == 0 and (out.status == "ok").all() and (out.n_baseline == 1).all()


def test_baseline_settings_that_do_not_fit_are_refused(units_model, trained, tmp_path):
    root, res, ds, _ = units_model
    files = root / "files" / "u0001"
    with pytest.raises(PredictConfigError, match="give baseline=FOLDER_OR_TABLE"):
        _run(root, res, files / "monitored", tmp_path / "x.parquet")
    with pytest.raises(PredictConfigError, match="no usable baseline recording"):
        (tmp_path / "junk").mkdir()
        (tmp_path / "junk" / "a.csv").write_text("accel,tach,speed\n1,0,300\n")
        _run(root, res, files / "monitored", tmp_path / "x.parquet", baseline=str(tmp_path / "junk"))
    # a cold model takes no baseline
    croot, cres, folder = trained
    with pytest.raises(PredictConfigError, match="takes no baseline"):
        predict(_cfg(croot, cres, folder, tmp_path / "c.parquet", baseline=str(files / "baseline")))


def test_a_file_at_another_operating_point_is_reported_not_guessed(units_model, tmp_path):
    """A monitored file at a speed the baseline does not cover gets the no_baseline reason
    (the points the baseline has are named), and the other files are still scored."""
    root, res, ds, _ = units_model
    files = root / "files" / "u0001"
    mixed = tmp_path / "mixed"
    shutil.copytree(files / "monitored", mixed)
    src = sorted(mixed.glob("*.npz"))[0]
    z = dict(np.load(src))
    z["speed"] = z["speed"] * 1.6          # the machine now runs at 480 rpm
    z["fs_hz"] = ds.fs_hz
    np.savez(mixed / "faster.npz", **z)
    code, out = _run(root, res, mixed, tmp_path / "m.parquet", baseline=str(files / "baseline"))
    bad = out[out.file.str.endswith("faster.npz")].iloc[0]
    assert code == 1 and bad.status == "error" and bad.error_reason == "no_baseline"
    assert "300.0 rpm" in bad.error and (out[~out.file.str.endswith("faster.npz")].status == "ok").all()


def _simulated_machine(folder: Path) -> dict:
    """NPZ files (accel, tach; 10 kHz) of one simulated seed_19_48 machine at 300 rpm,
    10 N m, 30 dB: 3 healthy baseline recordings at different start angles, and monitored
    ones with a severe pit on pinion tooth 7 or 13 (2 s each); returns file stem -> tooth."""
    from gearml.physics.faults import Pit, PittedTooth
    from gearml.physics.geometry import gear_pair_preset
    from gearml.physics.speed import SpeedProfile
    from gearml.signals.sensor import SensorModel
    from gearml.signals.simulate import SimulationInput, simulate_batch
    pair = gear_pair_preset("seed_19_48")
    pit = (Pit(1.2e-3, 4e-4, 0.0306, 0.01), Pit(1.0e-3, 4e-4, 0.0300, 0.004))
    cases = [("baseline", f"base{i}", (), a) for i, a in enumerate((0.4, 2.2, 5.0))]
    cases += [("monitored", f"pit_tooth{t}", (PittedTooth(t, pit),), a) for t, a in ((7, 1.3), (13, 3.9))]
    items = [SimulationInput(pair=pair, speed=SpeedProfile.constant(300.0, 2.0, initial_angle_rad=a),
                             torque_nm=10.0, faults=f, sensor=SensorModel(snr_db=30.0, seed=i), seed=i)
             for i, (_, _, f, a) in enumerate(cases)]
    # (no speed channel written: at constant speed it would be a constant channel, refused)
    truth = {}
    for (kind, name, faults, _), rec in zip(cases, simulate_batch(items, 2.0)):
        (folder / kind).mkdir(parents=True, exist_ok=True)
        s = rec.signals
        np.savez(folder / kind / f"{name}.npz", accel=s["acceleration_m_s2"], tach=s["tach_v"], fs_hz=rec.fs_hz)
        truth[name] = faults[0].tooth if faults else -1
    return truth


def test_flagged_files_name_the_pitted_tooth_and_files_without_a_tach_name_none(units_model, tmp_path):
    """A simulated machine's monitored files against its baseline folder: a file called
    faulty names the pinion tooth the pit was put on (the localization's convention is the
    simulator's), with its angle inside that tooth's window, a runner-up, the 19 per-tooth
    scores and a TSA plot; a file called healthy names none (reason not_faulty). Read
    without the tach channel, a flagged file names no tooth (reason no_tach): no origin,
    no guess."""
    from gearml.features.localization import tooth_of_angle
    root, res, _, _ = units_model
    machine = tmp_path / "machine"
    truth = _simulated_machine(machine)
    uri = f"models:/gearml-detector/{res['registered']['gearml-detector']}"
    # a constant-speed rig: the tach gives the speed (a constant speed channel is refused)
    code = predict(_cfg(root, res, str(machine / "monitored"), tmp_path / "m.parquet", model_uri=uri,
                        grader_uri=None, channels={"acceleration": "accel", "tach": "tach", "speed": None},
                        baseline=str(machine / "baseline"), plots=True))
    out = pd.read_parquet(tmp_path / "m.parquet")
    assert code == 0 and (out.status == "ok").all(), out.error
    out["name"] = out.file.map(lambda f: Path(f).stem)
    flagged = out[out.faulty]
    assert len(flagged) >= 1, out[["name", "p_faulty", "faulty"]]
    for _, r in flagged.iterrows():
        t = truth[r["name"]]
        # the model carries a learned modulation subspace: the teeth are scored with it
        assert (r.faulty_tooth, r.faulty_tooth_method, r.faulty_tooth_reason) == (t, "subspace", "")
        assert tooth_of_angle(r.faulty_tooth_angle_deg, 19) == t
        assert r.faulty_tooth_runner_up != t and r.faulty_tooth_score > r.faulty_tooth_runner_up_score + 5
        assert len(r.tooth_scores.split(";")) == 19
        assert (tmp_path / "m_plots" / f"{r['name']}_tooth.png").is_file()
    assert (tmp_path / "m_plots" / "faulty_teeth.png").is_file()
    calm = out[~out.faulty]
    assert (calm.faulty_tooth_reason == "not_faulty").all() and calm.faulty_tooth.isna().all()

    predict(_cfg(root, res, str(machine / "monitored"), tmp_path / "notach.parquet", model_uri=uri, grader_uri=None,
                 channels={"acceleration": "accel", "tach": None, "speed": None}, speed_rpm=300.0,
                 baseline=str(machine / "baseline")))
    no_tach = pd.read_parquet(tmp_path / "notach.parquet")
    hit = no_tach[no_tach.faulty]
    assert len(hit) >= 1 and (hit.faulty_tooth_reason == "no_tach").all() and hit.faulty_tooth.isna().all()
