"""What the faulty-tooth localization says on the SpectraQuest files (issue #17).

    .venv/bin/python benchmarks/localization_spectraquest.py [--folder ../shared/data/spectraquest-gfd]

The files have no tach, so ``gearml.predict`` names no tooth on them (``no_tach``). This
asks the weaker question the data can answer: the TSA of each file starts at its first
sample, an origin all four accelerometers of that file share, so a tooth-locked event (a
broken tooth) should be named at the same tooth on every channel of a file -- more often
on the broken-tooth files than on the healthy ones. Cold localization
(:func:`gearml.validation.localization.spectraquest_localization`) on the 32-tooth input
gear and the 80-tooth gear of the first stage (which gear is broken is undocumented), input
revolutions from a1's 32x line. Prints per file and gear the teeth named on a1-a4 and how
many agree within one tooth, and one RESULT line (mean agreeing channels, broken vs
healthy, per gear).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--folder", default=str(ROOT.parent / "shared" / "data" / "spectraquest-gfd"))
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import pandas as pd

    from gearml.validation.localization import channel_agreement, spectraquest_localization
    t0 = time.perf_counter()
    agree = channel_agreement(spectraquest_localization(args.folder))
    pd.set_option("display.width", 160)
    print(agree.sort_values(["gear", "label", "load_percent"]).to_string(index=False, float_format=lambda v: f"{v:.0f}"))
    mean = agree.groupby(["gear", "label"]).channels_agreeing.mean()
    print("RESULT " + " ".join(f"agree_{g}_{lab}={v:.2f}" for (g, lab), v in mean.items())
          + f" wall_s={time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
