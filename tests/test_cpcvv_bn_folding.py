"""Batch norms folded for inference: the same function, and the ensemble computes what its nets do."""

import copy

import pytest
import torch

from graspdiagram.learning.cpcvv.backbones import build_backbone
from graspdiagram.learning.cpcvv.bn_folding import fold_batch_norms
from graspdiagram.learning.cpcvv.siamese import CPCVVEnsemble, SiameseNet

_BN = torch.nn.modules.batchnorm._BatchNorm


def _trained_looking(net: SiameseNet, seed: int) -> SiameseNet:
    """Random batch-norm statistics and affine terms, as training leaves them: folding fresh
    norms (mean 0, var 1, identity affine) would test almost nothing."""
    g = torch.Generator().manual_seed(seed)
    for m in net.modules():
        if isinstance(m, _BN):
            n = m.num_features
            m.running_mean.copy_(torch.randn(n, generator=g) * 0.5)
            m.running_var.copy_(torch.rand(n, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(n, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(n, generator=g) * 0.2)
    return net.eval()


@pytest.fixture(scope="module")
def lite0_freeze14():
    return build_backbone("efficientnet_lite0", None, 14)


def _images(n, size=96):
    return torch.randint(0, 256, (n, 3, size, size), dtype=torch.uint8, generator=torch.Generator().manual_seed(n))


def _close(a, b):
    assert a.shape == b.shape
    assert float((a - b).abs().max()) <= 1e-4 * max(1.0, float(b.abs().max()))


def test_folding_keeps_the_function_and_leaves_no_batch_norm(lite0_freeze14):
    bb = lite0_freeze14
    net = _trained_looking(SiameseNet(bb.make_tail(), bb.feature_dim), 1)
    folded = fold_batch_norms(copy.deepcopy(net))
    assert not [m for m in folded.modules() if isinstance(m, _BN)]
    with torch.no_grad():
        t = bb.trunk(_images(4))
        e = net.embed(t)
        _close(folded.embed(t), e)
        _close(folded.head(e, e.flip(0)), net.head(e, e.flip(0)))


def test_ensemble_equals_its_nets_and_leaves_them_unfolded(lite0_freeze14):
    bb = lite0_freeze14
    nets = [_trained_looking(SiameseNet(bb.make_tail(), bb.feature_dim), s) for s in range(3)]
    ens = CPCVVEnsemble(bb.trunk, nets)
    assert ens.k == 3
    assert all([m for m in n.modules() if isinstance(m, _BN)] for n in nets)  # still trainable as given
    with torch.no_grad():
        t = bb.trunk(_images(5))
        ref = torch.stack([n.embed(t) for n in nets])
        _close(ens.embeddings(_images(5)), ref)
        q, s = ref[:, :2], ref[:, 2:]  # 2 queries against 3 supports
        p = torch.stack([torch.sigmoid(n.head(q[i, :, None].expand(-1, 3, -1).reshape(6, -1),
                                              s[i, None].expand(2, -1, -1).reshape(6, -1))).view(2, 3)
                         for i, n in enumerate(nets)])
        _close(ens.prob_matrix(q, s), p)
