"""What the robot is doing, shown in meshcat beside the 3D scene: the heard command, the
supervisor's state and last outcome (as labels in the controls panel), the matched segment (its
points from depth, in the scene) and the planned grasp (a triad where the gripper will close).

Inputs: `state` (str), `interpretation` (Interpretation), `outcome` (Outcome), `match`
(MatchResult), `depth_image` (ImageDepth32F), `camera_pose` (RigidTransform), `motion_command`
(MotionCommand: its plan is the grasp drawn). It only publishes
(a periodic publish event); it holds no state of the robot's.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from graspdiagram.geometry import transform_points
from graspdiagram.imitation.messages import MotionCommand, Outcome
from graspdiagram.language.interpret import Interpretation
from graspdiagram.perception.matcher_system import MatchResult, MatchStatus
from graspdiagram.values import CameraIntrinsics

PREFIX = "/graspdiagram"


def set_triad(meshcat, path: str, X_WF: RigidTransform, length: float = 0.06, radius: float = 0.003) -> None:
    """Red, green and blue rods along the frame's x, y and z axes."""
    for i, (axis, rgba) in enumerate(zip("xyz", (Rgba(1, 0, 0, 1), Rgba(0, 1, 0, 1), Rgba(0, 0, 1, 1)))):
        meshcat.SetObject(f"{path}/{axis}", Cylinder(radius, length), rgba)
        turn = [RotationMatrix.MakeYRotation(np.pi / 2), RotationMatrix.MakeXRotation(-np.pi / 2), RotationMatrix()][i]
        offset = np.zeros(3)
        offset[i] = length / 2
        meshcat.SetTransform(f"{path}/{axis}", RigidTransform(turn, offset))
    meshcat.SetTransform(path, X_WF)


def frame_workspace(meshcat, centre=(0.48, 0.0, 0.05), eye=(1.45, -0.95, 0.85)) -> None:
    """Opens the view on the table and the arm (meshcat's default camera starts far off)."""
    meshcat.SetCameraPose(np.asarray(eye, float), np.asarray(centre, float))


class MeshcatView(LeafSystem):
    def __init__(self, meshcat, intrinsics: CameraIntrinsics, period_s: float = 0.1):
        super().__init__()
        self.meshcat = meshcat
        self.intrinsics = intrinsics
        self._labels: dict[str, str] = {}  # panel row -> the button standing for its text
        self._shown: tuple = ()
        self._state = self.DeclareAbstractInputPort("state", AbstractValue.Make(""))
        self._heard = self.DeclareAbstractInputPort("interpretation", AbstractValue.Make(Interpretation()))
        self._outcome = self.DeclareAbstractInputPort("outcome", AbstractValue.Make(Outcome()))
        self._match = self.DeclareAbstractInputPort("match", AbstractValue.Make(MatchResult(MatchStatus.NO_TARGET)))
        self._depth = self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._pose = self.DeclareAbstractInputPort("camera_pose", AbstractValue.Make(RigidTransform()))
        self._command = self.DeclareAbstractInputPort("motion_command", AbstractValue.Make(MotionCommand()))
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)  # ForcedPublish: tests, scripts

    def _label(self, row: str, text: str) -> None:
        """Meshcat has no text: a button whose name is the text stands in for a label."""
        text = f"{row}: {text}"[:90]
        old = self._labels.get(row)
        if old == text:
            return
        if old is not None:
            self.meshcat.DeleteButton(old)
        self.meshcat.AddButton(text)
        self._labels[row] = text

    def _publish(self, context) -> None:
        heard: Interpretation = self._heard.Eval(context)
        outcome: Outcome = self._outcome.Eval(context)
        self._label("heard", repr(heard.text) if heard.text else "-")
        self._label("state", self._state.Eval(context) or "-")
        self._label("outcome", f"{outcome.result.value}: {outcome.message}" if outcome.number else "-")
        match: MatchResult = self._match.Eval(context)
        command: MotionCommand = self._command.Eval(context)
        shown = (match.target_name, match.segment_index, match.found, command.sequence)
        if shown == self._shown:
            return
        self._shown = shown
        if match.found and match.segment is not None:
            self._show_segment(match, context)
        else:
            self.meshcat.Delete(f"{PREFIX}/matched_segment")
        plan = self._command.Eval(context).plan
        if plan is not None and plan.ok and plan.X_WG is not None:
            set_triad(self.meshcat, f"{PREFIX}/planned_grasp", RigidTransform(np.asarray(plan.X_WG)))
        else:
            self.meshcat.Delete(f"{PREFIX}/planned_grasp")

    def _show_segment(self, match: MatchResult, context) -> None:
        depth = self._depth.Eval(context).data[:, :, 0]
        v, u = np.nonzero(match.segment.mask)
        z = depth[v, u]
        keep = np.isfinite(z) & (z > 0)
        points_C = self.intrinsics.backproject(u[keep], v[keep], z[keep])
        points_W = transform_points(self._pose.Eval(context).GetAsMatrix4(), points_C)
        cloud = PointCloud(len(points_W), Fields(BaseField.kXYZs))
        cloud.mutable_xyzs()[:] = points_W.T
        self.meshcat.SetObject(f"{PREFIX}/matched_segment", cloud, point_size=0.004, rgba=Rgba(0.1, 0.9, 0.2, 1))
