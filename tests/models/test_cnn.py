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
