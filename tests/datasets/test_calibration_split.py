"""data.split.calibration_fraction: conformal calibration units held out of training,
validation and test, per SNR, without moving the test and validation units."""

import numpy as np
import pandas as pd
import pytest

from gearml.datasets.config import SplitConfig
from gearml.datasets.splits import CALIBRATION, assign_unit_splits, check_no_leak, limit_train_units


def _units_manifest(n_units=60, per_unit=6, snrs=(0.0, 10.0, 20.0)) -> pd.DataFrame:
    rows = [{"unit_id": f"u{u:03d}", "snr_db": snrs[u % len(snrs)], "state": s,
             "recording_id": f"u{u:03d}-s{s}"} for u in range(n_units) for s in range(per_unit)]
    return pd.DataFrame(rows).sample(frac=1.0, random_state=0).reset_index(drop=True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_calibration_units_are_in_no_other_split_and_test_val_do_not_move(seed):
    m = _units_manifest()
    before = assign_unit_splits(m, 0.2, 0.2, seed)
    after = assign_unit_splits(m, 0.2, 0.2, seed, calibration_fraction=0.2)
    units = lambda s, name: set(m.unit_id[s == name])  # noqa: E731
    cal = units(after, CALIBRATION)
    assert cal and not cal & (units(after, "train") | units(after, "val") | units(after, "test"))
    # the test and validation units are those of the run without calibration units
    assert units(after, "test") == units(before, "test") and units(after, "val") == units(before, "val")
    assert cal <= units(before, "train")
    check_no_leak(m.unit_id, after)
    # every SNR has calibration units (4 of its 20)
    per_snr = m[after == CALIBRATION].groupby("snr_db").unit_id.nunique()
    assert per_snr.to_dict() == {0.0: 4, 10.0: 4, 20.0: 4}
    # learning curves keep the calibration units out of training
    limited = limit_train_units(m, after, 5, seed)
    assert units(limited, CALIBRATION) == cal and len(units(limited, "train")) == 5


def test_zero_fraction_is_the_split_of_before_and_errors_name_the_setting():
    m = _units_manifest()
    np.testing.assert_array_equal(assign_unit_splits(m, 0.25, 0.25, 0, calibration_fraction=0.0),
                                  assign_unit_splits(m, 0.25, 0.25, 0))
    with pytest.raises(ValueError, match="calibration_fraction = 1.5"):
        assign_unit_splits(m, 0.25, 0.25, 0, calibration_fraction=1.5)
    with pytest.raises(ValueError, match=r"test_fraction \+ val_fraction \+ calibration_fraction"):
        assign_unit_splits(m, 0.4, 0.4, 0, calibration_fraction=0.2)
    with pytest.raises(ValueError, match="data.split.calibration_fraction = 0.2: only with data.split.by = unit"):
        SplitConfig(by="condition", calibration_fraction=0.2)
    s = SplitConfig(by="unit", test_fraction=0.2, val_fraction=0.2, calibration_fraction=0.2).assign(m)
    assert (s == CALIBRATION).sum() == 12 * 6
