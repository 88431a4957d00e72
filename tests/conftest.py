import os
import shutil
from pathlib import Path

import pytest

from gearml._app import compose_config

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"

# One OpenMP thread per process unless the caller says otherwise. On the 2 shared cores
# the default (a thread per core, in this process, in every feature-pool worker and in
# every command run as a subprocess) oversubscribes them: HistGradientBoosting's
# permutation importance inside train() took 18 s instead of 2.4 s on a loaded machine.
# Set before anything imports numpy, scikit-learn or torch. No test compares results
# across thread counts; `OMP_NUM_THREADS=2 make test` runs the suite with two.
os.environ.setdefault("OMP_NUM_THREADS", "1")

# The small dataset every training / inference / tracking test shares: experiment=ci at two
# speeds (300 rpm trains, 500 rpm is the held-out test condition of experiment=train_ci)
# and four replicates: 2 grades x 2 speeds x 4 seeds = 16 recordings of 0.5 s.
CI_GENERATE = ["experiment=ci", "operating.speeds_rpm=[300.0,500.0]", "replicates=4"]
# The tiny CNN of the shared models (its 32x32 images are cached in the dataset).
CI_CNN = ["model=cnn", "model.epochs=3", "model.patience=2",
          "features.image.n_freq=32", "features.image.n_time=32"]


@pytest.fixture
def compose():
    """``compose(app, overrides)``: the resolved config of ``conf/<app>/config.yaml`` with
    overrides, as a plain dict (lightning-hydra-template style: the real configs)."""
    return compose_config


def train_cfg(root: Path, *overrides, tracking_uri: str | None = None) -> dict:
    """A resolved ``train`` config (experiment=train_ci) on the dataset under ``root``."""
    uri = tracking_uri or f"sqlite:///{root}/mlflow.db"
    cfg = compose_config("train", ["experiment=train_ci", f"data_root={root}",
                                       f"logger.tracking_uri={uri}", *overrides])
    cfg["_cwd"] = str(root)
    return cfg


@pytest.fixture(autouse=True)
def _tracking_uri_restored():
    """``$MLFLOW_TRACKING_URI`` as it was before each test: MLflow 3's ``set_tracking_uri``
    exports it, and a test that calls it directly would send every later test of its worker
    into its store (a test-order dependence CI once hit)."""
    before = os.environ.get("MLFLOW_TRACKING_URI")
    yield
    if before is None:
        os.environ.pop("MLFLOW_TRACKING_URI", None)
    else:
        os.environ["MLFLOW_TRACKING_URI"] = before


@pytest.fixture(scope="session")
def ci_root(tmp_path_factory) -> Path:
    """A data_root holding ``datasets/ci`` (see CI_GENERATE), generated once per session.

    Read-only: a test that writes into the dataset, or trains into a store of its own
    under data_root, takes a copy with ``ci_root_copy``."""
    from gearml.datasets.generation import generate
    root = tmp_path_factory.mktemp("ci_root")
    generate(compose_config("generate", [*CI_GENERATE, f"data_root={root}"]), show_progress=False)
    return root


@pytest.fixture(scope="session")
def ci_units_root(tmp_path_factory) -> Path:
    """A data_root holding ``datasets/ci_units`` (generate experiment=ci_units: 4 gearboxes
    x 2 baseline + 1 healthy + 1 severe state, 1 s), generated once per session. Read-only."""
    from gearml.datasets.generation import generate
    root = tmp_path_factory.mktemp("ci_units_root")
    generate(compose_config("generate", ["experiment=ci_units", f"data_root={root}", "executor.n_jobs=1"]),
             show_progress=False)
    return root


@pytest.fixture(scope="session")
def trained_models(ci_root) -> dict:
    """The session's trained models, in the sqlite store ``<ci_root>/mlflow.db``:

    * ``hgb``: experiment=train_ci model=hgb, registered as gearml-detector and
      gearml-grader version 1 with the alias ``candidate`` (the only versions there);
    * ``cnn``: the tiny CNN of CI_CNN, logged (runs:/<id>/detector, /grader), not registered.

    Each value is what :func:`gearml.training.run.train` returns (metrics, run_id,
    tracking_uri, registered). Read-only: a test that promotes, registers or deletes
    takes a copy of the store with ``store_copy``. Training also fills the dataset's
    feature cache (scalar features at window_s 0.5, 32x32 images), so copies of the
    dataset train in seconds.
    """
    from gearml.training.run import train
    hgb = train(train_cfg(ci_root, "model=hgb"))
    cnn = train(train_cfg(ci_root, *CI_CNN, "logger.register=false"))
    return {"root": ci_root, "tracking_uri": hgb["tracking_uri"], "hgb": hgb, "cnn": cnn}


@pytest.fixture(scope="session")
def ci_root_copy(tmp_path_factory, trained_models):
    """``ci_root_copy(name)``: a fresh data_root with its own copy of ``datasets/ci``
    (feature cache included, no MLflow store) for tests that write there."""
    src = trained_models["root"] / "datasets"

    def _copy(name: str = "ci_copy") -> Path:
        root = tmp_path_factory.mktemp(name)
        shutil.copytree(src, root / "datasets")
        return root

    return _copy


@pytest.fixture
def store_copy(trained_models, tmp_path) -> str:
    """Tracking URI of a private copy of the session store (same runs, versions and
    aliases; artifacts still read from the session's): for tests that change the registry."""
    db = Path(trained_models["tracking_uri"][len("sqlite:///"):])
    for f in db.parent.glob(db.name + "*"):          # mlflow.db and any -wal/-shm beside it
        shutil.copy2(f, tmp_path / f.name)
    return f"sqlite:///{tmp_path / db.name}"
