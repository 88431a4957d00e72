"""Level, band and resonance of simulated recordings against the two real rigs we know.

* The seed's rig (seed paper Sec. 5, Figs. 15-20): peak accelerations of about 6, 12.5 and
  13.5 m/s² at 100, 300 and 500 rpm (Figs. 16-18), energy between 50 and 800 Hz, a
  resonance band near 585-600 Hz in the STFT (Fig. 20). Figs. 16-18 are the 25 %-pitted
  gear; the healthy level is only quoted as "starting at 6 m/s²" (Sec. 5).
* SpectraQuest (``../shared/data/spectraquest-gfd``): the 32x mesh line's share of the
  recording's RMS, label-free, per file and accelerometer, against the distribution of the
  same statistic over simulated rig recordings (percentile of each real file).

Statistics (all on one mean-removed 1-D recording):

* :func:`level_stats`: peak |x|, RMS, the dominant frequency (maximum of the Welch PSD with
  the seed's STFT window, Kaiser 256, β 5, from 20 Hz), the fraction of power in 50-800 Hz
  and the mesh-harmonic amplitudes (Hann-windowed spectrum, largest bin within ±2 bins);
* :func:`order_line_fraction`: RMS of the order line (power within ±0.2 orders of ``order``,
  Hann window, Parseval-normalised) over the RMS of the signal; needs only samples per
  revolution, never an absolute rate. Floor: white noise alone gives
  ``sqrt(0.4 / (spr / 2))`` (0.043 at 430 samples/rev, 0.049 at 334).

Also: :func:`extended_contact_fraction` (geometric length of the extended contact that tooth
deflection gives at the engagement corners, in mesh periods; now in
:mod:`gearml.physics.stiffness`, re-exported here) and :func:`extended_contact_stiffness`
(the TVMS table with its engagement steps spread over that length, a moving average: the
first, post-processing measurement; the physical form is
``mesh_stiffness(contact_extension="loaded", torque_nm=...)``).
:func:`print_comparison` prints both comparisons (``benchmarks/levels_vs_rigs.py``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import signal as _sig
from scipy import stats as _stats

from gearml.common.checks import as_signal, positive_finite, require
from gearml.physics.stiffness import corner_gap_m, extended_contact_fraction

__all__ = ["SEED_RIG", "dominant_frequency_hz", "extended_contact_fraction",
           "extended_contact_stiffness", "level_stats", "order_line_fraction", "percentile_table",
           "print_comparison", "real_line_fractions", "seed_demo_recordings", "seed_demo_table",
           "seed_rig_sensor", "sim_rig_line_fractions"]

#: What the seed reports for its measured rig (Sec. 5; Figs. 16-18 and 20).
SEED_RIG = {"peaks_m_s2": {100.0: 6.0, 300.0: 12.5, 500.0: 13.5}, "resonance_hz": 600.0,
            "resonance_band_hz": (585.0, 600.0), "energy_band_hz": (50.0, 800.0)}


# --------------------------------------------------------------------------------------------
# statistics of one recording
# --------------------------------------------------------------------------------------------
def dominant_frequency_hz(x, fs_hz: float, fmin_hz: float = 20.0) -> float:
    """Frequency of the maximum of the Welch PSD (Kaiser(256, β 5) segments, the seed's STFT
    window; 39 Hz resolution at 10 kHz) above ``fmin_hz``: the "maximum horizontal band" of
    the seed's spectrograms."""
    x = as_signal("", "x", x, min_len=256)
    fs = positive_finite("", "fs_hz", fs_hz)
    f, p = _sig.welch(x - x.mean(), fs, window=("kaiser", 5.0), nperseg=256)
    keep = f >= fmin_hz
    return float(f[keep][np.argmax(p[keep])])


def level_stats(x, fs_hz: float, mesh_hz: float | None = None, n_harmonics: int = 5,
                band_hz: tuple[float, float] = (50.0, 800.0)) -> dict:
    """Peak, RMS, dominant frequency, power fraction in ``band_hz`` and mesh harmonics."""
    x = as_signal("", "x", x, min_len=256)
    fs = positive_finite("", "fs_hz", fs_hz)
    x = x - x.mean()
    n = x.size
    f = np.fft.rfftfreq(n, 1.0 / fs)
    power = np.abs(np.fft.rfft(x)) ** 2
    band = (f >= band_hz[0]) & (f <= band_hz[1])
    out = {"peak_m_s2": float(np.max(np.abs(x))), "rms_m_s2": float(np.sqrt(np.mean(x * x))),
           "dominant_hz": dominant_frequency_hz(x, fs),
           "band_fraction": float(power[band].sum() / max(power[1:].sum(), 1e-300))}
    if mesh_hz is not None:
        w = np.hanning(n)
        amp = 2.0 * np.abs(np.fft.rfft(x * w)) / w.sum()
        for h in range(1, int(n_harmonics) + 1):
            i = int(np.argmin(np.abs(f - h * mesh_hz)))
            out[f"mesh_h{h}_m_s2"] = float(amp[max(i - 2, 0):i + 3].max())
    return out


def order_line_fraction(x, samples_per_rev: float, order: float = 32.0,
                        half_band_orders: float = 0.2) -> float:
    """RMS of the ``order`` line over the RMS of ``x`` (both mean-removed).

    Line power: the Hann-windowed spectrum's power within ±``half_band_orders`` of the
    line, normalised by Parseval (``2|X_k|² / (N Σ w²)`` per bin), so a pure tone gives 1 and
    a line smeared by a slow speed drift is still counted whole. Label-free: it needs only
    the samples per revolution (from the tach / speed channel, or the mesh line itself).
    """
    x = as_signal("", "x", x, min_len=256)
    spr = positive_finite("", "samples_per_rev", samples_per_rev)
    require(0.0 < half_band_orders < 0.5 * order, "", "half_band_orders", half_band_orders,
            "must lie in (0, order/2)")
    x = x - x.mean()
    n = x.size
    w = np.hanning(n)
    ms = 2.0 * np.abs(np.fft.rfft(x * w)) ** 2 / (n * np.sum(w * w))
    orders = np.fft.rfftfreq(n) * spr
    line = np.abs(orders - order) <= half_band_orders
    return float(math.sqrt(ms[line].sum()) / max(float(np.std(x)), 1e-300))


# --------------------------------------------------------------------------------------------
# extended contact (the physics the TVMS table leaves out)
# --------------------------------------------------------------------------------------------
# moved to gearml.physics.stiffness (issue #14): the corner gap and the extension it gives
# are physics; mesh_stiffness(contact_extension="loaded") builds the extended table
_corner_gap_m = corner_gap_m


def extended_contact_stiffness(stiffness, pair, fraction: float):
    """The TVMS table with every step spread over ``fraction`` of a mesh period (circular
    moving average over that many table samples). ``fraction`` 0 returns the table itself."""
    from gearml.physics.stiffness import MeshStiffness

    require(0.0 <= fraction < 1.0, "", "fraction", fraction, "must lie in [0, 1)")
    if fraction == 0.0:
        return stiffness
    k = np.asarray(stiffness.stiffness_n_per_m, dtype=float)
    per_mesh = k.size * pair.mesh_period_rad / stiffness.period_rad
    w = max(int(round(fraction * per_mesh)), 1)
    ext = np.concatenate([k[-w:], k, k[:w]])
    smooth = np.convolve(ext, np.ones(w) / w, mode="same")[w:-w]
    return MeshStiffness(stiffness.pinion_angle_rad, smooth, stiffness.period_rad)


# --------------------------------------------------------------------------------------------
# the seed's rig: the demo pair at 100/300/500 rpm
# --------------------------------------------------------------------------------------------
def _bare_sensor():
    """Anti-alias decimation only, no housing: what 'without the housing' means in the
    tables (measurement only; a SensorModel whose housing step passes ``ÿ1`` through)."""
    from gearml.signals.sensor import SensorModel

    class _NoHousing(SensorModel):
        def housing(self, accel_m_s2, fs_in_hz):
            self.validate_input_rate(fs_in_hz)
            return np.asarray(accel_m_s2, dtype=float)

    return _NoHousing(snr_db=None)


def seed_rig_sensor(path):
    """The noiseless sensor of the seed-rig level tables: the force path ``path`` (a
    :class:`~gearml.signals.transfer.ForcePath`), then one accelerometer-mount mode at 8.5
    kHz, damping 0.03 (the middle of ``sensor=seed_rig``'s drawn 7-10 kHz and 0.02-0.05),
    unit gain."""
    from gearml.signals.sensor import SensorModel
    return SensorModel(resonances_hz=(8500.0,), damping_ratios=(0.03,), snr_db=None, path=path)


def seed_demo_recordings(sensor, *, speeds_rpm: Sequence[float] = (100.0, 300.0, 500.0),
                         torque_nm: float = 11.9, duration_s: float = 2.0,
                         contact_fraction: float = 0.0, dynamics="physical", faults=(),
                         seed: int = 0, contact_extension: str = "none", deviations=None):
    """Healthy (or ``faults``) ``seed_19_48`` recordings as in ``python -m gearml.demo``; a
    sensor with a force path is bound to the dynamics used; ``sensor=None``: no housing
    (``ÿ1`` anti-aliased and decimated only). ``contact_fraction`` spreads the TVMS steps
    (:func:`extended_contact_stiffness`); ``contact_extension`` is passed to the simulation
    (``"loaded"``: the physical corner contact of :func:`gearml.physics.stiffness.mesh_stiffness`
    at each recording's torque, as ``generate dynamics.contact_extension=loaded``);
    ``deviations``: the ``(pinion, wheel)`` :class:`~gearml.physics.deviations.GearDeviations`
    of both gears (None: perfect gears)."""
    from gearml.physics.dynamics import dynamic_preset
    from gearml.physics.geometry import gear_pair_preset
    from gearml.physics.speed import SpeedProfile
    from gearml.physics.stiffness import mesh_stiffness
    from gearml.signals.simulate import SimulationInput, simulate_batch

    pair = gear_pair_preset("seed_19_48")
    params = dynamic_preset(dynamics, pair, mesh_stiffness(pair).mean_n_per_m) \
        if isinstance(dynamics, str) else dynamics
    if sensor is None:
        sensor = _bare_sensor()
    elif sensor.path is not None:
        sensor = dataclasses.replace(sensor, path=sensor.path.with_source(params))
    k = None
    if contact_fraction > 0.0 or contact_extension == "none":
        k = extended_contact_stiffness(mesh_stiffness(pair, list(faults)), pair, contact_fraction)
    items = [SimulationInput(pair=pair, speed=SpeedProfile.constant(float(s), duration_s),
                             torque_nm=torque_nm, faults=tuple(faults), sensor=sensor,
                             dynamics=params, seed=seed, stiffness=None if deviations is not None else k,
                             contact_extension=contact_extension, deviations=deviations) for s in speeds_rpm]
    return simulate_batch(items, duration_s)


def seed_demo_table(sensors: dict, contact_fractions: Sequence = (0.0,), **kw) -> pd.DataFrame:
    """One row per (sensor name, contact fraction, speed): :func:`level_stats` and the ratio
    of the peak to the seed's figure at that speed. An entry ``"loaded"`` of
    ``contact_fractions`` simulates with ``contact_extension="loaded"`` (the physical corner
    contact, as generated; column ``contact_fraction`` NaN, ``contact_extension`` "loaded")."""
    rows = []
    for name, sensor in sensors.items():
        for frac in contact_fractions:
            ext = "loaded" if frac == "loaded" else "none"
            frac = math.nan if ext == "loaded" else float(frac)
            recs = seed_demo_recordings(sensor, contact_fraction=0.0 if ext == "loaded" else frac,
                                        contact_extension=ext, **kw)
            for rec in recs:
                s = float(rec.metadata["speed_rpm"])
                st = level_stats(rec.signals["acceleration_m_s2"], rec.fs_hz,
                                 rec.metadata["mesh_frequency_hz"])
                seed_peak = SEED_RIG["peaks_m_s2"].get(s, math.nan)
                rows.append({"sensor": name, "contact_fraction": frac, "contact_extension": ext,
                             "speed_rpm": s, **st,
                             "peak_over_seed": st["peak_m_s2"] / seed_peak})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------------------------
# SpectraQuest: the 32x line
# --------------------------------------------------------------------------------------------
def real_line_fractions(folder, channels: Sequence[str] = ("a1", "a2", "a3", "a4"),
                        label: str | None = "healthy", order: float = 32.0,
                        speed_channel: str = "a1") -> pd.DataFrame:
    """:func:`order_line_fraction` of every SpectraQuest file (of ``label``; None: all) and
    channel. Samples per revolution per file from ``speed_channel``'s 32x line
    (:func:`gearml.features.order_domain.estimate_samples_per_rev`, as the rig pipeline)."""
    from gearml.features.order_domain import estimate_samples_per_rev
    from gearml.io.spectraquest import read_spectraquest

    chans = list(dict.fromkeys([speed_channel, *channels]))
    rows = []
    for rec in read_spectraquest(folder, channels=chans):
        if label is not None and rec.metadata["label"] != label:
            continue
        spr = estimate_samples_per_rev(rec.channels[speed_channel], order, (400.0, 470.0))
        for ch in channels:
            rows.append({"file": rec.path.name, "label": rec.metadata["label"],
                         "load_percent": int(rec.metadata["load_percent"]), "channel": ch,
                         "samples_per_rev": spr,
                         "line_fraction": order_line_fraction(rec.channels[ch], spr, order)})
    return pd.DataFrame(rows)


def sim_rig_line_fractions(cfg: dict, n_recordings: int = 8, *, with_path: bool = False,
                           order: float = 32.0, fault_type: str = "healthy") -> pd.DataFrame:
    """:func:`order_line_fraction` of ``n_recordings`` recordings of the design that ``cfg``
    describes (``fault_type`` only, spread evenly over its grid).

    ``cfg`` is a resolved ``generate`` config as a plain dict, e.g. the caller's
    ``compose_config("generate", ["experiment=rig_sim", "sensor.duration_s=2.0"])`` (this
    module does not compose configs); the recordings are ``cfg["sensor"]["duration_s"]``
    long, and ``cfg`` is not modified.

    ``with_path``: the same design with ``sensor.path`` = the ``seed_rig`` force path and,
    after it, one accelerometer-mount mode at 7-10 kHz with unit gain (as
    ``sensor=seed_rig``) instead of rig_10khz's two 2-6 kHz modes.
    Samples per revolution from each recording's speed channel.
    """
    import copy

    from gearml.datasets.design import build_design, spec_input, spec_pair_and_dynamics
    from gearml.signals.simulate import simulate_batch

    require(isinstance(cfg, dict) and isinstance(cfg.get("sensor"), dict), "", "cfg",
            type(cfg).__name__, "must be a resolved generate config (a dict with a sensor section)")
    cfg = copy.deepcopy(cfg)
    duration_s = positive_finite("", "cfg['sensor']['duration_s']", cfg["sensor"].get("duration_s"))
    if with_path:
        cfg["sensor"]["path"] = {"preset": "seed_rig"}
        cfg["sensor"]["housing"] = {"n_modes": 1, "resonance_range_hz": [7000.0, 10000.0],
                                    "damping_range": [0.02, 0.05], "gain_range": [1.0, 1.0]}
    pair, specs = build_design(cfg)
    specs = [s for s in specs if s["fault_type"] == fault_type]
    require(len(specs) >= 1, "", "fault_type", fault_type, "has no recording in the design")
    pick = np.unique(np.linspace(0, len(specs) - 1, int(n_recordings)).round().astype(int))
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    items = [spec_input(specs[i], pair, params) for i in pick]
    recs = simulate_batch(items, duration_s, float(cfg["sensor"]["fs_hz"]))
    rows = []
    for i, rec in zip(pick, recs):
        spr = rec.fs_hz * 60.0 / float(np.mean(rec.signals["speed_rpm"]))
        rows.append({"recording": int(specs[i]["index"]), "torque_nm": specs[i]["torque_nm"],
                     "samples_per_rev": spr,
                     "line_fraction": order_line_fraction(rec.signals["acceleration_m_s2"], spr, order)})
    return pd.DataFrame(rows)


def percentile_table(real: pd.DataFrame, sims: dict) -> pd.DataFrame:
    """Each real row's ``line_fraction`` as a percentile (0-100, ties counted half) of each
    simulated distribution in ``sims`` (name -> DataFrame with ``line_fraction``), and
    whether it lies inside that distribution's 5-95 % band."""
    out = real[["file", "load_percent", "channel", "line_fraction"]].copy()
    for name, df in sims.items():
        v = np.asarray(df["line_fraction"], dtype=float)
        out[f"pct_{name}"] = [float(_stats.percentileofscore(v, r, kind="mean"))
                              for r in out["line_fraction"]]
        out[f"in_5_95_{name}"] = (out[f"pct_{name}"] >= 5.0) & (out[f"pct_{name}"] <= 95.0)
    return out


def print_comparison(demo: pd.DataFrame, line_pct: pd.DataFrame | None = None,
                     sims: dict | None = None) -> None:
    """Print the seed-rig level table and (if given) the SpectraQuest 32x percentile table."""
    cols = ["sensor", "contact_fraction", "contact_extension", "speed_rpm", "peak_m_s2", "rms_m_s2", "peak_over_seed",
            "dominant_hz", "band_fraction", "mesh_h1_m_s2", "mesh_h2_m_s2", "mesh_h3_m_s2"]
    print("Seed rig (seed Figs. 16-18: peaks 6 / 12.5 / 13.5 m/s^2 at 100 / 300 / 500 rpm, "
          "50-800 Hz, resonance 585-600 Hz):")
    with pd.option_context("display.width", 200, "display.max_columns", 20,
                           "display.float_format", lambda v: f"{v:.3g}"):
        print(demo[cols].to_string(index=False))
        if sims:
            print("\nSimulated rig_sim 32x line fraction (RMS of the line / RMS):")
            for name, df in sims.items():
                v = df["line_fraction"]
                print(f"  {name}: n {len(v)}, median {v.median():.3g}, 5-95 % "
                      f"[{v.quantile(0.05):.3g}, {v.quantile(0.95):.3g}]")
        if line_pct is not None:
            print("\nSpectraQuest healthy files, 32x line fraction and its percentile in each "
                  "simulated distribution:")
            print(line_pct.to_string(index=False))
