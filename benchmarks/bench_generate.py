"""Dataset generation: the embedded demo dataset end to end, and peak memory vs size.

    .venv/bin/python benchmarks/bench_generate.py            # the demo (1) and memory (2)
    .venv/bin/python benchmarks/bench_generate.py --fleet    # the full-size design (3)

1. Wall time of ``python -m gearml.generate`` on the demo default (5 grades x 3 speeds x
   3 torques x 4 seeds = 180 recordings of 2 s at 10 kHz; target <= 60 s on 2 cores),
   all cores against one process (the obvious alternative) in the same run.
2. Peak RSS of a single-process run for N and 4N recordings: shards are written one by
   one, so it must not grow with N.
3. ``--fleet``: wall time of ``python -m gearml.generate experiment=fleet`` (800 units,
   19,200 recordings of 2 s; issue #15's target <= 30 min on 2 cores), all cores, plots off,
   into a temporary folder (4.6 GB of disk while it runs), against the same design's
   one-process rate measured on its first 480 recordings in the same run.
Each run is a fresh subprocess into a temporary folder (includes start-up and numba cache
loading, excludes nothing).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _run(args: list[str]) -> tuple[float, float]:
    """(wall s, peak RSS MiB of the main process) of one generate run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "gearml.generate", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"generate {args} failed")
    return wall, usage.ru_maxrss / 1024.0


def _fleet() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        _run([f"data_root={tmp}/warm", "experiment=ci"])
        t_one, _ = _run([f"data_root={tmp}/one", "experiment=fleet", "units.n_units=20", "executor.n_jobs=1",
                         "plots=false"])
        t_all, rss = _run([f"data_root={tmp}/all", "experiment=fleet", "executor.n_jobs=-1", "plots=false"])
        # the content hash, so a run also shows whether the libraries moved the bytes
        content = json.loads((Path(tmp) / "all" / "datasets" / "fleet" / "dataset.json").read_text())["content_hash"]
    n, n_one = 19200, 20 * 24
    print(f"fleet ({n} x 2 s @ 10 kHz): all cores {t_all / 60:.1f} min ({n / t_all:.1f} rec/s, target <= 30 min); "
          f"one process on {n_one} recordings {n_one / t_one:.1f} rec/s; speed-up {(n / t_all) / (n_one / t_one):.2f}x; "
          f"peak RSS of the main process {rss:.0f} MiB")
    print(f"RESULT fleet_wall_min={t_all / 60:.1f} fleet_rec_per_s={n / t_all:.1f} "
          f"one_process_rec_per_s={n_one / t_one:.1f} parallel_speedup={(n / t_all) / (n_one / t_one):.2f} "
          f"load_after={os.getloadavg()[0]:.1f} fleet_content_hash={content}")


def main() -> None:
    if "--fleet" in sys.argv[1:]:
        _fleet()
        return
    with tempfile.TemporaryDirectory() as tmp:
        # warm the numba cache so neither timed run pays compilation
        _run([f"data_root={tmp}/warm", "experiment=ci"])
        t_all, _ = _run([f"data_root={tmp}/all", "executor.n_jobs=-1", "plots=false"])
        t_one, _ = _run([f"data_root={tmp}/one", "executor.n_jobs=1", "plots=false"])
        n, dur = 180, 2.0
        print(f"demo dataset ({n} x {dur:g} s @ 10 kHz): all cores {t_all:.1f} s "
              f"({n / t_all:.1f} rec/s, {n * dur / t_all:.1f} signal-s/s); one process "
              f"{t_one:.1f} s; speed-up {t_one / t_all:.2f}x (target <= 60 s)")
        base = ["experiment=ci", "executor.n_jobs=1", "plots=false", "shard_size=8",
                "sensor.duration_s=4.0"]
        _, rss_n = _run(base + [f"data_root={tmp}/n", "replicates=8"])        # 16 recordings
        _, rss_4n = _run(base + [f"data_root={tmp}/4n", "replicates=32"])     # 64 recordings
        print(f"peak RSS, one process, 4 s recordings: N=16 -> {rss_n:.0f} MiB, "
              f"4N=64 -> {rss_4n:.0f} MiB (ratio {rss_4n / rss_n:.2f})")
    print(f"RESULT demo_wall_s={t_all:.1f} demo_rec_per_s={n / t_all:.1f} "
          f"demo_signal_s_per_s={n * dur / t_all:.1f} parallel_speedup={t_one / t_all:.2f} "
          f"rss_n_mib={rss_n:.0f} rss_4n_mib={rss_4n:.0f} rss_ratio={rss_4n / rss_n:.2f}")


if __name__ == "__main__":
    main()
