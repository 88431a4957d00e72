"""design=units: gearboxes over their life -- trajectories that only grow, nuisance drawn
once per unit, the baseline flagged -- and the grid designs' draws left as they were."""

import hashlib
import json

import numpy as np
import pandas as pd
import pytest

from gearml.datasets.design import ConfigError, build_design
from gearml.physics.faults import flank_x_at_radius_m
from gearml.physics.geometry import gear_pair_preset

UNIT_CONSTANT = ("snr_db", "housing_resonances_hz", "housing_damping_ratios", "housing_gains",
                 "speed_fluctuation_rel", "deviation_seed", "pinion_grade", "wheel_grade", "dynamics")


@pytest.fixture(scope="module")
def units():
    from gearml._app import compose_config
    cfg = compose_config("generate", ["experiment=demo_units_errors", "units.n_units=6"])
    pair, specs = build_design(cfg)
    return cfg, pair, pd.DataFrame(specs)


def test_every_unit_lives_its_states_at_every_operating_point(units):
    cfg, _, df = units
    u = cfg["units"]
    n_states = u["baseline_states"] + u["healthy_states"] + u["states_per_grade"] * 4
    assert df.unit_id.nunique() == 6 and len(df) == 6 * n_states * 2
    assert (df.groupby(["unit_id", "speed_rpm"]).state.nunique() == n_states).all()
    assert df.recording_id.is_unique and (df["index"] == np.arange(len(df))).all()
    base = df.state < u["baseline_states"]
    assert (df.baseline == base).all() and (df.fault_type[base] == "healthy").all()
    assert (df.n_baseline == np.where(base, u["baseline_states"] - 1, u["baseline_states"])).all()
    assert df.age.between(0, 1).all() and (df.groupby("unit_id").age.max() == 1).all()


def test_trajectories_are_monotone_and_pits_only_grow(units):
    """Within a unit the pitted area and the grade never fall; every pit of a state is in
    the next state at the same place, no smaller, no shallower; one tooth for life."""
    _, _, df = units
    pair = gear_pair_preset("seed_19_48")
    for (uid, speed), g in df.groupby(["unit_id", "speed_rpm"]):
        g = g.sort_values("state")
        assert g.pitted_area_fraction.is_monotonic_increasing and g.grade.is_monotonic_increasing
        assert g[g.fault_type == "pitting"].faulty_tooth.nunique() == 1
        pits = [p for p in g.pits if p]
        for before, after in zip(pits, pits[1:]):
            assert len(after) >= len(before)
            for (r0, d0, c0, z0), (r1, d1, c1, z1) in zip(before, after):
                x0, x1 = flank_x_at_radius_m(pair.pinion, c0), flank_x_at_radius_m(pair.pinion, c1)
                assert abs(x1 - x0) < 1e-9 and z1 == z0 and r1 >= r0 * (1 - 1e-12) and d1 >= d0
    # the same trajectory at both operating points
    a = df[df.speed_rpm == 300.0].sort_values(["unit_id", "state"]).pits.tolist()
    b = df[df.speed_rpm == 500.0].sort_values(["unit_id", "state"]).pits.tolist()
    assert a == b


def test_pitting_starts_between_the_inner_point_of_single_contact_and_the_pitch_line(units):
    """units.pit_nucleus defaults to lpstc_pitch: every unit's first pit (its nucleus, the
    first row of its first pitted state) is centred at a radius from the pinion's inner point
    of single-tooth contact (29.73 mm on the seed pair) to its pitch circle (30.40 mm)."""
    _, pair, df = units
    lo_mm, hi_mm = 29.73, pair.pinion.pitch_radius_m * 1e3
    first = df[df.fault_type == "pitting"].sort_values("state").groupby("unit_id").pits.first()
    centres_mm = np.array([p[0][2] for p in first]) * 1e3
    assert len(centres_mm) == 6 and np.all((centres_mm >= lo_mm - 0.005) & (centres_mm <= hi_mm + 1e-9)), centres_mm


def test_nuisance_is_drawn_once_per_unit_and_noise_per_recording(units):
    _, _, df = units
    for key in UNIT_CONSTANT:
        per_unit = df.groupby("unit_id")[key].apply(lambda s: len({json.dumps(v) for v in s}))
        assert (per_unit == 1).all(), key
    assert df.groupby("unit_id").housing_resonances_hz.first().map(tuple).nunique() == 6
    assert df.seed.is_unique and df.initial_angle_rad.nunique() == len(df)


def test_units_refuse_what_cannot_grow(compose):
    for override, match in (("faults.broken_tooth.enabled=true", "not with design=units"),
                            ("design=grid", "units = '...': is required with design=units and only then"),
                            ("units.n_units=0", r"units.n_units = 0: must be an integer >= 1"),
                            ("units.pit_nucleus=tip", r"units.pit_nucleus = 'tip': must be one of flank, lpstc_pitch"),
                            ("+units.n_unit=3", r"units.n_unit = 3: unknown setting \(did you mean 'n_units'\?\)")):
        with pytest.raises(ConfigError, match=match):
            build_design(compose("generate", ["experiment=ci_units", override]))
    cfg = compose("generate", ["experiment=ci_units"])
    cfg["faults"]["grades"].append({"name": "overlap", "grade": 4, "area_fraction": [0.2, 0.3]})
    with pytest.raises(ConfigError, match="overlap: a growing pit must pass them in order"):
        build_design(cfg)


@pytest.mark.parametrize("experiment, n, digest", [
    (None, 180, "86a4756f4c8b3228"), ("ci", 4, "b52d2f21e430c9f2"), ("rig_sim", 240, "a2f7f543af0d6524"),
    ("rig_sim_errors", 240, "17b9e29760cd8330"), ("paper_full", 1080, "32e2bf1a1f4daac9")])
def test_grid_designs_draw_exactly_as_before(compose, experiment, n, digest):
    """The draws factored out for units (housing, tone, shaft, deviations) keep every grid
    recording's spec: the digest of the recording ids pinned before the change."""
    _, specs = build_design(compose("generate", [f"experiment={experiment}"] if experiment else []))
    ids = json.dumps([s["recording_id"] for s in specs])
    assert len(specs) == n and hashlib.sha256(ids.encode()).hexdigest()[:16] == digest


@pytest.mark.parametrize("experiment, n, nucleus, digest", [
    ("demo_units", 720, "flank", "ad745be5c12efa5b"), ("demo_units_errors", None, "flank", "912ac313bc5a5b5f"),
    ("ci_units", 16, "flank", "6cf6972b6cbdb004"),
    ("demo_units", 720, None, "d4378d5545b393c0"), ("demo_units_errors", None, None, "715a71aa820eaf3c"),
    ("ci_units", 16, None, "0da6c176a3c791ba")])
def test_units_designs_draw_exactly_as_before(compose, experiment, n, nucleus, digest):
    """Per-unit duty points (units.operating_points) are drawn after every other unit draw:
    the units designs on the operating grid keep their recording ids. With
    ``units.pit_nucleus=flank`` they are the ids pinned before session 11; the default since
    then (pits start between the inner point of single contact and the pitch line) is pinned
    as well, so a change to either shows."""
    over = [f"experiment={experiment}"] + ([] if nucleus is None else [f"units.pit_nucleus={nucleus}"])
    _, specs = build_design(compose("generate", over))
    ids = json.dumps([s["recording_id"] for s in specs])
    assert n is None or len(specs) == n
    assert hashlib.sha256(ids.encode()).hexdigest()[:16] == digest


def test_fleet_units_run_at_their_own_duty_points(compose):
    """experiment=fleet: each unit draws two constant-speed points in the ranges once and
    records every state of its life there; units differ; SNR levels cycle over units."""
    cfg = compose("generate", ["experiment=fleet", "units.n_units=12"])
    _, specs = build_design(cfg)
    df = pd.DataFrame(specs)
    u = cfg["units"]
    n_states = u["baseline_states"] + u["healthy_states"] + 4 * u["states_per_grade"]
    assert len(df) == 12 * n_states * 2 and (df.speed_profile == "constant").all()
    points = df.groupby("unit_id").apply(lambda g: frozenset(zip(g.speed_rpm, g.torque_nm)),
                                         include_groups=False)
    assert (points.map(len) == 2).all() and points.nunique() == 12
    # every state at both points (so every monitored recording has its baseline there)
    assert (df.groupby(["unit_id", "speed_rpm", "torque_nm"]).state.nunique() == n_states).all()
    assert df.speed_rpm.between(200, 600).all() and df.torque_nm.between(5, 15).all()
    assert (df.n_baseline[~df.baseline] == u["baseline_states"]).all()
    assert sorted(df.groupby("unit_id").snr_db.first().value_counts().to_dict().items()) == \
        [(0.0, 3), (10.0, 3), (20.0, 3), (30.0, 3)]


def test_fleet_duty_point_settings_are_checked(compose):
    for override, match in (
            ("units.operating_points=0", r"units.operating_points = 0: must be an integer >= 1"),
            ("units.speed_range_rpm=null", r"units.speed_range_rpm = None: is required"),
            ("units.torque_range_nm=[15.0,5.0]", r"units.torque_range_nm"),
            ("operating.profiles=[constant,ramp]", r"operating.profiles = \['constant', 'ramp'\]: must be \[constant\]")):
        with pytest.raises(ConfigError, match=match):
            build_design(compose("generate", ["experiment=fleet", "units.n_units=4", override]))
    with pytest.raises(ConfigError, match="only with units.operating_points"):
        build_design(compose("generate", ["experiment=ci_units", "+units.speed_range_rpm=[200.0,600.0]"]))
