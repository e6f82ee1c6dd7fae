"""Small systems around the MultibodyPlant: gravity feed-forward and frame poses."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.station import ports


class GravityCompensation(LeafSystem):
    """Plant state -> the arm joints' torques that cancel gravity (added to the implicit PD).

    Held objects are not compensated, as on the real arms without a payload setting.
    """

    def __init__(self, plant, arm_instance):
        super().__init__()
        self._plant = plant
        self._arm = arm_instance
        self._plant_context = plant.CreateDefaultContext()
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self.DeclareVectorOutputPort(
            "arm_actuation", plant.num_actuated_dofs(arm_instance), self._calc
        )

    def _calc(self, context, output: BasicVector):
        x = self._state.Eval(context)
        self._plant.SetPositions(self._plant_context, x[: self._plant.num_positions()])
        tau_g = self._plant.CalcGravityGeneralizedForces(self._plant_context)
        output.SetFromVector(-self._plant.GetVelocitiesFromArray(self._arm, tau_g))


class FramePose(LeafSystem):
    """Plant body poses -> X_WF of one frame (fixed to a body)."""

    def __init__(self, plant, frame, name: str):
        super().__init__()
        self._body_index = int(frame.body().index())
        self._X_BF = frame.GetFixedPoseInBodyFrame()
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self.DeclareAbstractOutputPort(name, lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output):
        X_WB = self._poses.Eval(context)[self._body_index]
        output.set_value(X_WB.multiply(self._X_BF))


class FirstStepFlag(LeafSystem):
    """Outputs True until its first periodic update, then False.

    Drives the differential IK integrator's use_robot_state input, so it starts from the
    measured joint positions and integrates its own positions after that.
    """

    def __init__(self, period: float):
        super().__init__()
        self._flag = self.DeclareAbstractState(AbstractValue.Make(True))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("use_robot_state", self._flag)

    def _update(self, context, state):
        state.get_mutable_abstract_state(int(self._flag)).set_value(False)


class BlankCamera(LeafSystem):
    """Blank color and depth images: a station built with its camera disabled keeps its ports."""

    def __init__(self, width: int, height: int):
        super().__init__()
        color, depth = ImageRgba8U(width, height), ImageDepth32F(width, height)
        self.DeclareAbstractOutputPort(ports.COLOR_IMAGE, lambda: AbstractValue.Make(color), lambda c, o: None)
        self.DeclareAbstractOutputPort(ports.DEPTH_IMAGE, lambda: AbstractValue.Make(depth), lambda c, o: None)
