"""`graspdiagram bench cpcvv`: one-shot C-way accuracy of a trained CP-CVV ensemble, and speed.

Accuracy: one support image per class, every other image a query among its class and C-1
random others (oneshot.py), over a few rounds of support draws; per net, their mean
(`accuracy_single`), soft and hard voting. Classes the weights were trained or validated on
are left out (unless asked), so on the training data folder only its held-out test classes
count. Speed: `ms_per_query` is the batched cost of one C-way query (embedding + k x C head
pairs, stored features cached); `ms_match_10x15` is the latency of the matcher's whole job for
10 candidate crops against 15 stored objects (alignment, preprocessing, embedding, heads).
"""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from graspdiagram.errors import GraspDiagramError


@dataclass
class BenchConfig:
    ways: int = 15
    rounds: int = 3
    episodes: int = 0  # 0: every non-support image is a query in each round; else at most this many per round
    seed: int = 0
    include_training_classes: bool = False
    timing_repeats: int = 7
    threads: int = 2


def run_bench(data_root: Path, weights_dir: Path | None, cfg: BenchConfig, progress: bool = True) -> dict:
    import torch
    from tqdm import tqdm

    from graspdiagram.data.fss import scan_fss
    from graspdiagram.learning.cpcvv import oneshot
    from graspdiagram.learning.cpcvv.match import CPCVVMatcher
    from graspdiagram.learning.cpcvv.weights import trained_classes

    torch.set_num_threads(cfg.threads)
    matcher = CPCVVMatcher.from_weights(weights_dir, threads=cfg.threads)
    card = matcher.card
    classes = scan_fss(data_root)
    trained = trained_classes(card)
    excluded = [c.name for c in classes if c.name in trained]
    if excluded and not cfg.include_training_classes:
        classes = [c for c in classes if c.name not in trained]
    if len(classes) < cfg.ways:
        raise GraspDiagramError(
            f"{len(classes)} usable classes in {data_root} for {cfg.ways}-way episodes "
            f"({len(excluded)} were left out as training classes)",
            "use a data folder with more classes, or lower --ways")

    x, labels = load_net_inputs(classes, matcher.input_size, progress)
    ens = matcher.ensemble
    t0 = time.perf_counter()
    emb = torch.cat([ens.embeddings(x[s:s + 256]) for s in
                     tqdm(range(0, len(x), 256), desc="embed", disable=not progress)], dim=1)
    t_embed = time.perf_counter() - t0

    rng = np.random.default_rng(cfg.seed)
    per_round, pair_stats, t_heads, n_queries = [], [], 0.0, 0
    for _ in range(cfg.rounds):
        rnd = oneshot.make_round(labels, cfg.ways, rng)
        if cfg.episodes and len(rnd.queries) > cfg.episodes:
            keep = np.sort(rng.choice(len(rnd.queries), cfg.episodes, replace=False))
            rnd = oneshot.Round(rnd.support, rnd.queries[keep], rnd.query_class[keep],
                                rnd.episode_classes[keep], rnd.true_column[keep])
        q = np.repeat(rnd.queries, cfg.ways)
        s = rnd.support[rnd.episode_classes.ravel()]
        t0 = time.perf_counter()
        p = ens.pair_probs(emb[:, torch.from_numpy(q)], emb[:, torch.from_numpy(s)])
        t_heads += time.perf_counter() - t0
        p_ep = p.cpu().numpy().reshape(ens.k, len(rnd.queries), cfg.ways)
        per_round.append(oneshot.accuracies(p_ep, rnd.true_column))
        pair_stats.append(oneshot.pair_metrics(p_ep, rnd.true_column))
        n_queries += len(rnd.queries)

    def mean(key):
        return float(np.mean([r[key] for r in per_round]))

    result = {
        "data": str(data_root),
        "weights": str(weights_dir or "models/cpcvv (shipped)"),
        "backbone": card["network"]["backbone"],
        "k": ens.k,
        "classes": len(classes),
        "images": int(len(labels)),
        "excluded_training_classes": len(excluded) if not cfg.include_training_classes else 0,
        "ways": cfg.ways,
        "rounds": cfg.rounds,
        "queries": n_queries,
        "accuracy_single": mean("accuracy_single"),
        "accuracy_soft": mean("accuracy_soft"),
        "accuracy_hard": mean("accuracy_hard"),
        "accuracy_per_net": [float(np.mean([r["accuracy_per_net"][i] for r in per_round]))
                             for i in range(ens.k)],
        "accuracy_soft_per_round": [r["accuracy_soft"] for r in per_round],
        "accuracy_single_per_round": [r["accuracy_single"] for r in per_round],
        "threshold": {k: float(np.mean([p[k] for p in pair_stats])) for k in pair_stats[0]},
        # Embedding cost per image + the k x C head pairs of one query, both batched.
        "ms_per_query": 1000.0 * (t_embed / len(labels) + t_heads / max(n_queries, 1)),
    }
    result.update(time_matcher(matcher, classes, cfg))
    result["config"] = asdict(cfg)
    result["environment"] = {"torch": torch.__version__, "threads": cfg.threads,
                             "cpu": platform.processor() or platform.machine()}
    return result


def load_net_inputs(classes, size: int, progress: bool = True):
    """Every image of `classes` as the nets see it: (uint8 tensor (N, 3, S, S), labels (N,)
    indexing `classes`)."""
    from tqdm import tqdm

    from graspdiagram.data.fss import load_pair
    from graspdiagram.learning.cpcvv.augment import net_input, to_tensor

    images, labels = [], []
    for ci, c in enumerate(tqdm(classes, desc="load", unit="class", disable=not progress)):
        for img, msk in zip(c.images, c.masks):
            images.append(net_input(*load_pair(img, msk), size))
            labels.append(ci)
    return to_tensor(np.stack(images)), np.array(labels)


def time_matcher(matcher, classes, cfg: BenchConfig, n_candidates: int = 10, n_stored: int = 15) -> dict:
    """Latency of matching 10 candidate crops against 15 stored objects (their features cached):
    from masked crops as a segmenter gives them, through alignment, resizing, embedding and
    the k x 10 x 15 head pairs."""
    from graspdiagram.data.fss import load_pair, masked_crop

    rng = np.random.default_rng(cfg.seed + 1)
    stored_cls = rng.choice(len(classes), min(n_stored, len(classes)), replace=False)
    stored = [masked_crop(*load_pair(classes[c].images[0], classes[c].masks[0])) for c in stored_cls]
    support = np.stack([matcher.support_features(rgb, m) for rgb, m in stored], axis=1)
    support_masks = [m for _, m in stored]
    cand_cls = rng.choice(len(classes), n_candidates, replace=len(classes) < n_candidates)
    candidates = [masked_crop(*load_pair(classes[c].images[-1], classes[c].masks[-1])) for c in cand_cls]
    matcher.match(candidates, support, support_masks)  # warm-up
    times = []
    for _ in range(cfg.timing_repeats):
        t0 = time.perf_counter()
        matcher.match(candidates, support, support_masks)
        times.append(time.perf_counter() - t0)
    return {
        f"ms_match_{n_candidates}x{len(stored)}": 1000.0 * float(np.median(times)),
        "ms_match_min": 1000.0 * float(np.min(times)),
        "ms_match_max": 1000.0 * float(np.max(times)),
    }
