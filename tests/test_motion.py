"""The motion system: command sequencing and status with fixed input ports (an ideal arm that is
wherever it was told to be, or one that never moves), and one short simulated pick per arm."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from graspdiagram.imitation.grasp_transfer import GraspPlan
from graspdiagram.imitation.messages import Motion, MotionCommand, MotionStatus
from graspdiagram.imitation.motion import MotionConfig, MotionSystem, motion_system_for
from graspdiagram.scenario import ObjectPlacement, Pose, RandomPlacement, Scenario, Workspace, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.factory import make_station
from graspdiagram.station.objects import object_info
from graspdiagram.station.simulator import make_simulator

HOME = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.45, 0.0, 0.30])  # the arms' home
OBJECT_WIDTH = 0.04  # what the fingers stop at when something is between them
PLAN_WIDTH = 0.08  # a taught plan's width: the pinch's fingertip distance and a margin


def _plan(X_WG: RigidTransform, width: float = PLAN_WIDTH) -> GraspPlan:
    back = RigidTransform([0.0, 0.0, -0.10])
    return GraspPlan(True, X_WG=X_WG.GetAsMatrix4(), X_WPregrasp=X_WG.multiply(back).GetAsMatrix4(), width=width)


class Rig:
    """The motion system alone on a Simulator; the test sets what the station would measure."""

    def __init__(self, config: MotionConfig | None = None):
        self.motion = MotionSystem(RigidTransform([0.05, 0.0, -0.1]), 0.085, config)
        self.sim = Simulator(self.motion)
        self.context = self.sim.get_mutable_context()
        self.pose = HOME
        self.gripper = [0.085, 0.0, 0.0]
        self.command = MotionCommand()
        self._fix()
        self.sim.Initialize()

    def _fix(self):
        m, c = self.motion, self.context
        m.GetInputPort("motion_command").FixValue(c, self.command)
        m.GetInputPort(ports.EE_POSE).FixValue(c, self.pose)
        m.GetInputPort(ports.GRIPPER_STATE).FixValue(c, np.asarray(self.gripper, float))

    def send(self, kind: Motion, **kw) -> MotionCommand:
        self.command = MotionCommand(kind, self.command.sequence + 1, **kw)
        self._fix()
        return self.command

    def run(self, seconds: float, ideal_arm: bool = True, until_phase: str | None = None):
        """Steps the period; an ideal arm is at the commanded pose after each step."""
        end = self.context.get_time() + seconds
        while self.context.get_time() < end - 1e-9:
            self.sim.AdvanceTo(self.context.get_time() + self.motion.config.period_s)
            if ideal_arm:
                self.pose = self.pose_command()
            self._fix()
            if until_phase is not None and self.status().phase == until_phase:
                return

    def pose_command(self) -> RigidTransform:
        return self.motion.GetOutputPort(ports.EE_POSE_COMMAND).Eval(self.context)

    def gripper_command(self) -> np.ndarray:
        return self.motion.GetOutputPort(ports.GRIPPER_COMMAND).Eval(self.context)

    def status(self) -> MotionStatus:
        return self.motion.GetOutputPort("motion_status").Eval(self.context)


def _same(A: RigidTransform, B: RigidTransform, tol: float = 1e-9) -> bool:
    return np.allclose(A.GetAsMatrix4(), B.GetAsMatrix4(), atol=tol)


def test_holds_where_it_starts_with_the_gripper_open():
    rig = Rig()
    rig.run(0.1)
    assert _same(rig.pose_command(), HOME)
    assert np.allclose(rig.gripper_command(), [0.085, 40.0])
    status = rig.status()
    assert (status.sequence, status.done, status.ok) == (0, True, True)


def test_before_the_first_command_it_holds_where_the_arm_is_measured_now():
    # On hardware the first status may arrive after initialization: the pose measured then
    # (the model's default) is not where the arm is, and holding it would move the arm.
    rig = Rig()
    rig.run(0.06, ideal_arm=False)  # the station reporting its default pose
    rig.pose = RigidTransform(HOME.rotation(), [0.40, -0.10, 0.35])  # the first real status
    rig.run(0.1, ideal_arm=False)
    assert _same(rig.pose_command(), rig.pose)


def test_a_view_is_reached_only_once_the_arm_is_still():
    # Within the tolerance but still moving (a frame taken now would be paired with another
    # pose): not reached; still for still_s: reached.
    rig = Rig()
    cmd = rig.send(Motion.OBSERVE)
    rig.run(0.04, ideal_arm=False)
    target = rig.pose_command()
    for k in range(50):  # 1 s of 4 mm sway about the target, every step
        rig.pose = RigidTransform(target.rotation(), target.translation() + [0.004 * (-1) ** k, 0.0, 0.0])
        rig.run(0.02, ideal_arm=False)
    assert not rig.status().done
    rig.pose = target
    rig.run(MotionConfig().still_s - 0.06, ideal_arm=False)
    assert not rig.status().done
    rig.run(0.1, ideal_arm=False)
    assert rig.status().done and rig.status().ok and rig.status().sequence == cmd.sequence


def test_observe_pose_puts_the_camera_over_the_workspace_centre_looking_down():
    rig = Rig()
    cmd = rig.send(Motion.OBSERVE)
    rig.run(0.1, ideal_arm=False)
    assert (rig.status().sequence, rig.status().done, rig.status().phase) == (cmd.sequence, False, "observe")
    X_WC = rig.pose_command().multiply(RigidTransform([0.05, 0.0, -0.1]))
    cfg = rig.motion.config
    assert np.allclose(X_WC.translation(), [*cfg.observe_xy, cfg.observe_height])
    assert np.allclose(X_WC.rotation().col(2), [0, 0, -1])
    rig.run(0.5)
    assert rig.status().done and rig.status().ok and rig.status().sequence == cmd.sequence


def test_scan_poses_cover_the_workspace_quarters_and_an_unknown_one_is_refused():
    rig = Rig()
    cameras = []
    for i in range(1, 5):
        rig.send(Motion.SCAN, scan_index=i)
        rig.run(0.5)
        assert rig.status().done and rig.status().ok, rig.status()
        cameras.append(rig.pose_command().multiply(RigidTransform([0.05, 0.0, -0.1])).translation())
    xy = np.array(cameras)[:, :2]
    assert len({tuple(p) for p in np.round(xy, 3)}) == 4
    assert np.allclose(xy.mean(axis=0), MotionConfig().observe_xy)  # centred on the workspace
    rig.send(Motion.SCAN, scan_index=5)
    rig.run(0.1)
    assert rig.status().done and not rig.status().ok and "scan pose 5" in rig.status().reason


def test_a_pose_not_reached_times_out_with_the_reason():
    rig = Rig(MotionConfig(move_timeout_s=0.5))
    rig.send(Motion.OBSERVE)
    rig.run(1.0, ideal_arm=False)
    status = rig.status()
    assert status.done and not status.ok and "did not reach" in status.reason


def test_hold_keeps_the_pose_measured_when_it_arrives():
    rig = Rig()
    rig.send(Motion.OBSERVE)
    rig.run(0.2, ideal_arm=False)
    rig.pose = RigidTransform(HOME.rotation(), [0.5, 0.05, 0.25])
    cmd = rig.send(Motion.HOLD)
    rig.run(0.1, ideal_arm=False)
    assert _same(rig.pose_command(), rig.pose)
    assert (rig.status().sequence, rig.status().done, rig.status().ok) == (cmd.sequence, True, True)


def _grasp_until(rig: Rig, phase: str):
    rig.run(5.0, until_phase=phase)
    assert rig.status().phase == phase, rig.status()


def test_grasp_goes_pregrasp_grasp_close_lift_hold_and_reports_held():
    X_WG = RigidTransform(HOME.rotation(), [0.5, 0.02, 0.03])
    rig = Rig()
    cmd = rig.send(Motion.GRASP, plan=_plan(X_WG))
    rig.run(0.04, ideal_arm=False)
    assert rig.status().phase == "approach" and not rig.status().done
    assert np.allclose(rig.pose_command().translation(), [0.5, 0.02, 0.13])  # 0.10 back along -Z_G
    assert rig.gripper_command()[0] == pytest.approx(0.085)  # open on the way in
    _grasp_until(rig, "descend")
    _grasp_until(rig, "close")
    assert _same(rig.pose_command(), X_WG, 1e-6)
    assert rig.gripper_command()[0] == pytest.approx(0.0)  # all the way, force-limited
    assert rig.gripper_command()[1] == pytest.approx(MotionConfig().force)
    rig.gripper = [OBJECT_WIDTH, 0.0, 30.0]  # the fingers stop on the object
    _grasp_until(rig, "lift")
    assert np.allclose(rig.pose_command().translation(), [0.5, 0.02, 0.13])  # straight up 0.10
    _grasp_until(rig, "hold")
    assert not rig.status().done
    rig.run(MotionConfig().hold_s + 0.1)
    status = rig.status()
    assert (status.sequence, status.done, status.ok, status.reason) == (cmd.sequence, True, True, "")


def test_grasp_closing_on_nothing_fails_with_the_reason():
    X_WG = RigidTransform(HOME.rotation(), [0.5, 0.0, 0.03])
    rig = Rig()
    rig.send(Motion.GRASP, plan=_plan(X_WG))
    _grasp_until(rig, "close")
    rig.gripper = [0.001, 0.0, 0.0]  # closed all the way
    rig.run(2.0)
    status = rig.status()
    assert status.done and not status.ok and "closed on nothing" in status.reason
    assert status.phase == "close"


def test_an_object_dropped_while_holding_fails():
    X_WG = RigidTransform(HOME.rotation(), [0.5, 0.0, 0.03])
    rig = Rig()
    rig.send(Motion.GRASP, plan=_plan(X_WG))
    _grasp_until(rig, "close")
    rig.gripper = [OBJECT_WIDTH, 0.0, 30.0]
    _grasp_until(rig, "hold")
    rig.gripper = [0.001, 0.0, 0.0]  # the fingers met
    rig.run(0.1)
    assert rig.status().done and not rig.status().ok and "slipped" in rig.status().reason


def test_grasp_takes_the_half_turn_nearer_the_current_hand():
    # The plan's closing axis is turned ~170 deg from the hand's: the same grasp turned half a
    # turn about its approach axis is 10 deg away, and is the one commanded.
    R = RotationMatrix.MakeZRotation(np.deg2rad(170)).multiply(HOME.rotation())
    X_WG = RigidTransform(R, [0.5, 0.0, 0.03])
    rig = Rig()
    rig.send(Motion.GRASP, plan=_plan(X_WG))
    rig.run(0.04, ideal_arm=False)
    X_cmd = rig.pose_command()
    angle = X_cmd.rotation().multiply(HOME.rotation().inverse()).ToAngleAxis().angle()
    assert angle == pytest.approx(np.deg2rad(10), abs=1e-6)
    assert np.allclose(X_cmd.translation(), [0.5, 0.0, 0.13])


@pytest.mark.parametrize("plan", [None, GraspPlan(False, "out of reach")])
def test_grasp_without_a_usable_plan_fails_at_once(plan):
    rig = Rig()
    rig.send(Motion.GRASP, plan=plan)
    rig.run(0.04)
    status = rig.status()
    assert status.done and not status.ok and status.reason
    assert _same(rig.pose_command(), HOME)  # nothing moved


# -- simulated --------------------------------------------------------------------------------

class ClosedLoop:
    """The station of a scenario (no cameras) driven by the motion system; commands are fixed
    on the diagram's exported motion_command input."""

    def __init__(self, scenario: Scenario):
        self.station = station = make_station(scenario)
        builder = DiagramBuilder()
        builder.AddSystem(station)
        self.motion = motion = builder.AddSystem(motion_system_for(scenario))
        for port in (ports.EE_POSE, ports.GRIPPER_STATE):
            builder.Connect(station.GetOutputPort(port), motion.GetInputPort(port))
        for port in (ports.EE_POSE_COMMAND, ports.GRIPPER_COMMAND):
            builder.Connect(motion.GetOutputPort(port), station.GetInputPort(port))
        builder.ExportInput(motion.GetInputPort("motion_command"), "motion_command")
        self.diagram = builder.Build()
        self.simulator = make_simulator(self.diagram, scenario)
        self.context = self.simulator.get_mutable_context()
        self.station_context = station.GetMyContextFromRoot(self.context)
        self.simulator.Initialize()

    def carry_out(self, command: MotionCommand, limit: float = 20.0) -> MotionStatus:
        """Simulates until the command is done (or the simulated clock reaches `limit`)."""
        self.diagram.GetInputPort("motion_command").FixValue(self.context, command)
        motion_context = self.motion.GetMyContextFromRoot(self.context)
        status = MotionStatus()
        while self.context.get_time() < limit:
            self.simulator.AdvanceTo(self.context.get_time() + 0.1)
            status = self.motion.GetOutputPort("motion_status").Eval(motion_context)
            if status.sequence == command.sequence and status.done:
                break
        return status


@pytest.mark.parametrize("arm", ["gen3", "panda"])
def test_simulated_arm_reaches_the_observe_pose_and_every_scan_pose(arm):
    loop = ClosedLoop(without_cameras(Scenario(arm=arm)))
    commands = [MotionCommand(Motion.OBSERVE, 1)] + [MotionCommand(Motion.SCAN, 1 + i, i) for i in range(1, 5)]
    for command in commands:
        status = loop.carry_out(command)
        assert status.done and status.ok, status
    assert loop.context.get_time() < 10.0


def _simulated_pick(arm: str, miss_by: float = 0.0, name: str = "small_box"):
    """Observe, then grasp object `name` with its reference grasp as the plan (`miss_by` metres
    to its side); returns each command's last status, the object's rise and the simulated time."""
    placement = ObjectPlacement(name, pose=Pose([0.5, 0.05, 0.0], [0, 0, 30]))
    loop = ClosedLoop(without_cameras(Scenario(arm=arm, objects=[placement])))
    X_WO = loop.station.object_pose(loop.station_context, name)
    reference = object_info(name).card.reference_grasp
    X_WG = X_WO.multiply(RigidTransform(object_info(name).X_OG_reference()))
    X_WG = RigidTransform(X_WG.rotation(), X_WG.translation() + [0.0, miss_by, 0.0])
    statuses = [loop.carry_out(MotionCommand(Motion.OBSERVE, 1)),
                loop.carry_out(MotionCommand(Motion.GRASP, 2, plan=_plan(X_WG, width=reference.width)))]
    rise = loop.station.object_pose(loop.station_context, name).translation()[2] - X_WO.translation()[2]
    return statuses, rise, loop.context.get_time()


@pytest.mark.parametrize("arm", ["gen3", "panda"])
def test_simulated_arm_observes_then_picks_the_small_box_with_a_plan(arm):
    (observed, grasped), rise, t = _simulated_pick(arm)
    assert observed.done and observed.ok and observed.phase == "observe", observed
    assert grasped.done and grasped.ok and grasped.phase == "hold", grasped
    assert rise > 0.05, f"object rose {rise:.3f} m"
    assert t < 20.0


def test_simulated_grasp_beside_the_box_closes_on_nothing():
    (observed, grasped), rise, _ = _simulated_pick("gen3", miss_by=0.12)
    assert observed.ok
    assert grasped.done and not grasped.ok and "closed on nothing" in grasped.reason, grasped
    assert abs(rise) < 0.01


def test_simulated_grasp_of_a_thin_screw_is_told_from_an_empty_close():
    # The short screw stops the fingers a few millimetres from the commanded width: still held.
    (_, grasped), rise, _ = _simulated_pick("gen3", name="screw_short")
    assert grasped.done and grasped.ok, grasped
    assert rise > 0.05


def test_views_follow_the_scenario_workspace():
    workspace = Workspace(x=[0.30, 0.50], y=[0.0, 0.20])
    motion = motion_system_for(Scenario(arm="gen3", placement=RandomPlacement(workspace=workspace)))
    assert motion.config.observe_xy == pytest.approx((0.40, 0.10))
    assert np.allclose(sorted(motion.config.scan_xy), [(0.35, 0.05), (0.35, 0.15), (0.45, 0.05), (0.45, 0.15)])
    assert MotionConfig.over(Workspace()) == MotionConfig()  # the defaults suit the default scenario


def _holding() -> Rig:
    """A rig whose grasp has lifted an object and holds it."""
    X_WG = RigidTransform(HOME.rotation(), [0.5, 0.0, 0.03])
    rig = Rig()
    rig.send(Motion.GRASP, plan=_plan(X_WG))
    _grasp_until(rig, "close")
    rig.gripper = [OBJECT_WIDTH, 0.0, 30.0]
    _grasp_until(rig, "hold")
    rig.run(MotionConfig().hold_s + 0.1)
    assert rig.status().done and rig.status().ok
    return rig


def test_release_after_a_lift_lowers_opens_and_rises():
    rig = _holding()
    held_at = rig.pose_command().translation().copy()
    cmd = rig.send(Motion.RELEASE)
    rig.run(0.04)
    assert rig.status().phase == "lower" and not rig.status().done
    assert np.allclose(rig.pose_command().translation(), held_at - [0, 0, MotionConfig().lift])  # back down
    _grasp_until(rig, "open")
    assert rig.gripper_command()[0] == pytest.approx(0.085)  # let go
    _grasp_until(rig, "rise")
    rig.run(1.0)
    status = rig.status()
    assert (status.sequence, status.done, status.ok) == (cmd.sequence, True, True)
    assert np.allclose(rig.pose_command().translation(), held_at)


def test_release_without_a_lift_opens_where_it_is():
    rig = Rig()
    rig.send(Motion.OBSERVE)
    rig.run(1.0)
    at = rig.pose_command().translation().copy()
    rig.send(Motion.RELEASE)
    rig.run(0.04)
    assert np.allclose(rig.pose_command().translation(), at)  # no lowering after a view
    rig.run(2.0)
    assert rig.status().done and rig.status().ok
    assert np.allclose(rig.pose_command().translation(), at + [0, 0, MotionConfig().lift])


def test_release_opens_where_lowering_stops_short():
    rig = _holding()
    rig.send(Motion.RELEASE)
    rig.run(MotionConfig().lower_s - 0.2, ideal_arm=False)  # the held object rests on something
    assert rig.status().phase == "lower"
    rig.run(0.4, ideal_arm=False)
    assert rig.status().phase == "open" and not rig.status().done
    assert rig.gripper_command()[0] == pytest.approx(0.085)
