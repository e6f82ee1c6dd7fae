"""The station side of the two-process rehearsal: drives `graspdiagram hwsim` in another process
over LCM (run by tests/test_hwsim_two_process.py inside a network namespace).

python tests/hardware_client.py SCENARIO: waits until every stream has flowed for a second
without a fault (a start-up fault is reset), moves the grasp frame, closes the gripper, reads
camera frames; prints one JSON line (errors, latency, faults). It runs at the scenario's
hardware.time_scale, as hwsim does, and every age and latency it reports is in the station's
clock's (rehearsal) seconds; the wall-clock figures are marked _wall.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from drake import lcmt_jaco_command, lcmt_jaco_status, lcmt_panda_command, lcmt_panda_status
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from graspdiagram.scenario import load_scenario
from graspdiagram.station import ports
from graspdiagram.station.hardware.clock import utime
from graspdiagram.station.factory import make_station

STARTUP_TIMEOUT_S = 120.0  # wall s for hwsim beside it to start (a timeout, not a bound)
# Simulated s every stream must have flowed without a fault before the motion: hwsim's start
# (its renderer's first frames, both processes' first messages) is over by then.
SETTLE_S = 1.0
TYPES = {"panda": (lcmt_panda_command, lcmt_panda_status), "gen3": (lcmt_jaco_command, lcmt_jaco_status)}


def main(path: str) -> dict:
    scenario = load_scenario(path)
    station = make_station(scenario, hardware=True)
    clock = station.clock  # the scenario's: the wall clock at hardware.time_scale
    command_type, status_type = TYPES[scenario.arm]
    sent, echoed = {}, []
    station.lcm.Subscribe(station.channels.arm_command, lambda d: _sent(sent, command_type.decode(d)))
    station.lcm.Subscribe(station.channels.arm_status, lambda d: echoed.append((clock.now(None), status_type.decode(d))))
    simulator = Simulator(station)
    simulator.set_target_realtime_rate(scenario.hardware.time_scale)
    context = station.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    simulator.Initialize()
    startup_faults = set()
    deadline, clean_since = time.time() + STARTUP_TIMEOUT_S, None
    while time.time() < deadline:  # until every stream has flowed for SETTLE_S; a start-up fault is reset
        simulator.AdvanceTo(context.get_time() + 0.1)
        fault = station.GetOutputPort(ports.FAULT).Eval(context)
        if not fault:
            clean_since = context.get_time() if clean_since is None else clean_since
            if context.get_time() - clean_since >= SETTLE_S - 1e-9:
                break
            continue
        clean_since = None
        startup_faults.add(fault)
        reset = 0.0 if fault.startswith("waiting") else 1.0 - station.GetInputPort(ports.FAULT_RESET).Eval(context)[0] \
            if station.GetInputPort(ports.FAULT_RESET).HasValue(context) else 1.0
        station.GetInputPort(ports.FAULT_RESET).FixValue(context, [reset])
    started = station.GetOutputPort(ports.FAULT).Eval(context)
    X0 = RigidTransform(station.GetOutputPort(ports.EE_POSE).Eval(context))
    target = RigidTransform(X0.rotation(), X0.translation() + [0.05, 0.05, -0.05])
    station.GetInputPort(ports.EE_POSE_COMMAND).FixValue(context, target)
    station.GetInputPort(ports.GRIPPER_COMMAND).FixValue(context, [0.0, 40.0])
    motion_utime = utime(clock, None)  # holds before this repeat the position hwsim starts at
    faults, fault_at = set(), None
    t_end = context.get_time() + 2.5
    slowest_chunk = 0.0
    while context.get_time() < t_end:
        wall = time.time()
        simulator.AdvanceTo(min(t_end, context.get_time() + 0.05))
        slowest_chunk = max(slowest_chunk, time.time() - wall)
        fault = station.GetOutputPort(ports.FAULT).Eval(context)
        if fault and fault_at is None:
            fault_at = clock.now(None) - motion_utime * 1e-6
        faults.add(fault)
    X = station.GetOutputPort(ports.EE_POSE).Eval(context)
    color = station.GetOutputPort(ports.COLOR_IMAGE).Eval(context)
    depth = station.GetOutputPort(ports.DEPTH_IMAGE).Eval(context)
    ages = np.array([arrived - status.utime * 1e-6 for arrived, status in echoed])
    arrivals = np.array([arrived for arrived, _ in echoed])
    gaps = np.diff(arrivals)
    latency = []
    if scenario.arm == "panda":  # the status echoes the target it tracks
        seen = set()
        for arrived, status in echoed:
            key = tuple(status.joint_position_desired)
            if key in sent and sent[key] > motion_utime and key not in seen:
                seen.add(key)
                latency.append(arrived - sent[key] * 1e-6)
    return {
        "started": started, "startup_faults": sorted(startup_faults), "faults": sorted(faults), "error_m": float(np.linalg.norm(X.translation() - target.translation())),
        "moved_m": float(np.linalg.norm(X.translation() - X0.translation())),
        "gripper_width": float(station.GetOutputPort(ports.GRIPPER_STATE).Eval(context)[0]),
        "color": [color.width(), color.height()], "depth_centre": float(depth.data[depth.height() // 2, depth.width() // 2, 0])
        if depth.width() else None,
        "status_age_at_handling_ms": {"median": 1e3 * float(np.median(ages)), "p99": 1e3 * float(np.percentile(ages, 99)),
                                       "max": 1e3 * float(ages.max())},
        "status_gap_max_ms": 1e3 * float(gaps.max()),
        "status_gaps_over_20ms": [[round(float(arrivals[k + 1]) - motion_utime * 1e-6, 3), round(1e3 * float(gaps[k]), 1)]
                                  for k in np.flatnonzero(gaps > 0.02)],  # [s after the motion began, ms]
        "fault_after_motion_s": fault_at,
        "slowest_50ms_chunk_s_wall": slowest_chunk,
        "time_scale": scenario.hardware.time_scale,
        "status_gap_max_after_motion_s": float(echoed[int(np.argmax(gaps))][0] - motion_utime * 1e-6),
        "latency_ms": {"n": len(latency), "median": 1e3 * float(np.median(latency)) if latency else None,
                       "p99": 1e3 * float(np.percentile(latency, 99)) if latency else None},
    }


def _sent(sent: dict, message) -> None:
    positions = getattr(message, "joint_position", [])
    sent.setdefault(tuple(positions), message.utime)


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
