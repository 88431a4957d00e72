"""gearml.tracking.registry and the ``python -m gearml.registry`` command, on private
copies of the session store (promoting changes the registry)."""

import os
import subprocess
import sys

import pytest
from mlflow import MlflowClient

from gearml import registry as command
from gearml.tracking.registry import RegistryError, list_models, promote


def test_list_models_one_row_per_version_with_its_headline_metric(store_copy, trained_models):
    hgb = trained_models["hgb"]
    rows = sorted(list_models(MlflowClient(store_copy)), key=lambda r: r["name"])
    assert rows == [
        {"name": "gearml-detector", "version": 1, "family": "boosting", "model": "hgb",
         "run_name": "hgb|ci|condition-split",
         "metric": "test_detect_balanced_accuracy", "value": hgb["metrics"]["test_detect_balanced_accuracy"],
         "aliases": ["candidate"]},
        {"name": "gearml-grader", "version": 1, "family": "boosting", "model": "hgb",
         "run_name": "hgb|ci|condition-split",
         "metric": "test_grade_macro_f1", "value": hgb["metrics"]["test_grade_macro_f1"],
         "aliases": ["candidate"]}]


def test_promote_points_the_alias_and_refuses_unknown_versions(store_copy, trained_models):
    client = MlflowClient(store_copy)
    promote(client, "gearml-detector", 1)
    assert str(client.get_model_version_by_alias("gearml-detector", "champion").version) == "1"
    promote(client, "gearml-grader", "1", alias="staging")
    aliases = {r["name"]: r["aliases"] for r in list_models(client)}
    assert aliases == {"gearml-detector": ["candidate", "champion"], "gearml-grader": ["candidate", "staging"]}
    for name, version in (("gearml-detector", 999), ("gearml-detector", "x"), ("no-such-model", 1)):
        with pytest.raises(RegistryError, match=rf"^{name} version {version}: ") as e:
            promote(client, name, version, alias="broken")
        assert isinstance(e.value, ValueError)
    assert all("broken" not in r["aliases"] for r in list_models(client))
    # the session store itself is untouched
    session = MlflowClient(trained_models["tracking_uri"])
    assert {a: str(v) for a, v in session.get_registered_model("gearml-detector").aliases.items()} == {"candidate": "1"}


def test_command_lists_and_promotes_with_exit_codes(store_copy, tmp_path, monkeypatch, capsys):
    """In process: --data-root finds <data_root>/mlflow.db (the copy lies in tmp_path)."""
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    root = ["--data-root", str(tmp_path)]
    assert command.main([*root, "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "gearml-detector" and out[1].lstrip().startswith("v1") and out[1].endswith(" candidate")
    assert out[1].split()[1:3] == ["boosting", "(hgb)"]
    assert "test_detect_balanced_accuracy=" in out[1] and "gearml-grader" in out
    assert command.main([*root, "promote", "gearml-detector", "1"]) == 0
    assert capsys.readouterr().out.strip() == "gearml-detector@champion -> version 1"
    assert command.main([*root, "promote", "gearml-grader", "1", "--alias", "staging"]) == 0
    assert command.main([*root, "promote", "gearml-detector", "999"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: gearml-detector version 999: ")
    assert str(MlflowClient(store_copy).get_model_version_by_alias("gearml-grader", "staging").version) == "1"
    with pytest.raises(SystemExit) as e:                 # argparse: usage error
        command.main([*root, "promote", "gearml-detector"])
    assert e.value.code == 2


@pytest.mark.slow
def test_cli_promote_exit_codes(store_copy):
    env = {**os.environ, "MLFLOW_TRACKING_URI": store_copy}        # only the child's environment
    run = lambda *a: subprocess.run([sys.executable, "-m", "gearml.registry", *a], capture_output=True,  # noqa: E731
                                    text=True, env=env, timeout=300)
    bad = run("promote", "gearml-detector", "999")
    assert bad.returncode == 2 and "error: gearml-detector version 999" in bad.stderr
    ok = run("promote", "gearml-detector", "1")
    assert ok.returncode == 0 and "gearml-detector@champion -> version 1" in ok.stdout
    listed = run("list")
    assert listed.returncode == 0 and "candidate,champion" in listed.stdout


def test_candidate_alias_goes_to_the_better_validation_score(tmp_path, monkeypatch):
    """Versions registered one after another on the same dataset: the alias follows the
    validation score, not the order; another dataset's version takes it regardless."""
    import mlflow
    from sklearn.dummy import DummyClassifier
    from gearml.tracking.conventions import register_model
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    mlflow.set_tracking_uri(uri)
    mlflow.set_experiment("alias-choice")
    clf = DummyClassifier().fit([[0], [1]], [0, 1])
    with mlflow.start_run():
        info = mlflow.sklearn.log_model(clf, name="m")   # one logged model, registered again and again

    def reg(score, data="h1"):
        mv, moved = register_model(info.model_uri, "det", "candidate", score=score, dataset_hash=data)
        return int(mv.version), moved

    client = MlflowClient(uri)
    alias = lambda: int(client.get_model_version_by_alias("det", "candidate").version)
    assert reg(0.80) == (1, True) and alias() == 1
    assert reg(0.60) == (2, False) and alias() == 1          # worse: the candidate stays
    assert reg(0.80) == (3, False) and alias() == 1          # a tie does not move it
    assert reg(0.90) == (4, True) and alias() == 4
    assert reg(0.50, data="h2") == (5, True) and alias() == 5   # validated on other data
    assert client.get_model_version("det", "2").tags["val_score"] == "0.6"
    assert promote(client, "det", "@candidate") == "5"
    assert int(client.get_model_version_by_alias("det", "champion").version) == 5
    with pytest.raises(RegistryError, match="det version @nope"):
        promote(client, "det", "@nope")
