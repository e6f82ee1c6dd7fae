"""The object store's rows: LearnedObject and Demonstration to and from SQLite row tuples,
with the checks every record passes before it is written.

The column lists name the row tuples' order; db.py and archive.py both build rows here.
"""

from __future__ import annotations

import numpy as np

from graspdiagram.errors import StoreError
from graspdiagram.store import codecs
from graspdiagram.values import Demonstration, LearnedObject, ParallelGrasp

METHODS = ("imitation", "single-demo")

OBJECT_COLUMNS = (
    "id, name, name_embedding, embedding_model, image_png, mask_png, principal_axis, method, "
    "hand_landmarks, grasp_X_FG, grasp_width, grasp_frame, grasp_extra, learned_at, extra, pronunciation"
)
N_OBJECT_COLUMNS = len(OBJECT_COLUMNS.split(","))
# The name's pronunciation key (schema v3) travels in LearnedObject.extra under this key: it is
# its own column in the file, and an export (archive.py) carries it with the other details.
PRONUNCIATION = "pronunciation"
DEMO_COLUMNS = (
    "id, object_name, arm, X_WHover, X_WGrasp, gripper_width, gripper_force, hover_png, "
    "weights_path, recorded_at, extra"
)



def check_name(name: str) -> str:
    name = " ".join(str(name).split())
    if not name:
        raise StoreError("an object name must not be empty", "give the object a name")
    return name


def check_embedding(embedding: np.ndarray) -> np.ndarray:
    vector = np.asarray(embedding, dtype=np.float32)
    if vector.ndim != 1 or vector.size == 0 or not np.all(np.isfinite(vector)):
        raise StoreError(
            f"a name embedding must be a finite 1-D vector, got shape {vector.shape}",
            "encode the name with graspdiagram.language.semantic.SentenceEncoder",
        )
    return vector


def check_transform(X: np.ndarray, what: str) -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.shape != (4, 4) or not np.all(np.isfinite(X)):
        raise StoreError(f"{what} must be a finite (4, 4) transform, got shape {X.shape}",
                         "pass a homogeneous transform, e.g. RigidTransform.GetAsMatrix4()")
    return X


def object_row(obj: LearnedObject) -> tuple:
    name = check_name(obj.name)
    embedding = check_embedding(obj.name_embedding)
    image = np.asarray(obj.image_rgb)
    mask = np.asarray(obj.mask)
    if mask.shape != image.shape[:2]:
        raise StoreError(f"object {name!r}: mask {mask.shape} and image {image.shape} differ in size",
                         "pass the mask of the segmented image, same height and width")
    if obj.method not in METHODS:
        raise StoreError(f"object {name!r}: method {obj.method!r} is not one of {METHODS}",
                         "set method to 'imitation' or 'single-demo'")
    hand = None
    if obj.hand_landmarks_O is not None:
        landmarks = np.asarray(obj.hand_landmarks_O, dtype=np.float64)
        if landmarks.ndim != 2 or landmarks.shape[1] != 3:
            raise StoreError(f"object {name!r}: hand landmarks must be (21, 3), got {landmarks.shape}",
                             "pass the 21 MediaPipe key points in the object frame")
        hand = codecs.encode_array(landmarks)
    X_FG = width = frame = grasp_extra = None
    if obj.grasp is not None:
        X_FG = codecs.encode_array(check_transform(obj.grasp.X_FG, f"object {name!r}: grasp X_FG"))
        width, frame = float(obj.grasp.width), str(obj.grasp.frame)
        grasp_extra = codecs.encode_json(obj.grasp.extra)
    return (
        name, codecs.encode_array(embedding), str(obj.embedding_model),
        codecs.encode_rgb_png(image), codecs.encode_mask_png(mask), float(obj.principal_axis),
        obj.method, hand, X_FG, width, frame, grasp_extra, float(obj.learned_at),
        codecs.encode_json({k: v for k, v in obj.extra.items() if k != PRONUNCIATION}),
        check_pronunciation(obj.extra.get(PRONUNCIATION, "")),
    )


def check_pronunciation(key) -> str:
    if not isinstance(key, str):
        raise StoreError(f"a pronunciation key must be text, got {type(key).__name__}",
                         "make it with graspdiagram.language.pronounce.make_key")
    return key.strip()


def object_from_row(row) -> LearnedObject:
    (oid, name, emb, emb_model, image_png, mask_png, axis, method, hand, X_FG, width, frame,
     grasp_extra, learned_at, extra, pronunciation) = row
    grasp = None
    if X_FG is not None:
        grasp = ParallelGrasp(X_FG=codecs.decode_array(X_FG), width=float(width),
                              frame=frame or "object", extra=codecs.decode_json(grasp_extra))
    return LearnedObject(
        name=name,
        name_embedding=codecs.decode_array(emb).astype(np.float32),
        image_rgb=codecs.decode_rgb_png(image_png),
        mask=codecs.decode_mask_png(mask_png),
        principal_axis=float(axis),
        method=method,
        hand_landmarks_O=None if hand is None else codecs.decode_array(hand),
        grasp=grasp,
        learned_at=float(learned_at),
        embedding_model=emb_model,
        extra={**codecs.decode_json(extra), **({PRONUNCIATION: pronunciation} if pronunciation else {})},
        id=int(oid),
    )


def demo_row(demo: Demonstration) -> tuple:
    name = check_name(demo.object_name)
    if not str(demo.arm).strip():
        raise StoreError("a demonstration needs its arm ('panda' or 'gen3')", "set Demonstration.arm")
    return (
        name, str(demo.arm),
        codecs.encode_array(check_transform(demo.X_WHover, "X_WHover")),
        codecs.encode_array(check_transform(demo.X_WGrasp, "X_WGrasp")),
        float(demo.gripper_width), float(demo.gripper_force),
        codecs.encode_rgb_png(demo.hover_rgb),
        None if demo.weights_path is None else str(demo.weights_path),
        float(demo.recorded_at), codecs.encode_json(demo.extra),
    )


def demo_from_row(row) -> Demonstration:
    (did, name, arm, X_WHover, X_WGrasp, width, force, hover_png, weights, recorded_at, extra) = row
    return Demonstration(
        object_name=name, arm=arm,
        X_WHover=codecs.decode_array(X_WHover), X_WGrasp=codecs.decode_array(X_WGrasp),
        gripper_width=float(width), gripper_force=float(force),
        hover_rgb=codecs.decode_rgb_png(hover_png), weights_path=weights,
        recorded_at=float(recorded_at), extra=codecs.decode_json(extra), id=int(did),
    )
