"""gearml.validation.rig.RigConfig: conf/rig/config.yaml as typed objects (no key lost or
renamed, mistyped keys and wrong-typed values named)."""

from pathlib import Path

import pytest

from gearml._app import config_groups
from gearml.common.config import to_dict
from gearml.features.shaft_indicators import Shaft
from gearml.models.cnn import CNNConfig
from gearml.validation.rig import RigCNNConfig, RigConfig, RigConfigError, run

OPTIONS = [[]] + [[f"{g}={o}"] for g, opts in config_groups("rig").items() for o in opts]


@pytest.mark.parametrize("overrides", OPTIONS, ids=lambda o: ",".join(o) or "default")
def test_every_option_converts_without_losing_a_key(compose, overrides):
    raw = compose("rig", overrides)
    cfg = RigConfig.from_dict(raw)
    assert to_dict(cfg) == raw
    assert RigConfig.from_dict(to_dict(cfg)) == cfg


def test_the_default_config_typed(compose, tmp_path):
    cfg = RigConfig.from_dict(compose("rig", [f"data_root={tmp_path}"]))
    assert cfg.data.spr_range == (400.0, 470.0) and cfg.data.sim_dataset == f"{tmp_path}/datasets/rig_sim"
    assert cfg.data.real_path("/here") == Path("/here/../shared/data/spectraquest-gfd")
    assert cfg.data.sim_path("/here") == tmp_path / "datasets" / "rig_sim"       # absolute: kept
    assert cfg.indicators.shafts[1] == Shaft("intermediate", 0.4, 80, 1024)
    assert cfg.indicators.model_shafts == ("input", "intermediate")
    assert cfg.cnn.network == CNNConfig(channels=(8, 16, 32, 32), num_threads=2, area_weight=0.0)
    assert cfg.logger.experiment == "rig-validation" and cfg.features.revs_per_window == 16
    assert RigConfig() == RigConfig.from_dict({"data": {"sim_dataset": "data/datasets/rig_sim"}})


@pytest.mark.parametrize("override, message", [
    ("+data.chanel=a2", r"^data\.chanel = 'a2': unknown setting \(did you mean 'channel'\?\)"),
    ("+cnn.epoch=3", r"^cnn\.epoch = 3: unknown setting \(did you mean 'epochs'\?\)"),
    ("+image.hop_rev=0.5", r"^image\.hop_rev = 0.5: unknown setting \(did you mean 'hop_revs'\?\)"),
    ("+indicators.channel=[a1]", r"^indicators\.channel = \['a1'\]: unknown setting \(did you mean 'channels'\?\)"),
    ("+model=[hgb]", r"^model = \['hgb'\]: unknown setting \(did you mean 'models'\?\)"),
])
def test_a_mistyped_key_names_the_closest(compose, tmp_path, override, message):
    cfg = compose("rig", [f"data_root={tmp_path}", override])
    with pytest.raises(RigConfigError, match=message):
        run(cfg)


@pytest.mark.parametrize("override, message", [
    ("features.revs_per_window=many", r"^features\.revs_per_window = 'many': must be an integer"),
    ("data.spr_range=[400.0]", r"^data\.spr_range = \[400\.0\]: must be a list of 2 values"),
    ("cnn.lr=fast", r"^cnn\.lr = 'fast': must be a number"),
    ("cnn.channels=[]", r"^cnn\.channels = \(\): must be a non-empty list"),
    ("cnn.dropout=1.5", r"^cnn\.dropout = 1\.5: must be in \[0, 1\)"),
    ("seed=0.5", r"^seed = 0\.5: must be an integer"),
    ("logger.experiment=[a]", r"^logger\.experiment = \['a'\]: must be a string"),
    ("indicators.shafts=[{name:input,order:1.0,teeth:1}]", r"^Shaft\.teeth = 1: must be an integer >= 2"),
    ("indicators.shafts=[{name:input,order:1.0}]", r"^indicators\.shafts\[0\]\.teeth = None: required setting"),
    ("models=[svm]", r"^models entry 'svm': choose hgb, logreg or cnn"),
])
def test_a_wrong_value_names_field_and_value(compose, tmp_path, override, message):
    cfg = compose("rig", [f"data_root={tmp_path}", override])
    with pytest.raises(RigConfigError, match=message):
        run(cfg)


def test_runtime_keys_are_not_config(compose, tmp_path):
    """gearml._app's _cwd/_overrides/_hydra_dir pass beside the config, not into it."""
    cfg = compose("rig", [f"data_root={tmp_path}", "experiments=[bogus]"])
    with pytest.raises(RigConfigError, match="experiments entry 'bogus'"):
        run({**cfg, "_cwd": str(tmp_path), "_overrides": [], "_hydra_dir": None})
    with pytest.raises(RigConfigError, match="_cwd = "):
        RigConfig.from_dict({**cfg, "_cwd": str(tmp_path)})


def test_cnn_block_alone():
    assert RigCNNConfig().network == CNNConfig(num_threads=2, area_weight=0.0)
    with pytest.raises(ValueError, match=r"^cnn\.epochs = 0: must be at least 1"):
        RigCNNConfig(epochs=0)
