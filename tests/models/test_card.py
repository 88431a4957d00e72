"""The model card: JSON round trip, versions, legacy cards, errors that name the field."""

import json
import math

import pytest

from gearml.models.card import SCHEMA_VERSION, ModelCard, ModelCardError


def _card(**kw) -> ModelCard:
    fields = dict(family="boosting", model="hgb", features={"window_s": 0.5, "hop_s": None},
                  grades=(0, 3), grade_names=("healthy", "severe"),
                  grade_area_fraction=((0.0, 0.0), (0.18, 0.26)), gear_pair="seed_19_48",
                  fs_hz=10_000.0, recording_duration_s=0.5, dataset_hash="abc", task="detect",
                  detect_threshold=0.42)
    return ModelCard(**{**fields, **kw})


def test_round_trip_through_json_and_dict(tmp_path):
    card = _card()
    assert ModelCard.from_json(card.to_json()) == card
    assert ModelCard.from_dict(card.to_dict()) == card
    assert ModelCard.read(card.write(tmp_path / "feature_config.json")) == card
    d = json.loads(card.to_json())
    assert d["schema_version"] == SCHEMA_VERSION and list(d)[0] == "schema_version"
    assert d["grades"] == [0, 3] and d["grade_area_fraction"][1] == [0.18, 0.26]
    grader = card.for_task("grade")
    assert grader.task == "grade" and grader.detect_threshold == card.detect_threshold


def test_nan_area_range_of_a_grade_the_dataset_lacks_survives_the_round_trip():
    card = _card(grade_area_fraction=((0.0, 0.0), (math.nan, math.nan)))
    back = ModelCard.from_json(card.to_json())
    assert math.isnan(back.grade_area_fraction[1][0])


def test_a_newer_version_is_refused_naming_the_file(tmp_path):
    d = {**_card().to_dict(), "schema_version": SCHEMA_VERSION + 1}
    path = tmp_path / "feature_config.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ModelCardError, match=rf"{path}.*'schema_version' = {SCHEMA_VERSION + 1}.*"
                                             "retrain with python -m gearml.train"):
        ModelCard.read(path)


@pytest.mark.parametrize("field, value, why", [
    ("fs_hz", -1.0, "positive"), ("task", "area", "detect"), ("detect_threshold", 1.5, r"\[0, 1\]"),
    ("grades", ["a"], "integers"), ("grade_names", ["only one"], "one per grade"),
    ("grade_area_fraction", [[0.0, 0.1]], "pairs"), ("family", "", "non-empty")])
def test_an_invalid_field_names_file_field_and_value(tmp_path, field, value, why):
    path = tmp_path / "feature_config.json"
    path.write_text(json.dumps({**_card().to_dict(), field: value}))
    with pytest.raises(ModelCardError, match=rf"{path}: field '{field}' = .*{why}") as e:
        ModelCard.read(path)
    assert repr(value) in str(e.value)


def test_missing_and_unknown_fields_are_named():
    d = _card().to_dict()
    del d["gear_pair"]
    with pytest.raises(ModelCardError, match="card.json: missing field 'gear_pair'"):
        ModelCard.from_dict(d, "card.json")
    with pytest.raises(ModelCardError, match="unknown field 'colour' = 'red'"):
        ModelCard.from_dict({**_card().to_dict(), "colour": "red"})
    with pytest.raises(ModelCardError, match="not valid JSON"):
        ModelCard.from_json("{", "card.json")


def test_a_legacy_card_without_a_version_is_read_as_version_0():
    """Cards logged before the schema: no schema_version; the oldest also lack the
    threshold, the grade area ranges and the recording length (readers' defaults then)."""
    legacy = {"family": "cnn", "model": "cnn", "features": {"window_s": None}, "grades": [0, 3],
              "grade_names": ["healthy", "severe"], "gear_pair": "seed_19_48", "fs_hz": 10000.0,
              "dataset_hash": "abc", "task": "grade"}
    card = ModelCard.from_json(json.dumps(legacy))
    assert card.schema_version == 0 and card.task == "grade" and card.grades == (0, 3)
    assert card.detect_threshold == 0.5
    assert card.grade_area_fraction is None and card.recording_duration_s is None
    # a card of the last unversioned trainer: every field present, read as is
    full = {k: v for k, v in _card().to_dict().items() if k != "schema_version"}
    assert ModelCard.from_dict(full) == _card(schema_version=0)


def test_a_version_1_card_serves_the_cold_task_and_version_2_says_which():
    """Version 2 added ``monitoring``; a version-1 card (no such field) is a cold model."""
    v1 = {k: v for k, v in _card().to_dict().items() if k != "monitoring"} | {"schema_version": 1}
    assert ModelCard.from_dict(v1).monitoring == "cold"
    rel = _card(monitoring="baseline")
    assert ModelCard.from_json(rel.to_json()) == rel and rel.to_dict()["schema_version"] == SCHEMA_VERSION == 2
    with pytest.raises(ModelCardError, match=r"field 'monitoring' = 'relative': must be one of \['cold', 'baseline'\]"):
        _card(monitoring="relative")


def test_calibration_is_carried_and_a_card_without_it_is_uncalibrated():
    """``calibration`` names the map inside the logged detector; cards written before it
    existed (any version) had none."""
    cal = _card(calibration="sigmoid")
    assert ModelCard.from_json(cal.to_json()) == cal and cal.for_task("grade").calibration == "sigmoid"
    older = {k: v for k, v in _card().to_dict().items() if k != "calibration"}
    assert ModelCard.from_dict(older).calibration == "none"
    with pytest.raises(ModelCardError, match=r"field 'calibration' = 'platt': must be one of "
                                             r"\['none', 'sigmoid', 'isotonic'\]"):
        _card(calibration="platt")


def test_the_learned_modulation_subspace_is_carried_and_checked(tmp_path):
    """A features.modulation model's card carries its subspace (round trip); a card without
    the field reads as None; a subspace without the feature (or the reverse) or a malformed
    one is refused naming the field."""
    from gearml.features.modulation import N_BUMPS, ModulationSubspace
    import numpy as np
    sub = ModulationSubspace.fit(np.random.default_rng(0).standard_normal((20, 2 * N_BUMPS)), dims=2)
    card = _card(features={"modulation": True, "baseline": True}, modulation=sub.to_dict())
    back = ModelCard.read(card.write(tmp_path / "c.json"))
    assert ModulationSubspace.from_dict(back.modulation) == sub
    assert _card().modulation is None
    with pytest.raises(ModelCardError, match="'modulation'.*exactly when features.modulation"):
        _card(features={"modulation": True, "baseline": True})
    with pytest.raises(ModelCardError, match="'modulation'.*exactly when features.modulation"):
        _card(modulation=sub.to_dict())
    with pytest.raises(ModelCardError, match="'modulation'.*ModulationSubspace"):
        _card(features={"modulation": True}, modulation={"directions": [[1.0, 0.0]]})
