"""Tooth faults: circular pits on a pinion flank, and broken teeth.

Pit geometry follows Liang, Zhang, Liu & Zuo (2016), "Evaluating the time-varying
mesh stiffness of a planetary gear set with tooth pitting" (and the seed paper's
Eqs. 14-16): a pit is a cylinder of radius ``r`` and depth ``delta`` cut into the
flank. Its position is given by the radius of its centre on the involute flank
(``center_radius_m``, distance from the gear centre) and its position across the
face width (``center_z_m``, from one end face).

Severity is the pitted area as a fraction of the *active* flank area (the flank
between the start-of-contact radius and the tip, over the full face width), which
is what "25 % pitting" means in the seed paper. Both areas are measured in the
plane of the tooth height coordinate ``x`` (along the tooth centre line) and the
face-width coordinate ``z``: the flank of a spur tooth is nearly radial, so this is
the projection the beam model uses for ``Delta L_x``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gearml.physics.geometry import Gear, GearPair

__all__ = [
    "Pit",
    "PittedTooth",
    "BrokenTooth",
    "active_flank_x_range_m",
    "flank_x_at_radius_m",
    "growing_pitted_tooth",
    "single_contact_dedendum_x_range_m",
    "pitted_area_fraction",
    "random_pitted_tooth",
    "validate_faults",
]


@dataclass(frozen=True)
class Pit:
    """A circular pit on a pinion flank (all lengths in metres)."""

    radius_m: float
    depth_m: float
    center_radius_m: float
    center_z_m: float

    def __post_init__(self) -> None:
        for f in ("radius_m", "depth_m", "center_radius_m", "center_z_m"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Pit.{f} = {v!r}: must be a positive finite number")


@dataclass(frozen=True)
class PittedTooth:
    """Pinion tooth ``tooth`` (0-based; tooth 0 enters mesh at pinion angle 0) with pits."""

    tooth: int
    pits: tuple[Pit, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pits", tuple(self.pits))
        if not isinstance(self.tooth, (int, np.integer)) or self.tooth < 0:
            raise ValueError(f"PittedTooth.tooth = {self.tooth!r}: must be an integer >= 0")


@dataclass(frozen=True)
class BrokenTooth:
    """A broken tooth on the pinion or the wheel.

    The tooth keeps ``remaining_width_fraction`` of its face width (tooth breakage
    across the face, as in Chaari, Fakhfakh & Haddar 2009). Every compliance term of
    the potential-energy model scales with 1/width, so the stiffness of each pair
    this tooth takes part in is scaled by that fraction; 0 is a missing tooth.
    """

    tooth: int
    gear: str = "pinion"
    remaining_width_fraction: float = 0.5

    def __post_init__(self) -> None:
        if self.gear not in ("pinion", "wheel"):
            raise ValueError(f"BrokenTooth.gear = {self.gear!r}: must be 'pinion' or 'wheel'")
        if not isinstance(self.tooth, (int, np.integer)) or self.tooth < 0:
            raise ValueError(f"BrokenTooth.tooth = {self.tooth!r}: must be an integer >= 0")
        f = self.remaining_width_fraction
        if not (0.0 <= f < 1.0):
            raise ValueError(f"BrokenTooth.remaining_width_fraction = {f!r}: must lie in [0, 1)")


# --- flank coordinates -------------------------------------------------------

def flank_x_at_radius_m(gear: Gear, radius_m):
    """Tooth-height coordinate x (along the centre line, from the gear centre) of the
    involute flank point at ``radius_m`` (seed Eq. 6/8: x = R_b[cos a - (a2 - a) sin a],
    with roll angle a2 - a = sqrt((r/R_b)^2 - 1))."""
    rb = gear.base_radius_m
    r = np.asarray(radius_m, dtype=float)
    roll = np.sqrt(np.maximum((r / rb) ** 2 - 1.0, 0.0))
    alpha = gear.half_base_tooth_angle_rad - roll
    return rb * (np.cos(alpha) - roll * np.sin(alpha))


def contact_start_radius_m(pair: GearPair) -> float:
    """Pinion radius where contact begins (the wheel tip touches the pinion flank)."""
    return math.hypot(pair.pinion.base_radius_m, pair.contact_start_m)


def active_flank_x_range_m(pair: GearPair) -> tuple[float, float]:
    """(x at start of contact, x at the tip) of the pinion's active flank."""
    p = pair.pinion
    return (float(flank_x_at_radius_m(p, contact_start_radius_m(pair))),
            float(flank_x_at_radius_m(p, p.addendum_radius_m)))


def single_contact_dedendum_x_range_m(pair: GearPair) -> tuple[float, float]:
    """(x at the inner point of single-tooth contact, x at the pitch circle) of the pinion:
    the dedendum part of the band where one tooth pair carries the whole load.

    The inner point of single contact (ISO 6336-2's point B, the pinion's "lowest point of
    single tooth contact") lies one base pitch before the end of contact on the line of
    action, ``T1B = T1E - p_b``; there the pinion's contact stress is highest (ISO 6336-2
    evaluates it there, factor Z_B), and below the pitch line its sliding is negative: the
    dedendum near the pitch line is where pitting starts (the seed, Sec. 2: "The pitting is
    prevalent at the root of the gear teeth"). Seed 19/48 pair: radii 29.73 to 30.40 mm
    (active flank 28.64 to 33.60 mm)."""
    p = pair.pinion
    r_b = math.hypot(p.base_radius_m, pair.contact_end_m - pair.base_pitch_m)
    lo, hi = sorted((r_b, p.pitch_radius_m))
    return float(flank_x_at_radius_m(p, lo)), float(flank_x_at_radius_m(p, hi))


def pitted_area_fraction(pair: GearPair, pits) -> float:
    """Pitted area / active flank area (the seed paper's "percent pitting")."""
    x0, x1 = active_flank_x_range_m(pair)
    area = sum(math.pi * p.radius_m**2 for p in pits)
    return area / ((x1 - x0) * pair.pinion.face_width_m)


def _half_thickness_at_x_m(gear: Gear, x_m: float) -> float:
    """Half tooth thickness h_x at tooth-height x on the involute (bisection in alpha)."""
    rb, a2 = gear.base_radius_m, gear.half_base_tooth_angle_rad
    lo, hi = -1.0, a2  # x decreases with alpha on this range
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if rb * (math.cos(mid) - (a2 - mid) * math.sin(mid)) > x_m:
            lo = mid
        else:
            hi = mid
    a = 0.5 * (lo + hi)
    return rb * (math.sin(a) + (a2 - a) * math.cos(a))


def validate_faults(pair: GearPair, faults) -> None:
    """Raise ValueError, naming the fault, field and value, for any fault that does not fit."""
    x0, x1 = active_flank_x_range_m(pair)
    width = pair.pinion.face_width_m
    seen_teeth: dict[tuple[str, int], str] = {}
    for i, fault in enumerate(faults):
        where = f"faults[{i}]"
        if isinstance(fault, PittedTooth):
            gear, kind = "pinion", "pitted"
        elif isinstance(fault, BrokenTooth):
            gear, kind = fault.gear, "broken"
        else:
            raise ValueError(f"{where} = {fault!r}: must be a PittedTooth or a BrokenTooth")
        teeth = pair.pinion.teeth if gear == "pinion" else pair.wheel.teeth
        if fault.tooth >= teeth:
            raise ValueError(f"{where}.tooth = {fault.tooth}: the {gear} has only {teeth} teeth "
                             f"(0..{teeth - 1})")
        key = (gear, int(fault.tooth))
        if key in seen_teeth:
            raise ValueError(f"{where}.tooth = {fault.tooth}: {gear} tooth already has a "
                             f"{seen_teeth[key]} fault; put all pits of a tooth in one PittedTooth")
        seen_teeth[key] = kind
        if kind != "pitted":
            continue
        for j, pit in enumerate(fault.pits):
            pw = f"{where}.pits[{j}]"
            xc = float(flank_x_at_radius_m(pair.pinion, pit.center_radius_m))
            if pit.center_radius_m > pair.pinion.addendum_radius_m or xc - pit.radius_m < x0 \
                    or xc + pit.radius_m > x1:
                raise ValueError(
                    f"{pw}.center_radius_m = {pit.center_radius_m!r} with radius_m = "
                    f"{pit.radius_m!r}: the pit does not fit on the active flank (tooth height "
                    f"x from {x0:.6g} to {x1:.6g} m; pit spans {xc - pit.radius_m:.6g} to "
                    f"{xc + pit.radius_m:.6g} m)")
            if pit.center_z_m - pit.radius_m < 0 or pit.center_z_m + pit.radius_m > width:
                raise ValueError(f"{pw}.center_z_m = {pit.center_z_m!r} with radius_m = "
                                 f"{pit.radius_m!r}: the pit does not fit in the face width "
                                 f"{width:.6g} m")
            h_min = _half_thickness_at_x_m(pair.pinion, xc + pit.radius_m)
            if pit.depth_m >= h_min:
                raise ValueError(f"{pw}.depth_m = {pit.depth_m!r}: must be smaller than the "
                                 f"half tooth thickness {h_min:.6g} m where the pit sits")
            for k, other in enumerate(fault.pits[:j]):
                xo = float(flank_x_at_radius_m(pair.pinion, other.center_radius_m))
                d = math.hypot(xc - xo, pit.center_z_m - other.center_z_m)
                if d < pit.radius_m + other.radius_m:
                    raise ValueError(f"{pw}: overlaps {where}.pits[{k}] (centre distance "
                                     f"{d:.6g} m < sum of radii "
                                     f"{pit.radius_m + other.radius_m:.6g} m)")


def _radius_at_x_m(gear: Gear, x_m: float) -> float:
    """Inverse of :func:`flank_x_at_radius_m` (bisection)."""
    lo, hi = gear.base_radius_m, gear.addendum_radius_m * 1.01
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if float(flank_x_at_radius_m(gear, mid)) < x_m:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def random_pitted_tooth(pair: GearPair, severity: float, radius_m: float, depth_m: float,
                        seed: int, tooth: int = 0, radius_jitter: float = 0.0,
                        max_tries: int = 20000) -> PittedTooth:
    """A seeded random layout of non-overlapping pits covering ``severity`` of the flank.

    Pits are added one at a time (random sequential adsorption) until the pitted area
    fraction reaches ``severity``; the last pit's radius is shrunk so the fraction is
    met exactly (to within float rounding). Radii are drawn uniformly in
    ``radius_m * [1 - radius_jitter, 1 + radius_jitter]``. Raises ValueError when the
    flank cannot hold that many pits of that size (random packing saturates near 50 %).
    """
    if not (0.0 < severity < 1.0):
        raise ValueError(f"severity = {severity!r}: must lie in (0, 1) (pitted area fraction)")
    if not (0.0 <= radius_jitter < 1.0):
        raise ValueError(f"radius_jitter = {radius_jitter!r}: must lie in [0, 1)")
    if not radius_m > 0:
        raise ValueError(f"radius_m = {radius_m!r}: must be positive")
    rng = np.random.default_rng(seed)
    x0, x1 = active_flank_x_range_m(pair)
    width = pair.pinion.face_width_m
    target_area = severity * (x1 - x0) * width
    if 2 * radius_m * (1.0 + radius_jitter) > min(x1 - x0, width):
        raise ValueError(f"radius_m = {radius_m!r}: a pit this size does not fit on the active "
                         f"flank ({x1 - x0:.4g} m x {width:.4g} m)")
    placed: list[tuple[float, float, float]] = []  # (x, z, r)
    area = 0.0
    tries = 0
    while area < target_area * (1 - 1e-12):
        r = radius_m * (1.0 + radius_jitter * rng.uniform(-1.0, 1.0))
        r = min(r, math.sqrt((target_area - area) / math.pi))
        for _ in range(max_tries):
            tries += 1
            x = rng.uniform(x0 + r, x1 - r)
            z = rng.uniform(r, width - r)
            if all(math.hypot(x - px, z - pz) >= r + pr for px, pz, pr in placed):
                placed.append((x, z, r))
                area += math.pi * r * r
                break
        else:
            raise ValueError(
                f"severity = {severity!r}: could not place non-overlapping pits of radius_m = "
                f"{radius_m!r} beyond {area / ((x1 - x0) * width):.3f} of the flank; use smaller pits")
    pits = tuple(Pit(radius_m=r, depth_m=depth_m,
                     center_radius_m=_radius_at_x_m(pair.pinion, x), center_z_m=z)
                 for x, z, r in placed)
    result = PittedTooth(tooth=tooth, pits=pits)
    validate_faults(pair, [result])
    return result


def _growth_room(placed: list[list[float]], x0: float, x1: float, width: float) -> float:
    """The largest common factor every pit radius of ``placed`` ([x, z, r] each) can grow by
    while every pit stays on the flank and no two overlap."""
    f = math.inf
    for i, (x, z, r) in enumerate(placed):
        f = min(f, (x - x0) / r, (x1 - x) / r, z / r, (width - z) / r)
        for xo, zo, ro in placed[:i]:
            f = min(f, math.hypot(x - xo, z - zo) / (r + ro))
    return f


def _fits(x: float, z: float, r: float, placed, x0: float, x1: float, width: float) -> bool:
    return (x0 + r <= x <= x1 - r and r <= z <= width - r
            and all(math.hypot(x - px, z - pz) >= r + pr for px, pz, pr in placed))


def growing_pitted_tooth(pair: GearPair, area_fractions, radius_m: float, depth_m, seed: int,
                         tooth: int = 0, radius_jitter: float = 0.25, growth: float = 1.25,
                         max_tries: int = 20000, nucleus_x_range_m: tuple[float, float] | None = None
                         ) -> list[PittedTooth]:
    """The pit layouts of one tooth over its life: one :class:`PittedTooth` per entry of
    ``area_fractions`` (non-decreasing, each in (0, 1)), each met exactly.

    Pitting spreads from a nucleus (Ding & Rieger 2003, "Spalling formation mechanism for
    gears", Wear 254; the seed's Fig. 4 growth from one pit to a pitted band): a first pit at
    a seeded random place; at each later state every existing pit widens (its radius times
    up to ``growth``, less where it would touch a neighbour or the flank's edge) and, where
    widening does not reach the state's area, new pits of radius ``radius_m * (1 +-
    radius_jitter)`` appear next to existing ones. So a state's pits contain the previous
    state's (same centres, radii and depths never smaller) and the pitted area rises
    monotonically. ``depth_m = (first, last)``: the pit depth rises linearly with the area
    from the first to the last state (all pits of a state share it); a number keeps it fixed.
    ``nucleus_x_range_m``: the tooth heights x (:func:`flank_x_at_radius_m`) where the
    nucleus and any pit not next to an existing one are centred, for example
    :func:`single_contact_dedendum_x_range_m`; None: anywhere on the active flank. Pits next
    to existing ones may spread beyond it. Raises ValueError when the flank cannot hold the
    area (random packing saturates near 50 %), the fractions are not non-decreasing in
    (0, 1), or the nucleus range does not lie on the active flank.
    """
    fr = [float(a) for a in area_fractions]
    if not fr or any(not (0.0 < a < 1.0) for a in fr) or any(b < a for a, b in zip(fr, fr[1:])):
        raise ValueError(f"area_fractions = {fr!r}: must be a non-empty, non-decreasing list in (0, 1)")
    if not (0.0 <= radius_jitter < 1.0):
        raise ValueError(f"radius_jitter = {radius_jitter!r}: must lie in [0, 1)")
    if not (growth >= 1.0 and math.isfinite(growth)):
        raise ValueError(f"growth = {growth!r}: must be a finite factor >= 1")
    d0, d1 = (float(depth_m), float(depth_m)) if np.ndim(depth_m) == 0 else map(float, depth_m)
    if not (0.0 < d0 <= d1 and math.isfinite(d1)):
        raise ValueError(f"depth_m = {depth_m!r}: must be a positive depth or (first, last) with first <= last")
    rng = np.random.default_rng(seed)
    x0, x1 = active_flank_x_range_m(pair)
    width = pair.pinion.face_width_m
    flank = (x1 - x0) * width
    if 2 * radius_m * (1.0 + radius_jitter) > min(x1 - x0, width):
        raise ValueError(f"radius_m = {radius_m!r}: a pit this size does not fit on the active "
                         f"flank ({x1 - x0:.4g} m x {width:.4g} m)")
    n0, n1 = (x0, x1) if nucleus_x_range_m is None else map(float, nucleus_x_range_m)
    if not (x0 <= n0 < n1 <= x1):
        raise ValueError(f"nucleus_x_range_m = {nucleus_x_range_m!r}: must be an increasing range on the "
                         f"active flank, x in [{x0:.6g}, {x1:.6g}] m")
    placed: list[list[float]] = []      # [x, z, r] of every pit so far
    states = []
    for k, frac in enumerate(fr):
        target = frac * flank
        area = sum(math.pi * r * r for _, _, r in placed)
        if placed and area < target:
            # widen: one common factor, at most `growth`, at most what the neighbours allow
            f = min(growth, _growth_room(placed, x0, x1, width) * (1.0 - 1e-9),
                    math.sqrt(target / area))
            for p in placed:
                p[2] *= f
            area *= f * f
        while area < target * (1.0 - 1e-12):
            r = radius_m * (1.0 + radius_jitter * rng.uniform(-1.0, 1.0))
            r = min(r, math.sqrt((target - area) / math.pi))
            for _ in range(max_tries):
                if placed and rng.uniform() < 0.98:    # next to a random existing pit
                    px, pz, pr = placed[int(rng.integers(len(placed)))]
                    theta = rng.uniform(0.0, 2.0 * math.pi)
                    dist = (pr + r) * (1.0 + 0.1 * rng.uniform())
                    x, z = px + dist * math.cos(theta), pz + dist * math.sin(theta)
                else:                                   # the nucleus, or a new site on the flank
                    x, z = rng.uniform(max(n0, x0 + r), min(n1, x1 - r)), rng.uniform(r, width - r)
                if _fits(x, z, r, placed, x0, x1, width):
                    placed.append([x, z, r])
                    area += math.pi * r * r
                    break
            else:
                raise ValueError(
                    f"area_fractions[{k}] = {frac!r}: could not place non-overlapping pits of "
                    f"radius_m = {radius_m!r} beyond {area / flank:.3f} of the flank; use smaller pits")
        depth = d0 if len(fr) == 1 or fr[-1] == fr[0] else d0 + (d1 - d0) * (frac - fr[0]) / (fr[-1] - fr[0])
        pits = tuple(Pit(radius_m=r, depth_m=depth, center_radius_m=_radius_at_x_m(pair.pinion, x),
                         center_z_m=z) for x, z, r in placed)
        state = PittedTooth(tooth=tooth, pits=pits)
        validate_faults(pair, [state])
        states.append(state)
    return states
