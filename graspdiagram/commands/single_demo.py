"""`graspdiagram demo` and `graspdiagram bench single-demo` / `single-demo-training`."""

from __future__ import annotations

from pathlib import Path

from graspdiagram.bench.sets import grasp_sets
from graspdiagram.commands.options import (
    Output,
    add_arm_option,
    add_json_option,
    add_scaleout_options,
    add_scenario_option,
    add_set_option,
    add_store_option,
    check_range,
    scaleout_from,
)

METHODS = ("single-demo", "imitation")


def register(sub, bench_sub) -> None:
    demo = sub.add_parser("demo", help="the main job in simulation: imitation (teach by voice and demonstration, "
                                       "pick on request; Gen3) or single-demo (Panda)")
    demo.add_argument("--method", choices=METHODS, default="imitation")
    add_arm_option(demo)  # default: the scenario's arm, else gen3 for imitation and panda for single-demo
    add_scenario_option(demo)
    demo.add_argument("--object", default="mug", help="single-demo: shipped object name or model path (default mug)")
    demo.add_argument("--attempts", type=int, default=3, help="grasps after training, object moved each time")
    demo.add_argument("--operator", choices=["scripted", "meshcat"], default="scripted",
                      help="who demonstrates: a scripted operator, or you with meshcat sliders")
    demo.add_argument("--iterations", type=int, default=2000, help="training iterations from scratch (halved after a Reptile init)")
    add_store_option(demo)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--headless", action="store_true", help="no meshcat; run as fast as possible")
    demo.add_argument("--voice", choices=["clips", "text", "mic"], default=None,
                      help="imitation in simulation: the shipped spoken clips through Whisper (default), or plain "
                           "text (no ASR); on --hardware: text (type each request, the default) or mic (press "
                           "Enter, then speak for --listen-s seconds)")
    demo.add_argument("--listen-s", type=float, default=3.0, help="imitation --hardware --voice mic: seconds recorded")
    demo.add_argument("--say", nargs="+", type=Path, default=[], metavar="FILE",
                      help="imitation: your own recordings (WAV), played as extra requests at the end")
    demo.add_argument("--hardware", action="store_true",
                      help="the same diagram on the hardware station (the scenario's hardware: section), on the "
                           "real arm or against `graspdiagram hwsim --scenario FILE` running beside it. single-demo: "
                           "hwsim's world channel moves and judges the object. imitation: your requests from the "
                           "console (--voice), a person in front of the wrist camera teaches, the store (--store) "
                           "keeps what was learned, also in simulation")
    add_json_option(demo, "the demonstration, training and attempt results")
    demo.set_defaults(func=run_demo)

    bench = bench_sub.add_parser("single-demo", help="demonstrate several objects once each, then randomized grasps")
    add_arm_option(bench, required=True)
    add_scenario_option(bench, "the default scenario; its arm is replaced by --arm")
    add_set_option(bench, {n: s.set for n, s in grasp_sets("single-demo").items()})
    bench.add_argument("--trials", type=int, default=50)
    bench.add_argument("--seed", type=int, default=0, help="first seed, counted from the set's first")
    bench.add_argument("--objects", nargs="+", help="objects to demonstrate (default: the set's; makes the set external)")
    bench.add_argument("--iterations", type=int, default=2000)
    station = bench.add_mutually_exclusive_group()
    station.add_argument("--rehearse", action="store_true",
                         help="run each object's diagram on the hardware station against graspdiagram hwsim in this "
                              "process over an in-process LCM bus (memq): the messages, stamps and checks of a real "
                              "arm (freshness limits relaxed to 1 s: the simulation runs slower than real time)")
    station.add_argument("--hwsim-process", action="store_true",
                         help="the same against graspdiagram hwsim started in ANOTHER process for each object, on the "
                              "scenario's LCM bus (hardware.lcm_url; the default udpm URL needs a multicast route)")
    add_json_option(bench, "the results", required=True)
    add_scaleout_options(bench, "demonstration, and object (training and its grasp trials)")
    bench.set_defaults(func=run_bench)

    curves = bench_sub.add_parser("single-demo-training", help="validation accuracy over training: single vs multi vs Reptile (paper Fig. 6)")
    add_arm_option(curves)  # default: the scenario's arm (panda without a scenario)
    add_scenario_option(curves)
    add_set_option(curves, {n: s.set for n, s in grasp_sets("single-demo-training").items()})
    curves.add_argument("--target", help="the object whose network is trained (default: the set's; "
                                         "with --others, makes the set external)")
    curves.add_argument("--others", nargs="+", help="the other demonstrations (default: four of the set's)")
    curves.add_argument("--seeds", type=int, default=3, help="how many seeds to average over")
    curves.add_argument("--seed", type=int, default=0, help="first seed, counted from the set's first")
    curves.add_argument("--iterations", type=int, default=1000)
    add_json_option(curves, "the curves", required=True)
    curves.add_argument("--plot", type=Path, help="PNG of the curves (default: beside the JSON file)")
    curves.set_defaults(func=run_curves)


def run_demo(args) -> int:
    check_range("attempts", args.attempts, 0)
    check_range("iterations", args.iterations, 1)
    if args.method == "imitation":
        from graspdiagram.commands.imitation import run_imitation_console, run_imitation_demo

        return run_imitation_console(args) if args.hardware else run_imitation_demo(args)
    if args.arm is None and args.scenario is None:
        args.arm = "panda"
    from graspdiagram.harness.single_demo_demo import run_single_demo_session

    out = Output(args.json)
    out.write(run_single_demo_session(args, out.say))
    return 0


def run_bench(args) -> int:
    from graspdiagram.bench.provenance import RunRecord

    record = RunRecord()
    check_range("trials", args.trials, 1)
    check_range("iterations", args.iterations, 1)
    from graspdiagram.bench.sets import choose_set
    from graspdiagram.bench.single_demo import GRASP_SETS, BenchStation, bench_config, bench_single_demo
    from graspdiagram.scaleout import open_pool
    from graspdiagram.scenario import scenario_from

    n_objects = len(args.objects or GRASP_SETS[args.set].objects)  # object k trains with seed k
    chosen = choose_set(GRASP_SETS, args.set, args.seed, n_objects, args.objects)
    out = Output(args.json)
    scaleout = scaleout_from(args, out)
    out.say(chosen.set.announce())
    base = scenario_from(args.scenario, args.arm)
    station = (BenchStation.HWSIM_PROCESS if args.hwsim_process else
               BenchStation.REHEARSAL if args.rehearse else BenchStation.SIMULATED)
    with open_pool(scaleout) as pool:
        config = bench_config(args.iterations, pool)
        result = bench_single_demo(base, args.trials, chosen, config, pool=pool, station=station)
        result["run"] = record.finish({"single_demo": config, "trials": args.trials, "first_seed": chosen.seeds.start,
                                       "objects": chosen.objects, "station": station}, base, args.scenario)
        _say_bench(out, args.arm, result)
        out.write(result)
    return 0


def _say_bench(out: Output, arm: str, result: dict) -> None:
    out.say(f"{arm}: {result['successes']}/{result['trials']} grasps ({100 * result['success_rate']:.0f}%), "
            f"training median {result['train_seconds_median']:.0f} s "
            f"({result['train_seconds_median_with_meta_init']:.0f} s with the Reptile initialisation), frame {result['frame_ms_median']:.1f} ms")
    for reason, count in result["failures"].items():
        out.say(f"  {count} x {reason}")


def run_curves(args) -> int:
    from graspdiagram.bench.provenance import RunRecord

    record = RunRecord()
    check_range("seeds", args.seeds, 1)
    check_range("iterations", args.iterations, 50)  # the curves are sampled every 50 batches
    from graspdiagram.bench.sets import choose_set
    from graspdiagram.bench.single_demo_training import (
        GRASP_SETS,
        bench_training_curves,
        curves_config,
        plot_curves,
        set_objects,
    )
    from graspdiagram.scenario import scenario_from

    default = set_objects(args.set)
    user = None
    if args.target or args.others:
        user = (args.target or default[0], *(args.others or default[1:]))
    chosen = choose_set(GRASP_SETS, args.set, args.seed, args.seeds, user, set_objects=default)
    out = Output(args.json)
    out.say(chosen.set.announce())
    base, config = scenario_from(args.scenario, args.arm), curves_config(args.iterations)
    result = bench_training_curves(base, chosen, config)
    result["run"] = record.finish({"curves": config, "seeds": [chosen.seeds.start, chosen.seeds.stop - 1],
                                   "objects": chosen.objects}, base, args.scenario)
    for name, curve in result["curves"].items():
        out.say(f"{name:8s} final validation accuracy {curve['accuracy_mean'][-1]:.3f}")
    plot = args.plot or out.beside(".png")
    if plot is not None:
        plot_curves(result, plot)
        out.say(f"wrote {plot}")
    out.write(result)
    return 0
