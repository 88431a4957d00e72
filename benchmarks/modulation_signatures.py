"""What a pit's signature looks like to the detectors, on held-out units (issue #15).

    .venv/bin/python benchmarks/modulation_signatures.py [--experiment fleet] [--units 40] [-- train overrides]

For the first ``--units`` test units of ``train experiment=<experiment>``: every monitored
recording's whitened TSA difference from its unit's baseline at its operating point
(:func:`gearml.features.baseline.whitened_difference`), and for the pitted ones the
signature itself, ``S = TSA(f) - TSA(h)`` of the recording's noiseless twin pair
(:func:`gearml.validation.detectability.noiseless_twins`), whitened the same way. Prints

* where the signature's energy lies: the median fraction inside its tooth's window
  (:func:`gearml.features.localization.tooth_windows`), and the median fraction the
  modulation templates of :func:`gearml.features.modulation.modulation_basis` (16, from the
  noisy baseline), the 2 learned directions (fitted on the training units as
  ``train features.modulation=true`` fits them) and their mean direction (the one-sided
  matched filter's template, ``rel_mf_z_max``) hold;
* AUROC per SNR (pooled over the units, healthy recordings of the same unit and point
  scored with each pitted recording's signature) of: the *oracle* matched filter that knows
  each signature (largest over the teeth of ``Re <S turned to tooth j, w> / ||S||``), the
  energy detector weighted by the signature's magnitude spectrum (knows ``|S|``, not its
  phase), and the transfer-weighted tooth-window energy (``tooth_z_max``, no knowledge);
* the oracle's best balanced accuracy per SNR, ``(1 + max(TPR - FPR)) / 2`` over every
  threshold on those scores: the threshold picked in hindsight on the test recordings, so
  an upper bound on what a detector with a threshold fixed beforehand can reach;

and one ``RESULT`` line. ~5 min for 40 fleet units on this 2-core machine (the twins'
simulation and the subspace fit are most of it).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _window_z(white, gain, teeth: int) -> float:
    """The largest tooth-window energy z-score of ``white`` weighted by ``gain``."""
    from gearml.features.localization import tooth_energy_z
    k = white.size + 1
    w, p, g = np.zeros(k + 1, complex), np.zeros(k + 1), np.zeros(k + 1)
    w[1:k], p[1:k], g[1:k] = white, 1.0, gain
    return float(np.max(tooth_energy_z(w, p, g, 2 * k, teeth)[0]))


def _mf(white, sig, teeth: int) -> float:
    """The oracle: the largest over the teeth of the whitened matched filter for ``sig``."""
    n = min(white.size, sig.size)
    o = np.arange(1, n + 1)
    turns = np.exp(-2j * np.pi * np.outer(np.arange(teeth), o) / teeth)
    return float(np.max(np.real(np.conj(sig[:n] * turns) @ white[:n])) / np.linalg.norm(sig[:n]))


def _capture(basis, s) -> float:
    q, _ = np.linalg.qr(basis)
    return float(np.sum((q.T @ s) ** 2) / np.sum(s ** 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", default="fleet")
    ap.add_argument("--units", type=int, default=40, help="the first N test units")
    ap.add_argument("extra", nargs="*", help="further train overrides (after --), e.g. data.dataset=...")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    import pandas as pd
    from sklearn.metrics import roc_auc_score, roc_curve

    from gearml._app import compose_config
    from gearml.datasets.feature_cache import OPERATING_POINT, modulation_coefficient_table
    from gearml.datasets.store import open_dataset
    from gearml.datasets.feature_cache import stored_recording_tsas
    from gearml.features.baseline import tsa_baseline, whitened_difference
    from gearml.features.localization import tooth_windows
    from gearml.features.modulation import modulation_basis
    from gearml.physics.geometry import gear_pair_preset
    from gearml.training.modulation import fit_recordings, fit_subspace
    from gearml.training.run import RunContext, TrainConfig
    from gearml.validation.detectability import noiseless_signatures

    t0 = time.perf_counter()
    public, _ = RunContext.split(compose_config("train", [f"experiment={args.experiment}", *args.extra]))
    cfg = TrainConfig.from_dict(public)
    ds = open_dataset(cfg.data.path(ROOT))
    split = cfg.data.split.assign(ds.manifest)
    split_of = dict(zip(ds.manifest.recording_id, split))
    sub = fit_subspace(modulation_coefficient_table(ds, fit_recordings(ds.manifest, split_of, cfg.seed),
                                                    cfg.features, progress=True))
    man = ds.manifest[split.to_numpy() == "test"]
    man = man[man.unit_id.isin(sorted(man.unit_id.unique())[:args.units])]
    pair = gear_pair_preset(str(man.gear_pair.iloc[0]))
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    z = teeth[0]
    ch = list(ds.channels)
    angle = cfg.features.get("tsa_angle", "speed")

    def pinion(i):
        return stored_recording_tsas(ds.signals(int(i)), ch, ds.fs_hz, teeth, angle)[0]

    rows = []
    for (unit, *_), mp in man.groupby(["unit_id", *OPERATING_POINT], sort=True):
        base = tsa_baseline([pinion(i) for i in mp.index[mp.baseline.astype(bool)]])
        for i, r in mp[~mp.baseline.astype(bool)].iterrows():
            wd = whitened_difference(pinion(i), base, z)
            rows.append({"recording_id": r.recording_id, "unit": unit, "point": tuple(r[k] for k in OPERATING_POINT),
                         "grade": int(r.grade), "snr_db": float(r.snr_db), "tooth": int(r.faulty_tooth),
                         "white": wd.white, "noise": wd.noise, "gain": wd.transfer_gain, "base": base.spectrum})
    table = pd.DataFrame(rows).set_index("recording_id")
    pitted = man[(man.fault_type == "pitting") & ~man.baseline.astype(bool)]
    sigs = {}
    for s, full in noiseless_signatures(ds, pitted, ds.card["config"]["dynamics"], angle, 16, True, "noiseless twins"):
        x = table.loc[s["recording_id"]]
        k = min(x.white.size + 1, full.size - 1)
        full = full[1:k]
        sig = np.zeros(x.white.size, complex)
        sig[:k - 1] = full / np.sqrt(x.noise[:k - 1])
        sigs[s["recording_id"]] = sig

    scores, shares = [], []
    for rid, sig in sigs.items():
        x = table.loc[rid]
        healthy = table[(table.unit == x.unit) & (table.point == x.point) & (table.grade == 0)]
        k = x.white.size + 1
        spec = np.zeros(k + 1, complex)
        spec[1:k] = sig
        e = np.fft.irfft(spec, n=2 * k) ** 2
        s_real = np.concatenate([sig.real, sig.imag])
        full = modulation_basis(x.base, x.noise, z, [x.tooth])[0]
        shares.append({"recording_id": rid, "snr_db": x.snr_db, "grade": x.grade,
                       "deflection": float(np.linalg.norm(sig)), "in_window": float(e[tooth_windows(2 * k, z) == x.tooth].sum() / e.sum()),
                       "templates_16": _capture(full, s_real), "learned_2": _capture(full @ sub.matrix, s_real),
                       "mean_1": _capture(full @ np.asarray(sub.mean_direction)[:, None], s_real)})
        mag = np.abs(sig) / np.abs(sig).max()
        for kind, y in [("faulty", x)] + [("healthy", h) for _, h in healthy.iterrows()]:
            scores.append({"snr_db": x.snr_db, "faulty": kind == "faulty", "oracle": _mf(y.white, sig, z),
                           "magnitude": _window_z(y.white[:mag.size], mag[:y.white.size], z),
                           "window": _window_z(y.white, y.gain, z)})
    sh, sc = pd.DataFrame(shares), pd.DataFrame(scores)
    print(f"{args.experiment}: {args.units} test units, {len(sh)} pitted recordings; learned directions "
          + " / ".join(f"{v:.3f}" for v in sub.variance_fraction) + f" of {sub.n_fitted} training vectors")
    cols = ["in_window", "templates_16", "learned_2", "mean_1"]
    print("median fraction of the whitened signature's energy:")
    print(sh.groupby("snr_db")[cols].median().round(3).to_string())
    print("per grade (all SNRs), with the median whitened deflection ||S||:")
    print(sh.groupby("grade")[cols + ["deflection"]].median().round(3).to_string())
    weak = sh[sh.deflection < 6.0]
    if len(weak):
        print(f"signatures with ||S|| < 6 ({len(weak)}; the hard ones): median fractions "
              + ", ".join(f"{c} {weak[c].median():.3f}" for c in cols))
    out = {k: float(sh[k].median()) for k in cols}
    print("AUROC per SNR (pooled; healthy recordings scored with each signature of their unit and point):")
    for snr, g in sc.groupby("snr_db"):
        line = {m: roc_auc_score(g.faulty, g[m]) for m in ("oracle", "magnitude", "window")}
        # the oracle's best balanced accuracy, its threshold chosen on these same scores (an
        # upper bound for any threshold a detector could have chosen beforehand): (1 + max J) / 2
        fpr, tpr, _ = roc_curve(g.faulty, g.oracle)
        best_bal = 0.5 * (1.0 + float(np.max(tpr - fpr)))
        print(f"  {snr:g} dB: " + ", ".join(f"{m} {v:.3f}" for m, v in line.items())
              + f"; oracle's best balanced accuracy {best_bal:.3f}")
        out.update({f"{m}_auroc_snr{snr:g}": v for m, v in line.items()})
        out[f"oracle_best_balanced_accuracy_snr{snr:g}"] = best_bal
    print("RESULT " + " ".join(f"{k}={v:.3f}" for k, v in out.items()) + f" wall_s={time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
