"""`graspdiagram bench registration`: registration speed and grasp error, segmentation IoU.

Seeds and data come from the chosen set (SETS, docs/evaluation.md): dev (household scenes,
seeds 0-4999) chooses settings, eval (seeds from 5000, household objects and random_urdfs) only
reports. Registration timings use the simulator's true hand landmarks (see below).

- Registration: N simulated demonstrations (random object, pose, viewpoint, distractors;
  seeds from the set's first), each registered from its two rendered RGB-D images into a temp
  store. Timed: both images to stored object (segmentation, grasp, name encoding, store
  write), with warm models; a MediaPipe pass over the grasp image is timed as well (it
  finds no hand in the rendered image, the simulated tracker gives the landmarks instead), so
  `with_mediapipe` is what a real camera costs. Grasp error: the stored grasp, transferred to
  the same object moved to a new random pose and segmented again, against the hand's true
  pinch moved with the object (the paper's "gripping error").
- Segmentation: mask IoU of the default segmenter against the renderer's label image over
  `scenes` cluttered scenes (the same seeds as the registrations); per
  object the best-overlapping segment; median, mean and share >= 0.9 over all objects. In the
  eval set the same on pybullet_data's random_urdfs (shapes never looked at while tuning).
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from tqdm import tqdm

from graspdiagram.atomic import replacing
from graspdiagram.bench.common import median
from graspdiagram.bench.sets import Chosen, registration_sets
from graspdiagram.language.semantic import SentenceEncoder
from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker
from graspdiagram.perception.segmentation.tabletop import TabletopConfig, TabletopSegmenter
from graspdiagram.registration.grasp_from_hand import object_frame, pinch_frame, transfer_grasp
from graspdiagram.registration.register import register_object, segment_points_W
from graspdiagram.simulated.demonstration import random_demonstration
from graspdiagram.simulated.scenes import (
    best_iou_per_object,
    generate_clutter_scene,
    mask_iou,
    random_urdf_paths,
    render_scene,
    renderable_random_urdf,
)
from graspdiagram.station.objects import object_names
from graspdiagram.station.scene import render_tabletop
from graspdiagram.store import ObjectStore

REGISTRATION_SETS = registration_sets()
SETS = tuple(s.set for s in REGISTRATION_SETS.values())
RANDOM_URDF_SCENES = {"dev": 0, "eval": 20}  # random_urdfs are evaluation data only


@dataclass
class RegistrationBenchConfig:
    registrations: int = 20
    scenes: int = 50
    random_urdf_scenes: int = 0
    min_visible_px: int = 150  # objects with fewer visible pixels are not scored
    segmenter: TabletopConfig = field(default_factory=TabletopConfig)  # registration's and the IoU scenes'


def bench_registration(cfg: RegistrationBenchConfig, chosen: Chosen, progress: bool = True) -> dict:
    """Registrations and scenes both take seeds from chosen.seeds.start."""
    names = object_names()
    # One thread: a single short name encodes in ~20 ms; two threads on a busy 2-core machine
    # wait on each other (measured 0.3-1 s per name under load).
    encoder = SentenceEncoder(threads=1)
    load_before = os.getloadavg()
    segmenter = TabletopSegmenter(cfg.segmenter)
    mediapipe = MediaPipeHandTracker()
    t = time.perf_counter()
    encoder.encode(["warm up"])
    cold_encoder_s = time.perf_counter() - t
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        store = ObjectStore(Path(tmp) / "bench.db")
        seeds = range(chosen.seeds.start, chosen.seeds.start + cfg.registrations)
        for seed in tqdm(seeds, desc="registrations", disable=not progress):
            demo = random_demonstration(seed, names)
            oi, gi = demo.object_images, demo.grasp_images
            t, c = time.perf_counter(), time.process_time()
            mediapipe.detect(gi.color, gi.depth, gi.intrinsics)
            mediapipe_s, mediapipe_cpu = time.perf_counter() - t, time.process_time() - c
            row = {"seed": seed, "object": demo.object_name, "mediapipe_s": mediapipe_s}
            c = time.process_time()
            try:
                result = register_object(
                    f"{demo.object_name} {seed}", oi.color, gi.color, oi.depth, gi.depth,
                    oi.intrinsics, oi.X_WC, gi.X_WC, store=store, encoder=encoder,
                    segmenter=segmenter, hands=demo.hands)
            except Exception as err:  # a failed registration is a result too
                row["error"] = str(err).splitlines()[0]
                rows.append(row)
                continue
            row.update(total_s=result.timings["total"], timings=result.timings)
            row["with_mediapipe_s"] = result.timings["total"] + mediapipe_s
            row["with_mediapipe_cpu_s"] = time.process_time() - c + mediapipe_cpu
            gt = oi.label == oi.labels[demo.object_name]
            row["mask_iou"] = _iou(gt, result.segment.mask)
            row.update(_transfer_error(demo, result, segmenter, seed))
            rows.append(row)
        store.close()
    mediapipe.close()
    ok = [r for r in rows if "error" not in r]
    registration = {
        "n": len(rows),
        "succeeded": len(ok),
        "failures": [{"seed": r["seed"], "object": r["object"], "error": r["error"]}
                     for r in rows if "error" in r],
        "median_s": median([r["total_s"] for r in ok]),
        "median_with_mediapipe_s": median([r["with_mediapipe_s"] for r in ok]),
        "median_with_mediapipe_cpu_s": median([r["with_mediapipe_cpu_s"] for r in ok]),
        "load_average_1min_before_after": [load_before[0], os.getloadavg()[0]],
        "p90_with_mediapipe_s": float(np.percentile([r["with_mediapipe_s"] for r in ok], 90)) if ok else None,
        "median_stage_s": {k: median([r["timings"][k] for r in ok]) for k in ("segment", "encode", "store")},
        "cold_encoder_load_s": cold_encoder_s,
        "goal_median_s": 0.5,
        "median_mask_iou": median([r["mask_iou"] for r in ok]),
        "transfer_position_error_m": {
            "median": median([r.get("transfer_pos_m") for r in ok]),
            "p90": _pct([r.get("transfer_pos_m") for r in ok], 90),
            "within_1cm": _frac([r.get("transfer_pos_m") for r in ok], 0.01),
        },
        "transfer_closing_axis_error_deg": {"median": median([r.get("transfer_axis_deg") for r in ok])},
        "rows": rows,
    }
    segmentation = segmentation_iou(cfg, chosen.seeds.start, progress)
    return {
        "benchmark": "registration",
        "set": chosen.set.as_json(),
        "registration": registration,
        "segmentation": segmentation,
    }


def segmentation_iou(cfg: RegistrationBenchConfig, first_seed: int, progress: bool = True) -> dict:
    segmenter = TabletopSegmenter(cfg.segmenter)
    out = {}
    sets = [("shipped_objects", object_names(), cfg.scenes, None)]
    if cfg.random_urdf_scenes:
        sets.append(("random_urdfs", random_urdf_paths(range(1000)), cfg.random_urdf_scenes,
                     renderable_random_urdf))
    for set_name, candidates, n, prepare in sets:
        per_object, per_scene, seg_times = [], [], []
        for seed in tqdm(range(first_seed, first_seed + n), desc=f"scenes ({set_name})",
                         disable=not progress):
            scene = generate_clutter_scene(seed, candidates, prepare=prepare)
            r = render_scene(scene)
            t = time.perf_counter()
            segments = segmenter.segment(r.color, r.depth, r.intrinsics)
            seg_times.append(time.perf_counter() - t)
            ious = best_iou_per_object(r.object_masks(cfg.min_visible_px), [s.mask for s in segments])
            per_object += [{"seed": seed, "object": Path(k).stem, "iou": v} for k, v in ious.items()]
            if ious:
                per_scene.append(float(np.median(list(ious.values()))))
        values = [r["iou"] for r in per_object]
        out[set_name] = {
            "scenes": n,
            "seeds": [first_seed, first_seed + n - 1],
            "objects_scored": len(values),
            "median_iou": median(values),
            "mean_iou": float(np.mean(values)) if values else None,
            "fraction_iou_ge_0.9": _frac_ge(values, 0.9),
            "median_of_scene_medians": median(per_scene),
            "median_segment_s": median(seg_times),
            "per_object_median": _group_median(per_object) if set_name == "shipped_objects" else None,
            "goal_median_iou": 0.9,
        }
    return out


def _transfer_error(demo, result, segmenter, seed: int) -> dict:
    """Moves the object to a new pose, segments it again and transfers the stored grasp."""
    rng = np.random.default_rng(seed + 7919)
    X_old = demo.X_WO
    X_new = RigidTransform(
        RollPitchYaw(0, 0, RollPitchYaw(X_old.rotation()).yaw_angle() + rng.uniform(-math.pi, math.pi)),
        X_old.translation() + np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0.0]))
    images = render_tabletop([(demo.object_name, X_new)], demo.X_WC)
    gt = images.label == images.labels[demo.object_name]
    segments = segmenter.segment(images.color, images.depth, images.intrinsics)
    if not segments:
        return {"transfer_error": "no segment"}
    # which segment is the object is the matcher's job; here the best-overlapping one
    best = max(segments, key=lambda s: mask_iou(gt, s.mask))
    X_WC = images.X_WC.GetAsMatrix4()
    X_WO_est = object_frame(segment_points_W(best, images.depth, images.intrinsics, X_WC))
    X_pred = transfer_grasp(result.learned.grasp, X_WO_est)
    X_demo, _ = pinch_frame(demo.keypoints_W)
    X_true = X_new.GetAsMatrix4() @ np.linalg.inv(X_old.GetAsMatrix4()) @ X_demo
    pos = float(np.linalg.norm(X_pred[:3, 3] - X_true[:3, 3]))
    cos = abs(float(X_pred[:3, 1] @ X_true[:3, 1]))  # the closing axis has no sign
    return {"transfer_pos_m": pos, "transfer_axis_deg": math.degrees(math.acos(min(cos, 1.0)))}


def _iou(a, b) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def _pct(values, q):
    values = [v for v in values if v is not None]
    return float(np.percentile(values, q)) if values else None


def _frac(values, limit):
    values = [v for v in values if v is not None]
    return float(np.mean([v <= limit for v in values])) if values else None


def _frac_ge(values, limit):
    return float(np.mean([v >= limit for v in values])) if values else None


def _group_median(rows) -> dict:
    groups: dict[str, list[float]] = {}
    for r in rows:
        groups.setdefault(r["object"], []).append(r["iou"])
    return {k: round(float(np.median(v)), 3) for k, v in sorted(groups.items())}


def plot_segmentation(segmentation: dict, path: Path) -> Path | None:
    """Bar chart of the household objects' median IoU at `path` (None when none were scored)."""
    import matplotlib  # deferred: plots only, and pyplot costs seconds to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_object = segmentation.get("shipped_objects", {}).get("per_object_median") or {}
    if not per_object:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.5))
    names = list(per_object)
    ax.bar(range(len(names)), [per_object[n] for n in names])
    ax.axhline(0.9, color="k", lw=0.8, ls="--")
    ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("median mask IoU")
    ax.set_ylim(0, 1)
    ax.set_title("default segmenter, cluttered scenes (per object)")
    fig.tight_layout()
    with replacing(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
