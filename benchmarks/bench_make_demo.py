"""How long ``make demo`` takes after setup, step by step, against its 5-minute budget (issue #15).

    .venv/bin/python benchmarks/bench_make_demo.py [--keep]

Runs the Makefile's ``demo`` steps as ``make demo`` runs them (the same commands, read from
the ``demo:`` target so the two cannot drift apart), each as a fresh process, into a
temporary ``data_root`` (the figures into its ``demo/``; the MLflow store and registry are
its own, so nothing under ``data/`` is touched), and prints each step's wall time, the
total, and one ``RESULT`` line whose ratio is the total over the issue's 300 s budget (< 1:
inside it). Prints each training run's test line, so the time is for a demo that worked.
``--keep`` leaves the temporary folder for a look.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUDGET_S = 300.0


def demo_steps(makefile: Path = REPO / "Makefile") -> list[list[str]]:
    """The commands of the Makefile's ``demo`` target, ``$(PY)`` replaced by this Python."""
    text = makefile.read_text()
    block = re.search(r"^demo:[^\n]*\n((?:\t[^\n]*\n)+)", text, flags=re.M)
    if block is None:
        raise SystemExit(f"{makefile}: no demo target")
    return [[sys.executable if w == "$(PY)" else w for w in shlex.split(line.strip())]
            for line in block.group(1).splitlines() if line.strip()]


def _with_root(cmd: list[str], root: Path) -> list[str]:
    """Point a step at ``root``: the demo's ``--out``, the registry's ``--data-root``,
    ``data_root=`` for the Hydra apps."""
    module = cmd[2] if len(cmd) > 2 and cmd[1] == "-m" else ""
    if module == "gearml.demo":
        return [*cmd, "--out", str(root / "demo")]
    if module == "gearml.registry":
        return [*cmd[:3], "--data-root", str(root), *cmd[3:]]
    return [*cmd, f"data_root={root}"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", action="store_true", help="keep the temporary data_root")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="gearml-demo-"))
    # the store is the data_root's own (the train config's default), not a user's server
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    times = []
    try:
        for cmd in demo_steps():
            cmd = _with_root(cmd, root)
            t0 = time.perf_counter()
            out = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
            dt = time.perf_counter() - t0
            name = " ".join(c for c in cmd[2:] if not c.startswith(("data_root=", str(root))))
            times.append((name, dt))
            if out.returncode:
                print(out.stdout[-3000:], out.stderr[-3000:], sep="\n")
                raise SystemExit(f"step failed (exit {out.returncode}): {name}")
            tests = [ln.strip() for ln in out.stdout.replace("\r", "\n").splitlines()
                     if ln.strip().startswith("model ") and "detection balanced acc" in ln]
            print(f"{dt:7.1f} s  {name}" + (f"\n           {tests[0]}" if tests else ""), flush=True)
    finally:
        if args.keep:
            print(f"kept {root}")
        else:
            shutil.rmtree(root, ignore_errors=True)
    total = sum(t for _, t in times)
    print(f"{total:7.1f} s  in all (budget {BUDGET_S:.0f} s)")
    print(f"RESULT make_demo_s={total:.1f} " + " ".join(f"step{i + 1}_s={t:.1f}" for i, (_, t) in enumerate(times))
          + f" ratio_to_budget={total / BUDGET_S:.2f}")


if __name__ == "__main__":
    main()
