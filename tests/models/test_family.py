"""Both model families satisfy the family interface on a tiny synthetic problem, and the
CNN estimator of train is the one of the rig experiments."""

import inspect

import numpy as np
import pandas as pd
import pytest

from gearml.models.boosting import BoostingConfig, BoostingFamily
from gearml.models.cnn import CNNConfig, CNNEstimator, CNNFamily
from gearml.models.evaluation import task_labels
from gearml.models.families import FAMILIES
from gearml.models.family import INPUT_KINDS, ModelFamily, Predictions, Split
from gearml.validation import rig

GRADES = [0, 3]


def _rows(n: int, rng) -> pd.DataFrame:
    """Windows of n/2 recordings: faulty ones (grade 3) have a larger RMS."""
    faulty = np.repeat(np.arange(n // 2) % 2 == 1, 2)
    return pd.DataFrame({
        "recording_id": np.repeat([f"r{i}" for i in range(n // 2)], 2), "window": np.tile([0, 1], n // 2),
        "fault_type": np.where(faulty, "pitting", "healthy"), "grade": np.where(faulty, 3, 0),
        "grade_name": np.where(faulty, "severe", "healthy"),
        "pitted_area_fraction": np.where(faulty, 0.2, 0.0),
        "time_rms": rng.normal(1.0, 0.1, n) + faulty, "time_kurtosis": rng.normal(3.0, 0.1, n)})


def _splits(family_cls, rng):
    out = []
    for n in (40, 20, 12):
        rows = _rows(n, rng)
        if family_cls.input_kind == "images":
            scale = rows.time_rms.to_numpy(np.float32)[:, None, None, None]
            inputs = scale * rng.standard_normal((n, 1, 8, 8)).astype(np.float32)
        else:
            inputs = rows
        out.append(Split(rows, inputs, task_labels(rows, GRADES)))
    return out


FITTED = {"boosting": lambda: BoostingFamily(BoostingConfig(n_estimators=10), seed=0, n_jobs=1),
          "cnn": lambda: CNNFamily(CNNConfig(channels=(4, 8), epochs=2, batch_size=8, num_threads=1), seed=0)}


def test_the_registry_holds_both_families_under_their_config_names():
    assert set(FAMILIES) == {"boosting", "cnn"}
    for name, cls in FAMILIES.items():
        assert cls.name == name and cls.input_kind in INPUT_KINDS
        for method in ("from_config", "fit", "calibrate", "predict", "log_diagnostics", "log_models"):
            assert callable(getattr(cls, method)), (name, method)
        # the same parameters as the interface (a family is called only through it)
        for method in ("fit", "calibrate", "predict", "log_diagnostics", "log_models"):
            assert list(inspect.signature(getattr(cls, method)).parameters) == \
                list(inspect.signature(getattr(ModelFamily, method)).parameters), (name, method)


@pytest.mark.parametrize("name", ["boosting", "cnn"])
def test_family_fits_and_predicts_probabilities(name):
    rng = np.random.default_rng(0)
    family = FITTED[name]()
    train, val, test = _splits(type(family), rng)
    epochs = []
    assert family.fit(train, val, len(GRADES), on_epoch=lambda e, r: epochs.append(e)) is family
    pred = family.predict(test.inputs)
    assert isinstance(pred, Predictions)
    assert pred.p_faulty.shape == (12,) and pred.grade_proba.shape == (12, 2) and pred.area.shape == (12,)
    assert np.all((pred.p_faulty >= 0) & (pred.p_faulty <= 1))
    assert np.all((pred.grade_proba >= 0) & (pred.grade_proba <= 1))
    np.testing.assert_allclose(pred.grade_proba.sum(1), 1.0, rtol=1e-5)
    assert np.all(np.isfinite(pred.area))
    assert epochs == ([0, 1] if name == "cnn" else [])


def test_from_config_reads_the_model_group_and_names_a_bad_setting():
    fam = CNNFamily.from_config({"name": "cnn", "family": "cnn", "channels": [8, 16], "epochs": 3}, 1, 2)
    assert fam.config == CNNConfig(channels=(8, 16), epochs=3, num_threads=2) and fam.seed == 1
    with pytest.raises(ValueError, match="model.global_pool = 'mean'"):
        CNNFamily.from_config({"global_pool": "mean"}, 0, 2)
    # a key of another family (set by an experiment file shared by all) is not the CNN's
    assert CNNFamily.from_config({"n_estimators": 20}, 0, 2).config == CNNConfig(num_threads=2)
    with pytest.raises(ValueError, match="cnn.chanels = .*not a CNN setting"):
        CNNConfig.from_dict({"chanels": [4]}, where="cnn")
    b = BoostingFamily.from_config({"name": "hgb", "family": "boosting", "kind": "hgb", "n_estimators": 5,
                                    "learning_rate": 0.1, "max_depth": None, "max_leaf_nodes": 7}, 0, 1)
    assert b.config == BoostingConfig("hgb", 5, 0.1, None, 7)
    with pytest.raises(ValueError, match="model.kind = 'catboost'"):
        BoostingFamily.from_config({"kind": "catboost", "n_estimators": 5, "learning_rate": 0.1,
                                    "max_leaf_nodes": 7}, 0, 1)


def test_train_and_the_rig_use_the_same_cnn_estimator():
    """One CNN class, one config: the rig's detection-only network is a CNNEstimator with
    a CNNConfig (area loss off), as is the one inside train's CNN family."""
    rng = np.random.default_rng(0)
    images = rng.standard_normal((16, 1, 8, 8)).astype(np.float32)
    y = np.tile([0, 1], 8)
    tiny = {"channels": [4], "epochs": 1, "batch_size": 8, "num_threads": 1}
    net = rig.cnn_fit(images, y, images[:4], y[:4], tiny, seed=0)
    assert type(net) is CNNEstimator and net.config.area_weight == 0.0
    assert rig._cnn_cfg(tiny).network == CNNConfig(channels=(4,), epochs=1, batch_size=8, num_threads=1,
                                                   area_weight=0.0)
    family = FITTED["cnn"]()
    train, val, _ = _splits(CNNFamily, rng)
    assert type(family.fit(train, val, 2).estimator_) is CNNEstimator
    # the rig's fine-tuning and AdaBN return fitted copies of the same class
    for out in (rig.fine_tune(net, images, y, tiny, 0), net.adapted_batchnorm(images)):
        assert type(out) is CNNEstimator and out.net_ is not net.net_
        assert rig.cnn_predict(out, images).shape == (16,)


def test_the_rig_block_in_conf_is_what_the_rig_ran_before(compose):
    """conf/rig/config.yaml's cnn block resolves to the rig's settings of old (channels
    8/16/32/32, 2 threads); train's conf/train/model/cnn.yaml keeps 8/16/32/64."""
    c = rig._cnn_cfg(compose("rig")["cnn"])
    assert c.network == CNNConfig(channels=(8, 16, 32, 32), epochs=30, patience=5, batch_size=64, lr=2e-3,
                                  dropout=0.2, num_threads=2, area_weight=0.0)
    assert (c.fine_tune_epochs, c.fine_tune_lr, c.val_fraction) == (10, 5e-4, 0.2)
    assert c.params() == {"channels": [8, 16, 32, 32], "epochs": 30, "patience": 5, "batch_size": 64,
                          "lr": 0.002, "dropout": 0.2, "num_threads": 2, "fine_tune_epochs": 10,
                          "fine_tune_lr": 0.0005, "val_fraction": 0.2}
    with pytest.raises(rig.RigConfigError, match=r"^cnn.weight_decay = 0.1: unknown setting"):
        rig._cnn_cfg({"weight_decay": 0.1})
    t = compose("train", ["model=cnn"])
    fam = CNNFamily.from_config(t["model"], t["seed"], t["trainer"]["num_threads"])
    assert fam.config.channels == (8, 16, 32, 64) and fam.config.area_weight == 10.0
