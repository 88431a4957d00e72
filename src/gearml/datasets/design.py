"""Dataset design: expand a generate config into one labelled spec per recording.

A spec is a plain JSON-able dict: everything needed to simulate the recording (pit
layout, operating point, nuisance parameters, seed) and every label a model or a user
may want. Each recording draws its random choices from its own
``SeedSequence([seed, index])``, so a spec depends only on the config and its position
in the design, never on how the work is split over processes.

The config is validated here, before any simulation, and every error names the config
key and the offending value.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from typing import Any, NoReturn

import numpy as np

from gearml.common.checks import fail
from gearml.physics.deviations import ISO1328_CLASSES, draw_pair_deviations, iso1328_tolerances
from gearml.physics.dynamics import dynamic_preset, DYNAMIC_PRESETS, METHODS
from gearml.physics.faults import (active_flank_x_range_m, BrokenTooth, Pit, PittedTooth, random_pitted_tooth)
from gearml.physics.geometry import GEAR_PAIR_PRESETS, GearPair, gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.signals.sensor import SensorModel, ShaftExcitation, ShaftLockedTone
from gearml.signals.transfer import DRIVES, FORCE_PATH_PRESETS, ForcePath, force_path_preset
from gearml.physics.stiffness import mesh_stiffness
from gearml.signals.simulate import SimulationInput, deviation_metadata

__all__ = ["ConfigError", "ERROR_KINDS", "build_design", "errors_enabled", "spec_deviations",
           "spec_dynamics", "spec_faults", "spec_speed", "spec_sensor", "validate_config"]

#: errors.kind: "none" (perfect gears, the linear model) or "iso1328" (drawn deviations)
ERROR_KINDS = ("none", "iso1328")
#: spawn key of the gear-deviation stream of a recording (SeedSequence([seed, index]))
_ERRORS_STREAM = 1328
#: spawn key of the shaft-excitation stream (sensor.shaft; ISO 21940 balance grades)
_SHAFT_STREAM = 21940


#: dynamics.<key>_range: per-recording log-uniform factors on the preset (see spec_dynamics)
_DYNAMIC_NUISANCE = ("bearing_stiffness_scale", "gear_mass_scale")


class ConfigError(ValueError):
    """A generate config that cannot be run; the message names the key and value."""


def _fail(key: str, value, why: str) -> NoReturn:
    """Raise a :class:`ConfigError` for config key ``key`` (the shared message format)."""
    fail("", key, value, why, cls=ConfigError)


def _num(key, value, lo=None, hi=None, allow_equal_lo=True):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(key, value, "must be a finite number")
    if lo is not None and (value < lo or (value == lo and not allow_equal_lo)):
        _fail(key, value, f"must be {'>=' if allow_equal_lo else '>'} {lo}")
    if hi is not None and value > hi:
        _fail(key, value, f"must be <= {hi}")
    return float(value)


def _range(key, value, lo=None, hi=None):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        _fail(key, value, "must be a [low, high] pair")
    a, b = (_num(key, v, lo, hi) for v in value)
    if a > b:
        _fail(key, value, "is in the wrong order: low must not exceed high")
    return a, b


def _list(key, value, nonempty=True):
    if not isinstance(value, (list, tuple)):
        _fail(key, value, "must be a list")
    if nonempty and not value:
        _fail(key, value, "is empty: the design would have no recordings")
    return list(value)


def validate_config(cfg: dict) -> GearPair:
    """Check a resolved generate config (plain dict); return its gear pair."""
    gear = cfg.get("gear", {}) or {}
    name = gear.get("preset")
    if name not in GEAR_PAIR_PRESETS:
        _fail("gear.preset", name, f"unknown; choose one of {sorted(GEAR_PAIR_PRESETS)}")
    pair = gear_pair_preset(name)

    dyn = cfg.get("dynamics", {}) or {}
    if dyn.get("preset") not in DYNAMIC_PRESETS:
        _fail("dynamics.preset", dyn.get("preset"), f"unknown; choose one of {sorted(DYNAMIC_PRESETS)}")
    if dyn.get("method") not in METHODS:
        _fail("dynamics.method", dyn.get("method"), f"unknown; choose one of {list(METHODS)}")
    if dyn.get("step_s") is not None:
        _num("dynamics.step_s", dyn["step_s"], 0, allow_equal_lo=False)
    for key in _DYNAMIC_NUISANCE:
        if dyn.get(key + "_range") is not None:
            lo, hi = _range(f"dynamics.{key}_range", dyn[key + "_range"], 0.0)
            if lo <= 0:
                _fail(f"dynamics.{key}_range", dyn[key + "_range"], "must be a [low, high] range of positive factors")

    faults = cfg.get("faults", {}) or {}
    grades = _list("faults.grades", faults.get("grades"), nonempty=False)
    seen = set()
    for i, g in enumerate(grades):
        key = f"faults.grades[{i}]"
        if not isinstance(g, dict) or not {"name", "grade", "area_fraction"} <= set(g):
            _fail(key, g, "must be a mapping with name, grade and area_fraction")
        if g["name"] in seen:
            _fail(f"{key}.name", g["name"], "is used by two grades")
        seen.add(g["name"])
        lo, hi = _range(f"{key}.area_fraction", g["area_fraction"], 0.0, 0.5)
        if (lo == 0.0) != (hi == 0.0):
            _fail(f"{key}.area_fraction", g["area_fraction"],
                  "must be [0, 0] (healthy) or strictly positive")
    r_lo, r_hi = _range("faults.pit_radius_m", faults.get("pit_radius_m"), 0.0)
    if r_lo <= 0:
        _fail("faults.pit_radius_m", faults.get("pit_radius_m"), "radii must be positive")
    jitter = _num("faults.pit_radius_jitter", faults.get("pit_radius_jitter", 0.0), 0.0, 0.9)
    d_lo, _ = _range("faults.pit_depth_m", faults.get("pit_depth_m"), 0.0)
    if d_lo <= 0:
        _fail("faults.pit_depth_m", faults.get("pit_depth_m"), "depths must be positive")
    # a pit of the largest radius must fit on the active flank of this pair
    x0, x1 = active_flank_x_range_m(pair)
    span = min(x1 - x0, pair.pinion.face_width_m)
    if any(float(g["area_fraction"][1]) > 0 for g in grades) and 2 * r_hi * (1 + jitter) > span:
        _fail("faults.pit_radius_m", faults.get("pit_radius_m"),
              f"pits up to {r_hi * (1 + jitter):.4g} m radius do not fit on the {name} pinion's "
              f"active flank ({x1 - x0:.4g} m high, {pair.pinion.face_width_m:.4g} m wide)")
    tooth = faults.get("tooth", "random")
    if tooth != "random" and not (isinstance(tooth, int) and 0 <= tooth < pair.pinion.teeth):
        _fail("faults.tooth", tooth, f"must be 'random' or a pinion tooth 0..{pair.pinion.teeth - 1}")
    broken = faults.get("broken_tooth", {}) or {}
    if broken.get("enabled"):
        if broken.get("gear") not in ("pinion", "wheel", "random"):
            _fail("faults.broken_tooth.gear", broken.get("gear"), "must be pinion, wheel or random")
        lo, hi = _range("faults.broken_tooth.remaining_width_fraction",
                        broken.get("remaining_width_fraction"), 0.0)
        if hi >= 1.0:
            _fail("faults.broken_tooth.remaining_width_fraction",
                  broken.get("remaining_width_fraction"), "must stay below 1")
    if not grades and not broken.get("enabled"):
        _fail("faults.grades", grades, "is empty and no broken tooth is enabled: nothing to generate")

    op = cfg.get("operating", {}) or {}
    for v in _list("operating.speeds_rpm", op.get("speeds_rpm")):
        _num("operating.speeds_rpm[]", v, 0, allow_equal_lo=False)
    for v in _list("operating.torques_nm", op.get("torques_nm")):
        _num("operating.torques_nm[]", v, 0)
    for v in _list("operating.profiles", op.get("profiles")):
        if v not in ("constant", "ramp"):
            _fail("operating.profiles[]", v, "must be constant or ramp")
    _num("operating.ramp_span", op.get("ramp_span", 0.5), 0.0, 1.5)
    _range("operating.speed_fluctuation_rel", op.get("speed_fluctuation_rel", [0.0, 0.0]), 0.0, 0.1)
    ia = op.get("initial_angle", "random")
    if ia != "random":
        _num("operating.initial_angle", ia)

    sen = cfg.get("sensor", {}) or {}
    fs = _num("sensor.fs_hz", sen.get("fs_hz"), 0, allow_equal_lo=False)
    step = dyn.get("step_s") or 1.0 / 160_000.0
    if abs(1.0 / (step * fs) - round(1.0 / (step * fs))) > 1e-9:
        _fail("sensor.fs_hz", fs, f"must divide the integrator rate 1/step_s = {1 / step:g} Hz")
    _num("sensor.duration_s", sen.get("duration_s"), 0, allow_equal_lo=False)
    snrs = sen.get("snr_db")
    snrs = [None] if snrs is None else _list("sensor.snr_db", snrs)
    for v in snrs:
        if v is not None:
            _num("sensor.snr_db[]", v, -40.0, 200.0)
    hous = sen.get("housing", {}) or {}
    n_modes = hous.get("n_modes", 1)
    if not isinstance(n_modes, int) or n_modes < 1:
        _fail("sensor.housing.n_modes", n_modes, "must be an integer >= 1")
    f_lo, f_hi = _range("sensor.housing.resonance_range_hz", hous.get("resonance_range_hz"), 0.0)
    if f_lo <= 0 or f_hi >= 0.5 / step:
        _fail("sensor.housing.resonance_range_hz", hous.get("resonance_range_hz"),
              f"must lie in (0, {0.5 / step:g}) Hz (below the integrator Nyquist)")
    _range("sensor.housing.damping_range", hous.get("damping_range"), 0.001, 0.5)
    _range("sensor.housing.gain_range", hous.get("gain_range"), 0.0)
    tone = sen.get("second_stage")
    if tone is not None:
        if not isinstance(tone, dict):
            _fail("sensor.second_stage", tone, "must be null or a mapping (order, n_harmonics, ...)")
        _num("sensor.second_stage.order", tone.get("order"), 0, allow_equal_lo=False)
        n_h = tone.get("n_harmonics", 3)
        if isinstance(n_h, bool) or not isinstance(n_h, int) or n_h < 1:
            _fail("sensor.second_stage.n_harmonics", n_h, "must be an integer >= 1")
        _range("sensor.second_stage.amplitude_ratio_range", tone.get("amplitude_ratio_range"), 0.0, 10.0)
        if _range("sensor.second_stage.harmonic_weight_range", tone.get("harmonic_weight_range"), 0.0)[1] <= 0:
            _fail("sensor.second_stage.harmonic_weight_range", tone.get("harmonic_weight_range"),
                  "must allow a weight above 0")
        _num("sensor.second_stage.am_order", tone.get("am_order"), 0, allow_equal_lo=False)
        _range("sensor.second_stage.am_depth_range", tone.get("am_depth_range"), 0.0, 0.99)

    _validate_path(sen.get("path"), step)
    _validate_shaft(sen.get("shaft"))
    _validate_errors(cfg.get("errors"), pair)

    design = cfg.get("design", "grid")
    if design not in ("grid", "random"):
        _fail("design", design, "must be grid or random")
    if design == "grid":
        reps = cfg.get("replicates", 1)
        if not isinstance(reps, int) or reps < 1:
            _fail("replicates", reps, "must be an integer >= 1")
    else:
        n = cfg.get("n_recordings")
        if not isinstance(n, int) or n < 1:
            _fail("n_recordings", n, "must be an integer >= 1 for design=random")
    seed = cfg.get("seed", 0)
    if not isinstance(seed, int) or seed < 0:
        _fail("seed", seed, "must be an integer >= 0")
    ss = cfg.get("shard_size", 16)
    if not isinstance(ss, int) or ss < 1:
        _fail("shard_size", ss, "must be an integer >= 1")
    return pair


def _grade_range(key: str, value) -> tuple[int, int]:
    """An ISO 1328 class (integer) or an inclusive [low, high] range of them."""
    vals = list(value) if isinstance(value, (list, tuple)) else [value, value]
    if len(vals) != 2:
        _fail(key, value, "must be a class 1..11 or a [low, high] range of classes")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, int):
            _fail(key, value, "classes must be integers (ISO 1328 flank tolerance classes 1..11)")
        if v not in ISO1328_CLASSES:
            _fail(key, value, f"class {v} is outside ISO 1328-1:2013's classes 1..11")
    if vals[0] > vals[1]:
        _fail(key, value, "is in the wrong order: low must not exceed high")
    return int(vals[0]), int(vals[1])


def errors_enabled(cfg: dict) -> bool:
    """Whether the config draws gear deviations (``errors.kind != none``)."""
    return ((cfg.get("errors") or {}).get("kind", "none")) != "none"


def _validate_errors(err, pair: GearPair) -> None:
    """``errors``: absent/null or ``kind: none`` (no other key), or ``kind: iso1328`` with
    ``pinion_grade`` and ``wheel_grade`` (a class or a [low, high] range of classes)."""
    if err is None:
        return
    if not isinstance(err, dict):
        _fail("errors", err, f"must be a mapping with kind: one of {list(ERROR_KINDS)}")
    kind = err.get("kind", "none")
    if kind not in ERROR_KINDS:
        _fail("errors.kind", kind, f"unknown; choose one of {list(ERROR_KINDS)}")
    allowed = {"kind"} if kind == "none" else {"kind", "pinion_grade", "wheel_grade"}
    unknown = sorted(set(err) - allowed)
    if unknown:
        _fail("errors", unknown, f"unknown keys for errors.kind = {kind}; allowed: {sorted(allowed)}")
    if kind == "none":
        return
    for gear in ("pinion", "wheel"):
        if err.get(f"{gear}_grade") is None:
            _fail(f"errors.{gear}_grade", None, "is required for errors.kind = iso1328")
        _grade_range(f"errors.{gear}_grade", err[f"{gear}_grade"])
        try:  # the standard's scope (teeth, diameter, module, face width)
            iso1328_tolerances(getattr(pair, gear), 5)
        except ValueError as exc:
            _fail("errors.kind", kind, f"the {pair.name} {gear} is outside ISO 1328-1:2013: {exc}")


_PATH_KEYS = ("housing_mass_kg", "mount_stiffness_n_per_m", "damping_ratio", "drive")


def _resolved_path(path: dict) -> dict:
    """``sensor.path`` as explicit fields: the preset's (if ``preset`` is given), overridden
    by any field set beside it."""
    out: dict[str, Any] = {}
    if path.get("preset") is not None:
        base = force_path_preset(path["preset"])
        out = {k: getattr(base, k) for k in _PATH_KEYS}
    out.update({k: path[k] for k in _PATH_KEYS if path.get(k) is not None})
    return out


def _validate_path(path, step: float) -> None:
    """``sensor.path``: absent or null (no force path), or a mapping with ``preset``
    (one of FORCE_PATH_PRESETS) and/or the fields of :class:`ForcePath`'s housing side."""
    if path is None:
        return
    if not isinstance(path, dict):
        _fail("sensor.path", path, "must be null or a mapping (preset, housing_mass_kg, "
              "mount_stiffness_n_per_m, damping_ratio, drive)")
    unknown = sorted(set(path) - {"preset", *_PATH_KEYS})
    if unknown:
        _fail("sensor.path", unknown, f"unknown keys; allowed: {['preset', *_PATH_KEYS]}")
    if path.get("preset") is not None and path["preset"] not in FORCE_PATH_PRESETS:
        _fail("sensor.path.preset", path["preset"], f"must be one of {sorted(FORCE_PATH_PRESETS)}")
    res = _resolved_path(path)
    missing = [k for k in _PATH_KEYS[:3] if k not in res]
    if missing:
        _fail("sensor.path", path, f"needs a preset or {missing}")
    m = _num("sensor.path.housing_mass_kg", res["housing_mass_kg"], 0, allow_equal_lo=False)
    k = _num("sensor.path.mount_stiffness_n_per_m", res["mount_stiffness_n_per_m"], 0, allow_equal_lo=False)
    z = _num("sensor.path.damping_ratio", res["damping_ratio"], 0, allow_equal_lo=False)
    if z >= 1.0:
        _fail("sensor.path.damping_ratio", res["damping_ratio"], "must lie in (0, 1)")
    if res.get("drive", "mesh_force") not in DRIVES:
        _fail("sensor.path.drive", res.get("drive"), f"must be one of {list(DRIVES)}")
    fn = math.sqrt(k / m) / (2 * math.pi)
    if fn >= 0.5 / step:
        _fail("sensor.path", path, f"natural frequency sqrt(k/m)/2pi = {fn:g} Hz must lie below "
              f"the integrator Nyquist {0.5 / step:g} Hz")


_SHAFT_KEYS = {"service_speed_rpm", "balance_grade_mm_s_range", "rotor_orders", "rotor_masses_kg",
               "misalignment_order", "misalignment_force_n_ranges", "mount_mass_kg_range",
               "mount_frequency_hz_range", "mount_damping_range"}


def _validate_shaft(sh) -> None:
    """``sensor.shaft``: absent or null (off), or the ranges of
    :meth:`gearml.signals.sensor.ShaftExcitation.randomized` (every key required)."""
    if sh is None:
        return
    if not isinstance(sh, dict):
        _fail("sensor.shaft", sh, f"must be null or a mapping with {sorted(_SHAFT_KEYS)}")
    if set(sh) != _SHAFT_KEYS:
        _fail("sensor.shaft", sorted(sh), f"keys must be exactly {sorted(_SHAFT_KEYS)}")
    _num("sensor.shaft.service_speed_rpm", sh["service_speed_rpm"], 0, allow_equal_lo=False)
    _range("sensor.shaft.balance_grade_mm_s_range", sh["balance_grade_mm_s_range"], 0.0, 4000.0)
    orders = _list("sensor.shaft.rotor_orders", sh["rotor_orders"])
    masses = _list("sensor.shaft.rotor_masses_kg", sh["rotor_masses_kg"])
    if len(orders) != len(masses):
        _fail("sensor.shaft.rotor_masses_kg", masses, "must hold one mass per rotor_orders entry")
    for v in orders:
        _num("sensor.shaft.rotor_orders[]", v, 0, allow_equal_lo=False)
    for v in masses:
        _num("sensor.shaft.rotor_masses_kg[]", v, 0, allow_equal_lo=False)
    _num("sensor.shaft.misalignment_order", sh["misalignment_order"], 0, allow_equal_lo=False)
    for i, r in enumerate(_list("sensor.shaft.misalignment_force_n_ranges",
                                sh["misalignment_force_n_ranges"], nonempty=False)):
        lo, hi = _range(f"sensor.shaft.misalignment_force_n_ranges[{i}]", r, 0.0)
        if lo == 0 and hi > 0:
            _fail(f"sensor.shaft.misalignment_force_n_ranges[{i}]", r,
                  "must be [0, 0] (no line) or strictly positive (log-uniform)")
    if _range("sensor.shaft.mount_mass_kg_range", sh["mount_mass_kg_range"], 0.0)[0] <= 0:
        _fail("sensor.shaft.mount_mass_kg_range", sh["mount_mass_kg_range"], "must be positive")
    if _range("sensor.shaft.mount_frequency_hz_range", sh["mount_frequency_hz_range"], 0.0)[0] <= 0:
        _fail("sensor.shaft.mount_frequency_hz_range", sh["mount_frequency_hz_range"], "must be positive")
    z = _range("sensor.shaft.mount_damping_range", sh["mount_damping_range"], 0.0, 0.99)
    if z[0] <= 0:
        _fail("sensor.shaft.mount_damping_range", sh["mount_damping_range"], "must lie in (0, 1)")


def _classes(faults: dict) -> list[dict]:
    """Fault classes in design order: the pitting grades, then the broken tooth."""
    classes = [{"fault_type": "healthy" if float(g["area_fraction"][1]) == 0 else "pitting",
                "grade": int(g["grade"]), "grade_name": str(g["name"]),
                "area_fraction": [float(v) for v in g["area_fraction"]]}
               for g in faults.get("grades", [])]
    broken = faults.get("broken_tooth", {}) or {}
    if broken.get("enabled"):
        classes.append({"fault_type": "broken_tooth", "grade": -1, "grade_name": "broken_tooth",
                        "area_fraction": [0.0, 0.0]})
    return classes


def _cells(cfg: dict) -> list[dict]:
    faults, op, sen = cfg["faults"], cfg["operating"], cfg["sensor"]
    snrs = sen.get("snr_db")
    snrs = [None] if snrs is None else list(snrs)
    factors = itertools.product(_classes(faults), op["profiles"], op["speeds_rpm"],
                                op["torques_nm"], snrs)
    return [{"cls": c, "profile": p, "speed_rpm": float(s), "torque_nm": float(t),
             "snr_db": None if n is None else float(n)} for c, p, s, t, n in factors]


def _recording_id(spec: dict) -> str:
    blob = json.dumps({k: v for k, v in spec.items() if k not in ("index", "recording_id")},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _spec(cfg: dict, pair: GearPair, index: int, cell: dict, replicate: int) -> dict:
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg["seed"]), index]))
    faults, op, sen = cfg["faults"], cfg["operating"], cfg["sensor"]
    cls = cell["cls"]
    spec: dict[str, Any] = {
        "index": index, "replicate": replicate,
        "fault_type": cls["fault_type"], "grade": cls["grade"], "grade_name": cls["grade_name"],
        "gear_pair": pair.name, "dynamics": cfg["dynamics"]["preset"],
    }
    tooth_cfg = faults.get("tooth", "random")
    tooth = int(rng.integers(pair.pinion.teeth)) if tooth_cfg == "random" else int(tooth_cfg)
    pits: list[list[float]] = []
    target = 0.0
    if cls["fault_type"] == "pitting":
        target = float(rng.uniform(*cls["area_fraction"]))
        radius = float(rng.uniform(*faults["pit_radius_m"]))
        depth = float(rng.uniform(*faults["pit_depth_m"]))
        layout = random_pitted_tooth(pair, target, radius, depth,
                                     seed=int(rng.integers(2**31)), tooth=tooth,
                                     radius_jitter=float(faults.get("pit_radius_jitter", 0.0)))
        pits = [[p.radius_m, p.depth_m, p.center_radius_m, p.center_z_m] for p in layout.pits]
    broken_gear, remaining = "", 1.0
    if cls["fault_type"] == "broken_tooth":
        b = faults["broken_tooth"]
        broken_gear = b["gear"] if b["gear"] != "random" else str(rng.choice(["pinion", "wheel"]))
        if broken_gear == "wheel":
            tooth = int(rng.integers(pair.wheel.teeth))
        remaining = float(rng.uniform(*b["remaining_width_fraction"]))
    spec.update({
        "faulty_tooth": tooth if cls["fault_type"] != "healthy" else -1,
        "faulty_gear": ("pinion" if cls["fault_type"] == "pitting" else broken_gear),
        "pitted_area_fraction": target,
        "n_pits": len(pits),
        "pit_radius_mean_m": float(np.mean([p[0] for p in pits])) if pits else 0.0,
        "pit_depth_m": float(pits[0][1]) if pits else 0.0,
        "pits": pits,
        "broken_remaining_width_fraction": remaining,
    })
    speed = cell["speed_rpm"]
    span = float(op.get("ramp_span", 0.5))
    if cell["profile"] == "ramp":
        # alternate run-up and run-down across replicates
        lo, hi = speed * (1 - span / 2), speed * (1 + span / 2)
        start, end = (lo, hi) if replicate % 2 == 0 else (hi, lo)
    else:
        start = end = speed
    ia = op.get("initial_angle", "random")
    spec.update({
        "speed_profile": cell["profile"], "speed_rpm": speed,
        "start_speed_rpm": float(start), "end_speed_rpm": float(end),
        "speed_fluctuation_rel": float(rng.uniform(*op.get("speed_fluctuation_rel", [0.0, 0.0]))),
        "initial_angle_rad": float(rng.uniform(0, 2 * math.pi)) if ia == "random" else float(ia),
        "torque_nm": cell["torque_nm"],
    })
    hous = sen["housing"]
    n_modes = int(hous.get("n_modes", 1))
    spec.update({
        "snr_db": cell["snr_db"],
        "fs_hz": float(sen["fs_hz"]), "duration_s": float(sen["duration_s"]),
        "housing_resonances_hz": sorted(float(v) for v in rng.uniform(*hous["resonance_range_hz"], n_modes)),
        "housing_damping_ratios": [float(v) for v in rng.uniform(*hous["damping_range"], n_modes)],
        "housing_gains": [float(v) for v in rng.uniform(*hous["gain_range"], n_modes)],
        "seed": int(rng.integers(2**31)),
    })
    if sen.get("second_stage") is not None:
        # drawn after everything else, so the other nuisances of a recording do not move
        # when the tone is switched on; absent keys (tone off) leave existing ids unchanged
        t = sen["second_stage"]
        tone = ShaftLockedTone.randomized(
            rng, order=float(t["order"]), n_harmonics=int(t.get("n_harmonics", 3)),
            amplitude_ratio_range=tuple(t["amplitude_ratio_range"]),
            harmonic_weight_range=tuple(t["harmonic_weight_range"]),
            am_order=float(t["am_order"]), am_depth_range=tuple(t["am_depth_range"]))
        spec.update({
            "second_stage_order": tone.order,
            "second_stage_amplitude_ratio": tone.amplitude_ratio,
            "second_stage_harmonic_weights": list(tone.harmonic_weights),
            "second_stage_phases_rad": list(tone.phases_rad),
            "second_stage_am_order": tone.am_order,
            "second_stage_am_depth": tone.am_depth,
            "second_stage_am_phase_rad": tone.am_phase_rad,
        })
    if sen.get("path") is not None:
        # no random draw: absent (no force path) leaves every existing id unchanged
        res = _resolved_path(sen["path"])
        spec.update({f"path_{k}": (str(res.get(k, "mesh_force")) if k == "drive" else float(res[k]))
                     for k in _PATH_KEYS})
    if sen.get("shaft") is not None:
        # Shaft unbalance / misalignment of this unit, from a stream of its own (absent: no
        # key, nothing drawn, ids unchanged; present: no other draw moves)
        sh = sen["shaft"]
        srng = np.random.default_rng(np.random.SeedSequence([int(cfg["seed"]), index],
                                                            spawn_key=(_SHAFT_STREAM,)))
        exc, grades = ShaftExcitation.randomized(
            srng, rotor_orders=[float(v) for v in sh["rotor_orders"]],
            rotor_masses_kg=[float(v) for v in sh["rotor_masses_kg"]],
            service_speed_rpm=float(sh["service_speed_rpm"]),
            balance_grade_mm_s_range=tuple(sh["balance_grade_mm_s_range"]),
            misalignment_order=float(sh["misalignment_order"]),
            misalignment_force_n_ranges=[tuple(r) for r in sh["misalignment_force_n_ranges"]],
            mount_mass_kg_range=tuple(sh["mount_mass_kg_range"]),
            mount_frequency_hz_range=tuple(sh["mount_frequency_hz_range"]),
            mount_damping_range=tuple(sh["mount_damping_range"]))
        spec.update({
            "shaft_rotor_orders": list(exc.rotor_orders),
            "shaft_rotor_masses_kg": list(exc.rotor_masses_kg),
            "shaft_balance_grades_mm_s": list(grades),
            "shaft_eccentricities_m": list(exc.eccentricities_m),
            "shaft_unbalance_phases_rad": list(exc.unbalance_phases_rad),
            "shaft_misalignment_order": exc.misalignment_order,
            "shaft_misalignment_forces_n": list(exc.misalignment_forces_n),
            "shaft_misalignment_phases_rad": list(exc.misalignment_phases_rad),
            "shaft_mount_mass_kg": exc.mount_mass_kg,
            "shaft_mount_frequency_hz": exc.mount_frequency_hz,
            "shaft_mount_damping_ratio": exc.mount_damping_ratio,
        })
    for key in _DYNAMIC_NUISANCE:
        # Nuisance for sim -> real: bearing stiffness and gear masses set the modes a tooth
        # fault rings, and a real gearbox's are unknown. Log-uniform factors, drawn last so
        # the recording's other draws do not move (absent: nothing drawn, ids unchanged).
        scale_range = (cfg.get("dynamics") or {}).get(key + "_range")
        if scale_range is not None:
            lo, hi = (math.log(float(v)) for v in scale_range)
            spec[key] = float(math.exp(rng.uniform(lo, hi)))
    if errors_enabled(cfg):
        # Gear deviations from a stream of their own (absent with errors: none: nothing
        # drawn, ids unchanged; present, the recording's other draws do not move). The
        # classes and the deviation seed redraw them exactly (spec_deviations); their sizes
        # are labels.
        err = cfg["errors"]
        erng = np.random.default_rng(np.random.SeedSequence([int(cfg["seed"]), index],
                                                            spawn_key=(_ERRORS_STREAM,)))
        grades = tuple(int(erng.integers(lo, hi + 1)) for lo, hi in
                       (_grade_range("errors.pinion_grade", err["pinion_grade"]),
                        _grade_range("errors.wheel_grade", err["wheel_grade"])))
        dev_seed = int(erng.integers(2**31))
        spec.update({"errors": str(err["kind"]), "deviation_seed": dev_seed,
                     **deviation_metadata(draw_pair_deviations(pair, grades, dev_seed), grades)})
    spec["recording_id"] = _recording_id(spec)
    return spec


def build_design(cfg: dict) -> tuple[GearPair, list[dict]]:
    """Validate ``cfg`` (a resolved generate config as a plain dict) and expand it."""
    pair = validate_config(cfg)
    cells = _cells(cfg)
    specs = []
    if cfg.get("design", "grid") == "grid":
        reps = int(cfg.get("replicates", 1))
        for ci, cell in enumerate(cells):
            for r in range(reps):
                specs.append(_spec(cfg, pair, len(specs), cell, r))
    else:
        pick = np.random.default_rng(np.random.SeedSequence([int(cfg["seed"]), 2**31]))
        for i in range(int(cfg["n_recordings"])):
            specs.append(_spec(cfg, pair, i, cells[int(pick.integers(len(cells)))], i))
    return pair, specs


# --- from a spec to simulator inputs -------------------------------------------------------

def spec_faults(spec: dict) -> tuple:
    if spec["fault_type"] == "pitting":
        return (PittedTooth(spec["faulty_tooth"], tuple(Pit(*p) for p in spec["pits"])),)
    if spec["fault_type"] == "broken_tooth":
        return (BrokenTooth(spec["faulty_tooth"], spec["faulty_gear"],
                            spec["broken_remaining_width_fraction"]),)
    return ()


def spec_speed(spec: dict) -> SpeedProfile:
    kind = spec["speed_profile"]
    return SpeedProfile(kind=kind, start_rpm=spec["start_speed_rpm"],
                        end_rpm=spec["end_speed_rpm"] if kind == "ramp" else None,
                        duration_s=spec["duration_s"], initial_angle_rad=spec["initial_angle_rad"],
                        fluctuation_rel=spec["speed_fluctuation_rel"], seed=spec["seed"])


def _factor(spec: dict, key: str) -> float | None:
    v = spec.get(key)
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def spec_dynamics(spec: dict, params):
    """The dynamic parameters of one recording: ``params`` (the dataset's preset) with the
    spec's nuisance factors applied when it has them: ``bearing_stiffness_scale`` on both
    bearing stiffnesses (their damping by its square root: the same damping ratio) and
    ``gear_mass_scale`` on both gears' masses and polar inertias (the mesh mode moves by
    about its inverse square root)."""
    k, m = _factor(spec, "bearing_stiffness_scale"), _factor(spec, "gear_mass_scale")
    if k is None and m is None:
        return params
    out = params
    if k is not None:
        out = dataclasses.replace(out, kb1_n_per_m=out.kb1_n_per_m * k, kb2_n_per_m=out.kb2_n_per_m * k,
                                  cb1_n_s_per_m=out.cb1_n_s_per_m * math.sqrt(k),
                                  cb2_n_s_per_m=out.cb2_n_s_per_m * math.sqrt(k))
    if m is not None:
        out = dataclasses.replace(out, m1_kg=out.m1_kg * m, m2_kg=out.m2_kg * m,
                                  j1_kg_m2=out.j1_kg_m2 * m, j2_kg_m2=out.j2_kg_m2 * m)
    return out


def spec_pair_and_dynamics(gear_pair: str, dynamics: dict):
    """``(GearPair, DynamicParams)`` of a dataset: the ``gear_pair`` preset and the
    ``dynamics`` group's preset at that pair's mean mesh stiffness."""
    pair = gear_pair_preset(gear_pair)
    return pair, dynamic_preset(dynamics["preset"], pair, mesh_stiffness(pair).mean_n_per_m)


def _spec_grades(spec: dict) -> tuple[int, int] | None:
    g = [spec.get("pinion_grade"), spec.get("wheel_grade")]
    if any(v is None or (isinstance(v, float) and math.isnan(v)) for v in g):
        return None
    return int(g[0]), int(g[1])


def spec_deviations(spec: dict, pair: GearPair):
    """``(pinion, wheel)`` GearDeviations of a design row with gear errors (redrawn from its
    ``pinion_grade``, ``wheel_grade`` and ``deviation_seed``), or None (perfect gears)."""
    grades = _spec_grades(spec)
    if grades is None:
        return None
    return draw_pair_deviations(pair, grades, int(spec["deviation_seed"]))


def spec_input(spec: dict, pair: GearPair, params, *, faults=None, sensor: SensorModel | None = None):
    """The :class:`gearml.signals.simulate.SimulationInput` of one design row; ``faults`` and
    ``sensor`` replace the spec's own (e.g. a healthy, noiseless twin). A sensor's force
    path is bound to the recording's own dynamics (its pinion mass and bearing). A row with
    gear errors carries its deviations (:func:`spec_deviations`), a twin too: the same
    gears, only the fault replaced."""
    dyn = spec_dynamics(spec, params)
    sen = spec_sensor(spec) if sensor is None else sensor
    if sen.path is not None:
        sen = dataclasses.replace(sen, path=sen.path.with_source(dyn))
    return SimulationInput(pair=pair, speed=spec_speed(spec), torque_nm=spec["torque_nm"],
                           faults=spec_faults(spec) if faults is None else tuple(faults),
                           sensor=sen, dynamics=dyn, seed=spec["seed"],
                           deviations=spec_deviations(spec, pair), deviation_grades=_spec_grades(spec))


def spec_sensor(spec: dict, params=None) -> SensorModel:
    """The :class:`SensorModel` of one design row. A force path (``path_*`` keys) gets its
    source side (pinion mass, bearing) from ``params`` (a ``DynamicParams``) when given,
    else the :class:`ForcePath` defaults; :func:`spec_input` binds the recording's own."""
    tone = None
    if spec.get("second_stage_order") is not None:
        tone = ShaftLockedTone(spec["second_stage_amplitude_ratio"], spec["second_stage_order"],
                               tuple(spec["second_stage_harmonic_weights"]),
                               tuple(spec["second_stage_phases_rad"]), spec["second_stage_am_order"],
                               spec["second_stage_am_depth"], spec["second_stage_am_phase_rad"])
    path = None
    if spec.get("path_housing_mass_kg") is not None:
        path = ForcePath(spec["path_housing_mass_kg"], spec["path_mount_stiffness_n_per_m"],
                         spec["path_damping_ratio"], drive=spec.get("path_drive", "mesh_force"))
        if params is not None:
            path = path.with_source(params)
    shaft = None
    if isinstance(spec.get("shaft_rotor_orders"), (list, tuple, np.ndarray)):
        shaft = ShaftExcitation(
            tuple(spec["shaft_rotor_orders"]), tuple(spec["shaft_rotor_masses_kg"]),
            tuple(spec["shaft_eccentricities_m"]), tuple(spec["shaft_unbalance_phases_rad"]),
            spec["shaft_misalignment_order"], tuple(spec["shaft_misalignment_forces_n"]),
            tuple(spec["shaft_misalignment_phases_rad"]), spec["shaft_mount_mass_kg"],
            spec["shaft_mount_frequency_hz"], spec["shaft_mount_damping_ratio"])
    return SensorModel(resonances_hz=tuple(spec["housing_resonances_hz"]),
                       damping_ratios=tuple(spec["housing_damping_ratios"]),
                       gains=tuple(spec["housing_gains"]), fs_out_hz=spec["fs_hz"],
                       snr_db=spec["snr_db"], second_stage=tone, path=path, shaft=shaft)
