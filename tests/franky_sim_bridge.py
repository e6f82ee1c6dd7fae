"""Run by tests/test_drivers.py with a Python that holds franky-sim, drake and the backend's
binding: franky-control or pylibfranka (`make test-extras` builds .venv-franky with all of them;
the two bindings share that environment but never one process, each bundling its libfranka).
Starts franky-sim, a Franka protocol server, on a loopback address; drives the Panda bridge
(through the named backend, libfranka's realtime check set to ignore) with LCM commands as the
hardware station sends them, at 100 Hz with wall-clock stamps, while the bridge runs at 1 kHz;
prints what came back as one JSON line.

usage: python tests/franky_sim_bridge.py HOST [franky|pylibfranka]
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from drake import lcmt_panda_status, lcmt_schunk_wsg_command, lcmt_schunk_wsg_status
from pydrake.lcm import DrakeLcm

from graspdiagram.drivers.franka import open_panda_backend
from graspdiagram.drivers.panda import PandaBridge
from graspdiagram.station.hardware.clock import wall_utime
from graspdiagram.station.hardware.panda import position_command

FRANKA_PORT = 1337


def wait_for_server(host: str, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            socket.create_connection((host, FRANKA_PORT), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError(f"franky-sim did not listen on {host}:{FRANKA_PORT}")


def run(lcm, bridge, seconds: float, command=None, stamp_age: float = 0.0, hand=None) -> None:
    """Ticks the bridge at 1 kHz for `seconds`, publishing `command` (joint positions) and
    `hand` (width m, force N) every 10 ms, stamped `stamp_age` s in the past."""
    start = next_tick = time.monotonic()
    last_command = -1.0
    while time.monotonic() - start < seconds:
        now = time.monotonic()
        if now - last_command >= 0.01:
            last_command = now
            if command is not None:
                message = position_command(command)
                message.utime = wall_utime() - int(stamp_age * 1e6)
                lcm.Publish("PANDA_COMMAND", message.encode())
            if hand is not None:
                wsg = lcmt_schunk_wsg_command()
                wsg.target_position_mm, wsg.force = 1000.0 * hand[0], hand[1]
                lcm.Publish("PANDA_HAND_COMMAND", wsg.encode())
        lcm.HandleSubscriptions(0)
        bridge.tick()
        next_tick += 0.001
        time.sleep(max(0.0, next_tick - time.monotonic()))


def main(host: str, backend_name: str = "franky") -> None:
    server = subprocess.Popen([str(Path(sys.executable).parent / "franky-sim"), "-s", "mujoco", "--hostname", host],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    backend = None
    try:
        wait_for_server(host)
        lcm = DrakeLcm("memq://")
        backend = open_panda_backend(backend_name, host)
        bridge = PandaBridge(lcm, backend)
        status, hand_status = [], []
        lcm.Subscribe("PANDA_STATUS", lambda data: status.append(lcmt_panda_status.decode(data)))
        lcm.Subscribe("PANDA_HAND_STATUS", lambda data: hand_status.append(lcmt_schunk_wsg_status.decode(data)))
        result = {"backend": type(backend).__name__}
        run(lcm, bridge, 0.3)
        lcm.HandleSubscriptions(0)
        q0 = np.array(status[-1].joint_position)
        result["q0"], result["hold_condition"] = q0.tolist(), bridge.condition.text
        target = q0 + np.array([0.15, 0.0, 0.0, 0.1, 0.0, 0.0, -0.1])
        count = len(status)
        run(lcm, bridge, 3.0, command=target, hand=(0.02, 30.0))
        lcm.HandleSubscriptions(0)
        result["target"], result["q_moved"] = target.tolist(), list(status[-1].joint_position)
        result["desired_moved"], result["move_condition"] = list(status[-1].joint_position_desired), bridge.condition.text
        result["status_rate_hz"] = (len(status) - count) / 3.0
        result["control_mode"], result["robot_mode"] = status[-1].control_mode, status[-1].robot_mode
        result["hand_width_closed"] = hand_status[-1].actual_position_mm / 1000.0
        stale_target = target + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        run(lcm, bridge, 1.0, command=stale_target, stamp_age=0.2, hand=(0.07, 0.0))
        lcm.HandleSubscriptions(0)
        result["q_after_stale"], result["stale_condition"] = list(status[-1].joint_position), bridge.condition.text
        result["desired_after_stale"] = list(status[-1].joint_position_desired)
        run(lcm, bridge, 1.5, hand=(0.07, 0.0))
        lcm.HandleSubscriptions(0)
        result["hand_width_opened"] = hand_status[-1].actual_position_mm / 1000.0
        # the longest wait between two PANDA_STATUS while the hand moved (a blocking hand call in the
        # bridge's loop shows here, as the arm's missed cycles would)
        stamps = np.array([message.utime for message in status[count:]]) * 1e-6
        result["status_max_gap_s"] = float(np.max(np.diff(stamps)))
        print(json.dumps(result), flush=True)
    finally:
        if backend is not None:
            backend.close()
        server.terminate()
        server.wait(timeout=10)


if __name__ == "__main__":
    main(*sys.argv[1:3])
