"""One-shot C-way evaluation: one support image per class, queries from the other images.

A round draws one support per class; every other image is then a query once, classified
among its own class and C-1 other classes drawn at random (the paper: "for each test image,
random images were selected from its category and from other categories"). All queries are
scored against all supports in one (k, Q, N) matrix; each query reads its C columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspdiagram.learning.cpcvv import voting


@dataclass
class Round:
    support: np.ndarray  # (N_classes,) image index of each class's support
    queries: np.ndarray  # (Q,) image indices
    query_class: np.ndarray  # (Q,) class index of each query
    episode_classes: np.ndarray  # (Q, C) class indices offered, in random order
    true_column: np.ndarray  # (Q,) where the query's own class sits in episode_classes


def make_round(labels: np.ndarray, ways: int, rng: np.random.Generator) -> Round:
    labels = np.asarray(labels)
    classes = np.unique(labels)
    n = len(classes)
    if ways > n:
        raise ValueError(f"{ways}-way episodes need {ways} classes, only {n} available")
    support = np.array([rng.choice(np.nonzero(labels == c)[0]) for c in classes])
    is_support = np.zeros(len(labels), bool)
    is_support[support] = True
    queries = np.nonzero(~is_support)[0]
    qc = np.searchsorted(classes, labels[queries])
    ep = np.empty((len(queries), ways), int)
    for j, c in enumerate(qc):
        others = rng.choice(np.delete(np.arange(n), c), ways - 1, replace=False)
        ep[j] = rng.permutation(np.concatenate([[c], others]))  # ties must not favour the truth
    true_col = np.argmax(ep == qc[:, None], axis=1)
    return Round(support, queries, qc, ep, true_col)


def accuracies(p_ep: np.ndarray, true_column: np.ndarray) -> dict:
    """Accuracies of the episodes: per net, their mean, soft vote, hard vote."""
    single = (voting.classify_single(p_ep) == true_column[None]).mean(axis=1)
    return {
        "accuracy_per_net": [float(a) for a in single],
        "accuracy_single": float(single.mean()),
        "accuracy_soft": float((voting.classify_soft(p_ep) == true_column).mean()),
        "accuracy_hard": float((voting.classify_hard(p_ep) == true_column).mean()),
    }


def pair_metrics(p_ep: np.ndarray, true_column: np.ndarray,
                 threshold: float = voting.DEFAULT_ACCEPT) -> dict:
    """How the soft vote's acceptance threshold behaves on these episodes."""
    soft = voting.soft_same(p_ep)
    is_true = np.arange(soft.shape[1])[None, :] == true_column[:, None]
    pos, neg = soft[is_true], soft[~is_true]
    return {
        "accept_threshold": threshold,
        "true_match_accepted": float((pos >= threshold).mean()),
        "wrong_match_accepted": float((neg >= threshold).mean()),
        "pair_accuracy_soft_eq5": float(((pos > 0.5).sum() + (neg <= 0.5).sum()) / (pos.size + neg.size)),
    }
