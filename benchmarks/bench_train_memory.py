"""Peak memory of training against the number of training recordings (issue #15).

    .venv/bin/python benchmarks/bench_train_memory.py [--experiment fleet] [--units 140 560]
        [--model hgb] [-- train overrides]

Runs ``python -m gearml.train experiment=<experiment> data.split.train_units=N`` for N and
4N training gearboxes (the feature cache already filled, so both runs only read it and
train), each a fresh subprocess, and reports the peak resident memory of each (``wait4``
rusage) and their ratio: training that streams from the dataset and the feature cache
with bounded memory gives a ratio near 1 (the issue's "flat from N to 4N"); one that holds
every training recording's inputs grows with N. Train overrides after ``--`` go to both runs
(``features.modulation=false`` keeps the learned statistics, whose subspace is refitted for
every training subset, out of a memory comparison). Ends with one ``RESULT`` line.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str]) -> tuple[float, float]:
    """(wall s, peak RSS MiB) of one train run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "gearml.train", *args], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"train {args} failed")
    return time.perf_counter() - t0, usage.ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", default="fleet")
    ap.add_argument("--units", type=int, nargs=2, default=[140, 560], metavar=("N", "FOUR_N"))
    ap.add_argument("--model", default="hgb")
    ap.add_argument("extra", nargs="*", help="further train overrides (after --)")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = {}
    for n in args.units:
        wall, rss = _run([f"experiment={args.experiment}", f"model={args.model}", f"data.split.train_units={n}",
                          "trainer.progress=false", *args.extra])
        out[n] = (wall, rss)
        print(f"train_units={n}: {wall:.0f} s, peak RSS {rss:.0f} MiB", flush=True)
    (n1, (w1, r1)), (n2, (w2, r2)) = out.items()
    print(f"RESULT rss_n_mib={r1:.0f} rss_4n_mib={r2:.0f} rss_ratio={r2 / r1:.2f} units={n1},{n2} "
          f"wall_s={w1:.0f},{w2:.0f}")


if __name__ == "__main__":
    main()
