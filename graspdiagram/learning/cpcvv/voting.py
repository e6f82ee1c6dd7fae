"""CP-CVV voting (paper Eq. 5-7) on a (k, ..., C) array of the k nets' P(same).

The paper writes p_i(x) as the probability of "different" (0 = same); the nets here output
P(same) = 1 - p_i. So Eq. 6 is P_c = sum_i w_i (1 - s_ic) = 1 - soft_same_c and Eq. 7's
argmin_c P_c is argmax_c of the soft "same" vote. Weights are 1/k unless given.
"""

from __future__ import annotations

import numpy as np

DEFAULT_ACCEPT = 0.9  # the paper's soft-vote threshold for "object found"


def soft_same(p_same: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Weighted mean over nets (axis 0) of P(same): 1 - Eq. 6."""
    p = np.asarray(p_same, float)
    w = np.full(p.shape[0], 1.0 / p.shape[0]) if weights is None else np.asarray(weights, float)
    return np.tensordot(w, p, axes=(0, 0))


def soft_different(p_same: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Eq. 6 in the paper's terms: P_c = sum_i w_i p_ic with p = P(different)."""
    return 1.0 - soft_same(p_same, weights)


def soft_decision(p_same: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Eq. 5: 1 (different) where the weighted 'different' vote exceeds 1/2, else 0 (same)."""
    return (soft_different(p_same, weights) > 0.5).astype(int)


def hard_votes(p_same: np.ndarray) -> np.ndarray:
    """How many nets say 'same' (P(same) > 1/2), per pair."""
    return (np.asarray(p_same) > 0.5).sum(axis=0)


def hard_decision(p_same: np.ndarray) -> np.ndarray:
    """Majority of the k nets: 1 (different) unless more than half say same."""
    k = np.asarray(p_same).shape[0]
    return (hard_votes(p_same) * 2 <= k).astype(int)


def classify_soft(p_same: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Eq. 7 over the last axis (classes): argmin_c P_c = argmax_c soft 'same'."""
    return np.argmax(soft_same(p_same, weights), axis=-1)


def classify_hard(p_same: np.ndarray) -> np.ndarray:
    """Class with the most 'same' votes; ties go to the higher soft vote."""
    votes = hard_votes(p_same).astype(float)
    tie_break = soft_same(p_same) / 2.0  # < 1, so it never outweighs a whole vote
    return np.argmax(votes + tie_break, axis=-1)


def classify_single(p_same: np.ndarray) -> np.ndarray:
    """Each net alone: (k, ...) argmax over classes."""
    return np.argmax(np.asarray(p_same), axis=-1)
