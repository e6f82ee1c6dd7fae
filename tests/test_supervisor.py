"""The task supervisor's state machine with fixed input ports (a Simulator on the system alone;
a scripted stand-in answers its motion commands and chooses what the camera sees at each view)."""

import logging
from dataclasses import replace

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from graspdiagram.errors import GraspDiagramError
from graspdiagram.imitation.messages import Motion, MotionStatus, Result, plan_requested
from graspdiagram.imitation.registrar import store_registrar
from graspdiagram.imitation.supervisor import SupervisorConfig, TaskSupervisor
from graspdiagram.language.interpret import Interpretation
from graspdiagram.perception.hands.system import MediaPipeHandTrackerSystem
from graspdiagram.perception.matcher_system import (
    InMemorySupport,
    Matcher,
    MatcherSystem,
    MatchResult,
    MatchStatus,
)
from graspdiagram.offload import RequestedWork, WorkResult, WorkStatus
from graspdiagram.perception.segmentation.system import SegmentedFrame, SegmenterSystem
from graspdiagram.store import ObjectStore
from graspdiagram.values import HandLandmarks
from tests.box_scenes import (
    HAMMER,
    INTRINSICS,
    aligned_rotation,
    camera_above,
    learned_hammer,
    object_pose,
    render,
    scaled,
    segment_of,
    top_grasp,
)

X_OtrueG = top_grasp(-0.03, 0.018)
HERE = object_pose(0.5, 0.1, 1.0)  # where the hammer lies when found


def _hand(points_C=np.zeros((21, 3))):
    return HandLandmarks(np.zeros((21, 2)), np.zeros(21), "Right", 0.9, points_C=points_C)


def _image(rgb, depth):
    w, h = INTRINSICS.width, INTRINSICS.height
    color, d = ImageRgba8U(w, h), ImageDepth32F(w, h)
    color.mutable_data[:, :, :3] = rgb
    color.mutable_data[:, :, 3] = 255
    d.mutable_data[:, :, 0] = depth
    return color, d


class Rig:
    """The supervisor alone; `views[i]` says whether the hammer is in view at view i (0: observe).
    The rig answers as the systems around it would: the segmenter and the Matcher for the look
    asked, the hand tracker with the hands in view now, the Registrar and the grasp planner for
    the work asked (each at once: no latency)."""

    def __init__(self, registrar=None, config=None, views=(True,), motion_ok=True, shape=HAMMER):
        self.hammer = learned_hammer(object_pose(0.45, 0.0, 0.3), camera_above((0.45, 0.0), 0.6), X_OtrueG)
        self.registered = []
        self.registrar = registrar or self._registrar
        self.sup = TaskSupervisor(InMemorySupport([self.hammer]), INTRINSICS,
                                  config or SupervisorConfig(scan_poses=3, grasp_timeout_s=2.0))
        self.sim = Simulator(self.sup)
        self.ctx = self.sim.get_mutable_context()
        self.views, self.motion_ok, self.hands, self.shape = list(views), motion_ok, [], shape
        self.commands, self.seq, self._seen, self._tracked = [], 0, {}, 0
        for port, value in (("command", Interpretation()), ("match", MatchResult(MatchStatus.NO_TARGET)),
                            ("motion_status", MotionStatus()), ("segmented", SegmentedFrame()),
                            ("hand_result", WorkResult()), ("registration_result", WorkResult()),
                            ("plan_result", WorkResult())):
            self._fix(port, value)
        self._see(0)

    def _registrar(self, req):
        self.registered.append(req)
        return self.hammer

    def _fix(self, port, value):
        self.sup.GetInputPort(port).FixValue(self.ctx, value)

    def _see(self, view: int):
        if view not in self._seen:
            self._seen[view] = self._render(view)
        color, d, X_WC, segments, match = self._seen[view]
        t = self.ctx.get_time()
        self._fix("color_image", color)
        self._fix("depth_image", d)
        self._fix("camera_pose", RigidTransform(X_WC))
        look = self.out("look")
        self._fix("segmented", SegmentedFrame(look, t, tuple(segments), d.data[:, :, 0], d.data[:, :, 0], X_WC))
        target = self.out("target_object")
        self._fix("match", replace(match if target == "hammer" else MatchResult(MatchStatus.NO_TARGET), look=look))
        self._tracked += 1
        self._fix("hand_result", WorkResult(WorkStatus.DONE, self._tracked, t, t, list(self.hands)))
        self._answer("registration_request", "registration_result", self.registrar)
        self._answer("plan_request", "plan_result", plan_requested)

    def _answer(self, asked: str, answered: str, work):
        request = self.out(asked)
        if request is None or self.sup.GetInputPort(answered).Eval(self.ctx).sequence == request.sequence:
            return
        t = self.ctx.get_time()
        try:
            result = WorkResult(WorkStatus.DONE, request.sequence, request.time, t, work(request.inputs))
        except GraspDiagramError as err:
            result = WorkResult(WorkStatus.FAILED, request.sequence, request.time, t, reason=f"{err.problem}; {err.fix}")
        self._fix(answered, result)

    def _render(self, view: int):
        present = view < len(self.views) and self.views[view]
        X_WC = camera_above((0.5, 0.1), 0.7, offset=(0.02 * view, 0.0))
        if present:
            segment, depth = segment_of(self.shape, HERE, X_WC)
            rgb = np.zeros(depth.shape + (3,), np.uint8)
            match = MatchResult(MatchStatus.FOUND, 0, segment, 0.97, aligned_rotation(self.hammer, segment),
                                target_name="hammer")
            segments = [segment]
        else:
            depth, _ = render([], HERE, X_WC)
            rgb = np.zeros(depth.shape + (3,), np.uint8)
            segments = []
            match = MatchResult(MatchStatus.NO_CANDIDATES, target_name="hammer")
        return (*_image(rgb, depth), X_WC, segments, match)

    def say(self, intent, obj, match=None, ok=True, message=""):
        self.seq += 1
        self._fix("command", Interpretation(f"{intent} {obj}", intent, obj, match, ok=ok, message=message,
                                            sequence=self.seq))

    def run(self, seconds: float, view_of=None):
        end = self.ctx.get_time() + seconds
        view = 0
        while self.ctx.get_time() < end - 1e-9:
            self.sim.AdvanceTo(min(self.ctx.get_time() + 0.05, end))
            cmd = self.out("motion_command")
            if not self.commands or self.commands[-1].sequence != cmd.sequence:
                self.commands.append(cmd)
            if cmd.kind in (Motion.OBSERVE, Motion.SCAN):
                view = cmd.scan_index
            self._see(view)
            ok = self.motion_ok or cmd.kind is not Motion.GRASP
            self._fix("motion_status", MotionStatus(cmd.sequence, True, ok, "hold",
                                                    "" if ok else "the object slipped"))

    def out(self, name):
        return self.sup.GetOutputPort(name).Eval(self.ctx)


def test_learn_goes_through_every_step_and_registers_once(caplog):
    rig = Rig()
    rig.say("learn", "mug")
    with caplog.at_level(logging.INFO, logger="graspdiagram.supervisor"):
        rig.run(1.0)
        assert rig.out("state") == "wait for grasp" and rig.out("request").name == "mug"
        assert rig.registered == []
        rig.hands = [_hand()]
        rig.run(1.0)
    outcome = rig.out("outcome")
    assert outcome.result is Result.DONE and outcome.message == "learned 'mug'"
    assert [s.step for s in outcome.steps] == ["observe", "object image", "wait for grasp",
                                               "grasp image", "register"]
    assert outcome.steps[2].seconds >= 0.9  # it waited for the hand
    (req,) = rig.registered
    assert req.name == "mug" and len(req.hands) == 1
    assert req.object_view.depth.shape == (INTRINSICS.height, INTRINSICS.width)
    assert rig.out("state") == "idle" and rig.out("request") is None
    assert rig.out("motion_command").kind is Motion.HOLD
    assert [c.kind for c in rig.commands] == [Motion.OBSERVE, Motion.HOLD]
    step_lines = [r for r in caplog.records if " step " in r.getMessage()]
    assert len(step_lines) == len(outcome.steps)


def test_learn_without_a_hand_or_a_name_is_refused_and_nothing_registered():
    rig = Rig()
    rig.say("learn", "mug")
    rig.run(3.0)
    outcome = rig.out("outcome")
    assert outcome.result is Result.REFUSED and "no hand seen" in outcome.message
    rig.say("learn", "  ")
    rig.run(0.2)
    assert rig.out("outcome").result is Result.REFUSED and "name is empty" in rig.out("outcome").message
    assert rig.registered == [] and rig.out("state") == "idle"


def test_a_registration_the_registrar_refuses_is_reported_and_nothing_stored(tmp_path):
    """Production registrar (registration/register.py into a real store): a hand far from the
    object touches nothing."""
    with ObjectStore(tmp_path / "objects.db") as store:
        rig = Rig(registrar=store_registrar(store))
        far = np.array([0.05, 0.0, 0.0])
        hand_C = np.tile(np.array([-0.25, -0.2, 0.6]), (21, 1))
        hand_C[4], hand_C[8] = hand_C[4] - far, hand_C[8] + far  # thumb tip, index tip
        rig.hands = [_hand(hand_C)]
        rig.say("learn", "hammer")
        rig.run(1.0)
        outcome = rig.out("outcome")
        assert outcome.result is Result.REFUSED, outcome
        assert outcome.message.startswith("'hammer' not learned: ")
        assert "hand" in outcome.message and "touches no object" in outcome.message
        assert store.list_objects() == []


def test_pick_goes_from_observe_to_holding_with_the_transferred_grasp():
    rig = Rig(views=(True,))
    rig.say("pick", "the hammer", match="hammer")
    rig.run(1.5)
    outcome = rig.out("outcome")
    assert outcome.result is Result.DONE and outcome.message == "holding 'hammer'"
    assert [s.step for s in outcome.steps] == ["observe", "segment", "match", "grasp transfer",
                                               "approach, grasp, lift, hold"]
    assert [c.kind for c in rig.commands] == [Motion.OBSERVE, Motion.GRASP, Motion.RELEASE, Motion.HOLD]
    assert rig.out("state") == "idle"  # reported at the hold, idle once let go
    grasp_cmd = rig.commands[1]
    expected = HERE @ X_OtrueG
    assert np.linalg.norm(grasp_cmd.plan.X_WG[:3, 3] - expected[:3, 3]) < 0.002
    assert np.allclose(outcome.plan.X_WG, grasp_cmd.plan.X_WG) and len(outcome.looked_at) == 1


def test_pick_of_an_unknown_name_is_refused_with_the_known_names_and_nothing_moves():
    rig = Rig()
    rig.say("pick", "teapot", ok=False, message="unknown object 'teapot'; known objects: hammer")
    rig.run(0.3)
    assert rig.out("outcome").result is Result.REFUSED
    assert rig.out("outcome").message == "unknown object 'teapot'; known objects: hammer"
    rig.say("pick", "teapot", match="teapot")  # matched a name the store no longer has
    rig.run(0.3)
    assert rig.out("outcome").message == "unknown object 'teapot'; known objects: hammer"
    assert [c.kind for c in rig.commands] == [Motion.HOLD] and rig.commands[0].sequence == 0


def test_not_found_after_scanning_every_pose_says_where_it_looked():
    rig = Rig(views=(False, False, False, False))
    rig.say("pick", "hammer", match="hammer")
    rig.run(4.0)
    outcome = rig.out("outcome")
    assert outcome.result is Result.NOT_FOUND
    assert [c.scan_index for c in rig.commands if c.kind is Motion.SCAN] == [1, 2, 3]
    assert len(outcome.looked_at) == 4
    assert outcome.looked_at[0].startswith("the observe pose")
    assert outcome.looked_at[3].startswith("scan pose 3")
    assert "not found; looked at the observe pose (camera at" in outcome.message
    assert not any(c.kind is Motion.GRASP for c in rig.commands)


def test_scan_then_found():
    rig = Rig(views=(False, False, True))
    rig.say("pick", "hammer", match="hammer")
    rig.run(4.0)
    outcome = rig.out("outcome")
    assert outcome.result is Result.DONE, outcome.message
    assert [c.kind for c in rig.commands] == [Motion.OBSERVE, Motion.SCAN, Motion.SCAN, Motion.GRASP,
                                              Motion.RELEASE, Motion.HOLD]
    assert len(outcome.looked_at) == 3 and outcome.looked_at[2].startswith("scan pose 2")
    assert [s.step for s in outcome.steps].count("scan") == 2


def test_a_failed_grasp_is_reported_with_the_motion_systems_reason():
    rig = Rig(motion_ok=False)
    rig.say("pick", "hammer", match="hammer")
    rig.run(1.5)
    outcome = rig.out("outcome")
    assert outcome.result is Result.FAILED and "the object slipped" in outcome.message
    assert [c.kind for c in rig.commands][-2:] == [Motion.RELEASE, Motion.HOLD]  # lets go, whatever it holds


def test_requests_while_busy_are_queued_in_order_and_overflow_is_refused():
    rig = Rig(config=SupervisorConfig(queue_size=2, grasp_timeout_s=30.0))
    rig.say("learn", "mug")
    rig.run(0.5)
    assert rig.out("state") == "wait for grasp"
    rig.say("pick", "hammer", match="hammer")
    rig.run(0.1)
    rig.say("learn", "cup")
    rig.run(0.1)
    assert rig.out("outcome").result is Result.NONE  # both queued, nothing refused
    rig.say("learn", "spoon")
    rig.run(0.1)
    refused = rig.out("outcome")
    assert refused.result is Result.REFUSED and "busy with 'learn mug'" in refused.message
    assert "say it again later" in refused.message
    assert rig.out("state") == "wait for grasp" and rig.out("request").name == "mug"
    rig.hands = [_hand()]
    rig.run(0.5)
    assert rig.out("outcome").message == "learned 'mug'"
    rig.run(1.5)  # the queued pick runs next, then the queued learn
    assert [c.kind for c in rig.commands][:6] == [Motion.OBSERVE, Motion.HOLD, Motion.OBSERVE,
                                                  Motion.GRASP, Motion.RELEASE, Motion.HOLD]
    rig.run(1.0)
    assert [r.name for r in rig.registered] == ["mug", "cup"]
    assert rig.out("outcome").number == 4  # learn mug, the refusal, pick hammer, learn cup


def test_the_size_cue_turns_away_a_look_alike_one_and_a_half_times_longer():
    look_alike = scaled(HAMMER, sx=1.5)
    off = Rig(shape=look_alike)  # the cue is off by default: the look-alike is picked
    off.say("pick", "hammer", match="hammer")
    off.run(1.5)
    assert off.out("outcome").result is Result.DONE
    on = SupervisorConfig(scan_poses=1, size_cue=True)
    rig = Rig(shape=look_alike, config=on, views=(True, True))
    rig.say("pick", "hammer", match="hammer")
    rig.run(2.0)
    outcome = rig.out("outcome")
    assert outcome.result is Result.NOT_FOUND
    assert "similarity" in outcome.steps[2].detail and not any(c.kind is Motion.GRASP for c in rig.commands)
    right = Rig(config=on)
    right.say("pick", "hammer", match="hammer")
    right.run(1.5)
    assert right.out("outcome").result is Result.DONE


def test_the_ports_connect_to_the_perception_systems_in_one_diagram():
    support = InMemorySupport([])
    builder = DiagramBuilder()
    sup = builder.AddSystem(TaskSupervisor(support, INTRINSICS))
    matcher = builder.AddSystem(MatcherSystem(Matcher(support, matcher=object())))
    segmenter = builder.AddSystem(SegmenterSystem(object(), INTRINSICS))
    hands = builder.AddSystem(MediaPipeHandTrackerSystem(INTRINSICS, tracker=object()))
    registrar = builder.AddSystem(RequestedWork("registrar", lambda req: None, 0.05))
    planner = builder.AddSystem(RequestedWork("planner", plan_requested, 0.05))
    builder.Connect(segmenter.GetOutputPort("segmented"), sup.GetInputPort("segmented"))
    builder.Connect(sup.GetOutputPort("look"), segmenter.GetInputPort("look"))
    builder.Connect(segmenter.GetOutputPort("segmented"), matcher.GetInputPort("segmented"))
    builder.Connect(sup.GetOutputPort("target_object"), matcher.GetInputPort("target_object"))
    builder.Connect(matcher.GetOutputPort("match"), sup.GetInputPort("match"))
    builder.Connect(hands.GetOutputPort("result"), sup.GetInputPort("hand_result"))
    builder.Connect(sup.GetOutputPort("track_hands"), hands.GetInputPort("enabled"))
    for work, asked, answered in ((registrar, "registration_request", "registration_result"),
                                  (planner, "plan_request", "plan_result")):
        builder.Connect(sup.GetOutputPort(asked), work.GetInputPort("request"))
        builder.Connect(work.GetOutputPort("result"), sup.GetInputPort(answered))
    diagram = builder.Build()  # no algebraic loop: every output reads held state
    context = diagram.CreateDefaultContext()
    sup_context = sup.GetMyContextFromRoot(context)
    assert sup.GetInputPort("match").Eval(sup_context).status is MatchStatus.NO_TARGET
    assert sup.GetInputPort("segmented").Eval(sup_context).segments == ()
    assert sup.GetOutputPort("state").Eval(sup_context) == "idle"


def test_a_request_said_again_while_it_runs_or_waits_is_carried_out_once():
    rig = Rig(config=SupervisorConfig(queue_size=3, grasp_timeout_s=30.0))
    rig.say("learn", "mug")
    rig.run(0.5)
    rig.say("learn", "mug")  # said again while it waits for the grasp
    rig.run(0.1)
    repeat = rig.out("outcome")
    assert repeat.result is Result.REPEATED and "carried out once" in repeat.message
    rig.say("pick", "hammer", match="hammer")
    rig.run(0.1)
    rig.say("pick", "hammer", match="hammer")  # said again while it waits in the queue
    rig.run(0.1)
    assert rig.out("outcome").result is Result.REPEATED and "is waiting" in rig.out("outcome").message
    assert [r.name for r in rig.sup.state(rig.ctx).queue] == ["hammer"]  # one, never two
    rig.hands = [_hand()]
    rig.run(4.0)
    kinds = [c.kind for c in rig.commands]
    assert len(rig.registered) == 1 and kinds.count(Motion.GRASP) == 1  # each done once
    assert rig.out("state") == "idle" and rig.sup.state(rig.ctx).queue == ()


def test_a_refused_request_said_again_is_a_new_request_done_once():
    rig = Rig()
    rig.say("pick", "hamer", ok=False, message="unknown object 'hamer'; known objects: hammer")
    rig.run(0.1)
    assert rig.out("outcome").result is Result.REFUSED
    rig.say("pick", "hammer", match="hammer")  # the person says it again, heard right this time
    rig.run(3.0)
    assert rig.out("outcome").result is Result.DONE and rig.out("outcome").request.name == "hammer"
    assert [c.kind for c in rig.commands].count(Motion.GRASP) == 1
    assert rig.sup.state(rig.ctx).queue == ()


def test_a_question_answered_by_saying_the_request_again_is_one_request():
    # "did you say 'mug'?" is no request; the person answers by saying it again: one learn
    rig = Rig(config=SupervisorConfig(grasp_timeout_s=30.0))
    rig.seq += 1
    rig._fix("command", Interpretation("learn the mug", "confirm", "mug", ok=False, message="did you say 'mug'?",
                                       sequence=rig.seq, confirms="learn"))
    rig.run(0.1)
    assert rig.out("state") == "idle" and rig.out("outcome").result is Result.NONE
    rig.say("learn", "mug")
    rig.run(0.5)
    rig.hands = [_hand()]
    rig.run(1.0)
    assert rig.out("outcome").message == "learned 'mug'" and len(rig.registered) == 1
    assert rig.sup.state(rig.ctx).queue == () and rig.out("state") == "idle"
