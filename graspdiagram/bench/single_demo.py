"""`graspdiagram bench single-demo`: one demonstration per object, then randomized grasps.

The objects and seeds come from the chosen set (SETS, docs/evaluation.md): dev for choosing
settings, eval to report.

Objects are demonstrated in order; each later object trains from a Reptile initialisation
meta-learned on the earlier ones (half the iterations), as in the paper. Trials place the
object anywhere in the area the wrist camera sees from the start pose, turned by up to ±90°
from its demonstrated pose, and start the arm at the demonstrated hover height above the
area's centre.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch
from tqdm import tqdm

from graspdiagram.bench.common import machine_info, median
from graspdiagram.bench.sets import Chosen, grasp_sets
from graspdiagram.learning.grasp_train import TrainConfig
from graspdiagram.perception.grasp_net_system import analyse
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, Workspace
from graspdiagram.single_demo import SingleDemoConfig, attempt_grasp, record_demonstration, train_for_demonstration

GRASP_SETS = grasp_sets("single-demo")
SETS = tuple(s.set for s in GRASP_SETS.values())
# What the wrist camera sees from the start pose (0.35 m up) with a margin: the trial area.
TRIAL_AREA = Workspace(x=[0.40, 0.58], y=[-0.11, 0.11], yaw_deg=[-90.0, 90.0])
DEMO_POSE = Pose([0.49, 0.0, 0.0], [0.0, 0.0, 0.0])


def frame_forward_ms(net, frame: np.ndarray, repeats: int = 50) -> float:
    """Median network time for one full 640x480 frame (after a warm-up)."""
    for _ in range(5):
        analyse(net, frame)
    return float(np.median([analyse(net, frame).forward_ms for _ in range(repeats)]))


def bench_single_demo(base: Scenario, trials: int, chosen: Chosen, iterations: int = 2000,
                      progress: bool = True) -> dict:
    """Object k trains with seed chosen.seeds[k]; the trial placements draw from chosen.seeds[0].
    `base` gives the arm, table and Drake configs; its objects are replaced."""
    arm = base.arm
    objects, seed = list(chosen.objects), chosen.seeds.start
    torch.set_num_threads(2)
    config = SingleDemoConfig(train=TrainConfig(iterations=iterations))
    rng = np.random.default_rng(seed)
    trained, demos, per_object = {}, [], []
    for k, name in enumerate(tqdm(objects, desc=f"{arm}: demonstrate + train", disable=not progress)):
        scenario = dataclasses.replace(base, objects=[ObjectPlacement(name, pose=DEMO_POSE)])
        demo = record_demonstration(scenario, name, config)
        net, result, info = train_for_demonstration(demo, demos, config, seed=chosen.seeds[k])
        demos.append(demo)
        trained[name] = (net, demo)
        info["frame_ms"] = frame_forward_ms(net, demo.hover_rgb)
        info["history"] = result.history
        per_object.append(info)
    rows = []
    for i in tqdm(range(trials), desc=f"{arm}: grasp trials", disable=not progress):
        name = objects[i % len(objects)]
        net, demo = trained[name]
        x, y = rng.uniform(*TRIAL_AREA.x), rng.uniform(*TRIAL_AREA.y)
        turn = rng.uniform(*TRIAL_AREA.yaw_deg)
        pose = Pose([x, y, 0.0], [0.0, 0.0, DEMO_POSE.rpy_deg[2] + turn])
        scenario = dataclasses.replace(base, objects=[ObjectPlacement(name, pose=pose)], placement=RandomPlacement(workspace=TRIAL_AREA))
        start = time.perf_counter()
        attempt = attempt_grasp(scenario, name, net, demo, config)
        row = {"trial": i, "object": name, "x": x, "y": y, "turn_deg": turn, **attempt.as_dict(),
               "frame_ms_median": median(attempt.frame_ms), "wall_seconds": time.perf_counter() - start}
        rows.append(row)
    successes = sum(r["success"] for r in rows)
    failures = {}
    for r in rows:
        if not r["success"]:
            failures[r["reason"]] = failures.get(r["reason"], 0) + 1
    return {
        "set": chosen.set.as_json(),
        "arm": arm,
        "machine": machine_info(),
        "seed": seed,
        "objects": objects,
        "trials": trials,
        "successes": successes,
        "success_rate": successes / max(trials, 1),
        "train_seconds_median": median(o["train_seconds"] for o in per_object),
        "train_seconds_median_reptile": median(o["train_seconds"] for o in per_object if o["init"] == "reptile"),
        # What a user waits for when the Reptile initialisation is learned right before training
        # (the demo learns it in the background between objects instead).
        "train_seconds_median_with_meta_init": median(o["train_seconds"] + o["reptile_seconds"] for o in per_object),
        "frame_ms_median": median(o["frame_ms"] for o in per_object),
        "frame_ms_median_in_loop": median(r["frame_ms_median"] for r in rows),
        "failures": failures,
        "training": per_object,
        "trial_area": dataclasses.asdict(TRIAL_AREA),
        "rows": rows,
    }
