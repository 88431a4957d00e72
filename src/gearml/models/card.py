"""The model card: what a logged model needs to rebuild its inputs from recordings.

``python -m gearml.train`` writes one card per logged task model, as
``extra_files/feature_config.json`` beside the MLflow model; ``gearml.tracking.loading``
reads it back, and ``predict``/``evaluate`` use only the typed :class:`ModelCard`.

Versions (``schema_version``):

- ``calibration`` (any version): how the detector's P(faulty) was calibrated on the
  validation split (:mod:`gearml.models.calibration`); a card without it was written before
  calibration existed and is read as ``none``.
- **2**: adds ``monitoring``: ``cold`` (a recording of a gearbox never seen) or ``baseline``
  (the model's inputs compare the recording with its own unit's healthy baseline recordings,
  which inference must be given).
- **1**: every field written by train since the card was typed; read as ``monitoring`` cold.
- **0**: a card written before it had a version (no ``schema_version`` key). Such a card
  is *read* (compatibility path): its fields are the same, and the three that older
  trainers did not write take the values readers assumed then -- ``detect_threshold``
  0.5, ``grade_area_fraction`` and ``recording_duration_s`` absent (``None``: no area
  estimate from the grades, no windowing of longer files by the training length).

``training_ranges`` (the operating range of the training recordings: speed, torque,
sampling rate, duration; predict warns outside it) is optional in every version: a card
without it reads as ``None`` (no range check).

``conformal`` (:class:`ConformalSummary`: the conformal grade sets and area intervals of
:mod:`gearml.models.conformal` -- their target coverage, the calibration split, the
coverage measured on it and on the test split, and the date) is optional in every
version too: a card without it reads as ``None`` (no sets or intervals). The calibration
scores themselves are ``extra_files/conformal.json`` beside the grader.

``modulation`` (the learned directions of :class:`gearml.features.modulation.ModulationSubspace`,
as its ``to_dict``) is optional in every version: a model trained with
``features.modulation`` needs them to compute its ``rel_mod_z_max`` input; a card without
it reads as ``None``.

A newer version than :data:`SCHEMA_VERSION`, an unknown field, or a missing or invalid
value is a :class:`ModelCardError` naming the file, the field and the value.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from gearml.features.modulation import ModulationSubspace

__all__ = ["CALIBRATIONS", "CARD_FILE", "MONITORING", "RANGE_KEYS", "SCHEMA_VERSION", "TASKS",
           "ConformalSummary", "ModelCard", "ModelCardError", "operating_ranges"]

#: The card's file name among a logged model's ``extra_files``.
CARD_FILE = "feature_config.json"
#: The version this gearml writes (and the newest it reads).
SCHEMA_VERSION = 2
#: A card describes one task model: the detector or the grader.
TASKS = ("detect", "grade")

# the fields a version-0 card may lack, and the value readers assumed when it did
_LEGACY_DEFAULTS = {"detect_threshold": 0.5, "grade_area_fraction": None, "recording_duration_s": None}
#: the task every card before version 2 serves
_V1_DEFAULTS = {"monitoring": "cold"}
#: ModelCard.monitoring: what a model needs besides the recording
MONITORING = ("cold", "baseline")
#: ModelCard.calibration: the post-hoc map of P(faulty) inside the logged detector
CALIBRATIONS = ("none", "sigmoid", "isotonic")
#: ModelCard.training_ranges keys: [low, high] of the training recordings' operating points
RANGE_KEYS = ("speed_rpm", "torque_nm", "fs_hz", "duration_s")
#: fields a card of any version may lack, and the value it then has
_OPTIONAL = {"training_ranges": None, "conformal": None, "modulation": None}


class ModelCardError(ValueError):
    """A card that cannot be read; the message names the file, field and value."""


@dataclass(frozen=True, kw_only=True)
class ConformalSummary:
    """The conformal prediction a run's grader carries (:mod:`gearml.models.conformal`).

    ``split``: the units it was calibrated on -- ``calibration`` (held out of training,
    validation and test) or ``val`` (the validation units: only approximately
    exchangeable, they also chose the early stopping and the detector calibration);
    ``n_units`` of them (None: a split by condition, not by unit) and ``n_recordings``.
    Coverages are fractions of recordings whose true grade is in its set / true pitted
    area in its interval, on the calibration recordings themselves and on the run's test
    recordings (None where not measured). ``date``: when it was calibrated (ISO 8601).
    """

    coverage: float                   # target (nominal) coverage, e.g. 0.9
    split: str                        # calibration | val
    n_units: int | None
    n_recordings: int
    calibration_set_coverage: float
    calibration_area_coverage: float | None
    test_set_coverage: float | None
    test_area_coverage: float | None
    date: str
    # how the sets and intervals are made (gearml.models.conformal)
    method: str = "crepes split conformal: grade sets (hinge score), area intervals (absolute residual)"

    def __post_init__(self):
        def bad(name, why):
            raise ModelCardError(f"model card: field 'conformal.{name}' = {getattr(self, name)!r}: {why}")

        if not _number(self.coverage) or not 0.0 < self.coverage < 1.0:
            bad("coverage", "must be a probability in (0, 1)")
        if self.split not in ("calibration", "val"):
            bad("split", "must be calibration or val")
        if self.n_units is not None and (not isinstance(self.n_units, int) or isinstance(self.n_units, bool)
                                         or self.n_units < 1):
            bad("n_units", "must be a positive integer or null")
        if not isinstance(self.n_recordings, int) or isinstance(self.n_recordings, bool) or self.n_recordings < 1:
            bad("n_recordings", "must be a positive integer")
        for name in ("calibration_set_coverage", "calibration_area_coverage", "test_set_coverage",
                     "test_area_coverage"):
            v = getattr(self, name)
            if (v is not None or name == "calibration_set_coverage") and (
                    not _number(v) or not 0.0 <= v <= 1.0):
                bad(name, "must be a fraction in [0, 1]" + ("" if name == "calibration_set_coverage" else " or null"))
        if not isinstance(self.date, str) or len(self.date) < 10:
            bad("date", "must be an ISO 8601 date, e.g. 2026-05-01")
        if not isinstance(self.method, str):
            bad("method", "must be a string")


@dataclass(frozen=True, kw_only=True)
class ModelCard:
    """One logged task model's contract with inference (JSON field order as written)."""

    schema_version: int = SCHEMA_VERSION
    family: str                      # model.family: boosting, cnn, ... (a key of models.families)
    model: str                       # model.name, e.g. hgb
    features: dict                   # the features config the inputs were built with
    grades: tuple[int, ...]          # grade numbers, in the order of the grader's classes
    grade_names: tuple[str, ...]     # one per grade
    # pitted-area fraction range [low, high] of each grade: an area estimate (and its
    # spread) from the grade probabilities; None on version-0 cards that lack it
    grade_area_fraction: tuple[tuple[float, float], ...] | None
    gear_pair: str                   # gear-pair preset (tooth counts for TSA and features)
    fs_hz: float                     # sampling rate the model was trained at
    # length of the training recordings: a whole-recording model windows longer files by it
    recording_duration_s: float | None
    dataset_hash: str | None         # content hash of the training dataset
    task: str                        # detect or grade
    detect_threshold: float          # P(faulty) threshold chosen on the validation split
    # cold: the recording alone; baseline: the recording and its unit's healthy baseline
    monitoring: str = "cold"
    # the calibration of P(faulty) fitted on the validation split, inside the logged detector
    # (the grader's card carries the run's setting too); none: the raw probability
    calibration: str = "none"
    # [low, high] per RANGE_KEYS key over the training split's recordings; None: unknown
    # (cards written before the field): inference then cannot warn outside the range
    training_ranges: dict[str, tuple[float, float]] | None = None
    # the conformal grade sets and area intervals the grader carries; None: none
    conformal: ConformalSummary | None = None
    # the learned modulation subspace of a features.modulation model (ModulationSubspace.to_dict)
    modulation: dict | None = None

    def __post_init__(self):
        _validate(self, "model card")

    # --- serialisation -------------------------------------------------------------

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (tuples as lists)."""
        return json.loads(json.dumps(asdict(self)))

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)

    def write(self, path) -> Path:
        path = Path(path)
        path.write_text(self.to_json())
        return path

    @classmethod
    def from_dict(cls, d: dict, source: str = "model card") -> ModelCard:
        """A card from its dict; ``source`` (the file) is named in every error."""
        if not isinstance(d, dict):
            raise ModelCardError(f"{source}: a model card is a JSON object, got {type(d).__name__}")
        d = dict(d)
        version = d.pop("schema_version", 0)     # no version: written before cards had one
        if isinstance(version, bool) or not isinstance(version, int) or version < 0:
            raise ModelCardError(f"{source}: field 'schema_version' = {version!r}: must be a "
                                 "non-negative integer")
        if version > SCHEMA_VERSION:
            raise ModelCardError(f"{source}: field 'schema_version' = {version}: this gearml reads "
                                 f"model cards up to version {SCHEMA_VERSION}; upgrade gearml, or "
                                 "retrain with python -m gearml.train")
        if version == 0:
            d = {**_LEGACY_DEFAULTS, **d}
        if version < 2:
            d = {**_V1_DEFAULTS, **d}
        d.setdefault("calibration", "none")   # cards before calibration existed: uncalibrated
        d = {**_OPTIONAL, **d}
        names = {f.name for f in fields(cls)} - {"schema_version"}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ModelCardError(f"{source}: unknown field {unknown[0]!r} = {d[unknown[0]]!r} "
                                 f"for schema_version {version}")
        missing = sorted(names - set(d))
        if missing:
            raise ModelCardError(f"{source}: missing field {missing[0]!r} (schema_version {version})")
        try:
            return cls(schema_version=version, **_from_json_types(d))
        except ModelCardError as exc:   # re-worded with the file it came from
            raise ModelCardError(str(exc).replace("model card:", f"{source}:", 1)) from None

    @classmethod
    def from_json(cls, text: str, source: str = "model card") -> ModelCard:
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ModelCardError(f"{source}: not valid JSON ({exc})") from None
        return cls.from_dict(d, source)

    @classmethod
    def read(cls, path) -> ModelCard:
        return cls.from_json(Path(path).read_text(), str(path))

    def for_task(self, task: str) -> ModelCard:
        """The same card for the other task model of the run."""
        return replace(self, task=task)


#: RANGE_KEYS key -> the dataset manifest columns it spans (a speed profile's ends included)
_RANGE_COLUMNS = {"speed_rpm": ("speed_rpm", "start_speed_rpm", "end_speed_rpm"),
                  "torque_nm": ("torque_nm",), "fs_hz": ("fs_hz",), "duration_s": ("duration_s",)}


def operating_ranges(manifest) -> dict[str, tuple[float, float]]:
    """``training_ranges`` of a card: ``[min, max]`` of each :data:`RANGE_KEYS` quantity
    over the rows of a dataset manifest (a table with ``speed_rpm``, ``start_speed_rpm``,
    ``end_speed_rpm``, ``torque_nm``, ``fs_hz``, ``duration_s`` columns; those it lacks are
    left out)."""
    out = {}
    for key, cols in _RANGE_COLUMNS.items():
        vals = [float(v) for c in cols if c in manifest for v in manifest[c] if math.isfinite(float(v))]
        if vals:
            out[key] = (min(vals), max(vals))
    return out


def _from_json_types(d: dict) -> dict:
    """JSON lists back to the card's tuples (values are checked by the dataclass)."""
    out = dict(d)
    for k in ("grades", "grade_names"):
        if isinstance(out[k], list):
            out[k] = tuple(out[k])
    gaf = out["grade_area_fraction"]
    if isinstance(gaf, list):
        out["grade_area_fraction"] = tuple(tuple(r) if isinstance(r, list) else r for r in gaf)
    conf = out["conformal"]
    if isinstance(conf, dict):
        unknown = sorted(set(conf) - {f.name for f in fields(ConformalSummary)})
        if unknown:
            raise ModelCardError(f"model card: unknown field 'conformal.{unknown[0]}' = {conf[unknown[0]]!r}")
        try:
            out["conformal"] = ConformalSummary(**conf)
        except TypeError as exc:        # a missing field
            raise ModelCardError(f"model card: field 'conformal': {exc}") from None
    tr = out["training_ranges"]
    if isinstance(tr, dict):
        out["training_ranges"] = {k: tuple(v) if isinstance(v, list) else v for k, v in tr.items()}
    return out


def _as_written(v):
    """A value as the JSON file spells it (lists, not the card's tuples), for messages."""
    return [_as_written(x) for x in v] if isinstance(v, (list, tuple)) else v


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _validate(card: ModelCard, source: str) -> None:
    def bad(name: str, why: str):
        raise ModelCardError(f"{source}: field {name!r} = {_as_written(getattr(card, name))!r}: {why}")

    v = card.schema_version
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= SCHEMA_VERSION:
        bad("schema_version", f"must be an integer 0..{SCHEMA_VERSION}")
    for name in ("family", "model", "gear_pair"):
        if not isinstance(getattr(card, name), str) or not getattr(card, name):
            bad(name, "must be a non-empty string")
    if not isinstance(card.features, dict):
        bad("features", "must be a mapping (the features config)")
    if not isinstance(card.grades, tuple) or not card.grades or not all(
            isinstance(g, int) and not isinstance(g, bool) for g in card.grades):
        bad("grades", "must be a non-empty list of integers")
    if not isinstance(card.grade_names, tuple) or len(card.grade_names) != len(card.grades) \
            or not all(isinstance(n, str) for n in card.grade_names):
        bad("grade_names", f"must be {len(card.grades)} strings, one per grade")
    gaf = card.grade_area_fraction
    if gaf is not None and (not isinstance(gaf, tuple) or len(gaf) != len(card.grades) or not all(
            isinstance(r, tuple) and len(r) == 2 and all(_number(x) for x in r) for r in gaf)):
        bad("grade_area_fraction", f"must be {len(card.grades)} [low, high] pairs, one per grade")
    if not _number(card.fs_hz) or not card.fs_hz > 0:
        bad("fs_hz", "must be a positive number (Hz)")
    rd = card.recording_duration_s
    if rd is not None and (not _number(rd) or not rd > 0):
        bad("recording_duration_s", "must be a positive number (s) or null")
    if card.dataset_hash is not None and not isinstance(card.dataset_hash, str):
        bad("dataset_hash", "must be a string or null")
    if card.task not in TASKS:
        bad("task", f"must be one of {list(TASKS)}")
    if card.monitoring not in MONITORING:
        bad("monitoring", f"must be one of {list(MONITORING)}")
    if card.calibration not in CALIBRATIONS:
        bad("calibration", f"must be one of {list(CALIBRATIONS)}")
    t = card.detect_threshold
    if not _number(t) or math.isnan(t) or not 0.0 <= t <= 1.0:
        bad("detect_threshold", "must be a probability in [0, 1]")
    if card.conformal is not None and not isinstance(card.conformal, ConformalSummary):
        bad("conformal", "must be null or a mapping of the ConformalSummary fields")
    if card.modulation is not None:
        try:
            ModulationSubspace.from_dict(card.modulation)
        except (KeyError, TypeError, ValueError) as exc:
            bad("modulation", f"must be null or a ModulationSubspace mapping ({exc})")
    if bool(card.features.get("modulation")) != (card.modulation is not None):
        bad("modulation", "must be given exactly when features.modulation is true")
    tr = card.training_ranges
    if tr is not None and (not isinstance(tr, dict) or not set(tr) <= set(RANGE_KEYS) or not all(
            isinstance(r, tuple) and len(r) == 2 and all(_number(x) and math.isfinite(x) for x in r)
            and r[0] <= r[1] for r in tr.values())):
        bad("training_ranges", f"must be null or a mapping of {list(RANGE_KEYS)} to finite "
                               "[low, high] pairs, low <= high")
