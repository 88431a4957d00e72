"""Simulate recordings: mesh stiffness -> 6-DOF dynamics -> sensor, in a few lines.

    >>> from gearml.physics.geometry import gear_pair_preset
    >>> from gearml.physics.faults import random_pitted_tooth
    >>> from gearml.signals.simulate import simulate_recording
    >>> pair = gear_pair_preset("seed_19_48")
    >>> tooth = random_pitted_tooth(pair, severity=0.25, radius_m=0.8e-3, depth_m=0.4e-3, seed=0)
    >>> rec = simulate_recording(pair, faults=[tooth], speed_rpm=300, torque_nm=11.9,
    ...                          duration_s=1.0, snr_db=20, seed=0)
    >>> rec.signals["acceleration_m_s2"].shape, rec.fs_hz
    ((10000,), 10000.0)

A recording has three channels at ``fs_hz``: ``acceleration_m_s2`` (pinion bearing
acceleration through the housing, anti-aliased, decimated, with noise), ``tach_v`` (a
once-per-revolution 0/5 V pulse of the pinion shaft) and ``speed_rpm`` (the nominal
pinion speed). ``metadata`` holds the operating point and fault description.

Gear errors (issue #14): an item with ``deviations`` (ISO 1328 manufacturing deviations of
pinion and wheel, :mod:`gearml.physics.deviations`) is simulated with the per-pair,
one-sided contact model (:func:`gearml.physics.stiffness.mesh_excitation` ->
:class:`~gearml.physics.excitation.MeshExcitation`); its metadata gains the deviation sizes
and ``separation_fraction``. Items without deviations, or with all-zero ones, take the
linear TVMS path unchanged, bit for bit.

Each recording is simulated with ``PAD_S`` of extra signal before and after the kept
window, so neither the start from the static deflection nor the decimation filter's
edges show in the data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gearml.physics.deviations import GearDeviations, deviation_magnitudes
from gearml.physics.dynamics import (DEFAULT_STEP_S, DynamicParams, dynamic_preset,
                               simulate_dynamics_batch)
from gearml.physics.excitation import MeshExcitation
from gearml.physics.faults import BrokenTooth, PittedTooth, pitted_area_fraction
from gearml.physics.geometry import GearPair
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import (CONTACT_EXTENSIONS, MeshStiffness, mesh_excitation,
                                     mesh_stiffness)
from gearml.signals.recording import Recording
from gearml.signals.sensor import SensorModel, tach_pulses

__all__ = ["PAD_S", "SimulationInput", "deviation_metadata", "simulate_batch",
           "simulate_recording"]

PAD_S = 0.05
#: recordings per dynamics call on the gear-error path, which keeps the mesh force of every
#: integrator step for the separated share (8 bytes a step: 10 MB for 8 s at 160 kHz)
_ERROR_CHUNK = 8


@dataclass(frozen=True)
class SimulationInput:
    """Everything that defines one simulated recording (see :func:`simulate_batch`).

    ``stiffness`` replaces the mesh table built from ``pair`` and ``faults``: a
    :class:`MeshStiffness` (linear model) or a :class:`MeshExcitation` (gear errors).
    ``deviations`` is ``None`` (perfect gears: today's model) or the ``(pinion, wheel)``
    :class:`GearDeviations` (either may be ``None``); ``deviation_grades`` the ISO 1328
    classes they were drawn for, if known (metadata only).
    """

    pair: GearPair
    speed: SpeedProfile
    torque_nm: float
    faults: tuple = ()
    sensor: SensorModel = field(default_factory=SensorModel)
    dynamics: DynamicParams | str = "physical"
    seed: int = 0
    stiffness: MeshStiffness | MeshExcitation | None = None
    deviations: tuple[GearDeviations | None, GearDeviations | None] | None = None
    deviation_grades: tuple[int, int] | None = None
    contact_extension: str = "none"

    def __post_init__(self) -> None:
        if self.contact_extension not in CONTACT_EXTENSIONS:
            raise ValueError(f"SimulationInput.contact_extension = {self.contact_extension!r}: "
                             f"unknown; choose one of {list(CONTACT_EXTENSIONS)}")
        dev = self.deviations
        if dev is not None:
            if not (isinstance(dev, (tuple, list)) and len(dev) == 2
                    and all(d is None or isinstance(d, GearDeviations) for d in dev)):
                raise ValueError(f"SimulationInput.deviations = <{type(dev).__name__}>: must be None "
                                 "or a (pinion, wheel) pair of GearDeviations (or None)")
            object.__setattr__(self, "deviations", tuple(dev))
            if isinstance(self.stiffness, MeshStiffness) and self.has_errors:
                raise ValueError("SimulationInput.stiffness: a MeshStiffness cannot carry the "
                                 "deviations; give a MeshExcitation or leave stiffness None")
        g = self.deviation_grades
        if g is not None:
            if not (isinstance(g, (tuple, list)) and len(g) == 2):
                raise ValueError(f"SimulationInput.deviation_grades = {g!r}: must be None or "
                                 "(pinion grade, wheel grade)")
            object.__setattr__(self, "deviation_grades", tuple(int(v) for v in g))
        if self.contact_extension != "none" and self.stiffness is not None:
            raise ValueError(f"SimulationInput.contact_extension = {self.contact_extension!r}: "
                             "only for the mesh tables built here (no prebuilt stiffness)")

    @property
    def has_errors(self) -> bool:
        """Simulated with per-pair contact: non-zero deviations or a MeshExcitation."""
        if isinstance(self.stiffness, MeshExcitation):
            return True
        return self.deviations is not None and any(d is not None and not d.is_zero
                                                   for d in self.deviations)


def _padded_profile(speed: SpeedProfile, duration_s: float, pad_s: float) -> SpeedProfile:
    """The same profile over [-pad, duration + pad], re-based to start at t = 0.

    A ramp keeps its rate, so over the kept window it runs exactly from ``start_rpm``
    to ``end_rpm``; the initial angle is moved back by the padding so the kept
    window starts at ``speed.initial_angle_rad``.
    """
    total = duration_s + 2 * pad_s
    if speed.kind == "constant":
        start = end = speed.start_rpm
    else:
        rate_rpm_s = (speed.end_rpm - speed.start_rpm) / speed.duration_s
        start = speed.start_rpm - rate_rpm_s * pad_s
        end = speed.start_rpm + rate_rpm_s * (duration_s + pad_s)
        if start <= 0 or end <= 0:
            raise ValueError(f"speed = {speed.start_rpm!r} -> {speed.end_rpm!r} rpm: the ramp "
                             f"reaches zero speed within the {pad_s} s padding")
    omega0 = start * math.pi / 30.0
    return SpeedProfile(kind=speed.kind, start_rpm=start, end_rpm=end if speed.kind == "ramp" else None,
                        duration_s=total, initial_angle_rad=speed.initial_angle_rad - omega0 * pad_s,
                        fluctuation_rel=speed.fluctuation_rel,
                        fluctuation_band_hz=speed.fluctuation_band_hz,
                        fluctuation_components=speed.fluctuation_components, seed=speed.seed)


def fault_metadata(pair: GearPair, faults) -> dict:
    """Flat description of the faults (labels for datasets)."""
    pits = [p for f in faults if isinstance(f, PittedTooth) for p in f.pits]
    pitted = [f for f in faults if isinstance(f, PittedTooth) and f.pits]
    broken = [f for f in faults if isinstance(f, BrokenTooth)]
    fault_type = "broken_tooth" if broken else ("pitting" if pitted else "healthy")
    return {
        "fault_type": fault_type,
        "pitted_area_fraction": pitted_area_fraction(pair, pits) if pits else 0.0,
        "n_pits": len(pits),
        "pit_radius_mean_m": float(np.mean([p.radius_m for p in pits])) if pits else 0.0,
        "pit_depth_mean_m": float(np.mean([p.depth_m for p in pits])) if pits else 0.0,
        "faulty_tooth": int((pitted or broken)[0].tooth) if (pitted or broken) else -1,
        "faulty_gear": (broken[0].gear if broken else "pinion") if (pitted or broken) else "",
    }


def deviation_metadata(deviations, grades=None) -> dict:
    """Flat description of a recording's gear deviations: ``pinion_grade`` and
    ``wheel_grade`` (when ``grades`` is given), then per gear ``<gear>_single_pitch_max_m``,
    ``<gear>_cumulative_pitch_span_m``, ``<gear>_runout_m``, ``<gear>_profile_rms_m``
    (:func:`gearml.physics.deviations.deviation_magnitudes`; zeros for a perfect gear,
    NaN where the deviations are unknown, e.g. a prebuilt MeshExcitation)."""
    out: dict = {}
    if grades is not None:
        out.update({"pinion_grade": int(grades[0]), "wheel_grade": int(grades[1])})
    for gear, d in zip(("pinion", "wheel"), deviations or (None, None)):
        if d is None:
            sizes = dict.fromkeys(("single_pitch_max_m", "cumulative_pitch_span_m", "runout_m",
                                   "profile_rms_m"), 0.0 if deviations is not None else math.nan)
        else:
            sizes = deviation_magnitudes(d)
        out.update({f"{gear}_{k}": v for k, v in sizes.items()})
    return out


def _mean_stiffness(k) -> float:
    if isinstance(k, MeshExcitation):
        return float(np.mean(k.total_stiffness_n_per_m))
    return k.mean_n_per_m


def simulate_batch(items: list[SimulationInput], duration_s: float, fs_hz: float = 10_000.0,
                   method: str = "rk4", step_s: float | None = None) -> list[Recording]:
    """Simulate several recordings with one time grid (compiled, parallel over the batch).

    All items share ``duration_s``, the output rate ``fs_hz`` and the integrator.
    Each item's ``seed`` drives its sensor noise, so results do not depend on how
    recordings are grouped into batches. Items with gear errors
    (:attr:`SimulationInput.has_errors`) run on the per-pair contact path, the others on
    the linear one, whatever the mix; the metadata of an item with ``deviations`` has
    :func:`deviation_metadata` and ``separation_fraction`` (the share of the kept window's
    integrator steps with no tooth pair in contact; 0 on the linear path).
    """
    if not items:
        raise ValueError("items = []: need at least one recording to simulate")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r}: must be a positive number of seconds")
    step = DEFAULT_STEP_S[method] if step_s is None else step_s
    ratio = 1.0 / (step * fs_hz)
    if abs(ratio - round(ratio)) > 1e-9:
        raise ValueError(f"step_s = {step!r}: must divide the output period 1/fs_hz = {1 / fs_hz!r} s")
    fs_sim = 1.0 / step
    n_out = int(round(duration_s * fs_hz))
    pad_out = int(round(PAD_S * fs_hz))
    total = (n_out + 2 * pad_out) / fs_hz

    stiffs, params, speeds = [], [], []
    for it in items:
        if it.stiffness is not None:
            k = it.stiffness
        elif it.has_errors:
            # corner contact with errors: in the one-sided contact (a pair touches when the
            # dynamic deflection exceeds its error + corner gap); without, the quasi-static
            # load-sharing table below, as before
            k = mesh_excitation(it.pair, it.faults, it.deviations,
                                contact_extension=it.contact_extension)
        elif it.contact_extension != "none":
            k = mesh_stiffness(it.pair, it.faults, contact_extension=it.contact_extension,
                               torque_nm=it.torque_nm)
        else:
            k = mesh_stiffness(it.pair, it.faults)
        stiffs.append(k)
        p = it.dynamics
        if isinstance(p, str):
            # mesh damping follows the healthy mean stiffness, so it is not a fault cue
            p = dynamic_preset(p, it.pair, mesh_stiffness(it.pair).mean_n_per_m)
        params.append(p)
        speeds.append(_padded_profile(it.speed, duration_s, PAD_S))

    # the linear items in one call, as before (bit for bit); the gear-error items in chunks
    # that keep the contact state (pairs in contact per step) for the separation share
    accel: list = [None] * len(items)
    separated: list = [None] * len(items)
    every = int(round(ratio))
    keep = slice(pad_out * every, (pad_out + n_out) * every)
    linear = [b for b, it in enumerate(items) if not isinstance(stiffs[b], MeshExcitation)]
    errors = [b for b in range(len(items)) if isinstance(stiffs[b], MeshExcitation)]
    groups = ([(linear, False)] if linear else []) + [
        (errors[i:i + _ERROR_CHUNK], True) for i in range(0, len(errors), _ERROR_CHUNK)]
    for idx, contact in groups:
        res = simulate_dynamics_batch([items[b].pair for b in idx], [params[b] for b in idx],
                                      [stiffs[b] for b in idx], [speeds[b] for b in idx],
                                      [float(items[b].torque_nm) for b in idx],
                                      duration_s=total + 0.5 / fs_sim, step_s=step, method=method,
                                      store_extras=False, store_force=contact)
        for j, b in enumerate(idx):
            accel[b] = res.pinion_accel_m_s2[j]
            if contact:
                # no pair touches exactly where the mesh force is 0 (one-sided contact)
                separated[b] = float(np.mean(res.mesh_force_n[j][keep] == 0.0))
    t_out = (pad_out + np.arange(n_out)) / fs_hz
    out = []
    for b, it in enumerate(items):
        rng = np.random.default_rng(it.seed)
        angle_full = speed_full = None
        if it.sensor.second_stage is not None or it.sensor.shaft is not None:
            # the second-stage tone and the shaft forces are locked to the nominal pinion
            # (input-shaft) angle at the output samples of the padded record (decimated
            # sample n is at n / fs_hz)
            n_full = -(-accel[b].size // it.sensor.validate_input_rate(fs_sim))
            t_full = np.arange(n_full) / fs_hz
            angle_full = np.asarray(speeds[b].angle_rad(t_full))
            if it.sensor.shaft is not None:
                speed_full = np.asarray(speeds[b].speed_rad_s(t_full))
        acc = it.sensor.apply(accel[b], fs_sim, rng=rng, shaft_angle_rad=angle_full,
                              shaft_speed_rad_s=speed_full)
        acc = acc[pad_out:pad_out + n_out]
        if acc.size != n_out:
            raise RuntimeError(f"internal: got {acc.size} samples, expected {n_out}")
        angle = np.asarray(speeds[b].angle_rad(t_out))
        rpm = np.asarray(speeds[b].speed_rpm(t_out))
        tach = tach_pulses(angle, fs_hz)
        meta = {
            "gear_pair": it.pair.name,
            "dynamics": params[b].name,
            "speed_profile": it.speed.kind,
            "speed_rpm": float(it.speed.start_rpm),
            "end_speed_rpm": float(it.speed.end_rpm),
            "speed_fluctuation_rel": float(it.speed.fluctuation_rel),
            "torque_nm": float(it.torque_nm),
            "snr_db": it.sensor.snr_db,
            "fs_hz": float(fs_hz),
            "duration_s": float(duration_s),
            "mesh_frequency_hz": it.pair.mesh_frequency_hz(float(it.speed.start_rpm)),
            "mean_mesh_stiffness_n_per_m": _mean_stiffness(stiffs[b]),
            "seed": int(it.seed),
            **fault_metadata(it.pair, it.faults),
        }
        if it.deviations is not None or separated[b] is not None:
            meta.update(deviation_metadata(it.deviations, it.deviation_grades))
            meta["separation_fraction"] = 0.0 if separated[b] is None else separated[b]
        if it.contact_extension != "none":
            meta["contact_extension"] = it.contact_extension
        if it.sensor.second_stage is not None:
            meta["second_stage_order"] = it.sensor.second_stage.order
            meta["second_stage_amplitude_ratio"] = it.sensor.second_stage.amplitude_ratio
        if it.sensor.shaft is not None:
            w0 = float(it.speed.start_rpm) * math.pi / 30.0
            meta["shaft_unbalance_forces_n"] = [float(f) for o, f, _ in
                                                it.sensor.shaft.lines(w0)[:len(it.sensor.shaft.rotor_orders)]]
        out.append(Recording({"acceleration_m_s2": acc, "tach_v": tach, "speed_rpm": rpm},
                             float(fs_hz), meta))
    return out


def simulate_recording(pair: GearPair, faults=(), speed_rpm: float | None = 300.0,
                       torque_nm: float = 11.9, duration_s: float = 1.0,
                       fs_hz: float = 10_000.0, snr_db: float | None = None,
                       seed: int = 0, speed: SpeedProfile | None = None,
                       sensor: SensorModel | None = None, dynamics: DynamicParams | str = "physical",
                       method: str = "rk4", deviations=None) -> Recording:
    """Simulate one recording of ``pair`` with ``faults`` at a speed and torque.

    ``speed`` (a :class:`SpeedProfile`, e.g. a run-up) overrides ``speed_rpm``.
    ``sensor`` overrides the default :class:`SensorModel` (one 3.5 kHz housing mode);
    ``snr_db`` sets its noise (None: noiseless). ``dynamics`` is a preset name or a
    :class:`DynamicParams`; ``method="generalized_alpha"`` for stiff sets such as
    ``"seed_table1"``. ``deviations``: ``(pinion, wheel)`` :class:`GearDeviations` (e.g.
    :func:`gearml.physics.deviations.draw_pair_deviations`) for gear errors and separation.
    """
    if speed is None:
        if speed_rpm is None:
            raise ValueError("speed_rpm = None: give a speed in rpm or a SpeedProfile")
        speed = SpeedProfile.constant(float(speed_rpm), duration_s=duration_s)
    if sensor is None:
        sensor = SensorModel(fs_out_hz=fs_hz, snr_db=snr_db)
    elif snr_db is not None:
        raise ValueError("snr_db and sensor both given: set snr_db on the SensorModel")
    item = SimulationInput(pair=pair, speed=speed, torque_nm=torque_nm, faults=tuple(faults),
                           sensor=sensor, dynamics=dynamics, seed=seed, deviations=deviations)
    return simulate_batch([item], duration_s, fs_hz, method=method)[0]
