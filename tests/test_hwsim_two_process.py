"""hwsim and the hardware station in two processes over loopback multicast (DrakeLcm's default
udpm URL), inside a network namespace the test makes (root and `unshare` needed, as on CI)."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import REPO

NAMESPACE_SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"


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
    # On 2 shared cores hwsim, its render thread, the station and other jobs compete: at a load
    # of 3 the status was seen 51-53 ms old now and then, at a load of 6 (hwsim at 0.57x real
    # time) 250 ms. This test checks the two processes work together, so it allows 1 s; the
    # faults tests check the 50 ms limit in one process.
    scenario.write_text(f"arm: {arm}\nhardware: {{status_age_limit: 1.0, gripper_status_age_limit: 1.0, "
                        f"camera_age_limit: 1.0}}\n")
    python = sys.executable
    script = (f"{NAMESPACE_SETUP} && "
              f"{python} -m graspdiagram.cli hwsim --scenario {scenario} --duration 40 > {tmp_path}/hwsim.log 2>&1 & "
              f"peer=$!; {python} tests/hardware_client.py {scenario}; status=$?; kill $peer; wait $peer; exit $status")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(["unshare", "-n", "sh", "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:] + (tmp_path / "hwsim.log").read_text()[-2000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["started"] == "", result
    assert result["faults"] == [""], result
    assert result["moved_m"] > 0.07 and result["error_m"] < 0.003, result
    assert result["gripper_width"] < 0.01, result
    assert result["color"] == [640, 480] and 0.2 < result["depth_centre"] < 0.5, result
    if arm == "panda":
        assert result["latency_ms"]["n"] > 50 and result["latency_ms"]["median"] < 50, result


@pytest.mark.slow
@pytest.mark.skipif(_namespace_reason() is not None, reason=str(_namespace_reason()))
def test_a_single_demo_bench_runs_against_hwsim_in_another_process(tmp_path):
    # bench single-demo --hwsim-process: hwsim is started as a child process; the object is put
    # down and judged over hwsim's world channel, the arm driven over LCM only
    out = tmp_path / "bench.json"
    python = sys.executable
    script = (f"{NAMESPACE_SETUP} && {python} -m graspdiagram.cli bench single-demo --arm panda --set dev "
              f"--trials 1 --objects mug --iterations 100 --hwsim-process --json {out}")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(["unshare", "-n", "sh", "-c", script], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(out.read_text())
    assert result["station"] == "hardware station against hwsim in another process over LCM"
    (row,) = result["rows"]
    assert row["lift_height"] is not None  # judged on the world's true poses, from the other process
    assert row["phase"] in ("done", "failed") and row["sim_seconds"] > 0
