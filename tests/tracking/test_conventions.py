import os

import pytest

from gearml.tracking.conventions import default_tracking_uri, setup_mlflow, use_tracking_uri


def test_a_second_store_in_the_same_process_is_its_own(tmp_path, monkeypatch):
    """MLflow 3 exports $MLFLOW_TRACKING_URI on set_tracking_uri; setup_mlflow must not let
    that send a later run with another data_root into the first run's store."""
    import mlflow
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    a, b = tmp_path / "a", tmp_path / "b"
    setup_mlflow(default_tracking_uri(a), "exp", a)
    assert "MLFLOW_TRACKING_URI" not in os.environ
    uri_b = default_tracking_uri(b)
    assert uri_b == f"sqlite:///{b.resolve() / 'mlflow.db'}"
    setup_mlflow(uri_b, "exp", b)
    with mlflow.start_run(run_name="in-b"):
        pass
    assert mlflow.get_tracking_uri() == uri_b
    assert list(mlflow.search_runs(experiment_names=["exp"])["tags.mlflow.runName"]) == ["in-b"]
    client_a = mlflow.MlflowClient(default_tracking_uri(a))
    assert client_a.search_runs([client_a.get_experiment_by_name("exp").experiment_id]) == []


def test_a_user_set_tracking_uri_still_wins(tmp_path, monkeypatch):
    user = f"sqlite:///{(tmp_path / 'user.db').resolve()}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", user)
    assert default_tracking_uri(tmp_path / "x") == user
    setup_mlflow(f"sqlite:///{(tmp_path / 'other.db').resolve()}", "exp", tmp_path)
    assert os.environ["MLFLOW_TRACKING_URI"] == user


def test_use_tracking_uri_sets_mlflow_but_not_the_environment(tmp_path, monkeypatch):
    import mlflow
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{(tmp_path / 'x.db').resolve()}"
    use_tracking_uri(uri)
    assert mlflow.get_tracking_uri() == uri and "MLFLOW_TRACKING_URI" not in os.environ


# --- what MLflow 3's UI reads: experiment kind, runs view, dataset input, descriptions ------

import json  # noqa: E402

import pandas as pd  # noqa: E402

from gearml.tracking.conventions import (EXPERIMENT_KIND, EXPERIMENT_KIND_TAG, NOTE_TAG, RUNS_VIEW,  # noqa: E402
                                         describe_run, experiment_url, headline_metrics, log_dataset_input,
                                         register_model, ui_command)

VIEW_TAG = f"mlflow.sharedViewState.{RUNS_VIEW}"


def _uri(tmp_path):
    return f"sqlite:///{(tmp_path / 'mlflow.db').resolve()}"


def test_experiments_are_marked_custom_model_development_with_gearmls_runs_view(tmp_path, monkeypatch):
    import mlflow
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = _uri(tmp_path)
    client = mlflow.MlflowClient(uri)
    old = client.create_experiment("before-kinds")        # a store from before: no kind, no view
    setup_mlflow(uri, "fresh", tmp_path)
    setup_mlflow(uri, "before-kinds", tmp_path)
    for name in ("fresh", "before-kinds"):
        tags = client.get_experiment_by_name(name).tags
        assert tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND == "custom_model_development"
        view = json.loads(tags[VIEW_TAG])
        assert view["selectedColumns"] == ["attributes.`Description`", "attributes.`Dataset`", "attributes.`Models`"]
        assert view["columnOrder"][0] == "attributes.`Run Name`" and view["orderByKey"] == "attributes.start_time"
    assert client.get_experiment(old).tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND


def test_describe_run_writes_the_note_and_puts_the_headline_metrics_into_the_view(tmp_path, monkeypatch):
    import mlflow
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = _uri(tmp_path)
    setup_mlflow(uri, "exp", tmp_path)
    metrics = {"test_grade_macro_f1": 0.25, "test_detect_auroc": 0.9391, "test_detect_ece": 0.1,
               "test_detect_balanced_accuracy": 0.9134, "val_detect_auroc": 0.8}
    with mlflow.start_run() as run:
        text = describe_run("detect+grade+area", "boosting (hgb)", "demo_units (1a2b)", metrics)
    assert text == ("detect+grade+area; boosting (hgb); dataset demo_units (1a2b); detect_balanced_accuracy 0.913, "
                    "detect_auroc 0.939, grade_macro_f1 0.250")
    client = mlflow.MlflowClient(uri)
    assert client.get_run(run.info.run_id).data.tags[NOTE_TAG] == text
    view = json.loads(client.get_experiment_by_name("exp").tags[VIEW_TAG])
    shown = ["metrics.`test_detect_balanced_accuracy`", "metrics.`test_detect_auroc`", "metrics.`test_grade_macro_f1`"]
    assert view["selectedColumns"][3:] == shown and view["columnOrder"][1:4] == shown
    assert set(view["columnWidths"]) >= {"attributes.`Run Name`", *shown}
    assert headline_metrics(metrics, "grade") == {"test_grade_macro_f1": 0.25}


def test_the_dataset_input_has_its_name_digest_source_and_rows(tmp_path, monkeypatch):
    import mlflow
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = _uri(tmp_path)
    setup_mlflow(uri, "exp", tmp_path)
    manifest = pd.DataFrame({"recording_id": ["a", "b", "c"], "grade": [0, 1, 2]})
    h = "0123456789abcdef" * 4
    with mlflow.start_run() as run:
        log_dataset_input(manifest, name="demo", content_hash=h, path=tmp_path / "datasets" / "demo")
    (inp,) = mlflow.MlflowClient(uri).get_run(run.info.run_id).inputs.dataset_inputs
    ds = inp.dataset
    assert (ds.name, ds.digest) == ("demo", h[:16])
    assert json.loads(ds.source) == {"uri": str((tmp_path / "datasets" / "demo").resolve())}
    assert json.loads(ds.profile)["num_rows"] == 3
    assert {t.key: t.value for t in inp.tags} == {"mlflow.data.context": "training", "dataset.hash": h}


def test_a_registered_version_says_what_it_is(tmp_path, monkeypatch):
    import mlflow
    from sklearn.dummy import DummyClassifier
    uri = _uri(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    mlflow.set_tracking_uri(uri)
    mlflow.set_experiment("exp")
    with mlflow.start_run():
        info = mlflow.sklearn.log_model(DummyClassifier().fit([[0], [1]], [0, 1]), name="m")
    mv, _ = register_model(info.model_uri, "det", "candidate", score=0.8123, dataset_hash="f" * 64,
                           tags={"family": "boosting", "model": "hgb", "task": "detect"},
                           metrics={"test_detect_balanced_accuracy": 0.9134, "test_detect_auroc": 0.9391})
    got = mlflow.MlflowClient(uri).get_model_version("det", mv.version)
    assert got.description == ("detect model: boosting (hgb), dataset ffffffffffffffff, validation val_detect_auroc "
                               "0.812; test detect_balanced_accuracy 0.913, detect_auroc 0.939")
    assert {k: got.tags[k] for k in ("family", "task", "dataset.hash", "test_detect_auroc")} == {
        "family": "boosting", "task": "detect", "dataset.hash": "f" * 64, "test_detect_auroc": "0.9391"}


def test_the_printed_command_gives_the_runs_address(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = _uri(tmp_path)
    setup_mlflow(uri, "exp", tmp_path)
    import mlflow
    exp_id = mlflow.MlflowClient(uri).get_experiment_by_name("exp").experiment_id
    url = f"http://127.0.0.1:5000/#/experiments/{exp_id}/runs?workflowType=machine_learning&viewStateShareKey=gearml"
    assert experiment_url(exp_id) == url
    assert ui_command(uri, "exp") == f"mlflow ui --backend-store-uri {uri}   # then open {url}"
    assert ui_command(uri) == ui_command(uri, "no-such-experiment") == f"mlflow ui --backend-store-uri {uri}"


def test_training_logs_dataset_description_and_registry_descriptions(trained_models):
    """The training job's call sites, on the session store."""
    import mlflow
    res = trained_models["hgb"]
    client = mlflow.MlflowClient(res["tracking_uri"])
    run = client.get_run(res["run_id"])
    (inp,) = run.inputs.dataset_inputs
    assert inp.dataset.name == "ci" and inp.dataset.digest == run.data.tags["dataset.hash"][:16]
    assert run.data.tags[NOTE_TAG].startswith(f"detect+grade+area; boosting (hgb); dataset ci ({inp.dataset.digest}); ")
    mv = client.get_model_version("gearml-grader", res["registered"]["gearml-grader"])
    assert mv.description.startswith("grade model: boosting (hgb)")
    assert float(mv.tags["test_grade_macro_f1"]) == pytest.approx(res["metrics"]["test_grade_macro_f1"], rel=1e-5)
    exp = client.get_experiment(run.info.experiment_id)
    assert exp.tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND
