"""pybullet_data's random_urdfs made usable in Drake: normals for the renderer, a physical
inertia for the simulator (theirs all say ixx = iyy = 1, izz = 0 for 0.1 kg)."""

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from graspdiagram.data.meshes import box_inertia, is_physical_inertia
from graspdiagram.simulated.scenes import random_urdf_paths, renderable_random_urdf


def test_the_pybullet_inertia_is_refused_and_a_box_inertia_is_physical():
    assert not is_physical_inertia(1.0, 1.0, 0.0)
    assert is_physical_inertia(*box_inertia(0.1, np.array([0.05, 0.02, 0.01])))
    assert np.allclose(box_inertia(12.0, np.array([1.0, 1.0, 1.0])), [2.0, 2.0, 2.0])


def test_a_prepared_random_urdf_falls_freely_in_a_drake_simulation(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    path = renderable_random_urdf(random_urdf_paths([459])[0])
    plant = MultibodyPlant(time_step=1e-3)
    (model,) = Parser(plant).AddModels(path)
    plant.Finalize()
    body = plant.GetBodyByName("random_obj_459", model)
    inertia = body.default_rotational_inertia().CopyToFullMatrix3()
    assert np.all(np.linalg.eigvalsh(inertia) > 0) and np.all(np.diag(inertia) < 1e-2)
    simulator = Simulator(plant)
    simulator.AdvanceTo(0.2)  # would throw for a body without a valid inertia
    z = plant.EvalBodyPoseInWorld(simulator.get_context(), body).translation()[2]
    assert z < -0.15  # fell about g t^2 / 2 = 0.196 m
