"""hwsim and the hardware station in two processes over loopback multicast (DrakeLcm's default
udpm URL), inside a network namespace the test makes (root and `unshare` needed, as on CI).

Both processes run on the wall clock slowed to TIME_SCALE (the scenario's hardware.time_scale):
paced at a tenth of real time, with every stamp, limit and expiry in rehearsal seconds, so the
real limits (50 ms status, 0.1 s expiry) hold while hwsim, its render thread and the diagram
share 2 loaded cores. Measured here beside one busy process (load 4-6): hwsim's status stream
stopped for up to 200-400 ms of wall time now and then (at real time the status was seen 51-53
ms old at a load of 3, 250 ms at a load of 6); at 0.25 that is 50-100 rehearsal ms, at 0.1
20-40. Every bound below is in rehearsal seconds; the timeouts are wall seconds, never bounds.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import REPO

NAMESPACE_SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
TIME_SCALE = 0.1


def wall_timeout(rehearsal_s: float) -> int:
    """A run's wall-clock timeout (never a bound): its start-up, then `rehearsal_s` slowed down."""
    return int(180 + rehearsal_s / TIME_SCALE)


def _namespace_reason() -> str | None:
    if os.geteuid() != 0:
        return "needs root to make a network namespace (unshare -n)"
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "needs unshare and ip (util-linux, iproute2)"
    probe = subprocess.run(["unshare", "-n", "sh", "-c", NAMESPACE_SETUP], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"cannot set up a network namespace here: {probe.stderr.strip()}"
    return None


@pytest.mark.skipif(_namespace_reason() is not None, reason=str(_namespace_reason()))
@pytest.mark.parametrize("arm", ["panda", "gen3"])
def test_the_station_drives_hwsim_in_another_process(tmp_path, arm):
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(f"arm: {arm}\nhardware: {{time_scale: {TIME_SCALE}}}\n")  # the real limits
    python = sys.executable
    script = (f"{NAMESPACE_SETUP} && "
              f"{python} -m graspdiagram.cli hwsim --scenario {scenario} --duration 40 --parent-pid $$ "
              f"--json {tmp_path}/hwsim.json > {tmp_path}/hwsim.log 2>&1 & "
              f"peer=$!; {python} tests/hardware_client.py {scenario}; status=$?; kill $peer; wait $peer; exit $status")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(["unshare", "-n", "sh", "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=wall_timeout(10))
    assert run.returncode == 0, run.stderr[-2000:] + (tmp_path / "hwsim.log").read_text()[-2000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    hwsim = json.loads((tmp_path / "hwsim.json").read_text())
    result["hwsim"] = {k: hwsim[k] for k in ("realtime_factor", "windows_behind", "time_scale")}
    said = json.dumps(result)  # the whole record in every message (pytest shortens a dict)
    assert hwsim["time_scale"] == result["time_scale"] == TIME_SCALE, said  # both sides read the same rate
    assert hwsim["limits"]["status_age_limit"] == 0.05, said
    assert result["started"] == "", said
    assert result["faults"] == [""], said
    assert result["moved_m"] > 0.07 and result["error_m"] < 0.003, said
    assert result["gripper_width"] < 0.01, said
    assert result["color"] == [640, 480] and 0.2 < result["depth_centre"] < 0.5, said
    if arm == "panda":
        assert result["latency_ms"]["n"] > 50 and result["latency_ms"]["median"] < 50, said


def _bench_in_a_namespace(tmp_path, bench_args: str, hardware: str, timeout: int) -> dict:
    """`graspdiagram bench ARGS --scenario S --json P` inside a network namespace with loopback
    multicast, S's hardware section `hardware` (YAML); its JSON."""
    out, scenario = tmp_path / "bench.json", tmp_path / "scenario.yaml"
    scenario.write_text(f"hardware: {hardware}\n")
    script = f"{NAMESPACE_SETUP} && {sys.executable} -m graspdiagram.cli bench {bench_args} --scenario {scenario} --json {out}"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(["unshare", "-n", "sh", "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=timeout)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.slow
@pytest.mark.skipif(_namespace_reason() is not None, reason=str(_namespace_reason()))
def test_a_single_demo_bench_runs_against_hwsim_in_another_process(tmp_path):
    # bench single-demo --hwsim-process: hwsim is started as a child process; the object is put
    # down and judged over hwsim's world channel, the arm driven over LCM only. In real time with
    # the limits relaxed to 1 s, an explicit choice the bench JSON records: the network trains in
    # the diagram's process, whose runner paces the training at real time whatever the
    # time_scale, and on 2 loaded cores the training starves the station past the real limits
    # (a fault latched while training holds the arm through the attempt). So whether the grasp
    # succeeds depends on how well hwsim kept real time here; that the two verdicts agree does not.
    result = _bench_in_a_namespace(tmp_path, "single-demo --arm panda --set dev --trials 1 --objects mug "
                                             "--iterations 100 --hwsim-process", "{rehearsal_age_floor: 1.0}", 900)
    assert result["station"] == "hardware station against hwsim in another process over LCM"
    (hwsim,) = result["hwsim"]
    assert hwsim["time_scale"] == 1.0 and hwsim["limits"]["rehearsal_age_floor"] == 1.0, hwsim  # recorded
    assert hwsim["limits"]["status_age_limit"] == hwsim["limits"]["camera_age_limit"] == 1.0, hwsim
    (row,) = result["rows"]
    assert row["lift_height"] is not None  # judged on the world's true poses, from the other process
    # the robot's own verdict (its gripper, over LCM) and the judge's (hwsim's truth) agree
    assert row["success"] == row["robot_verdict"].startswith("held"), row
    # the arm's commands went out all along, and their gaps are in the JSON
    (control,) = result["control"]["per_object"]
    assert control["publish_gaps"] > 100 and control["publish_gap_ms_max"] >= control["publish_gap_ms_p50"] > 0, control


@pytest.mark.slow
@pytest.mark.skipif(_namespace_reason() is not None, reason=str(_namespace_reason()))
def test_an_imitation_pick_runs_against_hwsim_in_another_process(tmp_path):
    # bench imitation --hwsim-process: the object is taught in simulation (hwsim has no person's
    # hand), then picked by the imitation diagram on the hardware station: its frames, status
    # and commands over LCM only; the layout put down and the pick judged over the world channel
    result = _bench_in_a_namespace(tmp_path, "imitation --arm gen3 --set dev --seed 20 --objects 1 --unlearned 1 "
                                             "--clutter 2 --trials 1 --voice text --hwsim-process",
                                   f"{{time_scale: {TIME_SCALE}}}", wall_timeout(60) + 300)
    hwsim = result["hwsim"]  # hwsim paced at TIME_SCALE by the real limits, as the bench JSON records
    assert hwsim["time_scale"] == TIME_SCALE and hwsim["limits"]["status_age_limit"] == 0.05, hwsim
    assert hwsim["limits"]["rehearsal_age_floor"] == 0.0, hwsim
    assert result["station"].startswith("hardware station against hwsim in another process")
    learn, pick = result["rows"]
    assert learn["intent"] == "learn" and learn["success"], learn
    steps = {s["step"]: s["detail"] for s in pick["steps"]}
    assert "2 segment(s)" in steps.get("segment", ""), pick  # both objects seen in hwsim's frames
    assert steps["match"].startswith("candidate"), pick
    assert pick["success"] and pick["picked"] == pick["instance"], pick  # judged on hwsim's true poses
    assert pick["grip_error_cm"] < 2.0, pick


@pytest.mark.slow
@pytest.mark.skipif(_namespace_reason() is not None, reason=str(_namespace_reason()))
def test_the_imitation_console_picks_a_stored_object_from_hwsim_in_another_process(tmp_path):
    # `demo --hardware` (imitation): the small box taught in simulation into a store on disk;
    # then a typed request, the diagram on the hardware station, hwsim in its own process with
    # the box and a banana on its table. No truth is read: the row is what the robot reports.
    import numpy as np

    from graspdiagram.harness.imitation_setup import simulated_imitation
    from graspdiagram.harness.scenarios import tabletop_scenario
    from graspdiagram.imitation.diagram import ImitationConfig, Voice
    from graspdiagram.imitation.models import load_models
    from graspdiagram.scenario import Scenario
    from graspdiagram.simulated.voice import VoiceMode, person_voice
    from graspdiagram.store import ObjectStore

    store = tmp_path / "objects.db"
    scenario = tabletop_scenario(Scenario(arm="gen3"), ["small_box"])
    sim = simulated_imitation(scenario, load_models(ObjectStore(store), audio=False), person_voice(VoiceMode.TEXT),
                              ImitationConfig(voice=Voice.TEXT))
    sim.session.arrange(sim.person.teach_layout("small_box", np.random.default_rng(0)))
    assert sim.session.learn("small_box").success

    (tmp_path / "scenario.yaml").write_text(
        "arm: gen3\nobjects:\n  - {name: small_box, pose: {xyz: [0.50, 0.04, 0.0], rpy_deg: [0, 0, 30]}}\n"
        "  - {name: banana, pose: {xyz: [0.46, -0.08, 0.0], rpy_deg: [0, 0, -20]}}\n"
        f"hardware: {{time_scale: {TIME_SCALE}}}\n")  # the real limits, in rehearsal seconds
    out = tmp_path / "console.json"
    python = sys.executable
    script = (f"{NAMESPACE_SETUP} && "
              f"{python} -m graspdiagram.cli hwsim --scenario {tmp_path}/scenario.yaml --duration 200 --parent-pid $$ > {tmp_path}/hwsim.log 2>&1 & "
              f"peer=$!; printf 'pick up the small box\\nquit\\n' | {python} -m graspdiagram.cli demo --hardware "
              f"--scenario {tmp_path}/scenario.yaml --store {store} --json {out}; status=$?; "
              f"kill $peer; wait $peer; exit $status")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(["unshare", "-n", "sh", "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=wall_timeout(60))
    assert run.returncode == 0, run.stderr[-3000:] + (tmp_path / "hwsim.log").read_text()[-2000:]
    result = json.loads(out.read_text())
    assert result["station"] == "hardware"
    (row,) = result["rows"]
    assert row["intent"] == "pick" and row["name"] == "small box", row
    assert row["result"] == "done" and "holding" in row["message"], row
    assert row["picked"] is None  # a real lab reads no truth
