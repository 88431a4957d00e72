"""Mesh excitation per tooth pair: the stiffness and the composite gear error of each pair
in contact, tabulated over one period of pinion rotation.

The contact of a spur pair is modelled as ``n_slots`` one-sided springs in parallel, one per
tooth pair that can be in the contact zone at a given pinion angle (``ceil(epsilon) + 1``
slots for a contact ratio ``epsilon``; a slot out of contact has zero stiffness). Each pair
``i`` has its own stiffness ``k_i`` and composite error ``e_i`` (both gears' deviations at
that pair, along the line of action; positive = material missing, so the pair closes later).
The mesh force along the line of action is (``../shared/docs/physics.md``, "Gear error
excitation"; the usual displacement-excitation form, e.g. Özgüven & Houser 1988, J. Sound
Vib. 121(3), and the one-sided contact of Kahraman & Singh 1990, J. Sound Vib. 142(1))::

    F = sum_i [ k_i max(delta - e_i, 0) + c_i (delta' - e_i') 1(delta > e_i) ]

While every pair touches this is one spring ``k = sum k_i`` acting on ``delta - e`` with the
load-shared error ``e = sum k_i e_i / sum k_i``; a pair whose error exceeds the deflection
opens and the others carry the load; when all open the teeth separate and ``F = 0``.

With all errors zero, ``sum_i k_i`` is the TVMS of :func:`gearml.physics.stiffness.mesh_stiffness`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MeshExcitation"]


@dataclass(frozen=True)
class MeshExcitation:
    """Per-pair mesh stiffness and composite error over one period of pinion rotation.

    pinion_angle_rad : (n,) uniform grid ``[0, period_rad)``.
    pair_stiffness_n_per_m : (n, n_slots) stiffness of each tooth pair slot; 0 where that
        slot holds no pair in contact. ``sum(axis=1)`` is the TVMS.
    pair_error_m : (n, n_slots) composite error of each slot's pair along the line of action
        (m), positive = material missing; ignored where the slot's stiffness is 0.
    period_rad : the table repeats with this pinion angle (one revolution, or the hunting
        period ``lcm(Z1, Z2)`` meshes when wheel deviations or runout enter).
    pair_on_path : (n, n_slots) bool or None: False where the slot holds a pair outside its
        theoretical contact (corner contact: its error includes the rigid-body corner gap,
        :func:`gearml.physics.stiffness.mesh_excitation` ``contact_extension="loaded"``),
        so it touches only where the deflection closes that gap. None: every pair is on its
        path. Physics is the same either way; the RK4 solver uses it to keep its fast law
        where the corner pairs stay open.
    """

    pinion_angle_rad: np.ndarray
    pair_stiffness_n_per_m: np.ndarray
    pair_error_m: np.ndarray
    period_rad: float
    pair_on_path: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.asarray(self.pinion_angle_rad).shape
        k = np.asarray(self.pair_stiffness_n_per_m)
        e = np.asarray(self.pair_error_m)
        if len(n) != 1 or k.ndim != 2 or k.shape[0] != n[0] or e.shape != k.shape:
            raise ValueError(f"MeshExcitation: pinion_angle_rad {n}, pair_stiffness_n_per_m {k.shape} "
                             f"and pair_error_m {e.shape} must be (n,), (n, n_slots), (n, n_slots)")
        if not (np.all(np.isfinite(k)) and np.all(k >= 0)):
            raise ValueError("MeshExcitation.pair_stiffness_n_per_m: must be finite and >= 0")
        if not np.all(np.isfinite(e)):
            raise ValueError("MeshExcitation.pair_error_m: must be finite")
        if self.pair_on_path is not None:
            on = np.asarray(self.pair_on_path)
            if on.shape != k.shape or on.dtype != bool:
                raise ValueError(f"MeshExcitation.pair_on_path: {on.dtype} {on.shape}; must be None "
                                 f"or bool of the stiffness table's shape {k.shape}")
        if not (np.isfinite(self.period_rad) and self.period_rad > 0):
            raise ValueError(f"MeshExcitation.period_rad = {self.period_rad!r}: must be positive and finite")

    @property
    def n_slots(self) -> int:
        return int(np.asarray(self.pair_stiffness_n_per_m).shape[1])

    @property
    def step_rad(self) -> float:
        return self.period_rad / np.asarray(self.pinion_angle_rad).size

    @property
    def total_stiffness_n_per_m(self) -> np.ndarray:
        """The TVMS: sum of the pair stiffnesses at each grid angle."""
        return np.asarray(self.pair_stiffness_n_per_m).sum(axis=1)

    @property
    def load_shared_error_m(self) -> np.ndarray:
        """``sum k_i e_i / sum k_i``: the error the mesh acts on while every pair touches."""
        k = np.asarray(self.pair_stiffness_n_per_m)
        return (k * np.asarray(self.pair_error_m)).sum(axis=1) / k.sum(axis=1)
