"""The CP-CVV model card (card.json): what a trained ensemble is, what it was trained on and how.

The card names the backbone and its weights' SHA-256 (checked when the nets load), the data
folder and its generator, the class split and the k validation slots, the training
configuration and exact command, each net's validation scores and curves, timings and the
software environment. Reading it back: weights.read_card.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

import torch

from graspdiagram.data.fss import ClassSplit
from graspdiagram.learning.cpcvv.backbones import Backbone
from graspdiagram.learning.cpcvv.slots import SlotPartition
from graspdiagram.learning.cpcvv.weights import CARD_FORMAT, CARD_VERSION

HEAD = "product -> Dropout/Linear(512)/BN/ReLU -> Dropout/Linear(64)/BN/Sigmoid -> Dropout/Linear(1)/Sigmoid"


def make_card(config: dict, backbone: Backbone, data_root: Path, n_classes: int, split: ClassSplit,
              part: SlotPartition, summaries: list[dict], timing_s: dict, device, command: str) -> dict:
    """The card of a finished training run. `config`: the training configuration as a dict
    (dataclasses.asdict of train.TrainConfig); `summaries`: train_one_net's, one per net."""
    return {
        "format": CARD_FORMAT,
        "version": CARD_VERSION,
        "k": config["k"],
        "network": {
            "backbone": backbone.name, "freeze": backbone.freeze,
            "backbone_weights": config["backbone_weights"], "backbone_sha256": backbone.weights_sha256,
            "backbone_source": backbone.weights_source, "feature_dim": backbone.feature_dim,
            "input_size": config["input_size"], "dropout": config["dropout"],
            "colour": config["colour"], "colour_dim": backbone.colour_dim,
            "projection": config["projection"],
            "head": HEAD,
            "output": "P(same object)",
        },
        "data": data_info(data_root, n_classes),
        "split": {"seed": split.seed, "test_fraction": split.test_fraction,
                  "test_classes": list(split.test), "train_classes": len(split.train),
                  "slot_seed": part.seed, "slots": [list(s) for s in part.slots]},
        "train_config": {k: v for k, v in config.items() if k != "augment"},
        "augment": config["augment"],
        "command": command,
        "validation": [{k: v for k, v in s.items() if k != "history"} for s in summaries],
        "history": [s["history"] for s in summaries],
        "timing_s": timing_s,
        "environment": {"torch": torch.__version__, "device": str(device), "threads": config["threads"],
                        "python": platform.python_version()},
    }


def data_info(root: Path, n_classes: int) -> dict:
    """The data folder and, from its render manifest, the generator that made it."""
    info = {"root": str(root), "classes": n_classes}
    manifest = Path(root) / "render_manifest.json"
    if manifest.is_file():
        m = json.loads(manifest.read_text())
        for key in ("generator", "generator_version", "generator_seed", "classes_requested", "command"):
            if key in m:
                info[key] = m[key]
        info["render_config"] = m.get("render_config")
    return info
