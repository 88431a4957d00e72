"""gearml.models.conformal: crepes split-conformal grade sets and area intervals reach their
nominal coverage on exchangeable data, degrade to the widest sets with too few calibration
recordings, and survive a JSON round trip."""

import numpy as np
import pytest

from gearml.models.conformal import (ConformalConfig, ConformalPredictor, coverage_table, evaluate_conformal,
                                     grade_area_estimate, grade_area_spread, set_labels)

RANGES = ((0.0, 0.0), (0.03, 0.08), (0.10, 0.16), (0.18, 0.26), (0.28, 0.38))


def _draws(rng, n, sharp=2.0):
    """Recordings from one distribution: grade probabilities of a (deliberately imperfect)
    model, the true grade drawn from a tempered version of them, and a noisy area estimate."""
    logits = rng.normal(size=(n, 5)) * sharp
    p = np.exp(logits)
    p /= p.sum(1, keepdims=True)
    q = np.exp(0.6 * logits)                     # the truth is less certain than the model claims
    q /= q.sum(1, keepdims=True)
    y = np.array([rng.choice(5, p=qi) for qi in q])
    area = np.array([rng.uniform(*RANGES[g]) for g in y])
    est = grade_area_estimate(p, RANGES)
    return p, y, est, area


@pytest.mark.parametrize("coverage,normalized", [(0.9, True), (0.9, False), (0.8, True)])
def test_coverage_on_exchangeable_data_is_nominal(coverage, normalized):
    """1000 calibration and 2000 test recordings of the same distribution: the empirical
    coverage of sets and intervals lies within 0.03 of nominal (the binomial standard error
    at n = 2000 is 0.007), although the model's probabilities are over-confident."""
    rng = np.random.default_rng(7)
    cal = _draws(rng, 1000)
    spread = grade_area_spread(cal[0], RANGES) if normalized else None
    cp = ConformalPredictor.fit(*cal, spread, coverage=coverage)
    assert cp.area_normalized == normalized
    p, y, est, area = _draws(rng, 2000)
    ev = evaluate_conformal(cp, p, y, est, area, snr_db=rng.choice([0.0, 20.0], 2000),
                            area_spread=grade_area_spread(p, RANGES))
    assert ev.metrics["set_coverage"] == pytest.approx(coverage, abs=0.03)
    assert ev.metrics["area_coverage"] == pytest.approx(coverage, abs=0.03)
    # the over-confident model's argmax alone covers far less: the sets do the work
    assert np.mean(p.argmax(1) == y) < coverage - 0.1
    assert 1.0 < ev.metrics["mean_set_size"] < 5.0
    for snr in ("0", "20"):
        assert ev.metrics[f"set_coverage_snr{snr}"] == pytest.approx(coverage, abs=0.05)
    lo, hi = ev.intervals[:, 0], ev.intervals[:, 1]
    assert (lo >= 0).all() and (hi <= 1).all() and (lo <= est + 1e-12).all() and (est <= hi + 1e-12).all()


def test_normalized_intervals_widen_with_the_grade_spread():
    rng = np.random.default_rng(5)
    p, y, est, area = _draws(rng, 500)
    cp = ConformalPredictor.fit(p, y, est, area, grade_area_spread(p, RANGES))
    sure, unsure = np.eye(5)[[3]], np.full((1, 5), 0.2)
    w = [np.diff(cp.area_intervals(grade_area_estimate(q, RANGES), grade_area_spread(q, RANGES)))[0, 0]
         for q in (sure, unsure)]
    assert 0 < w[0] < w[1]
    with pytest.raises(ValueError, match="need area_spread"):
        cp.area_intervals([0.1])
    # the spread of a mixture: within-range plus between-grade variance
    assert grade_area_spread(sure, RANGES)[0] == pytest.approx(0.08 / np.sqrt(12))


def test_higher_coverage_gives_larger_sets_and_wider_intervals():
    rng = np.random.default_rng(1)
    cal = _draws(rng, 500)
    p, y, est, area = _draws(rng, 500)
    sizes, widths = [], []
    for c in (0.5, 0.8, 0.95):
        ev = evaluate_conformal(ConformalPredictor.fit(*cal, coverage=c), p, y, est, area)
        sizes.append(ev.metrics["mean_set_size"])
        widths.append(ev.metrics["mean_area_width"])
    assert sizes == sorted(sizes) and widths == sorted(widths) and sizes[0] < sizes[-1]


def test_too_few_calibration_recordings_give_every_grade_and_the_whole_range():
    rng = np.random.default_rng(2)
    p, y, est, area = _draws(rng, 5)
    cp = ConformalPredictor.fit(p, y, est, area, coverage=0.9)      # 5 < 1 / 0.1 - 1
    assert cp.grade_sets(p).all()
    np.testing.assert_array_equal(cp.area_intervals(est), np.tile([0.0, 1.0], (5, 1)))


def test_ungraded_recordings_are_left_out_of_calibration_and_scoring():
    rng = np.random.default_rng(3)
    p, y, est, area = _draws(rng, 200)
    y2 = y.copy()
    y2[:50] = -1
    cp = ConformalPredictor.fit(p, y2, est, area)
    assert len(cp.grade_scores) == 150 and cp.n_recordings == 200
    ev = evaluate_conformal(cp, p, y2, est, area)
    assert ev.table.n.iloc[0] == 200 and np.isfinite(ev.metrics["set_coverage"])
    with pytest.raises(ValueError, match="no graded recording"):
        ConformalPredictor.fit(p, np.full(200, -1))


def test_round_trip_and_errors_name_the_field(tmp_path):
    rng = np.random.default_rng(4)
    d = _draws(rng, 50)
    cp = ConformalPredictor.fit(*d, grade_area_spread(d[0], RANGES), coverage=0.9, split="calibration", n_units=5)
    back = ConformalPredictor.read(cp.write(tmp_path / "conformal.json"))
    assert back == cp
    p = _draws(rng, 10)[0]
    np.testing.assert_array_equal(back.grade_sets(p), cp.grade_sets(p))
    with pytest.raises(ValueError, match="unknown field 'quantile'"):
        ConformalPredictor.from_dict({**cp.to_dict(), "quantile": 0.3})
    with pytest.raises(ValueError, match="coverage = 1.5"):
        ConformalPredictor.from_dict({**cp.to_dict(), "coverage": 1.5})
    with pytest.raises(ValueError, match=r"conformal.coverage = 0: must be a probability"):
        ConformalConfig(coverage=0)
    with pytest.raises(ValueError, match=r"conformal.split = 'test'"):
        ConformalConfig(split="test")
    assert ConformalConfig(coverage=None).coverage is None


def test_labels_and_table():
    assert set_labels(np.array([[True, False, True], [False, False, False]]), ["a", "b", "c"]) == ["a|c", ""]
    t = coverage_table([1, 0, 1, 1], [1, 2, 3, 2], snr_db=[0.0, 0.0, np.nan, 10.0])
    assert list(t.snr_db) == ["all", "0", "10", "clean"]
    assert t.set_coverage.tolist() == [0.75, 0.5, 1.0, 1.0] and t.n.tolist() == [4, 2, 1, 1]
    assert np.isnan(t.area_coverage).all()


def test_coverage_figure_draws_the_nominal_line_and_band():
    from gearml.plots.ml import coverage_figure
    t = coverage_table([1, 0, 1, 1], [1, 2, 3, 2], [1, 1, 0, 1], [0.1, 0.2, 0.1, 0.3], snr_db=[0.0, 0.0, 10.0, 10.0])
    ax = coverage_figure(t, 0.9, "test").axes[0]
    assert [tick.get_text().split("\n")[0] for tick in ax.get_xticklabels()] == ["all", "0 dB", "10 dB"]
    assert any(abs(line.get_ydata()[0] - 0.9) < 1e-12 for line in ax.get_lines())
    assert len(ax.patches) >= 6         # two bars per column (and the band)


def _two_levels(rng, n):
    """Half the recordings at a quiet noise level (the model informative), half at a loud one
    (its probabilities as confident but unrelated to the truth), with their noise
    estimates (dB)."""
    quiet = _draws(rng, n // 2)
    p, _, est, _ = _draws(rng, n - n // 2)
    y = rng.integers(0, 5, n - n // 2)                   # the loud truth ignores the model
    loud = (p, y, est, np.array([rng.uniform(*RANGES[g]) for g in y]))
    parts = [np.concatenate([a, b]) for a, b in zip(quiet, loud)]
    noise = np.concatenate([rng.normal(-30, 1, n // 2), rng.normal(-5, 1, n - n // 2)])
    return (*parts, noise)


def test_mondrian_bins_over_the_noise_estimate_give_the_coverage_at_each_level():
    """Two noise levels where one marginal threshold over-covers the quiet recordings and
    under-covers the loud ones; calibrated per bin of the noise estimate (2 bins), each
    level's coverage is nominal within 0.03 (1,500 test recordings each)."""
    rng = np.random.default_rng(11)
    p, y, est, area, noise = _two_levels(rng, 3000)
    tp, ty, test_est, tarea, tnoise = _two_levels(rng, 3000)
    level = np.where(tnoise < -17.5, 0.0, 30.0)          # labels the two levels for the table
    marginal = evaluate_conformal(ConformalPredictor.fit(p, y, est, area, coverage=0.9), tp, ty, test_est, tarea,
                                  snr_db=level)
    gap = abs(marginal.metrics["set_coverage_snr0"] - marginal.metrics["set_coverage_snr30"])
    assert gap > 0.06, marginal.metrics
    cp = ConformalPredictor.fit(p, y, est, area, coverage=0.9, noise_db=noise, noise_bins=2)
    assert cp.mondrian and len(cp.noise_edges_db) == 1 and -25 < cp.noise_edges_db[0] < -10
    ev = evaluate_conformal(cp, tp, ty, test_est, tarea, snr_db=level, noise_db=tnoise)
    for lv in ("0", "30"):
        assert ev.metrics[f"set_coverage_snr{lv}"] == pytest.approx(0.9, abs=0.03)
        assert ev.metrics[f"area_coverage_snr{lv}"] == pytest.approx(0.9, abs=0.03)
    with pytest.raises(ValueError, match="tsa_noise_db"):
        cp.grade_sets(tp[:2])
    again = ConformalPredictor.from_dict(cp.to_dict())
    assert (again.grade_sets(tp[:50], tnoise[:50]) == cp.grade_sets(tp[:50], tnoise[:50])).all()
    pooled = cp.without_bins()
    assert not pooled.mondrian and pooled.grade_scores == cp.grade_scores
