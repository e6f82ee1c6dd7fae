"""The scripted kinesthetic operator of a simulated demonstration: the motion a person guiding
the arm by hand would make, as timed end-effector waypoints for the supervisor to play."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from graspdiagram.control.waypoints import Waypoint, nearest_grasp_flip, offset_along_world_z
from graspdiagram.single_demo.pipeline import hover_pose_over


def demonstration_script(X_WO: RigidTransform, X_OG: np.ndarray, X_WG_now: RigidTransform, X_GC: RigidTransform,
                         camera_height: float, open_width: float, force: float) -> tuple[Waypoint, ...]:
    """Frame the object from the hover pose (camera `camera_height` above the table, its axis
    through the grasp point), hold still ("frame"), descend, close, lift, put it back, release,
    retreat. X_OG: the grasp in the object frame (the nearer of its two flips is used)."""
    X_WG_grasp = nearest_grasp_flip(X_WO.multiply(RigidTransform(X_OG)), X_WG_now)
    X_WG_hover = hover_pose_over(X_WG_grasp, X_GC, camera_height)
    return (
        Waypoint(3.0, X_WG_hover, open_width, force, "hover"),
        Waypoint(1.0, X_WG_hover, open_width, force, "frame"),  # still: the frame is taken at its end
        Waypoint(2.5, X_WG_grasp, open_width, force, "descend"),
        Waypoint(1.2, X_WG_grasp, 0.0, force, "close"),
        Waypoint(1.5, offset_along_world_z(X_WG_grasp, 0.05), 0.0, force, "lift"),
        Waypoint(1.5, X_WG_grasp, 0.0, force, "lower"),
        Waypoint(1.0, X_WG_grasp, open_width, force, "release"),
        Waypoint(2.0, X_WG_hover, open_width, force, "retreat"),
    )
