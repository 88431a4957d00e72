"""The MLflow UI shows what training logged: a real server and headless Chromium.

MLflow 3.18's UI is a single-page app: what a user sees exists only after its JavaScript ran,
so the pages are rendered by Chromium (``--dump-dom``), not fetched."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from gearml.tracking.conventions import experiment_url

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
INSTALL = "sudo apt-get install chromium (Debian/Ubuntu; what .ci/run installs)"
# CI must run this test: there a missing browser is a failure, not a skip
if CHROMIUM is None and os.environ.get("CI") == "true":
    pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("_fail_without_chromium")]
else:
    pytestmark = [pytest.mark.slow,
                  pytest.mark.skipif(CHROMIUM is None, reason=f"chromium not installed: {INSTALL}")]
ONBOARDING = "Send your first trace"      # the GenAI page MLflow 3.18 opens untagged experiments on


@pytest.fixture
def _fail_without_chromium():
    pytest.fail(f"CI=true and no chromium on PATH: {INSTALL}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ui(trained_models, tmp_path_factory):
    """``(base address, render(url) -> DOM)`` of an ``mlflow server`` on the session store."""
    port = _free_port()
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    server = subprocess.Popen([sys.executable, "-m", "mlflow", "server", "--backend-store-uri",
                               trained_models["tracking_uri"], "--host", "127.0.0.1", "--port", str(port),
                               "--workers", "1"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    profile = tmp_path_factory.mktemp("chrome")

    def render(url: str) -> str:
        # wide enough that the runs table renders its metric columns (the grid draws only the
        # columns in view)
        r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                            f"--user-data-dir={profile}", "--window-size=2600,1000",
                            "--virtual-time-budget=25000", "--dump-dom", url],
                           capture_output=True, text=True, timeout=120)
        return r.stdout

    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.time() + 120
        while time.time() < deadline:
            try:
                if urllib.request.urlopen(f"{base}/health", timeout=2).status == 200:
                    break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("mlflow server did not come up in 120 s")
        yield base, render
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)


def _experiment_id(res) -> str:
    import mlflow
    return mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"]).info.experiment_id


def _digest(res) -> str:
    """The MLflow dataset digest training logged: the content hash's first 16 hex digits."""
    import mlflow
    return mlflow.MlflowClient(res["tracking_uri"]).get_run(res["run_id"]).data.tags["dataset.hash"][:16]


def test_experiment_page_lists_the_runs_with_metrics_dataset_and_description(trained_models, ui):
    base, render = ui
    page = render(experiment_url(_experiment_id(trained_models["hgb"]), base))
    assert ONBOARDING not in page
    assert "hgb|ci|condition-split" in page and "cnn|ci|condition-split" in page
    # metric columns (header and a value), the dataset input, the description
    assert "test_detect_balanced_accuracy" in page and "test_grade_macro_f1" in page
    auroc = trained_models["hgb"]["metrics"]["test_detect_auroc"]
    assert str(auroc) in page or f"{auroc:.3f}" in page
    assert f"ci ({_digest(trained_models['hgb'])})" in page
    assert "detect+grade+area; boosting (hgb); dataset ci" in page


def test_run_page_shows_run_name_metric_and_plot(trained_models, ui):
    base, render = ui
    res = trained_models["hgb"]
    run = f"{base}/#/experiments/{_experiment_id(res)}/runs/{res['run_id']}"
    page = render(run)
    assert "hgb|ci|condition-split" in page
    assert "test_detect_balanced_accuracy" in page
    assert "confusion_detect.png" in render(run + "/artifacts/plots/confusion_detect.png")


def test_registered_version_says_family_task_dataset_and_test_metrics(trained_models, ui):
    base, render = ui
    page = render(f"{base}/#/models/gearml-detector/versions/1")
    assert "detect model: boosting (hgb), dataset " + _digest(trained_models["hgb"]) in page
    for tag in ("family", "task", "dataset.hash", "test_detect_auroc", "test_detect_balanced_accuracy"):
        assert f">{tag}<" in page, tag


def test_the_install_line_and_ci_failure_are_real(monkeypatch, tmp_path):
    """Without chromium on PATH and CI=true the module fails instead of skipping; otherwise
    the skip's reason is the one-line install (this test runs wherever chromium is found)."""
    env = {**os.environ, "PATH": str(tmp_path), "CI": "true"}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0",
                        str(Path(__file__)), "-k", "registered_version"],
                       capture_output=True, text=True, env=env, cwd=Path(__file__).parents[2], timeout=600)
    assert r.returncode == 1 and "CI=true and no chromium on PATH" in r.stdout, r.stdout[-2000:]
