"""`graspdiagram demo` and `graspdiagram bench single-demo` / `single-demo-training`."""

from __future__ import annotations

from pathlib import Path

from graspdiagram.errors import GraspDiagramError

METHODS = ("single-demo", "imitation")


def register(sub, bench_sub) -> None:
    demo = sub.add_parser("demo", help="demonstrate once, learn, and grasp the object where it moves (simulation)")
    demo.add_argument("--method", choices=METHODS, default="single-demo")
    demo.add_argument("--arm", choices=["panda", "gen3"], default="panda")
    demo.add_argument("--object", default="mug", help="shipped object name or model path (default mug)")
    demo.add_argument("--attempts", type=int, default=3, help="grasps after training, object moved each time")
    demo.add_argument("--operator", choices=["scripted", "meshcat"], default="scripted",
                      help="who demonstrates: a scripted operator, or you with meshcat sliders")
    demo.add_argument("--iterations", type=int, default=2000, help="training iterations from scratch (halved after a Reptile init)")
    demo.add_argument("--store", type=Path, help="object store (default: GRASPDIAGRAM_STORE or ~/.local/share/graspdiagram/objects.db)")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--headless", action="store_true", help="no meshcat; run as fast as possible")
    demo.add_argument("--json", type=Path, help="write the demonstration, training and attempt results here")
    demo.set_defaults(func=run_demo)

    bench = bench_sub.add_parser("single-demo", help="demonstrate several objects once each, then randomized grasps")
    bench.add_argument("--arm", choices=["panda", "gen3"], required=True)
    bench.add_argument("--trials", type=int, default=50)
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--objects", nargs="+", help="objects to demonstrate (default: five shipped ones)")
    bench.add_argument("--iterations", type=int, default=2000)
    bench.add_argument("--json", type=Path, required=True)
    bench.set_defaults(func=run_bench)

    curves = bench_sub.add_parser("single-demo-training", help="validation accuracy over training: single vs multi vs Reptile (paper Fig. 6)")
    curves.add_argument("--arm", choices=["panda", "gen3"], default="panda")
    curves.add_argument("--target", default="marker_red", help="the object whose network is trained")
    curves.add_argument("--others", nargs="+", default=["small_box", "mug", "screwdriver", "toy_car"])
    curves.add_argument("--seeds", type=int, default=3)
    curves.add_argument("--iterations", type=int, default=1000)
    curves.add_argument("--json", type=Path, required=True)
    curves.add_argument("--plot", type=Path, help="PNG of the curves (default: beside the JSON)")
    curves.set_defaults(func=run_curves)


def run_demo(args) -> int:
    if args.method == "imitation":
        raise GraspDiagramError(
            "the imitation demo (voice, CP-CVV matching, grasp transfer) is not assembled yet",
            "run `graspdiagram demo --method single-demo`; its parts work alone: "
            "`graspdiagram hear`, `graspdiagram learn`, `graspdiagram bench cpcvv`",
        )
    from graspdiagram.single_demo.session import run_single_demo_session

    return run_single_demo_session(args)


def run_bench(args) -> int:
    from graspdiagram.atomic import write_json
    from graspdiagram.bench.single_demo import bench_single_demo

    result = bench_single_demo(args.arm, args.trials, args.seed, args.objects, args.iterations)
    write_json(args.json, result)
    print(f"{args.arm}: {result['successes']}/{result['trials']} grasps ({100 * result['success_rate']:.0f}%), "
          f"training median {result['train_seconds_median']:.0f} s, frame {result['frame_ms_median']:.1f} ms")
    for reason, count in result["failures"].items():
        print(f"  {count} x {reason}")
    print(f"wrote {args.json}")
    return 0


def run_curves(args) -> int:
    from graspdiagram.atomic import write_json
    from graspdiagram.bench.single_demo_training import bench_training_curves, plot_curves

    result = bench_training_curves(args.arm, args.target, args.others, args.seeds, args.iterations)
    write_json(args.json, result)
    plot = args.plot or args.json.with_suffix(".png")
    plot_curves(result, plot)
    for name, curve in result["curves"].items():
        print(f"{name:8s} final validation accuracy {curve['accuracy_mean'][-1]:.3f}")
    print(f"wrote {args.json} and {plot}")
    return 0
