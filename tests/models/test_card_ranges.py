"""ModelCard.training_ranges: written by train, optional in every card version, checked."""

import json

import pandas as pd
import pytest

from gearml.models.card import ModelCard, ModelCardError, operating_ranges


def _fields(**kw) -> dict:
    d = dict(family="boosting", model="hgb", features={"window_s": 0.5}, grades=(0, 3),
             grade_names=("healthy", "severe"), grade_area_fraction=((0.0, 0.0), (0.18, 0.26)),
             gear_pair="seed_19_48", fs_hz=10_000.0, recording_duration_s=0.5, dataset_hash="abc",
             task="detect", detect_threshold=0.42)
    return {**d, **kw}


def test_ranges_round_trip_and_old_cards_read_as_none(tmp_path):
    ranges = {"speed_rpm": (100.0, 500.0), "torque_nm": (8.0, 8.0), "fs_hz": (10_000.0, 10_000.0),
              "duration_s": (2.0, 4.0)}
    card = ModelCard(**_fields(training_ranges=ranges))
    back = ModelCard.read(card.write(tmp_path / "feature_config.json"))
    assert back == card and back.training_ranges["speed_rpm"] == (100.0, 500.0)
    assert json.loads(card.to_json())["training_ranges"]["duration_s"] == [2.0, 4.0]
    # a version-2 card written before the field, and a version-0 card: no range, no error
    v2 = {k: v for k, v in card.to_dict().items() if k != "training_ranges"}
    assert ModelCard.from_dict(v2).training_ranges is None
    v0 = {k: v for k, v in v2.items() if k not in ("schema_version", "monitoring")}
    assert ModelCard.from_dict(v0).training_ranges is None


@pytest.mark.parametrize("value", [{"speed_rpm": [500.0, 100.0]}, {"rpm": [1.0, 2.0]},
                                   {"speed_rpm": [1.0]}, {"fs_hz": [float("nan"), 1.0]}, [1, 2]])
def test_an_invalid_range_names_file_field_and_value(tmp_path, value):
    path = tmp_path / "feature_config.json"
    path.write_text(json.dumps({**ModelCard(**_fields()).to_dict(), "training_ranges": value}))
    with pytest.raises(ModelCardError, match=rf"{path}: field 'training_ranges' = .*low <= high"):
        ModelCard.read(path)


def test_operating_ranges_span_speed_profiles_and_skip_absent_columns():
    man = pd.DataFrame({"speed_rpm": [300.0, 300.0, 400.0], "start_speed_rpm": [300.0, 100.0, 400.0],
                        "end_speed_rpm": [300.0, 500.0, 400.0], "torque_nm": [8.0, 11.9, 8.0],
                        "fs_hz": 10_000.0, "duration_s": [4.0, 4.0, 2.0]})
    assert operating_ranges(man) == {"speed_rpm": (100.0, 500.0), "torque_nm": (8.0, 11.9),
                                     "fs_hz": (10_000.0, 10_000.0), "duration_s": (2.0, 4.0)}
    assert operating_ranges(man[["torque_nm"]]) == {"torque_nm": (8.0, 11.9)}
