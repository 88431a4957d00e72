"""Real-rig validation on the SpectraQuest recordings (../shared/data)."""

from pathlib import Path

import numpy as np
import pytest

from gearml.rig import leave_load_out, real_windows

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "spectraquest-gfd"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real recordings not found at {REAL} "
                                "(../shared is absent outside the project workspace)")


@needs_real
@pytest.mark.slow
def test_real_windows_speed_and_leave_load_out():
    real = real_windows(REAL, "a1", (400.0, 470.0), revs_per_window=16, max_order=60)
    assert real.recording.nunique() == 14
    # data README: ~430.2 samples per input revolution at 0 % load, slower under load
    spr = real.groupby("load_percent").samples_per_rev.mean()
    assert spr[0] == pytest.approx(430.2, abs=0.3) and spr[60] > spr[0]
    assert set(real.label) == {0, 1}
    m, p, cols = leave_load_out(real, "logreg", seed=0)
    for k in ("test_recording_balanced_accuracy", "test_window_auroc",
              "baseline_majority_recording_balanced_accuracy",
              "baseline_threshold_recording_balanced_accuracy"):
        assert k in m and 0.0 <= m[k] <= 1.0
    assert m["baseline_majority_recording_balanced_accuracy"] == pytest.approx(0.5)
    assert p.shape == (len(real),) and np.all((p >= 0) & (p <= 1))


@needs_real
@pytest.mark.slow
def test_cnn_family_real_to_real_sim_to_real_and_few_shot_on_tiny_settings(compose, tmp_path):
    """The cnn entry of gearml.rig end to end on a tiny simulated set and a 2-epoch CNN."""
    import gearml.generate
    from gearml.features.order_images import order_spectrogram_images
    from gearml.rig import run

    g = compose("generate", ["experiment=rig_sim", f"data_root={tmp_path}", "replicates=1",
                             "sensor.duration_s=2.2", "operating.speeds_rpm=[1800.0]",
                             "operating.torques_nm=[1.0,9.0]", "sensor.snr_db=[20.0]",
                             "executor.n_jobs=1", "plots=false"])
    gearml.generate.generate(g, show_progress=False)
    cfg = compose("rig", [f"data_root={tmp_path}", f"data.real_folder={REAL}", "models=[cnn]",
                          "features.max_order=60", "image.max_order=60.0",
                          "cnn.epochs=2", "cnn.channels=[4,8]", "cnn.fine_tune_epochs=1",
                          "experiments=[real_to_real,sim_to_real,sim_to_real_adapted,few_shot_k1]"])
    res = run(cfg)
    assert set(res) == {"real_to_real|cnn", "sim_to_real|cnn", "sim_to_real_adapted|cnn", "few_shot_k1|cnn"}
    for name, m in res.items():
        for k in ("test_recording_balanced_accuracy", "test_recording_auroc", "test_window_auroc",
                  "baseline_majority_recording_balanced_accuracy",
                  "baseline_threshold_recording_balanced_accuracy"):
            assert 0.0 <= m[k] <= 1.0, (name, k)
    fs = res["few_shot_k1|cnn"]
    assert {"unadapted_recording_auroc", "adabn_recording_auroc"} <= set(fs)
    # deterministic for a seed: the same fold gives the same probabilities
    real, img = real_windows(REAL, "a1", (400.0, 470.0), with_images=True,
                             image_kw={"max_order": 60.0}, revs_per_window=16, max_order=60)
    assert img.shape[0] == len(real) and img.shape[2] == 30       # orders 2..60 in steps of 2
    tiny = {"epochs": 1, "channels": [4, 8]}
    _, p1, _ = leave_load_out(real, "cnn", 0, img, tiny)
    _, p2, _ = leave_load_out(real, "cnn", 0, img, tiny)
    np.testing.assert_array_equal(p1, p2)
    # the images describe the same revolutions as the feature rows
    x = np.random.default_rng(0).normal(size=256 * 40)
    assert order_spectrogram_images(x, 256.0).shape == (2, 1, 60, 63)
