"""Faulty-tooth localization measured on a labelled simulated dataset (issue #17).

:func:`localization_table` names the pitted tooth of every faulty recording of the given
units with :func:`gearml.features.localization.locate_tooth` (baseline-relative, against
the unit's healthy baseline at the same operating point, and cold), beside two simple
baselines: the plain sector ``floor(θ Z / 360°)`` with the largest TSA-residual energy
(the textbook answer, cold) and the same sector of the whitened baseline difference
(``rel_sector_argmax``). :func:`accuracy_table` summarises top-1 (and within-one-tooth)
accuracy per SNR and grade.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gearml.datasets.feature_cache import OPERATING_POINT
from gearml.features.baseline import baseline_statistics, recording_tsas, tsa_baseline
from gearml.features.localization import locate_tooth
from gearml.features.tsa import tsa_signals
from gearml.physics.geometry import gear_pair_preset

__all__ = ["accuracy_table", "localization_table", "residual_sector_tooth"]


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


def localization_table(ds, units=None, tsa_angle: str = "speed", progress: bool = False) -> pd.DataFrame:
    """One row per pitted (``fault_type == 'pitting'``) recording of ``units`` (all units
    if None) of the units dataset ``ds`` (:func:`gearml.datasets.store.open_dataset`):
    the true tooth, the tooth each method names (``tooth_baseline`` with its runner-up,
    z-score and event angle, ``tooth_cold``, ``tooth_residual_sector``,
    ``tooth_rel_sector``), with unit, grade, SNR and operating point."""
    m = ds.manifest
    pair = gear_pair_preset(str(m.gear_pair.iloc[0]))
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    z = teeth[0]
    if units is not None:
        m = m[m.unit_id.isin(set(units))]
    rows = []
    from tqdm.auto import tqdm
    for unit, mu in tqdm(m.groupby("unit_id", sort=True), desc="localize", unit="unit", disable=not progress):
        pitted = mu[mu.fault_type == "pitting"]
        if pitted.empty:
            continue
        bases = {}
        for point, mp in mu[mu.baseline.astype(bool)].groupby(list(OPERATING_POINT)):
            got = [t for t in (_tsas(ds, i, teeth, tsa_angle)[0] for i in mp.index) if t is not None]
            bases[point if isinstance(point, tuple) else (point,)] = tsa_baseline(got) if got else None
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
            rows.append(row)
    return pd.DataFrame(rows)


METHODS = ("tooth_baseline", "tooth_cold", "tooth_rel_sector", "tooth_residual_sector")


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
