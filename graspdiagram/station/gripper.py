"""A force-limited parallel-gripper servo over the plant's implicit finger PD."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from graspdiagram.station import ports


class GripperServo(LeafSystem):
    """gripper_command [width, force] -> the finger actuator's desired state [q, v].

    Finger 1 is actuated (finger 2 is coupled to it). The desired position walks toward the
    commanded one but stays within force/kp of the measured position, so the implicit PD
    pushes with at most `force` when the fingers are blocked by an object, and closes at
    about force/kd when free: a force-limited close, like the real grippers' grasp command.

    Inputs: gripper_command (2), finger_state [q1, q2, v1, v2].
    Outputs: finger_desired_state [q1_des, 0], gripper_state [width, width rate, force].
    """

    def __init__(self, max_width: float, max_force: float, kp: float, kd: float, pad_offset: float,
                 default_force: float = 40.0):
        super().__init__()
        self._max_width = max_width
        self._max_force = max_force
        self._kp, self._kd = kp, kd
        self._pad_offset = pad_offset
        self._default_force = default_force
        self._command = self.DeclareVectorInputPort(ports.GRIPPER_COMMAND, 2)
        self._finger_state = self.DeclareVectorInputPort("finger_state", 4)
        self.DeclareVectorOutputPort("finger_desired_state", 2, self._calc_desired)
        self.DeclareVectorOutputPort(ports.GRIPPER_STATE, 3, self._calc_state)

    def width_to_q(self, width: float) -> float:
        return max(0.0, 0.5 * width - self._pad_offset)

    def q_to_width(self, q: float) -> float:
        return 2.0 * (q + self._pad_offset)

    def _command_values(self, context) -> tuple[float, float]:
        if not self._command.HasValue(context):
            return self._max_width, self._default_force  # unconnected: stay open
        width, force = self._command.Eval(context)
        width = float(np.clip(width, 0.0, self._max_width))
        force = float(np.clip(force, 0.0, self._max_force)) if force > 0 else self._default_force
        return width, force

    def _desired_q(self, context) -> float:
        width, force = self._command_values(context)
        q, _, _, _ = self._finger_state.Eval(context)
        reach = force / self._kp
        return float(np.clip(self.width_to_q(width), q - reach, q + reach))

    def _calc_desired(self, context, output: BasicVector):
        output.SetFromVector([self._desired_q(context), 0.0])

    def _calc_state(self, context, output: BasicVector):
        q, _, v, _ = self._finger_state.Eval(context)
        force = self._kp * (self._desired_q(context) - q) - self._kd * v
        force = float(np.clip(force, -self._max_force, self._max_force))
        # Report the squeezing force as positive.
        output.SetFromVector([self.q_to_width(q), 2.0 * v, -force if force < 0 else 0.0])
