"""Dataset design: expand a generate config into one labelled spec per recording.

A spec is a plain JSON-able dict: everything needed to simulate the recording (pit
layout, operating point, nuisance parameters, seed) and every label a model or a user
may want. Each recording draws its random choices from its own
``SeedSequence([seed, index])``, so a spec depends only on the config and its position
in the design, never on how the work is split over processes.

The config is resolved once into a :class:`GenerateConfig` (frozen dataclasses, one per
config group of ``conf/generate/``) and validated there, before any simulation; every
error names the config key and the offending value.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np

from gearml.common.checks import fail
from gearml.common.config import from_dict, to_dict
from gearml.datasets.executors import ExecutorConfig
from gearml.physics.deviations import ISO1328_CLASSES, draw_pair_deviations, iso1328_tolerances
from gearml.physics.dynamics import dynamic_preset, DYNAMIC_PRESETS, METHODS
from gearml.physics.faults import (active_flank_x_range_m, BrokenTooth, growing_pitted_tooth, Pit, PittedTooth,
                                   random_pitted_tooth, single_contact_dedendum_x_range_m)
from gearml.physics.geometry import GEAR_PAIR_PRESETS, GearPair, gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.signals.sensor import SensorModel, ShaftExcitation, ShaftLockedTone
from gearml.signals.transfer import DRIVES, FORCE_PATH_PRESETS, ForcePath, ModalForcePath, force_path_preset
from gearml.physics.stiffness import CONTACT_EXTENSIONS, mesh_stiffness
from gearml.signals.simulate import SimulationInput, deviation_metadata

__all__ = ["BrokenToothConfig", "ConfigError", "DynamicsConfig", "ERROR_KINDS", "ErrorsConfig",
           "ExecutorConfig", "FaultsConfig", "GearConfig", "GenerateConfig", "GradeConfig",
           "HousingConfig", "OperatingConfig", "PathConfig", "SecondStageConfig", "SensorConfig",
           "as_dynamics_config", "as_generate_config", "build_design", "errors_enabled",
           "spec_deviations", "spec_dynamics", "spec_faults", "spec_speed", "spec_sensor",
           "validate_config"]

#: errors.kind: "none" (perfect gears, the linear model) or "iso1328" (drawn deviations)
ERROR_KINDS = ("none", "iso1328")
#: ``units.pit_nucleus``: where a unit's pitting starts -- ``flank``: anywhere on the active
#: flank; ``lpstc_pitch``: between the pinion's inner point of single-tooth contact and its
#: pitch line (:func:`gearml.physics.faults.single_contact_dedendum_x_range_m`)
PIT_NUCLEUS_ZONES = ("flank", "lpstc_pitch")
#: spawn key of the gear-deviation stream of a recording (SeedSequence([seed, index]))
_ERRORS_STREAM = 1328
#: spawn key of the shaft-excitation stream (sensor.shaft; ISO 21940 balance grades)
_SHAFT_STREAM = 21940
#: spawn key of the force-path stream (sensor.path ranges: the housing mode drawn per recording)
_PATH_STREAM = 600
#: spawn key of a unit's life-long draws (design=units): SeedSequence([seed, unit], spawn_key=(it,))
_UNITS_STREAM = 7
#: the integrator step the checks assume when dynamics.step_s is null (rk4's default)
_CHECK_STEP_S = 1.0 / 160_000.0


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


def _shown(value):
    """A value as a message shows it: a (low, high) pair as the list the config wrote."""
    return list(value) if isinstance(value, tuple) else value


def _range(key, value, lo=None, hi=None):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        _fail(key, _shown(value), "must be a [low, high] pair")
    a, b = (_num(key, v, lo, hi) for v in value)
    if a > b:
        _fail(key, _shown(value), "is in the wrong order: low must not exceed high")
    return a, b


def _open_range(key, value, lo: float, hi: float | None = None, why: str = "") -> tuple[float, float]:
    """A checked [low, high] setting (:func:`_range`) strictly inside (``lo``, ``hi``): both
    bounds excluded (``hi`` None: no upper bound); ``why`` is the message when one is not."""
    a, b = _range(key, value, lo, hi)
    if a <= lo or (hi is not None and b >= hi):
        _fail(key, _shown(value), why)
    return float(a), float(b)


def _pair(key, value, lo=None, hi=None) -> tuple:
    """A checked [low, high] setting (:func:`_range`), kept as the tuple of the numbers given."""
    _range(key, value, lo, hi)
    return tuple(value)


def _nonempty(key, values: tuple) -> None:
    if not values:
        _fail(key, list(values), "is empty: the design would have no recordings")


def _grade_range(key: str, value) -> tuple[int, int]:
    """An ISO 1328 class (integer) or an inclusive [low, high] range of them."""
    vals = list(value) if isinstance(value, (list, tuple)) else [value, value]
    if len(vals) != 2:
        _fail(key, _shown(value), "must be a class 1..11 or a [low, high] range of classes")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, int):
            _fail(key, _shown(value), "classes must be integers (ISO 1328 flank tolerance classes 1..11)")
        if v not in ISO1328_CLASSES:
            _fail(key, _shown(value), f"class {v} is outside ISO 1328-1:2013's classes 1..11")
    if vals[0] > vals[1]:
        _fail(key, _shown(value), "is in the wrong order: low must not exceed high")
    return int(vals[0]), int(vals[1])


# --- the config: conf/generate/ as typed objects ---------------------------------------

#: A ``[low, high]`` pair of numbers. Left to ``__post_init__`` (not converted by type) so
#: that its checks show the value as written, e.g. ``[6000, 2000]: is in the wrong order``;
#: held as the tuple ``(low, high)`` of the numbers given.
Range = Any


@dataclass(frozen=True)
class GearConfig:
    """The ``gear`` group (``conf/generate/gear/*.yaml``): the simulated gear pair."""

    preset: str        # a GEAR_PAIR_PRESETS name (gearml.physics.geometry), e.g. seed_19_48

    def __post_init__(self) -> None:
        if self.preset not in GEAR_PAIR_PRESETS:
            _fail("gear.preset", self.preset, f"unknown; choose one of {sorted(GEAR_PAIR_PRESETS)}")

    def pair(self) -> GearPair:
        """The preset's :class:`GearPair`."""
        return gear_pair_preset(self.preset)


@dataclass(frozen=True)
class DynamicsConfig:
    """The ``dynamics`` group (``conf/generate/dynamics/*.yaml``): the 6-DOF model's parameter
    preset, integrator and per-recording nuisance factors.

    The ``*_scale_range`` settings are absent from the config files when off (a new key would
    change every existing dataset's config hash); absent or null is None here."""

    preset: str                                 # a DYNAMIC_PRESETS name (gearml.physics.dynamics)
    method: str                                 # integrator: rk4 | generalized_alpha
    step_s: float | None = None                 # fixed step (s); None: the method's default
    bearing_stiffness_scale_range: Range | None = None  # log-uniform factor on both bearings' stiffness
    gear_mass_scale_range: Range | None = None  # log-uniform factor on both gears' masses and inertias
    # TVMS at engagement: none (theoretical contact ratio) or loaded (corner contact closed
    # by the loaded deflection, gearml.physics.stiffness); absent (None) from the files when none
    contact_extension: str | None = None

    def __post_init__(self) -> None:
        if self.contact_extension is not None and self.contact_extension not in CONTACT_EXTENSIONS:
            _fail("dynamics.contact_extension", self.contact_extension,
                  f"unknown; choose one of {list(CONTACT_EXTENSIONS)}")
        if self.preset not in DYNAMIC_PRESETS:
            _fail("dynamics.preset", self.preset, f"unknown; choose one of {sorted(DYNAMIC_PRESETS)}")
        if self.method not in METHODS:
            _fail("dynamics.method", self.method, f"unknown; choose one of {list(METHODS)}")
        if self.step_s is not None:
            _num("dynamics.step_s", self.step_s, 0, allow_equal_lo=False)
        for key, value in self._nuisance_settings():
            if value is not None:
                lo, _ = _range(f"dynamics.{key}_range", value, 0.0)
                if lo <= 0:
                    _fail(f"dynamics.{key}_range", _shown(value), "must be a [low, high] range of positive factors")
        for name in ("bearing_stiffness_scale_range", "gear_mass_scale_range"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(value))

    def _nuisance_settings(self) -> tuple[tuple[str, Any], ...]:
        return (("bearing_stiffness_scale", self.bearing_stiffness_scale_range),
                ("gear_mass_scale", self.gear_mass_scale_range))

    def nuisance_ranges(self) -> tuple[tuple[str, tuple], ...]:
        """``(spec key, (low, high))`` of each nuisance factor that is on, in draw order."""
        return tuple((k, v) for k, v in self._nuisance_settings() if v is not None)

    @property
    def check_step_s(self) -> float:
        """The integrator step the config checks use: ``step_s``, or rk4's default when null."""
        return self.step_s or _CHECK_STEP_S


@dataclass(frozen=True)
class GradeConfig:
    """One severity grade of ``faults.grades``."""

    name: str             # label (grade_name), unique among the grades
    grade: int            # ordinal label (0: healthy)
    area_fraction: Range  # pitted fraction of the active flank, [low, high]; [0, 0]: healthy

    @property
    def healthy(self) -> bool:
        return float(self.area_fraction[1]) == 0


@dataclass(frozen=True)
class BrokenToothConfig:
    """``faults.broken_tooth``: an extra broken-tooth class (grade -1, not ordinal)."""

    enabled: bool = False
    gear: str | None = None                # pinion | wheel | random (required when enabled)
    remaining_width_fraction: Range = None  # [low, high] of the face width left (required when enabled)

    def __post_init__(self) -> None:
        if isinstance(self.remaining_width_fraction, list):
            object.__setattr__(self, "remaining_width_fraction", tuple(self.remaining_width_fraction))
        if not self.enabled:
            return
        if self.gear not in ("pinion", "wheel", "random"):
            _fail("faults.broken_tooth.gear", self.gear, "must be pinion, wheel or random")
        key = "faults.broken_tooth.remaining_width_fraction"
        _, hi = _range(key, self.remaining_width_fraction, 0.0)
        if hi >= 1.0:
            _fail(key, _shown(self.remaining_width_fraction), "must stay below 1")


@dataclass(frozen=True)
class FaultsConfig:
    """The ``faults`` group (``conf/generate/faults/*.yaml``): the fault classes and how pit
    layouts are drawn."""

    grades: tuple[GradeConfig, ...]   # the pitting grades (may be empty with a broken tooth)
    pit_radius_m: Range               # mean pit radius per recording, uniform in [low, high]
    pit_depth_m: Range                # pit depth per recording, uniform in [low, high]
    pit_radius_jitter: float = 0.0    # +- relative spread of the radii within a layout
    tooth: int | str = "random"       # pinion tooth index, or random
    broken_tooth: BrokenToothConfig | None = field(default_factory=BrokenToothConfig)  # null: off

    def __post_init__(self) -> None:
        if self.broken_tooth is None:
            object.__setattr__(self, "broken_tooth", BrokenToothConfig())
        seen = set()
        grades = []
        for i, g in enumerate(self.grades):
            key = f"faults.grades[{i}]"
            if g.name in seen:
                _fail(f"{key}.name", g.name, "is used by two grades")
            seen.add(g.name)
            lo, hi = _range(f"{key}.area_fraction", g.area_fraction, 0.0, 0.5)
            if (lo == 0.0) != (hi == 0.0):
                _fail(f"{key}.area_fraction", _shown(g.area_fraction),
                      "must be [0, 0] (healthy) or strictly positive")
            grades.append(dataclasses.replace(g, area_fraction=tuple(g.area_fraction)))
        object.__setattr__(self, "grades", tuple(grades))
        _open_range("faults.pit_radius_m", self.pit_radius_m, 0.0, why="radii must be positive")
        object.__setattr__(self, "pit_radius_m", tuple(self.pit_radius_m))
        _num("faults.pit_radius_jitter", self.pit_radius_jitter, 0.0, 0.9)
        _open_range("faults.pit_depth_m", self.pit_depth_m, 0.0, why="depths must be positive")
        object.__setattr__(self, "pit_depth_m", tuple(self.pit_depth_m))
        if not self.grades and not self.broken_tooth.enabled:
            _fail("faults.grades", list(self.grades),
                  "is empty and no broken tooth is enabled: nothing to generate")


@dataclass(frozen=True)
class OperatingConfig:
    """The ``operating`` group (``conf/generate/operating/*.yaml``): the operating-point grid
    and the speed nuisance."""

    speeds_rpm: tuple[float, ...]     # grid factor: pinion speed (rpm)
    torques_nm: tuple[float, ...]     # grid factor: load torque (N m)
    profiles: tuple[str, ...]         # grid factor: constant and/or ramp
    ramp_span: float = 0.5            # a ramp runs from speed*(1-span/2) to speed*(1+span/2)
    speed_fluctuation_rel: Range = (0.0, 0.0)  # RMS relative speed wobble, uniform per recording
    initial_angle: float | str = "random"      # pinion angle at t=0 (rad), or random

    def __post_init__(self) -> None:
        _nonempty("operating.speeds_rpm", self.speeds_rpm)
        for v in self.speeds_rpm:
            _num("operating.speeds_rpm[]", v, 0, allow_equal_lo=False)
        _nonempty("operating.torques_nm", self.torques_nm)
        for v in self.torques_nm:
            _num("operating.torques_nm[]", v, 0)
        _nonempty("operating.profiles", self.profiles)
        for v in self.profiles:
            if v not in ("constant", "ramp"):
                _fail("operating.profiles[]", v, "must be constant or ramp")
        _num("operating.ramp_span", self.ramp_span, 0.0, 1.5)
        object.__setattr__(self, "speed_fluctuation_rel",
                           _pair("operating.speed_fluctuation_rel", self.speed_fluctuation_rel, 0.0, 0.1))
        if self.initial_angle != "random":
            _num("operating.initial_angle", self.initial_angle)


@dataclass(frozen=True)
class HousingConfig:
    """``sensor.housing``: the housing modes between the bearing and the accelerometer, drawn
    per recording."""

    resonance_range_hz: Range   # resonance frequencies (Hz), uniform in [low, high]
    damping_range: Range        # modal damping ratios, uniform in [low, high]
    gain_range: Range           # modal gains, uniform in [low, high]
    n_modes: int = 1            # number of housing modes

    def __post_init__(self) -> None:
        if self.n_modes < 1:
            _fail("sensor.housing.n_modes", self.n_modes, "must be an integer >= 1")
        # (0, integrator Nyquist) is checked with the dynamics' step (GenerateConfig)
        object.__setattr__(self, "resonance_range_hz",
                           _pair("sensor.housing.resonance_range_hz", self.resonance_range_hz, 0.0))
        object.__setattr__(self, "damping_range",
                           _pair("sensor.housing.damping_range", self.damping_range, 0.001, 0.5))
        object.__setattr__(self, "gain_range", _pair("sensor.housing.gain_range", self.gain_range, 0.0))


@dataclass(frozen=True)
class SecondStageConfig:
    """``sensor.second_stage`` (``conf/generate/experiment/rig_sim.yaml``): an additive tone
    locked to the input shaft, for a gear stage the dynamics do not model
    (:class:`gearml.signals.sensor.ShaftLockedTone`), drawn per recording."""

    order: float                  # tone frequency in input-shaft orders (e.g. 19.2)
    amplitude_ratio_range: Range  # tone RMS / first-stage vibration RMS, uniform in [low, high]
    harmonic_weight_range: Range  # weight of each harmonic, uniform in [low, high]
    am_order: float               # amplitude modulation frequency in input-shaft orders
    am_depth_range: Range         # modulation depth, uniform in [low, high]
    n_harmonics: int = 3          # harmonics of the tone

    def __post_init__(self) -> None:
        key = "sensor.second_stage"
        _num(f"{key}.order", self.order, 0, allow_equal_lo=False)
        if self.n_harmonics < 1:
            _fail(f"{key}.n_harmonics", self.n_harmonics, "must be an integer >= 1")
        object.__setattr__(self, "amplitude_ratio_range",
                           _pair(f"{key}.amplitude_ratio_range", self.amplitude_ratio_range, 0.0, 10.0))
        if _range(f"{key}.harmonic_weight_range", self.harmonic_weight_range, 0.0)[1] <= 0:
            _fail(f"{key}.harmonic_weight_range", _shown(self.harmonic_weight_range),
                  "must allow a weight above 0")
        object.__setattr__(self, "harmonic_weight_range", tuple(self.harmonic_weight_range))
        _num(f"{key}.am_order", self.am_order, 0, allow_equal_lo=False)
        object.__setattr__(self, "am_depth_range", _pair(f"{key}.am_depth_range", self.am_depth_range, 0.0, 0.99))


@dataclass(frozen=True)
class ShaftConfig:
    """``sensor.shaft`` (``conf/generate/experiment/rig_sim_errors.yaml``): residual unbalance
    of each shaft (ISO 21940-11 balance grade G: ``e Omega = G`` at the service speed) and
    coupling misalignment harmonics, through a mount accelerance, drawn per recording
    (:meth:`gearml.signals.sensor.ShaftExcitation.randomized`). Every key is required."""

    service_speed_rpm: float                 # speed the balance grade refers to
    balance_grade_mm_s_range: Range          # G (mm/s), uniform in [low, high]
    rotor_orders: tuple[float, ...]          # each rotor's speed in input-shaft orders
    rotor_masses_kg: tuple[float, ...]       # one mass per rotor
    misalignment_order: float                # coupling order (input shaft) of the harmonics
    misalignment_force_n_ranges: tuple[Range, ...]  # per harmonic: [0, 0] (none) or log-uniform [low, high] N
    mount_mass_kg_range: Range               # mount modal mass (kg)
    mount_frequency_hz_range: Range          # mount natural frequency (Hz)
    mount_damping_range: Range               # mount damping ratio

    def __post_init__(self) -> None:
        key = "sensor.shaft"
        _num(f"{key}.service_speed_rpm", self.service_speed_rpm, 0, allow_equal_lo=False)
        _range(f"{key}.balance_grade_mm_s_range", self.balance_grade_mm_s_range, 0.0, 4000.0)
        _nonempty(f"{key}.rotor_orders", self.rotor_orders)
        _nonempty(f"{key}.rotor_masses_kg", self.rotor_masses_kg)
        if len(self.rotor_orders) != len(self.rotor_masses_kg):
            _fail(f"{key}.rotor_masses_kg", list(self.rotor_masses_kg), "must hold one mass per rotor_orders entry")
        for v in self.rotor_orders:
            _num(f"{key}.rotor_orders[]", v, 0, allow_equal_lo=False)
        for v in self.rotor_masses_kg:
            _num(f"{key}.rotor_masses_kg[]", v, 0, allow_equal_lo=False)
        _num(f"{key}.misalignment_order", self.misalignment_order, 0, allow_equal_lo=False)
        for i, r in enumerate(self.misalignment_force_n_ranges):
            lo, hi = _range(f"{key}.misalignment_force_n_ranges[{i}]", r, 0.0)
            if lo == 0 and hi > 0:
                _fail(f"{key}.misalignment_force_n_ranges[{i}]", _shown(r),
                      "must be [0, 0] (no line) or strictly positive (log-uniform)")
        for name in ("mount_mass_kg_range", "mount_frequency_hz_range"):
            if _range(f"{key}.{name}", getattr(self, name), 0.0)[0] <= 0:
                _fail(f"{key}.{name}", _shown(getattr(self, name)), "must be positive")
        if _range(f"{key}.mount_damping_range", self.mount_damping_range, 0.0, 0.99)[0] <= 0:
            _fail(f"{key}.mount_damping_range", _shown(self.mount_damping_range), "must lie in (0, 1)")

    def draw(self, rng: np.random.Generator):
        """``(ShaftExcitation, balance grades)`` of one recording."""
        return ShaftExcitation.randomized(
            rng, rotor_orders=[float(v) for v in self.rotor_orders],
            rotor_masses_kg=[float(v) for v in self.rotor_masses_kg],
            service_speed_rpm=float(self.service_speed_rpm),
            balance_grade_mm_s_range=tuple(self.balance_grade_mm_s_range),
            misalignment_order=float(self.misalignment_order),
            misalignment_force_n_ranges=[tuple(r) for r in self.misalignment_force_n_ranges],
            mount_mass_kg_range=tuple(self.mount_mass_kg_range),
            mount_frequency_hz_range=tuple(self.mount_frequency_hz_range),
            mount_damping_range=tuple(self.mount_damping_range))


_PATH_KEYS = ("housing_mass_kg", "mount_stiffness_n_per_m", "damping_ratio", "drive")


@dataclass(frozen=True)
class PathConfig:
    """``sensor.path`` (``conf/generate/sensor/seed_rig.yaml``): a housing mode driven by the
    mesh force (:class:`gearml.signals.transfer.ForcePath`): a preset and/or the fields of
    its housing side, a field set beside the preset overriding the preset's.

    ``natural_frequency_range_hz`` / ``damping_range`` (optional): the housing mode is drawn
    per recording (a unit: once for life) uniformly in these ranges, from a stream of its own
    (its mount stiffness then ``m_h (2 pi f)^2``): an accelerometer at an unknown place on an
    unknown casing, where the fixed fields describe one known mode.

    ``n_modes`` (optional, default 1): housing modes summed at the accelerometer
    (:class:`gearml.signals.transfer.ModalForcePath`), each drawn from the two ranges above
    (so ``natural_frequency_range_hz`` is then required); the first has the modal mass
    ``housing_mass_kg``, each further one that times a factor drawn log-uniformly in
    ``relative_mass_range`` (default ``[1, 1]``). Drawn after the first mode's frequency and
    damping, from the same stream, so a one-mode path draws exactly what it drew before."""

    preset: str | None = None                     # a FORCE_PATH_PRESETS name, e.g. seed_rig
    housing_mass_kg: float | None = None          # modal mass of the housing mode (kg)
    mount_stiffness_n_per_m: float | None = None  # stiffness of the housing on its mount (N/m)
    damping_ratio: float | None = None            # of the housing mode, in (0, 1)
    drive: str | None = None                      # mesh_force (default) | bearing_force
    natural_frequency_range_hz: tuple[float, float] | None = None  # drawn housing mode (Hz)
    damping_range: tuple[float, float] | None = None               # drawn damping ratio
    n_modes: int | None = None                                     # housing modes summed (1)
    relative_mass_range: tuple[float, float] | None = None         # modes 2..: modal mass factor

    def __post_init__(self) -> None:
        if self.preset is not None and self.preset not in FORCE_PATH_PRESETS:
            _fail("sensor.path.preset", self.preset, f"must be one of {sorted(FORCE_PATH_PRESETS)}")
        res = self.resolved()
        missing = [k for k in _PATH_KEYS[:3] if k not in res]
        if missing:
            _fail("sensor.path", self.given(), f"needs a preset or {missing}")
        _num("sensor.path.housing_mass_kg", res["housing_mass_kg"], 0, allow_equal_lo=False)
        _num("sensor.path.mount_stiffness_n_per_m", res["mount_stiffness_n_per_m"], 0, allow_equal_lo=False)
        z = _num("sensor.path.damping_ratio", res["damping_ratio"], 0, allow_equal_lo=False)
        if z >= 1.0:
            _fail("sensor.path.damping_ratio", res["damping_ratio"], "must lie in (0, 1)")
        if res["drive"] not in DRIVES:
            _fail("sensor.path.drive", res["drive"], f"must be one of {list(DRIVES)}")
        if self.natural_frequency_range_hz is not None:
            object.__setattr__(self, "natural_frequency_range_hz", _open_range(
                "sensor.path.natural_frequency_range_hz", self.natural_frequency_range_hz, 0.0,
                why="must be positive frequencies (Hz)"))
        if self.damping_range is not None:
            object.__setattr__(self, "damping_range", _open_range(
                "sensor.path.damping_range", self.damping_range, 0.0, 1.0, why="must lie in (0, 1)"))
        if self.n_modes is not None:
            if isinstance(self.n_modes, bool) or not isinstance(self.n_modes, int) or self.n_modes < 1:
                _fail("sensor.path.n_modes", self.n_modes, "must be an integer >= 1")
            if self.n_modes > 1 and self.natural_frequency_range_hz is None:
                _fail("sensor.path.n_modes", self.n_modes,
                      "more than one mode needs sensor.path.natural_frequency_range_hz to draw them from")
        if self.relative_mass_range is not None:
            object.__setattr__(self, "relative_mass_range", _open_range(
                "sensor.path.relative_mass_range", self.relative_mass_range, 0.0, why="must be positive factors"))

    def given(self) -> dict:
        """The settings given (not null), as the config wrote them."""
        return {k: v for k, v in to_dict(self).items() if v is not None}

    def resolved(self) -> dict:
        """The housing-side fields (``_PATH_KEYS``) made explicit: the preset's (if any),
        overridden by any field set beside it; ``drive`` defaults to mesh_force."""
        out: dict[str, Any] = {}
        if self.preset is not None:
            base = force_path_preset(self.preset)
            out = {k: getattr(base, k) for k in _PATH_KEYS}
        out.update({k: v for k, v in self.given().items() if k in _PATH_KEYS})
        out.setdefault("drive", "mesh_force")
        return out

    def natural_frequency_hz(self) -> float:
        """``sqrt(k/m) / 2 pi`` of the housing mode (the top of the drawn range, if any)."""
        if self.natural_frequency_range_hz is not None:
            return float(self.natural_frequency_range_hz[1])
        res = self.resolved()
        return math.sqrt(res["mount_stiffness_n_per_m"] / res["housing_mass_kg"]) / (2 * math.pi)

    def draw(self, rng: np.random.Generator) -> dict:
        """The housing side of one recording (``_PATH_KEYS``): the fixed fields, with the
        mode's frequency and damping drawn where their ranges are set."""
        res = self.resolved()
        if self.natural_frequency_range_hz is not None:
            f = float(rng.uniform(*self.natural_frequency_range_hz))
            res["mount_stiffness_n_per_m"] = float(res["housing_mass_kg"]) * (2.0 * math.pi * f) ** 2
        if self.damping_range is not None:
            res["damping_ratio"] = float(rng.uniform(*self.damping_range))
        return res

    def draw_extra_modes(self, rng: np.random.Generator, first: dict) -> dict:
        """Modes 2..``n_modes`` of one recording, drawn after :meth:`draw` from the same
        ``rng`` (each: frequency, damping, modal-mass factor); ``{}`` for one mode. Keys:
        ``extra_housing_masses_kg``, ``extra_mount_stiffnesses_n_per_m``,
        ``extra_damping_ratios`` (lists)."""
        n = 1 if self.n_modes is None else int(self.n_modes)
        if n == 1:
            return {}
        log_lo, log_hi = (math.log(v) for v in (self.relative_mass_range or (1.0, 1.0)))
        masses, stiffs, zetas = [], [], []
        for _ in range(n - 1):
            f = float(rng.uniform(*self.natural_frequency_range_hz))
            z = float(rng.uniform(*self.damping_range)) if self.damping_range is not None \
                else float(first["damping_ratio"])
            m = float(first["housing_mass_kg"]) * math.exp(float(rng.uniform(log_lo, log_hi)))
            masses.append(m)
            stiffs.append(m * (2.0 * math.pi * f) ** 2)
            zetas.append(z)
        return {"extra_housing_masses_kg": masses, "extra_mount_stiffnesses_n_per_m": stiffs,
                "extra_damping_ratios": zetas}


@dataclass(frozen=True)
class SensorConfig:
    """The ``sensor`` group (``conf/generate/sensor/*.yaml``): the accelerometer chain and the
    recording length. ``second_stage`` and ``path`` are absent from the files when off (a new
    key would change every existing dataset's config hash); absent or null is None here."""

    fs_hz: float                                  # output sample rate (Hz); divides the integrator rate
    duration_s: float                             # recording length (s)
    housing: HousingConfig
    snr_db: tuple[float | None, ...] | None = None  # grid factor: SNR (dB); None / null item: noiseless
    second_stage: SecondStageConfig | None = None   # shaft-locked tone of an unmodelled stage
    path: PathConfig | None = None                  # force-driven housing mode before the housing modes
    shaft: ShaftConfig | None = None                # shaft unbalance / misalignment lines

    def __post_init__(self) -> None:
        _num("sensor.fs_hz", self.fs_hz, 0, allow_equal_lo=False)
        _num("sensor.duration_s", self.duration_s, 0, allow_equal_lo=False)
        if self.snr_db is not None:
            _nonempty("sensor.snr_db", self.snr_db)
            for v in self.snr_db:
                if v is not None:
                    _num("sensor.snr_db[]", v, -40.0, 200.0)

    @property
    def snr_levels_db(self) -> tuple[float | None, ...]:
        """The SNR grid factor: ``snr_db``, or one noiseless level when it is null."""
        return (None,) if self.snr_db is None else self.snr_db


@dataclass(frozen=True)
class ErrorsConfig:
    """The ``errors`` group (``conf/generate/errors/*.yaml``): manufacturing deviations of both
    gears. ``none``: perfect gears (no other setting); ``iso1328``: per recording a class is
    drawn uniformly from each gear's range, then deviations of a gear inspected to it."""

    kind: str = "none"         # none | iso1328
    pinion_grade: Any = None   # iso1328: an ISO 1328 class 1..11, or a [low, high] range of classes
    wheel_grade: Any = None    # iso1328: as pinion_grade

    def __post_init__(self) -> None:
        if self.kind not in ERROR_KINDS:
            _fail("errors.kind", self.kind, f"unknown; choose one of {list(ERROR_KINDS)}")
        grades = {"pinion_grade": self.pinion_grade, "wheel_grade": self.wheel_grade}
        if self.kind == "none":
            extra = sorted(k for k, v in grades.items() if v is not None)
            if extra:
                _fail("errors", extra, "unknown keys for errors.kind = none; allowed: ['kind']")
            return
        for key, value in grades.items():
            if value is None:
                _fail(f"errors.{key}", None, f"is required for errors.kind = {self.kind}")
            _grade_range(f"errors.{key}", value)
            if isinstance(value, list):
                object.__setattr__(self, key, tuple(value))

    @property
    def enabled(self) -> bool:
        """Whether gear deviations are drawn (``kind != none``)."""
        return self.kind != "none"

    def classes(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """The inclusive ``(low, high)`` class ranges of the pinion and the wheel."""
        return (_grade_range("errors.pinion_grade", self.pinion_grade),
                _grade_range("errors.wheel_grade", self.wheel_grade))


@dataclass(frozen=True)
class UnitsConfig:
    """``units`` (``design: units``; ``conf/generate/experiment/demo_units.yaml``): gearboxes
    watched over their life. Each unit draws its nuisance once (manufacturing deviations,
    housing, sensor gain and SNR, speed wobble, dynamics factors, the pitted tooth and its pit
    sizes); its life is ``baseline_states`` healthy states (the unit's baseline), then
    ``healthy_states`` more healthy ones, then ``states_per_grade`` states in each pitting
    grade's area range, in order, one tooth's pits only growing
    (:func:`gearml.physics.faults.growing_pitted_tooth`). Every state is recorded at every
    operating point of ``operating`` (``replicates`` times each); units cycle through the
    ``sensor.snr_db`` levels.

    ``pit_nucleus`` (:data:`PIT_NUCLEUS_ZONES`): where the first pit (and any pit not next to
    an existing one) is centred. ``lpstc_pitch`` (the default since session 11): between the
    pinion's inner point of single-tooth contact and its pitch line, where its contact stress
    is highest and pitting starts (seed Sec. 2; ISO 6336-2's point B); ``flank``: anywhere on
    the active flank, as before (pits starting in the upper double-contact zone, near the
    tip, change the TSA 5-10 times less: README, *Units and baseline-relative monitoring*).

    ``operating_points`` (a fleet: machines run at their own duty points): each unit draws
    that many constant-speed points once, speed and torque uniform in ``speed_range_rpm`` and
    ``torque_range_nm`` (``operating.profiles`` must be ``[constant]``), and records every
    state there; None: the ``operating`` grid, the same for every unit."""

    n_units: int                       # gearboxes
    baseline_states: int = 3           # healthy states given as the unit's baseline
    healthy_states: int = 1            # further healthy states (monitored like the faulty ones)
    states_per_grade: int = 1          # faulty states drawn in each pitting grade's area range
    pit_growth: float = 1.25           # largest factor an existing pit's radius grows by per state
    pit_nucleus: str = "lpstc_pitch"   # where pitting starts: lpstc_pitch | flank (PIT_NUCLEUS_ZONES)
    operating_points: int | None = None           # per-unit duty points drawn (None: the grid)
    speed_range_rpm: tuple[float, float] | None = None   # with operating_points
    torque_range_nm: tuple[float, float] | None = None   # with operating_points

    def __post_init__(self) -> None:
        for name, lo in (("n_units", 1), ("baseline_states", 1), ("healthy_states", 0), ("states_per_grade", 1)):
            if getattr(self, name) < lo:
                _fail(f"units.{name}", getattr(self, name), f"must be an integer >= {lo}")
        _num("units.pit_growth", self.pit_growth, 1.0, 4.0)
        if self.pit_nucleus not in PIT_NUCLEUS_ZONES:
            _fail("units.pit_nucleus", self.pit_nucleus, f"must be one of {', '.join(PIT_NUCLEUS_ZONES)}")
        drawn = (self.speed_range_rpm, self.torque_range_nm)
        if self.operating_points is None:
            if any(r is not None for r in drawn):
                _fail("units.speed_range_rpm" if drawn[0] is not None else "units.torque_range_nm",
                      _shown(drawn[0] if drawn[0] is not None else drawn[1]),
                      "only with units.operating_points (per-unit duty points)")
            return
        if self.operating_points < 1:
            _fail("units.operating_points", self.operating_points, "must be an integer >= 1 or null")
        for name, r, lo, hi in (("speed_range_rpm", self.speed_range_rpm, 1.0, 1e5),
                                ("torque_range_nm", self.torque_range_nm, 0.0, 1e5)):
            if r is None:
                _fail(f"units.{name}", None, "is required with units.operating_points")
            _pair(f"units.{name}", r, lo, hi)


@dataclass(frozen=True)
class GenerateConfig:
    """The generate app's resolved config (``conf/generate/config.yaml`` and its groups).

    Built by :meth:`from_dict`, which checks everything a dataset needs before any
    simulation: each group's own settings in its ``__post_init__``, the settings that depend
    on each other (the gear pair, the integrator step) here."""

    gear: GearConfig
    dynamics: DynamicsConfig
    faults: FaultsConfig
    operating: OperatingConfig
    sensor: SensorConfig
    errors: ErrorsConfig | None = field(default_factory=ErrorsConfig)  # null: none
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    name: str | None = None          # dataset name (the card's name)
    data_root: str = "data"          # <data_root>/datasets/<name> (via output_dir)
    output_dir: str | None = None    # the dataset folder; relative: from the command's directory
    seed: int = 0                    # root seed of every recording's SeedSequence([seed, index])
    design: str = "grid"             # grid: every combination x replicates | random: n_recordings
                                     # draws | units: gearboxes over their life (units)
    replicates: int = 1              # grid: seeds per grid cell; units: recordings per state and point
    units: UnitsConfig | None = None # design=units only
    n_recordings: int | None = None  # random: recordings drawn
    shard_size: int = 16             # recordings per .npy shard
    overwrite: bool = False          # delete and regenerate an existing dataset
    plots: bool = True               # write overview.png

    def __post_init__(self) -> None:
        if self.errors is None:
            object.__setattr__(self, "errors", ErrorsConfig())
        self._check_against_pair_and_step(self.gear.pair(), self.dynamics.check_step_s)
        if self.design not in ("grid", "random", "units"):
            _fail("design", self.design, "must be grid, random or units")
        if (self.design == "units") != (self.units is not None):
            _fail("units", None if self.units is None else "...",
                  "is required with design=units and only then")
        if self.design == "units":
            self._check_units()
        if self.design in ("grid", "units"):
            if self.replicates < 1:
                _fail("replicates", self.replicates, "must be an integer >= 1")
        elif self.n_recordings is None or self.n_recordings < 1:
            _fail("n_recordings", self.n_recordings, "must be an integer >= 1 for design=random")
        if self.seed < 0:
            _fail("seed", self.seed, "must be an integer >= 0")
        if self.shard_size < 1:
            _fail("shard_size", self.shard_size, "must be an integer >= 1")

    def _check_units(self) -> None:
        if self.faults.broken_tooth.enabled:
            _fail("faults.broken_tooth.enabled", True, "not with design=units (units grow pits)")
        if self.units.operating_points is not None and list(self.operating.profiles) != ["constant"]:
            _fail("operating.profiles", list(self.operating.profiles),
                  "must be [constant] with units.operating_points (drawn constant-speed duty points)")
        if not any(g.healthy for g in self.faults.grades):
            _fail("faults.grades", [g.name for g in self.faults.grades], "need a healthy grade for design=units")
        pitting = sorted((g for g in self.faults.grades if not g.healthy), key=lambda g: g.area_fraction[0])
        if not pitting:
            _fail("faults.grades", [g.name for g in self.faults.grades], "need a pitting grade for design=units")
        for a, b in zip(pitting, pitting[1:]):
            if float(b.area_fraction[0]) < float(a.area_fraction[1]):
                _fail("faults.grades", [g.name for g in pitting],
                      f"area ranges of {a.name} and {b.name} overlap: a growing pit must pass them in order")

    def _check_against_pair_and_step(self, pair: GearPair, step: float) -> None:
        faults, sen = self.faults, self.sensor
        # a pit of the largest radius must fit on the active flank of this pair
        r_hi, jitter = float(faults.pit_radius_m[1]), faults.pit_radius_jitter
        x0, x1 = active_flank_x_range_m(pair)
        span = min(x1 - x0, pair.pinion.face_width_m)
        if any(not g.healthy for g in faults.grades) and 2 * r_hi * (1 + jitter) > span:
            _fail("faults.pit_radius_m", _shown(faults.pit_radius_m),
                  f"pits up to {r_hi * (1 + jitter):.4g} m radius do not fit on the {self.gear.preset} "
                  f"pinion's active flank ({x1 - x0:.4g} m high, {pair.pinion.face_width_m:.4g} m wide)")
        tooth = faults.tooth
        if tooth != "random" and not (isinstance(tooth, int) and 0 <= tooth < pair.pinion.teeth):
            _fail("faults.tooth", tooth, f"must be 'random' or a pinion tooth 0..{pair.pinion.teeth - 1}")
        fs = float(sen.fs_hz)
        if abs(1.0 / (step * fs) - round(1.0 / (step * fs))) > 1e-9:
            _fail("sensor.fs_hz", fs, f"must divide the integrator rate 1/step_s = {1 / step:g} Hz")
        f_lo, f_hi = (float(v) for v in sen.housing.resonance_range_hz)
        if f_lo <= 0 or f_hi >= 0.5 / step:
            _fail("sensor.housing.resonance_range_hz", _shown(sen.housing.resonance_range_hz),
                  f"must lie in (0, {0.5 / step:g}) Hz (below the integrator Nyquist)")
        if sen.path is not None:
            fn = sen.path.natural_frequency_hz()
            if fn >= 0.5 / step:
                _fail("sensor.path", sen.path.given(), f"natural frequency sqrt(k/m)/2pi = {fn:g} Hz "
                      f"must lie below the integrator Nyquist {0.5 / step:g} Hz")
        if self.errors.enabled:
            for gear in ("pinion", "wheel"):
                try:  # the standard's scope (teeth, diameter, module, face width)
                    iso1328_tolerances(getattr(pair, gear), 5)
                except ValueError as exc:
                    _fail("errors.kind", self.errors.kind,
                          f"the {pair.name} {gear} is outside ISO 1328-1:2013: {exc}")

    @classmethod
    def from_dict(cls, raw: Mapping) -> GenerateConfig:
        """The typed config of a resolved generate config (a plain dict without the runtime
        ``_cwd``/``_overrides``/``_hydra_dir`` keys); :class:`ConfigError` naming key and
        value when it cannot be run."""
        return from_dict(cls, raw, error_cls=ConfigError)


def as_generate_config(cfg: GenerateConfig | Mapping) -> GenerateConfig:
    """``cfg`` as a :class:`GenerateConfig` (a plain resolved dict, e.g. a dataset card's
    ``config``, is converted and checked)."""
    return cfg if isinstance(cfg, GenerateConfig) else GenerateConfig.from_dict(cfg)


def as_dynamics_config(dynamics: DynamicsConfig | Mapping) -> DynamicsConfig:
    """``dynamics`` as a :class:`DynamicsConfig` (a plain dict, e.g. a dataset card's
    ``config["dynamics"]``, is converted and checked)."""
    if isinstance(dynamics, DynamicsConfig):
        return dynamics
    return from_dict(DynamicsConfig, dynamics, owner="dynamics", error_cls=ConfigError)


def validate_config(cfg: GenerateConfig | Mapping) -> GearPair:
    """Check a generate config (typed, or a resolved plain dict); return its gear pair."""
    return as_generate_config(cfg).gear.pair()


def errors_enabled(cfg: GenerateConfig | Mapping) -> bool:
    """Whether the config draws gear deviations (``errors.kind != none``)."""
    return as_generate_config(cfg).errors.enabled


# --- from the config to the design rows ------------------------------------------------

def _classes(faults: FaultsConfig) -> list[dict]:
    """Fault classes in design order: the pitting grades, then the broken tooth."""
    classes = [{"fault_type": "healthy" if g.healthy else "pitting",
                "grade": int(g.grade), "grade_name": str(g.name),
                "area_fraction": [float(v) for v in g.area_fraction]}
               for g in faults.grades]
    if faults.broken_tooth.enabled:
        classes.append({"fault_type": "broken_tooth", "grade": -1, "grade_name": "broken_tooth",
                        "area_fraction": [0.0, 0.0]})
    return classes


def _cells(cfg: GenerateConfig) -> list[dict]:
    op = cfg.operating
    factors = itertools.product(_classes(cfg.faults), op.profiles, op.speeds_rpm,
                                op.torques_nm, cfg.sensor.snr_levels_db)
    return [{"cls": c, "profile": p, "speed_rpm": float(s), "torque_nm": float(t),
             "snr_db": None if n is None else float(n)} for c, p, s, t, n in factors]


def _recording_id(spec: dict) -> str:
    blob = json.dumps({k: v for k, v in spec.items() if k not in ("index", "recording_id")},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _spec(cfg: GenerateConfig, pair: GearPair, index: int, cell: dict, replicate: int) -> dict:
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), index]))
    faults, op, sen = cfg.faults, cfg.operating, cfg.sensor
    cls = cell["cls"]
    spec: dict[str, Any] = {
        "index": index, "replicate": replicate,
        "fault_type": cls["fault_type"], "grade": cls["grade"], "grade_name": cls["grade_name"],
        "gear_pair": pair.name, "dynamics": cfg.dynamics.preset,
    }
    tooth = int(rng.integers(pair.pinion.teeth)) if faults.tooth == "random" else int(faults.tooth)
    pits: list[list[float]] = []
    target = 0.0
    if cls["fault_type"] == "pitting":
        target = float(rng.uniform(*cls["area_fraction"]))
        radius = float(rng.uniform(*faults.pit_radius_m))
        depth = float(rng.uniform(*faults.pit_depth_m))
        layout = random_pitted_tooth(pair, target, radius, depth,
                                     seed=int(rng.integers(2**31)), tooth=tooth,
                                     radius_jitter=float(faults.pit_radius_jitter))
        pits = _pit_rows(layout)
    broken_gear, remaining = "", 1.0
    if cls["fault_type"] == "broken_tooth":
        b = faults.broken_tooth
        broken_gear = b.gear if b.gear != "random" else str(rng.choice(["pinion", "wheel"]))
        if broken_gear == "wheel":
            tooth = int(rng.integers(pair.wheel.teeth))
        remaining = float(rng.uniform(*b.remaining_width_fraction))
    spec.update({
        "faulty_tooth": tooth if cls["fault_type"] != "healthy" else -1,
        "faulty_gear": ("pinion" if cls["fault_type"] == "pitting" else broken_gear),
        "pitted_area_fraction": target,
        **_pit_labels(pits),
        "broken_remaining_width_fraction": remaining,
    })
    speed = cell["speed_rpm"]
    start, end = _profile_speeds(op, cell["profile"], speed, replicate)
    spec.update({
        "speed_profile": cell["profile"], "speed_rpm": speed,
        "start_speed_rpm": float(start), "end_speed_rpm": float(end),
        "speed_fluctuation_rel": float(rng.uniform(*op.speed_fluctuation_rel)),
        "initial_angle_rad": _initial_angle(op, rng),
        "torque_nm": cell["torque_nm"],
    })
    spec.update({"snr_db": cell["snr_db"], "fs_hz": float(sen.fs_hz), "duration_s": float(sen.duration_s),
                 **_housing_draws(rng, sen), "seed": int(rng.integers(2**31))})
    spec.update(_nuisance_draws(cfg, pair, rng, stream_key=(int(cfg.seed), index)))
    spec["recording_id"] = _recording_id(spec)
    return spec


def _housing_draws(rng: np.random.Generator, sen: SensorConfig) -> dict:
    """The housing modes of a recording (or of a unit), from ``rng``."""
    hous = sen.housing
    n_modes = int(hous.n_modes)
    return {"housing_resonances_hz": sorted(float(v) for v in rng.uniform(*hous.resonance_range_hz, n_modes)),
            "housing_damping_ratios": [float(v) for v in rng.uniform(*hous.damping_range, n_modes)],
            "housing_gains": [float(v) for v in rng.uniform(*hous.gain_range, n_modes)]}


def _nuisance_draws(cfg: GenerateConfig, pair: GearPair, rng: np.random.Generator, stream_key: tuple) -> dict:
    """The draws after the housing and the noise seed, in this order: the second-stage tone
    and the dynamics factors from ``rng``; the force path (no draw); the shaft lines and the
    gear deviations from streams of their own, ``SeedSequence(stream_key)`` spawned by their
    keys. A grid row calls it with its own stream (``(seed, index)``), a unit once for life."""
    sen = cfg.sensor
    spec: dict[str, Any] = {}
    if sen.second_stage is not None:
        # drawn after everything else, so the other nuisances of a recording do not move
        # when the tone is switched on; absent keys (tone off) leave existing ids unchanged
        t = sen.second_stage
        tone = ShaftLockedTone.randomized(
            rng, order=float(t.order), n_harmonics=int(t.n_harmonics),
            amplitude_ratio_range=tuple(t.amplitude_ratio_range),
            harmonic_weight_range=tuple(t.harmonic_weight_range),
            am_order=float(t.am_order), am_depth_range=tuple(t.am_depth_range))
        spec.update({
            "second_stage_order": tone.order,
            "second_stage_amplitude_ratio": tone.amplitude_ratio,
            "second_stage_harmonic_weights": list(tone.harmonic_weights),
            "second_stage_phases_rad": list(tone.phases_rad),
            "second_stage_am_order": tone.am_order,
            "second_stage_am_depth": tone.am_depth,
            "second_stage_am_phase_rad": tone.am_phase_rad,
        })
    if sen.path is not None:
        # fixed fields: no draw (absent: no force path, every existing id unchanged); drawn
        # ranges: from a stream of their own, so no other draw moves
        prng = np.random.default_rng(np.random.SeedSequence(list(stream_key), spawn_key=(_PATH_STREAM,)))
        res = sen.path.draw(prng)
        spec.update({f"path_{k}": (str(res[k]) if k == "drive" else float(res[k]))
                     for k in _PATH_KEYS})
        spec.update({f"path_{k}": v for k, v in sen.path.draw_extra_modes(prng, res).items()})
    if sen.shaft is not None:
        # Shaft unbalance / misalignment, from a stream of its own (absent: no key, nothing
        # drawn, ids unchanged; present: no other draw moves)
        srng = np.random.default_rng(np.random.SeedSequence(list(stream_key), spawn_key=(_SHAFT_STREAM,)))
        exc, grades = sen.shaft.draw(srng)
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
    for key, scale_range in cfg.dynamics.nuisance_ranges():
        # Nuisance for sim -> real: bearing stiffness and gear masses set the modes a tooth
        # fault rings, and a real gearbox's are unknown. Log-uniform factors, drawn last so
        # the recording's other draws do not move (absent: nothing drawn, ids unchanged).
        lo, hi = (math.log(float(v)) for v in scale_range)
        spec[key] = float(math.exp(rng.uniform(lo, hi)))
    if cfg.dynamics.contact_extension not in (None, "none"):
        spec["contact_extension"] = cfg.dynamics.contact_extension   # absent: ids unchanged
    if cfg.errors.enabled:
        # Gear deviations from a stream of their own (absent with errors: none: nothing
        # drawn, ids unchanged; present, the recording's other draws do not move). The
        # classes and the deviation seed redraw them exactly (spec_deviations); their sizes
        # are labels.
        erng = np.random.default_rng(np.random.SeedSequence(list(stream_key), spawn_key=(_ERRORS_STREAM,)))
        grades = tuple(int(erng.integers(lo, hi + 1)) for lo, hi in cfg.errors.classes())
        dev_seed = int(erng.integers(2**31))
        spec.update({"errors": str(cfg.errors.kind), "deviation_seed": dev_seed,
                     **deviation_metadata(draw_pair_deviations(pair, grades, dev_seed), grades)})
    return spec


def build_design(cfg: GenerateConfig | Mapping) -> tuple[GearPair, list[dict]]:
    """The gear pair and the design rows (specs) of a generate config: a
    :class:`GenerateConfig`, or a resolved plain dict (e.g. a dataset card's ``config``),
    which is checked first (:class:`ConfigError`)."""
    cfg = as_generate_config(cfg)
    pair = cfg.gear.pair()
    cells = _cells(cfg)
    specs = []
    if cfg.design == "grid":
        for cell in cells:
            for r in range(int(cfg.replicates)):
                specs.append(_spec(cfg, pair, len(specs), cell, r))
    elif cfg.design == "units":
        for u in range(cfg.units.n_units):
            specs += _unit_specs(cfg, pair, u, len(specs))
    else:
        pick = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), 2**31]))
        for i in range(int(cfg.n_recordings)):
            specs.append(_spec(cfg, pair, i, cells[int(pick.integers(len(cells)))], i))
    return pair, specs


def _life(cfg: GenerateConfig, rng: np.random.Generator) -> list[dict]:
    """A unit's states in order: ``{"state", "grade", "grade_name", "area"}``; the pitted
    areas are drawn uniformly in each grade's range and sorted, so they rise through the grades."""
    healthy = next(g for g in cfg.faults.grades if g.healthy)
    pitting = sorted((g for g in cfg.faults.grades if not g.healthy), key=lambda g: g.area_fraction[0])
    u = cfg.units
    states = [{"grade": int(healthy.grade), "grade_name": healthy.name, "area": 0.0}
              for _ in range(u.baseline_states + u.healthy_states)]
    for g in pitting:
        areas = np.sort(rng.uniform(*g.area_fraction, u.states_per_grade))
        states += [{"grade": int(g.grade), "grade_name": g.name, "area": float(a)} for a in areas]
    return [{"state": i, **st} for i, st in enumerate(states)]


def _unit_specs(cfg: GenerateConfig, pair: GearPair, unit: int, first_index: int) -> list[dict]:
    """The design rows of gearbox ``unit``: every state of its life at every operating point.

    The unit's nuisance is drawn once from its own stream; each recording draws only its
    start angle and its noise / speed-wobble seed from ``SeedSequence([seed, index])``.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), unit], spawn_key=(_UNITS_STREAM,)))
    faults, op, sen, u = cfg.faults, cfg.operating, cfg.sensor, cfg.units
    levels = sen.snr_levels_db
    snr = levels[unit % len(levels)]
    tooth = int(rng.integers(pair.pinion.teeth)) if faults.tooth == "random" else int(faults.tooth)
    radius = float(rng.uniform(*faults.pit_radius_m))
    depth_last = float(rng.uniform(*faults.pit_depth_m))
    life = _life(cfg, rng)
    faulty = [st for st in life if st["area"] > 0]
    layouts = growing_pitted_tooth(pair, [st["area"] for st in faulty], radius,
                                   (float(faults.pit_depth_m[0]), depth_last), seed=int(rng.integers(2**31)),
                                   tooth=tooth, radius_jitter=float(faults.pit_radius_jitter),
                                   growth=float(u.pit_growth),
                                   nucleus_x_range_m=(single_contact_dedendum_x_range_m(pair)
                                                      if u.pit_nucleus == "lpstc_pitch" else None))
    layout_of = {st["state"]: lay for st, lay in zip(faulty, layouts)}
    constant = {
        "unit_id": f"u{unit:04d}", "gear_pair": pair.name, "dynamics": cfg.dynamics.preset,
        "speed_fluctuation_rel": float(rng.uniform(*op.speed_fluctuation_rel)),
        "snr_db": None if snr is None else float(snr), "fs_hz": float(sen.fs_hz), "duration_s": float(sen.duration_s),
        **_housing_draws(rng, sen),
        **_nuisance_draws(cfg, pair, rng, stream_key=(int(cfg.seed), _UNITS_STREAM, unit)),
    }
    n_states = len(life)
    points = _unit_points(op, u, rng)
    n_base = u.baseline_states * int(cfg.replicates)
    specs = []
    for st in life:
        lay = layout_of.get(st["state"])
        pits = [] if lay is None else _pit_rows(lay)
        is_base = st["state"] < u.baseline_states
        for profile, speed, torque in points:
            for r in range(int(cfg.replicates)):
                index = first_index + len(specs)
                rec = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), index]))
                start, end = _profile_speeds(op, profile, float(speed), r)
                spec = {
                    "index": index, "replicate": r, "state": st["state"],
                    "age": st["state"] / max(n_states - 1, 1), "baseline": is_base,
                    # baseline recordings a monitored recording here is compared with (a
                    # baseline recording itself: with the others)
                    "n_baseline": n_base - 1 if is_base else n_base,
                    "fault_type": "pitting" if pits else "healthy", "grade": st["grade"],
                    "grade_name": st["grade_name"],
                    "faulty_tooth": tooth if pits else -1, "faulty_gear": "pinion" if pits else "",
                    "pitted_area_fraction": st["area"], **_pit_labels(pits),
                    "broken_remaining_width_fraction": 1.0,
                    "speed_profile": profile, "speed_rpm": float(speed),
                    "start_speed_rpm": start, "end_speed_rpm": end,
                    "initial_angle_rad": _initial_angle(op, rec),
                    "torque_nm": float(torque), "seed": int(rec.integers(2**31)),
                    **constant,
                }
                spec["recording_id"] = _recording_id(spec)
                specs.append(spec)
    return specs


def _unit_points(op: OperatingConfig, u: UnitsConfig, rng: np.random.Generator) -> list[tuple]:
    """A unit's operating points ``(profile, speed_rpm, torque_nm)``: the ``operating`` grid,
    or ``u.operating_points`` constant-speed duty points drawn uniformly (speed, torque) from
    the unit's stream after every other unit draw (so grid designs draw exactly as before),
    sorted by speed."""
    if u.operating_points is None:
        return list(itertools.product(op.profiles, op.speeds_rpm, op.torques_nm))
    speeds = rng.uniform(*u.speed_range_rpm, u.operating_points)
    torques = rng.uniform(*u.torque_range_nm, u.operating_points)
    return sorted(("constant", round(float(v), 3), round(float(t), 3)) for v, t in zip(speeds, torques))


def _initial_angle(op: OperatingConfig, rng: np.random.Generator) -> float:
    """The pinion angle at t = 0: drawn uniformly from ``rng`` (``initial_angle: random``) or fixed."""
    ia = op.initial_angle
    return float(rng.uniform(0, 2 * math.pi)) if ia == "random" else float(ia)


def _pit_rows(layout: PittedTooth) -> list[list[float]]:
    """A pit layout as the spec stores it: ``[radius_m, depth_m, center_radius_m, center_z_m]`` per pit."""
    return [[p.radius_m, p.depth_m, p.center_radius_m, p.center_z_m] for p in layout.pits]


def _pit_labels(pits: list[list[float]]) -> dict:
    """The pit columns of a spec (in manifest order): count, mean radius, depth, the layout."""
    return {"n_pits": len(pits),
            "pit_radius_mean_m": float(np.mean([p[0] for p in pits])) if pits else 0.0,
            "pit_depth_m": float(pits[0][1]) if pits else 0.0,
            "pits": pits}


def _profile_speeds(op: OperatingConfig, profile: str, speed: float, replicate: int) -> tuple[float, float]:
    """Start and end speed of a recording (a ramp alternates run-up and run-down by replicate)."""
    if profile != "ramp":
        return speed, speed
    lo, hi = speed * (1 - op.ramp_span / 2), speed * (1 + op.ramp_span / 2)
    return (lo, hi) if replicate % 2 == 0 else (hi, lo)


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


def spec_pair_and_dynamics(gear_pair: str, dynamics: DynamicsConfig | Mapping):
    """``(GearPair, DynamicParams)`` of a dataset: the ``gear_pair`` preset and the
    ``dynamics`` group's preset at that pair's mean mesh stiffness (``dynamics``: a
    :class:`DynamicsConfig`, or the group as a plain dict, e.g. a dataset card's)."""
    pair = gear_pair_preset(gear_pair)
    return pair, dynamic_preset(as_dynamics_config(dynamics).preset, pair, mesh_stiffness(pair).mean_n_per_m)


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
                           deviations=spec_deviations(spec, pair), deviation_grades=_spec_grades(spec),
                           contact_extension=spec.get("contact_extension") if isinstance(spec.get("contact_extension"), str) else "none")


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
        drive = spec.get("path_drive", "mesh_force")
        path = ForcePath(spec["path_housing_mass_kg"], spec["path_mount_stiffness_n_per_m"],
                         spec["path_damping_ratio"], drive=drive)
        if isinstance(spec.get("path_extra_housing_masses_kg"), (list, tuple, np.ndarray)):
            path = ModalForcePath((path, *(
                ForcePath(m, k, z, drive=drive) for m, k, z in zip(
                    spec["path_extra_housing_masses_kg"], spec["path_extra_mount_stiffnesses_n_per_m"],
                    spec["path_extra_damping_ratios"]))))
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
