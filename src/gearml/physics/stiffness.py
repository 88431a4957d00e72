"""Time-varying mesh stiffness (TVMS) of a spur pair by the potential-energy method.

Per tooth, the compliance along the line of action is the sum of bending, shear and
axial compressive terms of a non-uniform cantilever (Yang & Lin 1987; Tian 2004;
seed paper Eqs. 2-12 with the corrections listed in ``docs/physics.md``: ``alpha_2 - alpha``
instead of ``alpha_2 + alpha`` in Eqs. 10, 18, 19; no stray ``R_b`` in Eq. 11; the pit
inertia term ``Delta I_x / R_b^3`` in Eq. 18) and the fillet-foundation term of Sainsot,
Velex & Duverger (2004). Per pair the Hertzian contact term (seed Eq. 9/17) is added
(Eq. 13/21), and k_t is the sum over pairs in contact.

Integration variable: ``alpha`` parametrises the involute, from the contact point
(``alpha = -alpha_1``) to the root of the beam (``alpha_r``). With
``g(alpha) = (alpha_2 - alpha) sin(alpha) - cos(alpha)`` the bending integrand is
``w_b(alpha) [1 + cos(alpha_1) g(alpha)]^2``; expanding the square turns every term
into a cumulative integral of a function of ``alpha`` alone, so a whole mesh cycle
costs one cumulative quadrature per tooth instead of one quadrature per contact point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearml.common.checks import error, require
from gearml.physics.deviations import GearDeviations, runout_pair_error_m, tooth_pair_error_m
from gearml.physics.excitation import MeshExcitation
from gearml.physics.faults import BrokenTooth, Pit, PittedTooth, flank_x_at_radius_m, validate_faults
from gearml.physics.geometry import Gear, GearPair

__all__ = [
    "CONTACT_EXTENSIONS",
    "MeshStiffness",
    "PairCompliance",
    "SAINSOT_2004_COEFFICIENTS",
    "corner_gap_m",
    "corner_reach_gap_m",
    "extended_contact_fraction",
    "hertz_stiffness_n_per_m",
    "mesh_excitation",
    "mesh_stiffness",
    "pair_compliance",
    "tooth_compliance",
]

# Sainsot, Velex & Duverger (2004), J. Mech. Des. 126(4) 748-752, Table 1:
# X*(h_f, theta_f) = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F
SAINSOT_2004_COEFFICIENTS = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}

#: ``mesh_stiffness(contact_extension=...)``: "none" (contact exactly on the theoretical
#: path, steps at engagement) or "loaded" (corner contact closed by the loaded deflection)
CONTACT_EXTENSIONS = ("none", "loaded")

_N_QUADRATURE = 1601  # nodes of the cumulative trapezoid per tooth (error < 1e-5 relative)


@dataclass(frozen=True)
class MeshStiffness:
    """Mesh stiffness tabulated over one fault period of pinion rotation.

    ``pinion_angle_rad`` is a uniform grid ``[0, period_rad)``; the table repeats with
    ``period_rad`` (one pinion revolution when only pinion teeth are faulty, more when a
    wheel tooth is). Evaluate anywhere with :meth:`at` (periodic linear interpolation,
    which spreads each engagement jump over one grid step).
    """

    pinion_angle_rad: np.ndarray
    stiffness_n_per_m: np.ndarray
    period_rad: float

    @property
    def step_rad(self) -> float:
        return self.period_rad / self.stiffness_n_per_m.size

    @property
    def mean_n_per_m(self) -> float:
        return float(np.mean(self.stiffness_n_per_m))

    def at(self, pinion_angle_rad) -> np.ndarray:
        """k_t (N/m) at any pinion angle(s), by periodic linear interpolation."""
        phi = np.asarray(pinion_angle_rad, dtype=float)
        u = np.mod(phi, self.period_rad) / self.step_rad
        i0 = np.floor(u).astype(np.int64)
        frac = u - i0
        n = self.stiffness_n_per_m.size
        i0 %= n
        k = self.stiffness_n_per_m
        return k[i0] * (1.0 - frac) + k[(i0 + 1) % n] * frac


@dataclass(frozen=True)
class PairCompliance:
    """Compliances (m/N) of one tooth pair along the line of action, per contact position."""

    contact_m: np.ndarray
    hertz: np.ndarray
    pinion_bending: np.ndarray
    pinion_shear: np.ndarray
    pinion_axial: np.ndarray
    pinion_fillet: np.ndarray
    wheel_bending: np.ndarray
    wheel_shear: np.ndarray
    wheel_axial: np.ndarray
    wheel_fillet: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return (self.hertz + self.pinion_bending + self.pinion_shear + self.pinion_axial
                + self.pinion_fillet + self.wheel_bending + self.wheel_shear + self.wheel_axial
                + self.wheel_fillet)

    @property
    def stiffness_n_per_m(self) -> np.ndarray:
        return 1.0 / self.total


def hertz_stiffness_n_per_m(pinion: Gear, wheel: Gear, width_m) -> np.ndarray:
    """Hertzian line-contact stiffness, seed Eq. 9/17: pi E L / (4 (1 - nu^2)) for equal
    materials; for unequal ones ``1/k = 2/(pi L) [(1-nu1^2)/E1 + (1-nu2^2)/E2]``."""
    s = ((1 - pinion.poisson_ratio**2) / pinion.youngs_modulus_pa
         + (1 - wheel.poisson_ratio**2) / wheel.youngs_modulus_pa)
    return np.pi * np.asarray(width_m, dtype=float) / (2.0 * s)


def _pit_width_loss_m(x_m: np.ndarray, pits_x: list[tuple[float, float]]) -> np.ndarray:
    """Delta L_x (Liang et al. 2016; seed Eq. 14): sum of pit chords at tooth height x."""
    loss = np.zeros_like(x_m)
    for xc, r in pits_x:
        d2 = r * r - (x_m - xc) ** 2
        loss += 2.0 * np.sqrt(np.clip(d2, 0.0, None))
    return loss


def _fillet_root_angle_rad(gear: Gear) -> float:
    """theta_f: half the angle the tooth subtends at the root circle, for a tooth generated
    by a standard rack whose tip is rounded with radius rho* = c*/(1 - sin alpha_0) modules
    (c* = dedendum - addendum coefficient): theta_f = [pi/2 + 2 tan(alpha_0)(h_a* - rho*)
    + 2 rho*/cos(alpha_0)] / Z. This is the root geometry Sainsot et al. (2004) fitted
    their coefficients on (also used by Chaari et al. 2009 and Ma et al. 2014)."""
    a0 = gear.pressure_angle_rad
    clearance = gear.dedendum_coeff - gear.addendum_coeff
    rho = clearance / (1.0 - math.sin(a0))
    return (math.pi / 2 + 2 * math.tan(a0) * (gear.addendum_coeff - rho)
            + 2 * rho / math.cos(a0)) / gear.teeth


def tooth_compliance(gear: Gear, alpha1_rad, pits: tuple[Pit, ...] = (), fillet: bool = True,
                     width_m: float | None = None) -> dict[str, np.ndarray]:
    """Bending, shear, axial and fillet compliances (m/N) of one tooth of ``gear``.

    ``alpha1_rad`` is the angle between the contact force and the normal to the tooth
    centre line (seed Eq. 5); a contact at distance ``s`` from the gear's base tangent
    point on the line of action has ``alpha_1 = s / R_b - alpha_2``.
    """
    a1 = np.atleast_1d(np.asarray(alpha1_rad, dtype=float))
    rb, rf = gear.base_radius_m, gear.root_radius_m
    a2 = gear.half_base_tooth_angle_rad
    E, nu = gear.youngs_modulus_pa, gear.poisson_ratio
    L = gear.face_width_m if width_m is None else width_m

    if rf < rb:  # root circle below the base circle: beam starts on the base circle
        alpha_r = a2
    else:        # root circle above: beam starts where the involute meets the root circle
        alpha_r = a2 - math.sqrt((rf / rb) ** 2 - 1.0)

    # Fine grid from the deepest contact the table needs up to the beam root.
    alpha_lo = min(float(np.min(-a1)), alpha_r) - 1e-9
    alpha = np.linspace(alpha_lo, alpha_r, _N_QUADRATURE)
    roll = a2 - alpha
    ca, sa = np.cos(alpha), np.sin(alpha)
    h = sa + roll * ca                         # h_x / R_b  (seed Eq. 8)
    dxw = roll * ca                            # |dx / d alpha| / R_b  (seed Eq. 7)
    g = roll * sa - ca                         # bending lever term
    if pits:
        x = rb * (ca - roll * sa)              # tooth height (seed Eq. 6)
        pits_x = [(float(flank_x_at_radius_m(gear, p.center_radius_m)), p.radius_m) for p in pits]
        dL = _pit_width_loss_m(x, pits_x)
        depth = np.zeros_like(x)
        for (xc, r), p in zip(pits_x, pits):
            depth = np.where(np.abs(x - xc) < r, p.depth_m, depth)
        dA = dL * depth                                            # seed Eq. 15
        hx = rb * h
        Ax = 2.0 * hx * L
        # Parallel-axis theorem about the shifted centroid (physics.md; seed Eq. 16 drops
        # the middle term).
        arm = hx - depth / 2.0
        dI = dL * depth**3 / 12.0 + dA * arm**2 + (dA * arm) ** 2 / (Ax - dA)
    else:
        dA = dI = 0.0
    wb = 3.0 * dxw / (E * (2.0 * L * h**3 - 3.0 * dI / rb**3))
    ws = 1.2 * (1.0 + nu) * dxw / (E * (L * h - dA / (2.0 * rb)))
    wa = dxw / (E * (2.0 * L * h - dA / rb))

    def cum_from_root(f):
        # integral from alpha to alpha_r, for every grid alpha (cumulative trapezoid)
        seg = 0.5 * (f[1:] + f[:-1]) * np.diff(alpha)
        out = np.zeros_like(f)
        out[:-1] = np.cumsum(seg[::-1])[::-1]
        return out

    at = -a1
    I0 = np.interp(at, alpha, cum_from_root(wb))
    I1 = np.interp(at, alpha, cum_from_root(wb * g))
    I2 = np.interp(at, alpha, cum_from_root(wb * g * g))
    S = np.interp(at, alpha, cum_from_root(ws))
    A = np.interp(at, alpha, cum_from_root(wa))
    c1, s1 = np.cos(a1), np.sin(a1)
    bending = I0 + 2.0 * c1 * I1 + c1**2 * I2
    shear = c1**2 * S
    axial = s1**2 * A

    if rf < rb:  # straight segment between root and base circle (physics.md, Tian 2004)
        k = rf / rb
        a3 = math.asin(rb * math.sin(a2) / rf)
        bending = bending + ((1 - k * c1 * math.cos(a3)) ** 3 - (1 - c1 * math.cos(a2)) ** 3) / (
            2.0 * E * L * c1 * math.sin(a2) ** 3)
        seg = math.cos(a2) - k * math.cos(a3)
        shear = shear + 1.2 * (1 + nu) * c1**2 * seg / (E * L * math.sin(a2))
        axial = axial + s1**2 * seg / (2.0 * E * L * math.sin(a2))

    if fillet:
        fil = _fillet_compliance(gear, a1, L)
    else:
        fil = np.zeros_like(a1)
    return {"bending": bending, "shear": shear, "axial": axial, "fillet": fil}


def _fillet_compliance(gear: Gear, a1: np.ndarray, width_m: float) -> np.ndarray:
    """Fillet-foundation compliance, Sainsot et al. (2004) Eq. 9:
    1/k_f = cos^2(a_m)/(E L) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 a_m)].

    ``a_m`` is the angle of the force with the normal to the tooth centre line
    (``alpha_1``); ``u_f`` is the distance, along the centre line, from the root circle
    to the point where the line of the force crosses the centre line; ``S_f = 2 R_f
    theta_f`` the root tooth thickness; ``h_f = R_f / r_int`` with the bore radius.
    """
    rb, rf, a2 = gear.base_radius_m, gear.root_radius_m, gear.half_base_tooth_angle_rad
    theta_f = _fillet_root_angle_rad(gear)
    h_f = rf / gear.bore_radius_m

    def coeff(name):
        A, B, C, D, Ee, F = SAINSOT_2004_COEFFICIENTS[name]
        return A / theta_f**2 + B * h_f**2 + C * h_f / theta_f + D / theta_f + Ee * h_f + F

    Ls, Ms, Ps, Qs = coeff("L"), coeff("M"), coeff("P"), coeff("Q")
    # Contact point (seed Eq. 8): x_c = R_b[(a1+a2) sin a1 + cos a1], h_c = R_b[(a1+a2) cos a1 - sin a1]
    roll = a1 + a2
    x_c = rb * (roll * np.sin(a1) + np.cos(a1))
    h_c = rb * (roll * np.cos(a1) - np.sin(a1))
    u_f = x_c - h_c * np.tan(a1) - rf
    S_f = 2.0 * rf * theta_f
    ratio = u_f / S_f
    return (np.cos(a1) ** 2 / (gear.youngs_modulus_pa * width_m)) * (
        Ls * ratio**2 + Ms * ratio + Ps * (1.0 + Qs * np.tan(a1) ** 2))


def pair_compliance(pair: GearPair, contact_m, pinion_pits: tuple[Pit, ...] = (),
                    fillet: bool = True) -> PairCompliance:
    """Compliance of one pinion/wheel tooth pair at contact positions ``contact_m``
    (distance along the line of action from the pinion's base tangent point T1)."""
    s = np.atleast_1d(np.asarray(contact_m, dtype=float))
    p, w = pair.pinion, pair.wheel
    L = pair.face_width_m
    a1p = s / p.base_radius_m - p.half_base_tooth_angle_rad
    a1w = (pair.line_of_action_m - s) / w.base_radius_m - w.half_base_tooth_angle_rad
    cp = tooth_compliance(p, a1p, pinion_pits, fillet, width_m=L)
    cw = tooth_compliance(w, a1w, (), fillet, width_m=L)
    if pinion_pits:
        x_contact = p.base_radius_m * ((a1p + p.half_base_tooth_angle_rad) * np.sin(a1p) + np.cos(a1p))
        pits_x = [(float(flank_x_at_radius_m(p, q.center_radius_m)), q.radius_m) for q in pinion_pits]
        width = L - _pit_width_loss_m(x_contact, pits_x)   # seed Eq. 17: L - Delta L at contact
    else:
        width = np.full_like(s, L)
    hertz = 1.0 / hertz_stiffness_n_per_m(p, w, width)
    return PairCompliance(s, hertz, cp["bending"], cp["shear"], cp["axial"], cp["fillet"],
                          cw["bending"], cw["shear"], cw["axial"], cw["fillet"])


@dataclass(frozen=True)
class _MeshSlots:
    """The per-slot loop shared by :func:`mesh_stiffness` and :func:`mesh_excitation`.

    Grid index ``i`` (``n_meshes * n`` of them) is pinion angle ``i * mesh_period / n``,
    mesh ``i // n`` and phase ``i % n``; entry ``k`` of each tuple ("back" ``k``) is the pair
    that engaged ``k`` meshes before the current one (engagement ``i // n - k``), at local
    contact index ``local[k]`` (``s = contact_start + p_b l / n``). This is the summation
    order of :func:`mesh_stiffness`; :func:`mesh_excitation` moves each pair into a fixed
    slot (:func:`_engagement_slots`). A pair's local index and contact depend on the phase
    alone, its teeth on the mesh alone, so those are kept per phase and per mesh.
    """

    n: int
    n_meshes: int
    stiffness: tuple[np.ndarray, ...]     # per slot, (n_meshes * n,), 0 where out of contact
    in_contact: tuple[np.ndarray, ...]    # (n,) per phase
    local: tuple[np.ndarray, ...]         # (n,) per phase
    pinion_tooth: tuple[np.ndarray, ...]  # (n_meshes,) per mesh
    wheel_tooth: tuple[np.ndarray, ...]   # (n_meshes,) per mesh


def _engagement_slots(n_meshes: int, contact_ratio: float, n_slots: int) -> np.ndarray:
    """Slot of each engagement ``0 .. n_meshes - 1`` of a periodic table: one slot per pair
    for its whole contact, so that the linear interpolation between grid points never blends
    two pairs in one cell.

    Engagement ``j`` is in contact for ``epsilon`` mesh periods from mesh ``j``, so two
    engagements may share a slot only if they are at least ``m = floor(epsilon) + 1`` meshes
    apart (cyclically: the table wraps). With ``n_slots = m + 1`` (``ceil(epsilon) + 1`` for
    a non-integer ``epsilon``) the slot is ``j mod n_slots`` when ``n_slots`` divides
    ``n_meshes``; otherwise the table is cut into runs of ``n_slots`` engagements (slots
    ``0 .. n_slots - 1``) closed by ``a`` runs of ``m`` (slots ``0 .. m - 1``), with
    ``a m + b n_slots = n_meshes``: same-slot engagements are then a whole run (>= m) apart,
    round the wrap too. The slot is ``j mod n_slots`` except over the last ``a m`` (< m^2 + m)
    engagements.
    """
    m = int(math.floor(contact_ratio)) + 1
    if n_slots < m:
        raise ValueError(f"n_slots = {n_slots}: a contact ratio of {contact_ratio:.4g} needs at least {m}")
    if n_meshes % n_slots == 0 or n_slots == m:
        if n_meshes % n_slots:
            raise ValueError(f"n_meshes = {n_meshes}: not a multiple of n_slots = {n_slots}")
        return np.arange(n_meshes) % n_slots
    # a m = n_meshes (mod n_slots) with n_slots = m + 1: m = -1, so a = -n_meshes (mod m + 1)
    for a in range(n_slots):
        if (a * m - n_meshes) % n_slots == 0 and a * m <= n_meshes:
            head = n_meshes - a * m
            return np.concatenate([np.arange(head) % n_slots, np.tile(np.arange(m), a)])
    raise ValueError(f"n_meshes = {n_meshes}: too few meshes to give each of the pairs in "
                     f"contact (contact ratio {contact_ratio:.4g}) its own slot")


def _check_points_per_mesh(points_per_mesh) -> int:
    if not (isinstance(points_per_mesh, (int, np.integer)) and points_per_mesh >= 16):
        raise ValueError(f"points_per_mesh = {points_per_mesh!r}: must be an integer >= 16")
    return int(points_per_mesh)


def _mesh_slots(pair: GearPair, faults: tuple, n: int, fillet: bool, hunting: bool) -> _MeshSlots:
    """Stiffness of every tooth-pair slot (``ceil(epsilon) + 1`` of them) over the table.

    The table spans one pinion revolution, or ``lcm(Z1, Z2)`` meshes when ``hunting`` or
    a wheel tooth is broken (then every pinion tooth has met every wheel tooth it can).
    """
    validate_faults(pair, faults)
    z1, z2 = pair.pinion.teeth, pair.wheel.teeth
    wheel_faulty = any(isinstance(f, BrokenTooth) and f.gear == "wheel" for f in faults)
    n_meshes = math.lcm(z1, z2) if (wheel_faulty or hunting) else z1
    eps = pair.contact_ratio
    n_local = int(math.ceil(eps * n))
    local = np.arange(n_local)
    s = pair.contact_start_m + pair.base_pitch_m * local / n
    in_contact = local < eps * n

    healthy = pair_compliance(pair, s, fillet=fillet).stiffness_n_per_m
    pinion_curves = {}
    pinion_scale = np.ones(z1)
    wheel_scale = np.ones(z2)
    for f in faults:
        if isinstance(f, PittedTooth) and f.pits:
            pinion_curves[int(f.tooth)] = pair_compliance(pair, s, f.pits, fillet).stiffness_n_per_m
        elif isinstance(f, BrokenTooth):
            (pinion_scale if f.gear == "pinion" else wheel_scale)[f.tooth] = f.remaining_width_fraction

    # every row of a mesh has that mesh's teeth, every mesh the same phases: each slot's
    # tables are built as (n_meshes, n) from a per-phase row and a per-mesh column
    meshes = np.arange(n_meshes)
    shape = (n_meshes, n)
    slots = ([], [], [], [], [])
    for k in range(int(math.ceil(eps)) + 1):
        l = np.arange(n) + k * n
        ok = l < n_local
        ok[ok] &= in_contact[l[ok]]
        lc = np.minimum(l, n_local - 1)
        tp = np.mod(meshes - k, z1)
        tw = np.mod(meshes - k, z2)
        kp = np.broadcast_to(healthy[lc], shape).copy()
        for tooth, curve in pinion_curves.items():
            kp[tp == tooth] = curve[lc]
        kp *= (pinion_scale[tp] * wheel_scale[tw])[:, None]
        for out, v in zip(slots, (np.where(ok, kp, 0.0).ravel(), ok, l, tp, tw)):
            out.append(v)
    return _MeshSlots(n, n_meshes, *(tuple(v) for v in slots))


def mesh_stiffness(pair: GearPair, faults=(), points_per_mesh: int = 256,
                   fillet: bool = True, contact_extension: str = "none",
                   torque_nm: float | None = None) -> MeshStiffness:
    """TVMS table of ``pair`` with ``faults`` (PittedTooth / BrokenTooth), per pinion angle.

    Pinion tooth ``j`` enters mesh at pinion angle ``j * 2 pi / Z1`` and meets wheel tooth
    ``j mod Z2``. The table spans one pinion revolution when only pinion teeth are faulty
    (a damaged tooth shows once per revolution), and ``lcm(Z1, Z2)`` meshes when a wheel
    tooth is broken. Each pair carries load while its contact point lies on
    ``[contact_start_m, contact_end_m)``, i.e. for ``epsilon`` mesh periods.

    ``contact_extension="loaded"`` (needs ``torque_nm`` >= 0, the pinion torque): the
    loaded teeth deflect, so the next pair touches before its theoretical start (its wheel
    tip corner meets the pinion flank, "corner contact" / premature engagement) and the
    leaving pair keeps touching after its theoretical end (pinion tip corner on the wheel
    flank), while the rigid-body gap at that corner, :func:`corner_gap_m`, is smaller
    than the mesh deflection (Smith 2003, *Gear Noise and Vibration*, 2nd ed., ch. 3;
    no tip relief here). The table is the quasi-static secant stiffness of the load
    sharing with gaps: with ``F = T / R_b1``, the mesh deflection ``delta`` solves
    ``F = sum_i k_i max(delta - g_i, 0)`` (``g_i = 0`` for pairs on the theoretical path,
    the corner gap for the approaching / receding pair, whose stiffness is that of the pair
    at its theoretical end point), and ``k_t = F / delta``. So the static transmission
    error ``F / k_t`` is exact, and the approaching pair's share rises from 0 as its gap
    closes (``k_a (1 - g/delta)``, ``g`` quadratic in the roll angle): the step becomes a
    ramp over :func:`extended_contact_fraction` of a mesh period (2.35 % at the start,
    3.70 % at the end for ``seed_19_48`` at 11.9 N m). Torque 0 gives the table of
    ``"none"``. The table then depends on the load; the dynamics use it as a linear
    stiffness at that load (the mean rises by 1.6 % at 11.9 N m: more contact).
    """
    n = _check_points_per_mesh(points_per_mesh)
    if contact_extension not in CONTACT_EXTENSIONS:
        raise error("", "contact_extension", contact_extension,
                    f"unknown; choose one of {list(CONTACT_EXTENSIONS)}")
    force = 0.0
    if contact_extension == "loaded":
        if torque_nm is None:
            raise error("", "torque_nm", None, "contact_extension='loaded' needs the pinion torque (N m)")
        t = float(torque_nm)
        if not (math.isfinite(t) and t >= 0.0):
            raise error("", "torque_nm", torque_nm, "must be a finite torque >= 0 (N m)")
        force = t / pair.pinion.base_radius_m
    slots = _mesh_slots(pair, tuple(faults), n, fillet, hunting=False)
    total = np.zeros(slots.n_meshes * n)
    for k in slots.stiffness:          # slot by slot, in order: the sum mesh_excitation repeats
        total += k
    if force > 0.0:
        total = _loaded_contact(pair, slots, total, force)
    period = slots.n_meshes * pair.mesh_period_rad
    angle = np.arange(slots.n_meshes * n) * (pair.mesh_period_rad / n)
    return MeshStiffness(angle, total, period)


def _corner_pairs(pair: GearPair, slots: _MeshSlots, max_offset_rad: float, max_gap_m: float):
    """The two pairs just outside theoretical contact at each grid point, with their corner
    gaps: the approaching pair (the engagement of the next mesh, ``n - phase`` steps before
    its theoretical start; its wheel tip corner on the pinion flank) and the receding one
    (the pair with local index ``l = phase + b n`` just past ``epsilon n``, ``l - epsilon n``
    steps after its end; the pinion tip corner on the wheel flank).

    Returns ``(approaching, receding)``, each ``(engagement, stiffness_n_per_m, gap_m)``
    arrays over the grid: the engagement index (``0 .. n_meshes - 1``), the pair's stiffness
    at its theoretical start / end point (corner contact carries the end point's compliance,
    as in :func:`mesh_stiffness` ``(contact_extension="loaded")``), and its
    :func:`corner_gap_m`; the gap is ``inf`` beyond ``max_offset_rad`` of pinion rotation,
    above ``max_gap_m`` or where the corner falls inside the base circle (no contact).
    """
    n, n_meshes = slots.n, slots.n_meshes
    size = n_meshes * n
    step = pair.mesh_period_rad / n
    eps_n = pair.contact_ratio * n
    mesh_idx, phase = np.divmod(np.arange(size), n)
    # each engagement's stiffness at its theoretical start (local 0: slot 0 at phase 0) and
    # end (last local index in contact, l_last = k n + p: slot k, k meshes later, phase p)
    k_start = slots.stiffness[0][np.arange(n_meshes) * n]
    l_last = int(math.ceil(eps_n)) - 1
    kb, pb = divmod(l_last, n)
    k_end = slots.stiffness[kb][(np.arange(n_meshes) + kb) % n_meshes * n + pb]

    def gaps(offsets_rad, at_start):
        g = np.full(offsets_rad.shape, np.inf)
        for j in np.unique(offsets_rad):
            if j > max_offset_rad:
                continue
            v = corner_gap_m(pair, float(j), at_start)
            if math.isfinite(v) and v <= max_gap_m:
                g[offsets_rad == j] = v
        return g

    eng_a = (mesh_idx + 1) % n_meshes
    back = np.ceil((eps_n - phase) / n).astype(np.int64)
    eng_r = (mesh_idx - back) % n_meshes
    return ((eng_a, k_start[eng_a], gaps((n - phase) * step, True)),
            (eng_r, k_end[eng_r], gaps((phase + back * n - eps_n) * step, False)))


def _loaded_contact(pair: GearPair, slots: _MeshSlots, total: np.ndarray, force: float) -> np.ndarray:
    """The secant stiffness ``F / delta`` of :func:`mesh_stiffness` ``(contact_extension=
    "loaded")``: ``total`` (pairs on the theoretical path) plus at most one approaching and
    one receding pair per grid point, each with its corner gap."""
    delta_max = force / float(np.min(total))   # the largest deflection: no gap wider counts
    (_, k_a, g_a), (_, k_r, g_r) = _corner_pairs(pair, slots, 0.5 * pair.mesh_period_rad, delta_max)
    # load sharing with gaps: add candidates in increasing gap while the gap is below delta
    g = np.stack([g_a, g_r], axis=1)
    kk = np.stack([k_a, k_r], axis=1)
    order = np.argsort(g, axis=1)
    g = np.take_along_axis(g, order, axis=1)
    kk = np.take_along_axis(kk, order, axis=1)
    num = np.full(total.size, force)
    den = total.copy()
    delta = num / den
    touched = np.zeros(total.size, dtype=bool)
    for c in range(2):
        on = g[:, c] < delta
        num = np.where(on, num + kk[:, c] * g[:, c], num)
        den = np.where(on, den + kk[:, c], den)
        delta = num / den
        touched |= on
    return np.where(touched, force / delta, total)


# --------------------------------------------------------------------------------------------
# corner contact: the rigid-body gap at the tip corners and the extension it gives
# --------------------------------------------------------------------------------------------
def _rot(v, a):
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _involute_origin(p, rb):
    """Polar angle where the involute of base radius ``rb`` through point ``p`` starts."""
    r = math.hypot(p[0], p[1])
    if r <= rb:
        return math.nan
    a = math.acos(rb / r)
    return math.atan2(p[1], p[0]) + math.tan(a) - a


def corner_gap_m(pair: GearPair, eps_rad: float, at_start: bool) -> float:
    """Rigid-body gap (m, along the flank normal, i.e. the line of action) between a tip
    corner and the mating involute flank, ``eps_rad`` of pinion rotation before the
    theoretical start of contact (``at_start``: the wheel's tip corner and the pinion flank)
    or after its end (the pinion's tip corner and the wheel flank). Pinion counter-clockwise,
    wheel clockwise, centres at (0, 0) and (a, 0); the involute's normals are tangents to its
    base circle, so the distance from a point to it is ``R_b`` times the difference of the
    involute start angles. Zero at ``eps_rad`` 0 and of second order in it (conjugate
    action: no normal relative velocity at a contact point). NaN where the corner falls
    inside the base circle."""
    rb1, rb2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    alpha, a = pair.pressure_angle_rad, pair.center_distance_m
    ratio = pair.wheel.teeth / pair.pinion.teeth
    d = np.array([math.sin(alpha), math.cos(alpha)])
    t1 = rb1 * np.array([math.cos(alpha), -math.sin(alpha)])
    o2 = np.array([a, 0.0])
    if at_start:                      # C on the line of action at the wheel's tip radius
        b = 2.0 * float(np.dot(t1 - o2, d))
        c = float(np.dot(t1 - o2, t1 - o2)) - pair.wheel.addendum_radius_m ** 2
        s = 0.5 * (-b - math.sqrt(b * b - 4.0 * c))
        cpt = t1 + s * d
        e = -eps_rad                  # before the start
        p = _rot(_rot(cpt - o2, -e / ratio) + o2, -e)   # wheel corner, in the pinion frame
        return rb1 * (_involute_origin(p, rb1) - _involute_origin(cpt, rb1))
    cpt = t1 + math.sqrt(pair.pinion.addendum_radius_m ** 2 - rb1 ** 2) * d
    e = eps_rad                       # after the end
    pw = _rot(_rot(cpt, e) - o2, e / ratio)             # pinion corner, in the wheel frame
    return rb2 * (_involute_origin(pw, rb2) - _involute_origin(cpt - o2, rb2))


def extended_contact_fraction(pair: GearPair, torque_nm: float, stiffness=None,
                              end_deflection: str = "single") -> dict:
    """How far, in mesh periods, tooth deflection extends contact beyond the theoretical
    engagement points (no tip relief), from the rigid-body corner gap.

    A pair outside its theoretical contact carries load while its corner gap ``g`` is
    smaller than the mesh deflection; with the load sharing of :func:`mesh_stiffness`
    (``F = K_0 delta + k_a (delta - g)``, ``K_0`` the pairs on the theoretical path) that
    holds exactly while ``g < F / K_0``: the approaching pair touches, and the receding pair
    lets go, where the gap equals the deflection of the pair(s) carrying the load without
    it. For a contact ratio between 1 and 2 that is the single pair at both ends, so
    ``delta = F / k_single`` with ``k_single`` the table's minimum (``stiffness`` or the
    healthy :func:`mesh_stiffness`), ``F = T / R_b1``. The gap grows with the square of the
    roll angle (corner contact, Smith 2003 ch. 3), so the extension is the angle where
    gap = delta, found by bisection. Returns the extensions at the start and the end of
    contact, in mesh periods (``start_mesh_periods``, ``end_mesh_periods``), and delta
    (``start_deflection_m``, ``end_deflection_m``); 0 at zero torque. The ramps of
    :func:`mesh_stiffness` ``(contact_extension="loaded")`` end there (to the table step).

    ``end_deflection="double"`` gives the first estimate (issue #14), which took the
    double-contact deflection ``F / k_double`` (the table's maximum) at the end: 2.74 %
    instead of 3.70 % of a mesh period for ``seed_19_48`` at 11.9 N m.
    """
    t = float(torque_nm)
    if not (math.isfinite(t) and t >= 0.0):
        raise error("", "torque_nm", torque_nm, "must be a finite torque >= 0 (N m)")
    if end_deflection not in ("single", "double"):
        raise error("", "end_deflection", end_deflection, "must be 'single' or 'double'")
    k = mesh_stiffness(pair) if stiffness is None else stiffness
    force = t / pair.pinion.base_radius_m
    k_end = np.max(k.stiffness_n_per_m) if end_deflection == "double" else np.min(k.stiffness_n_per_m)
    out = {}
    for name, at_start, kk in (("start", True, float(np.min(k.stiffness_n_per_m))),
                               ("end", False, float(k_end))):
        delta = force / kk
        lo, hi = 0.0, 0.5 * pair.mesh_period_rad
        if delta > 0.0:
            for _ in range(60):           # bisection on the monotone gap(eps)
                mid = 0.5 * (lo + hi)
                g = corner_gap_m(pair, mid, at_start)
                if math.isnan(g) or g > delta:
                    hi = mid
                else:
                    lo = mid
        out[f"{name}_mesh_periods"] = lo / pair.mesh_period_rad
        out[f"{name}_deflection_m"] = delta
    return out


def mesh_excitation(pair: GearPair, faults=(), deviations=None, points_per_mesh: int = 256,
                    fillet: bool = True, contact_extension: str = "none") -> MeshExcitation:
    """Per-pair stiffness and composite error table of ``pair`` (see :class:`MeshExcitation`).

    ``faults`` as for :func:`mesh_stiffness`; ``deviations`` is ``None`` (perfect gears) or
    ``(pinion, wheel)`` :class:`~gearml.physics.deviations.GearDeviations` (either may be
    ``None``). Each tooth pair keeps one of the ``ceil(epsilon) + 1`` slots for its whole
    contact: engagement ``j`` (pinion tooth ``j mod Z1``, wheel tooth ``j mod Z2``) has slot
    ``j mod n_slots`` (:func:`_engagement_slots` for a table whose mesh count ``n_slots``
    does not divide), so that the dynamics' linear interpolation between grid points never
    blends two pairs. Its stiffness is exactly the term :func:`mesh_stiffness` adds, so
    ``total_stiffness_n_per_m`` equals its TVMS (tiled when this table is longer). Its
    error is :func:`~gearml.physics.deviations.composite_error_m` of that pair at its contact
    position (roll fraction ``l / (epsilon n)`` of the pinion's active profile) and pinion
    angle; 0 where the slot is out of contact.

    The table spans one pinion revolution when only the pinion has deviations or faults, and
    ``lcm(Z1, Z2)`` meshes (the hunting period) when the wheel has deviations, runout or a
    broken tooth, so that every wheel tooth and the wheel's runout repeat with the table.

    ``contact_extension="loaded"``: corner contact (Smith 2003, ch. 3) in the one-sided
    contact itself. Each pair's slot also holds it just before its theoretical start and
    just after its end, with the stiffness of its end point and the error of its end point
    plus the rigid-body :func:`corner_gap_m`, so it carries load exactly while the dynamic
    mesh deflection exceeds error + gap: no torque is needed (the deflection of the moment
    decides), a pair whose pitch deviation puts it ahead of the others touches early
    (premature contact), and with zero deviations the quasi-static deflection is that of
    :func:`mesh_stiffness` ``(contact_extension="loaded")``. The extension reaches
    ``(floor(epsilon) + 1 - epsilon) / 2`` mesh periods on each side (0.20 for
    ``seed_19_48``), where the pair's slot could next be reused (:func:`_engagement_slots`);
    the gap there (:func:`corner_reach_gap_m`) bounds the premature contact this table can
    hold.
    """
    n = _check_points_per_mesh(points_per_mesh)
    if contact_extension not in CONTACT_EXTENSIONS:
        raise error("", "contact_extension", contact_extension,
                    f"unknown; choose one of {list(CONTACT_EXTENSIONS)}")
    pinion_dev, wheel_dev = _check_deviations(pair, deviations)
    slots = _mesh_slots(pair, tuple(faults), n, fillet, hunting=not wheel_dev.is_zero)
    size = slots.n_meshes * n
    angle = np.arange(size) * (pair.mesh_period_rad / n)
    n_slots = len(slots.stiffness)
    slot_of = _engagement_slots(slots.n_meshes, pair.contact_ratio, n_slots)
    rows = np.arange(size)
    stiffness = np.zeros((size, n_slots))
    pair_error = np.zeros_like(stiffness)
    with_errors = not (pinion_dev.is_zero and wheel_dev.is_zero)
    eps_n = pair.contact_ratio * n
    # (mesh, phase, slot) views: a pair's contact phases are the same in every mesh, and its
    # slot and teeth the same over a mesh
    meshes = np.arange(slots.n_meshes)[:, None]
    k3, e3 = stiffness.reshape(slots.n_meshes, n, n_slots), pair_error.reshape(slots.n_meshes, n, n_slots)
    if with_errors or contact_extension == "loaded":
        # the runouts depend on the angle alone: once per row, not per pair
        run1, run2 = runout_pair_error_m(pair, pinion_dev, wheel_dev, angle)
    for back, (k, ok, l, tp, tw) in enumerate(zip(slots.stiffness, slots.in_contact, slots.local,
                                                  slots.pinion_tooth, slots.wheel_tooth)):
        # the pair that engaged `back` meshes ago keeps its engagement's slot
        phases = np.flatnonzero(ok)[None, :]
        slot = slot_of[np.mod(meshes - back, slots.n_meshes)]
        k3[meshes, phases, slot] = k.reshape(slots.n_meshes, n)[:, phases[0]]
        if with_errors:  # composite_error_m, with the runouts from the rows
            e3[meshes, phases, slot] = (tooth_pair_error_m(pair, pinion_dev, wheel_dev,
                                                           tp[:, None], tw[:, None], l[phases] / eps_n)
                                        + run1.reshape(slots.n_meshes, n)[:, phases[0]]
                                        + run2.reshape(slots.n_meshes, n)[:, phases[0]])
    on_path = None
    if contact_extension == "loaded":
        on_path = np.ones(stiffness.shape, dtype=bool)
        z1, z2 = pair.pinion.teeth, pair.wheel.teeth
        roll = (0.0, (math.ceil(eps_n) - 1) / eps_n)      # the theoretical end points
        for (eng, k, gap), f in zip(_corner_pairs(pair, slots, _corner_reach_rad(pair), math.inf), roll):
            on = np.isfinite(gap)
            r, slot = rows[on], slot_of[eng[on]]
            if np.any(stiffness[r, slot] > 0):      # cannot happen within the reach: a bug
                raise AssertionError("corner contact overlaps a pair in its slot")
            stiffness[r, slot] = k[on]
            on_path[r, slot] = False
            pair_error[r, slot] = gap[on] + (tooth_pair_error_m(  # composite_error_m
                pair, pinion_dev, wheel_dev, np.mod(eng[on], z1), np.mod(eng[on], z2),
                np.full(r.size, f)) + run1[r] + run2[r])
    return MeshExcitation(angle, stiffness, pair_error, slots.n_meshes * pair.mesh_period_rad,
                          on_path)


def _corner_reach_rad(pair: GearPair) -> float:
    """Pinion rotation beyond each theoretical end point that a pair's slot may hold corner
    contact: half the idle time ``floor(epsilon) + 1 - epsilon`` (mesh periods) of a slot
    between two engagements (:func:`_engagement_slots`), so approach and recess never meet."""
    return 0.5 * (math.floor(pair.contact_ratio) + 1 - pair.contact_ratio) * pair.mesh_period_rad


def corner_reach_gap_m(pair: GearPair) -> dict:
    """The corner gaps (m) at the reach of :func:`mesh_excitation` ``(contact_extension=
    "loaded")``, ``{"start": ..., "end": ...}``: a pair can touch early only while its
    deflection minus error stays below this (NaN: the corner leaves the base circle first)."""
    reach = _corner_reach_rad(pair)
    return {"start": corner_gap_m(pair, reach, True), "end": corner_gap_m(pair, reach, False)}


def _check_deviations(pair: GearPair, deviations) -> tuple[GearDeviations, GearDeviations]:
    """``(pinion, wheel)`` GearDeviations, perfect where ``None``; tooth counts checked."""
    gears = (pair.pinion, pair.wheel)
    if deviations is None:
        return tuple(GearDeviations.zero(g.teeth) for g in gears)
    if not (isinstance(deviations, (tuple, list)) and len(deviations) == 2):
        raise error("", "deviations", f"<{type(deviations).__name__}>",
                    "must be None or a (pinion, wheel) pair of GearDeviations")
    out = []
    for name, g, d in zip(("pinion", "wheel"), gears, deviations):
        if d is None:
            d = GearDeviations.zero(g.teeth)
        require(isinstance(d, GearDeviations), "deviations", name, d, "must be a GearDeviations or None")
        require(d.teeth == g.teeth, "deviations", name, f"<GearDeviations of {d.teeth} teeth>",
                f"the {name} has {g.teeth} teeth")
        out.append(d)
    return tuple(out)
