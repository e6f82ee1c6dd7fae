"""hwsim's world channel in one process (memq): the objects' true poses go out, a set request
puts an object down where asked."""

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from graspdiagram.hwsim.pacing import run_paced
from graspdiagram.hwsim.peer import HwSim
from graspdiagram.hwsim.world import RemoteWorld, decode_poses, encode_poses
from graspdiagram.scenario import ObjectPlacement, Pose, Scenario, without_cameras


def test_poses_survive_the_message():
    X = RigidTransform(RollPitchYaw(0.1, -0.2, 1.3), [0.4, -0.1, 0.02])
    (name, back), = decode_poses(encode_poses({"mug": X})).items()
    assert name == "mug" and np.allclose(back.GetAsMatrix4(), X.GetAsMatrix4(), atol=1e-6)


def test_a_set_request_moves_the_object_and_the_state_reports_it():
    scenario = without_cameras(Scenario(arm="panda", objects=[ObjectPlacement("mug", pose=Pose([0.45, 0.0, 0.0], [0, 0, 0]))]))
    lcm = DrakeLcm("memq://")
    hwsim = HwSim(scenario, lcm=lcm)
    remote = RemoteWorld(lcm)
    simulator = Simulator(hwsim)
    simulator.Initialize()
    run_paced(simulator, 0.3, between=hwsim.world_server.apply)
    assert remote.received > 0 and np.linalg.norm(remote.object_pose("mug").translation()[:2] - [0.45, 0.0]) < 0.01
    target = RigidTransform(RollPitchYaw(0, 0, 0.5), [0.5, 0.08, 0.0])
    remote.request({"mug": target})
    remote.request({"no_such_object": target})  # skipped, not an error for hwsim
    run_paced(simulator, 0.5, between=hwsim.world_server.apply)
    assert remote.arrived("mug", target)
    assert not remote.arrived("mug", RigidTransform([0.3, 0.0, 0.0]))
