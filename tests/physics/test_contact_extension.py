"""Corner contact (``mesh_stiffness(contact_extension="loaded")``) against independent
geometry and against what it must do to the TVMS and the transmission error (issue #14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import corner_gap_m, extended_contact_fraction, mesh_stiffness

PAIR = gear_pair_preset("seed_19_48")


def _rot(p, c, a):
    """Rotate point p by angle a about centre c."""
    ca, sa = math.cos(a), math.sin(a)
    v = np.asarray(p) - c
    return c + np.array([ca * v[0] - sa * v[1], sa * v[0] + ca * v[1]])


def _involute(rb, phi_c, s_c):
    """The involute drawn by unwinding a string from a base circle (radius rb, centre 0):
    P(phi) = B(phi) + rb (phi0 - phi) t(phi) (dP/dphi = rb (phi0 - phi) B/rb: normal to the
    string t), through the point at distance s_c from the tangent point at angle phi_c
    along t(phi_c) (so its normal there is that base tangent)."""
    phi0 = phi_c + s_c / rb

    def p(phi):
        b = rb * np.array([math.cos(phi), math.sin(phi)])
        t = np.array([-math.sin(phi), math.cos(phi)])
        return b + rb * (phi0 - phi) * t
    return p


def _distance(point, curve, phi_c, centre, angle):
    """Euclidean distance from ``point`` to ``curve`` (drawn about ``centre``, then rotated by
    ``angle`` about it): the foot of the perpendicular, (P(phi) - q) . P'(phi) = 0, by brentq
    near the parameter ``phi_c`` (the point is brought into the curve's frame)."""
    q = _rot(point, centre, -angle) - centre
    dp = lambda phi: (curve(phi + 1e-7) - curve(phi - 1e-7)) / 2e-7
    h = lambda phi: float(np.dot(curve(phi) - q, dp(phi)))
    phi = brentq(h, phi_c - 0.05, phi_c + 0.05, xtol=1e-15)
    return float(np.hypot(*(curve(phi) - q)))


def _brute_force_gap(eps, at_start):
    """World frame, pinion (centre 0) counter-clockwise, wheel (centre (a, 0)) clockwise:
    the tip corner and the mating flank, each moved rigidly by its own gear's rotation."""
    p, w = PAIR.pinion, PAIR.wheel
    alpha, a = PAIR.pressure_angle_rad, PAIR.center_distance_m
    ratio = w.teeth / p.teeth
    o1, o2 = np.zeros(2), np.array([a, 0.0])
    d = np.array([math.sin(alpha), math.cos(alpha)])
    t1 = p.base_radius_m * np.array([math.cos(alpha), -math.sin(alpha)])
    if at_start:   # wheel tip corner C on the line of action: |C - O2| = wheel tip radius
        # the root between T1 and the pitch point (the other lies beyond T2)
        s = brentq(lambda s: np.hypot(*(t1 + s * d - o2)) - w.addendum_radius_m,
                   0.0, p.base_radius_m * math.tan(alpha), xtol=1e-16)
        corner = t1 + s * d
        flank = _involute(p.base_radius_m, -alpha, s)
        psi = -eps                                   # pinion angle before the start
        moved = _rot(corner, o2, -psi / ratio)        # wheel turns the other way
        return _distance(moved, flank, -alpha, o1, psi)
    s = math.sqrt(p.addendum_radius_m ** 2 - p.base_radius_m ** 2)
    corner = t1 + s * d                               # pinion tip corner at the end of contact
    s2 = PAIR.line_of_action_m - s                    # from the wheel's tangent point T2
    flank = _involute(w.base_radius_m, math.pi - alpha, s2)
    psi = eps
    moved = _rot(corner, o1, psi)
    return _distance(moved, flank, math.pi - alpha, o2, -psi / ratio)


@pytest.mark.parametrize("at_start", [True, False])
def test_corner_gap_matches_a_brute_force_distance_to_the_unwound_involute(at_start):
    for eps in (1e-3, 3e-3, 6e-3, 1.2e-2):
        g = corner_gap_m(PAIR, eps, at_start)
        assert g > 0
        assert g == pytest.approx(_brute_force_gap(eps, at_start), rel=1e-6, abs=1e-12)
    # second order: conjugate action leaves no first-order gap
    assert abs(corner_gap_m(PAIR, 0.0, at_start)) < 1e-15
    g1, g2 = corner_gap_m(PAIR, 1e-3, at_start), corner_gap_m(PAIR, 2e-3, at_start)
    assert g2 / g1 == pytest.approx(4.0, rel=0.02)


def test_extension_fraction_zero_load_and_square_root_law():
    k = mesh_stiffness(PAIR)
    z = extended_contact_fraction(PAIR, 0.0, k)
    assert z["start_mesh_periods"] == 0.0 and z["end_mesh_periods"] == 0.0
    a = extended_contact_fraction(PAIR, 11.9, k)
    b = extended_contact_fraction(PAIR, 47.6, k)
    for end in ("start", "end"):   # gap ~ eps^2 and delta ~ T: extension ~ sqrt(T)
        assert b[f"{end}_mesh_periods"] / a[f"{end}_mesh_periods"] == pytest.approx(2.0, rel=0.05)
    # gap at the extension = the single-pair deflection F / k_min (both ends)
    delta = 11.9 / PAIR.pinion.base_radius_m / k.stiffness_n_per_m.min()
    for end, at_start in (("start", True), ("end", False)):
        eps = a[f"{end}_mesh_periods"] * PAIR.mesh_period_rad
        assert corner_gap_m(PAIR, eps, at_start) == pytest.approx(delta, rel=1e-6)
    assert a["start_mesh_periods"] == pytest.approx(0.0235, abs=5e-4)
    assert a["end_mesh_periods"] == pytest.approx(0.0370, abs=5e-4)
    old = extended_contact_fraction(PAIR, 11.9, k, end_deflection="double")
    assert old["end_mesh_periods"] == pytest.approx(0.0274, abs=5e-4)


def test_loaded_table_zero_load_is_the_plain_table_and_options_are_checked():
    k = mesh_stiffness(PAIR)
    z = mesh_stiffness(PAIR, contact_extension="loaded", torque_nm=0.0)
    np.testing.assert_array_equal(z.stiffness_n_per_m, k.stiffness_n_per_m)
    with pytest.raises(ValueError, match="torque_nm"):
        mesh_stiffness(PAIR, contact_extension="loaded")
    with pytest.raises(ValueError, match="contact_extension"):
        mesh_stiffness(PAIR, contact_extension="ramp", torque_nm=1.0)


def test_loaded_table_keeps_the_mean_is_continuous_and_ramps_only_over_the_extension():
    n = 256
    k = mesh_stiffness(PAIR, points_per_mesh=n).stiffness_n_per_m
    e = mesh_stiffness(PAIR, points_per_mesh=n, contact_extension="loaded",
                       torque_nm=11.9).stiffness_n_per_m
    assert e.mean() == pytest.approx(k.mean(), rel=0.03)          # +1.6 %: more contact
    assert np.all(e >= k * (1 - 1e-12))                            # contact only added
    step = lambda v: np.max(np.abs(np.diff(np.append(v, v[0])))) / k.mean()
    assert step(k) > 0.45 and step(e) < 0.12                       # the 50 % step becomes a ramp
    # per mesh, the changed samples are the two ramps (start + end extension, grid-rounded)
    f = extended_contact_fraction(PAIR, 11.9)
    per_mesh = np.count_nonzero(e != k) / PAIR.pinion.teeth
    expect = (f["start_mesh_periods"] + f["end_mesh_periods"]) * n
    assert abs(per_mesh - expect) <= 2.0
    # a pitted tooth keeps its loss of stiffness with the extension on
    from gearml.physics.faults import random_pitted_tooth
    tooth = random_pitted_tooth(PAIR, severity=0.25, radius_m=0.8e-3, depth_m=0.4e-3, seed=0)
    kp = mesh_stiffness(PAIR, [tooth], contact_extension="loaded", torque_nm=11.9)
    assert kp.mean_n_per_m < mesh_stiffness(PAIR, contact_extension="loaded", torque_nm=11.9).mean_n_per_m


@pytest.mark.parametrize("torque_nm, max_ratio", [(11.9, 0.9), (47.6, 0.7)])
def test_quasi_static_transmission_error_is_smoother(torque_nm, max_ratio):
    """TE = F / k_t over one revolution: less mesh-harmonic content above the 3rd."""
    force = torque_nm / PAIR.pinion.base_radius_m
    z = PAIR.pinion.teeth
    rss = {}
    for ext in ("none", "loaded"):
        te = force / mesh_stiffness(PAIR, contact_extension=ext, torque_nm=torque_nm).stiffness_n_per_m
        amp = np.abs(np.fft.rfft(te - te.mean())) * 2 / te.size
        rss[ext] = math.sqrt(float(np.sum(amp[z * np.arange(4, 41)] ** 2)))
    assert rss["loaded"] < max_ratio * rss["none"]
