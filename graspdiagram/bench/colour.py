"""`graspdiagram bench colour`: how far colour alone goes, per colour descriptor.

Each descriptor (backbones.COLOUR_DESCRIPTORS, "none" aside) is used as a one-shot matcher on
its own: the support whose histogram overlaps the query's most (Bhattacharyya coefficient)
wins, on the same C-way rounds as `bench cpcvv`. This is how the descriptor the nets get beside
their CNN features was chosen, on the synthetic training classes (`--split train`), never on
an evaluation set.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from graspdiagram.errors import GraspDiagramError


@dataclass
class ColourBenchConfig:
    ways: int = 15
    rounds: int = 3
    seed: int = 0
    split: str = "all"  # all, or train / test of the training default split (seed 0, 10% test)
    input_size: int = 128


def run_colour_bench(data_root: Path, cfg: ColourBenchConfig, progress: bool = True) -> dict:
    import torch

    from graspdiagram.bench.cpcvv import load_net_inputs
    from graspdiagram.data.fss import scan_fss, split_classes
    from graspdiagram.learning.cpcvv import oneshot
    from graspdiagram.learning.cpcvv.backbones import COLOUR_DESCRIPTORS, colour_module
    from graspdiagram.learning.cpcvv.train import TrainConfig

    classes = scan_fss(data_root)
    if cfg.split != "all":
        defaults = TrainConfig()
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
    return {"data": str(data_root), "split": cfg.split, "classes": len(classes), "images": int(len(labels)),
            "ways": cfg.ways, "queries": int(sum(len(r.queries) for r in rounds)),
            "accuracy_colour_only": accuracy, "config": asdict(cfg)}
