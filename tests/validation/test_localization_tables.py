"""gearml.validation.localization: the accuracy table counts what it says, and the
SpectraQuest report covers every file, gear and accelerometer with the tooth in range."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gearml.validation.localization import SQ_GEARS, accuracy_table, channel_agreement, spectraquest_localization

REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "spectraquest-gfd"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real recordings not found at {REAL} "
                                "(the ../shared data folder is absent)")


def test_accuracy_table_counts_right_teeth_and_neighbours_round_the_gear():
    t = pd.DataFrame({"snr_db": [20.0] * 4, "grade_name": ["slight"] * 4, "teeth": 19,
                      "faulty_tooth": [0, 5, 18, 3], "tooth_baseline": [0, 6, 0, 9],
                      "tooth_cold": [0, 5, 18, 3]})
    row = accuracy_table(t).iloc[0]
    assert row.n == 4 and row.baseline == 0.25 and row.cold == 1.0
    assert row.baseline_within_1 == 0.75          # 6 next to 5, 0 next to 18 round the gear


@needs_real
def test_spectraquest_report_covers_every_file_gear_and_channel():
    t = spectraquest_localization(REAL)
    assert len(t) == 14 * len(SQ_GEARS) * 4
    for gear, (teeth, _) in SQ_GEARS.items():
        g = t[t.gear == gear]
        assert g.tooth.between(0, teeth - 1).all() and np.isfinite(g.score).all()
    a = channel_agreement(t)
    assert len(a) == 14 * len(SQ_GEARS) and a.channels_agreeing.between(1, 4).all()


@pytest.mark.slow
def test_signature_knowing_oracle_names_the_pitted_tooth_of_severe_pits(ci_units_root):
    """The oracle turns the noiseless signature tooth by tooth (order k times
    exp(-i 2pi k dj / Z)): with the sign or the origin wrong it would name another tooth.
    ci_units: 4 gearboxes with a severe pit at 20 dB, 1 s at 300 rpm."""
    from gearml.datasets.store import open_dataset
    from gearml.validation.localization import localization_table
    ds = open_dataset(ci_units_root / "datasets" / "ci_units")
    t = localization_table(ds, dynamics=ds.card["config"]["dynamics"])
    assert len(t) == 4 and (t.tooth_oracle == t.faulty_tooth).all(), t[["faulty_tooth", "tooth_oracle"]]
