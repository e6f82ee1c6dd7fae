"""`graspdiagram bench single-demo-training`: the paper's Fig. 6 in simulation.

Validation accuracy over training batches for one target object, on a balanced validation set
that includes the other objects' frames as negatives:
- single:  trained on the target's own frame only;
- multi:   plus the other demonstrations' frames as extra negatives;
- reptile: multi, starting from a Reptile initialisation learned on the other demonstrations.
Averaged over seeds. The set (SETS, docs/evaluation.md) gives the seeds, the target and the
four other objects: dev trains banana against the other development objects, eval marker_red
against four evaluation objects.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from graspdiagram.atomic import replacing
from graspdiagram.bench.sets import Chosen, grasp_sets
from graspdiagram.bench.single_demo import DEMO_POSE
from graspdiagram.learning.grasp_dataset import DatasetConfig, make_crop_set
from graspdiagram.learning.grasp_train import TrainConfig, train_grasp_net
from graspdiagram.learning.reptile import ReptileConfig, reptile_init
from graspdiagram.scenario import ObjectPlacement, Scenario
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.harness.single_demo_runner import record_demonstration

CONFIGS = ("single", "multi", "reptile")
GRASP_SETS = grasp_sets("single-demo-training")
SETS = tuple(s.set for s in GRASP_SETS.values())
TARGETS = {"dev": "banana", "eval": "marker_red"}
OTHERS = 4
VALIDATION_CROP_SEED = 10_000  # crop sampling of the validation set, apart from the training seeds


@dataclass(frozen=True)
class CurvesConfig:
    """What the curves train with. Each seed replaces train.seed and reptile.seed (and seeds its
    crops); the validation crops keep their own seed, the same for every seed."""

    demo: SingleDemoConfig = SingleDemoConfig()  # the demonstrations, and the training crops (demo.dataset)
    validation: DatasetConfig = DatasetConfig(positives=512, negatives=512, other_frame_share=0.5)
    validation_seed: int = VALIDATION_CROP_SEED
    reptile_tasks: DatasetConfig = DatasetConfig(positives=512, negatives=512)  # one per other object
    # every checkpoint to the last (a curve, not an early stop)
    train: TrainConfig = TrainConfig(iterations=1000, eval_every=50, early_stop_accuracy=None)
    reptile: ReptileConfig = ReptileConfig()


def curves_config(iterations: int) -> CurvesConfig:
    defaults = CurvesConfig()
    return dataclasses.replace(defaults, train=dataclasses.replace(defaults.train, iterations=iterations))


def set_objects(set_name: str) -> tuple[str, ...]:
    """The target, then the first OTHERS other objects of the set."""
    target = TARGETS[set_name]
    return (target, *[o for o in GRASP_SETS[set_name].objects if o != target][:OTHERS])


def bench_training_curves(base: Scenario, chosen: Chosen, config: CurvesConfig = CurvesConfig()) -> dict:
    """chosen.objects: the target, then the others; one curve per seed in chosen.seeds. `base`
    gives the arm, table and Drake configs; its objects are replaced."""
    arm = base.arm
    target, others = chosen.objects[0], list(chosen.objects[1:])
    frames = {}
    for name in tqdm([target, *others], desc="demonstrations"):
        demo = record_demonstration(dataclasses.replace(base, objects=[ObjectPlacement(name, pose=DEMO_POSE)]), name,
                                    config.demo)
        frames[name] = demo.hover_rgb
    target_frame, other_frames = frames[target], [frames[n] for n in others]
    val = make_crop_set(target_frame, other_frames, config.validation, seed=config.validation_seed)
    curves = {name: {"accuracy": [], "seconds": []} for name in CONFIGS}
    checkpoints = None
    for seed in tqdm(chosen.seeds, desc="seeds"):
        single = make_crop_set(target_frame, [], config.demo.dataset, seed=seed)
        multi = make_crop_set(target_frame, other_frames, config.demo.dataset, seed=seed)
        tasks = [make_crop_set(f, [target_frame], config.reptile_tasks, seed=seed + 1 + i)
                 for i, f in enumerate(other_frames)]
        start = time.perf_counter()
        init = reptile_init(tasks, dataclasses.replace(config.reptile, seed=seed))
        meta_seconds = time.perf_counter() - start
        train_config = dataclasses.replace(config.train, seed=seed)
        for name, data, state in (("single", single, None), ("multi", multi, None), ("reptile", multi, init)):
            _, result = train_grasp_net(data, val, train_config, init_state=state)
            checkpoints = [h["iteration"] for h in result.history]
            curves[name]["accuracy"].append([h["val_accuracy"] for h in result.history])
            curves[name]["seconds"].append(result.seconds + (meta_seconds if name == "reptile" else 0.0))
    out = {"set": chosen.set.as_json(), "arm": arm, "target": target,
           "others": others, "seeds": len(chosen.seeds), "seed_range": [chosen.seeds.start, chosen.seeds.stop - 1],
           "iterations": config.train.iterations, "validation_crops": len(val), "checkpoints": checkpoints,
           "curves": {}}
    for name, c in curves.items():
        acc = np.array(c["accuracy"])
        out["curves"][name] = {
            "accuracy_mean": acc.mean(axis=0).tolist(),
            "accuracy_std": acc.std(axis=0).tolist(),
            "seconds_mean": float(np.mean(c["seconds"])),
            # First checkpoint at which the mean accuracy reaches 95% (None: never).
            "iterations_to_95": next((it for it, a in zip(checkpoints, acc.mean(axis=0)) if a >= 0.95), None),
        }
    return out


def plot_curves(result: dict, path: str | Path) -> Path:
    import matplotlib  # deferred: plots only, and pyplot costs seconds to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    x = np.array(result["checkpoints"])
    for name, curve in result["curves"].items():
        mean, std = np.array(curve["accuracy_mean"]), np.array(curve["accuracy_std"])
        ax.plot(x, mean, label=name.capitalize())
        ax.fill_between(x, mean - std, mean + std, alpha=0.2)
    ax.set_xlabel("Batches")
    ax.set_ylabel("Validation accuracy")
    ax.set_title(f"Object: {result['target']} ({result['arm']}, {result['seeds']} seeds)")
    ax.set_ylim(0.4, 1.01)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    with replacing(path, suffix=".png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)
    return path
