"""The imitation method (seed 000, Fig. 1) as ONE Drake Diagram, built once from a scenario and
simulated for a whole session of learn and pick requests.

    Inbox ─► UtteranceSource ─audio─► SpeechRecognizer* ─► CommandInterpreter ─command─┐
                           └─transcript (text mode) ────────────►┘   ▲ store names    │
    station color/depth/pose ─► SegmenterSystem* ◄─look──────┐       hotwords loop      ▼
      (SelfMask: the gripper's own pixels excluded)          │
                              └segmented─► MatcherSystem* ◄─target─ TaskSupervisor ◄──┘
    station body_poses/camera_pose ─► HandTracker* ─result─►        │ ▲ ▲ motion_status
                 registration_request ─► Registrar* (the store) ─────┤ │
                 plan_request ─► GraspPlanner* ──────────────────────┘ │
                                                 motion_command ─► MotionSystem ─► station
                                                                   ee_pose_command, gripper_command

* the heavy steps, each on its own worker thread (graspdiagram/offload.py): the diagram (and the
station commanding the arm) keeps stepping while they work; each result names the request (and
the frame) it answers. In simulation a result comes out a modelled latency after its request
(WorkLatencies), so runs repeat from their seed; on hardware it comes out when it is ready.

In simulation the station carries the simulated person's hand (a kinematic model) and the hand
tracker is the simulated one (true key points, optional noise); on hardware the tracker is
MediaPipe on the wrist camera's images. Everything that perceives or decides is a LeafSystem
reading and writing ports. What lives outside the diagram's state, declared as such: the Inbox
(where the world outside, a person or a microphone, speaks in; a restored context does not
unsay what was taken) and the object store (written by the Registrar; a restored context does
not unlearn an object).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace

from pydrake.systems.framework import Diagram, DiagramBuilder

from graspdiagram.imitation.messages import plan_requested
from graspdiagram.imitation.meshcat_view import MeshcatView, frame_workspace
from graspdiagram.imitation.motion import MotionConfig, MotionSystem, motion_system_for
from graspdiagram.imitation.registrar import store_registrar
from graspdiagram.imitation.supervisor import SupervisorConfig, TaskSupervisor
from graspdiagram.inbox import Inbox
from graspdiagram.language.speech_system import SPEECH_LATENCY_S, CommandInterpreter, SpeechRecognizer
from graspdiagram.language.utterances import UtteranceSource
from graspdiagram.perception.hands.sim_tracker import SimTrackerConfig
from graspdiagram.offload import OffloadConfig, RequestedWork, Timing
from graspdiagram.perception.hands.system import MEDIAPIPE_LATENCY_S, MediaPipeHandTrackerSystem, SimHandTrackerSystem
from graspdiagram.perception.matcher_system import MATCH_LATENCY_S, Matcher, MatcherConfig, MatcherSystem
from graspdiagram.perception.segmentation.system import SEGMENT_LATENCY_S, SegmenterSystem
from graspdiagram.perception.self_mask import GripperShape, SelfMask
from graspdiagram.scenario import Scenario
from graspdiagram.station import ports
from graspdiagram.station.arms import arm_spec
from graspdiagram.station.factory import make_station

HAND_INSTANCE = "person_hand"


class Voice(enum.Enum):
    AUDIO = "audio"  # clips through Whisper (the paper's path)
    TEXT = "text"  # texts taken as already heard (quick runs, no ASR)


REGISTRATION_LATENCY_S = 0.4  # modelled: registration and its store write, 2 cores (bench registration)
PLANNING_LATENCY_S = 0.02  # modelled: grasp transfer with the clearance search


@dataclass(frozen=True)
class WorkLatencies:
    """Simulated seconds each heavy step takes in a simulation run as fast as it goes (timing
    MODELLED): about what each takes on 2 CPU cores, so that simulated time is what a robot
    would spend, and a run repeats from its seed whatever the machine's speed."""

    speech: float = SPEECH_LATENCY_S
    segmentation: float = SEGMENT_LATENCY_S
    matching: float = MATCH_LATENCY_S
    hand_tracking: float = MEDIAPIPE_LATENCY_S
    registration: float = REGISTRATION_LATENCY_S
    planning: float = PLANNING_LATENCY_S


@dataclass(frozen=True)
class ImitationConfig:
    voice: Voice = Voice.AUDIO
    # When a heavy step's result is visible (graspdiagram/offload.py): None, MODELLED in
    # simulation and REALTIME on hardware (the control loop never waits for one there).
    timing: Timing | None = None
    latencies: WorkLatencies = field(default_factory=WorkLatencies)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    motion: MotionConfig | None = None  # None: the views cover the scenario's workspace
    matcher: MatcherConfig = field(default_factory=MatcherConfig)
    segment_period_s: float = 0.1
    hand_period_s: float = 0.1
    tracker: SimTrackerConfig = field(default_factory=SimTrackerConfig)  # simulation only


@dataclass
class Models:
    """The learned and perceiving parts the diagram wraps (each loaded once by the caller)."""

    store: object  # graspdiagram.store.ObjectStore (or any SupportProvider with name_embeddings)
    encoder: object  # language.semantic.SentenceEncoder
    segmenter: object  # a Segmenter (perception/segmentation)
    cpcvv: object  # learning.cpcvv.match.CPCVVMatcher
    recognizer: object | None = None  # a Recognizer; needed for Voice.AUDIO
    hand_tracker: object | None = None  # MediaPipeHandTracker on hardware (None: default)


@dataclass
class ImitationDiagram:
    """The built diagram and handles on its parts (for sessions, benches and tests)."""

    diagram: Diagram
    station: Diagram
    supervisor: TaskSupervisor
    motion: MotionSystem
    utterances: UtteranceSource
    interpreter: CommandInterpreter
    segmenter: SegmenterSystem
    matcher: MatcherSystem
    inbox: Inbox
    hand_model: str | None  # the simulated person's hand instance (None on hardware)
    voice: Voice  # spoken requests through Whisper, or texts
    timing: Timing  # when the heavy steps' results are visible
    latencies: WorkLatencies  # ... in MODELLED timing, this long after their requests


def build_imitation_diagram(scenario: Scenario, models: Models, config: ImitationConfig | None = None,
                            meshcat=None, hardware: bool = False, hand_model_file: str | None = None,
                            lcm=None) -> ImitationDiagram:
    """The imitation diagram for the scenario's arm. In simulation `hand_model_file` adds the
    simulated person's hand (simulated/hand.py's model) and its tracker; on hardware the station
    speaks on `lcm` (default: the scenario's bus)."""
    cfg = config or ImitationConfig()
    if cfg.voice is Voice.AUDIO and models.recognizer is None:
        raise ValueError("Voice.AUDIO needs models.recognizer")  # a programming error, not a user's
    builder = DiagramBuilder()
    with_hand = not hardware and hand_model_file is not None
    # In simulation the wrist camera renders only when perception reads it: the supervisor looks
    # now and then, and a frame nothing reads costs as much as one that is read.
    station = builder.AddNamedSystem("station", make_station(
        scenario, meshcat, hardware=hardware,
        kinematic_models={HAND_INSTANCE: hand_model_file} if with_hand else None,
        render_on_demand=not hardware, lcm=lcm))
    intrinsics = station.camera_intrinsics

    timing = cfg.timing or (Timing.REALTIME if hardware else Timing.MODELLED)
    lat = cfg.latencies

    def offload(latency_s: float) -> OffloadConfig:
        return OffloadConfig(timing, latency_s)

    inbox = Inbox()
    utterances = builder.AddNamedSystem("utterances", UtteranceSource(inbox))
    interpreter = builder.AddNamedSystem("command_interpreter", CommandInterpreter(
        models.store.name_embeddings, encoder=models.encoder))
    if cfg.voice is Voice.AUDIO:
        speech = builder.AddNamedSystem("speech_recognizer", SpeechRecognizer(models.recognizer,
                                                                              offload=offload(lat.speech)))
        builder.Connect(utterances.GetOutputPort("audio"), speech.GetInputPort("audio"))
        builder.Connect(interpreter.GetOutputPort("known_names"), speech.GetInputPort("hotwords"))
        builder.Connect(speech.GetOutputPort("transcript"), interpreter.GetInputPort("transcript"))
    else:
        builder.Connect(utterances.GetOutputPort("transcript"), interpreter.GetInputPort("transcript"))

    segmenter = builder.AddNamedSystem("segmenter", SegmenterSystem(models.segmenter, intrinsics,
                                                                    period=cfg.segment_period_s,
                                                                    offload=offload(lat.segmentation)))
    for name in (ports.COLOR_IMAGE, ports.DEPTH_IMAGE, ports.CAMERA_POSE):
        builder.Connect(station.GetOutputPort(name), segmenter.GetInputPort(name))
    self_mask = builder.AddNamedSystem("self_mask", SelfMask(station.X_GC, intrinsics, GripperShape.from_envelope(
        arm_spec(scenario.arm).gripper, arm_spec(scenario.arm).max_width)))
    builder.Connect(station.GetOutputPort(ports.DEPTH_IMAGE), self_mask.GetInputPort("depth_image"))
    builder.Connect(station.GetOutputPort(ports.GRIPPER_STATE), self_mask.GetInputPort("gripper_state"))
    builder.Connect(self_mask.GetOutputPort("exclude_mask"), segmenter.GetInputPort("exclude_mask"))
    matcher = builder.AddNamedSystem("matcher", MatcherSystem(Matcher(models.store, models.cpcvv, cfg.matcher),
                                                              offload=offload(lat.matching)))
    builder.Connect(segmenter.GetOutputPort("segmented"), matcher.GetInputPort("segmented"))

    if with_hand:
        plant = station.plant
        tracker = SimHandTrackerSystem(plant, station.kinematic[HAND_INSTANCE], intrinsics,
                                       config=cfg.tracker, period=cfg.hand_period_s, offload=offload(lat.hand_tracking))
        tracker = builder.AddNamedSystem("hand_tracker", tracker)
        builder.Connect(station.GetOutputPort(ports.BODY_POSES), tracker.GetInputPort("body_poses"))
        builder.Connect(station.GetOutputPort(ports.CAMERA_POSE), tracker.GetInputPort("camera_pose"))
    else:
        tracker = builder.AddNamedSystem("hand_tracker", MediaPipeHandTrackerSystem(
            intrinsics, tracker=models.hand_tracker, period=cfg.hand_period_s, offload=offload(lat.hand_tracking)))
        builder.Connect(station.GetOutputPort(ports.COLOR_IMAGE), tracker.GetInputPort("color_image"))
        builder.Connect(station.GetOutputPort(ports.DEPTH_IMAGE), tracker.GetInputPort("depth_image"))

    # the heavy steps the supervisor asks for: registration (the store written there) and planning
    registrar = builder.AddNamedSystem("registrar", RequestedWork(
        "registrar", store_registrar(models.store, encoder=models.encoder, segmenter=models.segmenter),
        cfg.supervisor.period_s, offload(lat.registration)))
    planner = builder.AddNamedSystem("grasp_planner", RequestedWork(
        "grasp_planner", plan_requested, cfg.supervisor.period_s, offload(lat.planning)))
    # grasps are planned for this arm's gripper (its fingers and palm in clutter) and reach
    arm = arm_spec(scenario.arm)
    transfer = replace(cfg.supervisor.transfer, gripper=arm.gripper, arm_reach=arm.reach)
    supervisor = builder.AddNamedSystem("supervisor", TaskSupervisor(models.store, intrinsics,
                                                                     replace(cfg.supervisor, transfer=transfer)))
    builder.Connect(interpreter.GetOutputPort("command"), supervisor.GetInputPort("command"))
    builder.Connect(tracker.GetOutputPort("result"), supervisor.GetInputPort("hand_result"))
    builder.Connect(segmenter.GetOutputPort("segmented"), supervisor.GetInputPort("segmented"))
    builder.Connect(matcher.GetOutputPort("match"), supervisor.GetInputPort("match"))
    builder.Connect(supervisor.GetOutputPort("target_object"), matcher.GetInputPort("target_object"))
    builder.Connect(supervisor.GetOutputPort("look"), segmenter.GetInputPort("look"))
    builder.Connect(supervisor.GetOutputPort("track_hands"), tracker.GetInputPort("enabled"))
    for work, asked, answered in ((registrar, "registration_request", "registration_result"),
                                  (planner, "plan_request", "plan_result")):
        builder.Connect(supervisor.GetOutputPort(asked), work.GetInputPort("request"))
        builder.Connect(work.GetOutputPort("result"), supervisor.GetInputPort(answered))
    for name in (ports.COLOR_IMAGE, ports.DEPTH_IMAGE, ports.CAMERA_POSE):
        builder.Connect(station.GetOutputPort(name), supervisor.GetInputPort(name))

    motion = builder.AddNamedSystem("motion", motion_system_for(scenario, cfg.motion, station.X_GC))
    builder.Connect(supervisor.GetOutputPort("motion_command"), motion.GetInputPort("motion_command"))
    builder.Connect(motion.GetOutputPort("motion_status"), supervisor.GetInputPort("motion_status"))
    builder.Connect(station.GetOutputPort(ports.EE_POSE), motion.GetInputPort(ports.EE_POSE))
    builder.Connect(station.GetOutputPort(ports.GRIPPER_STATE), motion.GetInputPort(ports.GRIPPER_STATE))
    builder.Connect(motion.GetOutputPort(ports.EE_POSE_COMMAND), station.GetInputPort(ports.EE_POSE_COMMAND))
    builder.Connect(motion.GetOutputPort(ports.GRIPPER_COMMAND), station.GetInputPort(ports.GRIPPER_COMMAND))

    if meshcat is not None:
        view = builder.AddNamedSystem("meshcat_view", MeshcatView(meshcat, intrinsics))
        for system, port, into in ((supervisor, "state", "state"), (interpreter, "command", "interpretation"),
                                   (supervisor, "outcome", "outcome"), (matcher, "match", "match"),
                                   (station, ports.DEPTH_IMAGE, "depth_image"),
                                   (station, ports.CAMERA_POSE, "camera_pose"),
                                   (supervisor, "motion_command", "motion_command")):
            builder.Connect(system.GetOutputPort(port), view.GetInputPort(into))
        frame_workspace(meshcat)
    # the station's fault and its reset, as on the single-demo diagram (a hardware station
    # latches a fault until reset; a simulated one never faults)
    builder.ExportInput(station.GetInputPort(ports.FAULT_RESET), ports.FAULT_RESET)
    builder.ExportOutput(station.GetOutputPort(ports.FAULT), ports.FAULT)
    for system, port in ((supervisor, "state"), (supervisor, "outcome"), (supervisor, "request"),
                         (interpreter, "command"), (utterances, "heard"), (matcher, "match")):
        builder.ExportOutput(system.GetOutputPort(port), port if port != "command" else "interpretation")
    diagram = builder.Build()
    diagram.set_name(f"imitation_{scenario.arm}")
    return ImitationDiagram(diagram, station, supervisor, motion, utterances, interpreter, segmenter,
                            matcher, inbox, HAND_INSTANCE if with_hand else None, cfg.voice, timing, lat)
