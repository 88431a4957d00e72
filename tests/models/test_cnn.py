import numpy as np
import torch

from gearml.models.cnn import GearCNN, adapt_batchnorm


def test_adabn_recomputes_the_batchnorm_statistics_on_the_target_images_only():
    """AdaBN (Li et al. 2018): each BatchNorm's running mean/var become the statistics of
    its input over the target images; weights and the source network stay as they were."""
    torch.manual_seed(0)
    net = GearCNN(n_grades=1, channels=(4, 8), standardize=False).eval()
    before = {k: v.clone() for k, v in net.state_dict().items()}
    rng = np.random.default_rng(0)
    target = (3.0 + 2.0 * rng.standard_normal((64, 1, 12, 16))).astype(np.float32)
    out = adapt_batchnorm(net, target, batch_size=64)         # one batch: exact statistics
    for k, v in net.state_dict().items():                    # the source network is untouched
        torch.testing.assert_close(v, before[k])
    bn = out.trunk[1]
    with torch.no_grad():
        z = out.trunk[0](torch.from_numpy(target))            # the first conv's output
    torch.testing.assert_close(bn.running_mean, z.mean(dim=(0, 2, 3)), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(bn.running_var, z.var(dim=(0, 2, 3), unbiased=True), rtol=1e-4, atol=1e-5)
    for k, v in out.state_dict().items():                     # only BN buffers changed
        if "running" not in k and "num_batches" not in k:
            torch.testing.assert_close(v, before[k])
    assert not out.training
    # cumulative average over equal batches = the same statistics
    out4 = adapt_batchnorm(net, target, batch_size=16)
    torch.testing.assert_close(out4.trunk[1].running_mean, bn.running_mean, rtol=1e-5, atol=1e-5)


def _toy(rng, n):
    """Images where faulty ones carry a bright blob: learnable in a few epochs."""
    x = rng.standard_normal((n, 1, 16, 16)).astype(np.float32)
    y = (np.arange(n) % 2).astype(int)
    x[y == 1, 0, 4:8, 4:8] += 3.0
    return x, y


def _fit(select_on, rng_seed=0, epochs=6, lr=2e-3):
    from gearml.models.cnn import CNNConfig, CNNEstimator
    rng = np.random.default_rng(rng_seed)
    (xt, yt), (xv, yv) = _toy(rng, 128), _toy(rng, 64)
    z = np.zeros(len(yt), int)
    cfg = CNNConfig(channels=(4, 8), epochs=epochs, patience=3, batch_size=32, lr=lr, area_weight=0.0,
                    select_on=select_on, num_threads=1)
    est = CNNEstimator(cfg, n_grades=1).fit(xt, yt, z, z.astype(np.float32),
                                            val=(xv, yv, np.zeros(len(yv), int), np.zeros(len(yv), np.float32)))
    return est, xv, yv


def test_early_stopping_never_keeps_a_network_that_cannot_tell_recordings_apart():
    """Whatever epoch is kept, its validation outputs vary and beat chance on a learnable
    problem; the kept epoch is the best by the selection score among the epochs run."""
    for select_on in ("val_loss", "val_auroc"):
        est, xv, yv = _fit(select_on)
        h = est.history_
        p = est.predict(xv).p_faulty
        assert np.std(p) > 1e-3 and not h.degenerate
        from sklearn.metrics import roc_auc_score
        assert roc_auc_score(yv, p) > 0.9
        key = "val_loss" if select_on == "val_loss" else "val_detect_auroc"
        vals = [e[key] for e in h.epochs]
        best = min(vals) if select_on == "val_loss" else max(vals)
        assert vals[h.best_epoch] == best
        assert abs(h.epochs[h.best_epoch]["val_detect_auroc"] - roc_auc_score(yv, p)) < 1e-6


def test_a_network_that_only_outputs_a_constant_is_flagged(caplog):
    """Validation images that are all alike: every epoch's P(faulty) is constant, so no
    epoch can be told from an untrained one; the fit says so (flag and warning)."""
    from gearml.models.cnn import CNNConfig, CNNEstimator
    rng = np.random.default_rng(0)
    xt, yt = _toy(rng, 64)
    xv, yv = np.zeros((32, 1, 16, 16), np.float32), (np.arange(32) % 2).astype(int)
    z = np.zeros(64, int)
    cfg = CNNConfig(channels=(4, 8), epochs=2, batch_size=32, area_weight=0.0, num_threads=1)
    with caplog.at_level("WARNING", logger="gearml.models.cnn"):
        est = CNNEstimator(cfg, n_grades=1).fit(xt, yt, z, z.astype(np.float32),
                                                val=(xv, yv, np.zeros(32, int), np.zeros(32, np.float32)))
    assert est.history_.degenerate
    assert all(e["val_p_faulty_std"] < 1e-3 for e in est.history_.epochs)
    assert "has not learned" in caplog.text


def test_auroc_helper_matches_sklearn():
    from sklearn.metrics import roc_auc_score
    from gearml.models.cnn import _auroc
    rng = np.random.default_rng(5)
    y = rng.integers(0, 2, 300)
    p = np.round(rng.uniform(size=300) + 0.3 * y, 2)       # with ties
    assert abs(_auroc(y, p) - roc_auc_score(y, p)) < 1e-12
    assert np.isnan(_auroc(np.zeros(5, int), p[:5]))
