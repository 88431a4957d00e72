"""The generate app's typed config (gearml.datasets.design.GenerateConfig): every option of
conf/generate/ converts without losing or renaming a key, mistyped keys and wrong-typed
values fail naming the key, and the dataset card keeps the config as resolved."""

import json

import pytest

from gearml._app import config_groups
from gearml.common.config import from_dict, to_dict
from gearml.datasets.design import (ConfigError, DynamicsConfig, GenerateConfig, as_dynamics_config,
                                    build_design)
from gearml.datasets.generation import generate

#: the overrides of the session's ci_root dataset (tests/conftest.py: CI_GENERATE)
CI_GENERATE = ["experiment=ci", "operating.speeds_rpm=[300.0,500.0]", "replicates=4"]

#: settings a config file leaves out when they are off (a new key would change the config
#: hash of every existing dataset) or that only another kind uses: the typed config holds
#: them at their defaults
UNSET = {"dynamics.bearing_stiffness_scale_range", "dynamics.gear_mass_scale_range", "dynamics.contact_extension",
         "units", "units.operating_points", "units.speed_range_rpm", "units.torque_range_nm",
         "sensor.second_stage", "sensor.path", "sensor.shaft",
         *(f"sensor.path.{k}" for k in ("housing_mass_kg", "mount_stiffness_n_per_m", "damping_ratio", "drive",
                                        "natural_frequency_range_hz", "damping_range", "n_modes",
                                        "relative_mass_range")),
         "errors.pinion_grade", "errors.wheel_grade",
         "executor.n_jobs", "executor.address", "executor.n_workers"}


def _options():
    return [f"{group}={option}" for group, options in config_groups("generate").items() for option in options]


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out[key] = v
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
    return out


def _given(typed: dict, raw: dict) -> dict:
    """``typed`` cut down to the keys of ``raw`` (nested mappings too)."""
    return {k: _given(typed[k], v) if isinstance(v, dict) and isinstance(typed[k], dict) else typed[k]
            for k, v in raw.items() if k in typed}


@pytest.mark.parametrize("option", _options())
def test_every_option_converts_without_losing_or_renaming_a_key(compose, option):
    raw = compose("generate", [option])
    cfg = GenerateConfig.from_dict(raw)
    back = to_dict(cfg)
    assert _given(back, raw) == raw                       # every key there, same value
    added = set(_flat(back)) - set(_flat(raw))
    assert added <= UNSET, added                          # nothing but unset settings added
    assert all(_flat(back)[k] is None for k in added if k.split(".")[0] != "executor")
    assert from_dict(GenerateConfig, back, error_cls=ConfigError) == cfg   # round trip
    # the design is the same from the typed config and from the plain dict
    if option.startswith(("gear=", "faults=", "errors=")):
        raw = compose("generate", [option, "experiment=ci"])
        assert build_design(GenerateConfig.from_dict(raw))[1] == build_design(raw)[1]


def test_the_groups_are_typed(compose):
    cfg = GenerateConfig.from_dict(compose("generate", ["experiment=rig_sim_errors", "sensor.fs_hz=10000",
                                                       "operating.speeds_rpm=[1800]"]))
    assert cfg.gear.pair().name == "spectraquest_32_80" and cfg.sensor.fs_hz == 10_000.0
    assert isinstance(cfg.sensor.fs_hz, float) and cfg.operating.speeds_rpm == (1800.0,)
    assert cfg.sensor.housing.resonance_range_hz == (2000.0, 6000.0) and cfg.sensor.housing.n_modes == 2
    assert cfg.sensor.second_stage.order == 19.2 and cfg.sensor.path is None
    assert cfg.errors.enabled and cfg.errors.classes() == ((5, 8), (5, 8))
    assert cfg.faults.broken_tooth.enabled and cfg.faults.grades[0].healthy
    assert cfg.executor.kind == "local" and cfg.executor.n_jobs == -1
    assert cfg.dynamics.nuisance_ranges() == () and cfg.sensor.snr_levels_db == (10.0, 20.0)
    # errors and broken_tooth: null is off
    raw = compose("generate", ["experiment=ci"])
    raw["errors"], raw["faults"]["broken_tooth"] = None, None
    cfg = GenerateConfig.from_dict(raw)
    assert not cfg.errors.enabled and not cfg.faults.broken_tooth.enabled
    # a dataset card's dynamics group (a plain dict) as a DynamicsConfig
    dyn = as_dynamics_config({"preset": "physical", "method": "rk4", "step_s": None})
    assert dyn == DynamicsConfig("physical", "rk4") and as_dynamics_config(dyn) is dyn


@pytest.mark.parametrize("overrides, match", [
    (["+replicate=3"], r"^replicate = 3: unknown setting \(did you mean 'replicates'\?\); known: gear, "),
    (["+sensor.housing.n_mode=2"], r"^sensor.housing.n_mode = 2: unknown setting \(did you mean 'n_modes'\?\)"),
    (["+executor.n_job=2"], r"^executor.n_job = 2: unknown setting \(did you mean 'n_jobs'\?\)"),
    (["+faults.broken_tooth.enable=true"], r"^faults.broken_tooth.enable = True: unknown setting \(did you mean 'enabled'\?\)"),
    (["+dynamics.bearing_stiffness_range=[0.5,2.0]"],
     r"^dynamics.bearing_stiffness_range = \[0.5, 2.0\]: unknown setting \(did you mean 'bearing_stiffness_scale_range'\?\)"),
])
def test_a_mistyped_key_fails_naming_the_closest_key(compose, tmp_path, overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_design(compose("generate", ["experiment=ci", *overrides]))
    with pytest.raises(ConfigError, match=match):   # the job: before anything is written
        generate(compose("generate", ["experiment=ci", f"data_root={tmp_path}", *overrides]), show_progress=False)
    assert not (tmp_path / "datasets").exists()


@pytest.mark.parametrize("overrides, match", [
    (["sensor.fs_hz=abc"], r"^sensor.fs_hz = 'abc': must be a number"),
    (["overwrite=maybe"], r"^overwrite = 'maybe': must be true or false"),
    (["faults.grades.0.grade=x"], r"^faults.grades\[0\].grade = 'x': must be an integer"),
    (["sensor.housing.n_modes=1.5"], r"^sensor.housing.n_modes = 1.5: must be an integer"),
    (["operating.speeds_rpm=300"], r"^operating.speeds_rpm = 300: must be a list"),
    (["executor.kind=slurm"], r"^executor.kind = 'slurm': must be local or dask"),
])
def test_a_wrong_typed_value_fails_naming_key_and_value(compose, tmp_path, overrides, match):
    with pytest.raises(ConfigError, match=match):
        generate(compose("generate", ["experiment=ci", f"data_root={tmp_path}", *overrides]), show_progress=False)
    assert not (tmp_path / "datasets").exists()


def test_the_card_records_the_config_as_resolved(compose, ci_root):
    """dataset.json's config is the resolved dict itself (the numbers as written, no
    defaults added): what train reads and what the config hash hashes."""
    raw = compose("generate", [*CI_GENERATE, f"data_root={ci_root}"])
    card = json.loads((ci_root / "datasets" / "ci" / "dataset.json").read_text())
    design = json.loads((ci_root / "datasets" / "ci" / "design.json").read_text())
    assert card["config"] == design["config"] == json.loads(json.dumps(raw))
    assert card["config"]["faults"]["grades"] == raw["faults"]["grades"]
