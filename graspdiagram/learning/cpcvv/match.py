"""Matching candidate segments against stored objects with a trained CP-CVV ensemble.

Stored objects' features (k, D) are computed once and handed back for caching; candidates
are aligned, preprocessed and embedded in one batch, then every candidate meets every stored
object in one batched head call per net. The result is the (k, N, C) matrix of P(same) and
its soft and hard votes (voting.py); the system that uses it decides what to accept.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from graspdiagram.learning.cpcvv import voting
from graspdiagram.learning.cpcvv.align import canonical_rotation
from graspdiagram.learning.cpcvv.augment import net_input, to_tensor
from graspdiagram.learning.cpcvv.weights import WEIGHTS_FILE, default_weights_dir, load_ensemble


@dataclass
class MatchScores:
    p_same: np.ndarray  # (k, N, C) each net's P(same), candidates x stored objects
    soft: np.ndarray  # (N, C) soft vote (Eq. 6 as P(same))
    hard_votes: np.ndarray  # (N, C) how many nets say same
    rotation: np.ndarray  # (N, C) in-plane rotation (rad, +u toward +v) turning stored object c's image into candidate n's pose


class CPCVVMatcher:
    """A loaded ensemble plus the preprocessing the nets were trained with."""

    def __init__(self, ensemble, card: dict, device: str = "cpu", threads: int | None = 2):
        if threads:
            torch.set_num_threads(threads)
        self.ensemble = ensemble.to(device).eval()
        self.card = card
        self.device = device
        self.input_size = int(card["network"]["input_size"])
        self.weights_id = card.get("weights_id", "")

    @classmethod
    def from_weights(cls, folder: Path | None = None, device: str = "cpu",
                     backbone_weights: str | None = None, threads: int | None = 2) -> "CPCVVMatcher":
        folder = Path(folder) if folder else default_weights_dir()
        ens, card = load_ensemble(folder, backbone_weights, device)
        h = hashlib.sha256((folder / WEIGHTS_FILE).read_bytes()).hexdigest()[:16]
        card = {**card, "weights_id": h}
        return cls(ens, card, device, threads)

    @property
    def cache_key(self) -> str:
        """Key under which stored-object features may be cached (changes with the weights)."""
        return f"cpcvv-features-{self.weights_id or 'unversioned'}"

    def preprocess(self, crops: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        return np.stack([net_input(rgb, mask, self.input_size) for rgb, mask in crops])

    def embed(self, crops: list[tuple[np.ndarray, np.ndarray]]):
        """(k, N, D) float32 torch features of masked crops (rgb, mask)."""
        x = to_tensor(self.preprocess(crops)).to(self.device)
        return self.ensemble.embeddings(x)

    def support_features(self, image_rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(k, D) float32 features of one stored object, for caching."""
        return self.embed([(image_rgb, mask)])[:, 0].cpu().numpy().astype(np.float32)

    def match(self, candidates: list[tuple[np.ndarray, np.ndarray]], support: np.ndarray,
              support_masks: list[np.ndarray]) -> MatchScores:
        """Scores N candidate crops against C stored objects with features support (k, C, D)."""
        n, c = len(candidates), support.shape[1]
        if n == 0 or c == 0:
            k = self.ensemble.k
            z = np.zeros((n, c))
            return MatchScores(np.zeros((k, n, c)), z, z.astype(int), z)
        eq = self.embed(candidates)  # (k, N, D)
        es = torch.from_numpy(np.ascontiguousarray(support)).to(eq.device, eq.dtype)
        p = self.ensemble.prob_matrix(eq, es).cpu().numpy()  # (k, N, C)
        r_c = np.array([canonical_rotation(m) for _, m in candidates])
        r_s = np.array([canonical_rotation(m) for m in support_masks])
        rot = (r_s[None, :] - r_c[:, None] + np.pi) % (2 * np.pi) - np.pi
        return MatchScores(p, voting.soft_same(p), voting.hard_votes(p), rot)
