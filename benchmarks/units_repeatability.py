"""How well do healthy recordings of one gearbox repeat, against what a pit changes?

For a units design (``generate experiment=demo_units``, overridden per row below) one unit's
recordings at 300 rpm are simulated without noise; each is time-synchronously averaged
(pinion, 64 marks a revolution from the speed channel, or the 1/rev tach) and compared with
the unit's first baseline recording: RMS of the TSA difference in % of the signal RMS, for
the unit's other healthy states (what the baseline-relative null must absorb) and for each
pitted state (what a detector must find). Also the largest fraction of time the teeth
separate in any of the unit's recordings.

    .venv/bin/python benchmarks/units_repeatability.py            # about 1 minute, 2 cores

Prints a table and ``RESULT key=value`` (healthy and very-severe differences of each row).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from gearml._app import compose_config
from gearml.datasets.design import build_design, spec_input, spec_pair_and_dynamics, spec_sensor
from gearml.features.tsa import reference_marks, time_synchronous_average
from gearml.signals.simulate import simulate_batch

ROWS = [  # (label, overrides)
    ("no wobble, perfect gears", ["errors=none", "operating.speed_fluctuation_rel=[0.0,0.0]"]),
    ("0-0.02 % wobble (demo_units)", []),
    ("0-0.5 % wobble (operating=paper)", ["operating.speed_fluctuation_rel=[0.0,0.005]"]),
    ("ISO 3-6, 11.9 N m, no wobble", ["experiment=demo_units_errors", "operating.speed_fluctuation_rel=[0.0,0.0]"]),
    ("ISO 3-6, 11.9 N m, 0-0.02 % (demo_units_errors)", ["experiment=demo_units_errors"]),
]
UNIT = "u0001"


def _tsa(rec, fs: float, angle: str) -> np.ndarray:
    sig = rec.signals
    marks, ppr = reference_marks(fs, tach_v=sig["tach_v"], rpm=sig["speed_rpm"], tsa_angle=angle,
                                 n=sig["acceleration_m_s2"].size)
    return time_synchronous_average(sig["acceleration_m_s2"], fs, rev_times_s=marks, pulses_per_rev=ppr,
                                    samples_per_rev=2000).tsa


def measure(overrides: list[str], speed_rpm: float) -> dict:
    base = [o for o in overrides if o.startswith("experiment=")] or ["experiment=demo_units"]
    cfg = compose_config("generate", base + [o for o in overrides if not o.startswith("experiment=")]
                         + ["units.n_units=2", f"operating.speeds_rpm=[{speed_rpm}]"])
    pair, specs = build_design(cfg)
    specs = sorted((s for s in specs if s["unit_id"] == UNIT), key=lambda s: s["state"])
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    items = [spec_input(s, pair, params, sensor=dataclasses.replace(spec_sensor(s), snr_db=None)) for s in specs]
    dyn = cfg["dynamics"]
    recs = simulate_batch(items, specs[0]["duration_s"], specs[0]["fs_hz"], method=dyn["method"],
                          step_s=dyn.get("step_s"))
    fs = specs[0]["fs_hz"]
    rms = float(np.sqrt(np.mean(recs[0].signals["acceleration_m_s2"] ** 2)))
    out = {"separation": float(np.max([r.metadata.get("separation_fraction", 0.0) for r in recs]))}
    for angle in ("speed", "tach"):
        ref = _tsa(recs[0], fs, angle)
        diffs = [100.0 * float(np.sqrt(np.mean((_tsa(r, fs, angle) - ref) ** 2))) / rms for r in recs[1:]]
        healthy = [d for s, d in zip(specs[1:], diffs) if s["fault_type"] == "healthy"]
        out[f"{angle}_healthy_max_pct"] = max(healthy)
        out.update({f"{angle}_{s['grade_name']}_pct": d for s, d in zip(specs[1:], diffs) if s["fault_type"] != "healthy"})
    return out


def main() -> None:
    results = []
    print(f"{'row':58s} {'healthy':>8s} {'slight':>7s} {'moder.':>7s} {'severe':>7s} {'v.sev.':>7s} "
          f"{'tach healthy':>13s} {'separated':>10s}  (TSA difference, % of RMS)")
    for (label, overrides), speed in itertools.product(ROWS, (300.0, 500.0)):
        r = measure(overrides, speed)
        label = f"{label}, {speed:.0f} rpm"
        results.append((label, r))
        print(f"{label:58s} {r['speed_healthy_max_pct']:8.2f} {r['speed_slight_pct']:7.2f} "
              f"{r['speed_moderate_pct']:7.2f} {r['speed_severe_pct']:7.2f} {r['speed_very_severe_pct']:7.2f} "
              f"{r['tach_healthy_max_pct']:13.2f} {100 * r['separation']:9.3f}%")
    print("RESULT " + " ".join(f"row{i}_healthy_pct={r['speed_healthy_max_pct']:.3f} "
                               f"row{i}_very_severe_pct={r['speed_very_severe_pct']:.3f}"
                               for i, (_, r) in enumerate(results)))


if __name__ == "__main__":
    main()
