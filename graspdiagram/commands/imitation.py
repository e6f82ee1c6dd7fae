"""`graspdiagram bench imitation`, and the loading of the imitation method's models that the
imitation demo shares with it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from graspdiagram.bench.sets import choose_set, imitation_sets
from graspdiagram.commands.options import (
    Output,
    add_arm_option,
    add_json_option,
    add_scenario_option,
    add_set_option,
    check_range,
)
from graspdiagram.errors import GraspDiagramError

VOICES = ("clips", "espeak", "text")


def register(sub, bench_sub) -> None:
    bench = bench_sub.add_parser("imitation", help="teach N objects by voice and demonstration, then T spoken "
                                                   "picks in clutter (one imitation diagram)")
    add_arm_option(bench, required=True)
    add_scenario_option(bench, "the default scenario; its arm is replaced by --arm")
    add_set_option(bench, {n: s.set for n, s in imitation_sets().items()})
    bench.add_argument("--models", type=Path, help="a folder of .sdf/.urdf objects instead of the set's "
                                                   "(makes the set external)")
    bench.add_argument("--objects", type=int, default=15, help="objects taught (at most the set's; default 15)")
    bench.add_argument("--trials", type=int, default=100, help="spoken pick requests")
    bench.add_argument("--seed", type=int, default=0, help="first seed, counted from the set's first")
    bench.add_argument("--clutter", type=int, default=5, help="objects on the table per trial")
    bench.add_argument("--unlearned", type=int, default=3, help="objects never taught that share the table")
    bench.add_argument("--voice", choices=VOICES, default="clips",
                       help="clips: the shipped espeak-ng WAVs (espeak-ng synthesises objects without "
                            "clips); espeak: synthesise every request; text: no speech recognition")
    bench.add_argument("--size-cue", choices=["on", "off"], default="off",
                       help="turn away matches whose metric size from depth differs from the stored one")
    bench.add_argument("--grasp-clearance", choices=["on", "off"], default="on",
                       help="move a grasp whose fingers or palm would strike a neighbour to a nearby one "
                            "that clears it (off: the transferred grasp as it is)")
    bench.add_argument("--hwsim-process", action="store_true",
                       help="teach in simulation, then run the picks on the hardware station against graspdiagram "
                            "hwsim started in ANOTHER process, on the scenario's LCM bus (hardware.lcm_url; the "
                            "default udpm URL needs a multicast route), in real time")
    bench.add_argument("--plot", type=Path, help="PNG: confusion matrix and per-object success "
                                                 "(default: beside the JSON file)")
    add_json_option(bench, "the results", required=True)
    bench.set_defaults(func=run_bench_imitation)


def load_models(store, voice: str, whisper_dir: str | None = None):
    """Every model the imitation diagram wraps, loaded once (and warmed up, so the first request
    is not charged for loading them)."""
    import numpy as np

    from graspdiagram.imitation.diagram import Models
    from graspdiagram.language.rescore import make_recognizer
    from graspdiagram.language.semantic import SentenceEncoder
    from graspdiagram.learning.cpcvv.match import CPCVVMatcher
    from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter

    encoder = SentenceEncoder()
    encoder.encode(["warm up"])
    cpcvv = CPCVVMatcher.from_weights()
    cpcvv.support_features(np.zeros((64, 64, 3), np.uint8), np.ones((64, 64), bool))
    recognizer = make_recognizer(model_dir=whisper_dir) if voice != "text" else None
    return Models(store, encoder, TabletopSegmenter(), cpcvv, recognizer=recognizer)


def person_voice(voice: str):
    """The simulated person's voice for --voice."""
    from graspdiagram.bench.voice import espeak_path, synthesize
    from graspdiagram.language.voice_clips import load_manifest
    from graspdiagram.simulated.voice import PersonVoice, VoiceMode

    mode = VoiceMode(voice)
    if mode is VoiceMode.ESPEAK and espeak_path() is None:
        raise GraspDiagramError("--voice espeak needs espeak-ng", "install it (make system-deps) or use --voice clips")
    manifest = load_manifest() if mode is not VoiceMode.TEXT else None
    return PersonVoice(mode, manifest=manifest, synthesize=synthesize if espeak_path() else None)


def _chosen(args):
    from graspdiagram.data.model_files import DESCRIBED_SUFFIXES, discover_models
    from graspdiagram.simulated.scenes import renderable_random_urdf

    user = None
    if args.models is not None:
        user = [str(m.path) for m in discover_models(args.models) if m.path.suffix.lower() in DESCRIBED_SUFFIXES]
        # the renderer refuses OBJ meshes without normals (pybullet's random_urdfs have none)
        user = [renderable_random_urdf(p) if p.endswith(".urdf") else p for p in user]
    return choose_set(imitation_sets(), args.set, args.seed, args.trials, user_objects=user)


def run_bench_imitation(args: argparse.Namespace) -> int:
    import tempfile

    from graspdiagram.bench.imitation import ImitationBenchConfig, run_imitation_bench
    from graspdiagram.imitation.diagram import ImitationConfig
    from graspdiagram.scenario import scenario_from
    from graspdiagram.simulated.voice import VoiceMode
    from graspdiagram.store import ObjectStore

    check_range("objects", args.objects, 1)
    check_range("trials", args.trials, 1)
    check_range("clutter", args.clutter, 1)
    chosen = _chosen(args)
    learned = min(args.objects, len(chosen.objects))
    base = scenario_from(args.scenario, args.arm)
    out = Output(args.json)
    out.say(chosen.set.announce())
    voice = person_voice(args.voice)
    config = ImitationBenchConfig(trials=args.trials, clutter=args.clutter, unlearned=args.unlearned,
                                  voice=VoiceMode(args.voice),
                                  imitation=ImitationConfig(supervisor=supervisor_config(args)))
    plot = args.plot or (Path(args.json).with_suffix(".png") if args.json not in (None, "-") else None)
    with tempfile.TemporaryDirectory(prefix="graspdiagram-imitation-") as tmp:
        store = ObjectStore(Path(tmp) / "objects.db")
        models = load_models(store, args.voice)
        report = run_imitation_bench(base, chosen, learned, models, config, manifest=voice.manifest,
                                     synthesize=voice.synthesize, progress=sys.stderr.isatty(), plot=plot,
                                     hwsim_picks=args.hwsim_process)
    report.update(size_cue=args.size_cue, grasp_clearance=args.grasp_clearance)
    out.say(format_summary(report))
    out.write(report)
    return 0


def supervisor_config(args: argparse.Namespace):
    """The task supervisor's settings that bench imitation's options choose."""
    from graspdiagram.imitation.grasp_transfer import GraspTransferConfig
    from graspdiagram.imitation.supervisor import SupervisorConfig

    transfer = GraspTransferConfig() if args.grasp_clearance == "on" else GraspTransferConfig(clearance=None)
    return SupervisorConfig(size_cue=args.size_cue == "on", transfer=transfer)


def format_summary(report: dict) -> str:
    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    lines = [
        f"imitation on {report['arm']}: {report['learned']}/{report['learned_requested']} objects learned, "
        f"{f(report['success_rate'], '.1%')} of {report['trials']} spoken picks",
        f"  grip error median {f(report['grip_error_cm_median'], '.2f')} cm, p90 {f(report['grip_error_cm_p90'], '.2f')} cm",
        f"  learn {f(report['learn_seconds_median'], '.2f')} s, locate {f(report['locate_seconds_median'], '.2f')} s, "
        f"request to lift {f(report['request_to_lift_seconds_median'], '.1f')} s (medians, wall clock)",
        f"  scans per request {f(report['scans_per_request'], '.2f')}",
    ]
    for why, n in report["failures"].items():
        lines.append(f"  {n} x {why}")
    return "\n".join(lines)


def run_imitation_demo(args: argparse.Namespace) -> int:
    """`graspdiagram demo --method imitation`: the DemoScript in one imitation diagram, meshcat
    unless --headless; a fresh object store unless --store names one."""
    import tempfile

    from graspdiagram.bench.imitation import bench_scenario
    from graspdiagram.imitation.demo import DemoScript, results_table, run_demo_script
    from graspdiagram.imitation.diagram import ImitationConfig, Voice, build_imitation_diagram
    from graspdiagram.imitation.session import ImitationSession
    from graspdiagram.scenario import scenario_from
    from graspdiagram.simulated.hand import hand_model_path
    from graspdiagram.simulated.person import SimulatedPerson
    from graspdiagram.simulated.voice import check_recording
    from graspdiagram.store import ObjectStore

    voice_name = args.voice or "clips"
    if voice_name == "mic":
        raise GraspDiagramError("--voice mic listens to you on the real arm: in simulation the simulated person speaks",
                                "use --voice clips or text (add --say FILE for your own recording), or --hardware")
    recordings = tuple(str(check_recording(p)) for p in args.say)
    script = DemoScript(seed=args.seed, recordings=recordings)
    base = scenario_from(args.scenario, args.arm or (None if args.scenario else "gen3"))
    scenario = bench_scenario(base, list(script.objects))
    out = Output(args.json)
    meshcat = None
    if not args.headless:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        out.say(f"meshcat: {meshcat.web_url()}  (the controls panel shows what the robot heard and does)")
    with tempfile.TemporaryDirectory(prefix="graspdiagram-demo-") as tmp:
        store = ObjectStore(args.store or Path(tmp) / "objects.db")
        out.say(f"loading the models (voice: {voice_name}) ...")
        models = load_models(store, voice_name)
        voice = person_voice(voice_name)
        config = ImitationConfig(voice=Voice.TEXT if voice_name == "text" else Voice.AUDIO)
        built = build_imitation_diagram(scenario, models, config, meshcat=meshcat,
                                        hand_model_file=str(hand_model_path()))
        person = SimulatedPerson(built.station, built.hand_model, scenario.placement.workspace, voice)
        session = ImitationSession(built, scenario, person, watched=meshcat is not None)
        rows = run_demo_script(session, person, script, out.say)
    out.say(results_table(rows))
    picks = [r for r in rows if r.intent == "pick"]
    out.write({"method": "imitation", "arm": scenario.arm, "voice": voice_name,
               "picks_ok": sum(r.success for r in picks), "picks": len(picks),
               "rows": [r.as_dict() for r in rows]})
    return 0


def run_imitation_console(args: argparse.Namespace) -> int:
    """`graspdiagram demo --hardware` (imitation): the imitation diagram on the hardware station,
    requests from the console (typed, or the microphone), the object store on disk."""
    from functools import partial

    from graspdiagram.imitation.console import ConsoleRequests, ConsoleVoice, run_console
    from graspdiagram.imitation.demo import results_table
    from graspdiagram.imitation.diagram import ImitationConfig, Voice, build_imitation_diagram
    from graspdiagram.imitation.session import ImitationSession
    from graspdiagram.imitation.tables import LabTable
    from graspdiagram.language.audio import load_audio, record_microphone
    from graspdiagram.paths import default_store_path
    from graspdiagram.scenario import scenario_from
    from graspdiagram.simulated.voice import check_recording
    from graspdiagram.store import ObjectStore

    voice = ConsoleVoice(args.voice or "text") if args.voice != "clips" else None
    if voice is None:
        raise GraspDiagramError("--voice clips plays the simulated person's clips: on the real arm the requests are yours",
                                "use --voice text (type each request) or --voice mic (press Enter, then speak)")
    check_range("listen-s", args.listen_s, 0, low_open=True)
    recordings = [load_audio(check_recording(p)) for p in args.say]
    audio = voice is ConsoleVoice.MIC or bool(recordings)
    if recordings and voice is ConsoleVoice.TEXT:
        raise GraspDiagramError("--say plays recordings through Whisper, which --voice text leaves out",
                                "add --voice mic (your recordings first, then the microphone)")
    out = Output(args.json)
    scenario = scenario_from(args.scenario, args.arm or (None if args.scenario else "gen3"))
    store_path = args.store or default_store_path()
    out.say(f"object store {store_path}; loading the models ...")
    models = load_models(ObjectStore(store_path), "clips" if audio else "text")
    built = build_imitation_diagram(scenario, models, ImitationConfig(voice=Voice.AUDIO if audio else Voice.TEXT),
                                    hardware=True)
    session = ImitationSession(built, scenario, None, table=LabTable())
    out.say(f"hardware station on {scenario.hardware.lcm_url or 'the default LCM bus'}: waiting for the arm ...")
    session.start()
    known = ", ".join(models.store.object_names()) or "none yet"
    out.say(f"ready (known objects: {known}). " + ("Press Enter, then speak" if voice is ConsoleVoice.MIC
                                                  else "Type a request") + ", e.g. 'learn the mug' or "
            "'pick up the mug'; 'quit' to stop.")
    record = partial(record_microphone, args.listen_s) if voice is ConsoleVoice.MIC else None
    requests = ConsoleRequests(sys.stdin, voice, record=record, first=recordings)
    rows = run_console(session, requests, out.say)
    out.say(results_table(rows))
    out.write({"method": "imitation", "arm": scenario.arm, "station": "hardware", "voice": voice.value,
               "rows": [r.as_dict() for r in rows]})
    return 0
