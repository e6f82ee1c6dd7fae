"""The single-demonstration method's configuration and learning steps (seed 001): the crop
sets of a demonstration, the Reptile initialisation, the training, and what the servo takes from
a demonstration (DemoMotion).

    net, result, info = train_for_demonstration(demo, earlier)   # seconds; Reptile init if earlier

The diagram that demonstrates, trains in the background and grasps is single_demo/diagram.py.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.math import RigidTransform

from graspdiagram.control.servo import DemoMotion, ServoConfig
from graspdiagram.learning.grasp_dataset import DatasetConfig, make_crop_set
from graspdiagram.learning.grasp_net import GraspNet, GraspNetConfig
from graspdiagram.learning.grasp_train import TrainConfig, TrainResult, train_grasp_net
from graspdiagram.learning.reptile import ReptileConfig, reptile_init
from graspdiagram.perception.grasp_net_system import analyse
from graspdiagram.values import Demonstration


@dataclass(frozen=True)
class SingleDemoConfig:
    hover_camera_height: float = 0.35  # m above the table, where the operator frames the object
    grasp_force: float = 40.0  # N
    dataset: DatasetConfig = DatasetConfig()
    validation: DatasetConfig = DatasetConfig(positives=256, negatives=256)
    train: TrainConfig = TrainConfig()
    reptile: ReptileConfig = ReptileConfig()
    net: GraspNetConfig = GraspNetConfig()
    servo: ServoConfig = ServoConfig()


def hover_pose_over(X_WG_grasp: RigidTransform, X_GC: RigidTransform, camera_height: float) -> RigidTransform:
    """G, oriented as for the grasp, with the camera `camera_height` above the table and its
    optical axis through the grasp point (the object centred in the frame)."""
    p_target = X_WG_grasp.translation()
    R_WG = X_WG_grasp.rotation()
    p_WC = np.array([p_target[0], p_target[1], camera_height])
    p_WG = p_WC - R_WG.matrix() @ X_GC.translation()
    return RigidTransform(R_WG, p_WG)


def crop_sets(demo: Demonstration, earlier: list[Demonstration], config: SingleDemoConfig, seed: int = 0):
    """(train, validation) crop sets: this demo's frame, other objects' frames as negatives."""
    others = [d.hover_rgb for d in earlier if d.object_name != demo.object_name]
    train = make_crop_set(demo.hover_rgb, others, config.dataset, seed=seed)
    val = make_crop_set(demo.hover_rgb, others, config.validation, seed=seed + 10_000)
    return train, val


def reptile_tasks(demos: list[Demonstration], exclude: str = "", seed: int = 0) -> list:
    """One small crop set per demonstration of another object (Reptile's tasks)."""
    frames = [d.hover_rgb for d in demos]
    return [make_crop_set(d.hover_rgb, frames[:i] + frames[i + 1:], DatasetConfig(positives=512, negatives=512), seed=seed + i)
            for i, d in enumerate(demos) if d.object_name != exclude]


def meta_init_for(demos: list[Demonstration], config: SingleDemoConfig = SingleDemoConfig(), seed: int = 0,
                  exclude: str = "") -> dict | None:
    """The Reptile initialisation learned on these demonstrations (None without any). It
    depends only on earlier demonstrations, so it can be computed before the next object
    arrives (the demo session does it in the background)."""
    tasks = reptile_tasks(demos, exclude, seed)
    return reptile_init(tasks, replace_seed(config.reptile, seed), config.net) if tasks else None


def train_for_demonstration(
    demo: Demonstration,
    earlier: list[Demonstration] = (),
    config: SingleDemoConfig = SingleDemoConfig(),
    seed: int = 0,
    on_progress=None,
    meta_init: dict | None = None,
) -> tuple[GraspNet, TrainResult, dict]:
    """Trains the grasp network for one demonstration: 2000 iterations from scratch, or from a
    Reptile initialisation (given as `meta_init`, else learned here from the earlier
    demonstrations of other objects) and half the iterations."""
    start = time.perf_counter()
    others = [d for d in earlier if d.object_name != demo.object_name]
    train, val = crop_sets(demo, others, config, seed)
    meta_seconds = 0.0
    if meta_init is None and others:
        meta_start = time.perf_counter()
        meta_init = meta_init_for(others, config, seed)
        meta_seconds = time.perf_counter() - meta_start
    iterations = config.train.iterations // 2 if meta_init is not None else config.train.iterations
    train_config = dataclasses.replace(config.train, iterations=iterations, seed=seed)
    train_start = time.perf_counter()
    net, result = train_grasp_net(train, val, train_config, config.net, meta_init, on_progress=on_progress)
    info = {
        "demo_id": demo.id,
        "object": demo.object_name,
        "init": "reptile" if meta_init is not None else "scratch",
        "earlier_demos": len(others),
        "iterations": result.iterations,
        "max_iterations": iterations,
        "stopped_early": result.stopped_early,
        # What a new object costs once the Reptile initialisation exists (datasets + training).
        "train_seconds": time.perf_counter() - start - meta_seconds,
        "network_seconds": time.perf_counter() - train_start,
        "reptile_seconds": meta_seconds,
        "val_accuracy": result.final_accuracy,
        "seed": seed,
    }
    return net, result, info


def replace_seed(config: ReptileConfig, seed: int) -> ReptileConfig:
    return replace(config, seed=seed)


def demo_motion(demo: Demonstration, net: GraspNet, open_width: float) -> DemoMotion:
    """The demonstrated hover -> grasp motion, and where `net` sees the object in the
    demonstration's hover frame (the servo's target)."""
    X_WHover = RigidTransform(demo.X_WHover)
    X_WGrasp = RigidTransform(demo.X_WGrasp)
    reference = analyse(net, demo.hover_rgb)
    return DemoMotion(
        X_HoverGrasp=X_WHover.inverse().multiply(X_WGrasp).GetAsMatrix4(),
        grasp_width=demo.gripper_width,
        grasp_force=demo.gripper_force,
        open_width=open_width,
        target_uv=tuple(float(x) for x in reference.peak_uv),
        target_angle=reference.angle,
    )
