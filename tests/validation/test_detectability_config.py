"""DetectabilityConfig: conf/detectability/ as a typed config, every option without loss."""

import pytest

from gearml._app import config_groups
from gearml.common.config import to_dict
from gearml.datasets.config import DataConfig, SplitConfig
from gearml.validation.detectability import DetectabilityConfig, DetectabilityConfigError, run


@pytest.mark.parametrize("option", config_groups("detectability")["data"])
def test_every_option_converts_without_loss(compose, option):
    raw = compose("detectability", [f"data={option}"])
    cfg = DetectabilityConfig.from_dict(raw)
    assert to_dict(cfg) == raw
    assert isinstance(cfg.data, DataConfig) and isinstance(cfg.data.split, SplitConfig)
    assert cfg.data.dataset.endswith(option) and cfg.split == "test" and cfg.max_recordings is None


def test_overrides_are_typed(compose):
    raw = compose("detectability", ["split=all", "max_recordings=5", "seed=3", "progress=false",
                                    "output=bound.csv", "data.split.val_replicates=[1]"])
    cfg = DetectabilityConfig.from_dict(raw)
    assert (cfg.split, cfg.max_recordings, cfg.seed, cfg.progress, cfg.output) == ("all", 5, 3, False, "bound.csv")
    assert cfg.data.split.val_replicates == (1,)
    assert cfg.data.split.test_conditions[0] == (300.0, 8.0)
    assert to_dict(cfg) == raw


def test_mistyped_key_names_the_closest(compose):
    raw = compose("detectability")
    with pytest.raises(DetectabilityConfigError,
                       match=r"^max_recording = 3: unknown setting \(did you mean 'max_recordings'\?\)"):
        DetectabilityConfig.from_dict({**raw, "max_recording": 3})
    data = {**raw["data"], "split": {**raw["data"]["split"], "val_replicate": [1]}}
    with pytest.raises(DetectabilityConfigError,
                       match=r"^data\.split\.val_replicate = \[1\]: unknown setting \(did you mean 'val_replicates'\?\)"):
        run({**raw, "data": data, "_cwd": "/tmp"})


@pytest.mark.parametrize("key, value, message", [
    ("split", "tset", r"^split = 'tset': must be one of \['test', 'val', 'train', 'all'\]"),
    ("progress", "yes", r"^progress = 'yes': must be true or false"),
    ("max_recordings", 2.5, r"^max_recordings = 2\.5: must be an integer"),
    ("seed", "zero", r"^seed = 'zero': must be an integer"),
    ("data", "demo", r"^data = 'demo': must be a mapping"),
])
def test_wrong_typed_value_names_field_and_value(compose, key, value, message):
    with pytest.raises(DetectabilityConfigError, match=message):
        run({**compose("detectability"), key: value})


def test_runtime_keys_are_context_and_a_missing_dataset_is_a_config_error(compose, tmp_path):
    raw = compose("detectability", ["data.dataset=nowhere"])
    cfg = {**raw, "_cwd": str(tmp_path), "_overrides": ["data.dataset=nowhere"], "_hydra_dir": None}
    with pytest.raises(DetectabilityConfigError, match=f"^data.dataset = '{tmp_path}/nowhere': "):
        run(cfg)
