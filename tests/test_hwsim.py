"""In-process round trips over memq://: the hardware station drives hwsim as it would an arm."""

import numpy as np
import pytest
from drake import lcmt_panda_command, lcmt_panda_status
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.hwsim.pacing import run_paced
from graspdiagram.hwsim.peer import HwSim
from graspdiagram.scenario import Scenario, without_cameras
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
    # the real limits: on the simulation clock the first render (VTK start-up) stalls nothing
    loop = Loop(Scenario(arm="panda"))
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
    """Simulated time from a command's stamp to the first status echoing it as the desired
    position: the pipeline's own delay (the periods of the command, the driver and the status),
    whatever this machine's speed; the wall-clock latency is a benchmark's (hardware_client.py)."""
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
    for (_, status), arrived in zip(statuses.messages, statuses.sim_times):
        key, arrived = tuple(status.joint_position_desired), loop.clock.epoch + arrived
        if key in sent and key not in latency and arrived >= sent[key] * 1e-6:
            latency[key] = arrived - sent[key] * 1e-6
    values = np.array(list(latency.values()))
    assert len(values) > 0.8 * len(sent)
    assert np.median(values) < 0.02 and np.percentile(values, 99) < 0.05


class SteppedWall:
    """A steady clock for run_paced that moves only when told: `cost(t)` wall seconds for each
    step ending at simulated time t (a slow or a fast machine, on demand)."""

    def __init__(self, cost):
        self.t, self.cost = 100.0, cost

    def __call__(self) -> float:
        return self.t

    def step(self, context) -> None:
        self.t += self.cost(context.get_time())


def _paced(simulator, duration, cost, rate=1.0):
    wall, lines = SteppedWall(cost), []
    report = run_paced(simulator, duration, window=0.25, report=lines.append, between=wall.step, step=0.05,
                       rate=rate, wall_clock=wall)
    return report, lines


def test_hwsim_alone_reports_its_real_time_factor():
    simulator = Simulator(HwSim(without_cameras(Scenario(arm="gen3"))))
    simulator.Initialize()
    fast, lines = _paced(simulator, 0.5, lambda t: 0.04)  # 1.25x real time: never reported
    assert fast.simulated_s == pytest.approx(0.5) and fast.realtime_factor == pytest.approx(1.25)
    assert lines == [] and fast.windows_behind == []
    slow, lines = _paced(simulator, 0.5, lambda t: 0.1 if t > 0.75 + 1e-9 else 0.05)  # the second window at 0.5x
    assert slow.realtime_factor == pytest.approx(0.5 / 0.75)
    assert len(lines) == 1 and "cannot keep real time: 0.50x over 0.8-1.0 s" in lines[0], lines
    assert slow.windows_behind == [(pytest.approx(1.0), pytest.approx(0.5))]
    # slowed to 0.5x (hardware.time_scale): its own pace is kept, a little less is reported
    kept, lines = _paced(simulator, 0.25, lambda t: 0.1, rate=0.5)
    assert kept.realtime_factor == pytest.approx(0.5) and lines == []
    _, lines = _paced(simulator, 0.25, lambda t: 0.125, rate=0.5)
    assert len(lines) == 1 and "cannot keep real time at 0.50x: 0.40x" in lines[0], lines


def test_an_interrupted_run_still_reports_what_ran():
    # `graspdiagram hwsim` runs until Ctrl-C; its report (rehearsals read it) covers the run
    simulator = Simulator(HwSim(without_cameras(Scenario(arm="panda"))))
    simulator.Initialize()
    wall = SteppedWall(lambda t: 0.125)

    def stop_after_a_while(context):
        wall.step(context)
        if context.get_time() >= 0.3 - 1e-9:
            raise KeyboardInterrupt

    report = run_paced(simulator, float("inf"), between=stop_after_a_while, step=0.1, wall_clock=wall)
    assert report.interrupted
    assert report.simulated_s == pytest.approx(0.3) and report.wall_s == pytest.approx(0.375)
    assert report.realtime_factor == pytest.approx(0.8)


def test_hwsim_renders_its_first_frames_before_the_arm_status_flows():
    # the renderer's start holds the simulation; a station must not see it as a stopped driver
    from pydrake.lcm import DrakeLcm

    from graspdiagram.hwsim.startup import through_first_frames

    lcm = DrakeLcm("memq://")
    peer = HwSim(Scenario(arm="panda"), lcm=lcm)
    simulator = Simulator(peer)
    simulator.Initialize()
    seen = []
    lcm.Subscribe("PANDA_STATUS", lambda data: seen.append("status"))
    lcm.Subscribe("DRAKE_RGBD_CAMERA_IMAGES_wrist", lambda data: seen.append("frame"))
    took = through_first_frames(simulator, peer)
    lcm.HandleSubscriptions(0)
    assert seen and set(seen) == {"frame"} and took > 0  # a frame out, no status yet
    simulator.AdvanceTo(simulator.get_context().get_time() + 0.01)
    lcm.HandleSubscriptions(0)
    assert "status" in seen  # then the driver speaks


def test_hwsim_stops_and_reports_once_the_process_it_serves_has_ended(tmp_path):
    # a rehearsal killed before it could stop its hwsim child must not leave hwsim running
    import json
    import subprocess
    import sys
    import threading

    from tests.conftest import REPO

    # the process hwsim serves lives until the test closes its stdin, once hwsim has said it runs
    parent = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read()"], stdin=subprocess.PIPE)
    (tmp_path / "s.yaml").write_text("arm: gen3\ncameras: {}\nhardware: {lcm_url: 'memq://'}\n")
    report = tmp_path / "hwsim.json"
    hwsim = subprocess.Popen([sys.executable, "-m", "graspdiagram.cli", "hwsim", "--scenario", str(tmp_path / "s.yaml"),
                              "--parent-pid", str(parent.pid), "--json", str(report)],
                             cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    guard = threading.Timer(600, hwsim.kill)  # a hang ends the test (a timeout, not a bound)
    guard.start()
    try:
        seen = []
        for line in hwsim.stdout:  # its start-up takes what this machine needs; no bound on it
            seen.append(line)
            if line.startswith("hwsim running"):
                break
        assert seen and seen[-1].startswith("hwsim running"), "".join(seen)[-2000:]
        parent.stdin.close()
        parent.wait()
        rest = hwsim.communicate()[0]  # it must stop by itself
    finally:
        guard.cancel()
        parent.kill()
        hwsim.kill()
    assert hwsim.returncode == 0, ("".join(seen) + rest)[-2000:]
    result = json.loads(report.read_text())
    # stopped by the watch, not by a duration, after at least the step it announced (0.05 s)
    assert result["interrupted"] and result["simulated_s"] >= 0.05 - 1e-9, result
