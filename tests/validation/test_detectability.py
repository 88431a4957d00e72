"""The known-signal detection bound: its formula against a Monte-Carlo matched filter, its
limits, and the CLI on a tiny generated dataset."""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.special import ndtr

from gearml.validation.detectability import (deflections, known_signal_auroc, known_signal_balanced_accuracy,
                                  known_signal_detection_probability,
                                  pooled_balanced_accuracy_bound, spec_from_manifest_row)


@pytest.mark.parametrize("sigma", [0.5, 2.0, 6.0])
def test_bound_matches_a_monte_carlo_matched_filter(sigma):
    # independent check: run the matched filter on noisy draws and count its errors
    rng = np.random.default_rng(0)
    n = 400
    h = rng.normal(size=n)
    f = h + 0.3 * np.sin(np.arange(n) / 7.0)
    d = f - h
    trials = 20_000
    noise_h = rng.normal(0.0, sigma, size=(trials, n))
    noise_f = rng.normal(0.0, sigma, size=(trials, n))
    thr = d @ (h + f) / 2.0                      # equal-error threshold of the LRT
    tnr = np.mean((h + noise_h) @ d < thr)
    tpr = np.mean((f + noise_f) @ d >= thr)
    measured = (tnr + tpr) / 2.0
    predicted = known_signal_balanced_accuracy(np.linalg.norm(d) / sigma)
    assert abs(measured - predicted) < 4 * math.sqrt(0.25 / trials) + 1e-3
    # AUROC of the matched-filter score: P(score under fault > score under healthy)
    s_h, s_f = (h + noise_h) @ d, (f + noise_f) @ d
    auc = np.mean(s_f[:, None] > s_h[None, :2000])
    assert abs(auc - known_signal_auroc(np.linalg.norm(d) / sigma)) < 0.01


def test_bound_limits():
    assert known_signal_balanced_accuracy(0.0) == pytest.approx(0.5)
    assert known_signal_balanced_accuracy(40.0) == pytest.approx(1.0)
    # detection probability at alpha equals alpha when there is nothing to detect
    assert known_signal_detection_probability(0.0, 0.05) == pytest.approx(0.05)
    d = np.array([0.2, 1.0, 3.0, 8.0])
    pooled = pooled_balanced_accuracy_bound(d)
    # one shared threshold cannot beat each recording's own best threshold
    assert pooled <= np.mean(known_signal_balanced_accuracy(d)) + 1e-12
    assert pooled >= known_signal_balanced_accuracy(d.min()) - 1e-3
    # all equal: the pooled bound is the single-recording one
    assert pooled_balanced_accuracy_bound(np.full(5, 2.0)) == pytest.approx(ndtr(1.0), abs=1e-4)
    with pytest.raises(ValueError, match="at least one"):
        pooled_balanced_accuracy_bound([])


def _spec(area, pits, snr_db):
    # a design row as gearml.datasets.generation writes it (0.4 s keeps the test fast)
    return {"recording_id": f"r{area}-{snr_db}", "fault_type": "pitting", "grade": 1,
            "grade_name": "g", "pitted_area_fraction": area, "gear_pair": "seed_19_48",
            "faulty_tooth": 3, "pits": pits, "speed_profile": "constant", "speed_rpm": 300.0,
            "start_speed_rpm": 300.0, "end_speed_rpm": 300.0, "speed_fluctuation_rel": 0.002,
            "initial_angle_rad": 0.3, "torque_nm": 8.0, "snr_db": snr_db, "fs_hz": 10_000.0,
            "duration_s": 0.4, "housing_resonances_hz": [3000.0], "housing_damping_ratios": [0.03],
            "housing_gains": [1.0], "seed": 5}


def test_deflection_is_physical():
    from gearml.physics.faults import random_pitted_tooth
    from gearml.physics.geometry import gear_pair_preset
    pair = gear_pair_preset("seed_19_48")
    small = random_pitted_tooth(pair, 0.05, 0.6e-3, 0.3e-3, seed=1, tooth=3)
    large = random_pitted_tooth(pair, 0.30, 0.6e-3, 0.3e-3, seed=1, tooth=3)
    rows = lambda t: [[p.radius_m, p.depth_m, p.center_radius_m, p.center_z_m] for p in t.pits]  # noqa: E731
    specs = [_spec(0.05, rows(small), 0.0), _spec(0.05, rows(small), 20.0),
             _spec(0.30, rows(large), 0.0), _spec(0.0, [], 0.0)]
    out = deflections(specs, {"preset": "physical", "method": "rk4", "step_s": None})
    d = out.deflection.to_numpy()
    # sigma scales as 10**(-snr/20): 20 dB more SNR is exactly 10x the deflection
    assert d[1] / d[0] == pytest.approx(10.0, rel=1e-9)
    # a larger pit differs more from the healthy twin; no pit does not differ at all
    assert d[2] > 2 * d[0] > 0
    assert d[3] == 0.0
    # 25-30 % pitting changes the response by ~1 % of its RMS (2 % stiffness loss)
    rel = out.diff_rms_m_s2[2] / out.rms_m_s2[2]
    assert 1e-3 < rel < 0.1


def test_manifest_row_round_trip():
    row = {"pits_json": "[[0.0005, 0.0003, 0.02, 0.001]]", "housing_resonances_hz": np.array([3e3]),
           "housing_damping_ratios": np.array([0.03]), "housing_gains": np.array([1.0]),
           "snr_db": float("nan")}
    spec = spec_from_manifest_row(row)
    assert spec["pits"] == [[0.0005, 0.0003, 0.02, 0.001]]
    assert spec["snr_db"] is None and spec["housing_resonances_hz"] == [3000.0]


@pytest.mark.slow   # generates a dataset, then runs the command on it
def test_cli_prints_the_bound_and_refuses_a_missing_dataset(tmp_path):
    from gearml._app import compose_config
    from gearml.datasets.generation import generate
    cfg = compose_config("generate", ["experiment=ci", f"data_root={tmp_path}", "sensor.snr_db=[0.0,20.0]"])
    generate(cfg, show_progress=False)
    out = tmp_path / "bound.csv"
    run = subprocess.run([sys.executable, "-m", "gearml.detectability", f"data.dataset={tmp_path}/datasets/ci",
                          "split=all", "progress=false", f"output={out}"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "balanced_accuracy_bound" in run.stdout and out.is_file()
    import pandas as pd
    per = pd.read_csv(out)
    assert len(per) == 4 and set(per.snr_db) == {0.0, 20.0}
    assert (per[per.snr_db == 20.0].deflection.mean() > per[per.snr_db == 0.0].deflection.mean())
    bad = subprocess.run([sys.executable, "-m", "gearml.detectability", "data.dataset=/nonexistent/x"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and "/nonexistent/x" in bad.stderr
    helptext = subprocess.run([sys.executable, "-m", "gearml.detectability", "--help"],
                              capture_output=True, text=True)
    assert "healthy twin" in helptext.stdout


def test_a_pit_changes_the_response_mostly_outside_the_mesh_orders():
    # Why the features weigh non-mesh orders: the healthy-vs-pitted difference of a pitted
    # pinion tooth is synchronous with the pinion but lies mostly away from the mesh
    # harmonics and their first sidebands (it rings at the system's ~3.4 kHz mode).
    from gearml.physics.faults import random_pitted_tooth
    from gearml.physics.geometry import gear_pair_preset
    from gearml.signals.simulate import simulate_recording
    pair = gear_pair_preset("seed_19_48")
    tooth = random_pitted_tooth(pair, 0.3, 0.6e-3, 0.3e-3, seed=1)
    run = lambda faults: simulate_recording(pair, faults, speed_rpm=300.0, torque_nm=8.0,  # noqa: E731
                                            duration_s=1.0, seed=0).signals["acceleration_m_s2"]
    d = run([tooth]) - run([])
    spr = 2000                                   # 300 rpm at 10 kHz: 5 revolutions in 1 s
    D = np.abs(np.fft.rfft(d.reshape(5, spr).mean(0))) ** 2
    k = np.arange(D.size)
    near_mesh = (k % 19 == 0) | (k % 19 == 1) | (k % 19 == 18)
    assert D[~near_mesh].sum() > 0.8 * D.sum()
    f_peak_hz = k[np.argmax(D)] * 5.0
    assert 2500 < f_peak_hz < 4500


def test_the_twin_of_a_recording_with_gear_errors_has_the_same_gears():
    # errors: iso1328 -- the twin carries the recording's deviations (same classes and
    # deviation seed), through the manifest too; only the fault differs
    from gearml._app import compose_config
    from gearml.datasets.design import build_design, spec_deviations, spec_input, spec_pair_and_dynamics
    from gearml.datasets.generation import _manifest
    from gearml.signals.simulate import simulate_batch
    cfg = compose_config("generate", ["experiment=ci", "errors=iso1328", "sensor.duration_s=0.3",
                                      "sensor.snr_db=[10.0]"])
    pair, specs = build_design(cfg)
    rows = _manifest(specs, 2).to_dict("records")
    back = [spec_from_manifest_row(r) for r in rows]
    healthy, faulty = back[0], back[-1]
    assert healthy["fault_type"] == "healthy" and faulty["fault_type"] == "pitting"
    for s, b in zip(specs, back):
        d0, d1 = spec_deviations(s, pair), spec_deviations(b, pair)
        assert all(np.array_equal(x.cumulative_pitch_deviation_m, y.cumulative_pitch_deviation_m)
                   and x.runout_m == y.runout_m for x, y in zip(d0, d1))
    _, params = spec_pair_and_dynamics(pair.name, cfg["dynamics"])
    plain = {k: v for k, v in faulty.items() if k not in ("pinion_grade", "wheel_grade")}
    items = [spec_input(faulty, pair, params, faults=()),            # its twin, with the errors
             spec_input(plain, pair, params, faults=()),             # the error-free twin
             spec_input(healthy, pair, params), spec_input(healthy, pair, params, faults=())]
    assert items[0].has_errors and not items[1].has_errors
    recs = simulate_batch(items, 0.3, method="rk4")
    a = [r.signals["acceleration_m_s2"] for r in recs]
    # the gear errors change the healthy response by far more than a pit does (order 1)
    assert np.linalg.norm(a[0] - a[1]) > 0.1 * np.linalg.norm(a[1])
    assert np.array_equal(a[2], a[3])                     # no pit: the recording is its twin
    out = deflections([faulty, healthy], cfg["dynamics"])
    assert len(out) == 1 and 0 < out.deflection[0] < math.inf


@pytest.mark.parametrize("n_baseline", [1, 3, 10])
def test_baseline_relative_bound_matches_a_monte_carlo_matched_filter(n_baseline):
    """The healthy waveform seen only through B noisy baseline recordings: the matched filter
    on x - mean(baseline) reaches the AUROC of d_rel = ||f-h|| / sqrt(sigma² + sigma²/B)."""
    from gearml.validation.detectability import baseline_relative_deflection
    rng = np.random.default_rng(1)
    n, sigma, trials = 300, 1.0, 6000
    h = 5.0 * rng.normal(size=n)            # the unit's own waveform, unknown to the observer
    d = 0.12 * np.sin(np.arange(n) / 5.0)
    base = h + rng.normal(0, sigma, (trials, n_baseline, n)).mean(axis=1)
    s_h = (h + rng.normal(0, sigma, (trials, n)) - base) @ d
    base = h + rng.normal(0, sigma, (trials, n_baseline, n)).mean(axis=1)
    s_f = (h + d + rng.normal(0, sigma, (trials, n)) - base) @ d
    auc = np.mean(s_f[:, None] > s_h[None, :1500])
    d_rel = baseline_relative_deflection(np.linalg.norm(d), sigma, sigma, n_baseline)
    assert float(d_rel) == pytest.approx(np.linalg.norm(d) / sigma / math.sqrt(1 + 1 / n_baseline))
    assert abs(auc - known_signal_auroc(d_rel)) < 0.012
    assert np.isnan(baseline_relative_deflection(1.0, 1.0, 1.0, 0))


def test_units_dataset_prints_the_baseline_and_grading_bounds(ci_units_root, capsys):
    """On a units design the CLI job adds the baseline-relative columns and the grading
    bound between neighbouring states; the grading pairs are healthy -> severe here."""
    from gearml._app import compose_config
    from gearml.validation.detectability import run
    cfg = compose_config("detectability", ["data=demo_units", "data.dataset=${data_root}/datasets/ci_units",
                                           f"data_root={ci_units_root}", "split=all", "progress=false"])
    table = run(cfg)
    out = capsys.readouterr().out
    assert "baseline_auroc_bound" in table and "Grading bound" in out and "0->3" in out
    assert "run-to-run nuisance" in out and "run_to_run_auroc_bound" in out
    assert "Grading from the exact stiffness change" in out
    row = table[(table.grade_name == "all") & (table.snr_db == "all")].iloc[0]
    # B = 2 baseline recordings: d_rel ~ d / sqrt(1.5), so the baseline bound is the lower
    assert row.baseline_auroc_bound <= row.auroc_bound


def test_run_to_run_oracle_recovers_the_signature_and_separates_severe_pits(ci_units_root):
    """The run-to-run bound's statistic is the projection of the recording's TSA difference
    from its unit's baseline mean on the pit's own TSA signature: for a severe pit that is
    the signature's norm (within noise and nuisance), for a healthy recording of the unit
    well below it; every severe/healthy pair is told apart."""
    from gearml.datasets.store import open_dataset
    from gearml.validation.detectability import run_to_run_pairs, run_to_run_table
    ds = open_dataset(ci_units_root / "datasets" / "ci_units")
    pairs = run_to_run_pairs(ds, ds.manifest, ds.card["config"]["dynamics"], "speed")
    man = ds.manifest
    n_units = man.unit_id.nunique()
    assert len(pairs) == n_units            # one severe and one healthy monitored state each
    assert set(pairs.grade_name) == {"severe"} and set(pairs.unit_id) == set(man.unit_id)
    norm = pairs.signature_norm
    np.testing.assert_allclose(pairs.t_faulty / norm, 1.0, atol=0.15)
    assert (np.abs(pairs.t_healthy) < 0.5 * norm).all() and (pairs.t_faulty > pairs.t_healthy).all()
    table = run_to_run_table(pairs)
    assert table[(table.snr_db == "all") & (table.grade_name == "all")].run_to_run_auroc_bound.iloc[0] == 1.0



# --- grading from the stiffness change ---------------------------------------------------

def _growing_units(n_units, grades=((1, (0.03, 0.08)), (3, (0.18, 0.26))), states_per_grade=2, seed=0):
    """A units manifest without simulation: each unit's pits grow through ``grades`` (as
    ``generate design=units`` draws them: a radius, a last depth, areas uniform per grade)."""
    import json
    from gearml.physics.faults import growing_pitted_tooth, single_contact_dedendum_x_range_m
    from gearml.physics.geometry import gear_pair_preset
    pair = gear_pair_preset("seed_19_48")
    rng = np.random.default_rng(seed)
    rows = []
    for u in range(n_units):
        life = [(g, a) for g, rng_a in grades for a in np.sort(rng.uniform(*rng_a, states_per_grade))]
        layouts = growing_pitted_tooth(pair, [a for _, a in life], float(rng.uniform(0.4e-3, 0.8e-3)),
                                       (0.2e-3, float(rng.uniform(0.2e-3, 0.4e-3))), seed=int(rng.integers(2**31)),
                                       tooth=int(rng.integers(19)),
                                       nucleus_x_range_m=single_contact_dedendum_x_range_m(pair))
        for state, ((g, a), lay) in enumerate(zip(life, layouts)):
            rows.append({"unit_id": f"u{u:03d}", "state": state, "fault_type": "pitting", "grade": g,
                         "pitted_area_fraction": a, "gear_pair": "seed_19_48",
                         "pits_json": json.dumps([[p.radius_m, p.depth_m, p.center_radius_m, p.center_z_m]
                                                  for p in lay.pits])})
    return pd.DataFrame(rows)


def test_a_pit_only_lowers_the_stiffness_and_more_pitting_lowers_it_more():
    """Removing material can only soften the tooth: dk <= 0 wherever the pitted tooth meshes,
    and a unit's growing pits (each state containing the last) lower the summed stiffness
    state by state."""
    from gearml.validation.detectability import stiffness_changes
    rows, dk = stiffness_changes(_growing_units(6))
    assert dk.shape == (len(rows), 112) and (dk <= 1e-12).all() and (dk.min(axis=1) < -1e-3).all()
    for _, g in rows.groupby("unit_id"):
        assert np.all(np.diff(dk[g.index].sum(axis=1)) < 0)


def test_grading_ceiling_tells_grades_apart_by_stiffness_and_not_shuffled_labels():
    """Slight and severe pits of unseen units are graded from dk almost without error (the
    stiffness change says how much of the flank is gone); with the grades shuffled between
    units the same learner is near chance, so the figure is the stiffness's, not the learner's."""
    from gearml.validation.detectability import grading_ceiling
    m = _growing_units(32)
    c = grading_ceiling(m, folds=4)
    assert (c.n_states, c.n_units, c.n_folds) == (128, 32, 4)
    assert c.macro_f1 > 0.9 and c.area_mae < 0.02 and c.nn_error < 0.15
    units = m.unit_id.unique()
    flip = set(np.random.default_rng(1).choice(units, size=len(units) // 2, replace=False))
    shuffled = m.assign(grade=np.where(m.unit_id.isin(flip), 4 - m.grade, m.grade))
    assert grading_ceiling(shuffled, folds=4).macro_f1 < 0.75
    with pytest.raises(ValueError, match="units design"):
        grading_ceiling(m.drop(columns="unit_id"))
