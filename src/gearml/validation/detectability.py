"""The best detection any model could reach on a dataset (``python -m gearml.detectability``).

For each recording of a generated dataset's split the simulator is re-run twice without
noise: the recording itself (``f``) and its healthy twin (``h``: the same operating point,
speed wobble, start angle, housing resonances, gear deviations (``errors: iso1328``: the same
ISO 1328 classes and deviation seed, so the same pitch, profile and runout errors) and seed,
no fault). The dataset's noise is
white and Gaussian with ``sigma = rms(f) * 10**(-snr_db / 20)`` (as in
:func:`gearml.signals.sensor.add_white_noise`), so telling ``f + noise`` from ``h + noise``
is the classic detection of a *known* signal in white Gaussian noise: the likelihood-ratio
test (a matched filter on ``f - h``) is optimal (Neyman-Pearson) and its deflection is
``d = ||f - h|| / sigma``. Its detection probability at false-alarm rate ``alpha`` is
``Phi(d - z_(1-alpha))``, so at equal error rates its balanced accuracy is ``Phi(d / 2)``.

**Baseline-relative monitoring** (a unit's own healthy recordings given, ``n_baseline`` of
them at the recording's operating point): the healthy waveform ``h`` is then not known but
observed, ``B`` times, each with its own noise of ``sigma_h = rms(h) 10**(-snr_db/20)``. The
optimal test on ``x - mean(baseline)`` sees the fault signature ``f - h`` in white noise of
variance ``sigma² + sigma_h² / B``, so its deflection is
``d_rel = ||f - h|| / sqrt(sigma² + sigma_h² / B)`` (about ``d / sqrt(1 + 1/B)``), with the
same formulas for its AUROC and balanced accuracy (:func:`baseline_relative_deflection`).

**Grading** (:func:`grading_deflections`): on a unit's trajectory, telling a state from the
next one at the same operating point is the known-signal test between the two noiseless
recordings under identical conditions, ``d = ||f_(k+1) - f_k|| / sigma`` (``f_k``: the later
recording's twin with the earlier state's pits); ``Phi(d / 2)`` bounds the accuracy of that
pairwise decision, hence of grading between those neighbouring grades.

**Grading from the stiffness change** (:func:`grading_ceiling`): in this simulator a pit
reaches the vibration only through the mesh stiffness, and every other draw of a recording
(housing, operating point, wobble, noise) is independent of the pits, so the grade reaches
the vibration only through each state's stiffness change ``dk(theta)`` over the pitted
tooth's engagement (the data-processing inequality: grade -> layout -> dk -> vibration). A
grader given ``dk`` exactly, cross-validated over folds of whole units, measures what that
allows; the 1-nearest-neighbour error ``R_NN`` beside it bounds the Bayes error from below,
asymptotically ``R* >= R_NN / 2`` for small errors (Cover & Hart 1967, IEEE Trans. Inf.
Theory 13(1)). What it leaves out, so it is a ceiling and not a target: the transfer path,
the dynamics and the noise between the mesh and the accelerometer.

A real detector knows neither the fault's waveform nor the nuisance parameters, so these
figures are upper bounds (in expectation over the design's nuisance distribution): a
target above them cannot be met by any model on that data, only by changing the data
(SNR, recording length, fault sizes).

    python -m gearml.detectability data=paper_full [split=test] [max_recordings=200]
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
from scipy.special import ndtr, ndtri
from gearml.common.atomic import atomic_write_parquet
from gearml.common.config import from_dict, without_runtime
from gearml.datasets.config import DataConfig
from gearml.datasets.feature_cache import OPERATING_POINT
from gearml.datasets.design import spec_faults, spec_input, spec_pair_and_dynamics, spec_sensor
from gearml.datasets.store import open_dataset
from gearml.features.baseline import tsa_spectrum
from gearml.features.tsa import reference_marks, time_synchronous_average
from gearml.physics.faults import Pit, PittedTooth
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness
from gearml.signals.simulate import simulate_batch

__all__ = ["GradingCeiling", "baseline_relative_deflection", "grading_bound_table", "grading_ceiling",
           "grading_deflections", "grading_from_stiffness", "stiffness_changes",
           "run_to_run_pairs", "run_to_run_table", "DetectabilityConfig", "DetectabilityConfigError", "bound", "known_signal_auroc", "known_signal_balanced_accuracy", "known_signal_detection_probability",
           "pooled_balanced_accuracy_bound", "deflections", "bound_table", "noiseless_signatures", "noiseless_twins", "spec_from_manifest_row"]


def known_signal_detection_probability(deflection, false_alarm_rate):
    """Detection probability of the optimal test for a known signal in white Gaussian noise.

    ``deflection`` is ``||f - h|| / sigma`` (dimensionless), ``false_alarm_rate`` in (0, 1).
    """
    d = np.asarray(deflection, float)
    return ndtr(d - ndtri(1.0 - np.asarray(false_alarm_rate, float)))


def known_signal_balanced_accuracy(deflection):
    """Best balanced accuracy of one known-signal test: ``Phi(d / 2)`` (equal error rates)."""
    return ndtr(np.asarray(deflection, float) / 2.0)


def known_signal_auroc(deflection):
    """AUROC of the optimal known-signal test, ``Phi(d / sqrt(2))``: its score is Gaussian
    with unit variance under both hypotheses, means ``d`` apart. Over many recordings with
    one score, AUROC = mean_i P(score_i > score_healthy) <= mean_i Phi(d_i / sqrt(2))."""
    return ndtr(np.asarray(deflection, float) / math.sqrt(2.0))


def baseline_relative_deflection(diff_norm, sigma, sigma_baseline, n_baseline):
    """Deflection of the optimal test when the healthy waveform is known only through
    ``n_baseline`` recordings of it, each with white noise of ``sigma_baseline``:
    ``||f - h|| / sqrt(sigma² + sigma_baseline² / B)``; ``diff_norm`` is ``||f - h||``.
    ``n_baseline`` 0 gives NaN (no baseline: the task is cold)."""
    b = np.asarray(n_baseline, float)
    var = np.asarray(sigma, float) ** 2 + np.asarray(sigma_baseline, float) ** 2 / np.where(b > 0, b, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(var > 0, np.asarray(diff_norm, float) / np.sqrt(var), np.inf)
    return np.where(b > 0, d, np.nan)


def pooled_balanced_accuracy_bound(deflections, n_grid: int = 2001) -> float:
    """Upper bound on the balanced accuracy of one detector over many faulty recordings.

    One threshold is shared by all recordings, so one false-alarm rate ``alpha`` on the
    healthy ones: the bound is ``max_alpha [(1 - alpha) + mean_i Phi(d_i - z_(1-alpha))] / 2``
    (each term by Neyman-Pearson), never above the mean of the per-recording ``Phi(d_i / 2)``.
    """
    d = np.asarray(deflections, float)
    if d.size == 0:
        raise ValueError("deflections = []: need at least one faulty recording")
    z = np.linspace(-8.0, 8.0, n_grid)[:, None]     # threshold in units of sigma
    tnr = ndtr(z[:, 0])
    tpr = ndtr(d[None, :] - z).mean(axis=1)
    return float(np.max((tnr + tpr) / 2.0))


def noiseless_twins(jobs: list[tuple[dict, tuple]], dynamics: dict, batch_size: int, progress: bool,
                     desc: str):
    """For each ``(spec, twin_faults)``: the spec's recording and its twin with ``twin_faults``
    instead of its own faults, both simulated without noise (the noise is what the bounds are
    taken against), in batches; yields ``(spec, f, twin)`` acceleration arrays in order."""
    if not jobs:
        return
    pair, params = spec_pair_and_dynamics(jobs[0][0]["gear_pair"], dynamics)
    method, step_s = dynamics["method"], dynamics.get("step_s")
    it = range(0, len(jobs), batch_size)
    if progress:
        from tqdm import tqdm
        it = tqdm(it, desc=desc, unit="batch")
    for b0 in it:
        chunk = jobs[b0:b0 + batch_size]
        items = []
        for s, twin_faults in chunk:
            sensor = dataclasses.replace(spec_sensor(s), snr_db=None)
            items += [spec_input(s, pair, params, sensor=sensor),
                      spec_input(s, pair, params, faults=twin_faults, sensor=sensor)]
        recs = simulate_batch(items, chunk[0][0]["duration_s"], chunk[0][0]["fs_hz"],
                              method=method, step_s=step_s)
        for i, (s, _) in enumerate(chunk):
            yield s, recs[2 * i].signals["acceleration_m_s2"], recs[2 * i + 1].signals["acceleration_m_s2"]


def _noise_sigma(rms: float, snr) -> float:
    """The dataset's white-noise sigma for a recording of ``rms`` at ``snr`` dB (0: noiseless)."""
    return rms * 10.0 ** (-float(snr) / 20.0) if snr is not None and not _isnan(snr) else 0.0


def deflections(specs: list[dict], dynamics: dict, batch_size: int = 16,
                progress: bool = False) -> pd.DataFrame:
    """Deflection ``||f - h|| / sigma`` of every faulty spec (dataset design rows).

    ``dynamics`` is the dataset config's ``dynamics`` group (preset, method, step_s).
    Returns one row per spec with ``rms_m_s2``, ``diff_rms_m_s2``, ``sigma_m_s2`` and
    ``deflection`` (healthy specs are skipped: they have no twin to differ from).
    """

    faulty = [s for s in specs if s["fault_type"] != "healthy"]
    if not faulty:
        raise ValueError("no faulty recordings in the selection: nothing to bound")
    rows = []
    # each faulty recording against its healthy twin (no faults)
    for s, f, h in noiseless_twins([(s, ()) for s in faulty], dynamics, batch_size, progress, "noiseless twins"):
        rms = float(np.sqrt(np.mean(f ** 2)))
        snr = s.get("snr_db")
        sigma = _noise_sigma(rms, snr)
        diff = float(np.linalg.norm(f - h))
        # the baseline's noise is referenced to the healthy recording's own RMS
        sigma_h = float(np.sqrt(np.mean(h ** 2))) * sigma / rms if rms > 0 else 0.0
        n_base = int(s.get("n_baseline") or 0)
        rows.append({"recording_id": s["recording_id"], "grade": s["grade"],
                     "grade_name": s["grade_name"], "pitted_area_fraction": s["pitted_area_fraction"],
                     "speed_rpm": s["speed_rpm"], "torque_nm": s["torque_nm"],
                     "snr_db": snr, "rms_m_s2": rms, "diff_rms_m_s2": diff / math.sqrt(f.size),
                     "sigma_m_s2": sigma,
                     "deflection": diff / sigma if sigma > 0 else math.inf,
                     "n_baseline": n_base,
                     "baseline_deflection": float(baseline_relative_deflection(diff, sigma, sigma_h, n_base))})
    return pd.DataFrame(rows)


#: what makes two recordings the same unit at the same operating point (grading pairs)
_SAME_POINT = ("unit_id", *OPERATING_POINT, "replicate")


def grading_deflections(specs: list[dict], dynamics: dict, batch_size: int = 16,
                        progress: bool = False) -> pd.DataFrame:
    """Deflection ``||f_(k+1) - f_k|| / sigma`` between consecutive states of every unit's
    trajectory at each operating point (design rows with ``unit_id`` and ``state``).

    ``f_(k+1)`` is the later state's recording simulated without noise and ``f_k`` its twin
    with the earlier state's pits (same start angle, wobble, unit): the known-signal test
    between the two states under identical conditions; ``sigma`` is the later recording's
    noise. One row per pair whose grades differ (``grade_lo``, ``grade_hi``), with
    ``deflection`` and ``accuracy_bound`` = ``Phi(d / 2)``. Raises ValueError for specs
    without units.
    """
    if not specs or any("unit_id" not in s or "state" not in s for s in specs):
        raise ValueError("grading_deflections needs a units design (rows with unit_id and state)")
    groups: dict[tuple, list[dict]] = {}
    for s in specs:
        groups.setdefault(tuple(s.get(k) for k in _SAME_POINT), []).append(s)
    pairs = []
    for g in groups.values():
        g = sorted(g, key=lambda s: s["state"])
        pairs += [(lo, hi) for lo, hi in zip(g, g[1:]) if lo["grade"] != hi["grade"]]
    rows = []
    twins = noiseless_twins([(hi, spec_faults(lo)) for lo, hi in pairs], dynamics, batch_size, progress,
                             "noiseless state pairs")
    for (lo, hi), (_, f_hi, f_lo) in zip(pairs, twins):
        snr = hi.get("snr_db")
        sigma = _noise_sigma(float(np.sqrt(np.mean(f_hi ** 2))), snr)
        d = float(np.linalg.norm(f_hi - f_lo)) / sigma if sigma > 0 else math.inf
        rows.append({"unit_id": hi["unit_id"], "state_lo": lo["state"], "state_hi": hi["state"],
                     "grade_lo": lo["grade"], "grade_hi": hi["grade"],
                     "area_lo": lo["pitted_area_fraction"], "area_hi": hi["pitted_area_fraction"],
                     "speed_rpm": hi["speed_rpm"], "torque_nm": hi["torque_nm"], "snr_db": snr,
                     "deflection": d, "accuracy_bound": float(ndtr(d / 2.0))})
    return pd.DataFrame(rows)


def grading_bound_table(per_pair: pd.DataFrame) -> pd.DataFrame:
    """Per SNR and neighbouring-grade pair (``"1->2"``): ``n``, ``deflection_median`` and
    ``accuracy_bound`` (mean ``Phi(d / 2)``), plus each SNR pooled over pairs (``"all"``)."""
    out = []
    for snr, g in per_pair.groupby("snr_db", dropna=False):
        parts = [(f"{lo}->{hi}", gg) for (lo, hi), gg in g.groupby(["grade_lo", "grade_hi"])] + [("all", g)]
        for name, gg in parts:
            out.append({"snr_db": snr, "grades": name, "n": len(gg),
                        "deflection_median": float(np.median(gg.deflection)),
                        "accuracy_bound": float(np.mean(gg.accuracy_bound))})
    return pd.DataFrame(out)


#: the stiffness change kept for grading: 1.75 mesh periods from the tooth's entry (the
#: contact ratio is 1.6-1.7), every STIFFNESS_STRIDE-th of STIFFNESS_POINTS_PER_MESH a mesh
STIFFNESS_SPAN_MESH_PERIODS, STIFFNESS_STRIDE, STIFFNESS_POINTS_PER_MESH = 1.75, 4, 256


def stiffness_changes(manifest: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """``(rows, dk)``: one row per pitted ``(unit_id, state)`` of a units manifest (its pit
    layout from ``pits_json``) and its stiffness change ``(k_pitted - k_healthy) / mean(k_healthy)``
    over the pitted tooth's engagement (the pits moved to tooth 0: which tooth carries them
    says nothing of the grade), :data:`STIFFNESS_SPAN_MESH_PERIODS` long. Raises ValueError
    for a manifest without units or pitted rows."""
    if "unit_id" not in manifest or "state" not in manifest:
        raise ValueError("stiffness_changes needs a units design (rows with unit_id and state)")
    rows = (manifest[manifest.fault_type == "pitting"].drop_duplicates(["unit_id", "state"])
            .reset_index(drop=True))
    if rows.empty:
        raise ValueError("no pitted recordings: nothing to grade")
    pair = gear_pair_preset(str(rows.gear_pair.iloc[0]))
    healthy = mesh_stiffness(pair, points_per_mesh=STIFFNESS_POINTS_PER_MESH).stiffness_n_per_m
    n = int(STIFFNESS_SPAN_MESH_PERIODS * STIFFNESS_POINTS_PER_MESH)

    def change(pits_json: str) -> np.ndarray:
        tooth = PittedTooth(0, tuple(Pit(*p) for p in json.loads(pits_json)))
        k = mesh_stiffness(pair, (tooth,), points_per_mesh=STIFFNESS_POINTS_PER_MESH).stiffness_n_per_m
        return ((k - healthy) / healthy.mean())[:n:STIFFNESS_STRIDE]

    return rows, np.array([change(pj) for pj in rows.pits_json])


@dataclass(frozen=True)
class GradingCeiling:
    """What grading from the exact stiffness change reaches (:func:`grading_ceiling`), over
    the pitted grades, out of fold: ``macro_f1``, ``grade_mae``, ``area_mae`` (fraction of
    the flank), ``nn_error`` (1-nearest-neighbour grade error), on ``n_states`` pitted states
    of ``n_units`` units in ``n_folds`` folds of whole units; ``confusion`` (true x predicted)."""

    macro_f1: float
    grade_mae: float
    area_mae: float
    nn_error: float
    n_states: int
    n_units: int
    n_folds: int
    confusion: pd.DataFrame


def grading_ceiling(manifest: pd.DataFrame, folds: int = 5, seed: int = 0) -> GradingCeiling:
    """Grade and pitted area from each pitted state's stiffness change (module docstring):
    :func:`stiffness_changes` of ``manifest``, then :func:`grading_from_stiffness`."""
    return grading_from_stiffness(*stiffness_changes(manifest), folds=folds, seed=seed)


def grading_from_stiffness(rows: pd.DataFrame, dk: np.ndarray, folds: int = 5, seed: int = 0) -> GradingCeiling:
    """The :class:`GradingCeiling` of :func:`stiffness_changes`' ``(rows, dk)``: gradient-boosting
    classifier and regressor on ``dk`` with its sum and minimum, and a 1-NN grader on ``dk``,
    each fitted and scored over ``min(folds, units)`` folds of whole units (a unit's states
    never both train and score)."""
    from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor
    from sklearn.metrics import f1_score
    from sklearn.model_selection import GroupKFold
    from sklearn.neighbors import KNeighborsClassifier
    y, a, g = rows.grade.to_numpy(), rows.pitted_area_fraction.to_numpy(float), rows.unit_id.to_numpy()
    n_units = len(np.unique(g))
    if n_units < 2:
        raise ValueError(f"grading_ceiling: {n_units} unit(s); folds of whole units need at least 2")
    X = np.column_stack([dk, dk.sum(axis=1), dk.min(axis=1)])
    pg, pa, pn = np.zeros_like(y), np.zeros_like(a), np.zeros_like(y)
    k = min(folds, n_units)
    for tr, te in GroupKFold(n_splits=k).split(X, y, g):
        kw = dict(max_iter=300, learning_rate=0.05, random_state=seed)
        pg[te] = HistGradientBoostingClassifier(**kw).fit(X[tr], y[tr]).predict(X[te])
        pa[te] = HistGradientBoostingRegressor(**kw).fit(X[tr], a[tr]).predict(X[te])
        pn[te] = KNeighborsClassifier(1).fit(dk[tr], y[tr]).predict(dk[te])
    return GradingCeiling(
        macro_f1=float(f1_score(y, pg, average="macro")), grade_mae=float(np.mean(np.abs(pg - y))),
        area_mae=float(np.mean(np.abs(pa - a))), nn_error=float(np.mean(pn != y)),
        n_states=len(rows), n_units=n_units, n_folds=k,
        confusion=pd.crosstab(pd.Series(y, name="grade"), pd.Series(pg, name="predicted")))


def _pinion_orders(acc, tach, rpm, fs_hz: float, tsa_angle: str) -> np.ndarray:
    """The pinion TSA of one recording as the baseline-relative features take it
    (:func:`gearml.features.tsa.reference_marks`, :func:`time_synchronous_average`), as its
    order spectrum (:func:`gearml.features.baseline.tsa_spectrum`: recordings of one point
    may differ by a sample per revolution, their orders line up)."""
    marks, ppr = reference_marks(fs_hz, tach_v=tach, rpm=rpm, tsa_angle=tsa_angle, n=acc.size)
    return tsa_spectrum(time_synchronous_average(np.asarray(acc, float), fs_hz, rev_times_s=marks,
                                                 pulses_per_rev=ppr))


def noiseless_signatures(dataset, faulty: pd.DataFrame, dynamics: dict, tsa_angle: str = "speed",
                         batch_size: int = 16, progress: bool = False, desc: str = "noiseless twins (TSA)"):
    """Yield ``(spec, S)`` for every recording of ``faulty`` (manifest rows of ``dataset``):
    its fault signature in the pinion TSA's order spectrum, ``S = TSA(f) - TSA(h)``
    (:func:`_pinion_orders`), ``f`` the recording's noiseless simulation and ``h`` its healthy
    twin (:func:`noiseless_twins`), both averaged on the *recording's own* tach and speed
    channels so that ``S`` lines up order by order with the recording's TSA. The one source
    of the exact signatures that the run-to-run bound, the localization oracle and
    ``benchmarks/modulation_signatures.py`` use."""
    fs, ch = dataset.fs_hz, list(dataset.channels)
    index = {rid: i for i, rid in enumerate(dataset.manifest.recording_id)}
    specs = [spec_from_manifest_row(r) for r in faulty.to_dict("records")]
    for s, f, h in noiseless_twins([(s, ()) for s in specs], dynamics, batch_size, progress, desc):
        sig = dataset.signals(index[s["recording_id"]])
        tach, rpm = (np.asarray(sig[ch.index(c)], float) for c in ("tach_v", "speed_rpm"))
        yield s, _pinion_orders(f, tach, rpm, fs, tsa_angle) - _pinion_orders(h, tach, rpm, fs, tsa_angle)


def run_to_run_pairs(dataset, monitored: pd.DataFrame, dynamics: dict, tsa_angle: str = "speed",
                     batch_size: int = 16, progress: bool = False) -> pd.DataFrame:
    """The baseline-relative bound with the run-to-run nuisance in it: a clairvoyant matched
    filter on the recordings themselves, in the TSA domain of the baseline-relative features.

    The deflection bounds above compare a recording with its noiseless twin, which shares
    its speed wobble, start angle and impacts: they see only the additive noise. A monitor
    compares the recording with *other* recordings of its unit. Here, for every pitted
    recording ``x`` of a unit (``monitored``: manifest rows of one split, baselines
    included) and operating point, with the unit's baseline mean TSA ``b`` there: the fault
    signature in the TSA domain ``s = TSA(f) - TSA(h)`` (``x``'s noiseless recording and its
    healthy twin, averaged on ``x``'s own speed channel) is known exactly (the oracle), and
    the statistic ``T(y) = Re <s, TSA(y) - b> / ||s||`` over the orders 1 .. K-1 of the TSA
    spectra (the optimal test were the TSA difference white) is taken for ``x`` and for every
    healthy monitored recording ``y`` of the same
    unit and point. One row per ``(x, y)`` pair: ``t_faulty``, ``t_healthy`` and ``x``'s
    labels; :func:`run_to_run_table` turns them into AUROCs (a unit-specific threshold).
    What this still leaves out (so it stays an upper bound on these data): the detector
    must learn ``s``; what it puts in: the additive noise, the baseline's own noise, and
    whatever varies between runs of a unit (wobble, start angle through the TSA, impacts).
    """
    fs, ch = dataset.fs_hz, list(dataset.channels)
    man = monitored.copy()
    index = {rid: i for i, rid in enumerate(dataset.manifest.recording_id)}
    tsa: dict[str, np.ndarray] = {}

    def channels(rid):
        sig = dataset.signals(index[rid])
        return (np.asarray(sig[ch.index(c)], float) for c in ("acceleration_m_s2", "tach_v", "speed_rpm"))

    for rid in man.recording_id:
        acc, tach, rpm = channels(rid)
        tsa[rid] = _pinion_orders(acc, tach, rpm, fs, tsa_angle)
    faulty = man[(man.fault_type != "healthy") & ~man.baseline.astype(bool)]
    rows = []
    for s, sig in noiseless_signatures(dataset, faulty, dynamics, tsa_angle, batch_size, progress):
        same = man[(man.unit_id == s["unit_id"])
                   & np.logical_and.reduce([man[k] == s[k] for k in OPERATING_POINT])]
        base_ids = list(same.recording_id[same.baseline.astype(bool)])
        healthy = same[(same.fault_type == "healthy") & ~same.baseline.astype(bool)].recording_id
        if not base_ids or not len(healthy):
            continue
        k = min(sig.size, *(tsa[r].size for r in [*base_ids, *healthy, s["recording_id"]]))
        sig = sig[1:k]                      # orders 1 .. k-1 (the mean is no signature)
        norm = float(np.linalg.norm(sig))
        if norm == 0:
            continue
        b = np.mean([tsa[r][1:k] for r in base_ids], axis=0)
        t = lambda rid: float(np.real(np.vdot(sig, tsa[rid][1:k] - b)) / norm)
        tx = t(s["recording_id"])
        for y in healthy:
            rows.append({"recording_id": s["recording_id"], "healthy_id": y, "unit_id": s["unit_id"],
                         "grade": s["grade"], "grade_name": s["grade_name"], "snr_db": s.get("snr_db"),
                         "pitted_area_fraction": s["pitted_area_fraction"],
                         "signature_norm": norm, "t_faulty": tx, "t_healthy": t(y)})
    return pd.DataFrame(rows)


def run_to_run_table(pairs: pd.DataFrame) -> pd.DataFrame:
    """Per SNR x grade (and pooled, ``"all"``): the oracle's AUROC ``P(T(x) > T(y))`` over the
    ``(x, y)`` pairs of :func:`run_to_run_pairs` (ties count one half) and their number."""
    out = []
    pairs = pairs.assign(snr_db=pairs.snr_db.fillna(np.inf)).sort_values(["grade", "snr_db"])
    groups = [(snr, g) for snr, g in pairs.groupby("snr_db")] + [("all", pairs)]
    for snr, g in groups:
        for name, gg in [*g.groupby("grade_name", sort=False), ("all", g)]:
            win = (gg.t_faulty > gg.t_healthy).mean() + 0.5 * (gg.t_faulty == gg.t_healthy).mean()
            out.append({"snr_db": snr, "grade_name": name, "n_pairs": len(gg),
                        "run_to_run_auroc_bound": float(win)})
    return pd.DataFrame(out)


def _isnan(v) -> bool:
    return isinstance(v, float) and math.isnan(v)


def bound_table(per_recording: pd.DataFrame) -> pd.DataFrame:
    """Bounds per SNR x grade, pooled over grades (``grade_name == 'all'``) and over SNRs
    (``snr_db == 'all'``): columns ``n``, ``deflection_median``, ``balanced_accuracy_bound``
    (one shared threshold) and ``auroc_bound``; where the recordings have a baseline
    (``n_baseline`` > 0) also ``baseline_balanced_accuracy_bound`` and ``baseline_auroc_bound``."""
    out = []
    per = per_recording.sort_values(["grade", "snr_db"])
    groups = [(snr, g) for snr, g in per.groupby("snr_db", dropna=False)] + [("all", per)]
    for snr, g in groups:
        parts = [(name, gg) for name, gg in g.groupby("grade_name", sort=False)] + [("all", g)]
        for name, gg in parts:
            out.append({"snr_db": snr, "grade_name": name, "n": len(gg),
                        "deflection_median": float(np.median(gg.deflection)),
                        "balanced_accuracy_bound": pooled_balanced_accuracy_bound(gg.deflection),
                        "auroc_bound": float(np.mean(known_signal_auroc(gg.deflection)))})
            rel = gg.baseline_deflection.dropna() if "baseline_deflection" in gg else pd.Series(dtype=float)
            if len(rel):
                out[-1].update({"baseline_balanced_accuracy_bound": pooled_balanced_accuracy_bound(rel),
                                "baseline_auroc_bound": float(np.mean(known_signal_auroc(rel)))})
    return pd.DataFrame(out)


def spec_from_manifest_row(row: dict) -> dict:
    """A design spec back from a manifest row (the pit layout is stored as JSON). The gear
    deviations come back through their spec keys (``pinion_grade``, ``wheel_grade``,
    ``deviation_seed``; :func:`gearml.datasets.design.spec_deviations` redraws them)."""
    spec = dict(row)
    spec["pits"] = json.loads(row.get("pits_json") or "[]")
    for k in ("housing_resonances_hz", "housing_damping_ratios", "housing_gains"):
        spec[k] = [float(v) for v in spec[k]]
    if spec.get("snr_db") is not None and _isnan(spec["snr_db"]):
        spec["snr_db"] = None
    return spec


class DetectabilityConfigError(ValueError):
    """A detectability setting that is no field, has the wrong type, or names no dataset."""




@dataclass(frozen=True)
class DetectabilityConfig:
    """``conf/detectability/config.yaml``: which recordings of which dataset to bound."""

    data: DataConfig = field(default_factory=DataConfig)   # the dataset and its split
    # which split's faulty recordings to bound (as gearml.train splits them); all: every one
    split: Literal["test", "val", "train", "all"] = "test"
    max_recordings: int | None = None    # a seeded random subset of this many (None or 0: all)
    seed: int = 0                        # seed of that subset
    progress: bool = True                # progress bar over the simulation batches
    output: str | None = None            # .parquet/.csv for the per-recording deflections
    # units designs: also the bound with the run-to-run nuisance (run_to_run_pairs), TSA on
    # the features' angle reference
    run_to_run: bool = True
    tsa_angle: Literal["speed", "tach"] = "speed"
    # units designs: also grading from each pitted state's exact stiffness change (all units
    # of the dataset, cross-validated by unit; grading_ceiling)
    grading_ceiling: bool = True
    data_root: str = "data"              # where datasets live (interpolated into data.dataset)

    @classmethod
    def from_dict(cls, data) -> DetectabilityConfig:
        """The config of the app's resolved mapping (less its runtime keys), or
        :class:`DetectabilityConfigError` naming the field, the value and the closest key."""
        return from_dict(cls, data, error_cls=DetectabilityConfigError)


def run(cfg: dict) -> pd.DataFrame:
    """The job of ``python -m gearml.detectability``: ``cfg`` is the resolved config (a plain
    dict, with the runtime key ``_cwd``: relative paths are taken from there)."""
    config = DetectabilityConfig.from_dict(without_runtime(cfg))
    return bound(config, cwd=Path(cfg.get("_cwd", ".")))


def bound(cfg: DetectabilityConfig, cwd: Path = Path(".")) -> pd.DataFrame:
    """Print and return the bound table of ``cfg``'s recordings (:func:`bound_table`), writing
    the per-recording deflections to ``cfg.output`` if set (relative to ``cwd``)."""
    path = cfg.data.path(cwd)
    try:
        ds = open_dataset(path)
    except (FileNotFoundError, ValueError) as exc:
        raise DetectabilityConfigError(f"data.dataset = {str(path)!r}: {exc}") from None
    man = ds.manifest.copy()
    if cfg.split != "all":
        man["split"] = cfg.data.split.assign(man).to_numpy()
        man = man[man.split == cfg.split]
    in_split = man                       # a units design's baselines included
    monitored = man[~man.baseline.astype(bool)] if "baseline" in man else man
    man = man[man.fault_type != "healthy"]
    if cfg.max_recordings:
        man = man.sample(n=min(cfg.max_recordings, len(man)), random_state=cfg.seed)
    specs = [spec_from_manifest_row(r) for r in man.to_dict("records")]
    per = deflections(specs, ds.card["config"]["dynamics"], progress=cfg.progress)
    table = bound_table(per)
    pd.set_option("display.width", 160)
    print(f"Known-signal detection bound, {ds.root.name} split={cfg.split} "
          f"({len(per)} faulty recordings, each against its noiseless healthy twin):")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if "unit_id" in monitored and not cfg.max_recordings:
        # units design: telling each state from the next one of the same unit
        pairs = grading_deflections([spec_from_manifest_row(r) for r in monitored.to_dict("records")],
                                    ds.card["config"]["dynamics"], progress=cfg.progress)
        print(f"\nGrading bound, neighbouring states of a unit ({len(pairs)} pairs; accuracy of the "
              "known-signal test between the two states' noiseless recordings):")
        print(grading_bound_table(pairs).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
        if cfg.run_to_run:
            r2r = run_to_run_pairs(ds, in_split, ds.card["config"]["dynamics"], cfg.tsa_angle,
                                   progress=cfg.progress)
            print("\nBaseline-relative bound with the run-to-run nuisance (a matched filter that "
                  "knows each pit's TSA signature, on the recordings themselves against their "
                  f"unit's baseline mean; {len(r2r)} pitted/healthy pairs of a unit and point):")
            print(run_to_run_table(r2r).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if "unit_id" in ds.manifest and cfg.grading_ceiling and (ds.manifest.fault_type == "pitting").any():
        c = grading_ceiling(ds.manifest)
        print(f"\nGrading from the exact stiffness change (every unit of the dataset, {c.n_states} pitted "
              f"states of {c.n_units} units, {c.n_folds} folds of whole units; a ceiling, up to this "
              f"learner, for any grader working from the vibration): macro-F1 {c.macro_f1:.3f}, "
              f"grade MAE {c.grade_mae:.3f}, area MAE {100 * c.area_mae:.2f} points; "
              f"1-NN error {c.nn_error:.3f}")
    if cfg.output:
        out = Path(cfg.output)
        out = out if out.is_absolute() else cwd / out
        atomic_write_parquet(out, per)
        print(f"per-recording deflections: {out}")
    return table
