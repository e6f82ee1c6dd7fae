"""hwsim's start: its cameras' first frames before its arm's driver speaks.

A camera's first frame starts the renderer (EGL, shaders: half a second and more on a loaded
machine), and the simulation waits for it at that frame's output time. Were the arm's status
flowing by then, the station would take the pause for a stopped driver and latch a fault. So
hwsim first runs through every camera's first frame, unpaced, with the arm's status silent, as
a driver that has not started yet: the station only waits, then every stream flows.
"""

from __future__ import annotations

from pydrake.systems.analysis import Simulator

from graspdiagram.hwsim.peer import HwSim

AFTER_FRAME_S = 0.002  # past the first frame's publish event


def through_first_frames(simulator: Simulator, peer: HwSim) -> float:
    """Advances through every camera's first published frame with the arm's status silent;
    returns the simulated seconds it took (0 without cameras)."""
    offsets = [c.capture_offset + c.output_delay for c in peer.scenario.cameras.values()]
    if not offsets:
        return 0.0
    context = simulator.get_mutable_context()
    start = context.get_time()
    peer.inject(context, status_stopped=True)
    simulator.set_target_realtime_rate(0.0)
    simulator.AdvanceTo(start + max(offsets) + AFTER_FRAME_S)
    peer.inject(context, status_stopped=False)
    return context.get_time() - start
