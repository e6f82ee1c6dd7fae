"""Inverse kinematics of the grasp frame G, for starting simulations at a chosen pose."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from graspdiagram.errors import GraspDiagramError
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.robot_model import make_control_plant


@lru_cache(maxsize=4)
def _control_plant(arm: str):
    spec = arm_spec(arm)
    return make_control_plant(spec, np.asarray(spec.home_q))


def solve_grasp_frame_ik(arm: str, X_WG: RigidTransform, q_guess=None, tol: float = 1e-4) -> np.ndarray:
    """Joint positions that put G at X_WG (within `tol` metres and 1 mrad), near q_guess."""
    plant = _control_plant(arm)
    spec = arm_spec(arm)
    q0 = np.asarray(spec.home_q if q_guess is None else q_guess, float)
    context = plant.CreateDefaultContext()
    ik = InverseKinematics(plant, context)
    G = plant.GetFrameByName("grasp_frame")
    p = X_WG.translation()
    ik.AddPositionConstraint(G, np.zeros(3), plant.world_frame(), p - tol, p + tol)
    ik.AddOrientationConstraint(G, RotationMatrix(), plant.world_frame(), X_WG.rotation(), 1e-3)
    q = ik.q()
    ik.prog().AddQuadraticErrorCost(np.eye(len(q)), q0, q)
    ik.prog().SetInitialGuess(q, q0)
    result = Solve(ik.prog())
    if not result.is_success():
        raise GraspDiagramError(
            f"the {arm} cannot reach the pose at {np.round(p, 3).tolist()}",
            "choose a pose inside the arm's workspace (closer to the base, pointing down)",
        )
    return result.GetSolution(q)
