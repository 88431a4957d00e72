"""Which recordings the learned modulation subspace is fitted on (gearml.training.modulation)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gearml.features.modulation import N_BUMPS
from gearml.training.modulation import FIT_MIN_GRADE, FIT_MIN_SNR_DB, fit_recordings, fit_subspace


def _manifest(n_units=12, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for u in range(n_units):
        for state, grade in enumerate([0, 0, 0, 1, 2, 3, 4]):
            for snr in (0.0, 10.0, 20.0, 30.0, np.nan):
                rows.append({"recording_id": f"u{u}s{state}n{snr}", "unit_id": f"u{u}", "baseline": state < 2,
                             "fault_type": "pitting" if grade else "none", "grade": grade, "snr_db": snr,
                             "faulty_tooth": int(rng.integers(19)) if grade else -1})
    return pd.DataFrame(rows)


def test_only_training_units_pitted_clear_recordings_are_used_and_the_cap_is_seeded():
    m = _manifest()
    split_of = {r: ("train" if int(u[1:]) < 6 else "val" if int(u[1:]) < 9 else "test")
                for r, u in zip(m.recording_id, m.unit_id)}
    ids = fit_recordings(m, split_of, seed=0)
    got = m.set_index("recording_id").loc[ids]
    assert set(got.unit_id) == {f"u{u}" for u in range(6)}               # never a val or test unit
    assert (got.grade >= FIT_MIN_GRADE).all() and not got.baseline.any()
    assert (got.snr_db.fillna(np.inf) >= FIT_MIN_SNR_DB).all()           # noise-free recordings count
    assert len(ids) == 6 * 3 * 3                                          # units x grades 2-4 x (20, 30 dB, none)
    few = fit_recordings(m, split_of, seed=0, max_recordings=10)
    assert len(few) == 10 and set(few) <= set(ids)
    assert few == fit_recordings(m, split_of, seed=0, max_recordings=10)
    assert few != fit_recordings(m, split_of, seed=1, max_recordings=10)


def test_fit_subspace_needs_coefficients_and_says_why():
    with pytest.raises(ValueError, match="no training recording has modulation coefficients"):
        fit_subspace(pd.DataFrame({"recording_id": ["a"]}))
    cols = {f"c{i}": [1.0 if i == 0 else 0.0] for i in range(2 * N_BUMPS)}
    with pytest.raises(ValueError, match="needs at least 2"):
        fit_subspace(pd.DataFrame({"recording_id": ["a"], **cols}))


def test_modulation_on_a_design_without_units_is_a_config_error(ci_root, tmp_path):
    """features.modulation fits its subspace on training units' pitted recordings: on a
    dataset that is not a units design it is refused with the reason (a TrainConfigError,
    exit 2 from the command line), before any feature is computed."""
    import shutil

    from gearml._app import compose_config
    from gearml.training.run import TrainConfigError, train
    root = tmp_path / "root"
    shutil.copytree(ci_root, root)
    cfg = compose_config("train", ["experiment=train_ci", f"data_root={root}",
                                   f"logger.tracking_uri=sqlite:///{root}/mlflow.db",
                                   "features.modulation=true", "trainer.progress=false"])
    cfg["_cwd"] = str(root)
    with pytest.raises(TrainConfigError, match="features.modulation = true: dataset .* is not a units design"):
        train(cfg)
