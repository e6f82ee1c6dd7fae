"""SelfMask: the gripper's own pixels from its geometry (finger boxes at the measured opening,
the palm), only where the depth agrees; tall objects nearer than the fingertips stay whole."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import ImageDepth32F

from graspdiagram.perception.self_mask import GripperShape, SelfMask, gripper_mask
from graspdiagram.station.arms import arm_spec
from graspdiagram.values import CameraIntrinsics

# the Gen3's wrist camera: 14.2 cm behind G, 5.6 cm off its axis (sim_station.camera_in_grasp_frame)
X_GC = RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2), [0.056, 0.0, -0.142])
INTRINSICS = CameraIntrinsics(640, 480, 625.2, 625.2, 319.5, 239.5)
GEN3 = arm_spec("gen3")
SHAPE = GripperShape.from_envelope(GEN3.gripper, GEN3.max_width)
TABLE = 0.45  # the observe pose: the camera 45 cm above the table


def _pixel_and_depth(p_G: np.ndarray) -> tuple[int, int, float]:
    p_C = X_GC.inverse().multiply(p_G)
    u, v = INTRINSICS.project(p_C[None])[0]
    return int(round(u)), int(round(v)), float(p_C[2])


def _finger_middle_G(width: float) -> np.ndarray:
    """A point inside the +Y finger (its pad face at width / 2) near its tip: the camera sees
    the fingertips at the image's lower edge."""
    g = SHAPE
    return np.array([0.6 * g.finger_half_x, width / 2 + g.finger_thickness / 2, g.tip_z - 0.004])


def test_a_finger_is_masked_where_its_depth_agrees_and_nowhere_else():
    depth = np.full((480, 640), TABLE, np.float32)
    u, v, z = _pixel_and_depth(_finger_middle_G(0.085))
    assert 0 <= u < 640 and 0 <= v < 480, "the finger lies in the image"
    depth[v - 2:v + 3, u - 2:u + 3] = z
    mask = gripper_mask(depth, INTRINSICS, X_GC, SHAPE, width=0.085)
    assert mask[v, u]
    # the table seen past the finger's pixels is not the robot
    assert mask.sum() == 25
    assert not gripper_mask(np.full((480, 640), TABLE, np.float32), INTRINSICS, X_GC, SHAPE, 0.085).any()


def test_the_mask_follows_the_finger_opening():
    depth = np.full((480, 640), TABLE, np.float32)
    u, v, z = _pixel_and_depth(_finger_middle_G(0.085))
    depth[v, u] = z
    assert gripper_mask(depth, INTRINSICS, X_GC, SHAPE, width=0.085)[v, u]
    # closed, the finger is 4 cm nearer the middle: that pixel now sees something else
    assert not gripper_mask(depth, INTRINSICS, X_GC, SHAPE, width=0.0)[v, u]


def test_a_tall_object_nearer_than_the_fingertips_stays_whole():
    # a 28 cm bottle under the observe pose: its top is 17 cm from the camera, nearer than the
    # fingertips' 15.3 cm + 3 cm margin that the depth rule cut at
    depth = np.full((480, 640), TABLE, np.float32)
    top = np.zeros((480, 640), bool)
    top[60:260, 40:240] = True
    depth[top] = 0.17
    fingertips_C = X_GC.inverse().translation()[2]
    assert 0.17 < fingertips_C + 0.03  # the old rule (nearer than the fingertips + 3 cm) cut it
    new = SelfMask(X_GC, INTRINSICS, SHAPE)
    ctx = new.CreateDefaultContext()
    new.GetInputPort("depth_image").FixValue(ctx, _image(depth))
    new.GetInputPort("gripper_state").FixValue(ctx, [0.085, 0.0, 0.0])
    mask = new.GetOutputPort("exclude_mask").Eval(ctx)
    assert mask.shape == depth.shape and not mask[top].any()


def test_the_system_uses_the_measured_opening():
    depth = np.full((480, 640), TABLE, np.float32)
    u, v, z = _pixel_and_depth(_finger_middle_G(0.085))
    depth[v, u] = z
    system = SelfMask(X_GC, INTRINSICS, SHAPE)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("depth_image").FixValue(ctx, _image(depth))
    for width, expected in ((0.085, True), (0.0, False)):
        system.GetInputPort("gripper_state").FixValue(ctx, [width, 0.0, 0.0])
        assert bool(system.GetOutputPort("exclude_mask").Eval(ctx)[v, u]) is expected


def _image(depth: np.ndarray) -> ImageDepth32F:
    image = ImageDepth32F(depth.shape[1], depth.shape[0])
    image.mutable_data[:, :, 0] = depth
    return image
