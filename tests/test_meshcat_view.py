"""The meshcat view with fixed inputs: labels for what was heard, the state and the outcome; the
matched segment's points and the planned grasp drawn in the scene."""

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.sensors import ImageDepth32F

from graspdiagram.imitation.grasp_transfer import GraspPlan
from graspdiagram.imitation.meshcat_view import PREFIX, MeshcatView
from graspdiagram.imitation.messages import Motion, MotionCommand, Outcome, Result
from graspdiagram.language.interpret import Interpretation
from graspdiagram.perception.matcher_system import MatchResult, MatchStatus
from tests.box_scenes import HAMMER, INTRINSICS, camera_above, object_pose, segment_of


def test_labels_segment_and_grasp_appear_and_go():
    meshcat = Meshcat()
    view = MeshcatView(meshcat, INTRINSICS)
    context = view.CreateDefaultContext()
    X_WC = camera_above((0.5, 0.0), 0.6)
    segment, depth = segment_of(HAMMER, object_pose(0.5, 0.0, 0.3), X_WC)
    image = ImageDepth32F(INTRINSICS.width, INTRINSICS.height)
    image.mutable_data[:, :, 0] = depth
    plan = GraspPlan(True, X_WG=np.eye(4), X_WPregrasp=np.eye(4), width=0.05)
    fixed = {"state": "match", "interpretation": Interpretation("robot, pick up the hammer", "pick", "hammer"),
             "outcome": Outcome(Result.DONE, "learned 'hammer'", number=1),
             "match": MatchResult(MatchStatus.FOUND, 0, segment, 0.95, target_name="hammer"),
             "depth_image": image, "camera_pose": RigidTransform(X_WC),
             "motion_command": MotionCommand(Motion.GRASP, 3, plan=plan)}
    for port, value in fixed.items():
        view.GetInputPort(port).FixValue(context, value)
    view.ForcedPublish(context)
    names = meshcat.GetButtonNames()
    assert "heard: 'robot, pick up the hammer'" in names and "state: match" in names
    assert "outcome: done: learned 'hammer'" in names
    assert meshcat.HasPath(f"{PREFIX}/matched_segment") and meshcat.HasPath(f"{PREFIX}/planned_grasp/x")
    view.GetInputPort("state").FixValue(context, "idle")
    view.GetInputPort("match").FixValue(context, MatchResult(MatchStatus.NO_TARGET))
    view.GetInputPort("motion_command").FixValue(context, MotionCommand(Motion.HOLD, 4))
    view.ForcedPublish(context)
    assert "state: idle" in meshcat.GetButtonNames() and "state: match" not in meshcat.GetButtonNames()
    assert not meshcat.HasPath(f"{PREFIX}/matched_segment") and not meshcat.HasPath(f"{PREFIX}/planned_grasp")
