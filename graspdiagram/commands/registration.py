"""Sub-commands for registration by demonstration: hands, segment, learn, bench registration.

    graspdiagram hands IMAGE [--json PATH]
    graspdiagram segment IMAGE [--depth DEPTH --intrinsics fx,fy,cx,cy] [--point X,Y ...] --out MASK.png
    graspdiagram learn NAME --object-image A --grasp-image B --depth-object D1 --depth-grasp D2
                       --intrinsics fx,fy,cx,cy [--store PATH]
    graspdiagram learn NAME --sim [--seed S] [--store PATH]      (a simulated person, shipped objects)
    graspdiagram bench registration [--set dev|eval] --json PATH

`--json PATH` writes the report to a file, `-` prints it on stdout (commands/options.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

from graspdiagram.bench.sets import choose_set, registration_sets
from graspdiagram.commands.options import (
    Output,
    add_json_option,
    add_set_option,
    add_store_option,
    check_range,
    parse_point,
)
from graspdiagram.errors import GraspDiagramError
from graspdiagram.station.objects import object_names  # light (the catalogue's folder listing)


def register(sub, bench_sub) -> None:
    p = sub.add_parser("hands", help="find hand landmarks in a photo (MediaPipe)")
    p.add_argument("image", help="PNG or JPEG image")
    add_json_option(p, "the landmarks of every hand found")
    p.add_argument("--mirrored", action="store_true",
                   help="the image is mirrored (selfie camera): keep MediaPipe's handedness label")
    p.set_defaults(func=_hands)

    p = sub.add_parser("segment", help="cut objects out of an image (default: tabletop RGB-D segmenter)")
    p.add_argument("image", help="PNG or JPEG colour image")
    p.add_argument("--depth", help="depth image registered to IMAGE: .npy (m) or 16-bit PNG (mm)")
    p.add_argument("--depth-scale", type=float, default=0.001, help="metres per PNG depth unit")
    p.add_argument("--intrinsics", help="fx,fy,cx,cy in pixels, or a JSON file (needed with --depth)")
    p.add_argument("--point", action="append", default=[], metavar="X,Y",
                   help="pixel prompt; the output is then the one mask under the points")
    p.add_argument("--out", required=True, help="mask PNG (with --point: 0/255; else labels 0..N)")
    p.add_argument("--exclude-hand", action="store_true",
                   help="find the hand (MediaPipe) and keep its pixels out of every segment")
    _segmenter_args(p)
    add_json_option(p, "the segments")
    p.set_defaults(func=_segment)

    p = sub.add_parser("learn", help="register a new object from two images (object alone; a hand grasping it)")
    p.add_argument("name", help="the object's name, e.g. screwdriver")
    p.add_argument("--object-image", help="image of the object alone")
    p.add_argument("--grasp-image", help="image of a person grasping it (same camera)")
    p.add_argument("--depth-object", help="depth image of the object image (.npy m / 16-bit PNG mm)")
    p.add_argument("--depth-grasp", help="depth image of the grasp image")
    p.add_argument("--depth", help="one depth image for both (a still scene)")
    p.add_argument("--depth-scale", type=float, default=0.001, help="metres per PNG depth unit")
    p.add_argument("--intrinsics", help="fx,fy,cx,cy in pixels, or a JSON file")
    p.add_argument("--camera-pose-object", help="JSON 4x4 X_WC of the object image (world +Z up)")
    p.add_argument("--camera-pose-grasp", help="JSON 4x4 X_WC of the grasp image")
    p.add_argument("--mirrored", action="store_true", help="the images are mirrored (selfie camera)")
    p.add_argument("--sim", action="store_true",
                   help="render a simulated demonstration of a shipped object NAME instead of reading files")
    p.add_argument("--seed", type=int, default=0, help="--sim: viewpoint and pose seed")
    add_store_option(p)
    p.add_argument("--replace", action="store_true", help="overwrite an object of the same name")
    _segmenter_args(p)
    add_json_option(p, "what was stored")
    p.set_defaults(func=_learn)

    p = bench_sub.add_parser("registration", help="registration time, grasp error and mask IoU")
    add_json_option(p, "the results (a PNG plot goes beside a file)", required=True)
    add_set_option(p, {n: s.set for n, s in registration_sets().items()})
    p.add_argument("--registrations", type=int, default=20)
    p.add_argument("--scenes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0,
                   help="first seed of the registrations and the scenes, counted from the set's first")
    p.add_argument("--random-urdf-scenes", type=int, default=None,
                   help="scenes of pybullet_data random_urdfs (evaluation data: eval only; default 20 "
                        "with --set eval, 0 to skip)")
    p.add_argument("--object", dest="object_views", default="", metavar="NAME",
                   help="also render one shipped object (e.g. toy_car) in --views views alone and in clutter "
                        "and report how often it is one segment")
    p.add_argument("--views", type=int, default=50, help="--object: views alone and cluttered scenes, each")
    p.add_argument("--whole-object", choices=("on", "off"), default="on",
                   help="prompted segments grown to the whole object under the prompt (TabletopConfig."
                        "prompt_whole_object; off: the one segment under it, as before 2026-12-20)")
    p.add_argument("--plot", type=Path, help="PNG of the per-object IoU (default: beside the JSON file)")
    p.set_defaults(func=_bench)


def _pct(x) -> str:
    return "-" if x is None else f"{x:.0%}"


def _num(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def _segmenter_args(p) -> None:
    p.add_argument("--segmenter", choices=("tabletop", "sam"), default="tabletop")
    p.add_argument("--sam-checkpoint", help="SAM checkpoint (.pth or .safetensors) for --segmenter sam")


def _make_segmenter(args):
    from graspdiagram.perception.segmentation.sam import make_segmenter

    return make_segmenter(args.segmenter, args.sam_checkpoint)


# ---- hands --------------------------------------------------------------------------------


def _hands(args) -> int:
    from graspdiagram.errors import PerceptionError
    from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeConfig, MediaPipeHandTracker
    from graspdiagram.perception.hands.hand_model import KEYPOINT_NAMES
    from graspdiagram.registration.files import read_rgb

    rgb = read_rgb(args.image)
    tracker = MediaPipeHandTracker(MediaPipeConfig(image_is_mirrored=args.mirrored))
    hands = tracker.detect(rgb)
    tracker.close()
    if not hands:
        raise PerceptionError(
            f"no hand found in {args.image}",
            "use a photo where one hand is clearly visible (fingers in view, well lit)",
        )

    def entry(hand):
        return {
            "landmarks": [
                {"name": n, "x": float(x), "y": float(y), "z": float(z)}
                for n, (x, y), z in zip(KEYPOINT_NAMES, hand.pixels, hand.relative_z)
            ],
            "handedness": hand.handedness,
            "score": float(hand.score),
        }

    best = entry(hands[0])
    payload = {"image": str(args.image), "width": int(rgb.shape[1]), "height": int(rgb.shape[0]),
               **best, "hands": [entry(h) for h in hands]}
    out = Output(args.json)
    for i, h in enumerate(payload["hands"]):
        wrist = h["landmarks"][0]
        out.say(f"hand {i}: {h['handedness']} (score {h['score']:.2f}), 21 landmarks, "
                f"wrist at ({wrist['x']:.0f}, {wrist['y']:.0f}) px")
    out.write(payload, indent=2)
    return 0


# ---- segment ------------------------------------------------------------------------------


def _segment(args) -> int:
    import numpy as np

    from graspdiagram.errors import PerceptionError
    from graspdiagram.registration.files import parse_intrinsics, read_depth, read_rgb, write_png_atomic

    points = [parse_point(t) for t in args.point] or None
    check_range("depth-scale", args.depth_scale, 0, low_open=True)
    rgb = read_rgb(args.image)
    depth = intrinsics = None
    if args.depth:
        depth = read_depth(args.depth, args.depth_scale)
        intrinsics = parse_intrinsics(args.intrinsics, rgb.shape[1], rgb.shape[0])
        if intrinsics is None:
            raise PerceptionError("--depth needs --intrinsics", "give --intrinsics fx,fy,cx,cy (pixels)")
    if points is not None:
        height, width = rgb.shape[:2]
        outside = [t for t, (x, y) in zip(args.point, points) if x >= width or y >= height]
        if outside:
            raise PerceptionError(f"the point(s) {', '.join(outside)} lie outside the {width}x{height} image",
                                  f"give --point X,Y with X below {width} and Y below {height}")
    exclude = None
    if args.exclude_hand:
        from graspdiagram.perception.hands.hand_mask import hand_mask_from_landmarks
        from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker

        tracker = MediaPipeHandTracker()
        hands = tracker.detect(rgb)
        tracker.close()
        exclude = np.zeros(rgb.shape[:2], bool)
        for hand in hands:
            exclude |= hand_mask_from_landmarks(hand, rgb.shape[:2], rgb=rgb)
    segmenter = _make_segmenter(args)
    segments = segmenter.segment(rgb, depth, intrinsics, points=points, exclude_mask=exclude)
    if points is not None:
        if not segments:
            raise PerceptionError(
                f"no object segment under the points {args.point}",
                "put the points on an object (pixel x,y), or run without --point to see all segments",
            )
        out = segments[0].mask.astype(np.uint8) * 255
    else:
        if not segments:
            raise PerceptionError(f"no objects found in {args.image}",
                                  "give a depth image (--depth) of a table with objects on it")
        dtype = np.uint8 if len(segments) < 256 else np.uint16
        out = np.zeros(rgb.shape[:2], dtype)
        for k, s in enumerate(segments, start=1):
            out[s.mask] = k
    write_png_atomic(args.out, out)
    rows = [
        {
            "label": k if points is None else 255,
            "bbox": list(map(int, s.bbox)),
            "area_px": int(s.crop_mask.sum()),
            "centroid_px": [round(float(v), 1) for v in s.centroid_px],
            "principal_axis_rad": round(float(s.principal_axis), 4),
            "centroid_C": None if s.centroid_C is None else [round(float(v), 4) for v in s.centroid_C],
        }
        for k, s in enumerate(segments, start=1)
    ]
    out = Output(args.json)
    out.say(f"{len(rows)} segment(s) ({segmenter.name}) -> {args.out}")
    for r in rows:
        out.say(f"  label {r['label']}: {r['area_px']} px, bbox {r['bbox']}, "
                f"axis {r['principal_axis_rad']:+.2f} rad")
    out.write({"out": args.out, "segmenter": segmenter.name, "segments": rows}, indent=2)
    return 0


# ---- learn --------------------------------------------------------------------------------


def _learn(args) -> int:
    from graspdiagram.store import ObjectStore

    check_range("depth-scale", args.depth_scale, 0, low_open=True)
    if args.sim:
        inputs = _sim_inputs(args)
    else:
        inputs = _file_inputs(args)
    from graspdiagram.registration.register import register_object

    from graspdiagram.language.semantic import SentenceEncoder

    segmenter = _make_segmenter(args)
    with ObjectStore(args.store) as store:
        # one thread: one short name encodes fastest that way, even on a busy machine
        result = register_object(args.name, store=store, segmenter=segmenter,
                                 encoder=SentenceEncoder(threads=1), replace=args.replace, **inputs)
        path = store.path
    learned = result.learned
    grasp = learned.grasp
    summary = {
        "name": learned.name,
        "id": learned.id,
        "store": str(path),
        "mask_px": int(learned.mask.sum()),
        "principal_axis_rad": float(learned.principal_axis),
        "grasp_xyz_O": [round(float(v), 4) for v in grasp.X_FG[:3, 3]],
        "grasp_width_m": round(float(grasp.width), 4),
        "handedness": learned.extra.get("handedness"),
        "timings_s": {k: round(v, 4) for k, v in result.timings.items()},
    }
    out = Output(args.json)
    out.say(f"learned '{learned.name}' (id {learned.id}) in {path}: mask {summary['mask_px']} px, "
            f"grasp at {summary['grasp_xyz_O']} m in O, width {summary['grasp_width_m']} m, "
            f"{result.timings['total']:.2f} s")
    out.write(summary, indent=2)
    return 0


def _file_inputs(args) -> dict:
    from graspdiagram.errors import PerceptionError
    from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeConfig, MediaPipeHandTracker
    from graspdiagram.registration.files import parse_intrinsics, read_depth, read_pose, read_rgb

    if not args.object_image or not args.grasp_image:
        raise PerceptionError("learn needs --object-image and --grasp-image (or --sim)",
                              "give the image of the object alone and the image of the hand grasping it")
    object_rgb, grasp_rgb = read_rgb(args.object_image), read_rgb(args.grasp_image)
    d_obj = args.depth_object or args.depth
    d_grasp = args.depth_grasp or args.depth
    if not d_obj or not d_grasp:
        raise PerceptionError(
            "learn needs depth images to place the grasp in 3D",
            "give --depth-object D1 --depth-grasp D2 (or --depth D for a still scene)",
        )
    intrinsics = parse_intrinsics(args.intrinsics, object_rgb.shape[1], object_rgb.shape[0])
    if intrinsics is None:
        raise PerceptionError("learn needs the camera intrinsics", "give --intrinsics fx,fy,cx,cy (pixels)")
    return dict(
        object_rgb=object_rgb,
        grasp_rgb=grasp_rgb,
        object_depth=read_depth(d_obj, args.depth_scale),
        grasp_depth=read_depth(d_grasp, args.depth_scale),
        intrinsics=intrinsics,
        X_WC_object=read_pose(args.camera_pose_object),
        X_WC_grasp=read_pose(args.camera_pose_grasp),
        tracker=MediaPipeHandTracker(MediaPipeConfig(image_is_mirrored=args.mirrored)),
    )


def _sim_inputs(args) -> dict:
    import math

    import numpy as np
    from pydrake.math import RigidTransform, RollPitchYaw

    from graspdiagram.simulated.demonstration import simulate_demonstration
    from graspdiagram.station.objects import object_info
    from graspdiagram.geometry import look_at

    info = object_info(args.name)  # a clear error for names that are no shipped object
    rng = np.random.default_rng(args.seed)
    X_WO = RigidTransform(RollPitchYaw(0, 0, rng.uniform(-math.pi, math.pi)),
                          [rng.uniform(0.4, 0.55), rng.uniform(-0.1, 0.1), 0.0])
    azimuth = rng.uniform(-math.pi, math.pi)
    eye = X_WO.translation() + 0.55 * np.array([0.4 * math.cos(azimuth), 0.4 * math.sin(azimuth), 0.9])
    demo = simulate_demonstration(info.model_path.stem, X_WO, look_at(eye, X_WO.translation()))
    oi, gi = demo.object_images, demo.grasp_images
    print(f"simulated demonstration of {info.name} (seed {args.seed})", file=sys.stderr)
    return dict(object_rgb=oi.color, grasp_rgb=gi.color, object_depth=oi.depth, grasp_depth=gi.depth,
                intrinsics=oi.intrinsics, X_WC_object=oi.X_WC, X_WC_grasp=gi.X_WC, hands=demo.hands)


# ---- bench --------------------------------------------------------------------------------


def _bench(args) -> int:
    from graspdiagram.bench.provenance import RunRecord
    from graspdiagram.bench.registration import (
        RANDOM_URDF_SCENES,
        REGISTRATION_SETS,
        RegistrationBenchConfig,
        bench_registration,
        plot_segmentation,
    )

    record = RunRecord()
    check_range("registrations", args.registrations, 1)
    check_range("scenes", args.scenes, 1)
    urdf_scenes = RANDOM_URDF_SCENES[args.set] if args.random_urdf_scenes is None else args.random_urdf_scenes
    check_range("random-urdf-scenes", urdf_scenes, 0)
    if urdf_scenes and args.set != "eval":
        raise GraspDiagramError(
            f"--random-urdf-scenes {urdf_scenes} with --set {args.set}: random_urdfs are evaluation data",
            "leave --random-urdf-scenes out (dev scores household scenes only), or pass --set eval")
    check_range("views", args.views, 1)
    if args.object_views:
        if args.object_views not in object_names():
            raise GraspDiagramError(f"--object {args.object_views!r} is no shipped object",
                                    f"name one of: {', '.join(object_names())}")
    chosen = choose_set(REGISTRATION_SETS, args.set, args.seed,
                        max(args.registrations, args.scenes, urdf_scenes, args.views if args.object_views else 0))
    cfg = RegistrationBenchConfig(registrations=args.registrations, scenes=args.scenes,
                                  random_urdf_scenes=urdf_scenes, object_views=args.object_views, views=args.views)
    cfg.segmenter.prompt_whole_object = args.whole_object == "on"  # its own TabletopConfig (default_factory)
    out = Output(args.json)
    out.say(chosen.set.announce())
    payload = bench_registration(cfg, chosen)
    payload["run"] = record.finish({"bench": cfg, "first_seed": chosen.seeds.start})
    reg, seg = payload["registration"], payload["segmentation"]
    out.say(f"registration (the simulator's true hand landmarks): {reg['succeeded']}/{reg['n']} ok, "
            f"median {reg['median_s']:.3f} s "
            f"({reg['median_with_mediapipe_s']:.3f} s with a MediaPipe pass, "
            f"{reg['median_with_mediapipe_cpu_s']:.3f} s CPU; goal < 0.5 s; load average "
            f"{reg['load_average_1min_before_after'][0]:.1f}); "
            f"grasp transfer error median {reg['transfer_position_error_m']['median'] * 100:.2f} cm; "
            f"registration mask IoU mean {_num(reg['mean_mask_iou'])}, "
            f"{_pct(reg['fraction_mask_iou_ge_0.9'])} at >= 0.9")
    for name, s in seg.items():
        out.say(f"segmentation ({name}): median IoU {s['median_iou']:.3f}, mean {s['mean_iou']:.3f} over "
                f"{s['objects_scored']} objects in {s['scenes']} scenes; {s['fraction_iou_ge_0.9']:.0%} at >= 0.9")
    views = payload.get("object_views")
    if views:
        a, c = views["alone"], views["clutter"]
        out.say(f"{views['object']} alone: the prompted segment (what registration keeps) whole in "
                f"{_pct(a['prompted_whole_rate'])} of {a['n']} views, IoU >= 0.9 in "
                f"{_pct(a['prompted_fraction_iou_ge_0.9'])} (mean {_num(a['prompted_mean_iou'])}); unprompted one "
                f"segment in {_pct(a['whole_rate'])}; in clutter (unprompted): one segment in "
                f"{_pct(c['whole_rate'])} of {c['n']} scenes ({len(c['skipped_seeds'])} skipped)")
    plot = args.plot or out.beside(".png")
    if plot is not None and plot_segmentation(seg, plot) is not None:
        out.say(f"wrote {plot}")
    out.write(payload)
    return 0
