"""Manufacturing deviations of spur gears (ISO 1328-1:2013) and the composite error they
put on each tooth pair along the line of action.

Tolerances
----------
ISO 1328-1:2013, clause 5.3, gives every flank tolerance of class ``A`` (1 finest .. 11) as
its class-5 value times ``sqrt(2)^(A - 5)``, with ``d`` the reference diameter, ``m_n`` the
normal module and ``b`` the face width, all in mm, and the result in µm (ANSI/AGMA
ISO 1328-1-B14 and AGMA 2015-1-A01 use the same formulas)::

    f_pT   = (0.001 d + 0.4 m_n + 5)                      single pitch        (5)
    F_pT   = (0.002 d + 0.55 sqrt(d) + 0.7 m_n + 12)      total cumulative    (6)
    f_HaT  = (0.4 m_n + 0.001 d + 4)                      profile slope       (7)
    f_faT  = (0.55 m_n + 5)                               profile form        (8)
    F_aT   = sqrt(f_HaT^2 + f_faT^2)                      total profile       (9)
    f_HbT  = (0.05 sqrt(d) + 0.35 sqrt(b) + 4)            helix slope         (10)
    f_fbT  = (0.07 sqrt(d) + 0.45 sqrt(b) + 4)            helix form          (11)
    F_bT   = sqrt(f_HbT^2 + f_fbT^2)                      total helix         (12)
    F_rT   = 0.9 F_pT                                     runout (informative annex
                                                           "Allowable values of runout")

Validity (clause 1): 5 <= z <= 1000, 5 <= d <= 15000 mm, 0.5 <= m_n <= 70 mm,
4 <= b <= 1200 mm. Rounding (clause 5.2.3): a value above 10 µm is rounded to 1 µm, from 5
to 10 µm to 0.5 µm, below 5 µm to 0.1 µm; the totals (9), (12) combine the *unrounded*
components. :func:`iso1328_tolerances` returns unrounded values by default, so that each
class step is exactly a factor sqrt(2) (``rounded=True`` applies clause 5.2.3).

Deviations and their sign
-------------------------
Tooth ``j`` of either gear is the one that enters mesh at engagement ``j`` (tooth 0 of both
gears meet at pinion angle 0, as in :func:`gearml.physics.stiffness.mesh_stiffness`). Every
deviation is counted **positive when material is missing on the working flank**, so the pair
closes later: the sign of :class:`gearml.physics.excitation.MeshExcitation`'s
``pair_error_m``. For the driving pinion a positive single pitch deviation is a pitch longer
than nominal (ISO's sign); for the driven wheel it is a pitch shorter than nominal.

- Pitch: ``single_pitch_deviation_m[j]`` is the deviation of the spacing between the working
  flanks of teeth ``j - 1`` and ``j`` (``j - 1 = -1`` is tooth ``z - 1``), measured along the
  reference circle as ISO 1328-1 measures pitch; they sum to zero round the gear. The
  cumulative pitch deviation of tooth ``j`` is their running sum, mean removed (the mean is a
  rigid rotation of the whole gear). On the line of action it counts ``cos(alpha_0)`` times:
  an arc ``F`` on the reference circle (radius ``r``) turns the gear by ``F / r``, which moves
  the flank along the line of action by ``r_b F / r`` (the base-circle arc).
- Profile: measured along the flank normal, which for an involute *is* the line of action, as
  a function of the roll position ``u`` in [0, 1] from the start of the active profile (root
  end) to the tip, over the active profile in the pair (ISO's evaluation range is slightly
  shorter; the simulator evaluates where the teeth touch). Per tooth,
  ``profile_slope * (u - 1/2) + profile_form * ((2u - 1)^2 - 1/3)``: a straight line
  (``profile_slope`` = its rise from root to tip; positive = more material missing at the
  tip, like a pressure-angle error towards tip relief) plus a parabola (positive = material
  missing at root and tip, a barrelled profile like profile crowning; negative = hollow).
  Both have zero mean over the range and are orthogonal, so the least-squares mean profile
  line is the straight part: ISO's profile slope deviation is ``profile_slope`` and its
  profile form deviation (band around that line) is ``|profile_form|``.
- Runout: ``runout_m`` is ISO's radial runout ``F_r`` (peak-to-peak radial position of a probe
  in the tooth spaces) of a gear whose tooth ring is eccentric by ``F_r / 2`` to its axis.
  The eccentricity shifts every flank of that gear rigidly, so every pair of it sees the same
  error, its projection on the line of action:
  ``(F_r / 2) cos(theta + runout_phase_rad)`` with ``theta`` the gear's rotation angle (the
  wheel's is ``pinion angle * Z1 / Z2``): once per revolution of that gear.

The composite error of a pair is the sum of both gears' contributions at that pair
(:func:`composite_error_m`); :func:`gearml.physics.stiffness.mesh_excitation` tabulates it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearml.common.checks import error, fail, finite_array, finite_number, nonnegative_finite, \
    positive_int, require, shown
from gearml.physics.geometry import Gear, GearPair

__all__ = [
    "GearDeviations",
    "ISO1328_CLASSES",
    "IsoTolerances",
    "composite_error_m",
    "deviation_magnitudes",
    "draw_deviations",
    "draw_pair_deviations",
    "iso1328_tolerances",
    "round_iso1328_um",
]

ISO1328_CLASSES = range(1, 12)  # flank tolerance classes of ISO 1328-1:2013, finest first

# Scope of the formulas, ISO 1328-1:2013 clause 1 (mm; teeth).
_ISO1328_RANGE = {"teeth": (5, 1000), "reference diameter d (mm)": (5.0, 15000.0),
                  "module m_n (mm)": (0.5, 70.0), "face width b (mm)": (4.0, 1200.0)}

# Statistical model of a drawn gear (see draw_deviations): a normal deviation's standard
# deviation is its tolerance / _SIGMAS, so about 1.2 % of single values exceed it.
_SIGMAS = 2.5
_MAX_TRIES = 10_000


def round_iso1328_um(value_um: float) -> float:
    """A tolerance in µm rounded as ISO 1328-1:2013 clause 5.2.3 prescribes: above 10 µm to
    the nearest 1 µm, from 5 to 10 µm to the nearest 0.5 µm, below 5 µm to the nearest
    0.1 µm (halves round up)."""
    v = finite_number("", "value_um", value_um)
    step = 1.0 if v > 10.0 else 0.5 if v >= 5.0 else 0.1
    return round(math.floor(v / step + 0.5) * step, 1)


@dataclass(frozen=True)
class IsoTolerances:
    """ISO 1328-1:2013 flank tolerances of one gear for one class (metres).

    ``single_pitch_m`` f_pT, ``cumulative_pitch_m`` F_pT, ``profile_slope_m`` f_HaT,
    ``profile_form_m`` f_faT, ``profile_total_m`` F_aT, ``runout_m`` F_rT; the helix
    tolerances f_HbT, f_fbT, F_bT (the only ones the face width enters) are given for
    completeness: the 2-D mesh model has no helix deviations.
    """

    grade: int
    single_pitch_m: float
    cumulative_pitch_m: float
    profile_slope_m: float
    profile_form_m: float
    profile_total_m: float
    runout_m: float
    helix_slope_m: float
    helix_form_m: float
    helix_total_m: float


def _check_grade(grade) -> int:
    a = positive_int("", "grade", grade)
    require(a in ISO1328_CLASSES, "", "grade", grade,
            "ISO 1328-1:2013 defines flank tolerance classes 1 to 11")
    return a


def _class5_tolerances_um(gear: Gear) -> dict[str, float]:
    """Formulas (5)-(12) at class 5 and the annex runout value, in µm (unrounded)."""
    d = gear.pitch_radius_m * 2e3
    m = gear.module_m * 1e3
    b = gear.face_width_m * 1e3
    for (name, (lo, hi)), v in zip(_ISO1328_RANGE.items(), (gear.teeth, d, m, b)):
        require(lo <= v <= hi, "Gear", name, v,
                f"outside the scope [{lo:g}, {hi:g}] of ISO 1328-1:2013; its formulas do not extrapolate")
    fp = 0.001 * d + 0.4 * m + 5.0                              # (5)
    Fp = 0.002 * d + 0.55 * math.sqrt(d) + 0.7 * m + 12.0       # (6)
    fHa = 0.4 * m + 0.001 * d + 4.0                             # (7)
    ffa = 0.55 * m + 5.0                                        # (8)
    fHb = 0.05 * math.sqrt(d) + 0.35 * math.sqrt(b) + 4.0       # (10)
    ffb = 0.07 * math.sqrt(d) + 0.45 * math.sqrt(b) + 4.0       # (11)
    return {"single_pitch_m": fp, "cumulative_pitch_m": Fp, "profile_slope_m": fHa,
            "profile_form_m": ffa, "profile_total_m": math.hypot(fHa, ffa),      # (9)
            "runout_m": 0.9 * Fp,                                # annex: F_rT = 0.9 F_pT
            "helix_slope_m": fHb, "helix_form_m": ffb, "helix_total_m": math.hypot(fHb, ffb)}  # (12)


def iso1328_tolerances(gear: Gear, grade: int, rounded: bool = False) -> IsoTolerances:
    """ISO 1328-1:2013 tolerances of ``gear`` for flank tolerance class ``grade`` (1..11).

    ``d = m Z`` (spur), ``m_n = m``, ``b`` the gear's face width. Unrounded by default;
    ``rounded=True`` rounds each value as clause 5.2.3 says (:func:`round_iso1328_um`), the
    totals from unrounded components. Raises ValueError outside the standard's scope.
    """
    a = _check_grade(grade)
    step = math.sqrt(2.0) ** (a - 5)                   # clause 5.2.2: sqrt(2) per class
    um = {k: v * step for k, v in _class5_tolerances_um(gear).items()}
    if rounded:
        um = {k: round_iso1328_um(v) for k, v in um.items()}
    return IsoTolerances(grade=a, **{k: v / 1e6 for k, v in um.items()})


def _per_tooth(owner: str, name: str, value, teeth: int | None) -> np.ndarray:
    arr = np.array(value, dtype=float)                  # a private copy, then read-only
    if arr.ndim != 1 or arr.size < 5 or (teeth is not None and arr.size != teeth):
        want = f"{teeth}" if teeth is not None else "z >= 5"
        fail(owner, name, shown(arr), f"must be a 1-D array with one value per tooth ({want})")
    finite_array(owner, name, arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class GearDeviations:
    """Manufacturing deviations of one gear (metres, radians; signs in the module docstring).

    single_pitch_deviation_m : (z,) deviation of the spacing between the working flanks of
        teeth ``j - 1`` and ``j``, along the reference circle; sums to zero round the gear.
    profile_slope_deviation_m : (z,) rise of the straight part of the profile deviation from
        the start of the active profile to the tip (along the flank normal).
    profile_form_deviation_m : (z,) amplitude of the parabolic part
        ``(2u - 1)^2 - 1/3`` (its peak-to-valley is ``|value|``).
    runout_m : radial runout F_r >= 0, twice the eccentricity of the tooth ring.
    runout_phase_rad : the eccentricity's line-of-action error is
        ``(runout_m / 2) cos(theta + runout_phase_rad)``, ``theta`` the gear's angle.
    """

    single_pitch_deviation_m: np.ndarray
    profile_slope_deviation_m: np.ndarray
    profile_form_deviation_m: np.ndarray
    runout_m: float = 0.0
    runout_phase_rad: float = 0.0

    def __post_init__(self) -> None:
        name = "GearDeviations"
        f = _per_tooth(name, "single_pitch_deviation_m", self.single_pitch_deviation_m, None)
        z = f.size
        # A closed tooth ring: the pitches add up to one turn, so their deviations to zero.
        closure = abs(float(f.sum()))
        require(closure <= 1e-9 * float(np.abs(f).sum()) + 1e-15, name, "single_pitch_deviation_m",
                shown(f), f"must sum to zero round the gear (the sum is {closure:.3g} m); "
                "use GearDeviations.from_cumulative_pitch to give tooth positions")
        object.__setattr__(self, "single_pitch_deviation_m", f)
        for field in ("profile_slope_deviation_m", "profile_form_deviation_m"):
            object.__setattr__(self, field, _per_tooth(name, field, getattr(self, field), z))
        object.__setattr__(self, "runout_m", nonnegative_finite(name, "runout_m", self.runout_m))
        object.__setattr__(self, "runout_phase_rad",
                           finite_number(name, "runout_phase_rad", self.runout_phase_rad))

    # --- constructors -------------------------------------------------------
    @classmethod
    def zero(cls, teeth: int) -> "GearDeviations":
        """A perfect gear of ``teeth`` teeth."""
        z = positive_int("GearDeviations", "teeth", teeth, minimum=5)
        return cls(np.zeros(z), np.zeros(z), np.zeros(z))

    @classmethod
    def from_cumulative_pitch(cls, cumulative_pitch_deviation_m, profile_slope_deviation_m=None,
                              profile_form_deviation_m=None, runout_m: float = 0.0,
                              runout_phase_rad: float = 0.0) -> "GearDeviations":
        """Deviations from each tooth's flank position error ``F_j`` (along the reference
        circle): ``single_pitch[j] = F_j - F_(j-1)``. Profiles default to zero."""
        F = _per_tooth("GearDeviations", "cumulative_pitch_deviation_m", cumulative_pitch_deviation_m,
                       None)
        zeros = np.zeros(F.size)
        return cls(F - np.roll(F, 1),
                   zeros if profile_slope_deviation_m is None else profile_slope_deviation_m,
                   zeros if profile_form_deviation_m is None else profile_form_deviation_m,
                   runout_m, runout_phase_rad)

    # --- derived ------------------------------------------------------------
    @property
    def teeth(self) -> int:
        return int(self.single_pitch_deviation_m.size)

    @property
    def cumulative_pitch_deviation_m(self) -> np.ndarray:
        """(z,) flank position error of each tooth along the reference circle: the running
        sum of the single pitch deviations, mean removed. Its span is ISO's F_p."""
        c = np.cumsum(self.single_pitch_deviation_m)
        return c - c.mean()

    @property
    def is_zero(self) -> bool:
        return not (np.any(self.single_pitch_deviation_m) or np.any(self.profile_slope_deviation_m)
                    or np.any(self.profile_form_deviation_m) or self.runout_m)

    def profile_error_m(self, tooth, roll_fraction) -> np.ndarray:
        """Profile deviation of ``tooth`` at roll position ``u`` (0 start of active profile,
        1 tip) along the flank normal: ``slope (u - 1/2) + form ((2u - 1)^2 - 1/3)``."""
        u = np.asarray(roll_fraction, dtype=float)
        t = np.asarray(tooth)
        return (self.profile_slope_deviation_m[t] * (u - 0.5)
                + self.profile_form_deviation_m[t] * ((2.0 * u - 1.0) ** 2 - 1.0 / 3.0))

    def runout_error_m(self, gear_angle_rad) -> np.ndarray:
        """The eccentricity's error along the line of action at gear angle(s) ``theta``."""
        return 0.5 * self.runout_m * np.cos(np.asarray(gear_angle_rad, dtype=float)
                                            + self.runout_phase_rad)


def composite_error_m(pair: GearPair, pinion: GearDeviations, wheel: GearDeviations,
                      pinion_tooth, wheel_tooth, roll_fraction, pinion_angle_rad) -> np.ndarray:
    """Composite error (m, along the line of action, positive = material missing) of the pair
    of ``pinion_tooth`` and ``wheel_tooth`` whose contact is at ``roll_fraction`` of the
    pinion's active profile (0 where a pinion tooth enters mesh, at ``contact_start_m``; the
    wheel's roll position is ``1 - u``), at pinion angle ``pinion_angle_rad``.

    ``cos(alpha_0) (F_p1[tp] + F_p2[tw]) + profile_1(tp, u) + profile_2(tw, 1 - u)
    + runout_1(theta_1) + runout_2(theta_1 Z1 / Z2)``: :func:`tooth_pair_error_m` plus
    :func:`runout_pair_error_m`, in that order.
    """
    r1, r2 = runout_pair_error_m(pair, pinion, wheel, pinion_angle_rad)
    return tooth_pair_error_m(pair, pinion, wheel, pinion_tooth, wheel_tooth, roll_fraction) + r1 + r2


def tooth_pair_error_m(pair: GearPair, pinion: GearDeviations, wheel: GearDeviations,
                       pinion_tooth, wheel_tooth, roll_fraction) -> np.ndarray:
    """The teeth's part of :func:`composite_error_m`: ``cos(alpha_0) (F_p1[tp] + F_p2[tw])
    + profile_1(tp, u) + profile_2(tw, 1 - u)`` (arguments broadcast together)."""
    u = np.asarray(roll_fraction, dtype=float)
    tp, tw = np.asarray(pinion_tooth), np.asarray(wheel_tooth)
    # pitch arcs on the reference circle -> line of action (base-circle arc): r_b / r = cos(alpha_0)
    loa = math.cos(pair.pressure_angle_rad)
    e = loa * (pinion.cumulative_pitch_deviation_m[tp] + wheel.cumulative_pitch_deviation_m[tw])
    return e + pinion.profile_error_m(tp, u) + wheel.profile_error_m(tw, 1.0 - u)


def runout_pair_error_m(pair: GearPair, pinion: GearDeviations, wheel: GearDeviations,
                        pinion_angle_rad) -> tuple[np.ndarray, np.ndarray]:
    """The runouts' part of :func:`composite_error_m` at pinion angle(s) ``theta_1``:
    ``(runout_1(theta_1), runout_2(theta_1 Z1 / Z2))``. It does not depend on which teeth
    are in contact, so a table of every pair can take it once per angle."""
    theta1 = np.asarray(pinion_angle_rad, dtype=float)
    return (pinion.runout_error_m(theta1),
            wheel.runout_error_m(theta1 * (pair.pinion.teeth / pair.wheel.teeth)))


def _rng(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(positive_int("", "seed", seed, minimum=0))


def _accepted(draw, ok, what: str):
    for _ in range(_MAX_TRIES):
        x = draw()
        if ok(x):
            return x
    raise RuntimeError(f"draw_deviations: no {what} within tolerance in {_MAX_TRIES} draws")


def draw_deviations(gear: Gear, grade: int, seed) -> GearDeviations:
    """Random deviations of a ``gear`` that passed inspection to ISO 1328-1:2013 class ``grade``.

    The model (each part in units of its tolerance T, unrounded, so the same ``seed`` gives
    deviations exactly ``sqrt(2)`` times larger one class up):

    - every deviation is normal with standard deviation ``T / 2.5`` (about 1.2 % of single
      values beyond T: a process capability ``Cp = 2T / 6 sigma = 0.83``, so that the
      inspected gears "just meet" the class), and a drawn gear is **kept only if it meets
      every tolerance** (redrawn otherwise): the population a class-``A`` inspection passes;
    - runout: the eccentricity vector has independent normal components of standard deviation
      ``F_rT / 6``, so ``F_r = 2 |e|`` is Rayleigh with ``P(F_r > F_rT) = exp(-4.5)``; its phase
      is uniform. Kept if ``F_r <= F_rT``;
    - pitch: the flank positions are independent, normal with ``f_pT / (2.5 sqrt 2)``, so each
      single pitch deviation (a difference of two) has ``f_pT / 2.5``. Kept if every
      ``|f_p| <= f_pT`` and the span of the cumulative deviation plus ``F_r`` is within
      ``F_pT``: an eccentricity adds a once-per-turn wave of span ``F_r`` to the measured
      cumulative pitch, so this keeps the gear's measured ``F_p`` within ``F_pT`` whatever
      the phase. (The wave itself enters the mesh through the runout term, not twice.);
    - profile: slope and form amplitude per tooth = a per-gear (tool setting) part plus a
      per-tooth part, each normal with ``T / (2.5 sqrt 2)``. Kept if every
      ``|slope| <= f_HaT``, ``|form| <= f_faT`` and each tooth's total profile deviation
      (peak-to-valley of the trace) ``<= F_aT``.

    ``seed`` is an integer or a ``numpy.random.Generator``. Sources: the tolerances of
    :func:`iso1328_tolerances`, read as ISO 1328-1:2013 reads them, as acceptance limits (a
    gear is of class A when every measured deviation is within its class-A tolerance). The
    normal scatter, its 2.5-sigma scale and the per-gear/per-tooth split of the profile
    deviations are this model's assumptions, not the standard's.
    """
    a = _check_grade(grade)
    t5 = _class5_tolerances_um(gear)          # work in class-5 µm: scale-free acceptance
    rng = _rng(seed)
    z = gear.teeth

    sx = t5["single_pitch_m"] / (_SIGMAS * math.sqrt(2.0))

    def pitch_and_runout():
        return rng.normal(0.0, t5["runout_m"] / 6.0, size=2), rng.normal(0.0, sx, size=z)

    def pitch_ok(draw):
        ecc, x = draw
        fr = 2.0 * math.hypot(*ecc)
        f = x - np.roll(x, 1)
        return (fr <= t5["runout_m"] and np.abs(f).max() <= t5["single_pitch_m"]
                and np.ptp(x) + fr <= t5["cumulative_pitch_m"])

    # runout and pitch are kept or redrawn together: the eccentricity takes part of F_pT
    ecc, positions = _accepted(pitch_and_runout, pitch_ok, "pitch and runout")
    fr = 2.0 * math.hypot(*ecc)
    phase = math.atan2(ecc[1], ecc[0])

    u = np.linspace(0.0, 1.0, 201)
    line, bowl = u - 0.5, (2.0 * u - 1.0) ** 2 - 1.0 / 3.0

    def profile():
        s = np.array([t5["profile_slope_m"], t5["profile_form_m"]])[:, None] / (_SIGMAS * math.sqrt(2.0))
        return s * (rng.normal(size=(2, 1)) + rng.normal(size=(2, z)))

    def profile_ok(p):
        trace = p[0][:, None] * line + p[1][:, None] * bowl
        return (np.abs(p[0]).max() <= t5["profile_slope_m"] and np.abs(p[1]).max() <= t5["profile_form_m"]
                and np.ptp(trace, axis=1).max() <= t5["profile_total_m"])

    prof = _accepted(profile, profile_ok, "profile")
    um = 1e-6 * math.sqrt(2.0) ** (a - 5)     # class-5 µm -> class-A metres
    return GearDeviations.from_cumulative_pitch(positions * um, prof[0] * um, prof[1] * um,
                                                runout_m=fr * um, runout_phase_rad=phase)


def draw_pair_deviations(pair: GearPair, grade, seed) -> tuple[GearDeviations, GearDeviations]:
    """``(pinion, wheel)`` deviations drawn by :func:`draw_deviations` from independent streams
    spawned from ``seed``; ``grade`` is one class for both or a ``(pinion, wheel)`` pair."""
    grades = tuple(grade) if isinstance(grade, (tuple, list)) else (grade, grade)
    if len(grades) != 2:
        raise error("", "grade", grade, "must be one class or a (pinion, wheel) pair of classes")
    s = np.random.SeedSequence(positive_int("", "seed", seed, minimum=0))
    rp, rw = (np.random.default_rng(c) for c in s.spawn(2))
    return (draw_deviations(pair.pinion, grades[0], rp), draw_deviations(pair.wheel, grades[1], rw))


def deviation_magnitudes(dev: GearDeviations) -> dict[str, float]:
    """The size of one gear's deviations (m), as an inspection report would give them:

    ``single_pitch_max_m`` max |f_p|; ``cumulative_pitch_span_m`` the span (max - min) of
    the cumulative pitch deviation, ISO's F_p without the eccentricity's wave;
    ``runout_m`` F_r; ``profile_rms_m`` the RMS of the profile deviation over the teeth and
    the active profile: for slope ``s`` and form ``f`` of a tooth the mean square over
    ``u`` in [0, 1] is ``s^2 / 12 + 4 f^2 / 45`` (the two shapes are orthogonal;
    ``var (u - 1/2) = 1/12`` and, with ``x = 2u - 1`` uniform on [-1, 1],
    ``E[(x^2 - 1/3)^2] = 1/5 - 1/9 = 4/45``).
    """
    s, f = dev.profile_slope_deviation_m, dev.profile_form_deviation_m
    return {"single_pitch_max_m": float(np.abs(dev.single_pitch_deviation_m).max()),
            "cumulative_pitch_span_m": float(np.ptp(dev.cumulative_pitch_deviation_m)),
            "runout_m": float(dev.runout_m),
            "profile_rms_m": float(math.sqrt(np.mean(s ** 2 / 12.0 + 4.0 * f ** 2 / 45.0)))}
