"""The gripper over lcmt_schunk_wsg_command / _status (the Franka Hand; the Gen3's 2F-85 speaks
the same on its own channels), for the arm bridges.

GripperBridge: a command reaches the backend when its target or force changes (the station
repeats its command every 50 ms; a real hand must not restart a grasp each time), and the
status goes out every `status_period`, stamped with the wall clock. Commands carry no expiry:
Drake's SchunkWsgCommandSender stamps the simulation time, and a hand keeps its last command.

GripperWorker: for backends whose gripper calls block until the fingers stop (libfranka's
move and grasp): the newest command runs in a thread, and another thread keeps reading the
state, so the bridge's loop never waits on the hand.
"""

from __future__ import annotations

import logging
import threading
from typing import Callable

from drake import lcmt_schunk_wsg_command, lcmt_schunk_wsg_status

from graspdiagram.drivers.backends import GripperBackend, GripperMeasurement
from graspdiagram.station.hardware.clock import wall_time

log = logging.getLogger("graspdiagram.drivers")

STATUS_PERIOD = 0.02  # s


def wsg_status(measured: GripperMeasurement, utime: int) -> lcmt_schunk_wsg_status:
    message = lcmt_schunk_wsg_status()
    message.utime = utime
    message.actual_position_mm = 1000.0 * measured.width
    message.actual_speed_mm_per_s = 1000.0 * measured.speed
    message.actual_force = measured.force
    return message


class GripperBridge:
    def __init__(self, lcm, backend: GripperBackend, command_channel: str, status_channel: str,
                 status_period: float = STATUS_PERIOD, clock: Callable[[], float] = wall_time):
        self._lcm, self._backend, self._status_channel = lcm, backend, status_channel
        self._period, self._clock = status_period, clock
        self._command: lcmt_schunk_wsg_command | None = None
        self._sent: tuple[float, float] | None = None
        self._next_status = -1e18
        lcm.Subscribe(command_channel, self._on_command)

    def _on_command(self, data: bytes) -> None:
        self._command = lcmt_schunk_wsg_command.decode(data)

    def tick(self) -> None:
        command = self._command
        if command is not None:
            wanted = (command.target_position_mm, command.force)
            if wanted != self._sent:
                log.info("gripper: to %.1f mm with at most %.0f N", *wanted)
                self._backend.command_gripper(max(0.0, wanted[0] * 1e-3), max(0.0, wanted[1]))
                self._sent = wanted
        now = self._clock()
        if now >= self._next_status:
            self._next_status = now + self._period
            message = wsg_status(self._backend.read_gripper(), int(now * 1e6))
            self._lcm.Publish(self._status_channel, message.encode())


class GripperWorker:
    """Runs blocking gripper calls off the bridge's loop. `run(width, force)` executes a
    command (blocking), `read()` returns a GripperMeasurement (blocking until the hand's next
    state); commands arriving while one runs replace any still waiting."""

    def __init__(self, run: Callable[[float, float], None], read: Callable[[], GripperMeasurement],
                 initial: GripperMeasurement):
        self._run, self._read = run, read
        self._latest = initial
        self._pending: tuple[float, float] | None = None
        self._wake = threading.Condition()
        self._stop = False
        self._threads = [threading.Thread(target=self._commands, daemon=True, name="gripper-commands"),
                         threading.Thread(target=self._states, daemon=True, name="gripper-states")]
        for thread in self._threads:
            thread.start()

    def command_gripper(self, width: float, force: float) -> None:
        with self._wake:
            self._pending = (width, force)
            self._wake.notify()

    def read_gripper(self) -> GripperMeasurement:
        return self._latest

    def close(self, timeout: float = 2.0) -> None:
        """Stops both threads (a vendor call under way finishes first, up to `timeout` s): a
        thread left inside a vendor's C++ call when Python exits aborts the process."""
        with self._wake:
            self._stop = True
            self._wake.notify()
        for thread in self._threads:
            thread.join(timeout)

    def _commands(self) -> None:
        while True:
            with self._wake:
                while self._pending is None and not self._stop:
                    self._wake.wait()
                if self._stop:
                    return
                width, force = self._pending
                self._pending = None
            try:
                self._run(width, force)
            except Exception as err:  # a vendor's gripper error must not end the arm's bridge
                log.error("gripper command to %.3f m failed: %s", width, err)

    def _states(self) -> None:
        while not self._stop:
            try:
                self._latest = self._read()
            except Exception as err:
                log.error("gripper state read failed: %s", err)
                return
