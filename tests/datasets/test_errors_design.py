"""The errors config group (issue #14): ISO 1328 classes drawn per recording, the spec keys
that redraw the deviations, validation naming key and value, and errors: none leaving every
existing design untouched."""

import numpy as np
import pytest

from gearml.datasets.design import ConfigError, build_design, spec_deviations, spec_input, \
    spec_pair_and_dynamics
from gearml.datasets.generation import _config_hash, _manifest, shard_labels
from gearml.physics.deviations import deviation_magnitudes, draw_pair_deviations

DEVIATION_COLUMNS = ("pinion_grade", "wheel_grade", "deviation_seed",
                     *(f"{g}_{k}" for g in ("pinion", "wheel")
                       for k in ("single_pitch_max_m", "cumulative_pitch_span_m", "runout_m",
                                 "profile_rms_m")))


def test_errors_none_is_the_default_and_adds_no_spec_key(compose):
    cfg = compose("generate")
    assert cfg["errors"] == {"kind": "none"}
    _, specs = build_design(cfg)
    assert not any(k in s for s in specs for k in (*DEVIATION_COLUMNS, "errors"))
    # nor does it move the config hash of a dataset made before the group existed
    old = {k: v for k, v in cfg.items() if k != "errors"}
    assert _config_hash(cfg, False) == _config_hash(old, False)
    assert _config_hash(compose("generate", ["errors=iso1328"]), True) != _config_hash(old, False)


def test_iso1328_draws_classes_per_recording_from_a_stream_of_its_own(compose):
    base = build_design(compose("generate", ["experiment=ci", "replicates=16"]))[1]
    cfg = compose("generate", ["experiment=ci", "replicates=16", "errors=iso1328"])
    assert cfg["errors"] == {"kind": "iso1328", "pinion_grade": [5, 8], "wheel_grade": [5, 8]}
    pair, specs = build_design(cfg)
    grades = np.array([[s["pinion_grade"], s["wheel_grade"]] for s in specs])
    assert grades.min() == 5 and grades.max() == 8 and set(grades.ravel()) == {5, 6, 7, 8}
    assert len({s["deviation_seed"] for s in specs}) == len(specs)
    for a, b in zip(base, specs):
        # every other draw of the recording is as without errors; new keys only
        assert {k: v for k, v in b.items() if k in a and k != "recording_id"} == \
            {k: v for k, v in a.items() if k != "recording_id"}
        assert set(b) - set(a) == {*DEVIATION_COLUMNS, "errors"} and b["recording_id"] != a["recording_id"]
    # the spec keys redraw the deviations exactly; the size labels are theirs
    s = specs[3]
    p, w = spec_deviations(s, pair)
    p2, w2 = draw_pair_deviations(pair, (s["pinion_grade"], s["wheel_grade"]), s["deviation_seed"])
    assert np.array_equal(p.single_pitch_deviation_m, p2.single_pitch_deviation_m)
    assert np.array_equal(w.profile_form_deviation_m, w2.profile_form_deviation_m)
    for gear, d in (("pinion", p), ("wheel", w)):
        for k, v in deviation_magnitudes(d).items():
            assert s[f"{gear}_{k}"] == v
    # a fixed class: one integer
    _, fixed = build_design(compose("generate", ["experiment=ci", "errors=iso1328",
                                                 "errors.pinion_grade=4", "errors.wheel_grade=[9,9]"]))
    assert {(s["pinion_grade"], s["wheel_grade"]) for s in fixed} == {(4, 9)}


def test_spec_input_carries_the_deviations_and_none_without_errors(compose):
    cfg = compose("generate", ["experiment=ci", "errors=iso1328"])
    pair, specs = build_design(cfg)
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    it = spec_input(specs[0], pair, params)
    assert it.has_errors and it.deviation_grades == (specs[0]["pinion_grade"], specs[0]["wheel_grade"])
    twin = spec_input(specs[-1], pair, params, faults=())
    assert twin.faults == () and twin.has_errors
    assert np.array_equal(twin.deviations[0].single_pitch_deviation_m,
                          spec_deviations(specs[-1], pair)[0].single_pitch_deviation_m)
    _, plain = build_design(compose("generate", ["experiment=ci"]))
    assert spec_input(plain[0], pair, params).deviations is None


def test_manifest_has_the_deviation_columns_only_with_errors(compose, tmp_path):
    _, plain = build_design(compose("generate", ["experiment=ci"]))
    assert not set(DEVIATION_COLUMNS) & set(_manifest(plain, 2).columns)
    _, specs = build_design(compose("generate", ["experiment=ci", "errors=iso1328"]))
    man = _manifest(specs, 2)
    assert set(DEVIATION_COLUMNS) <= set(man.columns)
    # separation_fraction comes from the shard sidecars (NaN where a shard has none)
    (tmp_path / "shards").mkdir()
    (tmp_path / "shards" / "shard-000001.json").write_text('{"separation_fraction": [0.25, 0.0]}')
    out = shard_labels(tmp_path, man)
    assert np.isnan(out.separation_fraction[:2]).all()
    assert out.separation_fraction[2:].tolist() == [0.25, 0.0]


@pytest.mark.parametrize("overrides, match", [
    (["errors.kind=gaussian"], "errors.kind = 'gaussian': unknown"),
    (["errors=iso1328", "errors.pinion_grade=[8,5]"], r"errors.pinion_grade = \[8, 5\]: is in the wrong order"),
    (["errors=iso1328", "errors.wheel_grade=[5,12]"], r"errors.wheel_grade = \[5, 12\]: class 12 is outside"),
    (["errors=iso1328", "errors.wheel_grade=0"], "errors.wheel_grade = 0: class 0 is outside"),
    (["errors=iso1328", "errors.pinion_grade=5.5"], "errors.pinion_grade = 5.5: classes must be integers"),
    (["errors=iso1328", "errors.pinion_grade=[5,6,7]"], r"errors.pinion_grade = \[5, 6, 7\]: must be"),
    (["errors=iso1328", "errors.pinion_grade=null"], "errors.pinion_grade = None: is required"),
    (["+errors.grade=5"], r"errors.grade = 5: unknown setting \(did you mean 'wheel_grade'\?\)"),
    (["+errors.pinion_grade=5"], r"errors = \['pinion_grade'\]: unknown keys for errors.kind = none"),
])
def test_invalid_errors_fail_naming_key_and_value(compose, overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_design(compose("generate", ["experiment=ci", *overrides]))


def test_error_experiments_are_the_originals_with_errors_on(compose):
    for name in ("paper_full", "rig_sim"):
        a, b = compose("generate", [f"experiment={name}"]), compose("generate", [f"experiment={name}_errors"])
        assert b["name"] == f"{name}_errors" and b["errors"]["kind"] == "iso1328"
        assert a["errors"] == {"kind": "none"}
        # rig_sim_errors also turns the shaft unbalance / misalignment lines on (sensor.shaft)
        b["sensor"].pop("shaft", None)
        assert {k: v for k, v in a.items() if k not in ("name", "output_dir", "errors")} == \
            {k: v for k, v in b.items() if k not in ("name", "output_dir", "errors")}
