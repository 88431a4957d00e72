"""Shared entry-point plumbing for the Hydra apps (generate, train, evaluate, predict, rig,
detectability).

Each app has its own config tree ``conf/<app>/``: ``config.yaml`` and one folder per config
group, one YAML per option. Groups that several apps use live once in ``conf/shared/`` and are
linked into each app that uses them (``conf/train/data -> ../shared/data``; every app links
``hydra``, the Hydra settings they share). A group option that only another app's tree has
(``python -m gearml.train experiment=ci``) is refused before Hydra composes, naming its app;
a ``KEY=VALUE`` whose key the composed config lacks (``channel.acceleration=a1``) is refused
naming the closest key there is (Hydra itself would exit 1 suggesting ``+channel...``).
"""

from __future__ import annotations

import difflib
import sys
from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
EXIT_CONFIG_ERROR = 2


class OtherAppConfigError(ValueError):
    """A ``GROUP=OPTION`` override that this app's config tree lacks (e.g. another app's)."""


class UnknownKeyError(ValueError):
    """A ``KEY=VALUE`` (or ``~KEY``) override naming a key the app's composed config lacks."""


def apps() -> list[str]:
    """The apps with a config tree: the folders of ``conf/`` holding a ``config.yaml``."""
    return sorted(p.parent.name for p in CONF_DIR.glob("*/config.yaml"))


def config_groups(app: str) -> dict[str, list[str]]:
    """``{group: options}`` of ``conf/<app>/`` (Hydra's own ``hydra`` group left out)."""
    return {g.name: sorted(p.stem for p in g.glob("*.yaml"))
            for g in sorted((CONF_DIR / app).iterdir()) if g.is_dir() and g.name != "hydra"}


def check_overrides(app: str, overrides) -> None:
    """Raise :class:`OtherAppConfigError` for a ``GROUP=OPTION`` that ``conf/<app>/`` lacks.

    Only overrides naming a group of some app are looked at (``model=cnn``, ``+gear=...``,
    sweeps ``model=hgb,cnn``); ``KEY.SUB=VALUE``, flags and sweep functions are Hydra's.
    """
    groups = {a: config_groups(a) for a in apps()}
    for arg in overrides:
        key, eq, value = arg.lstrip("+~").partition("=")
        key = key.split("@")[0]
        if not eq or not any(key in g for g in groups.values()) or set(value) & set("()[]{}"):
            continue
        for option in value.split(","):
            if option != "null" and option not in groups[app].get(key, ()):
                raise OtherAppConfigError(_not_here(app, key, option, groups))


def _not_here(app: str, key: str, option: str, groups: dict) -> str:
    """The error for ``key=option``, e.g. ``experiment=ci belongs to gearml.generate
    (conf/generate/experiment/ci.yaml); gearml.train's experiments: train_ci, tsa_cnn``."""
    owners = [(a, key) for a in groups if option in groups[a].get(key, ())]
    owners = owners or [(a, g) for a in groups for g, options in groups[a].items() if option in options]
    places = [f"gearml.{a} (conf/{a}/{g}/{option}.yaml" + ("" if g == key else f": {g}={option}") + ")"
              for a, g in owners]
    said = f"belongs to {', '.join(places)}" if owners else "is no option of any app"
    own = groups[app]
    if key in own:
        mine = f"gearml.{app}'s {'experiments' if key == 'experiment' else key + ' options'}: {', '.join(own[key])}"
    else:
        mine = f"gearml.{app} has no {key} group (its groups: {', '.join(own) or 'none'})"
    return f"{key}={option} {said}; {mine}"


def check_keys(app: str, overrides) -> None:
    """Raise :class:`UnknownKeyError` for a ``KEY=VALUE`` / ``~KEY`` whose key is not in the
    config ``conf/<app>`` composes with the overrides' group choices, naming the closest key.

    ``+KEY=VALUE`` (adding a key) is left to the typed configs, which name the closest field;
    ``hydra.*`` and group choices are Hydra's. A sweep's group choice (``model=hgb,cnn``) is
    checked against every option: the key must exist for each job of the sweep. Composes only
    when there is a key to check (about 0.2 s).
    """
    import itertools
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf
    parsed = OverridesParser.create().parse_overrides(list(overrides))
    groups = set(config_groups(app)) | {"hydra"}
    # the keys to look up: not group choices (``model=cnn``, ``~logger``), not Hydra's own
    keys = [o for o in parsed if not o.is_add() and not o.is_force_add() and "/" not in o.key_or_group
            and o.key_or_group not in groups and o.key_or_group.split(".")[0] != "hydra"]
    if not keys:
        return
    choices = [[f"{o.key_or_group}={v}" for v in (o.sweep_string_iterator() if o.is_sweep_override()
                                                 else [o.get_value_element_as_str()])]
               for o in parsed if o.key_or_group in groups - {"hydra"} and not o.is_delete()]
    for combo in itertools.product(*choices):
        cfg = _compose(app, combo)
        known = set(_dotted(OmegaConf.to_container(cfg, resolve=False)))
        for o in keys:
            key = o.key_or_group
            if key not in known and not _under_leaf(key, known):
                close = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.6)
                hint = (f"did you mean {close[0]}?" if close else
                        f"its top-level keys: {', '.join(sorted(k for k in known if '.' not in k))}")
                raise UnknownKeyError(f"{o.input_line}: gearml.{app} has no key {key!r}"
                                      + (f" (with {' '.join(combo)})" if combo else "") + f"; {hint}")


def _dotted(node, prefix: str = ""):
    """Every dotted key of a plain config (dict and list nodes included: ``channels``,
    ``channels.acceleration``, ``operating.speeds_rpm``)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield f"{prefix}{k}"
            yield from _dotted(v, f"{prefix}{k}.")


def _under_leaf(key: str, known: set) -> bool:
    """``operating.speeds_rpm.0`` or ``data.grade_map.3``: a key inside a list or a free-form
    dict value -- a leaf of the composed config that Hydra itself resolves."""
    parts = key.split(".")
    return any(".".join(parts[:i]) in known and not any(k.startswith(".".join(parts[:i]) + ".") for k in known)
               for i in range(1, len(parts)))


def _compose(app: str, overrides):
    from hydra import compose, initialize_config_dir
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF_DIR / app)):
        return compose("config", list(overrides))


def compose_config(app: str, overrides=()) -> dict:
    """The resolved config of ``conf/<app>/config.yaml`` with ``overrides``, as a plain dict
    (what the app's job receives, less ``_cwd``/``_overrides``/``_hydra_dir``)."""
    from hydra.errors import ConfigCompositionException
    from omegaconf import OmegaConf
    check_overrides(app, overrides)
    try:
        cfg = _compose(app, overrides)
    except ConfigCompositionException:
        check_keys(app, overrides)       # a missing key: say which one is meant
        raise
    return OmegaConf.to_container(cfg, resolve=True)


def run_hydra_app(app: str, job, errors: tuple[type[BaseException], ...]) -> None:
    """Run ``job(plain_cfg)`` as a Hydra app on ``conf/<app>/config.yaml``.

    The resolved config is passed as a plain dict with ``_cwd`` (the directory the command
    was started in), ``_overrides`` (the command-line overrides) and ``_hydra_dir`` (this
    run's ``.hydra`` folder). Another app's group option, a key the config lacks, or any of
    ``errors``, is printed as ``error: ...`` with exit code 2 (usage / config error).
    """
    import hydra
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    overrides = [a for a in sys.argv[1:] if not a.startswith("-")]
    try:
        check_overrides(app, overrides)
        check_keys(app, overrides)
    except (OtherAppConfigError, UnknownKeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(EXIT_CONFIG_ERROR)
    except HydraException as exc:     # an override Hydra cannot parse or compose: its message
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(EXIT_CONFIG_ERROR)

    @hydra.main(version_base="1.3", config_path=str(CONF_DIR / app), config_name="config")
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
