"""``python -m gearml.train``: detect and grade pitting, tracked in MLflow.

A Hydra app on ``conf/train/config.yaml``; the job is :func:`gearml.training.run.train`,
which resolves the config into a :class:`~gearml.training.run.TrainConfig` before any work.
"""

from gearml._app import run_hydra_app
from gearml.training.run import TrainConfigError, train


def main() -> None:
    run_hydra_app("train", train, (TrainConfigError,))


if __name__ == "__main__":
    main()
