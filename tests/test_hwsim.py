"""In-process round trips over memq://: the hardware station drives hwsim as it would an arm."""

import numpy as np
import pytest
from drake import lcmt_panda_command, lcmt_panda_status
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.hwsim.pacing import run_paced
from graspdiagram.hwsim.peer import HwSim
from graspdiagram.scenario import HardwareConfig, Scenario, without_cameras
from graspdiagram.station import ports
from graspdiagram.station.ports import EeCommandMode
from tests.hardware_loop import Loop

ARMS = ["panda", "gen3"]


@pytest.mark.parametrize("arm", ARMS)
def test_a_commanded_pose_is_reached_and_the_gripper_closes(arm):
    loop = Loop(without_cameras(Scenario(arm=arm)))
    loop.advance(0.2)
    assert loop.out(ports.FAULT) == ""
    X0 = RigidTransform(loop.out(ports.EE_POSE))
    assert np.linalg.norm(X0.translation() - loop.sim_out(ports.EE_POSE).translation()) < 1e-4  # status = truth
    target = RigidTransform(X0.rotation().multiply(RotationMatrix.MakeZRotation(0.3)), X0.translation() + [0.06, -0.06, -0.05])
    loop.fix(ports.EE_POSE_COMMAND, target)
    loop.fix(ports.GRIPPER_COMMAND, [0.0, 40.0])
    loop.advance(2.2)
    X = loop.sim_out(ports.EE_POSE)  # where the simulated arm really is
    assert np.linalg.norm(X.translation() - X0.translation()) > 0.09  # it moved
    assert np.linalg.norm(X.translation() - target.translation()) < 0.002
    assert np.degrees(X.rotation().multiply(target.rotation().inverse()).ToAngleAxis().angle()) < 2.0
    width, _, _ = loop.out(ports.GRIPPER_STATE)
    assert width < 0.01 and abs(width - loop.sim_out(ports.GRIPPER_STATE)[0]) < 1e-3
    assert loop.out(ports.FAULT) == ""


def test_a_twist_command_moves_the_hand_that_way():
    loop = Loop(without_cameras(Scenario(arm="gen3")))
    loop.advance(0.2)
    p0 = loop.sim_out(ports.EE_POSE).translation().copy()
    loop.fix(ports.EE_TWIST_COMMAND, [0, 0, 0, 0.0, 0.05, -0.03])
    loop.fix(ports.EE_COMMAND_MODE, EeCommandMode.TWIST)
    loop.advance(1.2)
    moved = loop.sim_out(ports.EE_POSE).translation() - p0
    direction = np.array([0.0, 0.05, -0.03]) / np.linalg.norm([0.05, 0.03])
    assert moved @ direction > 0.04
    assert np.linalg.norm(moved - (moved @ direction) * direction) < 0.005


def test_images_arrive_with_the_right_types_and_sizes():
    # In one process the first render (VTK start-up) stalls the peer too: wider limits here.
    scenario = Scenario(arm="panda", hardware=HardwareConfig(status_age_limit=2.0, gripper_status_age_limit=2.0))
    loop = Loop(scenario)
    loop.advance(0.25)
    color, depth = loop.out(ports.COLOR_IMAGE), loop.out(ports.DEPTH_IMAGE)
    assert isinstance(color, ImageRgba8U) and isinstance(depth, ImageDepth32F)
    assert (color.width(), color.height(), depth.width(), depth.height()) == (640, 480, 640, 480)
    sim_color, sim_depth = loop.sim_out(ports.COLOR_IMAGE), loop.sim_out(ports.DEPTH_IMAGE)
    assert np.array_equal(color.data[..., :3], sim_color.data[..., :3])
    assert np.allclose(depth.data, sim_depth.data, atol=0.0006)  # sent as 16-bit millimetres
    table = depth.data[240, 320, 0]
    assert 0.25 < table < 0.40  # the table under the home pose
    X_WC, X_WC_sim = loop.out(ports.CAMERA_POSE), loop.sim_out(ports.CAMERA_POSE)
    assert np.allclose(X_WC.GetAsMatrix4(), X_WC_sim.GetAsMatrix4(), atol=1e-4)
    assert loop.out(ports.FAULT) == ""


def test_command_to_status_latency_over_memq():
    """Wall time from a command's stamp to the first status echoing it as the desired position."""
    loop = Loop(without_cameras(Scenario(arm="panda")))
    commands = loop.tap("PANDA_COMMAND", lcmt_panda_command)
    statuses = loop.tap("PANDA_STATUS", lcmt_panda_status)
    loop.advance(0.2)
    X0 = RigidTransform(loop.out(ports.EE_POSE))
    loop.fix(ports.EE_POSE_COMMAND, RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.1, 0.0]))
    moving = len(commands.messages)  # holds before this repeat the position hwsim starts at
    loop.advance(0.8)
    sent = {tuple(m.joint_position): m.utime for _, m in commands.messages[moving:]}
    latency = {}
    for arrived, status in statuses.messages:
        key = tuple(status.joint_position_desired)
        if key in sent and key not in latency:
            latency[key] = arrived - sent[key] * 1e-6
    values = np.array(list(latency.values()))
    assert len(values) > 0.8 * len(sent)
    assert np.median(values) < 0.02 and np.percentile(values, 99) < 0.05


def test_hwsim_alone_reports_its_real_time_factor():
    peer = HwSim(without_cameras(Scenario(arm="gen3")))
    simulator = Simulator(peer)
    simulator.Initialize()
    lines = []
    report = run_paced(simulator, 0.5, window=0.25, report=lines.append)
    assert report.simulated_s == pytest.approx(0.5)
    assert report.realtime_factor <= 1.05  # paced: never faster than real time
    assert all("cannot keep real time" in line for line in lines)


def test_an_interrupted_run_still_reports_what_ran():
    # `graspdiagram hwsim` runs until Ctrl-C; its report (rehearsals read it) covers the run
    peer = HwSim(without_cameras(Scenario(arm="panda")))
    simulator = Simulator(peer)
    simulator.Initialize()

    def stop_after_a_while(context):
        if context.get_time() >= 0.3 - 1e-9:
            raise KeyboardInterrupt

    report = run_paced(simulator, float("inf"), between=stop_after_a_while, step=0.1)
    assert report.interrupted
    assert report.simulated_s == pytest.approx(0.3) and report.wall_s > 0.2
    assert 0.5 < report.realtime_factor <= 1.05


def test_hwsim_stops_and_reports_once_the_process_it_serves_has_ended(tmp_path):
    # a rehearsal killed before it could stop its hwsim child must not leave hwsim running
    import json
    import subprocess
    import sys

    from tests.conftest import REPO

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3)"])
    (tmp_path / "s.yaml").write_text("arm: gen3\ncameras: {}\nhardware: {lcm_url: 'memq://'}\n")
    report = tmp_path / "hwsim.json"
    run = subprocess.run([sys.executable, "-m", "graspdiagram.cli", "hwsim", "--scenario", str(tmp_path / "s.yaml"),
                          "--parent-pid", str(sleeper.pid), "--json", str(report)],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    sleeper.wait()
    assert run.returncode == 0, run.stderr[-2000:]
    result = json.loads(report.read_text())
    assert result["interrupted"] and result["simulated_s"] > 0.5
