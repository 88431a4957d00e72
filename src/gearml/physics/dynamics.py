"""Six-degree-of-freedom lateral-torsional dynamics of a spur gear pair.

Model (seed paper Sec. 3, derived here from its Lagrangian, Eqs. 23-26; the printed
matrices of Eq. 27 have sign and row errors and are *not* used)::

    q = [y1, y2, theta1, theta2, theta_m, theta_L]
    M q'' + (C_s + c_t P P^T) q' + (K_s + k_t(phi) P P^T) q = F(t)        (Eq. 26)
    P = [1, -1, R1, -R2, 0, 0]^T          (R = base radii; delta = P^T q, Eq. 24)
    c_t = mu k_t                                                          (Eq. 22)

``M = diag(m1, m2, J1, J2, Jm, JL)`` (Eq. 23); ``K_s``/``C_s`` hold the bearings on
y1, y2 and the couplings theta_m - theta1 (kp, cp) and theta2 - theta_L (kg, cg)
(Eqs. 24-25); ``F = [0, 0, 0, 0, T_m, -T_L]``.

Rigid-body rotation
-------------------
``K`` and ``C`` have the rigid-body mode ``r = [0, 0, 1, R1/R2, 1, R1/R2]`` in their
null space (``P^T r = 0``). We solve the *vibration about the imposed nominal
rotation*: ``q_total = r phi(t) + q`` where ``phi`` is the nominal pinion angle of a
:class:`~gearml.physics.speed.SpeedProfile`, and ``phi`` also indexes the mesh
stiffness ``k_t(phi)``. Substituting (``K r = C r = 0``)::

    M q'' + C q' + K q = F(t) - M r phi''(t)

The load (brake) torque is ``T_L = T R2/R1`` and the motor torque is
``T_m = T + J_eff phi''`` with ``J_eff = r^T M r`` -- the drive supplies exactly the
inertial torque that makes the rigid body follow the profile. Then
``r^T (F - M r phi'') = 0``: the rigid-body mode is not excited, ``r^T M q`` stays
constant (zero, from the static start) and the deviation ``q`` stays bounded. During
a ramp the inertial torque enters at the motor, so the shafts carry the extra twist
that accelerates the load side (a small, physical quasi-static change).

Solvers
-------
* ``"rk4"``: compiled (numba) fixed-step classical Runge-Kutta, hand-written for the
  6-DOF structure (state in registers). The nominal angle, its acceleration and k_t
  are precomputed at the half steps, block by block (512 steps), so each is evaluated
  once; batched and run in parallel over the batch (``prange``). Default step 6.25 us
  (1/160 kHz, an integer divisor of the 10 kHz output period). For the physical preset.
  Where a recording crosses a TVMS table cell (a tooth pair's entry or exit, one cell
  wide) in less than :data:`RK4_RAMP_STEPS` steps (the SpectraQuest 32/80 pair at
  1800 rpm: 0.65), the steps holding a jump are retaken as sub-steps and y1'' is output
  hat-weighted, (y1(t+h) - 2 y1(t) + y1(t-h)) / h^2, instead of point-sampled: a jump of
  y1'' sampled at a point lands on the step grid and aliases into the band when the sensor
  decimates (:func:`rk4_jump_substeps`; the seed pair below 789 rpm is unaffected, bit for
  bit). Generalized-alpha keeps point samples (at its default step the 32/80 pair's cell
  spans 2.6 steps at 1800 rpm; not measured for aliasing).
* ``"generalized_alpha"``: implicit generalized-alpha of Chung & Hulbert (1993), with
  spectral radius at infinity ``rho_inf`` (0 = asymptotic annihilation, the L-stable
  member; default 0.5, unconditionally stable and more accurate at a given step;
  1 = trapezoidal rule), second-order accurate, compiled. Default step 1.5625 us
  (1/640 kHz). Each
  step solves the 6x6 system by Sherman-Morrison on the rank-one mesh term. For stiff
  sets (``seed_table1``: eigenvalues near -1.4e9 1/s, RK4 unstable).
* :func:`first_order_rhs` / :func:`first_order_jac`: plain numpy, for
  ``scipy.integrate.solve_ivp`` -- the test reference (:func:`solve_reference`).

The pinion bearing acceleration ``y1''`` (the seed's "Y-displacement", plotted in
m/s^2) is computed from the equation of motion at each output instant.

Gear errors and one-sided contact (issue #14)
---------------------------------------------
Given a :class:`~gearml.physics.excitation.MeshExcitation` instead of a
:class:`~gearml.physics.stiffness.MeshStiffness`, the mesh term ``k_t P P^T q + c_t P P^T q'``
becomes ``P w`` with one one-sided spring-damper per tooth pair slot i (physics notes,
"Gear error excitation"; Eq. 22 per pair; the displacement excitation of Özgüven & Houser
1988, J. Sound Vib. 121(3); the clearance-type contact of Kahraman & Singh 1990, J. Sound
Vib. 142(1))::

    w = sum_i [ k_i max(delta - e_i, 0) + c_i (delta' - e_i') 1(delta > e_i) ],   c_i = mu k_i
    delta = P^T q,   e_i' = (de_i/dphi) phi'(t)

with k_i(phi), e_i(phi) the slot tables at the nominal pinion angle (periodic linear
interpolation; where a slot's stiffness is zero its error is bridged linearly, see
:func:`excitation_at`). While every pair touches, w = k_t (delta - e) + mu k_t (delta' - e')
with the load-shared error ``e = sum k_i e_i / sum k_i``; a pair whose error exceeds delta
carries nothing; with none touching the teeth separate (w = 0; no back-side contact). With
all errors zero this is the linear model (the MeshStiffness path itself is kept, compiled
code and results bit for bit). The static start solves ``sum_i k_i max(delta - e_i, 0) = W``
(W = T/R1) at phi(0) (:func:`static_deflection_with_errors`).

The force is continuous in delta, but its damping part jumps by ``c_i (delta' - e_i')``
where a pair opens or closes, and so does y1''. The solvers:

* RK4: each stage takes the contact set from its own deflection. Per half step only the
  slot sums K = sum k_i, KE = sum k_i (e_i + mu e_i') and the largest error in contact are
  interpolated; a step whose stage deflections all exceed that error (every pair touches:
  the common case) costs the linear model's force plus one comparison, the others are
  retaken with the per-slot law (:func:`_rk4x_one`). RK4 is locally first order where the
  force jumps: where a pair opens or closes (the damping term) and where the error's slope
  jumps at a table point (a sharp error step). Such steps are retaken as
  :data:`RK4_CONTACT_SUBSTEPS` sub-steps; at the default step a hard impact (a one-pair
  mesh opened by an error step of 2-3 W/k) is then 0.1-0.3 % (0.7-3.5 % without).
* generalized-alpha: the step equation is solved with the contact set found per step.
  The mesh term is rank one, so delta_{n+1} and delta'_{n+1} are affine in the new mesh
  force w_{n+1} and the step reduces to a scalar piecewise-linear equation. The set
  predicted from the last step's force is tried first (one linear solve, exact when no
  contact changes); otherwise the n_slots + 1 intervals between the sorted errors are
  scanned (bounded work, no iteration), taking the root in its interval or, where the
  damping jump straddles the required force, the contact edge itself (the Filippov value).
  See :func:`_galpha_mesh_force`.
* :class:`ContactGearModel` + :func:`solve_reference`: solve_ivp with the contact set held
  fixed between contact changes, located as terminal events (roots of delta - e_i, in the
  crossing's direction), steps of at most half a table cell; the test reference.

Output: ``mesh_force_n`` (w) and ``pairs_in_contact`` per sample (0 = separated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg
import numba
from numba import njit, prange

from gearml.common.checks import (choice, error, finite_number, is_finite_number, nonnegative_finite,
                                  positive_finite, require)
from gearml.physics.excitation import MeshExcitation
from gearml.physics.geometry import GearPair, gear_pair_preset
from gearml.physics.speed import SpeedProfile, profile_fill, profile_fill_speed, profile_workspace
from gearml.physics.stiffness import MeshStiffness

__all__ = [
    "DOF_NAMES",
    "rk4_jump_substeps",
    "with_coupling_stiffness",
    "DynamicParams",
    "DYNAMIC_PRESETS",
    "dynamic_preset",
    "mass_matrix",
    "stiffness_matrix",
    "damping_matrix",
    "mesh_vector",
    "rigid_body_mode",
    "state_matrix",
    "static_deflection",
    "excitation_at",
    "static_mesh_deflection",
    "static_deflection_with_errors",
    "ModalResult",
    "modal_analysis",
    "LinearGearModel",
    "ContactGearModel",
    "first_order_rhs",
    "first_order_jac",
    "DynamicsResult",
    "DynamicsBatchResult",
    "simulate_dynamics",
    "simulate_dynamics_batch",
    "solve_reference",
    "DEFAULT_STEP_S",
    "METHODS",
]

DOF_NAMES = ("y1", "y2", "theta1", "theta2", "theta_m", "theta_L")
METHODS = ("rk4", "generalized_alpha")
#: Default fixed steps (s). Both divide the 10 kHz output period (100 us) exactly.
DEFAULT_STEP_S = {"rk4": 1.0 / 160_000.0, "generalized_alpha": 1.0 / 640_000.0}
DEFAULT_RHO_INF = 0.5

#: Mean mesh stiffness of the ``seed_19_48`` pair (ROSS 2.3.0 reference, physics notes).
DEFAULT_MEAN_STIFFNESS_N_PER_M = 2.45e8


# =============================================================================
# Parameters
# =============================================================================


@dataclass(frozen=True)
class DynamicParams:
    """Lumped parameters of the 6-DOF model (SI units; seed Table 1 symbols).

    Radii are not stored: they are the base radii of the :class:`GearPair` used with
    these parameters (``R1 = pair.pinion.base_radius_m``, ``R2 = pair.wheel...``).

    Fields
    ------
    m1_kg, m2_kg : pinion / wheel masses (lateral y DOFs).
    j1_kg_m2, j2_kg_m2, jm_kg_m2, jl_kg_m2 : polar inertias of pinion, wheel, motor, load.
    kb1_n_per_m, kb2_n_per_m, cb1_n_s_per_m, cb2_n_s_per_m : bearing stiffness/damping.
    kp_n_m_per_rad, kg_n_m_per_rad, cp_n_m_s_per_rad, cg_n_m_s_per_rad : motor-pinion and
        wheel-load coupling stiffness/damping.
    mesh_damping_s : mu in c_t = mu k_t (Eq. 22), seconds.
    name, sources : preset name; per-field source/assumption notes (not compared).
    """

    m1_kg: float
    m2_kg: float
    j1_kg_m2: float
    j2_kg_m2: float
    jm_kg_m2: float
    jl_kg_m2: float
    kb1_n_per_m: float
    kb2_n_per_m: float
    cb1_n_s_per_m: float
    cb2_n_s_per_m: float
    kp_n_m_per_rad: float
    kg_n_m_per_rad: float
    cp_n_m_s_per_rad: float
    cg_n_m_s_per_rad: float
    mesh_damping_s: float
    name: str = ""
    sources: dict = field(default_factory=dict, compare=False, repr=False)

    _POSITIVE = ("m1_kg", "m2_kg", "j1_kg_m2", "j2_kg_m2", "jm_kg_m2", "jl_kg_m2",
                 "kb1_n_per_m", "kb2_n_per_m", "kp_n_m_per_rad", "kg_n_m_per_rad")
    _NONNEGATIVE = ("cb1_n_s_per_m", "cb2_n_s_per_m", "cp_n_m_s_per_rad", "cg_n_m_s_per_rad",
                    "mesh_damping_s")

    def __post_init__(self) -> None:
        for f in self._POSITIVE:
            positive_finite("DynamicParams", f, getattr(self, f))
        for f in self._NONNEGATIVE:
            nonnegative_finite("DynamicParams", f, getattr(self, f))

    def replace(self, **changes) -> "DynamicParams":
        return replace(self, **changes)


def _mean_k(mean_stiffness) -> float:
    if isinstance(mean_stiffness, MeshStiffness):
        return float(mean_stiffness.mean_n_per_m)
    return positive_finite("", "mean_stiffness", mean_stiffness,
                           "must be a positive mean mesh stiffness (N/m) or a MeshStiffness")


_SEED_PAIRS = ("seed_19_48", "seed_30_90")

# Motor and load inertias are not given by the seed. ASSUMPTION: chosen so that the
# two coupling-dominated modes of the physical preset fall at about 0.37 and 0.99 kHz
# (physics notes, Sec. 1). The order of magnitude is that of a 0.55 kW motor rotor
# plus jaw-coupling hub (about 2e-3 kg m^2) and of a small magnetic-particle brake
# rotor plus shaft and coupling (about 1e-2 kg m^2).
_JM_KG_M2 = 2.4e-3
_JL_KG_M2 = 1.0e-2


def _gear_inertias(pair: GearPair) -> tuple[float, float, float, float, dict]:
    r1, r2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    if pair.name in _SEED_PAIRS:
        m1, m2 = 0.96, 2.88
        src = {
            "m1_kg": "seed Table 1 (0.96 kg)",
            "m2_kg": "seed Table 1 (2.88 kg)",
            "j1_kg_m2": "J1 = m1 R_b1^2 / 2 (solid disc at the base radius; seed gives no J)",
            "j2_kg_m2": "J2 = m2 R_b2^2 / 2 (solid disc at the base radius; seed gives no J)",
        }
        return m1, m2, 0.5 * m1 * r1**2, 0.5 * m2 * r2**2, src
    src = {f: "geometry disc estimate (steel disc at the pitch circle minus the bore)"
           for f in ("m1_kg", "m2_kg", "j1_kg_m2", "j2_kg_m2")}
    return (pair.pinion.disc_mass_kg, pair.wheel.disc_mass_kg,
            pair.pinion.disc_polar_inertia_kg_m2, pair.wheel.disc_polar_inertia_kg_m2, src)


def _coupling_damping(kp, kg, jm, jl, j1, j2, r1, r2, zeta_c):
    """(c_p, c_g) at ``zeta_c`` of critical for each coupling spring acting between the
    motor (load) inertia and the gear pair treated as one rigid body referred to that shaft
    (reduced inertia J_a J_b / (J_a + J_b))."""
    j_pin_side = j1 + j2 * (r1 / r2) ** 2
    j_whl_side = j2 + j1 * (r2 / r1) ** 2
    cp = 2 * zeta_c * math.sqrt(kp * jm * j_pin_side / (jm + j_pin_side))
    cg = 2 * zeta_c * math.sqrt(kg * jl * j_whl_side / (jl + j_whl_side))
    return cp, cg


def with_coupling_stiffness(params: DynamicParams, pair: GearPair, stiffness_n_m_per_rad: float,
                            damping_ratio: float = 0.05) -> DynamicParams:
    """A copy of ``params`` with both couplings' torsional stiffness set (k_p = k_g) and
    their damping at ``damping_ratio`` of critical (as the ``physical`` preset's 5 %).

    For what-if studies of the drive line (``benchmarks/levels_vs_rigs.py
    --coupling-stiffness``): the seed's Table 1 gives 4.4e4 N m/rad, where an elastomer
    jaw coupling of the size a 0.55 kW motor takes is catalogued at about 1e3 N m/rad."""
    k = positive_finite("", "stiffness_n_m_per_rad", stiffness_n_m_per_rad)
    z = positive_finite("", "damping_ratio", damping_ratio)
    cp, cg = _coupling_damping(k, k, params.jm_kg_m2, params.jl_kg_m2, params.j1_kg_m2,
                               params.j2_kg_m2, pair.pinion.base_radius_m, pair.wheel.base_radius_m, z)
    return replace(params, kp_n_m_per_rad=k, kg_n_m_per_rad=k, cp_n_m_s_per_rad=cp,
                   cg_n_m_s_per_rad=cg, name=f"{params.name}+coupling {k:g}")


def _physical(pair: GearPair, mean_stiffness) -> DynamicParams:
    kbar = _mean_k(mean_stiffness)
    m1, m2, j1, j2, src = _gear_inertias(pair)
    r1, r2 = pair.pinion.base_radius_m, pair.wheel.base_radius_m
    jm, jl = _JM_KG_M2, _JL_KG_M2
    kp = kg = 4.4e4
    cp, cg = _coupling_damping(kp, kg, jm, jl, j1, j2, r1, r2, 0.05)
    # mesh damping: zeta_m = 0.07 on the torsional mesh mode, c_t = mu k_t (Eq. 22):
    # mu = 2 zeta_m sqrt(m_e / kbar), m_e = J1 J2 / (J1 R2^2 + J2 R1^2).
    zeta_m = 0.07
    m_e = j1 * j2 / (j1 * r2**2 + j2 * r1**2)
    mu = 2 * zeta_m * math.sqrt(m_e / kbar)
    src.update({
        "jm_kg_m2": f"ASSUMPTION {jm:g}: not in the seed; sets the ~0.37/0.99 kHz coupling modes",
        "jl_kg_m2": f"ASSUMPTION {jl:g}: not in the seed; sets the ~0.37/0.99 kHz coupling modes",
        "kb1_n_per_m": "6.56e8 N/m: physics notes Sec. 1 (10x the seed's 6.56e7)",
        "kb2_n_per_m": "6.56e8 N/m: physics notes Sec. 1",
        "cb1_n_s_per_m": "1.8e3 N s/m: physics notes Sec. 1 (seed's 1.8e5 is 11x critical)",
        "cb2_n_s_per_m": "1.8e3 N s/m: physics notes Sec. 1",
        "kp_n_m_per_rad": "4.4e4 N m/rad: seed Table 1",
        "kg_n_m_per_rad": "4.4e4 N m/rad: seed Table 1",
        "cp_n_m_s_per_rad": "5 % of critical on Jm vs the gear pair referred to the pinion",
        "cg_n_m_s_per_rad": "5 % of critical on JL vs the gear pair referred to the wheel",
        "mesh_damping_s": (f"mu = 2 zeta_m sqrt(m_e/kbar), zeta_m = 0.07, kbar = {kbar:.4g} N/m "
                           "(physics notes Sec. 1; seed Eq. 22)"),
    })
    return DynamicParams(m1, m2, j1, j2, jm, jl, 6.56e8, 6.56e8, 1.8e3, 1.8e3, kp, kg, cp, cg,
                         mu, name="physical", sources=src)


def _seed_table1(pair: GearPair, mean_stiffness) -> DynamicParams:
    m1, m2, j1, j2, src = _gear_inertias(pair)
    src.update({
        "jm_kg_m2": f"ASSUMPTION {_JM_KG_M2:g} (as in 'physical'); not in the seed",
        "jl_kg_m2": f"ASSUMPTION {_JL_KG_M2:g} (as in 'physical'); not in the seed",
        "kb1_n_per_m": "seed Table 1 (6.56e7)", "kb2_n_per_m": "seed Table 1 (6.56e7)",
        "cb1_n_s_per_m": "seed Table 1 (1.8e5)", "cb2_n_s_per_m": "seed Table 1 (1.8e5)",
        "kp_n_m_per_rad": "seed Table 1 (4.4e4)", "kg_n_m_per_rad": "seed Table 1 (4.4e4)",
        "cp_n_m_s_per_rad": "seed Table 1 (5e5)", "cg_n_m_s_per_rad": "seed Table 1 (5e5)",
        "mesh_damping_s": "seed Sec. 2.2 below Eq. 22 (mu = 1.6858e-5 s)",
    })
    return DynamicParams(m1, m2, j1, j2, _JM_KG_M2, _JL_KG_M2, 6.56e7, 6.56e7, 1.8e5, 1.8e5,
                         4.4e4, 4.4e4, 5e5, 5e5, 1.6858e-5, name="seed_table1", sources=src)


#: Damping ratio of the shafts on plain (journal) bearings, ``seed_rig`` preset: ASSUMPTION.
#: An oil film damps a rotor's lateral modes far more than rolling elements (ratios of 0.1-0.3
#: are the usual range for a lightly loaded journal bearing); the seed gives 1.8e5 N s/m,
#: 11 times critical, which cannot be taken literally (physics notes Sec. 1).
_PLAIN_BEARING_ZETA = 0.3


def _seed_rig(pair: GearPair, mean_stiffness) -> DynamicParams:
    """``physical`` on the seed's own bearings: its rig runs on "friction bearings" (seed Sec.
    5: plain bearings), for which its Table 1 stiffness, 6.56e7 N/m, is the right order
    (an oil film of a ~20 mm journal: 1e7-1e8 N/m); ``physical``'s 6.56e8 is the rolling-
    bearing value of the physics notes. Damping at :data:`_PLAIN_BEARING_ZETA` of critical
    on each gear's mass."""
    base = _physical(pair, mean_stiffness)
    kb = 6.56e7
    cb1 = _PLAIN_BEARING_ZETA * 2.0 * math.sqrt(kb * base.m1_kg)
    cb2 = _PLAIN_BEARING_ZETA * 2.0 * math.sqrt(kb * base.m2_kg)
    src = dict(base.sources)
    src.update({
        "kb1_n_per_m": "6.56e7 N/m: seed Table 1; its rig runs on friction (plain) bearings, Sec. 5",
        "kb2_n_per_m": "6.56e7 N/m: seed Table 1; its rig runs on friction (plain) bearings, Sec. 5",
        "cb1_n_s_per_m": (f"ASSUMPTION: {_PLAIN_BEARING_ZETA:g} of critical on m1 (oil film; the "
                          "seed's 1.8e5 is 11x critical)"),
        "cb2_n_s_per_m": f"ASSUMPTION: {_PLAIN_BEARING_ZETA:g} of critical on m2 (oil film)",
    })
    return replace(base, kb1_n_per_m=kb, kb2_n_per_m=kb, cb1_n_s_per_m=cb1, cb2_n_s_per_m=cb2,
                   name="seed_rig", sources=src)


DYNAMIC_PRESETS = {"physical": _physical, "seed_table1": _seed_table1, "seed_rig": _seed_rig}


def dynamic_preset(name: str = "physical", pair: GearPair | None = None,
                   mean_stiffness: float | MeshStiffness = DEFAULT_MEAN_STIFFNESS_N_PER_M
                   ) -> DynamicParams:
    """Named parameter set for ``pair`` (default ``gear_pair_preset("seed_19_48")``).

    * ``"physical"`` (default): bearings 6.56e8 N/m, 1.8e3 N s/m; couplings 4.4e4 N m/rad
      at 5 % of critical; mesh damping ratio 0.07 on the mean stiffness
      ``mean_stiffness`` (N/m, or taken from a :class:`MeshStiffness`).
    * ``"seed_table1"``: the seed's Table 1 as printed (bearings 6.56e7 N/m, 1.8e5 N s/m;
      couplings 4.4e4 N m/rad, 5e5 N m s/rad; mu = 1.6858e-5 s). Very stiff: use
      ``method="generalized_alpha"``.
    * ``"seed_rig"``: ``physical`` on the seed rig's plain bearings: 6.56e7 N/m (Table 1),
      damping 0.3 of critical (assumption); ``experiment=seed_rig``.

    Masses: Table 1 (0.96 / 2.88 kg) and J = m R_b^2 / 2 for the seed pairs, geometry
    disc estimates for other pairs. ``params.sources`` names the source of each value.
    """
    if pair is None:
        pair = gear_pair_preset("seed_19_48")
    if not isinstance(pair, GearPair):
        raise error("", "pair", pair, "must be a GearPair")
    try:
        make = DYNAMIC_PRESETS[name]
    except (KeyError, TypeError):
        raise error("", "dynamic preset", name,
                   f"unknown; choose one of {sorted(DYNAMIC_PRESETS)}") from None
    return make(pair, mean_stiffness)


# =============================================================================
# Matrices
# =============================================================================


def _radii(pair: GearPair) -> tuple[float, float]:
    if not isinstance(pair, GearPair):
        raise error("", "pair", pair, "must be a GearPair")
    return pair.pinion.base_radius_m, pair.wheel.base_radius_m


def mesh_vector(pair: GearPair) -> np.ndarray:
    """P = [1, -1, R1, -R2, 0, 0]: mesh deflection delta = P^T q (Eq. 24, base radii)."""
    r1, r2 = _radii(pair)
    return np.array([1.0, -1.0, r1, -r2, 0.0, 0.0])


def rigid_body_mode(pair: GearPair) -> np.ndarray:
    """r = [0, 0, 1, R1/R2, 1, R1/R2]: rigid rotation per radian of pinion (K r = C r = 0)."""
    r1, r2 = _radii(pair)
    rho = r1 / r2
    return np.array([0.0, 0.0, 1.0, rho, 1.0, rho])


def mass_matrix(params: DynamicParams) -> np.ndarray:
    """M = diag(m1, m2, J1, J2, Jm, JL) (kinetic energy, Eq. 23)."""
    p = params
    return np.diag([p.m1_kg, p.m2_kg, p.j1_kg_m2, p.j2_kg_m2, p.jm_kg_m2, p.jl_kg_m2])


def _structural(k1, k2, kp, kg) -> np.ndarray:
    a = np.zeros((6, 6))
    a[0, 0] = k1
    a[1, 1] = k2
    a[2, 2] += kp
    a[4, 4] += kp
    a[2, 4] -= kp
    a[4, 2] -= kp
    a[3, 3] += kg
    a[5, 5] += kg
    a[3, 5] -= kg
    a[5, 3] -= kg
    return a


def stiffness_matrix(params: DynamicParams, pair: GearPair, k_t: float) -> np.ndarray:
    """K = K_s + k_t P P^T, from the potential energy Eq. 24 (k_t in N/m)."""
    p = params
    P = mesh_vector(pair)
    return (_structural(p.kb1_n_per_m, p.kb2_n_per_m, p.kp_n_m_per_rad, p.kg_n_m_per_rad)
            + float(k_t) * np.outer(P, P))


def damping_matrix(params: DynamicParams, pair: GearPair, k_t: float) -> np.ndarray:
    """C = C_s + c_t P P^T with c_t = mu k_t (Rayleigh dissipation Eq. 25, Eq. 22)."""
    p = params
    P = mesh_vector(pair)
    return (_structural(p.cb1_n_s_per_m, p.cb2_n_s_per_m, p.cp_n_m_s_per_rad, p.cg_n_m_s_per_rad)
            + p.mesh_damping_s * float(k_t) * np.outer(P, P))


def state_matrix(params: DynamicParams, pair: GearPair, k_t: float, damped: bool = True
                 ) -> np.ndarray:
    """First-order state matrix A (12x12) of x = [q, q'] at mesh stiffness k_t."""
    M = mass_matrix(params)
    minv = np.diag(1.0 / np.diag(M))
    K = stiffness_matrix(params, pair, k_t)
    C = damping_matrix(params, pair, k_t) if damped else np.zeros((6, 6))
    return np.block([[np.zeros((6, 6)), np.eye(6)], [-minv @ K, -minv @ C]])


def _inertial_forcing(params: DynamicParams, pair: GearPair) -> np.ndarray:
    """g such that the forcing is F_static + g phi'': g = e_m J_eff - M r."""
    r = rigid_body_mode(pair)
    M = mass_matrix(params)
    j_eff = float(r @ M @ r)
    g = -M @ r
    g[4] += j_eff
    return g


def _static_load(pair: GearPair, torque_nm: float) -> np.ndarray:
    """F = [0, 0, 0, 0, T, -T R2/R1]: motor torque T, balancing brake torque."""
    r1, r2 = _radii(pair)
    return np.array([0.0, 0.0, 0.0, 0.0, torque_nm, -torque_nm * r2 / r1])


def static_deflection(params: DynamicParams, pair: GearPair, k_t: float, torque_nm: float,
                      accel_rad_s2: float = 0.0) -> np.ndarray:
    """Static (quasi-static) deviation q under the torque (and a steady acceleration).

    Solves ``K q = F_static + g phi''`` with the normalisation ``r^T M q = 0`` (no
    rigid-body component; K is singular along r). For ``accel_rad_s2 = 0`` the closed
    form is: mesh force W = T/R1, delta = W/k_t, y1 = -W/kb1, y2 = W/kb2,
    theta_m - theta1 = T/kp, theta2 - theta_L = T (R2/R1)/kg.
    """
    finite_number("", "torque_nm", torque_nm)
    require(finite_number("", "k_t", k_t) > 0, "", "k_t", k_t, "must be positive")
    finite_number("", "accel_rad_s2", accel_rad_s2)
    f = _static_load(pair, float(torque_nm)) + _inertial_forcing(params, pair) * float(accel_rad_s2)
    return _static_solve(params, pair, k_t, f)


def _static_solve(params: DynamicParams, pair: GearPair, k_t: float, f: np.ndarray) -> np.ndarray:
    """q with (K_s + k_t P P^T) q = f and r^T M q = 0 (bordered system: K is singular along r)."""
    K = stiffness_matrix(params, pair, k_t)
    M = mass_matrix(params)
    r = rigid_body_mode(pair)
    mr = M @ r
    aug = np.zeros((7, 7))
    aug[:6, :6] = K
    aug[:6, 6] = mr
    aug[6, :6] = mr
    sol = np.linalg.solve(aug, np.concatenate([f, [0.0]]))
    return sol[:6]


# =============================================================================
# Gear error excitation: per-pair tables, quasi-static contact
# =============================================================================


def _excitation_cells(excitation: MeshExcitation):
    """Per table cell i (angles i -> i+1, periodic): ``(k_i, k_{i+1} - k_i, e_i, e_{i+1} - e_i)``
    per slot, each (n, n_slots): periodic linear interpolation of k and e.

    k is interpolated as :meth:`MeshStiffness.at`, so the slots sum to the interpolated TVMS.
    The error of a slot is meaningful only where its stiffness is positive; where it is zero
    (between the pairs the slot holds) it is replaced by the straight line joining the last
    value before and the first value after the gap. That changes no force (k = 0 there) but
    keeps every e_i continuous in phi, so a pair entering contact starts from its own error
    and the reference solver's contact-change roots (``delta - e_i``) never jump.
    """
    k = np.ascontiguousarray(excitation.pair_stiffness_n_per_m, dtype=float)
    cells = tuple(np.empty_like(k) for _ in range(4))
    _fill_cells(k, np.ascontiguousarray(excitation.pair_error_m, dtype=float), *cells)
    return cells


def _no_gap(total_min: float, where: str) -> None:
    if not total_min > 0:
        raise error("", f"stiffness{where}.pair_stiffness_n_per_m", "table",
                    "must hold a pair in contact (k > 0) at every angle")


@njit(cache=True)
def _fill_cells(k, e, k0, dk, e0, de):
    """The work of :func:`_excitation_cells`, into given (n, n_slots) arrays (compiled: the
    batch kernels fill their tables with it, per recording)."""
    n, ns = k.shape
    for s in range(ns):
        for i in range(n):
            e0[i, s] = e[i, s]
        first = -1
        for i in range(n):
            if k[i, s] > 0.0:
                first = i
                break
        if first >= 0:  # walk once round from the first point in contact, bridging gaps
            last = first
            i = first
            gap = 0
            for _ in range(n):
                i = i + 1 if i + 1 < n else 0
                gap += 1
                if k[i, s] > 0.0:
                    ea = e[last, s]
                    j = last
                    for m in range(1, gap):
                        j = j + 1 if j + 1 < n else 0
                        e0[j, s] = ea + (e[i, s] - ea) * m / gap
                    last = i
                    gap = 0
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            k0[i, s] = k[i, s]
            dk[i, s] = k[j, s] - k[i, s]
            de[i, s] = e0[j, s] - e0[i, s]


@njit(cache=True)
def _total_range(k):
    """Smallest and largest total stiffness sum_s k[i, s] (the TVMS) of an (n, n_slots) table."""
    n, ns = k.shape
    tmin = math.inf
    tmax = -math.inf
    for i in range(n):
        t = 0.0
        for s in range(ns):
            t += k[i, s]
        tmin = min(tmin, t)
        tmax = max(tmax, t)
    return tmin, tmax


@njit(cache=True)
def _bridged_error(k, e, j, s):
    """e0[j, s] of :func:`_fill_cells` without filling the table: the error itself where the
    slot is in contact (or never is), else the straight line between the nearest points in
    contact before and after j (cyclic), with the same arithmetic as the fill's walk."""
    n = k.shape[0]
    if k[j, s] > 0.0:
        return e[j, s]
    back = 1
    last = j
    while back < n:
        last = j - back if j >= back else j - back + n
        if k[last, s] > 0.0:
            break
        back += 1
    if back >= n:
        return e[j, s]  # no point of this slot in contact: the fill leaves e as it is
    fwd = 1
    nxt = j + 1 if j + 1 < n else 0
    while not k[nxt, s] > 0.0:
        fwd += 1
        nxt = nxt + 1 if nxt + 1 < n else 0
    ea = e[last, s]
    return ea + (e[nxt, s] - ea) * back / (back + fwd)


@njit(cache=True)
def _cell_row(k, e, i):
    """Row i of the four cell tables of :func:`_fill_cells` (each (n_slots,)), from the
    (n, n_slots) pair tables alone: for one angle (the static start of a recording)."""
    n, ns = k.shape
    j = i + 1 if i + 1 < n else 0
    k0 = np.empty(ns)
    dk = np.empty(ns)
    e0 = np.empty(ns)
    de = np.empty(ns)
    for s in range(ns):
        k0[s] = k[i, s]
        dk[s] = k[j, s] - k[i, s]
        e0[s] = _bridged_error(k, e, i, s)
        de[s] = _bridged_error(k, e, j, s) - e0[s]
    return k0, dk, e0, de


def excitation_at(excitation: MeshExcitation, pinion_angle_rad):
    """``(k, e, de/dphi)`` of every slot at the pinion angle(s), each ``shape + (n_slots,)``.

    Periodic linear interpolation of the tables (the compiled solvers use the same rule);
    de/dphi (m/rad) is the slope of the interpolated error, so the error moves at
    ``de/dt = de/dphi * omega``. Where a slot's stiffness is zero its error is bridged
    linearly across the gap (:func:`_excitation_cells`; no force depends on it).
    """
    return _cells_at(_excitation_cells(excitation), float(excitation.period_rad), pinion_angle_rad)


def _cells_at(cells, period_rad: float, pinion_angle_rad):
    k0, dk, e0, de = cells
    n = k0.shape[0]
    i0, frac = _cell_index(n, period_rad, pinion_angle_rad)
    return k0[i0] + dk[i0] * frac, e0[i0] + de[i0] * frac, de[i0] * (n / period_rad)


def _cell_index(n: int, period_rad: float, pinion_angle_rad):
    """(cell, fraction of the cell ``[..., None]``) of an n-cell periodic table at the angle(s)."""
    u = np.mod(np.asarray(pinion_angle_rad, dtype=float), period_rad) * (n / period_rad)
    i0 = np.floor(u).astype(np.int64)
    frac = (u - i0)[..., None]
    i0 %= n
    return i0, frac


def _slots_at_start(k, e, period_rad: float, pinion_angle_rad: float):
    """``(k, e)`` of every slot at one angle, as :func:`_cells_at` of the full cell tables,
    from the pair tables and the one cell that holds the angle (:func:`_cell_row`)."""
    i0, frac = _cell_index(k.shape[0], period_rad, pinion_angle_rad)
    k0, dk, e0, de = _cell_row(k, e, int(i0))
    return k0 + dk * frac, e0 + de * frac


def static_mesh_deflection(pair_stiffness, pair_error, force_n: float) -> float:
    """Quasi-static mesh deflection delta with ``sum_i k_i max(delta - e_i, 0) = force_n``.

    ``pair_stiffness``, ``pair_error``: (n_slots,) at one angle; slots with k = 0 are out of
    contact. The left side is continuous, piecewise linear and increasing in delta, so the
    root is found on the first interval between sorted errors where it is reached. With
    ``force_n = 0`` the result is the smallest error in contact: the first pair to touch.
    """
    k = np.asarray(pair_stiffness, dtype=float).ravel()
    e = np.asarray(pair_error, dtype=float).ravel()
    force_n = nonnegative_finite("", "force_n", force_n, "must be a finite force >= 0 (N)")
    on = k > 0
    require(bool(np.any(on)), "", "pair_stiffness", k, "has no pair in contact (all zero)")
    order = np.argsort(e[on], kind="stable")
    ks, es = k[on][order], e[on][order]
    if force_n == 0:
        return float(es[0])
    kk = ke = 0.0
    for j in range(ks.size):
        kk += ks[j]
        ke += ks[j] * es[j]
        d = (force_n + ke) / kk  # the root if exactly pairs 0..j touch
        if j + 1 == ks.size or d <= es[j + 1]:
            return float(d)
    raise AssertionError("unreachable")


def static_deflection_with_errors(params: DynamicParams, pair: GearPair, pair_stiffness,
                                  pair_error, torque_nm: float, accel_rad_s2: float = 0.0
                                  ) -> np.ndarray:
    """Static deviation q with one-sided pair contacts: ``K_s q + P w = F``, ``r^T M q = 0``,
    ``w = sum_i k_i max(P^T q - e_i, 0)`` (the static start of the error-driven model).

    The mesh force is statically determined: the pinion side (theta_1, theta_m) is free but
    for the mesh, so ``R1 w = F_theta1 + F_theta_m`` (= T with no acceleration: w = T/R1).
    Then delta solves :func:`static_mesh_deflection`, and q is the linear static solution
    with the engaged stiffness k_A and the load shifted so that ``P^T q = delta``:
    ``(K_s + k_A P P^T) q = F - P w + k_A delta P``.
    """
    finite_number("", "torque_nm", torque_nm)
    finite_number("", "accel_rad_s2", accel_rad_s2)
    k = np.asarray(pair_stiffness, dtype=float).ravel()
    e = np.asarray(pair_error, dtype=float).ravel()
    r1, _ = _radii(pair)
    f = _static_load(pair, float(torque_nm)) + _inertial_forcing(params, pair) * float(accel_rad_s2)
    w = float(f[2] + f[4]) / r1
    if w < 0:
        raise error("", "accel_rad_s2", accel_rad_s2,
                    f"pulls the teeth apart at the start (mesh force {w:.4g} N < 0; there is no "
                    "back-side contact)")
    delta = static_mesh_deflection(k, e, w)
    engaged = float(np.sum(k[(k > 0) & (e < delta)]))
    if engaged <= 0:  # w = 0: no pair pressed; any positive stiffness gives P^T q = delta
        engaged = float(np.sum(k))
    return _static_solve(params, pair, engaged, f - mesh_vector(pair) * (w - engaged * delta))


# =============================================================================
# Modal analysis
# =============================================================================


@dataclass(frozen=True)
class ModalResult:
    """Modes of the flexible system (rigid-body mode removed), sorted by frequency.

    natural_frequency_hz : undamped, from the generalised symmetric eigenproblem K phi = w^2 M phi.
    mode_shapes : (6, 5) mass-normalised undamped mode shapes.
    damped_frequency_hz, damping_ratio : |lambda|/2pi and -Re(lambda)/|lambda| of the
        oscillating eigenvalues of the damped state matrix (NaN where fewer than five
        modes oscillate, e.g. the overdamped ``seed_table1`` set).
    """

    natural_frequency_hz: np.ndarray
    mode_shapes: np.ndarray
    damped_frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    mesh_stiffness_n_per_m: float


def modal_analysis(params: DynamicParams, pair: GearPair,
                   mesh_stiffness: float | MeshStiffness = DEFAULT_MEAN_STIFFNESS_N_PER_M
                   ) -> ModalResult:
    """Modes at a fixed mesh stiffness (default: the mean, 2.45e8 N/m, or a table's mean)."""
    k = _mean_k(mesh_stiffness)
    M = mass_matrix(params)
    K = stiffness_matrix(params, pair, k)
    w2, vec = scipy.linalg.eigh(K, M)
    order = np.argsort(w2)
    w2, vec = w2[order][1:], vec[:, order][:, 1:]  # drop the rigid-body mode (w = 0)
    fn = np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi)
    lam = np.linalg.eigvals(state_matrix(params, pair, k, damped=True))
    osc = lam[lam.imag > 1e-6 * np.abs(lam).max()]
    osc = osc[np.argsort(np.abs(osc))]
    fd = np.full(5, np.nan)
    zeta = np.full(5, np.nan)
    n = min(5, osc.size)
    fd[:n] = np.abs(osc[:n]) / (2 * math.pi)
    zeta[:n] = -osc[:n].real / np.abs(osc[:n])
    return ModalResult(fn, vec, fd, zeta, k)


# =============================================================================
# Plain numpy reference: first-order form for scipy.integrate.solve_ivp
# =============================================================================


class LinearGearModel:
    """The deviation equations in first-order form x = [q, q'] (numpy, for solve_ivp).

    ``x' = [q', M^-1 (F_static + g phi''(t) - C(t) q' - K(t) q)]`` with
    ``K(t) = K_s + k_t(phi(t)) P P^T``, ``C(t) = C_s + mu k_t P P^T``.
    """

    def __init__(self, pair: GearPair, params: DynamicParams, stiffness: MeshStiffness,
                 speed: SpeedProfile, torque_nm: float):
        _validate_common(pair, params, stiffness, speed, torque_nm, "")
        self.pair, self.params, self.stiffness, self.speed = pair, params, stiffness, speed
        self.torque_nm = float(torque_nm)
        self.M = mass_matrix(params)
        self.minv = 1.0 / np.diag(self.M)
        self.P = mesh_vector(pair)
        self.PP = np.outer(self.P, self.P)
        self.Ks = stiffness_matrix(params, pair, 0.0)
        self.Cs = damping_matrix(params, pair, 0.0)
        self.mu = params.mesh_damping_s
        self.f_static = _static_load(pair, self.torque_nm)
        self.g = _inertial_forcing(params, pair)

    def k_t(self, t):
        return self.stiffness.at(self.speed.angle_rad(t))

    def forces(self, t, x):
        """f - C q' - K q (N, N m) for a state x (12,) or states x (12, n) at times t."""
        x = np.asarray(x, dtype=float)
        q, v = x[:6], x[6:]
        if np.ndim(t) == 0:
            k = float(self.k_t(t))
            al = float(self.speed.accel_rad_s2(t))
            w = k * (self.P @ q + self.mu * (self.P @ v))
            return self.f_static + self.g * al - self.Ks @ q - self.Cs @ v - self.P * w
        t = np.asarray(t, dtype=float)
        k = self.k_t(t)
        al = self.speed.accel_rad_s2(t)
        w = k * (self.P @ q + self.mu * (self.P @ v))
        return (self.f_static[:, None] + np.multiply.outer(self.g, al)
                - self.Ks @ q - self.Cs @ v - np.multiply.outer(self.P, w))

    def rhs(self, t, x):
        a = self.forces(t, x) * (self.minv if np.ndim(t) == 0 else self.minv[:, None])
        return np.concatenate([x[6:], a])

    def jac(self, t, x=None):
        k = float(self.k_t(t))
        K = self.Ks + k * self.PP
        C = self.Cs + self.mu * k * self.PP
        J = np.zeros((12, 12))
        J[:6, 6:] = np.eye(6)
        J[6:, :6] = -self.minv[:, None] * K
        J[6:, 6:] = -self.minv[:, None] * C
        return J

    def pinion_accel(self, t, x):
        """y1'' (m/s^2) from the first equation of motion."""
        return self.forces(t, x)[0] / self.params.m1_kg

    def initial_state(self) -> np.ndarray:
        k0 = float(self.k_t(0.0))
        q0 = static_deflection(self.params, self.pair, k0, self.torque_nm,
                               float(self.speed.accel_rad_s2(0.0)))
        return np.concatenate([q0, np.zeros(6)])


def first_order_rhs(t, x, model: LinearGearModel):
    """dx/dt for ``solve_ivp(first_order_rhs, ..., args=(model,))``."""
    return model.rhs(t, x)


def first_order_jac(t, x, model: LinearGearModel):
    """Jacobian d(dx/dt)/dx (12x12), for implicit solve_ivp methods."""
    return model.jac(t, x)


class ContactGearModel(LinearGearModel):
    """The deviation equations with per-pair one-sided contacts and composite errors (numpy).

    As :class:`LinearGearModel` with the mesh term ``P (k_t delta + c_t delta')`` replaced by
    ``P w``, ``w = sum_i [k_i (delta - e_i) + mu k_i (delta' - e_i')] 1(delta > e_i)``
    (Kahraman & Singh 1990; physics notes, "Gear error excitation"), ``e_i' = de_i/dphi
    omega(t)``. ``active`` (a boolean (n_slots,) array) fixes which pairs touch; ``None``
    takes them from the state (``delta > e_i``). With the set fixed the equations are linear
    and smooth between table grid angles, which is how :func:`solve_reference` integrates
    them: from one contact change (a root of ``delta - e_i``) to the next.
    """

    def __init__(self, pair: GearPair, params: DynamicParams, excitation: MeshExcitation,
                 speed: SpeedProfile, torque_nm: float):
        super().__init__(pair, params, excitation, speed, torque_nm)
        self.n_slots = excitation.n_slots
        self._cells = _excitation_cells(excitation)
        _no_gap(float(self._cells[0].sum(axis=1).min()), "")
        self._period = float(excitation.period_rad)
        self._last = (None, None)  # the rhs and every event function ask at the same t

    def pair_state(self, t):
        """(k, e, e') of every slot at time(s) t, each ``shape(t) + (n_slots,)``."""
        scalar = np.ndim(t) == 0
        if scalar and self._last[0] == t:
            return self._last[1]
        k, e, slope = _cells_at(self._cells, self._period, self.speed.angle_rad(t))
        out = k, e, slope * np.asarray(self.speed.speed_rad_s(t), dtype=float)[..., None]
        if scalar:
            self._last = (t, out)
        return out

    def k_t(self, t):
        """Total mesh stiffness sum_i k_i (the TVMS, whether or not each pair touches)."""
        return self.pair_state(t)[0].sum(axis=-1)

    def mesh_force(self, t, x, active=None):
        """w (N) for a state x (12,) at t, or states x (12, n) at times t (n,)."""
        x = np.asarray(x, dtype=float)
        d = self.P @ x[:6]
        dd = self.P @ x[6:]
        k, e, ed = self.pair_state(t)
        if np.ndim(t) != 0:
            d, dd = d[:, None], dd[:, None]
        on = (d > e) if active is None else np.asarray(active, dtype=bool)
        return np.sum(np.where(on, k * ((d - e) + self.mu * (dd - ed)), 0.0), axis=-1)

    def pairs_in_contact(self, t, x):
        """Number of pairs with k_i > 0 and delta > e_i."""
        k, e, _ = self.pair_state(t)
        d = self.P @ np.asarray(x, dtype=float)[:6]
        if np.ndim(t) != 0:
            d = d[:, None]
        return np.sum((k > 0) & (d > e), axis=-1)

    def forces(self, t, x, active=None):
        x = np.asarray(x, dtype=float)
        q, v = x[:6], x[6:]
        w = self.mesh_force(t, x, active)
        al = self.speed.accel_rad_s2(t)
        if np.ndim(t) == 0:
            return self.f_static + self.g * float(al) - self.Ks @ q - self.Cs @ v - self.P * w
        return (self.f_static[:, None] + np.multiply.outer(self.g, al)
                - self.Ks @ q - self.Cs @ v - np.multiply.outer(self.P, w))

    def rhs(self, t, x, active=None):
        return np.concatenate([x[6:], self.forces(t, x, active) * self.minv])

    def jac(self, t, x, active=None):
        k, e, _ = self.pair_state(t)
        on = (self.P @ x[:6] > e) if active is None else np.asarray(active, dtype=bool)
        ka = float(np.sum(k[on]))
        J = np.zeros((12, 12))
        J[:6, 6:] = np.eye(6)
        J[6:, :6] = -self.minv[:, None] * (self.Ks + ka * self.PP)
        J[6:, 6:] = -self.minv[:, None] * (self.Cs + self.mu * ka * self.PP)
        return J

    def pinion_accel(self, t, x, active=None):
        return self.forces(t, x, active)[0] / self.params.m1_kg

    def initial_state(self) -> np.ndarray:
        k, e, _ = self.pair_state(0.0)
        q0 = static_deflection_with_errors(self.params, self.pair, k, e, self.torque_nm,
                                           float(self.speed.accel_rad_s2(0.0)))
        return np.concatenate([q0, np.zeros(6)])


# =============================================================================
# Results
# =============================================================================


@dataclass(frozen=True)
class DynamicsResult:
    """One simulated recording. ``q``/``qdot`` are the deviation from the nominal
    rigid-body rotation (``q_total = r phi + q``), DOF order :data:`DOF_NAMES`.

    ``mesh_stiffness_n_per_m`` is the table's total stiffness (for a :class:`MeshExcitation`
    the sum over slots, touching or not). With a :class:`MeshExcitation` the contact is also
    returned: ``mesh_force_n`` (the mesh force w along the line of action, N) and
    ``pairs_in_contact`` (pairs with k_i > 0 and delta > e_i; 0 = the teeth have separated).
    Both are ``None`` for a :class:`MeshStiffness` (always in contact).
    """

    time_s: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    pinion_accel_m_s2: np.ndarray
    pinion_angle_rad: np.ndarray
    mesh_stiffness_n_per_m: np.ndarray
    method: str
    step_s: float
    pair: GearPair = field(repr=False, compare=False, default=None)
    mesh_force_n: np.ndarray | None = None
    pairs_in_contact: np.ndarray | None = None

    @property
    def mesh_deflection_m(self) -> np.ndarray:
        """delta = P^T q: dynamic transmission error along the line of action (m)."""
        return self.q @ mesh_vector(self.pair)

    @property
    def sample_rate_hz(self) -> float:
        return 1.0 / float(self.time_s[1] - self.time_s[0])


@dataclass(frozen=True)
class DynamicsBatchResult:
    """A batch of recordings on one time grid; arrays are (batch, n_time).

    ``mesh_force_n`` and ``pairs_in_contact``: as in :class:`DynamicsResult` (with
    ``store_extras`` and a :class:`MeshExcitation`; ``None`` otherwise; ``mesh_force_n``
    alone with ``store_force``).
    """

    time_s: np.ndarray
    pinion_accel_m_s2: np.ndarray
    pinion_angle_rad: np.ndarray | None
    mesh_stiffness_n_per_m: np.ndarray | None
    mesh_deflection_m: np.ndarray | None
    method: str
    step_s: float
    q: np.ndarray | None = None
    qdot: np.ndarray | None = None
    mesh_force_n: np.ndarray | None = None
    pairs_in_contact: np.ndarray | None = None

    @property
    def batch_size(self) -> int:
        return self.pinion_accel_m_s2.shape[0]


# =============================================================================
# Compiled kernels
# =============================================================================

# parameter vector layout (per batch item)
_M1, _M2, _J1, _J2, _JM, _JL, _K1, _K2, _C1, _C2, _KP, _KG, _CP, _CG, _MU, _R1, _R2 = range(17)
_T, _TL, _G = 17, 18, 19  # g occupies 19..24
_NPAR = 25
_BLOCK = 512  # steps per block of precomputed phi, phi'' and k_t (compiled solvers)
_SLOTS = 4  # tooth-pair slots of the compiled contact force (unrolled): contact ratio < 3


def _pack_params(params: DynamicParams, pair: GearPair, torque_nm: float) -> np.ndarray:
    p = params
    r1, r2 = _radii(pair)
    out = np.empty(_NPAR)
    out[:17] = [p.m1_kg, p.m2_kg, p.j1_kg_m2, p.j2_kg_m2, p.jm_kg_m2, p.jl_kg_m2,
                p.kb1_n_per_m, p.kb2_n_per_m, p.cb1_n_s_per_m, p.cb2_n_s_per_m,
                p.kp_n_m_per_rad, p.kg_n_m_per_rad, p.cp_n_m_s_per_rad, p.cg_n_m_s_per_rad,
                p.mesh_damping_s, r1, r2]
    out[_T] = torque_nm
    out[_TL] = torque_nm * r2 / r1
    out[_G:_G + 6] = _inertial_forcing(params, pair)
    return out


@njit(cache=True, inline="always")
def _kt(tab, off, n, per, inv_dphi, phi):
    """Periodic linear interpolation of the stiffness table (as MeshStiffness.at);
    ``inv_dphi = n / per`` is the inverse table spacing."""
    x = phi - per * math.floor(phi / per)
    u = x * inv_dphi
    i0 = int(u)
    frac = u - i0
    if i0 >= n:
        i0 -= n
    i1 = i0 + 1
    if i1 >= n:
        i1 -= n
    return tab[off + i0] * (1.0 - frac) + tab[off + i1] * frac


@njit(cache=True, inline="always")
def _forces(p, u, v, k, al, out):
    """out = F_static + g al - C(k) v - K(k) u (hand-expanded 6-DOF structure)."""
    r1 = p[_R1]
    r2 = p[_R2]
    w = k * ((u[0] - u[1] + r1 * u[2] - r2 * u[3])
             + p[_MU] * (v[0] - v[1] + r1 * v[2] - r2 * v[3]))
    tp = p[_KP] * (u[2] - u[4]) + p[_CP] * (v[2] - v[4])
    tg = p[_KG] * (u[3] - u[5]) + p[_CG] * (v[3] - v[5])
    out[0] = -p[_K1] * u[0] - p[_C1] * v[0] - w
    out[1] = -p[_K2] * u[1] - p[_C2] * v[1] + w
    out[2] = -tp - r1 * w + p[_G + 2] * al
    out[3] = -tg + r2 * w + p[_G + 3] * al
    out[4] = tp + p[_T] + p[_G + 4] * al
    out[5] = tg - p[_TL] + p[_G + 5] * al


@njit(cache=True, inline="always", fastmath={"contract"})
def _acc6(c, k, al, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """Accelerations M^-1 (F_static + g al - C(k) v - K(k) u), hand-expanded.

    ``c`` = (1/m1, 1/m2, 1/J1, 1/J2, 1/Jm, 1/JL, k1, k2, c1, c2, kp, kg, cp, cg, mu, R1, R2,
    T, TL, g2, g3, g4, g5): all scalars stay in registers.
    """
    r1 = c[15]
    r2 = c[16]
    w = k * ((u0 - u1 + r1 * u2 - r2 * u3) + c[14] * (v0 - v1 + r1 * v2 - r2 * v3))
    tp = c[10] * (u2 - u4) + c[12] * (v2 - v4)
    tg = c[11] * (u3 - u5) + c[13] * (v3 - v5)
    return ((-c[6] * u0 - c[8] * v0 - w) * c[0],
            (-c[7] * u1 - c[9] * v1 + w) * c[1],
            (-tp - r1 * w + c[19] * al) * c[2],
            (-tg + r2 * w + c[20] * al) * c[3],
            (tp + c[17] + c[21] * al) * c[4],
            (tg - c[18] + c[22] * al) * c[5])


@njit(cache=True)
def _fill_kt(tab, off, n, per, phibuf, kbuf, count):
    inv_dphi = n / per
    for j in range(count):
        kbuf[j] = _kt(tab, off, n, per, inv_dphi, phibuf[j])


@njit(cache=True, inline="always", fastmath={"contract"})
def _rk4_lstages(c, h, half, h6, k_h, k_n1, al_h, al_n1, a0, a1, a2, a3, a4, a5,
                 u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """Stages 2-4 of a classical RK4 step of the linear model and the new state, from the
    stage-1 accelerations ``a`` (at the step's start) and k_t and the nominal acceleration
    at its middle and end."""
    # stage 2 (velocities of stage s are w_s, accelerations b_s)
    w20 = v0 + half * a0
    w21 = v1 + half * a1
    w22 = v2 + half * a2
    w23 = v3 + half * a3
    w24 = v4 + half * a4
    w25 = v5 + half * a5
    b20, b21, b22, b23, b24, b25 = _acc6(
        c, k_h, al_h, u0 + half * v0, u1 + half * v1, u2 + half * v2, u3 + half * v3,
        u4 + half * v4, u5 + half * v5, w20, w21, w22, w23, w24, w25)
    # stage 3
    w30 = v0 + half * b20
    w31 = v1 + half * b21
    w32 = v2 + half * b22
    w33 = v3 + half * b23
    w34 = v4 + half * b24
    w35 = v5 + half * b25
    b30, b31, b32, b33, b34, b35 = _acc6(
        c, k_h, al_h, u0 + half * w20, u1 + half * w21, u2 + half * w22,
        u3 + half * w23, u4 + half * w24, u5 + half * w25, w30, w31, w32, w33, w34, w35)
    # stage 4
    w40 = v0 + h * b30
    w41 = v1 + h * b31
    w42 = v2 + h * b32
    w43 = v3 + h * b33
    w44 = v4 + h * b34
    w45 = v5 + h * b35
    b40, b41, b42, b43, b44, b45 = _acc6(
        c, k_n1, al_n1, u0 + h * w30, u1 + h * w31, u2 + h * w32, u3 + h * w33,
        u4 + h * w34, u5 + h * w35, w40, w41, w42, w43, w44, w45)
    return (u0 + h6 * (v0 + 2.0 * (w20 + w30) + w40),
            u1 + h6 * (v1 + 2.0 * (w21 + w31) + w41),
            u2 + h6 * (v2 + 2.0 * (w22 + w32) + w42),
            u3 + h6 * (v3 + 2.0 * (w23 + w33) + w43),
            u4 + h6 * (v4 + 2.0 * (w24 + w34) + w44),
            u5 + h6 * (v5 + 2.0 * (w25 + w35) + w45),
            v0 + h6 * (a0 + 2.0 * (b20 + b30) + b40),
            v1 + h6 * (a1 + 2.0 * (b21 + b31) + b41),
            v2 + h6 * (a2 + 2.0 * (b22 + b32) + b42),
            v3 + h6 * (a3 + 2.0 * (b23 + b33) + b43),
            v4 + h6 * (a4 + 2.0 * (b24 + b34) + b44),
            v5 + h6 * (a5 + 2.0 * (b25 + b35) + b45))


@njit(cache=True, inline="always", fastmath={"contract"})
def _rk4_lstep(c, h, half, h6, k_n, k_h, k_n1, al_n, al_h, al_n1,
               u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """One classical RK4 step of the linear model (:func:`_rk4_lstages` after stage 1)."""
    a0, a1, a2, a3, a4, a5 = _acc6(c, k_n, al_n, u0, u1, u2, u3, u4, u5,
                                   v0, v1, v2, v3, v4, v5)
    return _rk4_lstages(c, h, half, h6, k_h, k_n1, al_h, al_n1, a0, a1, a2, a3, a4, a5,
                        u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)


@njit(cache=True, inline="always", fastmath={"contract"})
def _rk4_substeps(nsub, c, tab, off, n, per, h, p0, ph, p1, l0, lh, l1,
                  u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """One RK4 step of the linear model taken as ``nsub`` steps of h / nsub, for a step
    that holds a jump of the TVMS table (a tooth pair entering or leaving the contact, one
    table cell wide). RK4 reads k_t at its stages only, so a jump inside a step acts as if
    it fell on a stage point: a timing error of up to h / 2 per jump, a spurious impulse at
    every engagement whose size depends on where the jump falls in the step. The sub-steps
    confine that to h / nsub. The nominal angle and acceleration inside the step are the
    parabolas through the step's three half-step values (:func:`_quad3`; errors O(h^3), far
    below a table cell)."""
    hs = h / nsub
    hh = 0.5 * hs
    hs6 = hs / 6.0
    inv_dphi = n / per
    for m in range(nsub):
        ta = m / nsub
        tm = (m + 0.5) / nsub
        tb_ = (m + 1.0) / nsub
        (u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5) = _rk4_lstep(
            c, hs, hh, hs6,
            _kt(tab, off, n, per, inv_dphi, _quad3(p0, ph, p1, ta)),
            _kt(tab, off, n, per, inv_dphi, _quad3(p0, ph, p1, tm)),
            _kt(tab, off, n, per, inv_dphi, _quad3(p0, ph, p1, tb_)),
            _quad3(l0, lh, l1, ta), _quad3(l0, lh, l1, tm), _quad3(l0, lh, l1, tb_),
            u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
    return u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5


@njit(cache=True, inline="always")
def _acc_coefficients(p):
    """The scalars :func:`_acc6` reads, from a packed parameter vector (see ``_acc6``)."""
    return (1.0 / p[0], 1.0 / p[1], 1.0 / p[2], 1.0 / p[3], 1.0 / p[4], 1.0 / p[5],
            p[_K1], p[_K2], p[_C1], p[_C2], p[_KP], p[_KG], p[_CP], p[_CG], p[_MU], p[_R1], p[_R2],
            p[_T], p[_TL], p[_G + 2], p[_G + 3], p[_G + 4], p[_G + 5])


@njit(cache=True, inline="always")
def _rk4_buffers(coef, half):
    """Speed-profile scratch and the phi, phi'' and k_t buffers at the 2 _BLOCK + 1 half
    steps of a block of steps, for the linear RK4 kernels."""
    nc = int(coef[6])
    cs = np.empty(nc)
    sn = np.empty(nc)
    wk, sf0, sfe = profile_workspace(coef, half)
    phib = np.empty(2 * _BLOCK + 1)
    alb = np.empty(2 * _BLOCK + 1)
    kb = np.empty(2 * _BLOCK + 1)
    return cs, sn, wk, sf0, sfe, phib, alb, kb


@njit(cache=True, inline="always")
def _fill_rk4_block(coef, tab, off, n, per, s0, n_steps, h, half, cs, sn, wk, sf0, sfe, phib,
                    alb, kb):
    """phi, phi'' and k_t at the half steps of the block of steps from step s0; returns the
    number of steps taken in the block."""
    nblk = min(_BLOCK, n_steps - s0)
    cnt = 2 * nblk + 1
    profile_fill(coef, s0 * h, half, cnt, cs, sn, wk, sf0, sfe, phib, alb)
    _fill_kt(tab, off, n, per, phib, kb, cnt)
    return nblk


@njit(cache=True, inline="always")
def _write_state(qs, vs, o, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    qs[o, 0] = u0
    qs[o, 1] = u1
    qs[o, 2] = u2
    qs[o, 3] = u3
    qs[o, 4] = u4
    qs[o, 5] = u5
    vs[o, 0] = v0
    vs[o, 1] = v1
    vs[o, 2] = v2
    vs[o, 3] = v3
    vs[o, 4] = v4
    vs[o, 5] = v5


@njit(cache=True, fastmath={"contract"})
def _rk4_one(p, tab, off, n, per, coef, h, n_steps, every, nsub, kjump, q0, acc, phis, ks, dfl,
             qs, vs, extras, state):
    """Classical RK4 of the linear model, one recording.

    ``nsub`` > 1, for a recording whose TVMS jumps are not resolved by the step (the table's
    jumps are crossed in less than :data:`RK4_RAMP_STEPS` steps,
    :func:`rk4_jump_substeps`): a step over which k_t changes by more than ``kjump`` between
    half steps is retaken as ``nsub`` sub-steps (:func:`_rk4_substeps`), and y1'' is output
    as its mean weighted by the hat of half-width h around t_n,
    ``(y1(t_n + h) - 2 y1(t_n) + y1(t_n - h)) / h^2``, instead of its value at t_n: y1''
    itself jumps at each engagement, and a jump sampled at a point is placed on the sample
    grid (a timing error of up to h per jump, aliased into the band when the sensor
    decimates: at 1800 rpm on the 32/80 pair this dominated the recording). The hat (a
    linear B-spline pre-filter, sinc^2(f h): -0.03 dB at 5 kHz at the default step) turns
    each jump into a smooth ramp two steps wide whose samples move continuously with the
    jump's time; a box of width 2h (the velocity difference) left 3-5 kHz 30 dB less
    accurate. The first and last samples are one-sided boxes. ``nsub`` 1: point samples and plain
    steps, as before (bit for bit)."""
    c = _acc_coefficients(p)
    r1 = p[_R1]
    r2 = p[_R2]
    u0, u1, u2, u3, u4, u5 = q0[0], q0[1], q0[2], q0[3], q0[4], q0[5]
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0
    half = 0.5 * h
    h6 = h / 6.0
    cs, sn, wk, sf0, sfe, phib, alb, kb = _rk4_buffers(coef, half)
    fine = nsub > 1
    u_prev = u0  # y1 and y1' one step back (the hat output)
    v_prev = 0.0
    o = 0
    next_out = 0
    for s0 in range(0, n_steps + 1, _BLOCK):
        nblk = _fill_rk4_block(coef, tab, off, n, per, s0, n_steps, h, half, cs, sn, wk, sf0,
                               sfe, phib, alb, kb)
        for i in range(nblk + 1):
            step = s0 + i
            if i == nblk and step != n_steps:
                break  # the next block starts with this step
            k_n = kb[2 * i]
            al_n = alb[2 * i]
            # stage 1 at t_n; its y1'' is the point output at t_n
            a0, a1, a2, a3, a4, a5 = _acc6(c, k_n, al_n, u0, u1, u2, u3, u4, u5,
                                           v0, v1, v2, v3, v4, v5)
            out_now = step == next_out
            if out_now:
                if not fine:
                    acc[o] = a0
                elif step == n_steps:  # the last sample: the mean over the last step
                    acc[o] = (v0 - v_prev) / h
                if extras:
                    phis[o] = phib[2 * i]
                    ks[o] = k_n
                    dfl[o] = u0 - u1 + r1 * u2 - r2 * u3
                if state:
                    _write_state(qs, vs, o, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
                if not fine:
                    o += 1
                next_out += every
            if step == n_steps:
                return
            k_h = kb[2 * i + 1]
            al_h = alb[2 * i + 1]
            k_n1 = kb[2 * i + 2]
            al_n1 = alb[2 * i + 2]
            u_back = u0
            v_back = v0
            if fine and (abs(k_h - k_n) > kjump or abs(k_n1 - k_h) > kjump):
                # a table jump inside this step: retaken as nsub sub-steps
                (u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5) = _rk4_substeps(
                    nsub, c, tab, off, n, per, h, phib[2 * i], phib[2 * i + 1], phib[2 * i + 2],
                    al_n, al_h, al_n1, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
            else:
                (u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5) = _rk4_lstages(
                    c, h, half, h6, k_h, k_n1, al_h, al_n1, a0, a1, a2, a3, a4, a5,
                    u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
            if fine:
                if out_now:  # y1'' weighted by the hat of half-width h around t_n
                    acc[o] = (u0 - 2.0 * u_back + u_prev) / (h * h) if step > 0 \
                        else (v0 - v_back) / h
                    o += 1
                u_prev = u_back
                v_prev = v_back


@njit(cache=True, parallel=True)
def _rk4_batch(par, tabs, offs, lens, pers, coefs, h, n_steps, every, nsubs, kjumps, q0s, acc,
               phis, ks, dfl, qs, vs, extras, state):
    for b in prange(par.shape[0]):
        _rk4_one(par[b], tabs, offs[b], lens[b], pers[b], coefs[b], h, n_steps, every, nsubs[b],
                 kjumps[b], q0s[b], acc[b], phis[b], ks[b], dfl[b], qs[b], vs[b], extras, state)


@njit(cache=True)
def _galpha_one(p, tab, off, n, per, coef, h, n_steps, every, q0, s0inv, wv, pw, am, af, gam,
                bet, acc, phis, ks, dfl, qs, vs, extras, state):
    """Chung-Hulbert generalized-alpha with force (residual) interpolation:

    (1-am) M a1 + am M a0 = (1-af) R(t1, u1, v1) + af R(t0, u0, v0),   R = f - C v - K u
    u1 = u0 + h v0 + h^2 ((1/2 - bet) a0 + bet a1),   v1 = v0 + h ((1-gam) a0 + gam a1)
    The 6x6 matrix (1-am) M + (1-af)(gam h C1 + bet h^2 K1) = S0 + s(k1) P P^T is
    inverted by Sherman-Morrison with S0^-1, w = S0^-1 P and pw = P^T S0^-1 P given.
    """
    m = np.empty(6)
    for i in range(6):
        m[i] = p[i]
    r1 = p[_R1]
    r2 = p[_R2]
    P = np.array([1.0, -1.0, r1, -r2, 0.0, 0.0])
    u = q0.copy()
    v = np.zeros(6)
    a = np.empty(6)
    res = np.empty(6)
    ut = np.empty(6)
    vt = np.empty(6)
    rhs = np.empty(6)
    z = np.empty(6)
    ft = np.empty(6)
    nc = int(coef[6])
    cs = np.empty(nc)
    sn = np.empty(nc)
    wk, sf0, sfe = profile_workspace(coef, h)
    phib = np.empty(_BLOCK + 1)
    alb = np.empty(_BLOCK + 1)
    kb = np.empty(_BLOCK + 1)
    coef_s = (1.0 - af) * (gam * h * p[_MU] + bet * h * h)
    o = 0
    next_out = 0
    for s0 in range(0, n_steps + 1, _BLOCK):
        nblk = min(_BLOCK, n_steps - s0)
        profile_fill(coef, s0 * h, h, nblk + 1, cs, sn, wk, sf0, sfe, phib, alb)
        _fill_kt(tab, off, n, per, phib, kb, nblk + 1)
        if s0 == 0:
            _forces(p, u, v, kb[0], alb[0], res)
            for i in range(6):
                a[i] = res[i] / m[i]  # consistent initial acceleration
        for i in range(nblk + 1):
            step = s0 + i
            if i == nblk and step != n_steps:
                break
            if step == next_out:
                acc[o] = res[0] / m[0]  # y1'' from the equation of motion at t_n
                if extras:
                    phis[o] = phib[i]
                    ks[o] = kb[i]
                    dfl[o] = u[0] - u[1] + r1 * u[2] - r2 * u[3]
                if state:
                    for jj in range(6):
                        qs[o, jj] = u[jj]
                        vs[o, jj] = v[jj]
                o += 1
                next_out += every
            if step == n_steps:
                return
            k = kb[i + 1]
            al = alb[i + 1]
            for jj in range(6):
                ut[jj] = u[jj] + h * v[jj] + h * h * (0.5 - bet) * a[jj]
                vt[jj] = v[jj] + h * (1.0 - gam) * a[jj]
            _forces(p, ut, vt, k, al, ft)
            for jj in range(6):
                rhs[jj] = (1.0 - af) * ft[jj] + af * res[jj] - am * m[jj] * a[jj]
            # Sherman-Morrison solve of (S0 + s(k) P P^T) a = rhs
            pz = 0.0
            for ii in range(6):
                acc_i = 0.0
                for jj in range(6):
                    acc_i += s0inv[ii, jj] * rhs[jj]
                z[ii] = acc_i
                pz += P[ii] * acc_i
            sk = coef_s * k
            corr = sk * pz / (1.0 + sk * pw)
            for jj in range(6):
                a[jj] = z[jj] - corr * wv[jj]
            for jj in range(6):
                u[jj] = ut[jj] + bet * h * h * a[jj]
                v[jj] = vt[jj] + gam * h * a[jj]
            _forces(p, u, v, k, al, res)


@njit(cache=True, parallel=True)
def _galpha_batch(par, tabs, offs, lens, pers, coefs, h, n_steps, every, q0s, s0invs, wvs, pws,
                  am, af, gam, bet, acc, phis, ks, dfl, qs, vs, extras, state):
    for b in prange(par.shape[0]):
        _galpha_one(par[b], tabs, offs[b], lens[b], pers[b], coefs[b], h, n_steps, every, q0s[b],
                    s0invs[b], wvs[b], pws[b], am, af, gam, bet, acc[b], phis[b], ks[b], dfl[b],
                    qs[b], vs[b], extras, state)


# ------------------------------------------------------------------ gear errors, one-sided contact
# The MeshExcitation kernels are separate functions, not flags of the ones above, so that
# the MeshStiffness path keeps its compiled code and its results bit for bit (dataset
# content hashes). The mesh force at a deflection delta is
# w = k_A (delta + mu delta') - sum_A k_i (e_i + mu e_i')  over the set A of slots with
# delta > e_i. Generalized-alpha precomputes every slot's k_i, e_i and k_i (e_i + mu e_i')
# at each step (:func:`_fill_exc`); RK4 only the sums over slots (:func:`_fill_sums`).


@njit(cache=True)
def _fill_exc(k0t, dkt, e0t, det, off, n, per, mu, phib, omb, cnt, tb):
    """Slot tables at the angles ``phib`` (speeds ``omb``), as :func:`excitation_at`: row j
    of ``tb`` holds k_i, then e_i, then k_i (e_i + mu e_i') for the ``_SLOTS`` slots (the
    tables are padded to ``_SLOTS`` columns with empty slots, k = 0)."""
    inv_dphi = n / per
    for j in range(cnt):
        phi = phib[j]
        u = (phi - per * math.floor(phi / per)) * inv_dphi
        i0 = int(u)
        frac = u - i0
        if i0 >= n:
            i0 -= n
        row = off + i0
        mo = mu * inv_dphi * omb[j]  # mu de/dt = mu (de/dphi) omega, de/dphi = de_cell n/per
        for s in range(_SLOTS):  # fixed trip count: unrolled, vectorised over the slots
            k = k0t[row, s] + dkt[row, s] * frac
            de = det[row, s]
            e = e0t[row, s] + de * frac
            tb[j, s] = k
            tb[j, _SLOTS + s] = e
            tb[j, 2 * _SLOTS + s] = k * (e + mo * de)


# RK4 keeps per cell only the sums over slots (one 64-byte row per cell), so that its common
# case -- every pair in the zone touching -- costs one comparison and the linear model's
# force: per cell i, with k_s = k0_s + dk_s f and e_s = e0_s + de_s f over the cell (f in
# [0, 1)), and the error rate term mu e_s' = mo de_s (mo = mu omega n / per):
#   K(f)  = sum k_s                       = K0 + dK f
#   KE(f) = sum k_s (e_s + mo de_s)       = A + f (B + C f) + mo (D + C f)
#   EMAX  = max e_s over the cell's ends, of the slots with k > 0 at either end
#   EMIN  = min e_s over the cell's ends of the corner-contact slots (MeshExcitation.
#           pair_on_path False at either end; inf if none): they are left out of the sums
# EMAX < delta < EMIN means every pair on its path touches and no corner pair does (exactly
# the set the per-slot law selects: slots with k = 0 over the whole cell add nothing either
# way); otherwise the per-slot tables decide (:func:`_slot_force`; the step logic is in
# :func:`_rk4x_one`). Without corner slots the sums and EMAX are as before bit for bit.
#   JUMP  = sum k_s |de_s(i) - de_s(i-1)| at the cell's first point: times mo, the jump of
#           the damping force where the error's slope changes (a sharp error step); over
#           the slots on their path (JUMP sets EMAX = inf) and over the corner slots (JUMPC,
#           which only a per-slot step, where a corner pair may touch, adds for its sub-steps)
_CK0, _CDK, _CA, _CB, _CC, _CD, _CEMAX, _CJUMP, _CEMIN, _CJUMPC = range(10)
_NCELL = 10  # row length of the cell-sum table (80 bytes: all a step reads of the tables)


@njit(cache=True)
def _fill_cell_sums(k0, dk, e0, de, corner, out):
    """Per-cell sums of :func:`_rk4x_one` from the (n, n_slots) cell tables into ``out``
    (n, _NCELL); ``corner`` (n, n_slots) is True where the slot holds corner contact at
    either end of the cell."""
    n, ns = corner.shape
    for i in range(n):
        kk = 0.0
        dkk = 0.0
        a = 0.0
        b = 0.0
        c = 0.0
        d = 0.0
        emax = -math.inf
        emin = math.inf
        for s in range(ns):
            if corner[i, s]:
                emin = min(emin, e0[i, s], e0[i, s] + de[i, s])
                continue
            kk += k0[i, s]
            dkk += dk[i, s]
            a += k0[i, s] * e0[i, s]
            b += k0[i, s] * de[i, s] + dk[i, s] * e0[i, s]
            c += dk[i, s] * de[i, s]
            d += k0[i, s] * de[i, s]
            if k0[i, s] > 0.0 or k0[i, s] + dk[i, s] > 0.0:
                emax = max(emax, e0[i, s], e0[i, s] + de[i, s])
        out[i, _CK0] = kk
        out[i, _CDK] = dkk
        out[i, _CA] = a
        out[i, _CB] = b
        out[i, _CC] = c
        out[i, _CD] = d
        out[i, _CEMAX] = emax
        out[i, _CEMIN] = emin
        jump = 0.0  # of the error slopes at the cell's first point, weighted by the stiffness
        jumpc = 0.0  # the same of the corner slots (their gap is quadratic: slopes change)
        ip = i - 1 if i > 0 else n - 1
        for s in range(ns):
            if corner[i, s]:
                jumpc += k0[i, s] * abs(de[i, s] - de[ip, s])
            else:
                jump += k0[i, s] * abs(de[i, s] - de[ip, s])
        out[i, _CJUMP] = jump
        out[i, _CJUMPC] = jumpc


@njit(cache=True, fastmath={"contract"})
def _fill_sums(ct, off, n, per, mu, thr, phib, omb, cnt, kb, keb, emb, enb):
    """K, KE, EMAX and EMIN (see ``_NCELL``) at the angles ``phib`` (speeds ``omb``); EMAX =
    inf in a cell whose first point carries a jump of the force (the damping term's, where
    the error's slope jumps) above ``thr``: the steps there take the per-slot law."""
    inv_dphi = n / per
    mi = mu * inv_dphi
    for j in range(cnt):
        phi = phib[j]
        u = (phi - per * math.floor(phi / per)) * inv_dphi
        i0 = int(u)
        f = u - i0
        if i0 >= n:
            i0 -= n
        r = off + i0
        if r < 0:  # a table window (off = -its first row) that wraps round the period
            r += n
        mo = mi * omb[j]
        cf = ct[r, _CC] * f
        kb[j] = ct[r, _CK0] + ct[r, _CDK] * f
        keb[j] = ct[r, _CA] + f * (ct[r, _CB] + cf) + mo * (ct[r, _CD] + cf)
        emb[j] = ct[r, _CEMAX] if mo * ct[r, _CJUMP] <= thr else math.inf
        enb[j] = ct[r, _CEMIN]


@njit(cache=True, inline="always")
def _slot_row(off, n, per, phi):
    """(table row, fraction of the cell) at pinion angle phi, as :func:`_fill_exc`; ``off``
    <= 0 is minus the first row of a table window (:func:`_table_window`)."""
    u = (phi - per * math.floor(phi / per)) * (n / per)
    i0 = int(u)
    f = u - i0
    if i0 >= n:
        i0 -= n
    r = off + i0
    if r < 0:
        r += n
    return r, f


@njit(cache=True, inline="always")
def _slot_force(k0t, dkt, e0t, det, r, f, mo, mu, d, dd):
    """``(w, touching)``: mesh force w at deflection d, rate dd, from the per-slot tables at
    row r, fraction f (``mo = mu omega n / per``) -- the law of :func:`_contact_force`,
    branch-free over the slots, evaluated in place (the RK4 path's rare case) -- and the
    set of pairs touching (k > 0, d > e) as a bit mask."""
    ka = 0.0
    kea = 0.0
    mask = 0
    for s in range(k0t.shape[1]):
        k = k0t[r, s] + dkt[r, s] * f
        de = det[r, s]
        e = e0t[r, s] + de * f
        on = d > e
        ka += k if on else 0.0
        kea += k * (e + mo * de) if on else 0.0
        mask |= (1 << s) if on and k > 0.0 else 0
    return ka * (d + mu * dd) - kea, mask


@njit(cache=True, inline="always")
def _slots_touching(k0t, dkt, e0t, det, r, f, d):
    """Number of pairs touching at deflection d (table row r, fraction f): k > 0, d > e."""
    cnt = 0
    for s in range(k0t.shape[1]):
        if k0t[r, s] + dkt[r, s] * f > 0.0 and d > e0t[r, s] + det[r, s] * f:
            cnt += 1
    return cnt


@njit(cache=True, inline="always")
def _rk4x_force(law, j, row, d, dd, mu, sums, tabs):
    """``(w, touching mask)`` of an RK4 stage: law 0 at half step j assumes every pair in
    contact touches (valid when d > EMAX, which the caller checks; no mask), law 1 is the
    per-slot law at ``row = (table row, fraction, mo)``. ``law`` is a literal at each call
    site, so the branch folds away."""
    if law == 0:
        kb, keb = sums[0], sums[1]
        return kb[j] * (d + mu * dd) - keb[j], 0
    k0t, dkt, e0t, det = tabs
    r, f, mo = row
    return _slot_force(k0t, dkt, e0t, det, r, f, mo, mu, d, dd)


@njit(cache=True, inline="always")
def _rows3(off, n, per, mu, phib, omb, jn):
    """Per-slot law arguments ``(row, fraction, mo)`` at half steps jn, jn + 1, jn + 2."""
    mi = mu * (n / per)
    rn, fn = _slot_row(off, n, per, phib[jn])
    rh, fh = _slot_row(off, n, per, phib[jn + 1])
    r1, f1 = _slot_row(off, n, per, phib[jn + 2])
    return (rn, fn, mi * omb[jn]), (rh, fh, mi * omb[jn + 1]), (r1, f1, mi * omb[jn + 2])


@njit(cache=True, inline="always", fastmath={"contract"})
def _rk4x_step(law, c, mu, h, half, h6, js, als, rows, sums, tabs,
               u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """One RK4 step with the force law ``law`` (:func:`_rk4x_force`): ``js`` the half-step
    indices (for law 0 and the EMAX test) and ``als`` the nominal accelerations at the
    step's start, middle and end, ``rows`` the per-slot law's arguments there (law 1);
    ``sums`` = (kb, keb, emb), ``tabs`` = (k0t, dkt, e0t, det). (Grouped: CPython passes
    more than 30 arguments as *args, which numba cannot inline.)

    Returns the stage-1 acceleration and force, whether any stage's deflection was at or
    below EMAX (some pair may be open: law 0 does not hold there), whether the set of
    touching pairs differs between the stages or at the step's end (law 1 only), and the
    new state."""
    r1 = c[15]
    r2 = c[16]
    jn, jh, j1 = js
    emb = sums[2]
    enb = sums[3]
    # stage 1
    d = u0 - u1 + r1 * u2 - r2 * u3
    wn, m1 = _rk4x_force(law, jn, rows[0], d, v0 - v1 + r1 * v2 - r2 * v3, mu, sums, tabs)
    low = (d <= emb[jn]) | (d >= enb[jn])
    a0, a1, a2, a3, a4, a5 = _acc6w(c, wn, als[0], u0, u1, u2, u3, u4, u5,
                                    v0, v1, v2, v3, v4, v5)
    # stage 2
    w20 = v0 + half * a0
    w21 = v1 + half * a1
    w22 = v2 + half * a2
    w23 = v3 + half * a3
    w24 = v4 + half * a4
    w25 = v5 + half * a5
    x0 = u0 + half * v0
    x1 = u1 + half * v1
    x2 = u2 + half * v2
    x3 = u3 + half * v3
    d = x0 - x1 + r1 * x2 - r2 * x3
    w, m2 = _rk4x_force(law, jh, rows[1], d, w20 - w21 + r1 * w22 - r2 * w23, mu, sums, tabs)
    low = low | (d <= emb[jh]) | (d >= enb[jh])
    b20, b21, b22, b23, b24, b25 = _acc6w(c, w, als[1], x0, x1, x2, x3, u4 + half * v4,
                                          u5 + half * v5, w20, w21, w22, w23, w24, w25)
    # stage 3
    w30 = v0 + half * b20
    w31 = v1 + half * b21
    w32 = v2 + half * b22
    w33 = v3 + half * b23
    w34 = v4 + half * b24
    w35 = v5 + half * b25
    x0 = u0 + half * w20
    x1 = u1 + half * w21
    x2 = u2 + half * w22
    x3 = u3 + half * w23
    d = x0 - x1 + r1 * x2 - r2 * x3
    w, m3 = _rk4x_force(law, jh, rows[1], d, w30 - w31 + r1 * w32 - r2 * w33, mu, sums, tabs)
    low = low | (d <= emb[jh]) | (d >= enb[jh])
    b30, b31, b32, b33, b34, b35 = _acc6w(c, w, als[1], x0, x1, x2, x3, u4 + half * w24,
                                          u5 + half * w25, w30, w31, w32, w33, w34, w35)
    # stage 4
    w40 = v0 + h * b30
    w41 = v1 + h * b31
    w42 = v2 + h * b32
    w43 = v3 + h * b33
    w44 = v4 + h * b34
    w45 = v5 + h * b35
    x0 = u0 + h * w30
    x1 = u1 + h * w31
    x2 = u2 + h * w32
    x3 = u3 + h * w33
    d = x0 - x1 + r1 * x2 - r2 * x3
    w, m4 = _rk4x_force(law, j1, rows[2], d, w40 - w41 + r1 * w42 - r2 * w43, mu, sums, tabs)
    low = low | (d <= emb[j1]) | (d >= enb[j1])
    b40, b41, b42, b43, b44, b45 = _acc6w(c, w, als[2], x0, x1, x2, x3, u4 + h * w34,
                                          u5 + h * w35, w40, w41, w42, w43, w44, w45)
    n0 = u0 + h6 * (v0 + 2.0 * (w20 + w30) + w40)
    n1 = u1 + h6 * (v1 + 2.0 * (w21 + w31) + w41)
    n2 = u2 + h6 * (v2 + 2.0 * (w22 + w32) + w42)
    n3 = u3 + h6 * (v3 + 2.0 * (w23 + w33) + w43)
    changed = False
    if law == 1:
        k0t, dkt, e0t, det = tabs
        r, f, _ = rows[2]
        _, me = _slot_force(k0t, dkt, e0t, det, r, f, 0.0, 0.0,
                            n0 - n1 + r1 * n2 - r2 * n3, 0.0)
        changed = (m2 != m1) | (m3 != m1) | (m4 != m1) | (me != m1)
    return (a0, wn, low, changed, n0, n1, n2, n3,
            u4 + h6 * (v4 + 2.0 * (w24 + w34) + w44),
            u5 + h6 * (v5 + 2.0 * (w25 + w35) + w45),
            v0 + h6 * (a0 + 2.0 * (b20 + b30) + b40),
            v1 + h6 * (a1 + 2.0 * (b21 + b31) + b41),
            v2 + h6 * (a2 + 2.0 * (b22 + b32) + b42),
            v3 + h6 * (a3 + 2.0 * (b23 + b33) + b43),
            v4 + h6 * (a4 + 2.0 * (b24 + b34) + b44),
            v5 + h6 * (a5 + 2.0 * (b25 + b35) + b45))


@njit(cache=True, inline="always")
def _quad3(y0, yh, y1, t):
    """The parabola through (0, y0), (1/2, yh), (1, y1) at t."""
    return (2.0 * (t - 0.5) * (t - 1.0) * y0 - 4.0 * t * (t - 1.0) * yh
            + 2.0 * t * (t - 0.5) * y1)


@njit(cache=True, inline="always", fastmath={"contract"})
def _rk4x_substeps(nsub, c, mu, h, jn, bufs, sums, tabs, off, n, per,
                   u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """The RK4 step from half step jn again, as ``nsub`` steps of h / nsub with the
    per-slot law: for a step over which the set of touching pairs changes, where the
    damping part of the force jumps (RK4 is locally first order across it; the sub-steps
    confine that error to the one sub-step holding the change). The nominal angle, speed
    and acceleration inside the step are the parabolas through the step's three half-step
    values (errors O(h^3), far below a table cell)."""
    phib, omb, alb = bufs
    hs = h / nsub
    mi = mu * (n / per)
    p0, ph, p1 = phib[jn], phib[jn + 1], phib[jn + 2]
    o0, oh, o1 = omb[jn], omb[jn + 1], omb[jn + 2]
    l0, lh, l1 = alb[jn], alb[jn + 1], alb[jn + 2]
    js = (jn, jn + 1, jn + 2)
    for m in range(nsub):
        ta = m / nsub
        tm = (m + 0.5) / nsub
        tb_ = (m + 1.0) / nsub
        ra, fa = _slot_row(off, n, per, _quad3(p0, ph, p1, ta))
        rm, fm = _slot_row(off, n, per, _quad3(p0, ph, p1, tm))
        rb, fb = _slot_row(off, n, per, _quad3(p0, ph, p1, tb_))
        rows = ((ra, fa, mi * _quad3(o0, oh, o1, ta)), (rm, fm, mi * _quad3(o0, oh, o1, tm)),
                (rb, fb, mi * _quad3(o0, oh, o1, tb_)))
        als = (_quad3(l0, lh, l1, ta), _quad3(l0, lh, l1, tm), _quad3(l0, lh, l1, tb_))
        (_, _, _, _, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5) = _rk4x_step(
            1, c, mu, hs, 0.5 * hs, hs / 6.0, js, als, rows, sums, tabs,
            u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
    return u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5


@njit(cache=True, inline="always")
def _contact_force(j, d, dd, mu, tb):
    """Mesh force w at deflection d, rate dd, with the slots of row j (Eq. 22 per pair):
    ``w = k_A (d + mu dd) - sum_A k_i (e_i + mu e_i')`` over the slots with d > e_i.

    Unrolled over the ``_SLOTS`` slots and branch-free: which pairs touch is data that the
    branch predictor cannot learn (an empty slot's bridged error may sit anywhere).
    """
    s0 = 1.0 if d > tb[j, 4] else 0.0
    s1 = 1.0 if d > tb[j, 5] else 0.0
    s2 = 1.0 if d > tb[j, 6] else 0.0
    s3 = 1.0 if d > tb[j, 7] else 0.0
    ka = s0 * tb[j, 0] + s1 * tb[j, 1] + s2 * tb[j, 2] + s3 * tb[j, 3]
    kea = s0 * tb[j, 8] + s1 * tb[j, 9] + s2 * tb[j, 10] + s3 * tb[j, 11]
    return ka * (d + mu * dd) - kea


@njit(cache=True, inline="always")
def _row_sum(tb, j):
    return tb[j, 0] + tb[j, 1] + tb[j, 2] + tb[j, 3]


@njit(cache=True, inline="always")
def _pdot(P, x):
    return P[0] * x[0] + P[1] * x[1] + P[2] * x[2] + P[3] * x[3]


@njit(cache=True, inline="always")
def _pairs_touching(j, d, tb):
    cnt = 0
    for s in range(_SLOTS):
        if tb[j, s] > 0.0 and d > tb[j, _SLOTS + s]:
            cnt += 1
    return cnt


@njit(cache=True, inline="always", fastmath={"contract"})
def _acc6w(c, w, al, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5):
    """As :func:`_acc6` with the mesh force w given (the one-sided contact law)."""
    tp = c[10] * (u2 - u4) + c[12] * (v2 - v4)
    tg = c[11] * (u3 - u5) + c[13] * (v3 - v5)
    return ((-c[6] * u0 - c[8] * v0 - w) * c[0],
            (-c[7] * u1 - c[9] * v1 + w) * c[1],
            (-tp - c[15] * w + c[19] * al) * c[2],
            (-tg + c[16] * w + c[20] * al) * c[3],
            (tp + c[17] + c[21] * al) * c[4],
            (tg - c[18] + c[22] * al) * c[5])


#: RK4 with gear errors: a step over which the set of touching pairs changes is taken again
#: as this many sub-steps (1: never), see :func:`_rk4x_substeps`.
RK4_CONTACT_SUBSTEPS = 8
#: ... and so are the steps across a table point where the damping force jumps by more than
#: this fraction of the static mesh force (the error's slope changes there).
_JUMP_REL = 1e-3


@njit(cache=True, fastmath={"contract"})
def _rk4x_one(p, ct, k0t, dkt, e0t, det, off, n, per, coef, h, n_steps, every, nsub, fine,
              kjump, q0, acc, phis, ks, dfl, frc, ncon, qs, vs, extras, state, force):
    """:func:`_rk4_one` with the one-sided per-pair contact force: each stage evaluates the
    contact set from its own deflection (the force is continuous in delta; its damping part
    jumps where a pair opens or closes).

    Per half step only the cell sums ``ct`` (``_NCELL``) are interpolated: K, KE and EMAX. A
    step is taken with the force K (delta + mu delta') - KE in every stage (law 0: all pairs
    in contact touch); if some stage's deflection was at or below EMAX the step is taken
    again with the per-slot law (law 1), and so are the steps after it until one has every
    stage above EMAX. Both laws are the same force wherever law 0 is used, so the result is
    the per-slot law's; the hot loop holds no call and one well-predicted branch. A law-1
    step over which the set of touching pairs changes (between its stages or at its end) is
    retaken as ``nsub`` sub-steps (:func:`_rk4x_substeps`): RK4 is locally first order
    across the jump of the damping force, and the sub-steps confine that to h / nsub.

    ``fine`` (the stiffness tables' jumps are crossed in less than :data:`RK4_RAMP_STEPS`
    steps, as :func:`_rk4_one`): steps over which the slot sum K changes by more than
    ``kjump`` between half steps (a pair entering or leaving its path) are retaken as
    sub-steps too, and y1'' is output as its hat-weighted mean around t_n (the second
    difference of y1), not its value at t_n. Otherwise results are as before, bit for bit."""
    c = (1.0 / p[0], 1.0 / p[1], 1.0 / p[2], 1.0 / p[3], 1.0 / p[4], 1.0 / p[5],
         p[_K1], p[_K2], p[_C1], p[_C2], p[_KP], p[_KG], p[_CP], p[_CG], p[_MU], p[_R1], p[_R2],
         p[_T], p[_TL], p[_G + 2], p[_G + 3], p[_G + 4], p[_G + 5])
    r1 = p[_R1]
    r2 = p[_R2]
    mu = p[_MU]
    u0, u1, u2, u3, u4, u5 = q0[0], q0[1], q0[2], q0[3], q0[4], q0[5]
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0
    nc = int(coef[6])
    cs = np.empty(nc)
    sn = np.empty(nc)
    half = 0.5 * h
    h6 = h / 6.0
    wk, sf0, sfe = profile_workspace(coef, half)
    m2 = 2 * _BLOCK + 1
    phib = np.empty(m2)
    omb = np.empty(m2)
    alb = np.empty(m2)
    kb = np.empty(m2)
    keb = np.empty(m2)
    emb = np.empty(m2)
    enb = np.empty(m2)
    bufs = (phib, omb, alb)
    sums = (kb, keb, emb, enb)
    tabs = (k0t, dkt, e0t, det)
    no_rows = ((0, 0.0, 0.0), (0, 0.0, 0.0), (0, 0.0, 0.0))
    # force jumps at cell boundaries (error slope changes) that call for sub-steps: above
    # _JUMP_REL of the static mesh force T / R1
    thr = _JUMP_REL * p[_T] / r1
    o = 0
    next_out = 0
    slow = False
    nblk = 0
    u_prev = u0  # y1 and y1' one step back (fine output)
    v_prev = v0
    for s0 in range(0, n_steps, _BLOCK):
        nblk = min(_BLOCK, n_steps - s0)
        cnt = 2 * nblk + 1
        profile_fill_speed(coef, s0 * h, half, cnt, cs, sn, wk, sf0, sfe, phib, omb, alb)
        _fill_sums(ct, off, n, per, mu, thr, phib, omb, cnt, kb, keb, emb, enb)
        for i in range(nblk):
            jn = 2 * i
            js = (jn, jn + 1, jn + 2)
            als = (alb[jn], alb[jn + 1], alb[jn + 2])
            if not slow:
                (a0, w, slow, _, n0, n1, n2, n3, n4, n5, m0, m1, m2_, m3, m4, m5) = _rk4x_step(
                    0, c, mu, h, half, h6, js, als, no_rows, sums, tabs,
                    u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
                if fine and not slow and (abs(kb[jn + 1] - kb[jn]) > kjump
                                          or abs(kb[jn + 2] - kb[jn + 1]) > kjump):
                    (n0, n1, n2, n3, n4, n5, m0, m1, m2_, m3, m4, m5) = _rk4x_substeps(
                        nsub, c, mu, h, jn, bufs, sums, tabs, off, n, per,
                        u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
            if slow:
                rows = _rows3(off, n, per, mu, phib, omb, jn)
                (a0, w, slow, chg, n0, n1, n2, n3, n4, n5, m0, m1, m2_, m3, m4, m5) = _rk4x_step(
                    1, c, mu, h, half, h6, js, als, rows, sums, tabs,
                    u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
                re = rows[2][0]
                if nsub > 1 and (chg or (re != rows[0][0]
                                         and rows[2][2] * (ct[re, _CJUMP] + ct[re, _CJUMPC]) > thr)
                                 or (fine and (abs(kb[jn + 1] - kb[jn]) > kjump
                                               or abs(kb[jn + 2] - kb[jn + 1]) > kjump))):
                    (n0, n1, n2, n3, n4, n5, m0, m1, m2_, m3, m4, m5) = _rk4x_substeps(
                        nsub, c, mu, h, jn, bufs, sums, tabs, off, n, per,
                        u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
            if s0 + i == next_out:
                if not fine:
                    acc[o] = a0  # stage 1 at t_n: y1'' at t_n
                elif s0 + i > 0:  # y1'' weighted by the hat of half-width h around t_n
                    acc[o] = (n0 - 2.0 * u0 + u_prev) / (h * h)
                else:
                    acc[o] = (m0 - v0) / h
                if extras or state:
                    _rk4x_output(o, jn, w, phib, kb, k0t, dkt, e0t, det, off, n, per, r1, r2,
                                 u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5, phis, ks, dfl,
                                 frc, ncon, qs, vs, extras, state)
                elif force:
                    frc[o] = w
                o += 1
                next_out += every
            u_prev = u0
            v_prev = v0
            u0, u1, u2, u3, u4, u5 = n0, n1, n2, n3, n4, n5
            v0, v1, v2, v3, v4, v5 = m0, m1, m2_, m3, m4, m5
    # the last output, at n_steps: stage 1 there, with the per-slot law
    jn = 2 * nblk
    r, f = _slot_row(off, n, per, phib[jn])
    d = u0 - u1 + r1 * u2 - r2 * u3
    w, _ = _slot_force(k0t, dkt, e0t, det, r, f, mu * (n / per) * omb[jn], mu, d,
                       v0 - v1 + r1 * v2 - r2 * v3)
    a0, _, _, _, _, _ = _acc6w(c, w, alb[jn], u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)
    acc[o] = a0 if not fine else (v0 - v_prev) / h
    if extras or state:
        _rk4x_output(o, jn, w, phib, kb, k0t, dkt, e0t, det, off, n, per, r1, r2,
                     u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5, phis, ks, dfl,
                     frc, ncon, qs, vs, extras, state)
    elif force:
        frc[o] = w


@njit(cache=True)
def _rk4x_output(o, jn, w, phib, kb, k0t, dkt, e0t, det, off, n, per, r1, r2, u0, u1, u2, u3,
                 u4, u5, v0, v1, v2, v3, v4, v5, phis, ks, dfl, frc, ncon, qs, vs, extras, state):
    """Output sample o of :func:`_rk4x_one` besides y1'' (extras, state)."""
    if extras:
        d = u0 - u1 + r1 * u2 - r2 * u3
        r, f = _slot_row(off, n, per, phib[jn])
        phis[o] = phib[jn]
        ks[o] = kb[jn]
        dfl[o] = d
        frc[o] = w
        ncon[o] = _slots_touching(k0t, dkt, e0t, det, r, f, d)
    if state:
        _write_state(qs, vs, o, u0, u1, u2, u3, u4, u5, v0, v1, v2, v3, v4, v5)


@njit(cache=True)
def _fill_slot_tables(k, e, corner, ct, k0t, dkt, e0t, det):
    """The tables :func:`_rk4x_one` reads, of one recording, into the given arrays (views of
    a lane's workspace): the cell sums ``ct`` (n, _NCELL) and the four per-slot cell tables
    (n, n_slots), from its (n, n_slots) pair tables and corner-contact mask. The tables
    hold the recording's own slots, not ``_SLOTS`` padded ones: the per-slot law loops
    over them (3 for a contact ratio below 2), and padding cost a quarter of its work."""
    _fill_cells(k, e, k0t, dkt, e0t, det)
    _fill_cell_sums(k0t, dkt, e0t, det, corner, ct)


@njit(cache=True, parallel=True)
def _rk4x_batch(par, kf, ef, cf, foffs, lens, nss, first_rows, full_rows, pers, coefs, h,
                n_steps, every, nsub, nsubs, kjumps, q0s, acc, phis, ks, dfl, frc, ncon, qs, vs,
                extras, state, force, lanes):
    """:func:`_rk4x_one` over the batch. Recording b's pair tables are ``(lens[b], nss[b])``
    at ``foffs[b]`` of the flat ``kf``, ``ef`` (stiffness, error) and ``cf`` (corner mask).
    The batch runs in ``lanes`` lanes (one per thread), each taking every lanes-th recording
    and building that recording's cell tables itself (:func:`_fill_slot_tables`) into its
    own workspace, reused from recording to recording: in parallel and in the lane's cache. (One set for
    the whole batch, built serially beforehand, cost as much as a tenth of the batch, and a
    fresh set per recording spent most of its build in first-touch page faults: 6 of 8 ms
    for a 40,000-row window.) ``nsubs[b]`` > 1: recording b's stiffness jumps are not
    resolved by the step (:func:`rk4_jump_substeps`); its sub-steps are then the larger of
    ``nsub`` and ``nsubs[b]``, ``kjumps[b]`` the jump threshold. The ``lens[b]`` rows given
    may be a window of the table's ``full_rows[b]``, from row ``first_rows[b]``
    (:func:`_table_window`)."""
    B = par.shape[0]
    rmax = 0
    for b in range(B):
        rmax = max(rmax, lens[b])
    for lane in prange(lanes):
        ctw = np.empty((rmax, _NCELL))
        k0w = np.empty((rmax, _SLOTS))
        dkw = np.empty((rmax, _SLOTS))
        e0w = np.empty((rmax, _SLOTS))
        dew = np.empty((rmax, _SLOTS))
        for b in range(lane, B, lanes):
            n = lens[b]
            m = n * nss[b]
            o = foffs[b]
            ct = ctw[:n]  # (the per-slot tables: contiguous (n, n_slots) views)
            k0t = k0w.ravel()[:m].reshape((n, nss[b]))
            dkt = dkw.ravel()[:m].reshape((n, nss[b]))
            e0t = e0w.ravel()[:m].reshape((n, nss[b]))
            det = dew.ravel()[:m].reshape((n, nss[b]))
            _fill_slot_tables(kf[o:o + m].reshape((n, nss[b])), ef[o:o + m].reshape((n, nss[b])),
                              cf[o:o + m].reshape((n, nss[b])), ct, k0t, dkt, e0t, det)
            fine = nsubs[b] > 1
            _rk4x_one(par[b], ct, k0t, dkt, e0t, det, -first_rows[b], full_rows[b], pers[b],
                      coefs[b], h, n_steps, every, max(nsub, nsubs[b]) if fine else nsub, fine,
                      kjumps[b], q0s[b], acc[b], phis[b], ks[b], dfl[b], frc[b], ncon[b], qs[b],
                      vs[b], extras, state, force)


@njit(cache=True)
def _galpha_mesh_force(j, D, V, b, cc, mu, w_guess, tb, order):
    """Mesh force w1 at the end of a generalized-alpha step, with the contact set solved.

    The step's mesh deflection and rate are affine in w1 (rank-one mesh term, Sherman-
    Morrison): ``delta1 = D - b w1``, ``delta1' = V - cc w1`` (b, cc > 0). On a fixed set A
    of touching pairs the step equation is linear:
    ``w1 = (k_A (D + mu V) - sum_A k_i (e_i + mu e_i')) / (1 + k_A (b + mu cc))``.
    1. Predict A from ``delta = D - b w_guess`` (w_guess: last step's force), solve, and
       accept if the new delta1 gives the same set: exact when no contact changes.
    2. Otherwise scan the n_slots + 1 intervals between the sorted errors (A is the set of
       pairs below the interval): a root of the piecewise-linear step equation inside its
       interval, or, where the damping term's jump at a contact edge straddles the required
       force, the edge itself (delta1 = e_i, the Filippov value of the set-valued law). The
       equation's left side decreases from +inf to -inf in delta, so one such point always
       exists; if several, the one nearest the prediction is taken.
    """
    dp = D - b * w_guess
    ka = 0.0
    kea = 0.0
    for s in range(_SLOTS):
        if dp > tb[j, _SLOTS + s]:
            ka += tb[j, s]
            kea += tb[j, 2 * _SLOTS + s]
    w = (ka * (D + mu * V) - kea) / (1.0 + ka * (b + mu * cc))
    d1 = D - b * w
    same = True
    for s in range(_SLOTS):
        if tb[j, s] > 0.0 and (d1 > tb[j, _SLOTS + s]) != (dp > tb[j, _SLOTS + s]):
            same = False
    if same:
        return w
    m = 0
    for s in range(_SLOTS):
        if tb[j, s] > 0.0:
            order[m] = s
            m += 1
    for i in range(1, m):  # insertion sort by error (n_slots is small)
        s = order[i]
        jj = i - 1
        while jj >= 0 and tb[j, _SLOTS + order[jj]] > tb[j, _SLOTS + s]:
            order[jj + 1] = order[jj]
            jj -= 1
        order[jj + 1] = s
    best_w = 0.0
    best_dist = math.inf
    ka = 0.0
    kea = 0.0
    lo = -math.inf
    for i in range(m + 1):
        hi = tb[j, _SLOTS + order[i]] if i < m else math.inf
        wi = (ka * (D + mu * V) - kea) / (1.0 + ka * (b + mu * cc))
        di = D - b * wi
        if lo < di <= hi and abs(di - dp) < best_dist:
            best_w = wi
            best_dist = abs(di - dp)
        if i < m:
            s = order[i]
            ws = (D - hi) / b  # the force that puts delta1 on this pair's contact edge
            vs = V - cc * ws
            f_left = ka * (hi + mu * vs) - kea
            f_right = f_left + tb[j, s] * (hi + mu * vs) - tb[j, 2 * _SLOTS + s]
            if f_left <= ws <= f_right and abs(hi - dp) < best_dist:
                best_w = ws
                best_dist = abs(hi - dp)
            ka += tb[j, s]
            kea += tb[j, 2 * _SLOTS + s]
            lo = hi
    return best_w


@njit(cache=True)
def _galphax_one(p, k0t, dkt, e0t, det, off, n, per, coef, h, n_steps, every, q0, s0inv,
                 wv, pw, am, af, gam, bet, acc, phis, ks, dfl, frc, ncon, qs, vs, extras, state):
    """:func:`_galpha_one` with the one-sided per-pair contact force w (scalar, along P):

    (1-am) M a1 + am M a0 = (1-af) (R_s(t1, u1, v1) - P w1) + af (R_s(t0, u0, v0) - P w0),
    R_s the structural residual (no mesh term). With z = S0^-1 [(1-af) R_s(t1, u~, v~)
    + af R0 - am M a0] (u~, v~ the Newmark predictors), a1 = z - (1-af) w1 S0^-1 P, and w1
    solves the scalar contact problem of :func:`_galpha_mesh_force`.
    """
    m = np.empty(6)
    for i in range(6):
        m[i] = p[i]
    r1 = p[_R1]
    r2 = p[_R2]
    mu = p[_MU]
    P = np.array([1.0, -1.0, r1, -r2, 0.0, 0.0])
    u = q0.copy()
    v = np.zeros(6)
    a = np.empty(6)
    res = np.empty(6)
    ut = np.empty(6)
    vt = np.empty(6)
    rhs = np.empty(6)
    z = np.empty(6)
    ft = np.empty(6)
    order = np.empty(_SLOTS, dtype=np.int64)
    nc = int(coef[6])
    cs = np.empty(nc)
    sn = np.empty(nc)
    wk, sf0, sfe = profile_workspace(coef, h)
    phib = np.empty(_BLOCK + 1)
    omb = np.empty(_BLOCK + 1)
    alb = np.empty(_BLOCK + 1)
    tb = np.empty((_BLOCK + 1, 3 * _SLOTS))
    b = (1.0 - af) * bet * h * h * pw
    cc = (1.0 - af) * gam * h * pw
    w = 0.0
    o = 0
    next_out = 0
    for s0 in range(0, n_steps + 1, _BLOCK):
        nblk = min(_BLOCK, n_steps - s0)
        profile_fill_speed(coef, s0 * h, h, nblk + 1, cs, sn, wk, sf0, sfe, phib, omb, alb)
        _fill_exc(k0t, dkt, e0t, det, off, n, per, mu, phib, omb, nblk + 1, tb)
        if s0 == 0:
            w = _contact_force(0, _pdot(P, u), _pdot(P, v), mu, tb)
            _forces(p, u, v, 0.0, alb[0], res)
            for i in range(6):
                res[i] -= P[i] * w
                a[i] = res[i] / m[i]  # consistent initial acceleration
        for i in range(nblk + 1):
            step = s0 + i
            if i == nblk and step != n_steps:
                break
            if step == next_out:
                acc[o] = res[0] / m[0]
                if extras:
                    d = _pdot(P, u)
                    phis[o] = phib[i]
                    ks[o] = _row_sum(tb, i)
                    dfl[o] = d
                    frc[o] = w
                    ncon[o] = _pairs_touching(i, d, tb)
                if state:
                    for jj in range(6):
                        qs[o, jj] = u[jj]
                        vs[o, jj] = v[jj]
                o += 1
                next_out += every
            if step == n_steps:
                return
            al = alb[i + 1]
            for jj in range(6):
                ut[jj] = u[jj] + h * v[jj] + h * h * (0.5 - bet) * a[jj]
                vt[jj] = v[jj] + h * (1.0 - gam) * a[jj]
            _forces(p, ut, vt, 0.0, al, ft)  # k = 0: structural residual only
            for jj in range(6):
                rhs[jj] = (1.0 - af) * ft[jj] + af * res[jj] - am * m[jj] * a[jj]
            pz = 0.0
            for ii in range(6):
                acc_i = 0.0
                for jj in range(6):
                    acc_i += s0inv[ii, jj] * rhs[jj]
                z[ii] = acc_i
                pz += P[ii] * acc_i
            D = _pdot(P, ut) + bet * h * h * pz
            V = _pdot(P, vt) + gam * h * pz
            w = _galpha_mesh_force(i + 1, D, V, b, cc, mu, w, tb, order)
            corr = (1.0 - af) * w
            for jj in range(6):
                a[jj] = z[jj] - corr * wv[jj]
                u[jj] = ut[jj] + bet * h * h * a[jj]
                v[jj] = vt[jj] + gam * h * a[jj]
            _forces(p, u, v, 0.0, al, res)
            for jj in range(6):
                res[jj] -= P[jj] * w


@njit(cache=True, parallel=True)
def _galphax_batch(par, k0t, dkt, e0t, det, offs, lens, pers, coefs, h, n_steps, every, q0s,
                   s0invs, wvs, pws, am, af, gam, bet, acc, phis, ks, dfl, frc, ncon, qs, vs,
                   extras, state):
    for b in prange(par.shape[0]):
        _galphax_one(par[b], k0t, dkt, e0t, det, offs[b], lens[b], pers[b], coefs[b], h,
                     n_steps, every, q0s[b], s0invs[b], wvs[b], pws[b], am, af, gam, bet, acc[b],
                     phis[b], ks[b], dfl[b], frc[b], ncon[b], qs[b], vs[b], extras, state)


def generalized_alpha_coefficients(rho_inf: float) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, gamma, beta) of Chung & Hulbert (1993) for rho_inf in [0, 1]."""
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gam = 0.5 - am + af
    bet = 0.25 * (1.0 - am + af) ** 2
    return am, af, gam, bet


# =============================================================================
# Validation and drivers
# =============================================================================


def _validate_common(pair, params, stiffness, speed, torque_nm, where):
    if not isinstance(pair, GearPair):
        raise error("", f"pair{where}", pair, "must be a GearPair")
    if not isinstance(params, DynamicParams):
        raise error("", f"params{where}", params, "must be a DynamicParams (see dynamic_preset)")
    if isinstance(stiffness, MeshExcitation):
        k = np.asarray(stiffness.pair_stiffness_n_per_m, dtype=float)
        if k.shape[0] < 2 or not 1 <= k.shape[1] <= _SLOTS:  # (gaps: checked with the cells)
            raise error("", f"stiffness{where}.pair_stiffness_n_per_m", f"array{k.shape}",
                        f"must have >= 2 angles and 1 to {_SLOTS} slots")
    elif not isinstance(stiffness, MeshStiffness):
        raise error("", f"stiffness{where}", stiffness, "must be a MeshStiffness or a MeshExcitation")
    else:
        k = np.asarray(stiffness.stiffness_n_per_m, dtype=float)
        if k.ndim != 1 or k.size < 2 or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise error("", f"stiffness{where}.stiffness_n_per_m", f"array{k.shape}",
                       "must be a 1-D table of >= 2 positive finite values (N/m)")
    positive_finite("", f"stiffness{where}.period_rad", stiffness.period_rad, "must be positive")
    if not isinstance(speed, SpeedProfile):
        raise error("", f"speed{where}", speed, "must be a SpeedProfile")
    nonnegative_finite("", f"torque_nm{where}", torque_nm, "must be a finite non-negative pinion torque (N m)")


def _rk4_gain(z: np.ndarray) -> np.ndarray:
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def _check_rk4_stable(params, pair, kmin, kmax, h, where):
    worst = 0.0
    lam_worst = 0j
    for k in (kmin, 0.5 * (kmin + kmax), kmax):
        lam = np.linalg.eigvals(state_matrix(params, pair, k))
        lam = lam[np.abs(lam) > 1e-6 * np.abs(lam).max()]  # drop the rigid-body pair (0)
        g = _rk4_gain(lam * h)
        i = int(np.argmax(g))
        if g[i] > worst:
            worst, lam_worst = float(g[i]), lam[i]
    if worst > 1.0 + 1e-9:
        raise error("", "step_s", h,
                   f"RK4 is unstable for params{where} ({params.name or 'custom'}): eigenvalue "
                   f"{lam_worst:.3g} 1/s gives |R(lambda h)| = {worst:.3g} > 1. Use "
                   "method='generalized_alpha' (stiff sets such as 'seed_table1') or a smaller "
                   "step")


def _as_list(x, n, kind):
    return list(x) if kind else [x] * n


def _broadcast(**items):
    seqs = {k: v for k, v in items.items()
            if isinstance(v, (list, tuple)) or (isinstance(v, np.ndarray) and v.ndim == 1)}
    sizes = {k: len(v) for k, v in seqs.items()}
    if sizes and len(set(sizes.values())) != 1:
        raise ValueError(f"batch inputs have different lengths: {sizes}")
    n = next(iter(sizes.values())) if sizes else 1
    if n < 1:
        raise ValueError(f"batch size = {n}: need at least one recording")
    return n, {k: _as_list(v, n, k in seqs) for k, v in items.items()}


def _run(pairs, params_l, stiffs, speeds, torques, duration_s, step_s, method, output_every,
         rho_inf, extras, state, force=False):
    choice("", "method", method, METHODS, f"unknown; choose one of {list(METHODS)}")
    if step_s is None:
        step_s = DEFAULT_STEP_S[method]
    require(finite_number("", "step_s", step_s) > 0, "", "step_s", step_s, "must be positive")
    if duration_s is None:
        duration_s = speeds[0].duration_s
    require(finite_number("", "duration_s", duration_s) > 0, "", "duration_s", duration_s, "must be positive")
    require(isinstance(output_every, (int, np.integer)) and output_every >= 1, "", "output_every", output_every,
            "must be an integer >= 1")
    require(is_finite_number(rho_inf) and 0.0 <= rho_inf <= 1.0, "", "rho_inf", rho_inf, "must lie in [0, 1]")
    h = float(step_s)
    n_steps = int(math.floor(float(duration_s) / h + 1e-9))
    if n_steps < 1:
        raise error("", "step_s", step_s, f"must not exceed duration_s = {duration_s!r}")
    if n_steps > 2**31:
        raise error("", "duration_s", duration_s, "too many steps")
    n_steps -= n_steps % output_every  # end on an output sample
    if n_steps < 1:
        raise error("", "output_every", output_every, "leaves no step within duration_s")
    B = len(pairs)
    for b in range(B):
        _validate_common(pairs[b], params_l[b], stiffs[b], speeds[b], torques[b],
                         f"[{b}]" if B > 1 else "")
    n_exc = sum(isinstance(s, MeshExcitation) for s in stiffs)
    if n_exc:
        if n_exc != B:
            raise error("", "stiffness", f"{n_exc} MeshExcitation and {B - n_exc} MeshStiffness",
                        "a batch takes one kind: give every recording a MeshExcitation (a "
                        "MeshStiffness is one always-touching slot with zero error)")
        return _run_excitation(pairs, params_l, stiffs, speeds, torques, h, n_steps, method,
                               output_every, rho_inf, extras, state, force)

    # stiffness tables, packed
    tab_list = [np.ascontiguousarray(s.stiffness_n_per_m, dtype=float) for s in stiffs]
    lens = np.array([t.size for t in tab_list], dtype=np.int64)
    offs = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
    tabs = np.concatenate(tab_list)
    pers = np.array([float(s.period_rad) for s in stiffs])
    coefs = _speed_coefs(speeds)  # speed profiles, padded
    par = np.stack([_pack_params(params_l[b], pairs[b], float(torques[b])) for b in range(B)])

    # stability of RK4 (unique parameter sets only) and initial static deflection
    q0s = np.empty((B, 6))
    checked = set()
    for b in range(B):
        tab = tab_list[b]
        if method == "rk4":
            key = (params_l[b], pairs[b], float(tab.min()), float(tab.max()))
            if key not in checked:
                _check_rk4_stable(params_l[b], pairs[b], key[2], key[3], h,
                                  f"[{b}]" if B > 1 else "")
                checked.add(key)
        phi0 = float(speeds[b].angle_rad(0.0))
        k0 = float(stiffs[b].at(phi0))
        q0s[b] = static_deflection(params_l[b], pairs[b], k0, float(torques[b]),
                                   float(speeds[b].accel_rad_s2(0.0)))

    n_out = n_steps // output_every + 1
    acc = np.empty((B, n_out))
    phis = np.empty((B, n_out if extras else 0))
    ks = np.empty((B, n_out if extras else 0))
    dfl = np.empty((B, n_out if extras else 0))
    qs = np.empty((B, n_out if state else 0, 6))
    vs = np.empty((B, n_out if state else 0, 6))
    if method == "rk4":
        nsubs = np.array([rk4_jump_substeps(stiffs[b], speeds[b], h) for b in range(B)],
                         dtype=np.int64)
        kjumps = np.array([_JUMP_K_REL * float(np.mean(t)) if nsubs[b] > 1 else 0.0
                           for b, t in enumerate(tab_list)])   # used only with sub-steps
        _rk4_batch(par, tabs, offs, lens, pers, coefs, h, n_steps, int(output_every), nsubs,
                   kjumps, q0s, acc, phis, ks, dfl, qs, vs, bool(extras), bool(state))
    else:
        am, af, gam, bet = generalized_alpha_coefficients(float(rho_inf))
        s0invs, wvs, pws = _galpha_factors(params_l, pairs, am, af, gam, bet, h)
        _galpha_batch(par, tabs, offs, lens, pers, coefs, h, n_steps, int(output_every), q0s,
                      s0invs, wvs, pws, am, af, gam, bet, acc, phis, ks, dfl, qs, vs,
                      bool(extras), bool(state))
    time_s = np.arange(n_out) * (h * output_every)
    return time_s, acc, phis, ks, dfl, qs, vs, h, None, None


#: RK4, linear model: a TVMS jump (one table cell) crossed in fewer than this many steps is
#: not resolved by the step; the steps that hold one are retaken as sub-steps
#: (:func:`rk4_jump_substeps`, :func:`_rk4_substeps`).
RK4_RAMP_STEPS = 2.5
#: ... at most this many.
RK4_MAX_JUMP_SUBSTEPS = 16
#: A step holds a jump where k_t changes by more than this fraction of its mean between two
#: half steps (the smooth TVMS variation is < 0.5 % per half step at any step that needs
#: sub-steps; a jump is 30-60 %).
_JUMP_K_REL = 0.02


def rk4_jump_substeps(stiffness, speed, step_s: float) -> int:
    """Sub-steps per RK4 step that holds a TVMS jump (1: none), for a :class:`MeshStiffness`
    or a :class:`MeshExcitation` (its slot sum) table.

    A jump of the table spans one cell, ``period / n`` of pinion angle, crossed in
    ``tau = (period / n) / Omega_max`` at the profile's highest speed. RK4 resolves it
    when ``tau >= RK4_RAMP_STEPS * h``; otherwise ``ceil(RK4_RAMP_STEPS h / tau)`` sub-steps
    (at most ``RK4_MAX_JUMP_SUBSTEPS``). At the default step (1/160 kHz) the seed pair's
    tables (256 cells per mesh) need none up to 789 rpm; the SpectraQuest 32/80 pair at
    1800 rpm (tau = 0.65 h) needs 4. Recordings that need them also get the hat-weighted
    y1'' output (:func:`_rk4_one`): that, not the integration, is what a jump sampled
    at a point spoils (measured on the 32/80 pair at 1800 rpm, 5 N m, against solve_ivp at
    2.56 MHz, both decimated to 10 kHz: 60 % relative error with point samples, 0.2 %
    with the hat)."""
    table = stiffness.pair_stiffness_n_per_m if isinstance(stiffness, MeshExcitation) \
        else stiffness.stiffness_n_per_m
    n = int(np.shape(table)[0])
    t = np.linspace(0.0, float(speed.duration_s), 257)
    w_max = float(np.max(np.abs(np.asarray(speed.speed_rad_s(t), dtype=float))))
    if not (w_max > 0.0):
        return 1
    tau = float(stiffness.period_rad) / n / w_max
    ratio = RK4_RAMP_STEPS * float(step_s) / tau
    return 1 if ratio <= 1.0 else int(min(math.ceil(ratio), RK4_MAX_JUMP_SUBSTEPS))


def _speed_coefs(speeds) -> np.ndarray:
    cl = [sp.coefficients() for sp in speeds]
    coefs = np.zeros((len(cl), max(c.size for c in cl)))
    for b, c in enumerate(cl):
        coefs[b, :c.size] = c
    return coefs


def _galpha_factors(params_l, pairs, am, af, gam, bet, h):
    """S0^-1, w = S0^-1 P and P^T S0^-1 P per item, S0 = (1-am) M + (1-af)(gam h C_s + bet h^2 K_s)."""
    B = len(pairs)
    s0invs = np.empty((B, 6, 6))
    wvs = np.empty((B, 6))
    pws = np.empty(B)
    for b in range(B):
        M = mass_matrix(params_l[b])
        Cs = damping_matrix(params_l[b], pairs[b], 0.0)
        Ks = stiffness_matrix(params_l[b], pairs[b], 0.0)
        S0 = (1 - am) * M + (1 - af) * (gam * h * Cs + bet * h * h * Ks)
        P = mesh_vector(pairs[b])
        s0invs[b] = np.linalg.inv(S0)
        wvs[b] = s0invs[b] @ P
        pws[b] = float(P @ wvs[b])
    return s0invs, wvs, pws


@dataclass(frozen=True)
class _PairTables:
    """The pair tables of a batch of excitations, each distinct table once (by identity):
    ``tables[id(x)] = (k, e)`` ((n, n_slots) each), ``k_range[b]`` the smallest and largest
    total stiffness over the rows recording b reads; flat per recording for the compiled
    kernels: ``k``, ``e`` and the corner
    mask ``corner`` (True where the slot holds corner contact at either end of the cell), the
    recording's table at ``offs[b]``, ``lens[b]`` rows by ``n_slots[b]``."""

    tables: dict
    k_range: list
    k: np.ndarray
    e: np.ndarray
    corner: np.ndarray
    offs: np.ndarray
    lens: np.ndarray
    n_slots: np.ndarray


#: Build only the rows of a recording's contact tables that its angle range visits (plus
#: margins): a table over the hunting period (both gears with deviations: 912 mesh periods,
#: 48 MB of cell tables for the seed pair) is mostly never read by a recording of a few
#: seconds, and building it dominated the batch. False: whole tables (the test reference).
_TABLE_WINDOWS = True


def _table_window(n_rows: int, n_slots: int, period_rad: float, mesh_period_rad: float,
                  speed: SpeedProfile, t_end_s: float) -> tuple[int, int]:
    """``(first row, rows)`` of the window of an (n_rows, n_slots) pair table that a
    recording over [0, t_end_s] reads (the whole table: ``(0, n_rows)``).

    The kernels read row i0 (and the cell tables are built from rows i0 and i0 + 1 and the
    previous row's slope); the gaps of a slot are bridged between its neighbouring contact
    rows, at most ``n_slots`` mesh periods apart (:func:`_fill_cells`). A margin of
    ``n_slots + 2`` mesh periods on each side therefore gives every row the recording reads
    exactly the values the whole table gives it (tested bit for bit)."""
    phi0 = float(speed.angle_rad(0.0))
    phi1 = float(speed.angle_rad(float(t_end_s)))
    per_row = period_rad / n_rows
    margin = int(math.ceil((n_slots + 2) * mesh_period_rad / per_row)) + 2
    span = int(math.ceil((phi1 - phi0) / per_row)) + 2
    if span + 2 * margin >= n_rows:
        return 0, n_rows
    first = int(_cell_index(n_rows, period_rad, phi0)[0])
    return (first - margin) % n_rows, span + 2 * margin


def _copy_rows(a: np.ndarray, first: int, out: np.ndarray) -> None:
    """``out[:] = rows first .. first + len(out) - 1 of a``, modulo its length (two slice
    copies where they wrap: no index array, no intermediate copy)."""
    n, count = a.shape[0], out.shape[0]
    head = min(count, n - first)
    out[:head] = a[first:first + head]
    at = head
    while at < count:  # wraps round (a window never holds more than the table)
        step = min(count - at, n)
        out[at:at + step] = a[:step]
        at += step


def _pair_tables(excs, windows=None) -> _PairTables:
    """``windows[b]`` = ``(first row, rows)`` of recording b's table to pass to the kernels
    (:func:`_table_window`; None: the whole table); ``lens[b]`` is then that many rows. Each
    distinct window is copied once, straight into the flat arrays; ``k_range[b]`` is the
    range of the total stiffness over recording b's rows."""
    tables, first_use, blocks = {}, {}, []
    B = len(excs)
    offs, lens, n_slots = (np.empty(B, dtype=np.int64) for _ in range(3))
    at = 0
    for b, x in enumerate(excs):
        if id(x) not in tables:
            tables[id(x)] = (np.ascontiguousarray(x.pair_stiffness_n_per_m, dtype=float),
                             np.ascontiguousarray(x.pair_error_m, dtype=float))
        k = tables[id(x)][0]
        key = (id(x), None if windows is None else windows[b])
        if key not in first_use:
            r0, cnt = (0, k.shape[0]) if key[1] is None else key[1]
            first_use[key] = (at, cnt)
            blocks.append((x, r0, cnt, at))
            at += cnt * k.shape[1]
        offs[b], lens[b] = first_use[key]
        n_slots[b] = k.shape[1]
    kf, ef, cf = np.empty(at), np.empty(at), np.zeros(at, dtype=bool)
    ranges = {}
    for x, r0, cnt, o in blocks:
        k, e = tables[id(x)]
        ns = k.shape[1]
        kw = kf[o:o + cnt * ns].reshape(cnt, ns)
        _copy_rows(k, r0, kw)
        _copy_rows(e, r0, ef[o:o + cnt * ns].reshape(cnt, ns))
        ranges[o] = _total_range(kw)
        if x.pair_on_path is not None:
            # the slot holds corner contact at either end of the cell (rows r and r + 1)
            k1 = np.empty((cnt + 1, ns))
            on = np.empty((cnt + 1, ns), dtype=bool)
            _copy_rows(k, r0, k1)
            _copy_rows(np.asarray(x.pair_on_path), r0, on)
            corner = (k1 > 0) & ~on
            cf[o:o + cnt * ns].reshape(cnt, ns)[:] = corner[:-1] | corner[1:]
    return _PairTables(tables, [ranges[int(o)] for o in offs], kf, ef, cf, offs, lens, n_slots)


def _packed_cells(excs, raw: _PairTables):
    """The per-slot cell tables of every distinct table stacked ((rows, _SLOTS) each, padded
    with empty slots: k = 0 never touches) for the generalized-alpha kernel, with each
    recording's row offset and length."""
    B = len(excs)
    first_use, offs, lens = {}, np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)
    rows = 0
    for b, x in enumerate(excs):
        lens[b] = raw.tables[id(x)][0].shape[0]
        if id(x) not in first_use:
            first_use[id(x)] = rows
            rows += int(lens[b])
        offs[b] = first_use[id(x)]
    packed = [np.zeros((rows, _SLOTS)) for _ in range(4)]
    for key, o in first_use.items():
        k, e = raw.tables[key]
        sl = (slice(o, o + k.shape[0]), slice(0, k.shape[1]))
        _fill_cells(k, e, *(t[sl] for t in packed))
    return packed, offs, lens


def _run_excitation(pairs, params_l, excs, speeds, torques, h, n_steps, method, output_every,
                    rho_inf, extras, state, force=False):
    """The MeshExcitation path of :func:`_run` (validated inputs): one-sided pair contacts.
    ``force`` without ``extras``: the mesh force alone (RK4; generalized-alpha keeps all)."""
    if force and method != "rk4":
        extras = True
    B = len(pairs)
    windows = None
    if method == "rk4" and _TABLE_WINDOWS:
        windows = [_table_window(int(np.shape(x.pair_stiffness_n_per_m)[0]),
                                 int(np.shape(x.pair_stiffness_n_per_m)[1]), float(x.period_rad),
                                 pairs[b].mesh_period_rad, speeds[b], n_steps * h)
                   for b, x in enumerate(excs)]
    raw = _pair_tables(excs, windows)
    pers = np.array([float(x.period_rad) for x in excs])
    coefs = _speed_coefs(speeds)
    par = np.stack([_pack_params(params_l[b], pairs[b], float(torques[b])) for b in range(B)])

    q0s = np.empty((B, 6))
    k_span = {}  # (params, pair) -> (smallest, largest k_t, first recording) over the batch
    for b in range(B):
        k, e = raw.tables[id(excs[b])]
        kmin, kmax = raw.k_range[b]
        _no_gap(kmin, f"[{b}]" if B > 1 else "")
        key = (params_l[b], pairs[b])
        lo, hi, first = k_span.get(key, (kmin, kmax, b))
        k_span[key] = (min(lo, kmin), max(hi, kmax), first)
        k0, e0 = _slots_at_start(k, e, float(pers[b]), float(speeds[b].angle_rad(0.0)))
        q0s[b] = static_deflection_with_errors(params_l[b], pairs[b], k0, e0, float(torques[b]),
                                               float(speeds[b].accel_rad_s2(0.0)))
    if method == "rk4":  # the stiffest state is every pair touching at the largest k_t
        for (params, pair), (kmin, kmax, b) in k_span.items():
            _check_rk4_stable(params, pair, kmin, kmax, h, f"[{b}]" if B > 1 else "")

    n_out = n_steps // output_every + 1
    ne = n_out if extras else 0
    acc = np.empty((B, n_out))
    phis, ks, dfl = (np.empty((B, ne)) for _ in range(3))
    frc = np.empty((B, n_out if extras or force else 0))
    ncon = np.empty((B, ne), dtype=np.int64)
    qs = np.empty((B, n_out if state else 0, 6))
    vs = np.empty((B, n_out if state else 0, 6))
    if method == "rk4":
        nsubs = np.array([rk4_jump_substeps(x, speeds[b], h) for b, x in enumerate(excs)],
                         dtype=np.int64)
        # (only where sub-steps are on: the row sums of a hunting-period table are not free)
        kjumps = np.array([_JUMP_K_REL * float(np.mean(raw.tables[id(x)][0].sum(axis=1)))
                           if nsubs[b] > 1 else 0.0 for b, x in enumerate(excs)])
        first_rows = np.array([w[0] for w in windows] if windows else np.zeros(B), dtype=np.int64)
        full_rows = np.array([np.shape(x.pair_stiffness_n_per_m)[0] for x in excs], dtype=np.int64)
        _rk4x_batch(par, raw.k, raw.e, raw.corner, raw.offs, raw.lens, raw.n_slots, first_rows,
                    full_rows, pers, coefs, h, n_steps, int(output_every), int(RK4_CONTACT_SUBSTEPS),
                    nsubs, kjumps, q0s, acc, phis, ks, dfl, frc, ncon, qs, vs, bool(extras),
                    bool(state), bool(force) and not extras, min(B, numba.get_num_threads()))
    else:
        am, af, gam, bet = generalized_alpha_coefficients(float(rho_inf))
        s0invs, wvs, pws = _galpha_factors(params_l, pairs, am, af, gam, bet, h)
        (k0t, dkt, e0t, det), offs, lens = _packed_cells(excs, raw)
        _galphax_batch(par, k0t, dkt, e0t, det, offs, lens, pers, coefs, h, n_steps,
                       int(output_every), q0s, s0invs, wvs, pws, am, af, gam, bet, acc, phis, ks,
                       dfl, frc, ncon, qs, vs, bool(extras), bool(state))
    time_s = np.arange(n_out) * (h * output_every)
    return time_s, acc, phis, ks, dfl, qs, vs, h, frc, ncon


def simulate_dynamics(pair: GearPair, params: DynamicParams,
                      stiffness: MeshStiffness | MeshExcitation, speed: SpeedProfile, torque_nm: float, duration_s: float | None = None,
                      step_s: float | None = None, method: str = "rk4", output_every: int = 1,
                      rho_inf: float = DEFAULT_RHO_INF) -> DynamicsResult:
    """Simulate one recording of the 6-DOF model about the nominal rotation ``speed``.

    Parameters
    ----------
    pair, params : gear pair (base radii) and lumped parameters (:func:`dynamic_preset`).
    stiffness : indexed by the nominal pinion angle: a :class:`MeshStiffness` (the linear
        model, mesh always in contact) or a :class:`MeshExcitation` (per-pair stiffness and
        composite error, one-sided contacts: the model with gear errors and separation).
    speed : nominal pinion speed profile.
    torque_nm : pinion (motor) torque T >= 0; the brake holds T R2/R1.
    duration_s : simulated time (default ``speed.duration_s``); the grid is
        ``k * step_s * output_every`` and ends at or just before ``duration_s``.
    step_s : fixed step (default :data:`DEFAULT_STEP_S` for the method).
    method : ``"rk4"`` (explicit, fast) or ``"generalized_alpha"`` (implicit, stiff sets).
    output_every : keep every n-th step (plain subsampling, no anti-alias filtering).
    rho_inf : generalized-alpha spectral radius at infinity, in [0, 1].

    The start is the static deflection at phi(0), zero deviation velocity: at k_t(phi(0)),
    or with a :class:`MeshExcitation` the one-sided static contact
    (:func:`static_deflection_with_errors`). The latter also returns ``mesh_force_n`` and
    ``pairs_in_contact`` per output sample.
    """
    n, lists = _broadcast(pair=pair, params=params, stiffness=stiffness, speed=speed,
                          torque_nm=torque_nm)
    if n != 1:
        raise error("", "batch size", n, "simulate_dynamics runs one recording; use "
                   "simulate_dynamics_batch for lists")
    t, acc, phis, ks, _, qs, vs, h, frc, ncon = _run(
        lists["pair"], lists["params"], lists["stiffness"], lists["speed"], lists["torque_nm"],
        duration_s, step_s, method, output_every, rho_inf, True, True)
    return DynamicsResult(t, qs[0], vs[0], acc[0], phis[0], ks[0], method, h, pair=pair,
                          mesh_force_n=None if frc is None else frc[0],
                          pairs_in_contact=None if ncon is None else ncon[0])


def simulate_dynamics_batch(pair, params, stiffness, speed, torque_nm,
                            duration_s: float | None = None, step_s: float | None = None,
                            method: str = "rk4", output_every: int = 1,
                            rho_inf: float = DEFAULT_RHO_INF, store_extras: bool = True,
                            store_state: bool = False, store_force: bool = False
                            ) -> DynamicsBatchResult:
    """Simulate many recordings with one step and time grid, in parallel (numba prange).

    Each of ``pair``, ``params``, ``stiffness``, ``speed``, ``torque_nm`` is a single
    value (shared) or a list with one entry per recording; the stiffness entries are all
    :class:`MeshStiffness` or all :class:`MeshExcitation`. ``store_extras`` keeps the
    nominal angle, k_t and the mesh deflection (batch, n), and with a MeshExcitation the
    mesh force and the number of pairs in contact; ``store_state`` also keeps q and q'
    (batch, n, 6). ``store_force`` (MeshExcitation): the mesh force alone, without the rest
    of the extras (the contact count per step costs more than the step itself; the teeth are
    separated exactly where the force is 0). Other arguments as :func:`simulate_dynamics`.
    """
    n, lists = _broadcast(pair=pair, params=params, stiffness=stiffness, speed=speed,
                          torque_nm=torque_nm)
    t, acc, phis, ks, dfl, qs, vs, h, frc, ncon = _run(
        lists["pair"], lists["params"], lists["stiffness"], lists["speed"], lists["torque_nm"],
        duration_s, step_s, method, output_every, rho_inf, bool(store_extras), bool(store_state),
        bool(store_force))
    ex = bool(store_extras)
    keep_force = frc is not None and (ex or store_force)
    return DynamicsBatchResult(t, acc, phis if ex else None, ks if ex else None,
                               dfl if ex else None, method, h,
                               qs if store_state else None, vs if store_state else None,
                               frc if keep_force else None, ncon if ex else None)


def solve_reference(pair: GearPair, params: DynamicParams,
                    stiffness: MeshStiffness | MeshExcitation, speed: SpeedProfile,
                    torque_nm: float, t_eval: np.ndarray, method: str = "DOP853",
                    rtol: float = 1e-9, atol: float | None = None) -> DynamicsResult:
    """Tight ``scipy.integrate.solve_ivp`` solution of the same equations (test reference).

    ``atol`` defaults to ``rtol`` times a per-component scale (static deflection and
    the highest natural frequency times it). Implicit methods get the analytic Jacobian.

    With a :class:`MeshExcitation` (:class:`ContactGearModel`) the integration is event
    driven: the set of touching pairs is held fixed, which makes the equations linear and
    free of the contact law's jump, and each contact change is located as a root of
    ``delta - e_i`` (a terminal event, in the crossing's direction: an open pair closes on
    an upward crossing, a touching one opens on a downward one); the solver restarts there
    with that pair's state flipped.
    """
    from scipy.integrate import solve_ivp

    exc = isinstance(stiffness, MeshExcitation)
    model = (ContactGearModel if exc else LinearGearModel)(pair, params, stiffness, speed,
                                                           torque_nm)
    x0 = model.initial_state()
    t_eval = np.asarray(t_eval, dtype=float)
    if atol is None:
        kbar = float(np.mean(stiffness.total_stiffness_n_per_m) if exc else stiffness.mean_n_per_m)
        wmax = 2 * math.pi * np.nanmax(modal_analysis(params, pair, kbar).natural_frequency_hz)
        ref = static_deflection(params, pair, kbar, max(float(torque_nm), 1.0))
        scale_q = np.maximum(np.abs(ref), 1e-3 * np.max(np.abs(ref[:2])))
        scale_q[2:] = np.maximum(scale_q[2:], 1e-3 * np.max(np.abs(ref[2:])))
        atol = rtol * np.concatenate([scale_q, wmax * scale_q])
    kw = {}
    if method in ("Radau", "BDF", "LSODA"):
        kw["jac"] = first_order_jac
    if exc:
        return _solve_contact(model, x0, t_eval, method, rtol, atol, "jac" in kw)
    sol = solve_ivp(first_order_rhs, (float(t_eval[0]), float(t_eval[-1])), x0, method=method,
                    t_eval=t_eval, rtol=rtol, atol=atol, args=(model,), **kw)
    if not sol.success:
        raise RuntimeError(f"solve_ivp({method}) failed: {sol.message}")
    x = sol.y
    acc = model.pinion_accel(sol.t, x)
    return DynamicsResult(sol.t, x[:6].T.copy(), x[6:].T.copy(), acc,
                          np.asarray(speed.angle_rad(sol.t)), np.asarray(model.k_t(sol.t)),
                          f"solve_ivp:{method}", float("nan"), pair=pair)


_MAX_CONTACT_EVENTS = 100_000


def _solve_contact(model: ContactGearModel, x0, t_eval, method, rtol, atol, use_jac
                   ) -> DynamicsResult:
    """Event-driven solve_ivp of the contact model: see :func:`solve_reference`."""
    from scipy.integrate import solve_ivp

    P = model.P

    def crossing(slot, touching):
        def g(t, x, active):
            return float(P @ x[:6]) - float(model.pair_state(t)[1][slot])
        g.terminal = True
        g.direction = -1.0 if touching else 1.0
        return g

    t0, t_end = float(t_eval[0]), float(t_eval[-1])
    active = P @ x0[:6] > model.pair_state(t0)[1]
    # A root is seen only as a sign change between step ends: steps no longer than half a
    # table cell resolve every excursion of delta - e_i that the tables can make, and each
    # restart (on a root, where g is +-0) begins with a tiny step so that the sign right
    # after it is known before the next crossing can come.
    cell_s = model.stiffness.step_rad / model.speed.max_rad_s
    ts, xs, accs, forces = [], [], [], []
    n_done = 0
    for _ in range(_MAX_CONTACT_EVENTS):
        events = [crossing(s, bool(active[s])) for s in range(model.n_slots)]
        kw = {"jac": lambda t, x, a: model.jac(t, x, a)} if use_jac else {}
        sol = solve_ivp(lambda t, x, a: model.rhs(t, x, a), (t0, t_end), x0, method=method,
                        t_eval=t_eval[n_done:], rtol=rtol, atol=atol, events=events,
                        args=(active.copy(),), max_step=0.5 * cell_s,
                        first_step=min(1e-3 * cell_s, 0.5 * (t_end - t0)), **kw)
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp({method}) failed: {sol.message}")
        if np.size(sol.t):  # (an event may come before the next output time)
            ts.append(sol.t)
            xs.append(sol.y)
            accs.append(model.pinion_accel(sol.t, sol.y, active))
            forces.append(model.mesh_force(sol.t, sol.y, active))
            n_done += sol.t.size
        if sol.status == 0 or n_done == t_eval.size:
            break
        hit = [(te[0], s) for s, te in enumerate(sol.t_events) if te.size]
        t0, first = min(hit)
        x0 = sol.y_events[first][0]
        for te, s in hit:  # pairs that change together (e.g. equal tables) flip together
            if te <= t0 + 1e-12 * max(1.0, abs(t0)):
                active[s] = not active[s]
    else:
        raise RuntimeError(f"more than {_MAX_CONTACT_EVENTS} contact changes (chattering?)")
    t = np.concatenate(ts)
    x = np.concatenate(xs, axis=1)
    return DynamicsResult(t, x[:6].T.copy(), x[6:].T.copy(), np.concatenate(accs),
                          np.asarray(model.speed.angle_rad(t)), np.asarray(model.k_t(t)),
                          f"solve_ivp:{method}", float("nan"), pair=model.pair,
                          mesh_force_n=np.concatenate(forces),
                          pairs_in_contact=np.asarray(model.pairs_in_contact(t, x)))
