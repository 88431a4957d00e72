"""gearml.inference.recordings: scoring one recording (predict_file), its FileError
reasons, channel_specs and read_table."""

import numpy as np
import pytest

from gearml.common.config import from_dict
from gearml.inference.recordings import ChannelsConfig, RecordingSettings


def _settings(**kw) -> RecordingSettings:
    """The recording settings of a plain mapping, as predict and evaluate resolve theirs."""
    return from_dict(RecordingSettings, kw)


def test_streamed_file_with_a_whole_recording_model_is_refused(tmp_path):
    """Features over the whole recording would load a streamed file whole: a clear error."""
    from types import SimpleNamespace
    from gearml.io.streaming import open_recording
    from gearml.inference.recordings import FileError, predict_file
    from gearml.models.card import ModelCard
    np.save(tmp_path / "r.npy", np.random.default_rng(0).standard_normal((4000, 2)))
    card = ModelCard(family="boosting", model="hgb", features={"window_s": None, "hop_s": None},
                     grades=(0,), grade_names=("healthy",), grade_area_fraction=None,
                     gear_pair="seed_19_48", fs_hz=10_000.0, recording_duration_s=None,
                     dataset_hash=None, task="detect", detect_threshold=0.5)
    model = SimpleNamespace(card=card, input_kind="features", task="detect")
    cfg = _settings(channels={"acceleration": 0, "tach": 1, "speed": None}, fs_hz=10_000.0)
    with open_recording(tmp_path / "r.npy", channels=[0, 1], fs_hz=10_000.0) as rec:
        with pytest.raises(FileError) as e:
            predict_file(rec, model, None, cfg, None)
    assert e.value.reason == "too_large" and "window_s" in str(e.value)


@pytest.mark.parametrize("streamed", [False, True])
def test_whole_recording_model_windows_a_longer_file_by_its_training_length(tmp_path, streamed):
    """A model trained on 0.2 s recordings (features.window_s null) sees a 1 s file as five
    0.2 s windows, read whole or streamed, instead of one image of a different length."""
    from types import SimpleNamespace
    from gearml.io.readers import read_recording
    from gearml.io.streaming import open_recording
    from gearml.datasets.feature_cache import _merged
    from gearml.inference.recordings import predict_file
    from gearml.models.card import ModelCard
    rng = np.random.default_rng(0)
    np.save(tmp_path / "r.npy", np.c_[rng.standard_normal(10_000), np.zeros(10_000)])
    seen = []
    card = ModelCard(family="cnn", model="cnn", features=_merged(None), grades=(0,), grade_names=("healthy",),
                     grade_area_fraction=None, gear_pair="seed_19_48", fs_hz=10_000.0,
                     recording_duration_s=0.2, dataset_hash=None, task="detect", detect_threshold=0.5)
    model = SimpleNamespace(card=card, input_kind="images", task="detect",
                            predict_proba=lambda x: (seen.append(x.shape), np.tile([0.25, 0.75], (len(x), 1)))[1])
    cfg = _settings(channels={"acceleration": 0, "tach": None, "speed": None}, fs_hz=10_000.0, speed_rpm=300.0)
    if streamed:
        with open_recording(tmp_path / "r.npy", channels=[0], fs_hz=10_000.0) as rec:
            row = predict_file(rec, model, None, cfg, None)
    else:
        row = predict_file(read_recording(tmp_path / "r.npy", channels=[0], fs_hz=10_000.0), model, None, cfg, None)
    assert row["n_windows"] == 5 and row["window_s"] == pytest.approx(0.2)
    assert row["p_faulty"] == pytest.approx(0.75) and sum(s[0] for s in seen) == 5


def test_channel_specs_in_role_order():
    from gearml.inference.recordings import channel_specs
    assert channel_specs(ChannelsConfig(acceleration=2, tach=None, speed=0)) == [2, 0]
    assert channel_specs(ChannelsConfig("a", "t", "s")) == ["a", "t", "s"]
    assert channel_specs(ChannelsConfig(acceleration=1)) == [1]
    assert channel_specs(_settings(channels={"acceleration": "x", "tach": 3}).channels) == ["x", 3]


def test_read_table_by_extension(tmp_path):
    import pandas as pd
    from gearml.inference.recordings import read_table
    t = pd.DataFrame({"file": ["a.csv", "b.npy"], "grade": [0, 3]})
    t.to_csv(tmp_path / "m.CSV", index=False)
    t.to_parquet(tmp_path / "m.parquet", index=False)
    pd.testing.assert_frame_equal(read_table(tmp_path / "m.CSV"), t)
    pd.testing.assert_frame_equal(read_table(tmp_path / "m.parquet"), t)


def _model(task="detect", ranges=None, names=("healthy",)):
    from types import SimpleNamespace
    from gearml.datasets.feature_cache import _merged
    from gearml.models.card import ModelCard
    card = ModelCard(family="cnn", model="cnn", features=_merged(None), grades=tuple(range(len(names))),
                     grade_names=names, grade_area_fraction=ranges, gear_pair="seed_19_48", fs_hz=10_000.0,
                     recording_duration_s=0.2, dataset_hash=None, task=task, detect_threshold=0.6)
    return SimpleNamespace(card=card, input_kind="images", task=task,
                           predict_proba=lambda x: np.tile([0.25, 0.75], (len(x), 1)))


def _rec(fs_hz=None, n=2000, channels=1):
    from types import SimpleNamespace
    rng = np.random.default_rng(1)
    return SimpleNamespace(channels={f"c{i}": rng.standard_normal(n) for i in range(channels)},
                           fs_hz=fs_hz, metadata={}, path="r.npy")


@pytest.mark.parametrize("rec_fs,cfg,meta,reason", [
    (None, {"fs_hz": None, "speed_rpm": 300.0}, None, "missing_fs"),
    (8_000.0, {"fs_hz": None, "speed_rpm": 300.0}, None, "fs_mismatch"),
    (None, {"fs_hz": 10_000.0, "speed_rpm": 300.0}, {"fs_hz": 8_000.0}, "fs_mismatch"),   # manifest rate wins
    (10_000.0, {"fs_hz": None, "speed_rpm": None}, None, "missing_speed"),
])
def test_file_errors_name_their_reason(rec_fs, cfg, meta, reason):
    from gearml.inference.recordings import FileError, predict_file
    with pytest.raises(FileError) as e:
        predict_file(_rec(rec_fs), _model(), None, _settings(**cfg), meta)
    assert e.value.reason == reason


def test_row_sources_threshold_and_the_area_of_the_grade_mixture():
    """Speed from the manifest before the config; the card's threshold 0.6 against
    P(faulty) 0.75; the pitted area of grade probabilities [0.25, 0.75] over uniform ranges
    [0, 0] and [0.18, 0.26]: mean 0.75 * 0.22 = 0.165, variance
    0.75 * (0.08**2 / 12 + 0.22**2) - 0.165**2 = 0.009475."""
    from gearml.inference.recordings import predict_file
    cfg = _settings(fs_hz=10_000.0, speed_rpm=300.0)      # channels: acceleration 0 only
    grader = _model("grade", ranges=((0.0, 0.0), (0.18, 0.26)), names=("healthy", "severe"))
    row = predict_file(_rec(None), _model(), grader, cfg, {"speed_rpm": 450.0, "torque_nm": 7})
    assert row["speed_rpm"] == 450.0 and row["speed_source"] == "manifest"
    assert row["fs_hz"] == 10_000.0 and row["fs_source"] == "config" and not row["resampled"]
    assert row["p_faulty"] == pytest.approx(0.75) and row["faulty"] and row["threshold"] == 0.6
    assert row["torque_nm"] == 7.0 and row["n_windows"] == 1
    assert row["grade"] == "severe" and row["p_grade_severe"] == pytest.approx(0.75)
    assert row["pitted_area_fraction"] == pytest.approx(0.165)
    assert row["pitted_area_fraction_std"] == pytest.approx(np.sqrt(0.009475))
    np.testing.assert_allclose(row["_proba"], [0.25, 0.75])
    row = predict_file(_rec(None), _model(), None, cfg, None)
    assert row["speed_source"] == "config" and row["speed_rpm"] == 300.0 and "grade" not in row
