"""Faulty-tooth localization measured on a labelled simulated dataset (issue #17).

:func:`localization_table` names the pitted tooth of every faulty recording of the given
units with :func:`gearml.features.localization.locate_tooth` (baseline-relative, against
the unit's healthy baseline at the same operating point, and cold), beside two simple
baselines: the plain sector ``floor(θ Z / 360°)`` with the largest TSA-residual energy
(the textbook answer, cold) and the same sector of the whitened baseline difference
(``rel_sector_argmax``). :func:`accuracy_table` summarises top-1 (and within-one-tooth)
accuracy per SNR and grade.

The reference it is read against (``tooth_oracle``, with ``dynamics``): a matched filter
that knows each pit's signature exactly. For a pitted recording ``x`` the signature in the
TSA domain is ``S = TSA(f) - TSA(h)`` (``x``'s noiseless recording and its healthy twin,
averaged on ``x``'s own speed and tach channels, as in
:func:`gearml.validation.detectability.run_to_run_pairs`); a pit on tooth ``j`` instead of
the true tooth ``t`` gives the same signature turned by ``j - t`` tooth pitches (order k
times ``exp(-i 2π k (j - t) / Z)``; the pinion TSA averages over the wheel teeth, so the
teeth are alike). The oracle names ``argmax_j Re Σ_k conj(S_k^(j)) D_k / N_k`` with ``D``
the recording's difference from its unit's baseline and ``N`` its healthy spread (the
whitened matched filter, optimal for Gaussian noise of known spectrum): what any localizer
could reach on these recordings if it knew the signature, so the gap to it is the
localizer's, and the rest is the data's.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gearml.datasets.feature_cache import OPERATING_POINT
from gearml.features.baseline import (baseline_statistics, recording_tsas, tsa_baseline,
                                      whitened_difference)
from gearml.features.localization import locate_tooth
from gearml.features.modulation import modulation_columns
from gearml.features.tsa import tsa_signals
from gearml.physics.geometry import gear_pair_preset
from gearml.validation.detectability import noiseless_signatures

__all__ = ["SQ_GEARS", "accuracy_table", "channel_agreement", "detection_scores", "localization_table",
           "residual_sector_tooth",
           "spectraquest_localization"]


def residual_sector_tooth(result, teeth: int) -> int:
    """The simple baseline: the plain sector ``floor(θ Z / 360°)`` of the TSA residual (TSA
    without its mean, shaft orders and mesh harmonics: :func:`gearml.features.tsa.tsa_signals`)
    with the largest energy."""
    r = tsa_signals(result.tsa, teeth).residual
    n = r.size
    sector = (np.arange(n) * teeth // n).astype(int)
    return int(np.argmax(np.bincount(sector, weights=r ** 2, minlength=teeth)))


def _tsas(ds, i: int, teeth, tsa_angle: str):
    ch = list(ds.channels)
    s = ds.signals(int(i))
    acc, tach, rpm = (np.asarray(s[ch.index(c)], float) for c in ("acceleration_m_s2", "tach_v", "speed_rpm"))
    return recording_tsas(acc, ds.fs_hz, teeth, tach_v=tach, rpm=rpm, tsa_angle=tsa_angle)


def _event_phase(wd, teeth: int, tooth: int) -> float:
    """Where the whitened baseline difference's energy (transfer-weighted, smoothed over a
    quarter mesh period) peaks over the whole revolution, in mesh periods after ``tooth``'s
    engagement (in [-Z/2, Z/2)): what placed the tooth windows."""
    k = wd.white.size + 1
    n = 2 * k
    spec = np.zeros(k + 1, complex)
    spec[1:k] = wd.transfer_gain * wd.white
    e = np.fft.irfft(spec, n=n) ** 2
    w = max(1, n // (4 * teeth))
    smooth = np.convolve(np.concatenate([e[-w:], e, e[:w]]), np.ones(w) / w, mode="same")[w:w + n]
    rel = (int(np.argmax(smooth)) * teeth / n - tooth) % teeth
    return float(rel - teeth if rel >= teeth / 2 else rel)


def _unit_baselines(ds, unit_rows: pd.DataFrame, teeth, tsa_angle: str) -> dict:
    """Operating point -> the pinion TSABaseline of one unit's baseline recordings there
    (None where none covers 2 revolutions)."""
    bases = {}
    for point, mp in unit_rows[unit_rows.baseline.astype(bool)].groupby(list(OPERATING_POINT)):
        got = [t for t in (_tsas(ds, i, teeth, tsa_angle)[0] for i in mp.index) if t is not None]
        bases[point if isinstance(point, tuple) else (point,)] = tsa_baseline(got) if got else None
    return bases


def _oracle_teeth(ds, pitted: pd.DataFrame, whitened: dict, dynamics: dict, tsa_angle: str, teeth,
                  progress: bool) -> dict:
    """recording_id -> the tooth the signature-knowing matched filter names (module docstring)."""
    z = teeth[0]
    out = {}
    for s, S in noiseless_signatures(ds, pitted[pitted.recording_id.isin(whitened)], dynamics, tsa_angle, 16,
                                     progress, "noiseless twins"):
        white, noise = whitened[s["recording_id"]]
        k = min(white.size + 1, S.size - 1)
        S = S[1:k] / np.sqrt(noise[:k - 1])
        orders = np.arange(1, k)
        t = int(s["faulty_tooth"])
        stat = [float(np.real(np.vdot(S * np.exp(-2j * np.pi * orders * (j - t) / z), white[:k - 1])))
                for j in range(z)]
        out[s["recording_id"]] = int(np.argmax(stat))
    return out


def localization_table(ds, units=None, tsa_angle: str = "speed", progress: bool = False,
                       dynamics: dict | None = None, subspace=None) -> pd.DataFrame:
    """One row per pitted (``fault_type == 'pitting'``) recording of ``units`` (all units
    if None) of the units dataset ``ds`` (:func:`gearml.datasets.store.open_dataset`):
    the true tooth, the tooth each method names (``tooth_baseline`` with its runner-up,
    z-score and event angle, ``tooth_cold``, ``tooth_residual_sector``,
    ``tooth_rel_sector``), with unit, grade, SNR and operating point. With ``dynamics``
    (the dataset's ``dynamics`` config: ``ds.card["config"]["dynamics"]``) also
    ``tooth_oracle``, the signature-knowing matched filter of the module docstring; with a
    learned ``subspace`` (:class:`gearml.features.modulation.ModulationSubspace`, fitted on
    other units) also ``tooth_subspace``, the teeth scored by it."""
    m = ds.manifest
    pair = gear_pair_preset(str(m.gear_pair.iloc[0]))
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    z = teeth[0]
    if units is not None:
        m = m[m.unit_id.isin(set(units))]
    rows, whitened, all_pitted = [], {}, []
    from tqdm.auto import tqdm
    for unit, mu in tqdm(m.groupby("unit_id", sort=True), desc="localize", unit="unit", disable=not progress):
        pitted = mu[mu.fault_type == "pitting"]
        if pitted.empty:
            continue
        all_pitted.append(pitted)
        bases = _unit_baselines(ds, mu, teeth, tsa_angle)
        for i, r in pitted.iterrows():
            t = _tsas(ds, i, teeth, tsa_angle)[0]
            point = tuple(r[k] for k in OPERATING_POINT)
            base = bases.get(point)
            row = {"unit_id": unit, "recording_id": r.recording_id, "grade": int(r.grade),
                   "grade_name": r.grade_name, "snr_db": r.snr_db, "speed_rpm": r.speed_rpm,
                   "torque_nm": r.torque_nm, "pitted_area_fraction": r.pitted_area_fraction,
                   "faulty_tooth": int(r.faulty_tooth), "teeth": z}
            if t is None:
                rows.append(row)
                continue
            cold = locate_tooth(t, z)
            row["tooth_cold"] = cold.tooth if cold else -1
            row["tooth_residual_sector"] = residual_sector_tooth(t, z)
            if base is not None:
                loc = locate_tooth(t, z, base)
                row.update(tooth_baseline=loc.tooth, runner_up_baseline=loc.runner_up,
                           score_baseline=loc.score, runner_up_score_baseline=loc.runner_up_score,
                           angle_deg_baseline=loc.angle_deg,
                           tooth_rel_sector=int(baseline_statistics(t, base, z)["rel_sector_argmax"]))
                if subspace is not None:
                    sub = locate_tooth(t, z, base, subspace=subspace)
                    row["tooth_subspace"] = sub.tooth if sub else -1
                wd = whitened_difference(t, base, z)
                row["event_mesh_periods"] = _event_phase(wd, z, int(r.faulty_tooth))
                if dynamics is not None:
                    whitened[r.recording_id] = (wd.white, wd.noise)
            rows.append(row)
    table = pd.DataFrame(rows)
    if dynamics is not None and whitened:
        oracle = _oracle_teeth(ds, pd.concat(all_pitted), whitened, dynamics, tsa_angle, teeth, progress)
        table["tooth_oracle"] = table.recording_id.map(oracle).fillna(-1).astype(int)
    return table


METHODS = ("tooth_oracle", "tooth_subspace", "tooth_baseline", "tooth_cold", "tooth_rel_sector", "tooth_residual_sector")


def accuracy_table(table: pd.DataFrame, by=("snr_db", "grade_name")) -> pd.DataFrame:
    """Top-1 accuracy of every method in ``table`` (:func:`localization_table`) per group
    ``by``, the recordings counted, and the baseline-relative method's within-one-tooth
    accuracy (right tooth or a neighbour)."""
    out = []
    for key, g in table.groupby(list(by), sort=True):
        row = dict(zip(by, key if isinstance(key, tuple) else (key,)))
        row["n"] = len(g)
        for m in METHODS:
            if m in g:
                row[m[len("tooth_"):]] = float(np.mean(g[m] == g.faulty_tooth))
        if "tooth_baseline" in g:
            d = (g.tooth_baseline - g.faulty_tooth).abs()
            row["baseline_within_1"] = float(np.mean(np.minimum(d, g.teeth - d) <= 1))
        out.append(row)
    return pd.DataFrame(out)


# --------------------------------------------------------------------------------------------
# SpectraQuest (no tach): does the event sit at the same angle on every accelerometer?
# --------------------------------------------------------------------------------------------
#: SpectraQuest's first stage (README of ../shared/data): the input pinion's teeth, the
#: 80-tooth gear's, and the input-shaft order of the 32x mesh line
SQ_GEARS = {"input_32": (32, 1.0), "gear_80": (80, 32.0 / 80.0)}


def spectraquest_localization(folder, channels=("a1", "a2", "a3", "a4"), speed_channel: str = "a1") -> pd.DataFrame:
    """Cold localization (:func:`~gearml.features.localization.locate_tooth` on the TSA
    residual) of every SpectraQuest file, accelerometer and first-stage gear
    (:data:`SQ_GEARS`), with the input-shaft revolutions from ``speed_channel``'s 32x line
    (no tach: the TSA starts at the file's first sample, so the tooth index is relative to
    an origin that differs from file to file; only the channels of one file share it).
    One row per (file, gear, channel): ``tooth``, ``score``, ``runner_up``, ``angle_deg``."""
    from gearml.features.order_domain import estimate_samples_per_rev
    from gearml.features.tsa import time_synchronous_average
    from gearml.io.spectraquest import read_spectraquest

    chans = list(dict.fromkeys([speed_channel, *channels]))
    rows = []
    for rec in read_spectraquest(folder, channels=chans):
        fs = float(rec.fs_hz)
        ref = np.asarray(rec.channels[speed_channel], float)
        spr = estimate_samples_per_rev(ref, 32.0, (400.0, 470.0))
        marks = np.arange(0.0, (ref.size - 1) / spr) * spr / fs      # input-shaft revolutions
        for gear, (teeth, ratio) in SQ_GEARS.items():
            for ch in channels:
                x = np.asarray(rec.channels[ch], float)
                res = time_synchronous_average(x, fs, rev_times_s=marks, shaft_ratio=ratio)
                loc = locate_tooth(res, teeth)
                rows.append({"file": rec.path.name, "label": rec.metadata["label"],
                             "load_percent": int(rec.metadata["load_percent"]), "gear": gear, "channel": ch,
                             "revolutions": res.n_averages,
                             "tooth": loc.tooth if loc else -1, "score": loc.score if loc else np.nan,
                             "runner_up": loc.runner_up if loc else -1,
                             "runner_up_score": loc.runner_up_score if loc else np.nan,
                             "angle_deg": loc.angle_deg if loc else np.nan})
    return pd.DataFrame(rows)


def channel_agreement(table: pd.DataFrame) -> pd.DataFrame:
    """Per (file, gear) of :func:`spectraquest_localization`: the tooth most channels name,
    how many of them name it (within one tooth) and the mean score: agreement between
    accelerometers of one file is what a tooth-locked event shows (chance: about
    3 / teeth per other channel for the within-one rule)."""
    out = []
    for (f, gear), g in table.groupby(["file", "gear"], sort=True):
        teeth = SQ_GEARS[gear][0]
        mode = int(g.tooth.mode().iloc[0])
        d = (g.tooth - mode).abs()
        agree = int(np.sum(np.minimum(d, teeth - d) <= 1))
        out.append({"file": f, "label": g.label.iloc[0], "load_percent": int(g.load_percent.iloc[0]),
                    "gear": gear, "mode_tooth": mode, "channels_agreeing": agree, "channels": len(g),
                    "teeth_named": ",".join(str(int(v)) for v in g.tooth), "mean_score": float(g.score.mean())})
    return pd.DataFrame(out)


def detection_scores(ds, units=None, tsa_angle: str = "speed", progress: bool = False,
                     subspace=None) -> pd.DataFrame:
    """The localizer as a detector: for every monitored (not baseline) recording of
    ``units`` (all if None), the highest tooth score (``tooth_z_max``, baseline-relative)
    beside the plain-sector statistic of the baseline features (``rel_band_sector_z_max``),
    with grade and SNR; for AUROC per SNR (is the phased, transfer-weighted tooth window a
    better detection statistic than the plain sectors?); with a learned ``subspace`` also
    its matched-subspace statistic ``rel_mod_z_max`` and matched filter ``rel_mf_z_max``."""
    m = ds.manifest
    pair = gear_pair_preset(str(m.gear_pair.iloc[0]))
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    if units is not None:
        m = m[m.unit_id.isin(set(units))]
    from tqdm.auto import tqdm
    rows = []
    for unit, mu in tqdm(m.groupby("unit_id", sort=True), desc="detect", unit="unit", disable=not progress):
        bases = _unit_baselines(ds, mu, teeth, tsa_angle)
        for i, r in mu[~mu.baseline.astype(bool)].iterrows():
            t = _tsas(ds, i, teeth, tsa_angle)[0]
            base = bases.get(tuple(r[k] for k in OPERATING_POINT))
            if t is None or base is None:
                continue
            loc = locate_tooth(t, teeth[0], base)
            row = {"unit_id": unit, "recording_id": r.recording_id, "grade": int(r.grade),
                   "snr_db": r.snr_db, "tooth_z_max": max(loc.scores) if loc else np.nan,
                   "rel_band_sector_z_max": baseline_statistics(t, base, teeth[0])["rel_band_sector_z_max"]}
            if subspace is not None:
                row.update(modulation_columns(t, base, teeth[0], subspace))
            rows.append(row)
    return pd.DataFrame(rows)
