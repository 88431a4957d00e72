r"""Which pinion tooth: locating a tooth fault in the time-synchronous average.

Convention (the one the simulator, the manifests and ``gearml.predict`` share)
-----------------------------------------------------------------------------
* Angles are **pinion-shaft angles in degrees, in the direction of rotation, from the
  tach's once-per-revolution mark**: the TSA's origin (:func:`gearml.features.tsa.reference_marks`
  starts every revolution at a tach edge). Without a tach there is no such origin, and no
  tooth is named.
* **Pinion tooth k** (k = 0 .. Z-1) is the k-th tooth to enter the mesh after the mark:
  it engages at ``θ = k · 360° / Z`` (tooth 0 engages as the mark passes the sensor). On
  the gear body the count therefore runs *against* the direction of rotation. This is
  :class:`gearml.physics.faults.PittedTooth` ``tooth`` and the manifest's ``faulty_tooth``.
* The **window of tooth k** is the mesh period centred one mesh period after its
  engagement, ``θ ∈ [(k + ½), (k + 1½)) · 360° / Z``
  (:data:`TOOTH_WINDOW_START_MESH_PERIODS`). Why there: a pit near the pitch line lowers
  the tooth's stiffness from where the contact passes it (the pitch point is 0.87 mesh
  periods after engagement on ``seed_19_48``; the pits the designs draw sit 0.6-1.3) until
  the tooth leaves (contact ratio 1.65), and the change is largest where the tooth carries
  the load alone (0.65-1.0); measured on the 240 moderate-and-worse pitted recordings of
  ``demo_units``, the energy of the whitened baseline difference peaks a median 0.97 mesh
  periods after the pitted tooth's engagement (quartiles 0.79 / 1.08;
  ``benchmarks/localization_accuracy.py --experiment demo_units --split all``). A window starting at the engagement (the
  plain ``floor(θ Z / 360°)`` sector) splits that energy between tooth k and k+1.

Scores
------
The input is a whitened spectrum: the recording's TSA minus its unit's healthy baseline
(:func:`gearml.features.baseline.whitened_difference`, the *baseline-relative* form), or,
without a baseline, the TSA's non-mesh orders (:func:`gearml.features.tsa.whitened_residual`,
*cold*; a real gear's own pitch errors look like a fault there). Each order is weighted by
the unit's transfer shape (``transfer_gain``: a pit's transient rings where the mesh
excitation rings, the matched filter's weighting in frequency), taken back to the angle
domain, and squared. Tooth k's score is the energy in its window as a z-score against the
noise (mean ``n c(0)``, variance ``2 n Σ c(τ)²``, ``c`` the autocovariance of the weighted
noise; the energy detector for a signal of unknown shape confined to the window). The named
tooth is the highest score; the runner-up is the second; the event angle is the energy
centroid inside the named tooth's window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearml.common.checks import positive_int, require
from gearml.features.baseline import TSABaseline, whitened_difference, window_energy_z
from gearml.features.modulation import ModulationSubspace, modulation_tooth_z
from gearml.features.tsa import TSAResult, whitened_residual

__all__ = ["TOOTH_WINDOW_START_MESH_PERIODS", "ToothLocation", "locate_tooth", "tooth_energy_z",
           "tooth_of_angle", "tooth_windows"]

#: tooth k's window starts this many mesh periods after its engagement (module docstring)
TOOTH_WINDOW_START_MESH_PERIODS = 0.5


@dataclass(frozen=True)
class ToothLocation:
    """Where a tooth fault sits in one recording (:func:`locate_tooth`)."""

    tooth: int                 #: the named pinion tooth (the module's convention)
    angle_deg: float           #: pinion angle of the event (energy centroid in its window), from the mark
    runner_up: int             #: the tooth with the second-highest score
    scores: tuple[float, ...]  #: (Z,) energy z-score of every tooth's window, tooth 0 first
    #: "baseline" (TSA minus the unit's baseline), "subspace" (the same, scored by the learned
    #: modulation subspace) or "residual" (cold)
    method: str

    @property
    def score(self) -> float:
        """The named tooth's z-score."""
        return self.scores[self.tooth]

    @property
    def runner_up_score(self) -> float:
        return self.scores[self.runner_up]


def tooth_of_angle(angle_deg: float, teeth: int,
                   start_mesh_periods: float = TOOTH_WINDOW_START_MESH_PERIODS) -> int:
    """The pinion tooth whose window holds pinion angle ``angle_deg`` (from the mark)."""
    z = positive_int("", "teeth", teeth, 1)
    return int(math.floor(float(angle_deg) / 360.0 * z - start_mesh_periods)) % z


def tooth_windows(n: int, teeth: int, start_mesh_periods: float = TOOTH_WINDOW_START_MESH_PERIODS) -> np.ndarray:
    """(n,) tooth index of each of ``n`` equally spaced angles of one revolution (sample i at
    ``360° i / n`` from the mark)."""
    z = positive_int("", "teeth", teeth, 1)
    n = positive_int("", "n", n, z)
    return np.floor(np.arange(n) * z / n - start_mesh_periods).astype(int) % z


def tooth_energy_z(white, noise_power, gain, n: int, teeth: int,
                   start_mesh_periods: float = TOOTH_WINDOW_START_MESH_PERIODS) -> tuple[np.ndarray, np.ndarray]:
    """``(z, energy)``: every tooth window's energy z-score and the weighted signal's
    energy at each of the ``n`` angles.

    ``white``, ``noise_power``, ``gain``: rfft-layout arrays of one length (``n // 2 + 1``)
    for a grid of ``n`` angles a revolution: the whitened spectrum, the noise power each bin
    carries in it (1 where a whitened order is kept, 0 where it is left out) and the
    weight of each bin.
    """
    white = np.asarray(white, complex)
    noise_power = np.asarray(noise_power, float)
    gain = np.asarray(gain, float)
    require(white.shape == noise_power.shape == gain.shape == (n // 2 + 1,), "", "white", white.shape,
            f"white, noise_power and gain must have n // 2 + 1 = {n // 2 + 1} bins")
    return window_energy_z(white, noise_power, gain, tooth_windows(n, teeth, start_mesh_periods), teeth)


def _centroid_deg(energy: np.ndarray, tooth: int, teeth: int, start: float) -> float:
    """Energy centroid of tooth ``tooth``'s window, degrees from the mark (in [0, 360))."""
    n = energy.size
    u = np.arange(n) * teeth / n - start           # mesh periods past tooth 0's window start
    rel = (u - tooth) % teeth                      # position in tooth's window: [0, 1) inside
    inside = rel < 1.0
    e = energy[inside]
    pos = rel[inside].mean() if e.sum() <= 0 else float(np.sum(e * rel[inside]) / e.sum())
    return float(((tooth + start + pos) * 360.0 / teeth) % 360.0)


def locate_tooth(result: TSAResult, teeth: int, baseline: TSABaseline | None = None,
                 start_mesh_periods: float = TOOTH_WINDOW_START_MESH_PERIODS,
                 subspace: ModulationSubspace | None = None) -> ToothLocation | None:
    """The pinion tooth that a fault sits on, in the module's convention, from the pinion TSA
    ``result`` (revolutions starting at the tach mark) and, if given, the unit's healthy
    ``baseline`` at this operating point; None when the noise cannot be estimated (fewer
    than 2 revolutions). ``teeth``: the pinion's tooth count.

    With a ``baseline`` and a learned ``subspace`` (a model trained with
    ``features.modulation``) the scores are the matched-subspace z-scores of
    :func:`gearml.features.modulation.modulation_tooth_z` instead of the window energies
    (method ``subspace``; the event angle is still the energy centroid in the named
    tooth's window). On the ``fleet`` test units it names the right tooth more often: top-1
    0.891 vs 0.839 for moderate and worse pits at >= 10 dB, 0.425 vs 0.283 for slight pits at
    20 dB (``benchmarks/localization_accuracy.py``)."""
    z = positive_int("", "teeth", teeth, 2)
    if result.n_averages < 2:
        return None
    if baseline is not None:
        wd = whitened_difference(result, baseline, z)
        k = wd.white.size + 1
        n = 2 * k                                   # no kept order is the grid's Nyquist order
        white, power, gain = (np.zeros(k + 1, complex), np.zeros(k + 1), np.zeros(k + 1))
        white[1:k], power[1:k], gain[1:k] = wd.white, 1.0, wd.transfer_gain
        method = "baseline" if subspace is None else "subspace"
    else:
        wr = whitened_residual(result, z)
        if wr is None:
            return None
        n = wr.samples_per_rev
        white, gain = wr.white, wr.transfer_gain
        power = (np.abs(white) > 0).astype(float)
        method = "residual"
    scores, energy = tooth_energy_z(white, power, gain, n, z, start_mesh_periods)
    if method == "subspace":
        scores = modulation_tooth_z(wd.white, baseline.spectrum, wd.noise, z, subspace)
    if not np.all(np.isfinite(scores)):
        return None
    order = np.argsort(-scores, kind="stable")
    best, second = int(order[0]), int(order[1])
    return ToothLocation(best, _centroid_deg(energy, best, z, start_mesh_periods), second,
                         tuple(float(v) for v in scores), method)
