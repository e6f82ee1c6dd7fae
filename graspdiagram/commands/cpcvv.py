"""CP-CVV sub-commands: `data synth`, `data render`, `train cpcvv`, `bench cpcvv`, `bench colour`.

Heavy imports (torch, pydrake) happen inside the handlers so `graspdiagram --help` stays fast.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graspdiagram.commands.options import Output, add_json_option, add_scaleout_options, check_range, scaleout_from
from graspdiagram.data.synth_classes import GENERATOR_VERSION, GENERATOR_VERSIONS  # numpy only
from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.cpcvv.catalog import BACKBONE_NAMES, COLOUR_DESCRIPTORS, MAX_FREEZE


def _group(sub, name: str, help_text: str):
    """The sub-parsers of top-level command `name`, shared with other modules that add to it."""
    parser = sub.choices.get(name)
    if parser is None:
        parser = sub.add_parser(name, help=help_text)
        return parser.add_subparsers(dest=f"{name}_what", required=True, metavar="WHAT")
    for action in parser._actions:  # another module made it first: add beside its entries
        if isinstance(action, argparse._SubParsersAction):
            return action
    return parser.add_subparsers(dest=f"{name}_what", required=True, metavar="WHAT")


def register(sub, bench_sub) -> None:
    data = _group(sub, "data", "make training/evaluation images (FSS-1000 layout)")

    p = data.add_parser("synth", help="procedural object classes rendered with Drake")
    p.add_argument("--out", required=True, type=Path, help="output folder ROOT (ROOT/<class>/<n>.jpg + .png)")
    p.add_argument("--classes", type=int, default=1000)
    p.add_argument("--images", type=int, default=10, help="images per class")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, default=160, help="image size in pixels")
    p.add_argument("--generator-version", type=int, choices=GENERATOR_VERSIONS, default=GENERATOR_VERSION,
                   help="shape generator version (older ones stay, to remake older weights' data)")
    add_scaleout_options(p, "batch of classes", "workers write into --out (a shared folder on a cluster)")
    p.set_defaults(func=_data_synth)

    p = data.add_parser("render", help="render a folder of URDF/SDF/OBJ models")
    p.add_argument("--models", required=True, type=Path, help="folder searched for .urdf/.sdf/.obj")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--images", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, default=160)
    p.add_argument("--limit", type=int, default=0, help="render only the first N models (0: all)")
    add_scaleout_options(p, "batch of models", "workers read --models and write into --out (shared folders on a cluster)")
    p.set_defaults(func=_data_render)

    train = _group(sub, "train", "train networks")
    p = train.add_parser("cpcvv", help="k Siamese nets on disjoint validation slots (CP-CVV)")
    p.add_argument("--data", required=True, type=Path, help="FSS-1000-layout folder")
    p.add_argument("--k", type=int, default=5, help="number of slots / nets")
    p.add_argument("--backbone", default="efficientnet_lite0",
                   help="efficientnet_lite0 (default, ImageNet weights from the installed package) "
                        "or convnext_small (torchvision)")
    p.add_argument("--backbone-weights", type=Path, default=None,
                   help="state-dict file for the backbone (needed for pretrained convnext_small)")
    p.add_argument("--out", required=True, type=Path, help="folder for weights, card and curves")
    p.add_argument("--freeze", type=int, default=None,
                   help="backbone depth kept frozen and shared (efficientnet_lite0: blocks of 16, 17 = all "
                        "and the head conv; default: the backbone's)")
    p.add_argument("--epochs", type=int, default=None)
    p.add_argument("--pairing", choices=("random", "in_batch"), default="random",
                   help="random: independent pairs, half positive (default, the paper's); in_batch: "
                        "2 images per class in a batch, each paired with its class mate and its "
                        "nearest and some random other-class images (measured worse, see models/cpcvv)")
    p.add_argument("--colour", choices=COLOUR_DESCRIPTORS, default="hs_soft",
                   help="colour descriptor beside the CNN features: hs_soft (default, the shipped "
                        "weights': soft hue x saturation bins, greys by value), hsv_hard (hard HSV "
                        "bins, the weights before) or none")
    p.add_argument("--half", action="store_true",
                   help="store the weights as float16 (half the file; they load as float32)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--split-seed", type=int, default=0, help="seed of the train/test class split")
    p.add_argument("--test-fraction", type=float, default=0.1, help="share of classes held out for testing")
    p.add_argument("--device", default="auto", help="auto, cpu or cuda")
    p.add_argument("--quick", action="store_true", help="small, fast configuration (tests, smoke runs)")
    add_scaleout_options(p, "net", "one GPU per net where the cluster has GPUs; workers read --data (a shared folder)")
    p.set_defaults(func=_train_cpcvv)

    p = bench_sub.add_parser("cpcvv", help="one-shot C-way accuracy and matching speed")
    p.add_argument("--data", required=True, type=Path)
    p.add_argument("--ways", type=int, default=15)
    p.add_argument("--weights", type=Path, default=None, help="trained folder (default: the shipped models/cpcvv)")
    add_json_option(p, "the results", required=True)
    p.add_argument("--episodes", type=int, default=0, help="0: every image of every class is a query once")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--all-classes", action="store_true",
                   help="use every class, even ones the weights were trained on (not an honest test)")
    add_scaleout_options(p, "batch of classes to embed", "workers read --data and --weights (shared folders on a cluster)")
    p.set_defaults(func=_bench_cpcvv)

    p = bench_sub.add_parser("colour", help="one-shot C-way accuracy of each colour descriptor alone")
    p.add_argument("--data", required=True, type=Path)
    p.add_argument("--ways", type=int, default=15)
    p.add_argument("--split", choices=("all", "train", "test"), default="all",
                   help="classes of the training default split (seed 0, 10%% test) to use")
    p.add_argument("--seed", type=int, default=0)
    add_json_option(p, "the results", required=True)
    p.set_defaults(func=_bench_colour)


def _data_synth(args) -> int:
    from graspdiagram.data.render import RenderConfig
    from graspdiagram.data.synthesize import synthesize_dataset
    from graspdiagram.scaleout import open_pool

    for option in ("classes", "images", "size"):
        check_range(option, getattr(args, option), 1)
    with open_pool(scaleout_from(args)) as pool:  # the class folders are what a rerun resumes from
        report = synthesize_dataset(args.out, args.classes, args.images, args.seed,
                                    RenderConfig(image_size=args.size),
                                    command=f"graspdiagram data synth --out {args.out} --classes {args.classes} "
                                            f"--images {args.images} --seed {args.seed} --size {args.size} "
                                            f"--generator-version {args.generator_version}",
                                    version=args.generator_version, pool=pool)
    return _print_render_report(report, args.out)


def _data_render(args) -> int:
    from graspdiagram.data.model_files import discover_models
    from graspdiagram.data.render import RenderConfig, render_models
    from graspdiagram.scaleout import open_pool

    for option in ("images", "size"):
        check_range(option, getattr(args, option), 1)
    check_range("limit", args.limit, 0)
    models = discover_models(args.models)
    if args.limit:
        models = models[: args.limit]
    cfg = RenderConfig(image_size=args.size, images_per_model=args.images, seed=args.seed)
    command = (f"graspdiagram data render --models {args.models} --out {args.out} "
               f"--images {args.images} --seed {args.seed} --size {args.size}"
               + (f" --limit {args.limit}" if args.limit else ""))
    with open_pool(scaleout_from(args)) as pool:  # the class folders are what a rerun resumes from
        report = render_models(models, args.models, args.out, cfg, manifest_extra={"command": command}, pool=pool)
    return _print_render_report(report, args.out)


def _print_render_report(report, out) -> int:
    print(f"rendered {len(report.rendered)} classes, kept {len(report.reused)} complete ones, "
          f"skipped {len(report.skipped)} in {report.seconds:.0f} s -> {out}")
    for name, why in list(report.skipped.items())[:20]:
        print(f"  skipped {name}: {why}")
    return 0 if (report.rendered or report.reused) else 2


def _train_cpcvv(args) -> int:
    if args.backbone not in BACKBONE_NAMES:
        raise GraspDiagramError(f"unknown backbone {args.backbone!r}",
                                f"choose --backbone from {', '.join(BACKBONE_NAMES)}")
    check_range("k", args.k, 2)  # CP-CVV needs at least 2 slots
    check_range("test-fraction", args.test_fraction, 0.0, 1.0, low_open=True, high_open=True)
    if args.freeze is not None:
        check_range("freeze", args.freeze, 0, MAX_FREEZE[args.backbone])
    if args.epochs is not None:
        check_range("epochs", args.epochs, 1)
    from graspdiagram.atomic import write_json
    from graspdiagram.learning.cpcvv.train import TrainConfig, train_cpcvv
    from graspdiagram.learning.cpcvv.weights import CARD_FILE
    from graspdiagram.scaleout import open_pool

    cfg = TrainConfig.quick() if args.quick else TrainConfig()
    cfg.k = args.k
    cfg.backbone = args.backbone
    cfg.backbone_weights = str(args.backbone_weights) if args.backbone_weights else None
    cfg.seed = args.seed
    cfg.split_seed = args.split_seed
    cfg.test_fraction = args.test_fraction
    cfg.device = args.device
    cfg.freeze = args.freeze
    cfg.pairing = args.pairing
    cfg.colour = args.colour
    cfg.save_half = args.half
    if args.epochs is not None:
        cfg.epochs = args.epochs
    with open_pool(scaleout_from(args)) as pool:
        card = train_cpcvv(args.data, args.out, cfg, command=_train_command(args), pool=pool)
        card.update(pool.describe())
    card["test"] = _test_held_out(args.data, args.out, len(card["split"]["test_classes"]))
    write_json(args.out / CARD_FILE, card, indent=1)
    print(json.dumps(card["validation"], indent=1))
    return 0


def _test_held_out(data: Path, weights: Path, n_test: int) -> dict:
    """One-shot accuracy of the nets just trained on the split's held-out classes (bench cpcvv),
    for the card."""
    from graspdiagram.bench.cpcvv import BenchConfig, run_bench

    ways = min(15, n_test)
    if ways < 2:
        return {}
    r = run_bench(data, weights, BenchConfig(ways=ways))
    keep = ("classes", "queries", "ways", "rounds", "accuracy_single", "accuracy_soft", "accuracy_hard",
            "accuracy_per_net", "threshold", "ms_per_query")
    return {k: r[k] for k in keep}


def _bench_cpcvv(args) -> int:
    from graspdiagram.bench.provenance import RunRecord

    record = RunRecord()
    check_range("ways", args.ways, 2)
    check_range("episodes", args.episodes, 0)
    from graspdiagram.bench.cpcvv import BenchConfig, cpcvv_set, run_bench
    from graspdiagram.scaleout import open_pool

    out = Output(args.json)
    scaleout = scaleout_from(args)  # embeddings are not rows: nothing to resume
    out.say(cpcvv_set(args.data, args.weights, args.all_classes).announce())
    cfg = BenchConfig(ways=args.ways, episodes=args.episodes, seed=args.seed,
                      include_training_classes=args.all_classes)
    with open_pool(scaleout) as pool:
        result = run_bench(args.data, args.weights, cfg, pool=pool)
    result["run"] = record.finish({"bench": cfg, "data": args.data, "weights": args.weights})
    summary = {k: result.get(k) for k in ("classes", "queries", "ways", "accuracy_single",
                                      "accuracy_soft", "accuracy_hard", "ms_per_query", "ms_match_10x15")}
    out.say(json.dumps(summary, indent=1))
    out.write(result)
    return 0


def _bench_colour(args) -> int:
    from graspdiagram.bench.provenance import RunRecord

    record = RunRecord()
    check_range("ways", args.ways, 2)
    from graspdiagram.bench.colour import ColourBenchConfig, colour_set, run_colour_bench

    out = Output(args.json)
    out.say(colour_set(args.data, args.split).announce())
    cfg = ColourBenchConfig(ways=args.ways, seed=args.seed, split=args.split)
    result = run_colour_bench(args.data, cfg)
    result["run"] = record.finish({"bench": cfg, "data": args.data})
    out.say(json.dumps(result["accuracy_colour_only"], indent=1))
    out.write(result)
    return 0


def _train_command(args) -> str:
    """The command as parsed, every option spelled out (what the card records)."""
    parts = ["graspdiagram train cpcvv", f"--data {args.data}", f"--k {args.k}",
             f"--backbone {args.backbone}", f"--out {args.out}", f"--seed {args.seed}",
             f"--split-seed {args.split_seed}", f"--test-fraction {args.test_fraction}"]
    if args.backbone_weights:
        parts.append(f"--backbone-weights {args.backbone_weights}")
    if args.freeze is not None:
        parts.append(f"--freeze {args.freeze}")
    if args.epochs is not None:
        parts.append(f"--epochs {args.epochs}")
    parts.append(f"--pairing {args.pairing}")
    parts.append(f"--colour {args.colour}")
    if args.half:
        parts.append("--half")
    if args.quick:
        parts.append("--quick")
    return " ".join(parts)
