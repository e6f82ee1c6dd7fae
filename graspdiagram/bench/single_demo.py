"""`graspdiagram bench single-demo`: one demonstration per object, then randomized grasps.

The objects and seeds come from the chosen set (SETS, docs/evaluation.md): dev for choosing
settings, eval to report.

Objects are demonstrated in order; each later object trains from a Reptile initialisation
meta-learned on the earlier ones (half the iterations), as in the paper. Trials place the
object anywhere in the area the wrist camera sees from the start pose, turned by up to ±90°
from its demonstrated pose, and start the arm at the demonstrated hover height above the
area's centre. Each demonstration, training and trial is one job (graspdiagram.scaleout); the
trial placements are drawn here, in trial order, so no result depends on which worker ran it.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch
from safetensors.torch import load as load_safetensors
from safetensors.torch import save as save_safetensors

from graspdiagram.bench.common import machine_info, median
from graspdiagram.bench.sets import Chosen, grasp_sets
from graspdiagram.learning.grasp_net import GraspNet
from graspdiagram.learning.grasp_train import TrainConfig
from graspdiagram.learning.reptile import ReptileConfig
from graspdiagram.perception.grasp_net_system import analyse
from graspdiagram.scaleout import IN_PROCESS, Job, Pool, Resources, in_process
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, Workspace
from graspdiagram.single_demo import SingleDemoConfig, attempt_grasp, record_demonstration, train_for_demonstration
from graspdiagram.values import Demonstration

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


def demonstrate(shared: tuple[Scenario, SingleDemoConfig], name: str) -> Demonstration:
    """A job: the scripted demonstration of `name` at the demonstration pose."""
    base, config = shared
    return record_demonstration(dataclasses.replace(base, objects=[ObjectPlacement(name, pose=DEMO_POSE)]), name, config)


def train_object(shared: tuple[list[Demonstration], SingleDemoConfig], k: int, seed: int) -> tuple[bytes, dict]:
    """A job: the network of object k, Reptile-initialised from the demonstrations before it;
    (its weights as safetensors bytes, its training record)."""
    demos, config = shared
    net, result, info = train_for_demonstration(demos[k], demos[:k], config, seed=seed)
    info["frame_ms"] = frame_forward_ms(net, demos[k].hover_rgb)
    info["history"] = result.history
    return save_safetensors({key: t.contiguous() for key, t in net.state_dict().items()}), info


def grasp_trial(shared: tuple[Scenario, SingleDemoConfig, dict], i: int, name: str, x: float, y: float,
                turn: float) -> dict:
    """A job: trial i, `name` placed at (x, y) turned by `turn` degrees; its row."""
    base, config, trained = shared
    weights, demo = trained[name]
    net = GraspNet(config.net)
    net.load_state_dict(load_safetensors(weights))
    net.eval()
    pose = Pose([x, y, 0.0], [0.0, 0.0, DEMO_POSE.rpy_deg[2] + turn])
    scenario = dataclasses.replace(base, objects=[ObjectPlacement(name, pose=pose)], placement=RandomPlacement(workspace=TRIAL_AREA))
    start = time.perf_counter()
    attempt = attempt_grasp(scenario, name, net, demo, config)
    return {"trial": i, "object": name, "x": x, "y": y, "turn_deg": turn, **attempt.as_dict(),
            "frame_ms_median": median(attempt.frame_ms), "wall_seconds": time.perf_counter() - start}


def bench_single_demo(base: Scenario, trials: int, chosen: Chosen, iterations: int = 2000,
                      progress: bool = True, pool: Pool | None = None) -> dict:
    """Object k trains with seed chosen.seeds[k]; the trial placements draw from chosen.seeds[0].
    `base` gives the arm, table and Drake configs; its objects are replaced. The
    demonstrations, the trainings and the trials are `pool`'s jobs (default: in-process);
    on Ray each job trains with its task's CPUs as torch threads."""
    pool = pool or in_process()
    arm = base.arm
    objects, seed = list(chosen.objects), chosen.seeds.start
    torch.set_num_threads(2)
    train, reptile = TrainConfig(iterations=iterations), ReptileConfig()
    if pool.kind != IN_PROCESS:
        threads = Resources().threads
        train, reptile = dataclasses.replace(train, threads=threads), dataclasses.replace(reptile, threads=threads)
    config = SingleDemoConfig(train=train, reptile=reptile)
    demos = pool.map(demonstrate, [Job(f"demo-{k:03d}", (name,)) for k, name in enumerate(objects)],
                     shared=(base, config), desc=f"{arm}: demonstrate", progress=progress)
    trainings = pool.map(train_object, [Job(f"train-{k:03d}", (k, chosen.seeds[k])) for k in range(len(objects))],
                         shared=(demos, config), desc=f"{arm}: train", progress=progress)
    per_object = [info for _, info in trainings]
    trained = {name: (weights, demo) for name, (weights, _), demo in zip(objects, trainings, demos)}
    rng = np.random.default_rng(seed)
    jobs = []
    for i in range(trials):
        x, y = rng.uniform(*TRIAL_AREA.x), rng.uniform(*TRIAL_AREA.y)
        turn = rng.uniform(*TRIAL_AREA.yaw_deg)
        jobs.append(Job(f"trial-{i:05d}", (i, objects[i % len(objects)], float(x), float(y), float(turn))))
    rows = pool.map(grasp_trial, jobs, shared=(base, config, trained), journal="trials",
                    journal_extra={"torch_threads": config.train.threads}, desc=f"{arm}: grasp trials", progress=progress)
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
        **pool.describe(),
    }
