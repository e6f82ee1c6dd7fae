"""`graspdiagram bench imitation`, `graspdiagram demo` (imitation, in simulation) and
`graspdiagram demo --hardware` (imitation on the arm, requests from the console)."""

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
    bench.add_argument("--models", type=Path, help="a folder of .sdf/.urdf/.obj objects instead of the set's "
                                                   "(makes the set external)")
    bench.add_argument("--objects", type=int, default=15, help="objects taught (at most the set's; default 15)")
    bench.add_argument("--trials", type=int, default=100, help="spoken pick requests")
    bench.add_argument("--seed", type=int, default=0, help="first seed, counted from the set's first")
    bench.add_argument("--clutter", type=int, default=5, help="objects on the table per trial")
    bench.add_argument("--unlearned", type=int, default=0,
                       help="distractors never taught that share the table: the set's objects not taught, then "
                            "--distractors (an eval run may take dev's objects); too few is refused")
    bench.add_argument("--distractors", type=Path, help="a folder of .sdf/.urdf/.obj objects to draw the --unlearned "
                                                        "distractors from (external: in no set)")
    bench.add_argument("--hand-noise-px", type=float, default=0.0,
                       help="standard deviation (pixels) of the noise on the simulated hand tracker's key points "
                            "(0: the hand model's true points; MediaPipe on a real hand is noisier)")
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


def _user_models(folder: Path, out: Output) -> list[str]:
    """Quiet, loadable copies (graspdiagram.data.model_prep) of the models in `folder`; each
    that needed changes gets one warning line, instead of the renderer's pages about it."""
    from graspdiagram.data.model_files import discover_models
    from graspdiagram.data.model_prep import prepare_model

    prepared = [prepare_model(m.path, m.name) for m in discover_models(folder)]
    for model in prepared:
        if model.warning():
            out.say(model.warning())
    return [str(m.path) for m in prepared]


def _chosen(args):
    user = _user_models(args.models, Output(args.json)) if args.models is not None else None
    return choose_set(imitation_sets(), args.set, args.seed, args.trials, user_objects=user)


def _distractors(args) -> tuple[str, ...]:
    """Where --unlearned draws from beyond the set's untaught objects: --distractors, or for the
    evaluation set the development set's objects (never the other way: a development run must
    not see evaluation objects)."""
    if args.distractors is not None:
        return tuple(_user_models(args.distractors, Output(args.json)))
    if args.set == "eval" and args.models is None:
        return imitation_sets()["dev"].objects
    return ()


def run_bench_imitation(args: argparse.Namespace) -> int:
    import tempfile

    from graspdiagram.bench.imitation import ImitationBenchConfig, bench_objects, run_imitation_bench
    from graspdiagram.bench.provenance import RunRecord
    from graspdiagram.imitation.diagram import ImitationConfig
    from graspdiagram.imitation.models import load_models
    from graspdiagram.perception.hands.sim_tracker import SimTrackerConfig
    from graspdiagram.scenario import scenario_from
    from graspdiagram.simulated.voice import VoiceMode, person_voice
    from graspdiagram.store import ObjectStore

    record = RunRecord()
    check_range("objects", args.objects, 1)
    check_range("trials", args.trials, 1)
    check_range("clutter", args.clutter, 1)
    check_range("unlearned", args.unlearned, 0)
    check_range("hand-noise-px", args.hand_noise_px, 0)
    chosen = _chosen(args)
    objects = bench_objects(chosen, min(args.objects, len(chosen.objects)), args.unlearned, _distractors(args))
    base = scenario_from(args.scenario, args.arm)
    out = Output(args.json)
    out.say(chosen.set.announce())
    voice = person_voice(VoiceMode(args.voice))
    config = ImitationBenchConfig(trials=args.trials, clutter=args.clutter, voice=VoiceMode(args.voice),
                                  imitation=ImitationConfig(supervisor=supervisor_config(args),
                                                            tracker=SimTrackerConfig(pixel_noise=args.hand_noise_px)))
    plot = args.plot or (Path(args.json).with_suffix(".png") if args.json not in (None, "-") else None)
    with tempfile.TemporaryDirectory(prefix="graspdiagram-imitation-") as tmp:
        store = ObjectStore(Path(tmp) / "objects.db")
        models = load_models(store, audio=args.voice != "text")
        report = run_imitation_bench(base, chosen, objects, models, config, voice, progress=True,
                                     plot=plot, hwsim_picks=args.hwsim_process)
    report["run"] = record.finish({"bench": config, "objects": objects, "hwsim_process": args.hwsim_process,
                                   "seed": args.seed}, base, args.scenario)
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

    phases, compute = report["pick_phases_seconds_median"], report["pick_compute_seconds_median"]
    lines = [
        f"imitation on {report['arm']}: {report['learned']}/{report['learned_requested']} objects learned "
        f"({len(report['learned_wrong_name'])} under another name), {f(report['success_rate'], '.1%')} of "
        f"{report['trials']} spoken picks ({len(report['harness_errors'])} rows the harness failed, not counted)",
        f"  grip error median {f(report['grip_error_cm_median'], '.2f')} cm / {f(report['grip_angle_deg_median'], '.0f')} deg,"
        f" p90 {f(report['grip_error_cm_p90'], '.2f')} cm / {f(report['grip_angle_deg_p90'], '.0f')} deg",
        "  simulated s from the end of the utterance (medians): "
        + ", ".join(f"{k} {f(v, '.2f')}" for k, v in phases.items()),
        "  compute s per pick (medians): " + ", ".join(f"{k} {f(v, '.2f')}" for k, v in compute.items()),
        f"  request to lifted and held on a robot (simulated + compute) {f(report['request_to_lift_robot_seconds_median'], '.1f')} s;"
        f" this simulation's wall time {f(report['wall_seconds_simulation_median'], '.1f')} s per pick",
        f"  scans per request {f(report['scans_per_request'], '.2f')}",
    ]
    for why, n in report["failures"].items():
        lines.append(f"  {n} x {why}")
    for h in report["harness_errors"]:
        lines.append(f"  harness: {h['intent']} {h['instance']}: {h['error']}")
    return "\n".join(lines)


def run_imitation_demo(args: argparse.Namespace) -> int:
    """`graspdiagram demo --method imitation`: the DemoScript in one imitation diagram, meshcat
    unless --headless; a fresh object store unless --store names one."""
    import tempfile

    from graspdiagram.harness.imitation_demo import DemoScript, results_table, run_demo_script
    from graspdiagram.harness.imitation_setup import simulated_imitation
    from graspdiagram.harness.scenarios import tabletop_scenario
    from graspdiagram.imitation.diagram import ImitationConfig, Voice
    from graspdiagram.imitation.models import load_models
    from graspdiagram.scenario import scenario_from
    from graspdiagram.simulated.voice import VoiceMode, check_recording, person_voice
    from graspdiagram.store import ObjectStore

    voice_name = args.voice or "clips"
    if voice_name == "mic":
        raise GraspDiagramError("--voice mic listens to you on the real arm: in simulation the simulated person speaks",
                                "use --voice clips or text (add --say FILE for your own recording), or --hardware")
    recordings = tuple(str(check_recording(p)) for p in args.say)
    script = DemoScript(seed=args.seed, recordings=recordings)
    base = scenario_from(args.scenario, args.arm or (None if args.scenario else "gen3"))
    scenario = tabletop_scenario(base, list(script.objects))
    out = Output(args.json)
    meshcat = None
    if not args.headless:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
        out.say(f"meshcat: {meshcat.web_url()}  (the controls panel shows what the robot heard and does)")
    with tempfile.TemporaryDirectory(prefix="graspdiagram-demo-") as tmp:
        store = ObjectStore(args.store or Path(tmp) / "objects.db")
        out.say(f"loading the models (voice: {voice_name}) ...")
        models = load_models(store, audio=voice_name != "text")
        config = ImitationConfig(voice=Voice.TEXT if voice_name == "text" else Voice.AUDIO)
        sim = simulated_imitation(scenario, models, person_voice(VoiceMode(voice_name)), config, meshcat=meshcat)
        rows = run_demo_script(sim.session, sim.person, script, out.say)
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

    from graspdiagram.harness.console import ConsoleRequests, ConsoleVoice, run_console
    from graspdiagram.harness.imitation_demo import results_table
    from graspdiagram.harness.imitation_session import ImitationSession
    from graspdiagram.harness.timing import timed_models
    from graspdiagram.harness.world import LabWorld
    from graspdiagram.imitation.diagram import ImitationConfig, Voice, build_imitation_diagram
    from graspdiagram.imitation.models import load_models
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
    models, timers = timed_models(load_models(ObjectStore(store_path), audio=audio))
    built = build_imitation_diagram(scenario, models, ImitationConfig(voice=Voice.AUDIO if audio else Voice.TEXT),
                                    hardware=True)
    session = ImitationSession(built, scenario, None, world=LabWorld(), timers=timers)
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
