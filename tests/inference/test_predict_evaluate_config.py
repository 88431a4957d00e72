"""The typed configs of predict and evaluate: every config of conf/predict and conf/evaluate
converts with no key lost or renamed; a mistyped key names the closest one, a wrong-typed
value names its field (all before any model is loaded)."""

import pickle

import pytest

from gearml._app import config_groups
from gearml.common.config import to_dict
from gearml.datasets.config import DataConfig
from gearml.inference.evaluate import EvaluateConfig, EvaluateConfigError, RecordingsConfig, evaluate
from gearml.inference.predict import ExecutorConfig, PredictConfig, PredictConfigError, PredictRun, predict
from gearml.inference.recordings import ChannelsConfig, split_runtime
from predict_setup import _cfg


def test_predict_config_and_the_tests_config_convert_without_loss(compose, tmp_path):
    raw = compose("predict", [])
    cfg = PredictConfig.from_dict(raw)
    assert to_dict(cfg) == raw
    assert cfg.channels == ChannelsConfig(0, None, None) and cfg.executor == ExecutorConfig("local", -1, None, 2)
    assert cfg.large_file_bytes == 268435456 and cfg.fs_policy == "strict"
    over = compose("predict", ["input=[a.csv,b.csv]", "channels.acceleration=accel", "channels.tach=1",
                               "fs_hz=10000", "executor.kind=dask", "grader_uri=models:/g@champion"])
    typed = PredictConfig.from_dict(over)
    assert to_dict(typed) == over
    assert typed.input == ("a.csv", "b.csv") and typed.channels == ChannelsConfig("accel", 1, None)
    assert typed.fs_hz == 10_000.0 and isinstance(typed.fs_hz, float)
    # the inference tests' own config (no executor, large_file_bytes...: the serial, unstreamed defaults)
    settings, cwd = split_runtime(_cfg(tmp_path, {"tracking_uri": "sqlite:///x.db"}, tmp_path, tmp_path / "o.csv"))
    assert "_cwd" not in settings and cwd == tmp_path
    small = PredictConfig.from_dict(settings)
    assert {k: v for k, v in to_dict(small).items() if k in settings} == settings
    assert small.executor.n_jobs == 1 and small.large_file_bytes == 0


def test_predict_run_is_picklable_for_worker_processes():
    run = PredictRun(PredictConfig.from_dict({"input": ["a"], "channels": {"acceleration": 0, "tach": 1}}),
                     "sqlite:///x.db", {"/a": {"file": "a", "fs_hz": 1.0}}, None)
    assert pickle.loads(pickle.dumps(run)) == run


@pytest.mark.parametrize("group,option", [(g, o) for g, options in config_groups("evaluate").items()
                                          for o in options])
def test_every_evaluate_option_converts_without_loss(compose, group, option):
    raw = compose("evaluate", [f"{group}={option}"])
    cfg = EvaluateConfig.from_dict(raw)
    assert to_dict(cfg) == raw
    assert isinstance(cfg.data, RecordingsConfig if group == "recordings" else DataConfig)


def test_evaluate_data_of_recordings_and_of_a_dataset(compose):
    cfg = EvaluateConfig.from_dict(compose("evaluate", ["recordings=mcc5_thu", "data.root=/x",
                                                        "data.grade_map={0:0,1:1,2:1}"]))
    assert cfg.data.layout == "mcc5_thu" and cfg.data.fs_hz == 12_800.0 and cfg.data.grade_map == {0: 0, 1: 1, 2: 1}
    assert cfg.data.channels == ChannelsConfig("gearbox_vibration_x", "speed", None)
    cfg = EvaluateConfig.from_dict(compose("evaluate", ["data=paper_full", "split=all"]))
    assert cfg.data.split.test_conditions[0] == (300.0, 8.0) and cfg.split == "all"
    # the evaluate tests' hand-written data mapping: labelled recordings, defaults for the rest
    rec = EvaluateConfig.from_dict({"data": {"manifest": "m.csv", "channels": {"acceleration": 0, "tach": 1}}}).data
    assert rec == RecordingsConfig(channels=ChannelsConfig(0, 1, None), manifest="m.csv")


@pytest.mark.parametrize("change,message", [
    (dict(inptu="x"), r"^inptu = 'x': unknown setting \(did you mean 'input'\?\)"),
    (dict(channels={"acceleraton": 0}), r"^channels\.acceleraton = 0: unknown setting \(did you mean 'acceleration'\?\)"),
    (dict(executor={"n_job": 2}), r"^executor\.n_job = 2: unknown setting \(did you mean 'n_jobs'\?\)"),
    (dict(fs_hz="fast"), r"^fs_hz = 'fast': must be a number"),
    (dict(channels={"tach": True}), r"^channels\.tach = True: must be int or str or null"),
    (dict(overwrite="yes"), r"^overwrite = 'yes': must be true or false"),
    (dict(fs_policy="loose"), r"^fs_policy = 'loose': must be one of \['strict', 'file', 'config'\]"),
    (dict(executor={"kind": "slurm"}), r"^executor\.kind = 'slurm': must be local or dask"),
    (dict(chunk_files=2.5), r"^chunk_files = 2\.5: must be an integer"),
])
def test_predict_config_errors_name_the_key_and_value(compose, change, message):
    raw = {**compose("predict", ["input=x.csv"]), "_cwd": "."}
    for key, value in change.items():
        raw[key] = {**raw[key], **value} if isinstance(value, dict) and key in raw else value
    with pytest.raises(PredictConfigError, match=message):
        predict(raw)    # before any model is loaded (the default model_uri is not in any store here)


def test_predict_without_input_is_a_usage_error(compose):
    with pytest.raises(PredictConfigError, match=r"^input = None: give a file, folder or glob"):
        predict({**compose("predict", []), "_cwd": "."})


@pytest.mark.parametrize("overrides,change,message", [
    (["recordings=manifest"], {"data": {"manifst": "m.csv"}},
     r"^data\.manifst = 'm\.csv': unknown setting \(did you mean 'manifest'\?\)"),
    (["recordings=phm2023"], {"data": {"channels": {"acceleration": 0, "tahc": 3}}},
     r"^data\.channels\.tahc = 3: unknown setting \(did you mean 'tach'\?\)"),
    ([], {"data": {"datset": "x"}}, r"^data\.datset = 'x': unknown setting \(did you mean 'dataset'\?\)"),
    ([], {"trainer": {"n_job": 1}}, r"^trainer\.n_job = 1: unknown setting \(did you mean 'n_jobs'\?\)"),
    ([], {"logger": {"eval_experimnt": "e"}}, r"^logger\.eval_experimnt = 'e': unknown setting \(did you mean 'eval_experiment'\?\)"),
    ([], {"modle_uri": "m"}, r"^modle_uri = 'm': unknown setting \(did you mean 'model_uri'\?\)"),
    (["recordings=manifest"], {"data": {"fs_hz": "high"}}, r"^data\.fs_hz = 'high': must be a number"),
    (["recordings=manifest"], {"data": {"grade_map": {0: "x"}}}, r"^data\.grade_map\.0 = 'x': must be an integer"),
    ([], {"trainer": {"progress": "no"}}, r"^trainer\.progress = 'no': must be true or false"),
    ([], {"data": {"split": {"test_conditions": [[300.0]]}}},
     r"^data\.split\.test_conditions\[0\] = \[300\.0\]: must be a list of 2 values"),
    ([], {"split": "val"}, r"^split = 'val': must be test or all"),
])
def test_evaluate_config_errors_name_the_key_and_value(compose, overrides, change, message):
    raw = {**compose("evaluate", overrides), "_cwd": "."}
    for key, value in change.items():
        raw[key] = {**raw[key], **value} if isinstance(raw.get(key), dict) else value
    with pytest.raises(EvaluateConfigError, match=message):
        evaluate(raw)   # before any model is loaded
