"""Force-driven housing transfer path: from the simulated pinion bearing acceleration to the
acceleration of a housing mode that carries the accelerometer.

Why
---
The 6-DOF model (:mod:`gearml.physics.dynamics`) grounds both bearings on a rigid housing
and records the pinion bearing acceleration ``ÿ1``. That signal is the acceleration of the
gear body: above a few hundred Hz it is dominated by the pinion-on-bearing mode (3.4 kHz for
``seed_19_48`` with the ``physical`` preset), and the base-excited housing modes of
:func:`gearml.signals.sensor.housing_transfer` (unit static gain, 2-6 kHz) amplify that mode
further. An accelerometer on a real gearbox housing instead reads the housing's response to
the *forces* the shaft puts into it (Randall 2011, ch. 2; Smith, *Gear Noise and Vibration*,
2003, ch. 1: the bearing forces reach the casing, whose low modes then dominate what is
measured). This module is that path.

Model (one-way coupled, SDOF housing mode normalised at the accelerometer)
------------------------------------------------------------------------------
The force on the housing mode is recovered exactly from the pinion's lateral equation of
motion ``m1 ÿ1 + cb1 ẏ1 + kb1 y1 = -F_mesh``::

    drive = "mesh_force"    : F = -(m1 s² + cb1 s + kb1) Y1(s)   (dynamic mesh force, LOA)
    drive = "bearing_force" : F = -(cb1 s + kb1) Y1(s)           (pinion bearing force)

and drives a housing mode of modal mass ``m_h`` on a mount stiffness ``k_h`` with viscous
damping ``c_h = 2 ζ sqrt(k_h m_h)``; the accelerometer reads ``a_h = s² X_h``. With
``Ÿ1 = s² Y1`` (sign dropped: an accelerometer's polarity is a convention)::

    H(s) = A_h(s) / Ÿ1(s) = N(s) / (m_h s² + c_h s + k_h)
    N(s) = m1 s² + cb1 s + kb1    (mesh_force)      N(s) = cb1 s + kb1    (bearing_force)

Closed forms (``ω_h = sqrt(k_h/m_h)``): ``H(0) = kb1 / k_h``;
``|H(jω_h)| = |kb1 - m1 ω_h² + j ω_h cb1| / (ω_h c_h)``; far above ``ω_h``,
``H → m1/m_h`` (mesh_force) or ``H ≈ (kb1 + jω cb1) / (-m_h ω²)`` (bearing_force).

Why ``mesh_force`` is the default: below the pinion-bearing mode the bearing (6.56e8 N/m)
is an order of magnitude stiffer than a housing mount (~7e7 N/m), so the pinion rides with
the housing and what accelerates the assembly is the mesh force (the pinion mass is part of
``m_h``). ``bearing_force`` is the textbook blocked bearing force on a rigid source; both
are given so that the choice can be measured (:mod:`gearml.validation.levels`).

Assumptions (state them when you quote levels)
----------------------------------------------
* One-way coupling: the housing motion does not feed back into the gear dynamics (the 6-DOF
  model's bearings stay grounded). Near the housing resonance that is an approximation.
* One housing mode, normalised to 1 at the accelerometer, wheel bearing at its node (a
  pinion-side wall / rocking mode): its modal force is the pinion-side force alone.
* ``m1``, ``kb1``, ``cb1`` must be the ones the dynamics used (:meth:`ForcePath.with_source`).

Discretisation: bilinear transform prewarped at ``f_h`` (exact resonance at any rate), as
:func:`gearml.signals.sensor.housing_mode_sos`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy import signal as _sig

from gearml.common.checks import (choice, error, finite_number, nonnegative_finite, positive_finite,
                                  require)

__all__ = ["DRIVES", "FORCE_PATH_PRESETS", "ForcePath", "ModalForcePath", "force_path_preset"]

Drive = Literal["mesh_force", "bearing_force"]
DRIVES = ("mesh_force", "bearing_force")

_OWNER = "ForcePath"


@dataclass(frozen=True)
class ForcePath:
    """SDOF housing mode driven by the pinion's mesh (or bearing) force; see the module
    docstring for the transfer function ``H(s) = N(s) / (m_h s² + c_h s + k_h)``.

    Fields (SI)
    -----------
    housing_mass_kg : modal mass ``m_h`` of the housing mode at the accelerometer.
    mount_stiffness_n_per_m : modal stiffness ``k_h`` (the housing on its mount / bench).
    damping_ratio : ``ζ`` of the housing mode, in (0, 1).
    pinion_mass_kg, bearing_stiffness_n_per_m, bearing_damping_n_s_per_m : ``m1``, ``kb1``,
        ``cb1`` of the dynamics that produced ``ÿ1`` (default: the ``physical`` preset of
        ``seed_19_48``: 0.96 kg, 6.56e8 N/m, 1.8e3 N s/m).
    drive : ``"mesh_force"`` (default) or ``"bearing_force"``.
    """

    housing_mass_kg: float
    mount_stiffness_n_per_m: float
    damping_ratio: float
    pinion_mass_kg: float = 0.96
    bearing_stiffness_n_per_m: float = 6.56e8
    bearing_damping_n_s_per_m: float = 1.8e3
    drive: Drive = "mesh_force"

    def __post_init__(self) -> None:
        for f in ("housing_mass_kg", "mount_stiffness_n_per_m", "pinion_mass_kg",
                  "bearing_stiffness_n_per_m"):
            object.__setattr__(self, f, positive_finite(_OWNER, f, getattr(self, f)))
        object.__setattr__(self, "bearing_damping_n_s_per_m",
                           nonnegative_finite(_OWNER, "bearing_damping_n_s_per_m",
                                              self.bearing_damping_n_s_per_m))
        z = finite_number(_OWNER, "damping_ratio", self.damping_ratio, "must lie in (0, 1)")
        require(0.0 < z < 1.0, _OWNER, "damping_ratio", self.damping_ratio, "must lie in (0, 1)")
        object.__setattr__(self, "damping_ratio", z)
        choice(_OWNER, "drive", self.drive, DRIVES)

    # --- derived quantities ----------------------------------------------------------------
    @property
    def natural_frequency_hz(self) -> float:
        """``sqrt(k_h / m_h) / 2π``."""
        return math.sqrt(self.mount_stiffness_n_per_m / self.housing_mass_kg) / (2.0 * math.pi)

    @property
    def mount_damping_n_s_per_m(self) -> float:
        """``c_h = 2 ζ sqrt(k_h m_h)``."""
        return 2.0 * self.damping_ratio * math.sqrt(self.mount_stiffness_n_per_m * self.housing_mass_kg)

    @property
    def static_gain(self) -> float:
        """``H(0) = kb1 / k_h``."""
        return self.bearing_stiffness_n_per_m / self.mount_stiffness_n_per_m

    def _num_den(self) -> tuple[list[float], list[float]]:
        m1 = self.pinion_mass_kg if self.drive == "mesh_force" else 0.0
        num = [m1, self.bearing_damping_n_s_per_m, self.bearing_stiffness_n_per_m]
        den = [self.housing_mass_kg, self.mount_damping_n_s_per_m, self.mount_stiffness_n_per_m]
        return num, den

    def with_source(self, params) -> "ForcePath":
        """A copy with ``m1``, ``kb1``, ``cb1`` of a :class:`gearml.physics.dynamics.DynamicParams`."""
        return replace(self, pinion_mass_kg=float(params.m1_kg),
                       bearing_stiffness_n_per_m=float(params.kb1_n_per_m),
                       bearing_damping_n_s_per_m=float(params.cb1_n_s_per_m))

    # --- responses ---------------------------------------------------------------------------
    def response(self, freqs_hz) -> np.ndarray:
        """Continuous-time ``H(j 2π f)`` (housing acceleration per unit ``ÿ1``), complex."""
        s = 2j * math.pi * np.asarray(freqs_hz, dtype=float)
        num, den = self._num_den()
        return np.polyval(num, s) / np.polyval(den, s)

    def sos(self, fs_hz: float) -> np.ndarray:
        """Digital second-order section (shape (1, 6)) at ``fs_hz``: bilinear transform
        prewarped so that the response at ``f_h`` is exactly the analogue one."""
        fs = positive_finite("", "fs_hz", fs_hz)
        fn = self.natural_frequency_hz
        if fn >= fs / 2.0:
            raise error(_OWNER, "natural_frequency_hz", fn, f"must be below fs_hz/2 = {fs / 2.0:g} Hz")
        fs_warp = math.pi * fn / math.tan(math.pi * fn / fs)   # bilinear 'fs' that prewarps at fn
        num, den = self._num_den()
        bd, ad = _sig.bilinear(num, den, fs=fs_warp)
        bd = np.concatenate([np.zeros(3 - bd.size), bd])
        return np.concatenate([bd, ad])[np.newaxis, :] / ad[0]

    def apply(self, accel_m_s2, fs_hz: float, *, axis: int = -1) -> np.ndarray:
        """Housing acceleration (m/s²) from the pinion bearing acceleration ``ÿ1`` sampled at
        ``fs_hz`` (causal, from rest)."""
        x = np.asarray(accel_m_s2, dtype=float)
        return _sig.sosfilt(self.sos(fs_hz), x, axis=axis)


@dataclass(frozen=True)
class ModalForcePath:
    """Several housing modes read by one accelerometer: the modal superposition of
    :class:`ForcePath` modes driven by the same force,
    ``H(s) = N(s) Σ_r 1 / (m_r s² + c_r s + k_r)`` (Ewins, *Modal Testing: Theory, Practice
    and Application*, 2nd ed., 2000, ch. 2: a receptance is the sum of its modes' SDOF
    terms); ``m_r`` here is mode ``r``'s modal mass seen from the pinion bearing and read at
    the accelerometer, ``1 / (φ_r(a) φ_r(p))`` for mass-normalised shapes. Every mode is
    taken with the same sign of ``φ_r(a) φ_r(p)`` (an ASSUMPTION: the accelerometer's place
    on the casing, and so the signs, is unknown).

    A casing has more than one mode in the mesh band; one SDOF mode passes either the mesh
    line (a mode near the mesh frequency) or the impacts (a mode near the gear-body mode),
    where a real housing-mounted accelerometer reads both (README, *Does a simulated healthy
    gear look like a real one?*).

    ``modes``: one or more :class:`ForcePath` with the same source side (``m1``, ``kb1``,
    ``cb1``, ``drive``); the same interface as :class:`ForcePath`. One mode gives exactly
    that mode's output.
    """

    modes: tuple[ForcePath, ...]

    def __post_init__(self) -> None:
        modes = tuple(self.modes) if isinstance(self.modes, (list, tuple)) else None
        require(bool(modes), "ModalForcePath", "modes", self.modes, "must be a non-empty sequence of ForcePath")
        for i, m in enumerate(modes):
            require(isinstance(m, ForcePath), "ModalForcePath", f"modes[{i}]", m, "must be a ForcePath")
        src = [(m.pinion_mass_kg, m.bearing_stiffness_n_per_m, m.bearing_damping_n_s_per_m, m.drive)
               for m in modes]
        require(len(set(src)) == 1, "ModalForcePath", "modes", src,
                "must share one source side (pinion mass, bearing stiffness and damping, drive)")
        object.__setattr__(self, "modes", modes)

    @property
    def natural_frequency_hz(self) -> float:
        """The highest mode's ``sqrt(k / m) / 2π`` (what the sampling rate must exceed)."""
        return max(m.natural_frequency_hz for m in self.modes)

    def with_source(self, params) -> "ModalForcePath":
        """Every mode bound to a ``DynamicParams`` (:meth:`ForcePath.with_source`)."""
        return ModalForcePath(tuple(m.with_source(params) for m in self.modes))

    def response(self, freqs_hz) -> np.ndarray:
        """Continuous-time ``H(j 2π f)``: the sum of the modes' responses."""
        return sum(m.response(freqs_hz) for m in self.modes)

    def apply(self, accel_m_s2, fs_hz: float, *, axis: int = -1) -> np.ndarray:
        """Housing acceleration (m/s²): the sum of the modes' outputs (each as
        :meth:`ForcePath.apply`, causal, from rest)."""
        return sum(m.apply(accel_m_s2, fs_hz, axis=axis) for m in self.modes)


def _seed_rig() -> ForcePath:
    # m_h 5 kg: modal mass at the pinion bearing of the first housing mode of a small
    # single-stage test-rig casing (a cast or welded box of ~10-20 kg for a 0.55 kW drive;
    # a wall / rocking mode moves a fraction of it; experiment=seed_rig takes 3 kg, the
    # lighter end, with the seed's plain bearings). k_h from the seed's measured resonance,
    # 585-600 Hz (seed Fig. 20 and Sec. 5): k_h = m_h (2π 600)² = 7.1e7 N/m, the order of a
    # casing bolted on a steel bench frame. ζ 0.02: bolted cast/welded casing (1-3 %).
    m_h = 5.0
    return ForcePath(housing_mass_kg=m_h, mount_stiffness_n_per_m=m_h * (2.0 * math.pi * 600.0) ** 2,
                     damping_ratio=0.02)


FORCE_PATH_PRESETS = {"seed_rig": _seed_rig}


def force_path_preset(name: str = "seed_rig", params=None) -> ForcePath:
    """Named :class:`ForcePath`; ``params`` (a ``DynamicParams``) binds its source side.

    * ``"seed_rig"``: ``m_h`` 5 kg, ``k_h`` 7.106e7 N/m (``f_h`` = 600 Hz), ``ζ`` 0.02,
      mesh-force drive (see ``_seed_rig`` for the physical basis of each value).
    """
    try:
        make = FORCE_PATH_PRESETS[name]
    except (KeyError, TypeError):
        raise error("", "force path preset", name,
                    f"unknown; choose one of {sorted(FORCE_PATH_PRESETS)}") from None
    path = make()
    return path if params is None else path.with_source(params)
