"""Folding batch norms into the convolution or linear layer before them, for inference.

In eval mode a batch norm is a fixed affine map per channel, so it merges into the weights of
the layer before it: the same function up to float rounding, one op fewer per layer. The
frozen trunk is folded when it is built (backbones.py); the ensemble folds copies of the
trained nets when it is built (siamese.py), while the nets it was given keep theirs.
"""

from __future__ import annotations

from efficientnet_lite_pytorch.model import MBConvBlock
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_weights, fuse_linear_bn_weights

# (conv, batch norm) attribute pairs of an EfficientNet MBConv block, in data-flow order.
MBCONV_CONV_BN = (("_expand_conv", "_bn0"), ("_depthwise_conv", "_bn1"), ("_project_conv", "_bn2"))


def fold_pair(owner: nn.Module, layer_name: str, bn_name: str) -> None:
    """Merges owner.<bn_name> (eval statistics) into owner.<layer_name> and replaces it by Identity."""
    layer, bn = getattr(owner, layer_name), getattr(owner, bn_name)
    fuse = fuse_conv_bn_weights if isinstance(layer, nn.Conv2d) else fuse_linear_bn_weights
    layer.weight, layer.bias = fuse(layer.weight, layer.bias, bn.running_mean, bn.running_var,
                                    bn.eps, bn.weight, bn.bias)
    setattr(owner, bn_name, nn.Identity())


def fold_mbconv(block: nn.Module) -> None:
    for layer_name, bn_name in MBCONV_CONV_BN:
        if hasattr(block, layer_name):  # blocks without expansion have no _expand_conv
            fold_pair(block, layer_name, bn_name)


def _foldable(layer: nn.Module, bn: nn.Module) -> bool:
    return ((isinstance(layer, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d))
            or (isinstance(layer, nn.Linear) and isinstance(bn, nn.BatchNorm1d)))


def fold_batch_norms(module: nn.Module) -> nn.Module:
    """Folds, in place, every batch norm that directly follows a layer it can merge into:
    adjacent (Conv2d, BatchNorm2d) or (Linear, BatchNorm1d) in an nn.Sequential, and the pairs
    of EfficientNet MBConv blocks. Any other batch norm stays (and still computes the same).
    Returns the module in eval mode: folded norms no longer train."""
    module.eval()
    for m in list(module.modules()):
        if isinstance(m, MBConvBlock):
            fold_mbconv(m)
        elif isinstance(m, nn.Sequential):
            names = list(m._modules)
            for a, b in zip(names, names[1:]):
                if _foldable(m._modules[a], m._modules[b]):
                    fold_pair(m, a, b)
    return module
