"""The Siamese network of CP-CVV and the k-net ensemble.

One net: backbone features of both (masked) images, multiplied element-wise, then three dense
layers with dropout and batch norm: ReLU, sigmoid, and a sigmoid output (paper Sec. III-B).
The last sigmoid is folded into the loss (BCE-with-logits: the same function, numerically
safer); the ensemble applies it. The output is the probability that the two images show the SAME
object (the paper's p_i is its complement, "different"; see voting.py).

The ensemble shares one frozen trunk and holds k nets (tail + head each), copied with their
batch norms folded for inference (bn_folding.py). For one-shot
classification every query's features meet every support's in one batched head call.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from graspdiagram.learning.cpcvv.bn_folding import fold_batch_norms

HEAD_HIDDEN = (512, 64)


class SiameseHead(nn.Module):
    def __init__(self, feature_dim: int, hidden: tuple[int, int] = HEAD_HIDDEN, dropout: float = 0.3):
        super().__init__()
        h1, h2 = hidden
        self.layers = nn.Sequential(
            nn.Dropout(dropout), nn.Linear(feature_dim, h1), nn.BatchNorm1d(h1), nn.ReLU(),
            nn.Dropout(dropout), nn.Linear(h1, h2), nn.BatchNorm1d(h2), nn.Sigmoid(),
            nn.Dropout(dropout), nn.Linear(h2, 1))

    def forward(self, e1: torch.Tensor, e2: torch.Tensor) -> torch.Tensor:
        """Logits (N,) of 'same object' for feature pairs (N, D), (N, D)."""
        return self.layers(e1 * e2).squeeze(-1)


class SiameseNet(nn.Module):
    """Tail (trainable part of the backbone) + head; input is the shared trunk's output."""

    def __init__(self, tail: nn.Module, feature_dim: int, dropout: float = 0.3):
        super().__init__()
        self.tail = tail
        self.head = SiameseHead(feature_dim, dropout=dropout)

    def embed(self, trunk_out: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        """Feature vectors (N, D) from the trunk's (cnn maps, colour histogram)."""
        x, colour = trunk_out
        if x.dtype == torch.float16:
            x = x.float()
        if x.dim() == 4:
            x = x.contiguous(memory_format=torch.channels_last)
        # Unit-length CNN features: the product's sum is then their cosine, which the first
        # dense layer can weigh. The colour histogram is unit-length already.
        e = nn.functional.normalize(self.tail(x), dim=1)
        if colour.shape[1]:
            e = torch.cat([e, colour.float()], dim=1)
        return e

    def forward(self, t1, t2) -> torch.Tensor:
        return self.head(self.embed(t1), self.embed(t2))

    @torch.no_grad()
    def pair_matrix(self, eq: torch.Tensor, es: torch.Tensor, chunk: int = 4096) -> torch.Tensor:
        """P(same) for every query (Q, D) against every support (C, D): (Q, C)."""
        q, c = eq.shape[0], es.shape[0]
        a = eq[:, None, :].expand(q, c, -1).reshape(q * c, -1)
        b = es[None, :, :].expand(q, c, -1).reshape(q * c, -1)
        out = torch.cat([torch.sigmoid(self.head(a[i:i + chunk], b[i:i + chunk]))
                         for i in range(0, q * c, chunk)]) if q * c else a.new_zeros(0)
        return out.view(q, c)


class CPCVVEnsemble(nn.Module):
    """k Siamese nets over one frozen trunk, for inference: it holds copies of the nets with
    their batch norms folded (about a tenth less tail and head time on CPU); the nets given are
    left as they are, so they can still be trained or saved."""

    def __init__(self, trunk: nn.Module, nets: list[SiameseNet]):
        super().__init__()
        self.trunk = trunk
        self.nets = nn.ModuleList(fold_batch_norms(copy.deepcopy(net)) for net in nets)

    @property
    def k(self) -> int:
        return len(self.nets)

    @torch.no_grad()
    def trunk_features(self, images_uint8: torch.Tensor, batch: int = 64) -> tuple[torch.Tensor, ...]:
        self.trunk.eval()
        outs = [self.trunk(images_uint8[i:i + batch]) for i in range(0, len(images_uint8), batch)]
        return tuple(torch.cat(parts) for parts in zip(*outs))

    @torch.no_grad()
    def embeddings(self, images_uint8: torch.Tensor) -> torch.Tensor:
        """(k, N, D) features of N images under each net."""
        self.eval()
        t = self.trunk_features(images_uint8)
        return torch.stack([net.embed(t) for net in self.nets])

    @torch.no_grad()
    def pair_probs(self, ea: torch.Tensor, eb: torch.Tensor, chunk: int = 8192) -> torch.Tensor:
        """(k, P) P(same) of each net for P given pairs, from embeddings (k, P, D) each."""
        self.eval()
        out = []
        for i, net in enumerate(self.nets):
            out.append(torch.cat([torch.sigmoid(net.head(ea[i, s:s + chunk], eb[i, s:s + chunk]))
                                  for s in range(0, ea.shape[1], chunk)]))
        return torch.stack(out)

    @torch.no_grad()
    def prob_matrix(self, eq: torch.Tensor, es: torch.Tensor) -> torch.Tensor:
        """(k, Q, C) P(same) of each net, from embeddings (k, Q, D) and (k, C, D)."""
        self.eval()
        return torch.stack([net.pair_matrix(eq[i], es[i]) for i, net in enumerate(self.nets)])
