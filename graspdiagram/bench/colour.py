"""`graspdiagram bench colour`: how far colour alone goes, per colour descriptor.

Each descriptor (catalog.COLOUR_DESCRIPTORS, "none" aside) is used as a one-shot matcher on
its own: the support whose histogram overlaps the query's most (Bhattacharyya coefficient)
wins, on the same C-way rounds as `bench cpcvv`. This is how the descriptor the nets get beside
their CNN features was chosen, on the synthetic training classes (`--split train`), never on
an evaluation set. Its sets are `bench cpcvv`'s (SETS), judged against the shipped weights'
card: `--split train` of their training render is the validation slots' classes (development),
`--split test` its synth-test classes; both together are external.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from graspdiagram.bench.cpcvv import TRAINING_RENDER, cpcvv_sets, load_net_inputs, render_kind
from graspdiagram.bench.sets import BenchSet, external_set
from graspdiagram.data.fss import scan_fss, split_classes
from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.cpcvv import oneshot
from graspdiagram.learning.cpcvv.backbones import colour_module
from graspdiagram.learning.cpcvv.catalog import COLOUR_DESCRIPTORS
from graspdiagram.learning.cpcvv.train import TrainConfig
from graspdiagram.learning.cpcvv.weights import default_weights_dir, read_card

COLOUR_SETS = cpcvv_sets("colour")
SETS = tuple(COLOUR_SETS.values())


@dataclass
class ColourBenchConfig:
    ways: int = 15
    rounds: int = 3
    seed: int = 0
    split: str = "all"  # all, or train / test of the training default split (seed 0, 10% test)
    input_size: int = 128


def classify_colour_data(data_root: Path, card: dict, split: str, test_fraction: float,
                         split_seed: int) -> BenchSet:
    """The set `bench colour --data data_root --split split` reports under, for the weights of
    `card` (the split is the training default's: test_fraction, split_seed)."""
    kind, what = render_kind(data_root, card)
    if kind != TRAINING_RENDER:
        return COLOUR_SETS[kind] if kind in COLOUR_SETS else external_set("colour", "external", what)
    same_split = (card.get("split", {}).get("test_fraction"), card.get("split", {}).get("seed")) == \
        (test_fraction, split_seed)
    if same_split and split == "train":
        return COLOUR_SETS["validation"]
    if same_split and split == "test":
        return COLOUR_SETS["synth-test"]
    return external_set("colour", "external", f"{what}, split {split}"
                        + ("" if same_split else " (not the weights' split)"))


def colour_set(data_root: Path, split: str) -> BenchSet:
    """The set of `bench colour --data data_root --split split`, against the shipped weights."""
    defaults = TrainConfig()
    return classify_colour_data(data_root, read_card(default_weights_dir()), split,
                                defaults.test_fraction, defaults.split_seed)


def run_colour_bench(data_root: Path, cfg: ColourBenchConfig, progress: bool = True) -> dict:
    defaults = TrainConfig()
    bench_set = colour_set(data_root, cfg.split)
    classes = scan_fss(data_root)
    if cfg.split != "all":
        split = split_classes([c.name for c in classes], defaults.test_fraction, defaults.split_seed)
        keep = set(getattr(split, cfg.split))
        classes = [c for c in classes if c.name in keep]
    if len(classes) < cfg.ways:
        raise GraspDiagramError(f"{len(classes)} classes in {data_root} ({cfg.split}) for {cfg.ways}-way rounds",
                                "use a data folder with more classes, or lower --ways")
    x, labels = load_net_inputs(classes, cfg.input_size, progress)

    rng = np.random.default_rng(cfg.seed)
    rounds = [oneshot.make_round(labels, cfg.ways, rng) for _ in range(cfg.rounds)]
    accuracy = {}
    for name in COLOUR_DESCRIPTORS:
        if name == "none":
            continue
        module = colour_module(name)
        with torch.no_grad():
            hist = torch.cat([module(x[s:s + 256]) for s in range(0, len(x), 256)]).numpy()
        per_round = []
        for rnd in rounds:
            overlap = np.einsum("qd,qcd->qc", hist[rnd.queries], hist[rnd.support][rnd.episode_classes])
            per_round.append(float((overlap.argmax(axis=1) == rnd.true_column).mean()))
        accuracy[name] = float(np.mean(per_round))
    return {"set": bench_set.as_json(), "data": str(data_root), "split": cfg.split, "classes": len(classes), "images": int(len(labels)),
            "ways": cfg.ways, "queries": int(sum(len(r.queries) for r in rounds)),
            "accuracy_colour_only": accuracy}
