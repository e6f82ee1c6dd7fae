"""`graspdiagram bench cpcvv`: one-shot C-way accuracy of a trained CP-CVV ensemble, and speed.

Accuracy: one support image per class, every other image a query among its class and C-1
random others (oneshot.py), over a few rounds of support draws; per net, their mean
(`accuracy_single`), soft and hard voting. Classes the weights were trained or validated on
are left out (unless asked), so on the training data folder only its held-out test classes
count. Speed: `ms_per_query` is the batched cost of one C-way query (embedding + k x C head
pairs, stored features cached); `ms_match_10x15` is the latency of the matcher's whole job for
10 candidate crops against 15 stored objects (alignment, preprocessing, embedding, heads).

Which set a data folder is (SETS, docs/evaluation.md) follows from its render_manifest.json and
the weights' card (`classify_render`): the training render's held-out classes are synth-test, a
render with another generator seed synth-dev, renders of pybullet_data/random_urdfs and of
models/objects the two evaluation sets; anything else is external.
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from graspdiagram.bench.sets import BenchSet, external_set
from graspdiagram.data.fss import load_pair, masked_crop, scan_fss
from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.cpcvv import oneshot
from graspdiagram.learning.cpcvv.augment import net_input, to_tensor
from graspdiagram.learning.cpcvv.match import CPCVVMatcher
from graspdiagram.learning.cpcvv.weights import default_weights_dir, read_card, trained_classes
from graspdiagram.paths import REPO_DIR, models_dir
from graspdiagram.scaleout import IN_PROCESS, Job, Pool, in_process

SYNTH_GENERATOR = "graspdiagram.data.synth_classes"  # the manifest's "generator" of `data synth`
CLASSES_PER_JOB = 50  # classes one embedding job loads and embeds


def cpcvv_sets(bench: str) -> dict[str, BenchSet]:
    """The sets of `bench cpcvv` (and of `bench colour`, which scores the same renders)."""
    return {s.name: s for s in (
        BenchSet(bench, "validation", "development",
                 "not a bench run: the validation slots inside `train cpcvv` (the card's `validation`)"),
        BenchSet(bench, "synth-dev", "development",
                 "a `data synth` render whose generator seed differs from the weights' training render"),
        BenchSet(bench, "synth-test", "evaluation",
                 "the held-out test classes of the render the weights were trained on (the card's split)"),
        BenchSet(bench, "random_urdfs", "evaluation",
                 "`data render --models pybullet_data/random_urdfs`: random objects, never trained on"),
        BenchSet(bench, "household", "evaluation",
                 "`data render --models models/objects`: the shipped household objects, never trained on"),
    )}


CPCVV_SETS = cpcvv_sets("cpcvv")
SETS = tuple(CPCVV_SETS.values())
TRAINING_RENDER = "training-render"  # render_kind of the weights' own training data


def render_kind(data_root: Path, card: dict) -> tuple[str, str]:
    """(kind, what): kind is TRAINING_RENDER, synth-dev, random_urdfs, household or external;
    `what` says why, for an external set's line."""
    manifest = Path(data_root) / "render_manifest.json"
    if not manifest.is_file():
        return "external", f"{data_root}: no render_manifest.json (a folder the project did not render)"
    try:
        m = json.loads(manifest.read_text())
    except (OSError, ValueError) as err:
        return "external", f"{data_root}: unreadable render_manifest.json ({err})"
    if m.get("generator") == SYNTH_GENERATOR:
        trained = card.get("data", {})
        seed, version = m.get("generator_seed"), m.get("generator_version")
        if trained.get("generator") != SYNTH_GENERATOR or trained.get("generator_seed") is None:
            return "external", f"{data_root}: a synth render, but the weights' card names no synth training render"
        if version != trained.get("generator_version"):
            return "external", (f"{data_root}: synth generator version {version}; the weights were trained "
                                f"on version {trained.get('generator_version')}")
        if seed == trained.get("generator_seed"):
            return TRAINING_RENDER, f"{data_root}: the weights' training render (generator seed {seed})"
        return "synth-dev", f"{data_root}: synth generator seed {seed}"
    root = m.get("models_root")
    if root is None:
        return "external", f"{data_root}: the manifest names no models_root"
    candidates = [Path(root)] if Path(root).is_absolute() else [Path.cwd() / root, REPO_DIR / root]
    resolved = [c.resolve() for c in candidates]
    for r in resolved:
        parts = r.parts
        if any(parts[i:i + 2] == ("pybullet_data", "random_urdfs") for i in range(len(parts) - 1)):
            return "random_urdfs", f"{data_root}: rendered from {root}"
    if (models_dir() / "objects").resolve() in resolved:
        return "household", f"{data_root}: rendered from {root}"
    return "external", f"{data_root}: models rendered from {root}"


def classify_cpcvv_data(data_root: Path, card: dict, include_training_classes: bool = False) -> BenchSet:
    """The set `bench cpcvv --data data_root` reports under, for weights with this card."""
    kind, what = render_kind(data_root, card)
    if kind == TRAINING_RENDER:
        if include_training_classes:
            return external_set("cpcvv", "external", f"{what}, every class (trained ones included)")
        return CPCVV_SETS["synth-test"]
    if kind in CPCVV_SETS:
        return CPCVV_SETS[kind]
    return external_set("cpcvv", "external", what)


@dataclass
class BenchConfig:
    ways: int = 15
    rounds: int = 3
    episodes: int = 0  # 0: every non-support image is a query in each round; else at most this many per round
    seed: int = 0
    include_training_classes: bool = False
    timing_repeats: int = 7
    threads: int = 2


def training_class_names(bench_set: BenchSet, card: dict) -> set[str]:
    """The class names in the data that are the weights' training classes. Another generator
    seed reuses the names (s<index>_<family>) for other shapes: in synth-dev, none are."""
    return set() if bench_set.name == "synth-dev" else trained_classes(card)


def cpcvv_set(data_root: Path, weights_dir: Path | None, include_training_classes: bool = False) -> BenchSet:
    """The set of `bench cpcvv --data data_root` for the weights in weights_dir (default shipped)."""
    return classify_cpcvv_data(data_root, read_card(weights_dir or default_weights_dir()),
                               include_training_classes)


@functools.lru_cache(maxsize=2)
def _matcher(weights_dir: Path | None, threads: int | None) -> CPCVVMatcher:
    """One matcher per process and weights folder (a worker loads the safetensors once)."""
    return CPCVVMatcher.from_weights(weights_dir, threads=threads)


def embed_classes(shared: tuple[Path | None, int | None], classes: list) -> tuple[np.ndarray, float]:
    """A job: every image of `classes` as the nets see it, embedded: ((k, N, D) float32, the
    seconds the embedding took)."""
    matcher = _matcher(*shared)
    x, _ = load_net_inputs(classes, matcher.input_size, progress=False)
    t0 = time.perf_counter()
    emb = torch.cat([matcher.ensemble.embeddings(x[s:s + 256]) for s in range(0, len(x), 256)], dim=1)
    return emb.cpu().numpy(), time.perf_counter() - t0


def run_bench(data_root: Path, weights_dir: Path | None, cfg: BenchConfig, progress: bool = True,
              pool: Pool | None = None) -> dict:
    """The embedding of every image is `pool`'s jobs, CLASSES_PER_JOB classes each (default
    in-process; on Ray each worker loads the weights from weights_dir, a shared path); the
    rounds, the voting and the matcher's latency run here."""
    pool = pool or in_process()
    torch.set_num_threads(cfg.threads)
    matcher = _matcher(weights_dir, cfg.threads)
    card = matcher.card
    bench_set = classify_cpcvv_data(data_root, card, cfg.include_training_classes)
    classes = scan_fss(data_root)
    trained = training_class_names(bench_set, card)
    excluded = [c.name for c in classes if c.name in trained]
    if excluded and not cfg.include_training_classes:
        classes = [c for c in classes if c.name not in trained]
    if len(classes) < cfg.ways:
        raise GraspDiagramError(
            f"{len(classes)} usable classes in {data_root} for {cfg.ways}-way episodes "
            f"({len(excluded)} were left out as training classes)",
            "use a data folder with more classes, or lower --ways")

    ens = matcher.ensemble
    labels = np.concatenate([np.full(min(len(c.images), len(c.masks)), ci) for ci, c in enumerate(classes)])
    batches = [classes[s:s + CLASSES_PER_JOB] for s in range(0, len(classes), CLASSES_PER_JOB)]
    threads = cfg.threads if pool.kind == IN_PROCESS else None  # on Ray: the task's CPUs
    parts = pool.map(embed_classes, [Job(f"classes-{b:05d}", (batch,), size=len(batch)) for b, batch in enumerate(batches)],
                     shared=(weights_dir, threads), desc="embed", unit="class", progress=progress)
    emb = torch.from_numpy(np.concatenate([e for e, _ in parts], axis=1))
    t_embed = sum(seconds for _, seconds in parts)  # the embedding's own time, whatever ran it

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
        "set": bench_set.as_json(),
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
    result.update(pool.describe())
    return result


def load_net_inputs(classes, size: int, progress: bool = True):
    """Every image of `classes` as the nets see it: (uint8 tensor (N, 3, S, S), labels (N,)
    indexing `classes`)."""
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
