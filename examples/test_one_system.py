"""Test one LeafSystem alone with fixed input ports: the motion system, told to observe, says
where it sends the gripper; told to grasp with no plan, it refuses with the reason.

    python examples/test_one_system.py
"""

from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from graspdiagram.imitation.messages import Motion, MotionCommand
from graspdiagram.imitation.motion import motion_system_for
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports

motion = motion_system_for(Scenario(arm="gen3"))
simulator = Simulator(motion)
context = simulator.get_mutable_context()
# Fixed inputs stand in for the station: the arm at some pose, the gripper open and still.
motion.GetInputPort(ports.EE_POSE).FixValue(context, RigidTransform([0.4, 0.0, 0.4]))
motion.GetInputPort(ports.GRIPPER_STATE).FixValue(context, [0.085, 0.0, 0.0])
motion.GetInputPort("motion_command").FixValue(context, MotionCommand(Motion.OBSERVE, sequence=1))
simulator.AdvanceTo(0.1)
target = motion.GetOutputPort(ports.EE_POSE_COMMAND).Eval(context)
status = motion.GetOutputPort("motion_status").Eval(context)
print("observe: gripper goes to", target.translation().round(3), "| status:", status.phase, "done:", status.done)
assert status.phase == "observe" and not status.done  # the fixed pose never reaches it

motion.GetInputPort("motion_command").FixValue(context, MotionCommand(Motion.GRASP, sequence=2))
simulator.AdvanceTo(0.2)
status = motion.GetOutputPort("motion_status").Eval(context)
print("grasp without a plan:", status.done, status.ok, status.reason)
assert status.done and not status.ok
