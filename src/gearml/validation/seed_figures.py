"""The seed paper's figures on its pair: simulate healthy and pitted recordings of the seed
pair at 100/300/500 rpm and write plots and a summary table (``python -m gearml.demo``).

    python -m gearml.demo [--out data/demo] [--duration-s 2.0] [--snr-db 20] [--severity 0.25]

Writes, under ``--out``:

* ``tvms.png``: mesh stiffness over one pinion revolution, healthy vs pitted (seed Fig. 4);
* ``time_and_spectrum.png``: acceleration over two pinion revolutions, pitted minus
  healthy, and the spectrum (dB re 1 m/s², mesh harmonics ticked, the strongest labelled)
  at 100/300/500 rpm (seed Figs. 6-9);
* ``spectrograms.png``: Kaiser(256, beta 5) STFT, healthy, pitted and pitted minus healthy
  at 100/300/500 rpm (seed Figs. 11 and 20);
* ``rpm_waterfall.png``: RPM-frequency map (2-D, dB re 1 m/s²) of a 100 -> 500 rpm run-up,
  healthy, pitted and pitted minus healthy (seed Figs. 12 and 19); ``order_map.png``: the
  pitted run-up's RPM-order map and that of pitted minus healthy, mesh harmonics on top;
* ``tsa.png``: time-synchronous average of the pitted pinion at 300 rpm, with its
  regular/residual/difference signals;
* ``transmission_error.png``: dynamic transmission error at 300 rpm over one pinion
  revolution and its order spectrum (dB re 1 µm, mesh harmonics marked), for ISO 1328-1
  grade 5 and grade 8 deviations (one draw, seed ``--seed``) and the grade-5 pair with the
  pitted tooth (issue #14; one-sided contacts, separations marked);
* ``summary.csv``: per recording RMS, kurtosis, crest factor and mesh-harmonic amplitudes;
* ``recordings.npz``: the simulated channels, for a look in a notebook.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from gearml.physics.faults import random_pitted_tooth
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import mesh_stiffness
from gearml.features.tsa import time_synchronous_average
from gearml.features.spectral import amplitude_spectrum
from gearml.plots.physics import (plot_time_and_spectrum, plot_transmission_error, plot_tvms,
                                  transmission_error_data)
from gearml.plots.features import plot_order_map, plot_rpm_frequency_map, plot_spectrograms, plot_tsa
from gearml.signals.sensor import SensorModel
from gearml.signals.simulate import SimulationInput, simulate_batch

SPEEDS_RPM = (100.0, 300.0, 500.0)


def _atomic_write_csv(df: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def _harmonic_amplitude(freqs: np.ndarray, amp: np.ndarray, f_hz: float) -> float:
    """Largest spectral amplitude within +-2 bins of ``f_hz``."""
    i = int(np.argmin(np.abs(freqs - f_hz)))
    return float(amp[max(i - 2, 0):i + 3].max())


def run(out_dir: Path, duration_s: float, snr_db: float | None, severity: float,
        torque_nm: float, seed: int) -> pd.DataFrame:
    out_dir.mkdir(parents=True, exist_ok=True)
    pair = gear_pair_preset("seed_19_48")
    tooth = random_pitted_tooth(pair, severity, radius_m=0.8e-3, depth_m=0.4e-3, seed=seed)
    healthy_k = mesh_stiffness(pair)
    pitted_k = mesh_stiffness(pair, [tooth])
    plot_tvms(healthy_k.pinion_angle_rad,
              {"healthy": healthy_k.stiffness_n_per_m,
               f"pitted tooth 0 ({severity:.0%} of flank, {len(tooth.pits)} pits)":
                   pitted_k.stiffness_n_per_m},
              out_dir / "tvms.png", mesh_period_rad=pair.mesh_period_rad)

    sensor = SensorModel(fs_out_hz=10_000.0, snr_db=snr_db)
    items, labels = [], []
    for speed in SPEEDS_RPM:
        for condition, faults, k in (("healthy", (), healthy_k), ("pitted", (tooth,), pitted_k)):
            items.append(SimulationInput(pair=pair, speed=SpeedProfile.constant(speed, duration_s),
                                         torque_nm=torque_nm, faults=faults, sensor=sensor,
                                         seed=seed, stiffness=k))
            labels.append((speed, condition))
    t0 = time.perf_counter()
    recs = simulate_batch(items, duration_s)
    elapsed = time.perf_counter() - t0

    rows, panel = [], []
    for (speed, condition), rec in zip(labels, recs):
        x = rec.signals["acceleration_m_s2"]
        f, a = amplitude_spectrum(x, rec.fs_hz)
        fm = rec.metadata["mesh_frequency_hz"]
        rows.append({
            "speed_rpm": speed, "condition": condition, "torque_nm": torque_nm,
            "snr_db": snr_db, "pitted_area_fraction": rec.metadata["pitted_area_fraction"],
            "mesh_frequency_hz": fm,
            "rms_m_s2": float(np.sqrt(np.mean(x**2))),
            "kurtosis": float(stats.kurtosis(x, fisher=False)),
            "crest_factor": float(np.max(np.abs(x)) / np.sqrt(np.mean(x**2))),
            **{f"mesh_h{h}_amp_m_s2": _harmonic_amplitude(f, a, h * fm) for h in (1, 2, 3)},
        })
        panel.append({"label": f"{speed:.0f} rpm", "speed_rpm": speed, "fs_hz": rec.fs_hz,
                      "signal": x, "condition": condition})
    plot_time_and_spectrum(panel, out_dir / "time_and_spectrum.png",
                           {f"{s:.0f} rpm": pair.mesh_frequency_hz(s) for s in SPEEDS_RPM},
                           n_revolutions=2, max_frequency_hz=5000.0, log_amplitude=True, width_in=15.0)
    acc = {key: rec.signals["acceleration_m_s2"] for key, rec in zip(labels, recs)}
    plot_spectrograms([(f"{c} {sp:.0f} rpm", x, recs[0].fs_hz, sp) for sp in SPEEDS_RPM
                       for c, x in (("healthy", acc[sp, "healthy"]), ("pitted", acc[sp, "pitted"]),
                                    ("pitted − healthy", acc[sp, "pitted"] - acc[sp, "healthy"]))],
                      out_dir / "spectrograms.png", ncols=3, shared_scale=[0, 0, 1] * len(SPEEDS_RPM),
                      panel_size_in=(4.4, 3.0))
    ramp = SpeedProfile.ramp(100.0, 500.0, duration_s=4.0)
    runs = simulate_batch([SimulationInput(pair=pair, speed=ramp, torque_nm=torque_nm, faults=f,
                                           sensor=sensor, seed=seed, stiffness=k)
                           for f, k in (((), healthy_k), ((tooth,), pitted_k))], 4.0)
    (xh, xp), rpm = (r.signals["acceleration_m_s2"] for r in runs), runs[1].signals["speed_rpm"]
    # the same noise seed: pitted minus healthy is what the pit adds (own colour scale)
    plot_rpm_frequency_map([("healthy run-up", xh, runs[0].fs_hz, rpm), ("pitted run-up", xp, runs[1].fs_hz, rpm),
                            ("pitted − healthy", xp - xh, runs[1].fs_hz, rpm)],
                           out_dir / "rpm_waterfall.png", ncols=3, shared_scale=[0, 0, 1],
                           panel_size_in=(4.6, 4.0))
    # up to the resonance near 3.5 kHz, where the mesh harmonics stand out of the noise
    plot_order_map(xp, runs[1].fs_hz, rpm, out_dir / "order_map.png", reference=xh,
                   label="pitted run-up", reference_label="healthy", max_order=1200,
                   order_resolution=0.5, mesh_order=pair.pinion.teeth, figsize=(13.0, 5.0))
    pitted_300 = recs[labels.index((300.0, "pitted"))]
    tsa = time_synchronous_average(pitted_300.signals["acceleration_m_s2"], pitted_300.fs_hz,
                                   tach_v=pitted_300.signals["tach_v"])
    plot_tsa(tsa.tsa, pair.pinion.teeth, out_dir / "tsa.png",
             title=f"TSA, pitted pinion at 300 rpm ({tsa.n_averages} revolutions)")
    plot_transmission_error(transmission_error_data(pair, grades=(5, 8), severity=severity, seed=seed,
                                                    speed_rpm=300.0, torque_nm=torque_nm),
                            out_dir / "transmission_error.png")
    table = pd.DataFrame(rows)
    _atomic_write_csv(table, out_dir / "summary.csv")
    arrays = {f"{c}_{s:.0f}rpm_{ch}": rec.signals[ch]
              for (s, c), rec in zip(labels, recs) for ch in rec.signals}
    tmp = out_dir / f".recordings.tmp-{os.getpid()}.npz"
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, out_dir / "recordings.npz")
    print(f"simulated {len(recs)} recordings x {duration_s:g} s in {elapsed:.2f} s")
    return table
