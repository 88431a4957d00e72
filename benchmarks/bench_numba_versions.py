"""The RK4 kernel's speed under several numba releases (why pyproject pins numba < 0.66).

    .venv/bin/python benchmarks/bench_numba_versions.py [--versions 0.65.1 0.68.1] [--rounds 2]

Each numba release (with the llvmlite its metadata asks for) is installed once with
``pip install --no-deps --target <cache>/numba-<v>`` beside this venv's numpy and the rest,
and compiles gearml into its own ``NUMBA_CACHE_DIR``. Then, in a fresh process per
version, one thread: one 1 s recording of the seed pair (500 rpm, 11.9 N m, RK4 6.25 µs,
``simulate_dynamics_batch(..., store_extras=False)``) after a first, compiling call; best of
7. The versions are run in turn, ``--rounds`` times. Prints each round and ends with one
``RESULT`` line: the best time per version and the ratio of each to the first version.
Needs the package registry (pip) the first time a version is asked for.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROBE = """
import time, numba, llvmlite
from gearml.physics import dynamics as dyn
from gearml.physics.geometry import gear_pair_preset
from gearml.physics.stiffness import mesh_stiffness
from gearml.physics.speed import SpeedProfile
pair = gear_pair_preset("seed_19_48")
params = dyn.dynamic_preset("physical", pair)
table = mesh_stiffness(pair)
speed = [SpeedProfile.constant(500.0, 1.0)]
run = lambda: dyn.simulate_dynamics_batch(pair, params, [table], speed, [11.9], 1.0, store_extras=False)
run()
best = float("inf")
for _ in range(7):
    t = time.perf_counter(); run(); best = min(best, time.perf_counter() - t)
print(f"{numba.__version__} {llvmlite.__version__} {best * 1e3:.2f}")
"""


def install(version: str, cache: Path) -> Path:
    """The folder holding numba ``version`` and its llvmlite (installed if missing)."""
    target = cache / f"numba-{version}"
    if (target / "numba").is_dir() and any(target.glob("llvmlite*")):
        return target
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target)]
    subprocess.run(pip + [f"numba=={version}"], check=True)
    meta = next(target.glob(f"numba-{version}.dist-info")) / "METADATA"
    req = re.search(r"^Requires-Dist: (llvmlite[^;\n]*)", meta.read_text(), re.M).group(1)
    subprocess.run(pip + [req.replace(" ", "").replace("llvmlite(", "llvmlite").rstrip(")")], check=True)
    return target


def measure(version: str, target: Path, cache: Path) -> float:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               NUMBA_CACHE_DIR=str(cache / f"jit-{version}"),
               PYTHONPATH=os.pathsep.join([str(target), str(REPO / "src")]))
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, check=True, capture_output=True, text=True)
    nb, llvm, ms = out.stdout.split()[-3:]
    if nb != version:
        raise SystemExit(f"asked for numba {version}, the probe imported {nb}")
    print(f"  numba {nb} (llvmlite {llvm}): one 1 s recording {float(ms):.1f} ms", flush=True)
    return float(ms)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--versions", nargs="+", default=["0.65.1", "0.68.1"])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--cache", default=str(Path.home() / ".cache" / "gearml-numba-versions"))
    args = ap.parse_args()
    cache = Path(args.cache)
    targets = {v: install(v, cache) for v in args.versions}
    best = {v: float("inf") for v in args.versions}
    for r in range(args.rounds):
        print(f"round {r + 1}:")
        for v in args.versions:
            best[v] = min(best[v], measure(v, targets[v], cache))
    first = args.versions[0]
    print("RESULT " + " ".join(f"numba_{v.replace('.', '_')}_ms={best[v]:.1f}" for v in args.versions)
          + " " + " ".join(f"ratio_{v.replace('.', '_')}_over_{first.replace('.', '_')}={best[v] / best[first]:.2f}"
                           for v in args.versions[1:]))


if __name__ == "__main__":
    main()
