"""``python -m gearml.generate``: build a labelled dataset of simulated recordings.

A Hydra app on ``conf/generate/config.yaml``; the job is :func:`gearml.datasets.generation.generate`,
which resolves the config once into a :class:`gearml.datasets.design.GenerateConfig`.
"""

from gearml._app import run_hydra_app
from gearml.datasets.generation import ConfigError, generate


def main() -> None:
    run_hydra_app("generate", generate, (ConfigError,))


if __name__ == "__main__":
    main()
