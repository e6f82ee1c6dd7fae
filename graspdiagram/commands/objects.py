"""`graspdiagram objects list|show|forget|rename|export|import`: what the robot has learned."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from graspdiagram.commands.options import Output, add_json_option, add_store_option


def register(sub, bench_sub) -> None:
    objects = sub.add_parser("objects", help="list, show, rename, forget, export, import learned objects")
    osub = objects.add_subparsers(dest="objects_command", required=True, metavar="ACTION")

    def action(name: str, help: str, func):
        parser = osub.add_parser(name, help=help)
        add_store_option(parser)
        parser.set_defaults(func=func)
        return parser

    p = action("list", "one line per learned object", run_list)
    add_json_option(p, "the store's objects")
    p = action("show", "every field of one object and its demonstrations", run_show)
    p.add_argument("name", help="object name or id")
    add_json_option(p, "every field")
    p.add_argument("--save-images", type=Path, metavar="DIR", help="write its image and mask as PNG files here")
    p = action("forget", "delete an object, its cached features and its demonstrations", run_forget)
    p.add_argument("name", help="object name or id")
    p = action("rename", "rename an object (its name embedding is re-encoded)", run_rename)
    p.add_argument("old")
    p.add_argument("new")
    p.add_argument("--keep-embedding", action="store_true", help="do not re-encode the name")
    p = action("export", "write every object and demonstration to one zip file", run_export)
    p.add_argument("file", type=Path)
    p = action("import", "add the objects of an export file (all or nothing)", run_import)
    p.add_argument("file", type=Path)
    p.add_argument("--replace", action="store_true", help="overwrite objects with the same names")


def _open(args):
    from graspdiagram.store import ObjectStore

    return ObjectStore(args.store)


def _when(seconds: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(seconds)) if seconds else "-"


def _summary(obj, n_demos: int) -> dict:
    return {
        "id": obj.id, "name": obj.name, "method": obj.method, "learned_at": obj.learned_at,
        "image_size": list(obj.image_rgb.shape[:2]), "mask_pixels": int(obj.mask.sum()),
        "principal_axis": obj.principal_axis, "has_hand_landmarks": obj.hand_landmarks_O is not None,
        "has_grasp": obj.grasp is not None, "embedding_model": obj.embedding_model,
        "embedding_dim": int(obj.name_embedding.shape[0]), "demonstrations": n_demos, "extra": obj.extra,
    }


def run_list(args: argparse.Namespace) -> int:
    with _open(args) as store:
        objects = store.list_objects()
        demos = store.list_demonstrations()
        rows = [_summary(o, sum(d.object_name.casefold() == o.name.casefold() for d in demos)) for o in objects]
        path = store.path
    out = Output(args.json)
    out.say(f"store {path}: {len(rows)} object(s)")
    for r in rows:
        out.say(f"{r['id']:>4}  {r['name']:<24} {r['method']:<12} learned {_when(r['learned_at'])}  "
                f"demos {r['demonstrations']}")
    out.write({"store": str(path), "objects": rows})
    return 0


def run_show(args: argparse.Namespace) -> int:
    with _open(args) as store:
        obj = store.get_object(args.name)
        demos = store.list_demonstrations(obj.name)
    info = _summary(obj, len(demos))
    if obj.grasp is not None:
        info["grasp"] = {"X_FG": obj.grasp.X_FG.tolist(), "width": obj.grasp.width,
                         "frame": obj.grasp.frame, "extra": obj.grasp.extra}
    if obj.hand_landmarks_O is not None:
        info["hand_landmarks_O"] = obj.hand_landmarks_O.tolist()
    info["demonstration_list"] = [
        {"id": d.id, "arm": d.arm, "recorded_at": d.recorded_at, "gripper_width": d.gripper_width,
         "gripper_force": d.gripper_force, "weights_path": d.weights_path,
         "X_WHover": d.X_WHover.tolist(), "X_WGrasp": d.X_WGrasp.tolist(),
         "hover_size": list(d.hover_rgb.shape[:2])} for d in demos]
    if args.save_images:
        info["saved"] = _save_images(obj, args.save_images)
    out = Output(args.json)
    for key, value in info.items():
        if key in ("hand_landmarks_O", "demonstration_list"):
            continue
        out.say(f"{key:>18}: {value}")
    for d in info["demonstration_list"]:
        out.say(f"     demonstration {d['id']}: {d['arm']}, recorded {_when(d['recorded_at'])}, "
                f"weights {d['weights_path'] or '-'}")
    out.write(info)
    return 0


def _save_images(obj, folder: Path) -> list[str]:
    from graspdiagram.atomic import write_bytes
    from graspdiagram.store import codecs

    stem = "".join(c if c.isalnum() else "_" for c in obj.name)
    image, mask = folder / f"{stem}_image.png", folder / f"{stem}_mask.png"
    write_bytes(image, codecs.encode_rgb_png(obj.image_rgb))
    write_bytes(mask, codecs.encode_mask_png(obj.mask))
    return [str(image), str(mask)]


def run_forget(args: argparse.Namespace) -> int:
    with _open(args) as store:
        n_demos = len(store.list_demonstrations(args.name))
        store.forget_object(args.name)
    print(f"forgot {args.name!r} and {n_demos} demonstration(s)")
    return 0


def run_rename(args: argparse.Namespace) -> int:
    with _open(args) as store:
        embedding = model_id = None
        if not args.keep_embedding and _is_object(store, args.old):
            from graspdiagram.language.semantic import SentenceEncoder

            encoder = SentenceEncoder()
            embedding, model_id = encoder.encode_one(args.new), encoder.model_id
        store.rename_object(args.old, args.new, new_embedding=embedding, embedding_model=model_id)
    print(f"renamed {args.old!r} to {args.new!r}" + ("" if embedding is None else " (name re-encoded)"))
    return 0


def _is_object(store, name: str) -> bool:
    from graspdiagram.errors import StoreError

    try:
        store.get_object(name)
        return True
    except StoreError:
        return False


def run_export(args: argparse.Namespace) -> int:
    with _open(args) as store:
        n = len(store.object_names())
        store.export(args.file)
    print(f"exported {n} object(s) from {store.path} to {args.file}")
    return 0


def run_import(args: argparse.Namespace) -> int:
    with _open(args) as store:
        names = store.import_from(args.file, replace=args.replace)
    print(f"imported {len(names)} object(s) into {store.path}: {', '.join(names) or '-'}")
    return 0
