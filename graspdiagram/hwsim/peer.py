"""HwSim: the Diagram of the hardware-simulating peer for one scenario.

JointStation (plant, gripper, cameras rendered in a worker thread) + the arm's driver side (panda or gen3) + the gripper's
+ the camera publishers + FaultInjection, on the scenario's LCM bus and channels. It publishes
status and frames and takes commands only through LCM: no ground truth reaches the station (the
objects' poses go out on the world channel, for a rehearsal's judge alone; in one process the
judge reads `station`; the world channel also moves objects: hwsim/world.py).
"""

from __future__ import annotations

import copy
import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from drake import lcmt_viewer_draw
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem

from graspdiagram.hwsim.cameras import add_camera_publishers
from graspdiagram.hwsim.gen3 import add_gen3_robot
from graspdiagram.hwsim.gripper import add_wsg_gripper_robot
from graspdiagram.hwsim.injection import FaultInjection
from graspdiagram.hwsim.joint_station import JointStation
from graspdiagram.hwsim.panda import add_panda_robot
from graspdiagram.hwsim.world import WORLD_STATE_CHANNEL, WORLD_STATE_PERIOD_S, WorldServer, WorldStateSender
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports
from graspdiagram.station.hardware.bus import channels_for, make_lcm
from graspdiagram.station.hardware.clock import Clock, clock_for

ARM_ROBOTS = {"panda": add_panda_robot, "gen3": add_gen3_robot}
ASYNC_DELAY_FRACTION = 0.8  # of a camera's frame period


def with_async_cameras(scenario: Scenario) -> Scenario:
    """The scenario with every camera rendering beside the physics (Drake's RgbdSensorAsync):
    a camera without an output_delay gets 80% of its frame period (a real camera's frames
    arrive late too), the time its render may take before the simulation waits for it.
    Rendered in line, each frame would stall the status stream for the render's length
    (35-75 ms here), past the station's 50 ms status limit."""
    cameras = {}
    for name, config in scenario.cameras.items():
        config = copy.copy(config)
        if config.output_delay <= 0:
            config.output_delay = ASYNC_DELAY_FRACTION / config.fps
        cameras[name] = config
    return dataclasses.replace(scenario, cameras=cameras)


class HwSim(Diagram):
    """The peer. `lcm`: the bus (default: scenario.hardware's); `clock`: what stamps its status
    and expires commands (default: the scenario's, clock_for(scenario.hardware)). `station` is
    the simulated station inside (for a test's ground truth), `injection` switches faults on
    (see inject)."""

    def __init__(self, scenario: Scenario, lcm=None, meshcat=None, clock: Clock | None = None):
        super().__init__()
        scenario = with_async_cameras(scenario)
        config = scenario.hardware
        self.scenario = scenario
        self.clock = clock = clock if clock is not None else clock_for(config)
        self.lcm = lcm if lcm is not None else make_lcm(config)
        self.channels = channels = channels_for(scenario.arm, config)
        builder = DiagramBuilder()
        builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(self.lcm))
        self.station = station = builder.AddNamedSystem("station", JointStation(scenario, meshcat=meshcat,
                                                                                 body_poses=True))
        self.injection = injection = builder.AddNamedSystem("fault_injection", FaultInjection())
        period = station.plant.time_step()
        self.driver = ARM_ROBOTS[scenario.arm](builder, self.lcm, station, injection, channels.arm_command,
                                               channels.arm_status, config.command_expiry, period, clock)
        add_wsg_gripper_robot(builder, self.lcm, station, station.arm.max_width, channels.gripper_command,
                              channels.gripper_status, clock)
        add_camera_publishers(builder, self.lcm, station, channels)
        # The simulated world's truth, for a rehearsal's judge in another process (never for the
        # station): on the world channel (hwsim/world.py)
        world = builder.AddNamedSystem("world_state", WorldStateSender(
            {name: int(station.object_body(name).index()) for name in station.objects}))
        builder.Connect(station.GetOutputPort(ports.BODY_POSES), world.get_input_port())
        publisher = builder.AddNamedSystem("world_state_publisher", LcmPublisherSystem.Make(
            WORLD_STATE_CHANNEL, lcmt_viewer_draw, self.lcm, publish_period=WORLD_STATE_PERIOD_S))
        builder.Connect(world.get_output_port(), publisher.get_input_port())
        self.world_server = WorldServer(self.lcm, station)
        builder.BuildInto(self)
        self.set_name(f"hwsim_{scenario.arm}")

    def inject(self, root_context, **changes) -> None:
        """Switches faults on or off (see graspdiagram.hwsim.injection.Injection)."""
        self.injection.inject(self.injection.GetMyMutableContextFromRoot(root_context), **changes)
