"""`graspdiagram demo --method single-demo`: demonstrate, store, train, grasp the moved object,
all in one single-demo diagram (single_demo/diagram.py) simulated for the whole run.

The demonstration goes into the object store; earlier demonstrations of other objects (same
arm) give the Reptile initialisation and extra negatives. The trained weights are written as
safetensors beside the store and referenced from the demonstration.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

import numpy as np
from pydrake.geometry import StartMeshcat

from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.grasp_net import GraspNet
from graspdiagram.learning.grasp_train import TrainConfig, TrainingJob
from graspdiagram.learning.grasp_weights import load_grasp_net, save_grasp_net
from graspdiagram.scenario import ObjectPlacement, Pose, Workspace, scenario_from
from graspdiagram.single_demo.diagram import build_single_demo_diagram
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.harness.rehearsal import build_process_rehearsal
from graspdiagram.harness.single_demo_runner import SingleDemoRunner
from graspdiagram.harness.teleop import record_demonstration_interactive
from graspdiagram.single_demo.trainer import Trainer, meta_init_in_child
from graspdiagram.station.objects import object_info
from graspdiagram.store import ObjectStore

# Where attempts put the object: the area the wrist camera sees from the start pose.
ATTEMPT_AREA = Workspace(x=[0.40, 0.58], y=[-0.11, 0.11], yaw_deg=[-90.0, 90.0])


def weights_dir(store: ObjectStore) -> Path:
    return store.path.parent / f"{store.path.stem}_weights"


def weights_path(store: ObjectStore, demo_id: int) -> Path:
    return weights_dir(store) / f"demo_{demo_id}.safetensors"


def _meta_init_path(store: ObjectStore, arm: str) -> Path:
    return weights_dir(store) / f"reptile_init_{arm}.safetensors"


def load_meta_init(store: ObjectStore, arm: str, demos) -> dict | None:
    """The cached Reptile initialisation, if it was learned on exactly these demonstrations."""
    path = _meta_init_path(store, arm)
    if not path.is_file():
        return None
    net, info = load_grasp_net(path)
    return net.state_dict() if sorted(info.get("demo_ids", [])) == sorted(d.id for d in demos) else None


def save_meta_init(store: ObjectStore, arm: str, state: dict, demos) -> Path:
    net = GraspNet()
    net.load_state_dict(state)
    return save_grasp_net(_meta_init_path(store, arm), net, {"demo_ids": sorted(d.id for d in demos)})


def run_single_demo_session(args, say: Callable[[str], None] = print) -> dict:
    """Demonstrate, train, grasp; progress lines go to `say`; returns the JSON report."""
    meshcat = None
    if not args.headless:
        meshcat = StartMeshcat()
        say(f"meshcat: {meshcat.web_url()}")
    rng = np.random.default_rng(args.seed)
    model = args.object
    name = object_info(model).name
    demo_pose = Pose([0.49, 0.0, 0.0], [0.0, 0.0, float(rng.uniform(-30, 30))])
    # The scenario file (or the default) says arm, table, plant, cameras, simulator, viewer.
    base = scenario_from(args.scenario, args.arm)
    scenario = dataclasses.replace(base, objects=[ObjectPlacement(model, pose=demo_pose)])
    config = SingleDemoConfig(train=TrainConfig(iterations=args.iterations))
    with ObjectStore(args.store) as store:
        earlier = [d for d in store.list_demonstrations(arm=scenario.arm) if d.object_name != name]
        meta_init = load_meta_init(store, scenario.arm, earlier) if earlier else None
    # ONE diagram for the whole run: demonstrate, train in the background, attempt after attempt.
    trainer = Trainer(config, earlier=earlier, seed=args.seed, meta_init=meta_init)
    if args.hardware:
        # the hardware station on the scenario's bus; the object moved and judged over the world
        # channel of graspdiagram hwsim running beside it (a real arm has no world channel)
        rehearsal = build_process_rehearsal(scenario, model, trainer, config, meshcat)
        built, runner = rehearsal.built, rehearsal.runner(scenario, watched=meshcat is not None)
        say(f"   hardware station on {scenario.hardware.lcm_url or 'the default LCM bus'}: waiting for the arm and hwsim's world")
        runner.start()
        runner.place(model, demo_pose.to_rigid_transform())
    else:
        built = build_single_demo_diagram(scenario, trainer, config, meshcat=meshcat)
        runner = SingleDemoRunner(built, scenario, watched=meshcat is not None)
    say(f"1/3 demonstrating '{name}' with the {scenario.arm} ({args.operator} operator)")
    if args.operator == "meshcat":
        if meshcat is None:
            raise GraspDiagramError("the meshcat operator needs meshcat", "drop --headless")
        # The meshcat operator records in its own interactive diagram; the run's diagram learns it.
        demo = record_demonstration_interactive(scenario, name, meshcat, config.grasp_force)
        runner.learn(demo)
    else:
        demo = runner.demonstrate(model, camera_height=config.hover_camera_height, grasp_force=config.grasp_force)
    with ObjectStore(args.store) as store:
        demo.id = store.add_demonstration(demo)
    say(f"   stored demonstration {demo.id} in {args.store}")
    say(f"2/3 training the grasp network ({len(earlier)} earlier demonstrations of other objects"
        + (", cached Reptile initialisation" if meta_init is not None else "") + ") while the diagram runs")
    info = {**runner.wait_trained(progress=True), "demo_id": demo.id}  # raises if the net is turned down
    with ObjectStore(args.store) as store:
        path = save_grasp_net(weights_path(store, demo.id), runner.status.model.net, {"demo_id": demo.id, "training": info})
        store.set_demonstration_weights(demo.id, str(path))
        all_demos = store.list_demonstrations(arm=scenario.arm)
    say(f"   {info['iterations']} iterations in {info['train_seconds']:.1f} s, validation accuracy "
        f"{100 * (info['val_accuracy'] or 0):.1f}%; weights {path}")
    say(f"3/3 grasping '{name}' after moving it ({args.attempts} attempts)")
    # Meanwhile, learn the Reptile initialisation the next object will start from.
    meta_job = TrainingJob(lambda on_progress: meta_init_in_child(all_demos, config, args.seed)).start()
    attempts = []
    for k in range(args.attempts):
        pose = Pose([float(rng.uniform(*ATTEMPT_AREA.x)), float(rng.uniform(*ATTEMPT_AREA.y)), 0.0],
                    [0.0, 0.0, demo_pose.rpy_deg[2] + float(rng.uniform(*ATTEMPT_AREA.yaw_deg))])
        row = runner.attempt(model, pose.to_rigid_transform()).as_dict()
        attempts.append({"pose": dataclasses.asdict(pose), **row})
        verdict = "grasped" if row["success"] else f"failed: {row['reason']}"
        say(f"   attempt {k + 1}: object at ({pose.xyz[0]:.2f}, {pose.xyz[1]:.2f}) turned "
            f"{pose.rpy_deg[2] - demo_pose.rpy_deg[2]:+.0f} deg -> {verdict}")
    successes = sum(a["success"] for a in attempts)
    say(f"{successes}/{len(attempts)} grasps succeeded")
    next_init = meta_job.wait()
    if next_init is not None:
        with ObjectStore(args.store) as store:
            save_meta_init(store, scenario.arm, next_init, all_demos)
    return {"arm": scenario.arm, "object": name, "demo_id": demo.id, "training": info,
            "weights": str(path), "attempts": attempts, "successes": successes}
