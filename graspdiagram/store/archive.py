"""Export / import of a store as one zip file: manifest.json + PNG images + .npy arrays.

The zip is written to a temporary file beside the target and renamed into place, so a reader
never sees half an export. Trained-weights files named by demonstrations are bundled when they
exist and, on import, written beside the store (`<store stem>-weights/`). Import is all or
nothing: one transaction; weights files written for a failed import are removed again.
Member names are read from the manifest and never used as paths on disk.
"""

from __future__ import annotations

import json
import re
import time
import uuid
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

from graspdiagram.atomic import replacing, write_bytes
from graspdiagram.errors import StoreError
from graspdiagram.store import codecs
from graspdiagram.store.rows import demo_row, object_row
from graspdiagram.values import Demonstration, LearnedObject, ParallelGrasp

if TYPE_CHECKING:
    from graspdiagram.store.db import ObjectStore

FORMAT = "graspdiagram-objects"
FORMAT_VERSION = 1


def export_store(store: "ObjectStore", path: Path) -> None:
    objects, demos = store._snapshot()
    path = path.expanduser()
    if path.is_dir():
        raise StoreError(f"export target {path} is a folder", "pass a file name, e.g. objects.zip")
    manifest = {"format": FORMAT, "version": FORMAT_VERSION, "created_at": time.time(),
                "source": str(store.path), "objects": [], "demonstrations": []}
    with replacing(path) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for i, obj in enumerate(objects):
            manifest["objects"].append(_write_object(zf, f"objects/{i:04d}", obj))
        for i, demo in enumerate(demos):
            manifest["demonstrations"].append(_write_demo(zf, f"demonstrations/{i:04d}", demo))
        zf.writestr("manifest.json", json.dumps(manifest, indent=1, sort_keys=True))


def _write_object(zf: zipfile.ZipFile, prefix: str, obj: LearnedObject) -> dict:
    files = {"image_rgb": f"{prefix}/image.png", "mask": f"{prefix}/mask.png",
             "name_embedding": f"{prefix}/name_embedding.npy"}
    zf.writestr(files["image_rgb"], codecs.encode_rgb_png(obj.image_rgb))
    zf.writestr(files["mask"], codecs.encode_mask_png(obj.mask))
    zf.writestr(files["name_embedding"], codecs.encode_array(obj.name_embedding))
    if obj.hand_landmarks_O is not None:
        files["hand_landmarks_O"] = f"{prefix}/hand_landmarks_O.npy"
        zf.writestr(files["hand_landmarks_O"], codecs.encode_array(obj.hand_landmarks_O))
    grasp = None
    if obj.grasp is not None:
        files["grasp_X_FG"] = f"{prefix}/grasp_X_FG.npy"
        zf.writestr(files["grasp_X_FG"], codecs.encode_array(obj.grasp.X_FG))
        grasp = {"width": obj.grasp.width, "frame": obj.grasp.frame, "extra": obj.grasp.extra}
    return {"name": obj.name, "principal_axis": obj.principal_axis, "method": obj.method,
            "learned_at": obj.learned_at, "embedding_model": obj.embedding_model,
            "extra": obj.extra, "grasp": grasp, "files": files}


def _write_demo(zf: zipfile.ZipFile, prefix: str, demo: Demonstration) -> dict:
    files = {"hover_rgb": f"{prefix}/hover.png", "X_WHover": f"{prefix}/X_WHover.npy",
             "X_WGrasp": f"{prefix}/X_WGrasp.npy"}
    zf.writestr(files["hover_rgb"], codecs.encode_rgb_png(demo.hover_rgb))
    zf.writestr(files["X_WHover"], codecs.encode_array(demo.X_WHover))
    zf.writestr(files["X_WGrasp"], codecs.encode_array(demo.X_WGrasp))
    if demo.weights_path and Path(demo.weights_path).is_file():
        files["weights"] = f"{prefix}/weights{Path(demo.weights_path).suffix}"
        zf.write(demo.weights_path, files["weights"])
    return {"object_name": demo.object_name, "arm": demo.arm, "gripper_width": demo.gripper_width,
            "gripper_force": demo.gripper_force, "weights_path": demo.weights_path,
            "recorded_at": demo.recorded_at, "extra": demo.extra, "files": files}


def read_archive(path: Path) -> tuple[list[LearnedObject], list[tuple[Demonstration, bytes | None, str]]]:
    """The records of an export; each demonstration comes with its bundled weights (or None)
    and their file suffix."""
    path = path.expanduser()
    fix = "pass a file written by `graspdiagram objects export`"
    if not path.is_file():
        raise StoreError(f"export file {path} does not exist", fix)
    try:
        with zipfile.ZipFile(path) as zf:
            manifest = json.loads(zf.read("manifest.json"))
            if manifest.get("format") != FORMAT:
                raise StoreError(f"{path} is a zip file but not a graspdiagram export", fix)
            if int(manifest.get("version", 0)) > FORMAT_VERSION:
                raise StoreError(
                    f"{path} is export format {manifest['version']}, newer than this graspdiagram "
                    f"reads ({FORMAT_VERSION})", "upgrade graspdiagram to import it")
            objects = [_read_object(zf, entry) for entry in manifest["objects"]]
            demos = [_read_demo(zf, entry) for entry in manifest["demonstrations"]]
    except zipfile.BadZipFile as err:
        raise StoreError(f"{path} is not a graspdiagram export (not a zip file: {err})", fix) from err
    except (KeyError, TypeError, ValueError) as err:
        raise StoreError(f"export {path} is incomplete or damaged ({err!r})", fix) from err
    return objects, demos


def _read_object(zf: zipfile.ZipFile, entry: dict) -> LearnedObject:
    files = entry["files"]
    grasp = None
    if entry.get("grasp") is not None:
        grasp = ParallelGrasp(X_FG=codecs.decode_array(zf.read(files["grasp_X_FG"])),
                              width=float(entry["grasp"]["width"]),
                              frame=str(entry["grasp"]["frame"]), extra=entry["grasp"]["extra"])
    hand = files.get("hand_landmarks_O")
    return LearnedObject(
        name=str(entry["name"]),
        name_embedding=codecs.decode_array(zf.read(files["name_embedding"])),
        image_rgb=codecs.decode_rgb_png(zf.read(files["image_rgb"])),
        mask=codecs.decode_mask_png(zf.read(files["mask"])),
        principal_axis=float(entry["principal_axis"]),
        method=str(entry["method"]),
        hand_landmarks_O=None if hand is None else codecs.decode_array(zf.read(hand)),
        grasp=grasp,
        learned_at=float(entry["learned_at"]),
        embedding_model=str(entry.get("embedding_model", "")),
        extra=dict(entry.get("extra", {})),
    )


def _read_demo(zf: zipfile.ZipFile, entry: dict) -> tuple[Demonstration, bytes | None, str]:
    files = entry["files"]
    demo = Demonstration(
        object_name=str(entry["object_name"]), arm=str(entry["arm"]),
        X_WHover=codecs.decode_array(zf.read(files["X_WHover"])),
        X_WGrasp=codecs.decode_array(zf.read(files["X_WGrasp"])),
        gripper_width=float(entry["gripper_width"]), gripper_force=float(entry["gripper_force"]),
        hover_rgb=codecs.decode_rgb_png(zf.read(files["hover_rgb"])),
        weights_path=entry.get("weights_path"), recorded_at=float(entry["recorded_at"]),
        extra=dict(entry.get("extra", {})),
    )
    weights = zf.read(files["weights"]) if "weights" in files else None
    suffix = Path(files["weights"]).suffix if "weights" in files else ""
    return demo, weights, suffix


def import_archive(store: "ObjectStore", path: Path, replace: bool = False) -> list[str]:
    objects, demos = read_archive(path)
    object_rows = [object_row(obj) for obj in objects]
    folded = [obj.name.casefold() for obj in objects]
    if len(set(folded)) != len(folded):
        raise StoreError(f"export {path} names one object twice", "re-export it from a store")
    names = {obj.name.casefold(): obj.name for obj in objects}
    for demo, _, _ in demos:
        names.setdefault(demo.object_name.casefold(), demo.object_name)
    written: list[Path] = []
    try:
        with store._writing() as conn:
            clashes = [name for name in names.values() if conn.execute(
                "SELECT 1 FROM objects WHERE name = ? UNION ALL "
                "SELECT 1 FROM demonstrations WHERE object_name = ?", (name, name)).fetchone()]
            if clashes and not replace:
                raise StoreError(
                    f"store {store.path} already holds {', '.join(map(repr, clashes))}; nothing was imported",
                    "forget or rename those first, or import with --replace (replace=True) to "
                    "overwrite them and their demonstrations",
                )
            for name in clashes:  # replace: the archive's demonstrations supersede ours
                conn.execute("DELETE FROM demonstrations WHERE object_name = ?", (name,))
            for row in object_rows:
                store._put_object(conn, row, replace=True)
            for demo, weights, suffix in demos:
                if weights is not None:
                    target = _weights_target(store, demo.object_name, suffix)
                    write_bytes(target, weights, durable=True)
                    written.append(target)
                    demo.weights_path = str(target)
                store._put_demonstration(conn, demo_row(demo))
    except BaseException:
        for target in written:
            target.unlink(missing_ok=True)
        raise
    return [obj.name for obj in objects]


def _weights_target(store: "ObjectStore", object_name: str, suffix: str) -> Path:
    folder = store.path.parent / f"{store.path.stem}-weights"
    folder.mkdir(parents=True, exist_ok=True)
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", object_name)[:40] or "object"
    return folder / f"{stem}-{uuid.uuid4().hex[:8]}{suffix or '.bin'}"
