"""gearml.datasets.splits: no recording, held-out operating condition or validation seed
in two splits, checked over many random manifests (seeded, numpy only), plus its errors."""

import math

import numpy as np
import pandas as pd
import pytest

from gearml.datasets.splits import SPLITS, assign_splits, check_no_leak, split_by_file

N_MANIFESTS = 250


def _random_manifest(rng: np.random.Generator) -> pd.DataFrame:
    """Recordings on a speed x torque x replicate grid (1-3 grades per point), with random
    holes, shuffled rows and a non-default index; speeds/torques as ints or floats."""
    speeds = rng.choice([300.0, 400.0, 500.0, 750.0, 1200.0], size=rng.integers(1, 5), replace=False)
    torques = rng.choice([2.0, 8.0, 11.9, 20.0], size=rng.integers(1, 4), replace=False)
    n_reps = int(rng.integers(2, 7))
    n_grades = int(rng.integers(1, 4))
    rows = [(s, t, r, g) for s in speeds for t in torques for r in range(n_reps) for g in range(n_grades)]
    keep = rng.random(len(rows)) > rng.uniform(0.0, 0.4)          # sparse designs too
    rows = [row for row, k in zip(rows, keep) if k] or rows[:1]
    m = pd.DataFrame(rows, columns=["speed_rpm", "torque_nm", "replicate", "grade"])
    if rng.random() < 0.3:                                          # ints as a YAML list gives them
        m["speed_rpm"] = m.speed_rpm.astype(int)
    m = m.sample(frac=1.0, random_state=int(rng.integers(2**31))).reset_index(drop=True)
    m.index = pd.Index(rng.permutation(10 * len(m))[:len(m)] + 7)
    m["recording_id"] = [f"rec-{i:05d}" for i in rng.permutation(len(m))]
    m["seed"] = rng.choice(2**31, size=len(m), replace=False)
    return m


def _random_request(rng, m: pd.DataFrame):
    cells = sorted(set(zip(m.speed_rpm.astype(float), m.torque_nm.astype(float))))
    k = int(rng.integers(1, len(cells) + 1))
    test = [list(cells[i]) for i in rng.choice(len(cells), size=k, replace=False)]
    reps = sorted(int(r) for r in m.replicate.unique())
    if rng.random() < 0.5:
        val, frac = None, float(rng.choice([0.1, 0.25, 0.5, 0.75]))
    else:
        val = [int(r) for r in rng.choice(reps, size=int(rng.integers(1, len(reps) + 1)), replace=False)]
        frac = 0.25
    return test, val, frac


def _contract(m: pd.DataFrame, test, val, frac) -> pd.Series:
    """The split the module documents, written out independently of it."""
    cells = {(float(s), float(t)) for s, t in test}
    reps = sorted(int(r) for r in m.replicate.unique())
    if val is None:
        val = reps[-max(1, math.ceil(frac * len(reps))):]
    out = []
    for s, t, r in zip(m.speed_rpm, m.torque_nm, m.replicate):
        out.append("test" if (float(s), float(t)) in cells else "val" if int(r) in set(val) else "train")
    return pd.Series(out, index=m.index, name="split")


def _windows(m: pd.DataFrame, split: pd.Series, rng) -> pd.DataFrame:
    """A feature table: each recording cut into 1-4 windows, which inherit its split."""
    n = rng.integers(1, 5, size=len(m))
    w = m.loc[m.index.repeat(n)].assign(split=split.loc[m.index.repeat(n)].to_numpy())
    return w.sample(frac=1.0, random_state=0).reset_index(drop=True)


def test_random_manifests_never_leak_a_recording_condition_or_seed():
    rng = np.random.default_rng(20240613)
    n_ok = n_refused = 0
    for _ in range(N_MANIFESTS):
        m = _random_manifest(rng)
        test, val, frac = _random_request(rng, m)
        expected = _contract(m, test, val, frac)
        reps = sorted(int(r) for r in m.replicate.unique())
        val_reps = set(reps[-max(1, math.ceil(frac * len(reps))):] if val is None else val)
        improper = not val_reps < set(reps)        # e.g. the default takes every replicate
        empty = [name for name in SPLITS if not (expected == name).any()]
        if improper or empty:
            with pytest.raises(ValueError, match="proper subset" if improper else f"split '{empty[0]}' is empty"):
                assign_splits(m, test, val, frac)
            n_refused += 1
            continue
        split = assign_splits(m, test, val, frac)
        n_ok += 1
        assert split.name == "split" and split.index.equals(m.index)
        pd.testing.assert_series_equal(split, expected)
        part = {name: m[split == name] for name in SPLITS}
        assert all(len(p) for p in part.values())
        # a recording (and so its seed) lies in exactly one split
        for key in ("recording_id", "seed"):
            sets = [set(part[name][key]) for name in SPLITS]
            assert not (sets[0] & sets[1] or sets[0] & sets[2] or sets[1] & sets[2]), key
        # the test set's operating conditions are never seen in training or validation
        cond = {name: set(zip(p.speed_rpm.astype(float), p.torque_nm.astype(float))) for name, p in part.items()}
        assert not cond["test"] & (cond["train"] | cond["val"])
        assert cond["test"] == {(float(s), float(t)) for s, t in test}
        # validation seeds are replicates training never sees
        assert not set(part["train"].replicate) & set(part["val"].replicate)
        # windows inherit their recording's split: the leak check passes on them
        w = _windows(m, split, rng)
        check_no_leak(w.recording_id, w.split)
        # the row order of the manifest does not matter
        shuffled = m.sample(frac=1.0, random_state=1)
        pd.testing.assert_series_equal(assign_splits(shuffled, test, val, frac).loc[m.index], split)
    assert n_ok > N_MANIFESTS // 2 and n_refused > 10          # both paths were exercised


def test_default_validation_is_the_highest_replicates():
    m = pd.DataFrame([(s, 8.0, r) for s in (300.0, 500.0) for r in range(8)],
                     columns=["speed_rpm", "torque_nm", "replicate"])
    for frac, val in ((0.25, {6, 7}), (0.1, {7}), (0.5, {4, 5, 6, 7})):
        split = assign_splits(m, [[500.0, 8.0]], val_fraction=frac)
        assert set(m.replicate[split == "val"]) == val
        assert set(m.replicate[split == "train"]) == set(range(8)) - val
        assert (split[m.speed_rpm == 500.0] == "test").all()
    # test_conditions given as ints match the manifest's floats
    assert (assign_splits(m, [[500, 8]]) == assign_splits(m, [[500.0, 8.0]])).all()


def test_check_no_leak_names_the_recordings_in_two_splits():
    rng = np.random.default_rng(3)
    for _ in range(100):
        n_rec = int(rng.integers(2, 30))
        rec_split = pd.Series(rng.choice(SPLITS, size=n_rec), index=[f"r{i}" for i in range(n_rec)])
        groups = pd.Series(np.repeat(rec_split.index, rng.integers(1, 5, size=n_rec)))
        split = groups.map(rec_split)
        check_no_leak(groups, split)                              # consistent: silent
        # move some windows of k recordings (with at least two windows) to another split
        multi = groups.value_counts()
        multi = multi[multi > 1].index
        if not len(multi):
            continue
        k = int(rng.integers(1, len(multi) + 1))
        moved = set(rng.choice(multi, size=k, replace=False))
        leaked = split.copy()
        for g in moved:
            i = groups.index[groups == g][0]
            leaked[i] = next(s for s in SPLITS if s != split[i])
        with pytest.raises(ValueError, match=rf"^{k} recordings appear in more than one split, e\.g\. ") as e:
            check_no_leak(groups, leaked)
        named = e.value.args[0].split("e.g. ")[1]
        assert sum(f"'{g}'" in named for g in moved) == min(k, 3)
    # positional: only the values are compared, not the indexes
    check_no_leak(pd.Series(["a", "a"], index=[0, 1]), pd.Series(["val", "val"], index=[5, 9]))


def test_split_by_file_keeps_every_window_of_a_file_together():
    rng = np.random.default_rng(11)
    for _ in range(100):
        names = [f"f{i}.csv.gz" for i in range(int(rng.integers(1, 20)))]
        files = pd.Series(np.repeat(names, rng.integers(1, 6, size=len(names))))
        files.index = files.index * 3 + 1
        picked = rng.permutation(names)
        n_test, n_val = rng.integers(0, len(names) + 1, size=2)
        test_files, val_files = list(picked[:n_test]), list(picked[n_test:n_test + n_val])
        split = split_by_file(files, test_files, val_files)
        assert split.name == "split" and split.index.equals(files.index)
        check_no_leak(files, split)
        for f, s in zip(files, split):
            assert s == ("test" if f in test_files else "val" if f in val_files else "train")
    assert set(split_by_file(pd.Series(["a", "b"]), ["a"])) == {"test", "train"}   # val optional


def test_errors_name_the_setting_to_change():
    m = pd.DataFrame([(s, 8.0, r) for s in (300.0, 500.0) for r in range(4)],
                     columns=["speed_rpm", "torque_nm", "replicate"])
    for col in ("speed_rpm", "torque_nm", "replicate"):
        with pytest.raises(ValueError, match=f"manifest has no column '{col}'"):
            assign_splits(m.drop(columns=col), [[500.0, 8.0]])
    with pytest.raises(ValueError, match=r"test_conditions = \[\(999.0, 8.0\)\]: not in the dataset "
                                         r"\(conditions present: \[\(300.0, 8.0\), \(500.0, 8.0\)\]\)"):
        assign_splits(m, [[999.0, 8.0]])
    for val in ([0, 1, 2, 3], [3, 7]):
        with pytest.raises(ValueError, match=r"val_replicates = .*: must be a proper subset of the replicates"):
            assign_splits(m, [[500.0, 8.0]], val)
    with pytest.raises(ValueError, match="split 'train' is empty"):
        assign_splits(m, [[300.0, 8.0], [500.0, 8.0]])
    with pytest.raises(ValueError, match="split 'val' is empty"):
        assign_splits(m, [[500.0, 8.0]], [])
    with pytest.raises(ValueError, match="split 'test' is empty"):
        assign_splits(m, [])


def _units_manifest(rng, n_units, states=6, points=2):
    rows = []
    for u in range(n_units):
        snr = float(rng.choice([0.0, 10.0, 20.0]))
        for st in range(states):
            for p in range(points):
                rows.append({"unit_id": f"u{u:03d}", "state": st, "snr_db": snr, "speed_rpm": 100.0 * (p + 1),
                             "recording_id": f"r{u}-{st}-{p}"})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("seed", range(12))
def test_units_never_cross_splits(seed):
    """Random unit designs: no unit (hence none of its states or baselines) in two splits,
    every split non-empty, every SNR stratum with three or more units in every split."""
    rng = np.random.default_rng(seed)
    man = _units_manifest(rng, int(rng.integers(9, 40)))
    from gearml.datasets.splits import assign_unit_splits
    split = assign_unit_splits(man, 0.25, 0.25, seed=seed)
    check_no_leak(man.unit_id, split)
    assert (man.assign(split=split).groupby("unit_id").split.nunique() == 1).all()
    assert set(split) == set(SPLITS)
    per = man.assign(split=split).groupby(["snr_db", "split"]).unit_id.nunique().unstack(fill_value=0)
    big = man.groupby("snr_db").unit_id.nunique() >= 3
    assert (per[big.reindex(per.index)] > 0).all().all()
    assert split.equals(assign_unit_splits(man, 0.25, 0.25, seed=seed))       # seeded


def test_unit_splits_refuse_what_cannot_split():
    from gearml.datasets.splits import assign_unit_splits
    man = _units_manifest(np.random.default_rng(0), 12)
    with pytest.raises(ValueError, match="not a units design"):
        assign_unit_splits(man.drop(columns="unit_id"))
    with pytest.raises(ValueError, match=r"data.split.test_fraction = 1.5"):
        assign_unit_splits(man, test_fraction=1.5)
    with pytest.raises(ValueError, match="must leave units for training"):
        assign_unit_splits(man, 0.5, 0.5)
    with pytest.raises(ValueError, match="units are too few"):
        assign_unit_splits(man[man.unit_id.isin(["u000", "u001"])])


@pytest.mark.parametrize("seed", range(4))
def test_train_units_are_nested_balanced_subsets_and_leave_val_and_test_alone(seed):
    """Learning curves: fewer training gearboxes, nothing else moves; each smaller set lies
    inside the larger; the SNR levels stay in proportion; seeded."""
    from gearml.datasets.config import SplitConfig
    from gearml.datasets.splits import UNUSED, assign_unit_splits, limit_train_units
    man = _units_manifest(np.random.default_rng(seed), 60)
    full = assign_unit_splits(man, 0.2, 0.2, seed=seed)
    n_train = man[full == "train"].unit_id.nunique()
    kept = {}
    for n in (3, 9, n_train):
        split = SplitConfig(by="unit", test_fraction=0.2, val_fraction=0.2, seed=seed,
                            train_units=n).assign(man)
        assert split[full != "train"].equals(full[full != "train"])        # val, test untouched
        assert set(split[full == "train"]) <= {"train", UNUSED}
        kept[n] = set(man.unit_id[split == "train"])
        assert len(kept[n]) == n
        check_no_leak(man.unit_id, split)
        assert split.equals(limit_train_units(man, full, n, seed))          # seeded
    assert kept[3] < kept[9] < kept[n_train]
    # round robin over the SNR levels: 9 units take 3 of each level present in training
    snr = man.groupby("unit_id").snr_db.first()
    levels = snr[list(kept[n_train])].value_counts()
    if (levels >= 3).all() and len(levels) == 3:
        assert (snr[list(kept[9])].value_counts() == 3).all()


def test_train_units_refuse_what_cannot_be_kept():
    from gearml.datasets.config import SplitConfig
    man = _units_manifest(np.random.default_rng(0), 20)
    with pytest.raises(ValueError, match=r"data.split.train_units = 500: must lie in 1\.\."):
        SplitConfig(by="unit", train_units=500).assign(man)
    with pytest.raises(ValueError, match="only with data.split.by = unit"):
        SplitConfig(by="condition", train_units=5)
