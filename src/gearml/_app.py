"""Shared entry-point plumbing for the Hydra apps (generate, train, evaluate, predict)."""

from __future__ import annotations

import sys
from pathlib import Path

CONF_DIR = str(Path(__file__).resolve().parents[2] / "conf")
EXIT_CONFIG_ERROR = 2


def run_hydra_app(config_name: str, job, errors: tuple[type[BaseException], ...]) -> None:
    """Run ``job(plain_cfg)`` as a Hydra app on ``conf/<config_name>.yaml``.

    The resolved config is passed as a plain dict with ``_cwd`` (the directory the command
    was started in), ``_overrides`` (the command-line overrides) and ``_hydra_dir`` (this
    run's ``.hydra`` folder). Any of ``errors`` is printed as ``error: ...`` with exit
    code 2 (usage / config error).
    """
    import hydra
    from omegaconf import OmegaConf

    @hydra.main(version_base="1.3", config_path=CONF_DIR, config_name=config_name)
    def main(cfg) -> None:
        from hydra.core.hydra_config import HydraConfig
        from hydra.utils import get_original_cwd
        plain = OmegaConf.to_container(cfg, resolve=True)
        plain["_cwd"] = get_original_cwd()
        hc = HydraConfig.get()
        plain["_overrides"] = list(hc.overrides.task)
        plain["_hydra_dir"] = (str(Path(hc.runtime.output_dir) / hc.output_subdir)
                               if hc.output_subdir else None)
        try:
            job(plain)
        except errors as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(EXIT_CONFIG_ERROR)

    main()
