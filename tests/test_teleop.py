"""The meshcat operator: sliders drive the gripper, buttons record a demonstration."""

import struct

import pytest

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scenario import ObjectPlacement, Pose, Scenario
from graspdiagram.harness import teleop


def _msgpack_map(fields: dict) -> bytes:
    """The few msgpack shapes meshcat's browser messages use (short strings, floats)."""
    out = bytes([0x80 | len(fields)])
    for key, value in fields.items():
        for item in (key, value):
            if isinstance(item, str):
                data = item.encode()
                out += bytes([0xA0 | len(data)]) + data if len(data) < 32 else bytes([0xD9, len(data)]) + data
            else:
                out += b"\xcb" + struct.pack(">d", float(item))
    return out


@pytest.fixture(scope="module")
def meshcat():
    from pydrake.geometry import Meshcat

    return Meshcat()


def test_buttons_record_a_demonstration(meshcat):
    scenario = Scenario(arm="panda", objects=[ObjectPlacement("small_box", pose=Pose([0.5, 0.0, 0.0]))])
    script = [  # (sim time, message): the operator's clicks, played on meshcat's thread
        (0.5, {"type": "button", "name": teleop.FINISH_BUTTON}),  # too early: nothing recorded
        (0.6, {"type": "button", "name": teleop.HOVER_BUTTON}),
        (0.7, {"type": "slider", "name": "z", "value": 0.24}),
        (2.0, {"type": "button", "name": teleop.GRASP_BUTTON}),
        (2.2, {"type": "button", "name": teleop.FINISH_BUTTON}),
    ]

    def play(t):
        while script and script[0][0] <= t:
            meshcat._InjectWebsocketMessage(_msgpack_map(script.pop(0)[1]))

    demo = teleop.record_demonstration_interactive(scenario, "small_box", meshcat, timeout=60, on_poll=play)
    assert demo.object_name == "small_box" and demo.arm == "panda"
    assert demo.hover_rgb.shape == (480, 640, 3) and demo.hover_rgb.std() > 1
    # The z slider moved the gripper down between the two recordings.
    assert demo.X_WGrasp[2, 3] < demo.X_WHover[2, 3] - 0.005
    assert demo.extra["operator"] == "meshcat"
    assert teleop.HOVER_BUTTON not in meshcat.GetButtonNames()  # cleaned up


def test_an_abandoned_session_times_out_with_a_clear_error(meshcat):
    scenario = Scenario(arm="panda", objects=[ObjectPlacement("small_box", pose=Pose([0.5, 0.0, 0.0]))])
    with pytest.raises(GraspDiagramError, match="not finished"):
        teleop.record_demonstration_interactive(scenario, "small_box", meshcat, timeout=1.0)
