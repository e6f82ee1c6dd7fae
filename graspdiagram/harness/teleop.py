"""A human demonstrates in meshcat: pose sliders (or keys) drive the gripper, buttons record.

Keys (meshcat's window must have focus): A/D, S/W, Q/E move x, y, z; J/L turn about the
vertical; O/U open/close the gripper; H records the hover frame, G the grasp, F finishes.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.visualization import MeshcatPoseSliders

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.placement import model_of_instance
from graspdiagram.station.simulator import make_simulator
from graspdiagram.values import Demonstration

HOVER_BUTTON = "Record hover frame (H)"
GRASP_BUTTON = "Record grasp (G)"
FINISH_BUTTON = "Finish demonstration (F)"
GRIPPER_SLIDER = "gripper width (m)"


class MeshcatGripperSlider(LeafSystem):
    """A meshcat slider (and O/U keys) -> gripper_command [width, force]."""

    def __init__(self, meshcat, max_width: float, force: float):
        super().__init__()
        self._meshcat, self._force = meshcat, force
        meshcat.AddSlider(GRIPPER_SLIDER, 0.0, max_width, 0.002, max_width, decrement_keycode="KeyU", increment_keycode="KeyO")
        self.DeclareVectorOutputPort(ports.GRIPPER_COMMAND, 2, self._calc)

    def _calc(self, context, output: BasicVector):
        output.SetFromVector([self._meshcat.GetSliderValue(GRIPPER_SLIDER), self._force])


def record_demonstration_interactive(
    scenario: Scenario, instance: str, meshcat, force: float = 40.0, timeout: float | None = None,
    poll: float = 0.05, on_poll=None,
) -> Demonstration:
    """Runs the station in real time until the user has recorded a hover frame and a grasp
    and pressed Finish. `timeout` (wall seconds) ends an abandoned session with an error.
    `on_poll(sim_time)` runs on the main thread every poll (meshcat accepts calls only there),
    e.g. to play back recorded input."""
    station = make_station(scenario, meshcat=meshcat)
    probe = station.CreateDefaultContext()
    X_WG0 = station.GetOutputPort(ports.EE_POSE).Eval(probe)
    builder = DiagramBuilder()
    builder.AddSystem(station)
    rpy_lo = np.array([np.pi - 1e-3, -1e-3, -np.pi])
    rpy_hi = np.array([np.pi + 1e-3, 1e-3, np.pi])
    sliders = builder.AddSystem(MeshcatPoseSliders(
        meshcat, X_WG0,
        lower_limit=np.concatenate([rpy_lo, [0.25, -0.35, 0.01]]),
        upper_limit=np.concatenate([rpy_hi, [0.75, 0.35, 0.6]]),
        step=[0.01, 0.01, 0.02, 0.005, 0.005, 0.005],
        decrement_keycodes=["", "", "KeyJ", "KeyA", "KeyS", "KeyQ"],
        increment_keycodes=["", "", "KeyL", "KeyD", "KeyW", "KeyE"],
        visible=[False, False, True, True, True, True],
    ))
    gripper = builder.AddSystem(MeshcatGripperSlider(meshcat, station.arm.max_width, force))
    builder.Connect(sliders.get_output_port(), station.GetInputPort(ports.EE_POSE_COMMAND))
    builder.Connect(gripper.get_output_port(), station.GetInputPort(ports.GRIPPER_COMMAND))
    for name, key in ((HOVER_BUTTON, "KeyH"), (GRASP_BUTTON, "KeyG"), (FINISH_BUTTON, "KeyF")):
        meshcat.AddButton(name, key)
    simulator = make_simulator(builder.Build(), scenario, watched=True)
    context = station.GetMyContextFromRoot(simulator.get_context())
    clicks = {name: meshcat.GetButtonClicks(name) for name in (HOVER_BUTTON, GRASP_BUTTON, FINISH_BUTTON)}
    frame = X_WHover = X_WGrasp = None
    width = 0.0
    print(f"demonstrate in meshcat ({meshcat.web_url()}): frame '{instance}' from above and press "
          f"'{HOVER_BUTTON}', move down to grasp it and press '{GRASP_BUTTON}', then '{FINISH_BUTTON}'.", flush=True)
    start = time.monotonic()
    try:
        while True:
            simulator.AdvanceTo(simulator.get_context().get_time() + poll)
            if on_poll is not None:
                on_poll(simulator.get_context().get_time())
            if timeout is not None and time.monotonic() - start > timeout:
                raise GraspDiagramError(
                    f"the interactive demonstration was not finished within {timeout:.0f} s",
                    "record the hover frame and the grasp, then press Finish (or use --operator scripted)",
                )
            if _clicked(meshcat, HOVER_BUTTON, clicks):
                frame = station.GetOutputPort(ports.COLOR_IMAGE).Eval(context).data[:, :, :3].copy()
                X_WHover = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
                print("hover frame recorded", flush=True)
            if _clicked(meshcat, GRASP_BUTTON, clicks):
                X_WGrasp = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
                width = float(meshcat.GetSliderValue(GRIPPER_SLIDER))
                print("grasp recorded", flush=True)
            if _clicked(meshcat, FINISH_BUTTON, clicks):
                if frame is not None and X_WGrasp is not None:
                    break
                print("record the hover frame and the grasp first", flush=True)
    finally:
        for name in (HOVER_BUTTON, GRASP_BUTTON, FINISH_BUTTON):
            meshcat.DeleteButton(name)
        meshcat.DeleteSlider(GRIPPER_SLIDER)
        sliders.Delete()
    model = model_of_instance(scenario, instance)
    return Demonstration(
        object_name=model, arm=scenario.arm, X_WHover=X_WHover.GetAsMatrix4(), X_WGrasp=X_WGrasp.GetAsMatrix4(),
        # Replays close with force (width 0), as the demonstrator's gripper did on the object.
        gripper_width=0.0, gripper_force=force, hover_rgb=frame,
        recorded_at=time.time(), extra={"operator": "meshcat", "instance": instance, "slider_width": width},
    )


def _clicked(meshcat, name: str, clicks: dict) -> bool:
    count = meshcat.GetButtonClicks(name)
    if count > clicks[name]:
        clicks[name] = count
        return True
    return False
