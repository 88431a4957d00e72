"""gearml.datasets.config and the shared logger group: every option converts without loss."""

import pytest

from gearml._app import config_groups
from gearml.common.config import from_dict, to_dict
from gearml.datasets.config import DataConfig
from gearml.tracking.conventions import LoggerConfig


@pytest.mark.parametrize("option", config_groups("train")["data"])
def test_data_options_convert_without_loss(compose, option):
    cfg = compose("train", [f"data={option}"])["data"]
    data = from_dict(DataConfig, cfg, owner="data")
    assert to_dict(data) == cfg
    assert data.path("/w").is_absolute()


def test_logger_converts_without_loss(compose):
    cfg = compose("train")["logger"]
    logger = from_dict(LoggerConfig, cfg, owner="logger")
    assert to_dict(logger) == cfg
    assert logger.uri("/tmp/gearml-x").startswith("sqlite:////tmp/gearml-x") or logger.tracking_uri


def test_mistyped_split_key_names_the_field():
    with pytest.raises(ValueError, match=r"data\.split\.val_replicate = \[3\]: unknown setting "
                                         r"\(did you mean 'val_replicates'\?\)"):
        from_dict(DataConfig, {"dataset": "x", "split": {"val_replicate": [3]}}, owner="data")
