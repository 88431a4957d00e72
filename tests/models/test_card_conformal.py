"""The model card's conformal summary: round trip, absent on older cards, errors that name
the field."""

import pytest

from gearml.models.card import ConformalSummary, ModelCard, ModelCardError


def _card(**kw) -> ModelCard:
    fields = dict(family="boosting", model="hgb", features={"window_s": None},
                  grades=(0, 3), grade_names=("healthy", "severe"),
                  grade_area_fraction=((0.0, 0.0), (0.18, 0.26)), gear_pair="seed_19_48",
                  fs_hz=10_000.0, recording_duration_s=0.5, dataset_hash="abc", task="grade",
                  detect_threshold=0.42)
    return ModelCard(**{**fields, **kw})


SUMMARY = ConformalSummary(coverage=0.9, split="calibration", n_units=24, n_recordings=288,
                           calibration_set_coverage=0.903, calibration_area_coverage=0.91,
                           test_set_coverage=0.895, test_area_coverage=None, date="2026-12-16T21:00:00Z")


def test_conformal_summary_round_trips(tmp_path):
    card = _card(conformal=SUMMARY)
    back = ModelCard.read(card.write(tmp_path / "feature_config.json"))
    assert back == card and back.conformal.n_units == 24 and back.conformal.test_area_coverage is None
    assert back.for_task("detect").conformal == SUMMARY


def test_a_card_without_it_reads_none():
    d = _card().to_dict()
    d.pop("conformal")
    assert ModelCard.from_dict(d).conformal is None


def test_errors_name_the_file_and_the_field():
    d = _card(conformal=SUMMARY).to_dict()
    with pytest.raises(ModelCardError, match=r"card.json: field 'conformal.coverage' = 1.2: must be a probability"):
        ModelCard.from_dict({**d, "conformal": {**d["conformal"], "coverage": 1.2}}, "card.json")
    with pytest.raises(ModelCardError, match=r"card.json: field 'conformal.split' = 'test'"):
        ModelCard.from_dict({**d, "conformal": {**d["conformal"], "split": "test"}}, "card.json")
    with pytest.raises(ModelCardError, match=r"card.json: unknown field 'conformal.q'"):
        ModelCard.from_dict({**d, "conformal": {**d["conformal"], "q": 0.3}}, "card.json")
    short = {k: v for k, v in d["conformal"].items() if k != "date"}
    with pytest.raises(ModelCardError, match=r"card.json: field 'conformal'.*date"):
        ModelCard.from_dict({**d, "conformal": short}, "card.json")
