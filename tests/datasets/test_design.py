"""Design expansion and config validation (before any simulation)."""

import numpy as np
import pytest

from gearml.datasets.design import ConfigError, build_design, spec_faults
from gearml.physics.faults import pitted_area_fraction
from gearml.physics.geometry import gear_pair_preset


def test_default_config_is_the_demo_grid(compose):
    cfg = compose("generate")
    pair, specs = build_design(cfg)
    # 5 grades x 3 speeds x 3 torques x 1 SNR x 4 seeds, 2 s at 10 kHz
    assert len(specs) == 5 * 3 * 3 * 4 == 180
    assert {s["duration_s"] for s in specs} == {2.0} and {s["fs_hz"] for s in specs} == {10_000.0}
    assert len({s["recording_id"] for s in specs}) == 180
    assert {s["speed_rpm"] for s in specs} == {100.0, 300.0, 500.0}
    assert {s["torque_nm"] for s in specs} == {5.0, 8.0, 11.9}


def test_labels_match_the_pit_layout_and_grade_ranges(compose):
    cfg = compose("generate")
    pair, specs = build_design(cfg)
    ranges = {g["name"]: g["area_fraction"] for g in cfg["faults"]["grades"]}
    for s in specs:
        lo, hi = ranges[s["grade_name"]]
        assert lo <= s["pitted_area_fraction"] <= hi
        faults = spec_faults(s)
        if s["fault_type"] == "pitting":
            assert pitted_area_fraction(pair, faults[0].pits) == pytest.approx(s["pitted_area_fraction"])
            assert 0 <= s["faulty_tooth"] < 19 and s["n_pits"] == len(faults[0].pits)
        else:
            assert faults == () and s["faulty_tooth"] == -1


def test_design_is_deterministic_and_seeded(compose):
    a = build_design(compose("generate"))[1]
    b = build_design(compose("generate"))[1]
    c = build_design(compose("generate", ["seed=1"]))[1]
    assert a == b
    assert [s["recording_id"] for s in a] != [s["recording_id"] for s in c]


def test_random_design_and_broken_tooth(compose):
    cfg = compose("generate", ["design=random", "n_recordings=12", "faults=broken_tooth"])
    _, specs = build_design(cfg)
    assert len(specs) == 12
    assert {s["fault_type"] for s in specs} <= {"healthy", "broken_tooth"}


@pytest.mark.parametrize("overrides, match", [
    (["gear.preset=nope"], "gear.preset = 'nope'"),
    (["dynamics.preset=fast"], "dynamics.preset = 'fast'"),
    (["operating.speeds_rpm=[]"], "operating.speeds_rpm = \\[\\]: is empty"),
    (["operating.torques_nm=[-5.0]"], "operating.torques_nm\\[\\] = -5.0"),
    (["sensor.housing.resonance_range_hz=[6000,2000]"], "resonance_range_hz = \\[6000, 2000\\]: is in the wrong order"),
    (["sensor.snr_db=[20,-100]"], "sensor.snr_db\\[\\] = -100"),
    (["faults.pit_radius_m=[0.001,0.004]"], "faults.pit_radius_m = \\[0.001, 0.004\\]: pits up to"),
    (["faults.grades.1.area_fraction=[0.08,0.03]"], "faults.grades\\[1\\].area_fraction"),
    (["replicates=0"], "replicates = 0"),
    (["design=random"], "n_recordings = None"),
    (["sensor.fs_hz=12345"], "sensor.fs_hz = 12345"),
])
def test_invalid_configs_fail_naming_key_and_value(compose, overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_design(compose("generate", overrides))


def test_every_preset_config_group_composes(compose):
    for gear in ("seed_19_48", "seed_30_90", "spectraquest_32_80"):
        pair, specs = build_design(compose("generate", [f"gear={gear}", "experiment=ci"]))
        assert pair.name == gear and len(specs) == 4


def test_second_stage_tone_is_drawn_only_where_configured(compose):
    from gearml.datasets.design import spec_sensor
    _, demo = build_design(compose("generate"))
    assert not any(k.startswith("second_stage") for s in demo for k in s)
    assert spec_sensor(demo[0]).second_stage is None
    cfg = compose("generate", ["experiment=rig_sim"])
    _, specs = build_design(cfg)
    t = cfg["sensor"]["second_stage"]
    for s in specs:
        assert s["second_stage_order"] == 19.2 and s["second_stage_am_order"] == 0.3
        assert t["amplitude_ratio_range"][0] <= s["second_stage_amplitude_ratio"] <= t["amplitude_ratio_range"][1]
        assert len(s["second_stage_harmonic_weights"]) == t["n_harmonics"]
        assert t["am_depth_range"][0] <= s["second_stage_am_depth"] <= t["am_depth_range"][1]
    tone = spec_sensor(specs[0]).second_stage
    assert tone.amplitude_ratio == specs[0]["second_stage_amplitude_ratio"]
    # the tone is drawn last: switching it off leaves every other draw of a recording as it was
    cfg["sensor"]["second_stage"] = None
    _, off = build_design(cfg)
    for a, b in zip(specs, off):
        assert {k: v for k, v in a.items() if not k.startswith("second_stage") and k != "recording_id"} \
            == {k: v for k, v in b.items() if k != "recording_id"}
    with pytest.raises(ConfigError, match="sensor.second_stage.amplitude_ratio_range"):
        build_design(compose("generate", ["experiment=rig_sim",
                                          "sensor.second_stage.amplitude_ratio_range=[0.2,0.1]"]))


def test_bearing_stiffness_nuisance_moves_the_lateral_mode_only_where_configured(compose):
    import dataclasses
    from gearml.datasets.design import spec_dynamics
    from gearml.physics.dynamics import dynamic_preset, modal_analysis
    from gearml.physics.stiffness import mesh_stiffness
    base = compose("generate", ["experiment=ci"])
    _, plain = build_design(base)
    cfg = compose("generate", ["experiment=ci", "+dynamics.bearing_stiffness_scale_range=[0.25,4.0]"])
    _, scaled = build_design(cfg)
    # drawn last: everything else about each recording is unchanged
    for a, b in zip(plain, scaled):
        assert {k: v for k, v in b.items() if k not in ("bearing_stiffness_scale", "recording_id")} == \
               {k: v for k, v in a.items() if k != "recording_id"}
        assert 0.25 <= b["bearing_stiffness_scale"] <= 4.0 and "bearing_stiffness_scale" not in a
    pair = gear_pair_preset("seed_19_48")
    p0 = dynamic_preset("physical", pair, mesh_stiffness(pair).mean_n_per_m)
    assert spec_dynamics(plain[0], p0) is p0
    p4 = spec_dynamics({"bearing_stiffness_scale": 4.0}, p0)
    assert p4.kb1_n_per_m == 4 * p0.kb1_n_per_m and p4.cb2_n_s_per_m == pytest.approx(2 * p0.cb2_n_s_per_m)
    assert dataclasses.replace(p4, kb1_n_per_m=p0.kb1_n_per_m, kb2_n_per_m=p0.kb2_n_per_m,
                               cb1_n_s_per_m=p0.cb1_n_s_per_m, cb2_n_s_per_m=p0.cb2_n_s_per_m) == p0
    # the lateral modes move (4x stiffness: up to 2x in frequency), the gear pair does not
    f0 = modal_analysis(p0, pair).natural_frequency_hz
    f4 = modal_analysis(p4, pair).natural_frequency_hz
    assert (f4 / f0).max() > 1.3 and (f4 / f0).max() <= 2.0 + 1e-9
    # heavier gears: the mesh mode drops by about the inverse square root of the factor
    m4 = modal_analysis(spec_dynamics({"gear_mass_scale": 4.0}, p0), pair).natural_frequency_hz
    assert (m4 / f0).min() < 0.6
    with pytest.raises(ConfigError, match="bearing_stiffness_scale_range"):
        build_design(compose("generate", ["experiment=ci", "+dynamics.bearing_stiffness_scale_range=[0.0,2.0]"]))


def test_seed_rig_force_path_composes_and_is_absent_elsewhere(compose):
    """sensor=seed_rig: path_* keys in every spec, bound to each recording's own dynamics in
    spec_input; every other config has no path key (ids and hashes unchanged)."""
    import dataclasses as dc
    from gearml.datasets.design import spec_input, spec_pair_and_dynamics, spec_sensor
    from gearml.signals.transfer import force_path_preset
    _, demo = build_design(compose("generate", ["experiment=ci"]))
    assert not any(k.startswith("path_") for s in demo for k in s)
    assert spec_sensor(demo[0]).path is None
    cfg = compose("generate", ["experiment=ci", "sensor=seed_rig",
                               "+dynamics.bearing_stiffness_scale_range=[0.5,2.0]"])
    pair, specs = build_design(cfg)
    ref = force_path_preset("seed_rig")
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    for s in specs:
        assert (s["path_housing_mass_kg"], s["path_mount_stiffness_n_per_m"],
                s["path_damping_ratio"], s["path_drive"]) == \
            (ref.housing_mass_kg, ref.mount_stiffness_n_per_m, ref.damping_ratio, ref.drive)
        item = spec_input(s, pair, params)
        assert item.sensor.path == dc.replace(ref, pinion_mass_kg=item.dynamics.m1_kg,
                                              bearing_stiffness_n_per_m=item.dynamics.kb1_n_per_m,
                                              bearing_damping_n_s_per_m=item.dynamics.cb1_n_s_per_m)
        assert item.dynamics.kb1_n_per_m != params.kb1_n_per_m      # the nuisance-scaled bearing
    # explicit fields override the preset's
    cfg["sensor"]["path"] = {"preset": "seed_rig", "damping_ratio": 0.05}
    assert build_design(cfg)[1][0]["path_damping_ratio"] == 0.05


def test_force_path_ranges_draw_the_housing_mode_per_recording(compose):
    """sensor.path natural_frequency_range_hz / damping_range: each recording draws its
    housing mode in the ranges (k_h = m_h (2 pi f)^2) from a stream of its own: the other
    draws of every recording are those of the same design without the ranges."""
    import math
    cfg = compose("generate", ["experiment=ci", "sensor=seed_rig"])
    fixed = build_design(cfg)[1]
    cfg["sensor"]["path"] = {"preset": "seed_rig", "natural_frequency_range_hz": [400.0, 4000.0],
                             "damping_range": [0.02, 0.1]}
    specs = build_design(cfg)[1]
    f = np.array([math.sqrt(s["path_mount_stiffness_n_per_m"] / s["path_housing_mass_kg"]) / (2 * math.pi)
                  for s in specs])
    z = np.array([s["path_damping_ratio"] for s in specs])
    assert f.min() >= 400.0 and f.max() <= 4000.0 and np.unique(f.round(6)).size == len(specs)
    assert z.min() >= 0.02 and z.max() <= 0.1 and np.unique(z).size == len(specs)
    assert all(s["path_housing_mass_kg"] == 5.0 for s in specs)
    for a, b in zip(specs, fixed):
        assert {k: v for k, v in a.items() if not k.startswith("path_") and k != "recording_id"} == \
            {k: v for k, v in b.items() if not k.startswith("path_") and k != "recording_id"}
    assert build_design(cfg)[1] == specs  # reproducible from the seed
    assert compose("generate", ["experiment=rig_sim_errors_housing"])["sensor"]["path"][
        "natural_frequency_range_hz"] == [400.0, 4000.0]


def test_force_path_modes_are_drawn_after_the_first_and_build_a_modal_path(compose):
    """sensor.path.n_modes > 1: the first mode is what a one-mode path draws (same stream,
    drawn first); the further modes are drawn in the same ranges, their modal masses a
    log-uniform factor of the first's, and spec_input builds a ModalForcePath of them bound
    to the recording's dynamics. n_modes 1 is the one-mode path exactly."""
    import math
    from gearml.datasets.design import spec_input, spec_pair_and_dynamics
    from gearml.signals.transfer import ForcePath, ModalForcePath
    cfg = compose("generate", ["experiment=ci", "sensor=seed_rig"])
    cfg["sensor"]["path"] = {"preset": "seed_rig", "natural_frequency_range_hz": [400.0, 4000.0],
                             "damping_range": [0.02, 0.1]}
    one = build_design(cfg)[1]
    cfg["sensor"]["path"]["n_modes"] = 1
    assert build_design(cfg)[1] == one
    cfg["sensor"]["path"] |= {"n_modes": 3, "relative_mass_range": [0.3, 3.0]}
    pair, three = build_design(cfg)
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    for a, b in zip(three, one):
        assert {k: v for k, v in a.items() if "extra" not in k and k != "recording_id"} == \
            {k: v for k, v in b.items() if k != "recording_id"}
        m, k, z = (np.asarray(a[f"path_extra_{n}"]) for n in
                   ("housing_masses_kg", "mount_stiffnesses_n_per_m", "damping_ratios"))
        assert m.shape == k.shape == z.shape == (2,)
        f = np.sqrt(k / m) / (2 * math.pi)
        assert np.all((f >= 400.0) & (f <= 4000.0) & (z >= 0.02) & (z <= 0.1))
        assert np.all((m >= 0.3 * 5.0) & (m <= 3.0 * 5.0))
        path = spec_input(a, pair, params).sensor.path
        assert isinstance(path, ModalForcePath) and len(path.modes) == 3
        assert path.modes[1] == ForcePath(m[0], k[0], z[0]).with_source(spec_input(a, pair, params).dynamics)
    assert len({s["path_extra_housing_masses_kg"][0] for s in three}) == len(three)
    assert compose("generate", ["experiment=rig_sim_errors_casing"])["sensor"]["path"]["n_modes"] == 2


@pytest.mark.parametrize("path, match", [
    ({"preset": "seed_rig", "n_modes": 2}, "sensor.path.n_modes = 2: more than one mode needs"),
    ({"preset": "seed_rig", "n_modes": 0}, "sensor.path.n_modes = 0: must be an integer >= 1"),
    ({"preset": "seed_rig", "natural_frequency_range_hz": [400.0, 4000.0], "n_modes": 2,
      "relative_mass_range": [0.0, 2.0]}, r"sensor.path.relative_mass_range = \[0.0, 2.0\]"),
    ({"preset": "nope"}, "sensor.path.preset = 'nope'"),
    ({"housing_mass_kg": 5.0}, "sensor.path = "),
    ({"preset": "seed_rig", "damping_ratio": 1.5}, "sensor.path.damping_ratio = 1.5"),
    ({"preset": "seed_rig", "housing_mass_kg": -1.0}, "sensor.path.housing_mass_kg = -1.0"),
    ({"preset": "seed_rig", "drive": "x"}, "sensor.path.drive = 'x'"),
    ({"preset": "seed_rig", "mass": 1.0}, r"sensor.path.mass = 1.0: unknown setting; known: preset, "),
    (3, "sensor.path = 3"),
    ({"preset": "seed_rig", "natural_frequency_range_hz": [900.0, 400.0]},
     r"sensor.path.natural_frequency_range_hz = \[900.0, 400.0\]: is in the wrong order"),
    ({"preset": "seed_rig", "natural_frequency_range_hz": [0.0, 400.0]},
     "sensor.path.natural_frequency_range_hz = "),
    ({"preset": "seed_rig", "natural_frequency_range_hz": [400.0, 90000.0]},
     "below the integrator Nyquist"),
    ({"preset": "seed_rig", "damping_range": [0.02, 1.0]}, "sensor.path.damping_range = "),
])
def test_invalid_force_paths_fail_naming_key_and_value(compose, path, match):
    cfg = compose("generate", ["experiment=ci", "sensor=seed_rig"])
    cfg["sensor"]["path"] = path
    with pytest.raises(ConfigError, match=match):
        build_design(cfg)


def test_contact_extension_is_recorded_only_where_configured(compose):
    """dynamics.contact_extension: absent (none) leaves the specs as they were; loaded is
    recorded in every spec and reaches the simulation input; not with gear errors."""
    from gearml.datasets.design import spec_input, spec_pair_and_dynamics
    demo = build_design(compose("generate", []))[1]
    assert not any("contact_extension" in s for s in demo)
    cfg = compose("generate", ["experiment=seed_rig"])
    pair, specs = build_design(cfg)
    assert cfg["dynamics"]["contact_extension"] == "loaded"
    assert all(s["contact_extension"] == "loaded" for s in specs)
    # the same draws as sensor=seed_rig alone (the key is added, nothing drawn; the
    # experiment also names the plain-bearing dynamics and its housing mass)
    plain = build_design(compose("generate", ["sensor=seed_rig"]))[1]
    own = ("contact_extension", "recording_id", "dynamics", "path_housing_mass_kg",
           "path_mount_stiffness_n_per_m")
    strip = lambda s: {k: v for k, v in s.items() if k not in own}
    assert [strip(s) for s in specs] == [strip(s) for s in plain]
    assert {s["dynamics"] for s in specs} == {"seed_rig"}
    assert {s["path_housing_mass_kg"] for s in specs} == {3.0}
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    assert spec_input(specs[0], pair, params).contact_extension == "loaded"
    assert spec_input(demo[0], pair, params).contact_extension == "none"
    with pytest.raises(ConfigError, match="contact_extension"):
        build_design(compose("generate", ["experiment=seed_rig", "dynamics.contact_extension=ramp"]))
    # with gear errors the corner contact goes into the one-sided per-pair contact
    _, with_errors = build_design(compose("generate", ["experiment=seed_rig", "errors=iso1328"]))
    item = spec_input(with_errors[0], pair, params)
    assert item.has_errors and item.contact_extension == "loaded"


def test_shaft_excitation_is_drawn_only_where_configured(compose):
    from gearml.datasets.design import spec_sensor
    _, demo = build_design(compose("generate"))
    _, rig = build_design(compose("generate", ["experiment=rig_sim"]))
    assert not any(k.startswith("shaft_") for s in demo + rig for k in s)
    assert spec_sensor(demo[0]).shaft is None
    cfg = compose("generate", ["experiment=rig_sim_errors"])
    _, specs = build_design(cfg)
    sh = cfg["sensor"]["shaft"]
    for s in specs[:40]:
        assert s["shaft_rotor_orders"] == [1.0, 0.4, 0.3]
        assert all(sh["balance_grade_mm_s_range"][0] <= g <= sh["balance_grade_mm_s_range"][1]
                   for g in s["shaft_balance_grades_mm_s"])
        for f, (lo, hi) in zip(s["shaft_misalignment_forces_n"], sh["misalignment_force_n_ranges"]):
            assert lo <= f <= hi
    exc = spec_sensor(specs[0]).shaft
    assert exc.eccentricities_m == tuple(specs[0]["shaft_eccentricities_m"])
    # own random stream: switching it off leaves every other draw of a recording as it was
    cfg["sensor"]["shaft"] = None
    _, off = build_design(cfg)
    for a, b in zip(specs, off):
        assert {k: v for k, v in a.items() if not k.startswith("shaft_") and k != "recording_id"} \
            == {k: v for k, v in b.items() if k != "recording_id"}
    with pytest.raises(ConfigError, match="sensor.shaft.mount_mass_kg_range"):
        build_design(compose("generate", ["experiment=rig_sim_errors",
                                          "sensor.shaft.mount_mass_kg_range=[2.0,1.0]"]))
