"""gearml.training.run.TrainConfig: the train app's config as typed objects."""

from __future__ import annotations

import pytest

from gearml._app import config_groups
from gearml.common.config import to_dict
from gearml.datasets.config import DataConfig
from gearml.tracking.conventions import LoggerConfig
from gearml.training.run import RunContext, TrainConfig, TrainConfigError, TrainerConfig


def _options():
    """Every ``group=option`` of conf/train (experiments included), one at a time."""
    return [f"{g}={o}" for g, options in config_groups("train").items() for o in options]


@pytest.mark.parametrize("override", ["", *_options()])
def test_every_option_converts_without_losing_a_key(compose, override):
    raw = compose("train", [override] if override else [])
    cfg = TrainConfig.from_dict(raw)
    assert isinstance(cfg.data, DataConfig) and isinstance(cfg.logger, LoggerConfig)
    assert isinstance(cfg.trainer, TrainerConfig)
    assert to_dict(cfg) == raw
    assert cfg.model_name == raw["model"]["name"] and cfg.model_family == raw["model"]["family"]


def test_train_ci_values_are_typed(compose):
    cfg = TrainConfig.from_dict(compose("train", ["experiment=train_ci", "data_root=/tmp/x"]))
    assert cfg.data.split.test_conditions == ((500.0, 8.0),)
    assert cfg.data.path("/elsewhere").as_posix() == "/tmp/x/datasets/ci"
    assert cfg.trainer == TrainerConfig(n_jobs=-1, num_threads=2, progress=False)
    assert cfg.features["window_s"] == 0.5 and cfg.model["n_estimators"] == 20 and cfg.seed == 0


def test_runtime_keys_are_split_off(compose):
    raw = compose("train", [])
    public, ctx = RunContext.split({**raw, "_cwd": "/here", "_overrides": ["model=cnn"], "_hydra_dir": None})
    assert public == raw
    assert ctx == RunContext(cwd="/here", overrides=("model=cnn",), hydra_dir=None)
    assert RunContext.split(raw)[1] == RunContext()


@pytest.mark.parametrize("override, message", [
    ("+modle=1", r"^modle = 1: unknown setting \(did you mean 'model'\?\)"),
    ("+trainer.n_job=2", r"^trainer\.n_job = 2: unknown setting \(did you mean 'n_jobs'\?\)"),
    ("+logger.registr=false", r"^logger\.registr = False: unknown setting \(did you mean 'register'\?\)"),
    ("+data.split.val_replicate=[3]", r"^data\.split\.val_replicate = \[3\]: unknown setting "
                                      r"\(did you mean 'val_replicates'\?\)"),
])
def test_mistyped_key_names_the_closest(compose, override, message):
    with pytest.raises(TrainConfigError, match=message):
        TrainConfig.from_dict(compose("train", [override]))


@pytest.mark.parametrize("override, message", [
    ("trainer.num_threads=two", r"^trainer\.num_threads = 'two': must be an integer"),
    ("trainer.progress=maybe", r"^trainer\.progress = 'maybe': must be true or false"),
    ("seed=1.5", r"^seed = 1\.5: must be an integer"),
    ("logger.experiment=[a]", r"^logger\.experiment = \['a'\]: must be a string"),
    ("data.split.test_conditions=[[500.0]]", r"^data\.split\.test_conditions\[0\] = \[500\.0\]: "
                                             r"must be a list of 2 values"),
    ("model.family=forest", r"^model\.family = 'forest': must be boosting or cnn"),
])
def test_wrong_typed_value_names_field_and_value(compose, override, message):
    with pytest.raises(TrainConfigError, match=message):
        TrainConfig.from_dict(compose("train", [override]))


def test_wrong_typed_group_names_it(compose):
    raw = compose("train", [])
    with pytest.raises(TrainConfigError, match=r"^features = \['window_s'\]: must be a mapping"):
        TrainConfig.from_dict({**raw, "features": ["window_s"]})
    with pytest.raises(TrainConfigError, match=r"^model\.name = 3: must be a string"):
        TrainConfig.from_dict({**raw, "model": {**raw["model"], "name": 3}})


def test_train_reports_a_config_error_before_any_work(compose, tmp_path):
    from gearml.training.run import train
    raw = compose("train", ["trainer.n_jobs=all", f"data_root={tmp_path}"])
    with pytest.raises(TrainConfigError, match=r"^trainer\.n_jobs = 'all': must be an integer"):
        train({**raw, "_cwd": str(tmp_path)})
    assert not any(tmp_path.iterdir())              # no store, no dataset look-up


def test_family_settings_stay_the_familys_to_check(compose):
    from gearml.training.run import _family
    with pytest.raises(TrainConfigError, match=r"model\.global_pool"):
        _family(TrainConfig.from_dict(compose("train", ["model=cnn", "model.global_pool=mean"])))
