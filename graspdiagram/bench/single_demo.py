"""`graspdiagram bench single-demo`: one demonstration per object, then randomized grasps.

The objects and seeds come from the chosen set (SETS, docs/evaluation.md): dev for choosing
settings, eval to report.

Objects are demonstrated in order; each later object trains from a Reptile initialisation
meta-learned on the earlier ones (half the iterations), as in the paper. Trials place the
object anywhere in the area the wrist camera sees from the start pose, turned by up to ±90°
from its demonstrated pose, and start the arm at the demonstrated hover height above the
area's centre. Each object is one job (graspdiagram.scaleout) running ONE single-demo diagram
(graspdiagram.single_demo.diagram): the operator demonstrates, the network trains in the
background and is swapped in while the diagram runs, then the object's trials run one after
another, the object moved between them and each judged by the diagram's monitor. The earlier
objects' demonstrations (for the Reptile initialisation and the negatives) are recorded first,
one job each. The trial placements are drawn here, in trial order, so no result depends on which
worker ran it.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
import torch

from graspdiagram.bench.common import grip_errors, grip_summary, median
from graspdiagram.bench.sets import Chosen, grasp_sets
from graspdiagram.hwsim.process import hwsim_process, rehearsal_scenario
from graspdiagram.learning.grasp_train import TrainConfig
from graspdiagram.learning.reptile import ReptileConfig
from graspdiagram.perception.grasp_net_system import analyse
from graspdiagram.scaleout import IN_PROCESS, Job, Pool, Resources, in_process
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, Workspace
from graspdiagram.single_demo.diagram import build_single_demo_diagram
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.harness.rehearsal import build_process_rehearsal, build_rehearsal
from graspdiagram.harness.single_demo_runner import SingleDemoRunner, record_demonstration
from graspdiagram.single_demo.trainer import Trainer
from graspdiagram.station.objects import object_info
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
    """A job: the scripted demonstration of `name` at the demonstration pose (recorded only)."""
    base, config = shared
    return record_demonstration(dataclasses.replace(base, objects=[ObjectPlacement(name, pose=DEMO_POSE)]),
                                object_info(name).name, config)


def object_trials(shared: tuple[Scenario, SingleDemoConfig, list[Demonstration], bool], k: int, name: str,
                  seed: int, trials: list) -> dict:
    """A job: object k in one diagram: demonstrated, trained (Reptile-initialised from the
    demonstrations before it) while the diagram runs, then `trials` [(i, x, y, turn)]: its
    training record and one row per trial. Rehearsed: the hardware diagram against hwsim."""
    base, config, demos, station = shared
    scenario = dataclasses.replace(base, objects=[ObjectPlacement(name, pose=DEMO_POSE)],
                                   placement=RandomPlacement(workspace=TRIAL_AREA))
    trainer = Trainer(config, earlier=demos[:k], seed=seed)
    if station is BenchStation.HWSIM_PROCESS:
        with hwsim_process(rehearsal_scenario(scenario)) as child:
            rehearsal = build_process_rehearsal(scenario, object_info(name).name, trainer, config)
            done = _run_object(rehearsal.runner(scenario), name, config, trials)
        # how well hwsim kept real time beside the diagram; how evenly the diagram commanded the arm
        station = rehearsal.built.station
        return {**done, "hwsim": child.report, "control": station.command_gaps.summary(),
                "faults": station.faults.summary()}
    if station is BenchStation.REHEARSAL:
        return _run_object(build_rehearsal(scenario, object_info(name).name, trainer, config).runner(scenario), name,
                           config, trials)
    runner = SingleDemoRunner(build_single_demo_diagram(scenario, trainer, config), scenario)
    return _run_object(runner, name, config, trials)


def _run_object(runner: SingleDemoRunner, model: str, config: SingleDemoConfig, trials: list) -> dict:
    """The object's demonstration, training and trials (`model`: a shipped object's name or a
    model file; its card's name is the instance's)."""
    name = object_info(model).name
    runner.demonstrate(name, camera_height=config.hover_camera_height, grasp_force=config.grasp_force)
    info = runner.wait_trained()
    info["frame_ms"] = frame_forward_ms(runner.status.model.net, runner.status.demonstration.hover_rgb)
    rows = []
    for i, x, y, turn in trials:
        pose = Pose([x, y, 0.0], [0.0, 0.0, DEMO_POSE.rpy_deg[2] + turn])
        attempt = runner.attempt(name, pose.to_rigid_transform())
        judged = attempt.as_dict()
        rows.append({"trial": i, "object": name, "x": x, "y": y, "turn_deg": turn, **judged, **grip_errors(judged),
                     "frame_ms_median": median(attempt.robot.frame_ms)})
    return {"training": info, "rows": rows}


def _control(per_object: list[dict]) -> dict:
    """The objects' command publish gaps (station/hardware/publish_gaps.py): each one's, and
    the worst p99 and max over them."""
    p99 = [c["publish_gap_ms_p99"] for c in per_object if c["publish_gap_ms_p99"] is not None]
    worst = [c["publish_gap_ms_max"] for c in per_object if c["publish_gap_ms_max"] is not None]
    return {"per_object": per_object, "publish_gap_ms_p99_worst": max(p99, default=None),
            "publish_gap_ms_max": max(worst, default=None)}


class BenchStation(enum.Enum):
    """Which station each object's diagram runs on."""

    SIMULATED = "simulated"
    REHEARSAL = "hardware station against hwsim over memq (rehearsal, one process)"
    HWSIM_PROCESS = "hardware station against hwsim in another process over LCM"


def bench_config(iterations: int = 2000, pool: Pool | None = None) -> SingleDemoConfig:
    """What bench single-demo runs with: `iterations` from scratch (half after a Reptile
    initialisation); on Ray each job trains with its task's CPUs as torch threads."""
    train, reptile = TrainConfig(iterations=iterations), ReptileConfig()
    if pool is not None and pool.kind != IN_PROCESS:
        threads = Resources().threads
        train, reptile = dataclasses.replace(train, threads=threads), dataclasses.replace(reptile, threads=threads)
    return SingleDemoConfig(train=train, reptile=reptile)


def bench_single_demo(base: Scenario, trials: int, chosen: Chosen, config: SingleDemoConfig | None = None,
                      progress: bool = True, pool: Pool | None = None,
                      station: BenchStation = BenchStation.SIMULATED) -> dict:
    """Object k trains with seed chosen.seeds[k]; the trial placements draw from chosen.seeds[0].
    `base` gives the arm, table and Drake configs; its objects are replaced. `config`: the
    training's and the servo's (default: bench_config's for `pool`). The demonstrations and the
    objects' diagrams are `pool`'s jobs (default: in-process). `station`: each object's diagram runs
    on the simulated station, or on the hardware station against hwsim over an in-process bus
    (memq) or in another process on the scenario's bus (the demonstrations for the other
    objects' training stay simulated)."""
    pool = pool or in_process()
    arm = base.arm
    objects, seed = list(chosen.objects), chosen.seeds.start
    torch.set_num_threads(2)
    config = config or bench_config(pool=pool)
    demos = pool.map(demonstrate, [Job(f"demo-{k:03d}", (name,)) for k, name in enumerate(objects)],
                     shared=(base, config), desc=f"{arm}: demonstrate", progress=progress)
    rng = np.random.default_rng(seed)
    trials_of = {name: [] for name in objects}
    for i in range(trials):
        x, y = rng.uniform(*TRIAL_AREA.x), rng.uniform(*TRIAL_AREA.y)
        turn = rng.uniform(*TRIAL_AREA.yaw_deg)
        trials_of[objects[i % len(objects)]].append((i, float(x), float(y), float(turn)))
    jobs = [Job(f"object-{k:03d}", (k, name, chosen.seeds[k], trials_of[name]), size=1 + len(trials_of[name]))
            for k, name in enumerate(objects)]
    done = pool.map(object_trials, jobs, shared=(base, config, demos, station), journal="objects",
                    journal_extra={"torch_threads": config.train.threads, "station": station.name},
                    desc=f"{arm}: train + grasp trials",
                    unit="step", progress=progress)
    per_object = [d["training"] for d in done]
    rows = sorted((row for d in done for row in d["rows"]), key=lambda r: r["trial"])
    successes = sum(r["success"] for r in rows)
    failures = {}
    for r in rows:
        if not r["success"]:
            failures[r["reason"]] = failures.get(r["reason"], 0) + 1
    return {
        "set": chosen.set.as_json(),
        "arm": arm,
        "station": station.value,
        "seed": seed,
        "objects": objects,
        "trials": trials,
        "successes": successes,
        "success_rate": successes / max(trials, 1),
        **grip_summary(rows),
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
        **({"hwsim": [d["hwsim"] for d in done], "control": _control([d["control"] for d in done]),
            "faults": {cause: sum(d["faults"][cause] for d in done) for cause in ("diagram", "peer")},
            "relaxed_limits": base.hardware.rehearsal_age_floor > 0}
           if station is BenchStation.HWSIM_PROCESS else {}),
        **pool.describe(),
    }
