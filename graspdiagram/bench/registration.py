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
- One object seen whole (`--object NAME --views N`, e.g. the multi-part toy car): N views of it
  alone, as registration sees it (a random pose and a viewpoint as in a demonstration, the
  segmenter prompted by the object's visible pixel nearest its middle, as a pinch would), and N
  cluttered scenes holding it (3-6 others, unprompted). Per view the pieces it is cut into (the
  segments holding >= 5% of its visible pixels) and the IoU of the best segment; "whole" = one
  piece holding >= 90% of it. Alone, the prompted segment too (what registration keeps):
  `prompted_whole` = it holds >= 90% of the object and is >= 90% the object. A scene whose placement fails (Drake's distance query aborts on
  a few layouts) is generated in a child process and skipped, and counted as skipped.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from tqdm import tqdm

from graspdiagram.atomic import replacing
from graspdiagram.bench.common import median
from graspdiagram.bench.sets import Chosen, registration_sets
from graspdiagram.geometry import random_view_of
from graspdiagram.language.semantic import SentenceEncoder
from graspdiagram.perception.hands.mediapipe_tracker import MediaPipeHandTracker
from graspdiagram.perception.segmentation.tabletop import TabletopConfig, TabletopSegmenter
from graspdiagram.registration.grasp_from_hand import object_frame, pinch_frame, transfer_grasp
from graspdiagram.registration.register import register_object, segment_points_W
from graspdiagram.simulated.demonstration import random_demonstration
from graspdiagram.simulated.scenes import (
    ClutterConfig,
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
    object_views: str = ""  # a shipped object name: the one-object views (none: skipped)
    views: int = 50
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
        "mean_mask_iou": float(np.mean([r["mask_iou"] for r in ok])) if ok else None,
        "fraction_mask_iou_ge_0.9": _frac_ge([r["mask_iou"] for r in ok], 0.9),
        "transfer_position_error_m": {
            "median": median([r.get("transfer_pos_m") for r in ok]),
            "p90": _pct([r.get("transfer_pos_m") for r in ok], 90),
            "within_1cm": _frac([r.get("transfer_pos_m") for r in ok], 0.01),
        },
        "transfer_closing_axis_error_deg": {"median": median([r.get("transfer_axis_deg") for r in ok])},
        "rows": rows,
    }
    segmentation = segmentation_iou(cfg, chosen.seeds.start, progress)
    out = {
        "benchmark": "registration",
        "set": chosen.set.as_json(),
        "segmenter": {"name": "tabletop", "prompt_whole_object": cfg.segmenter.prompt_whole_object},
        "registration": registration,
        "segmentation": segmentation,
    }
    if cfg.object_views:
        out["object_views"] = object_views(cfg, chosen.seeds.start, progress)
    return out


def object_views(cfg: RegistrationBenchConfig, first_seed: int, progress: bool = True) -> dict:
    """How often one object is one segment: alone (prompted) and in clutter (see the docstring)."""
    name = cfg.object_views
    segmenter = TabletopSegmenter(cfg.segmenter)
    names = object_names()
    if name not in names:
        raise ValueError(f"--object {name!r} is no shipped object")  # checked by the command first
    out = {"object": name, "views": cfg.views, "seeds": [first_seed, first_seed + cfg.views - 1]}
    rows = []
    for seed in tqdm(range(first_seed, first_seed + cfg.views), desc=f"{name} alone", disable=not progress):
        images = object_alone_view(name, seed)
        gt = images.label == images.labels[name]
        if gt.sum() < cfg.min_visible_px:
            continue
        t = time.perf_counter()
        chosen = segmenter.segment(images.color, images.depth, images.intrinsics, points=[middle_pixel(gt)])
        seconds = time.perf_counter() - t
        all_segments = segmenter.segment(images.color, images.depth, images.intrinsics)
        mask = chosen[0].mask if chosen else np.zeros_like(gt)
        share = float((mask & gt).sum()) / max(int(gt.sum()), 1)
        purity = float((mask & gt).sum()) / max(int(mask.sum()), 1)
        rows.append({"seed": seed, "segment_s": seconds, "prompted_iou": _iou(gt, mask), "prompted_share": share,
                     "prompted_whole": bool(share >= 0.9 and purity >= 0.9),
                     **_pieces(gt, [s.mask for s in all_segments])})
    out["alone"] = _views_summary(rows, prompted=True)
    rows, skipped = [], []
    others = [n for n in names if n != name]
    for seed in tqdm(range(first_seed, first_seed + cfg.views), desc=f"{name} in clutter", disable=not progress):
        rng = np.random.default_rng([seed, 29])
        picked = [others[i] for i in rng.choice(len(others), int(rng.integers(3, 7)), replace=False)]
        scene = _scene_in_child(seed, [name, *picked])
        if scene is None:
            skipped.append(seed)
            continue
        r = render_scene(scene)
        key = next((k for k in r.object_labels if k.startswith(name)), None)
        gt = r.label == r.object_labels[key] if key else None
        if gt is None or gt.sum() < cfg.min_visible_px:
            skipped.append(seed)
            continue
        t = time.perf_counter()
        segments = segmenter.segment(r.color, r.depth, r.intrinsics)
        rows.append({"seed": seed, "segment_s": time.perf_counter() - t, **_pieces(gt, [s.mask for s in segments])})
    out["clutter"] = {**_views_summary(rows), "skipped_seeds": skipped}
    _close_pool()
    return out


def object_alone_view(name: str, seed: int):
    """One shipped object alone on the table, as a demonstration shows it (a random pose, a
    viewpoint 45-70 cm away, 45-85 degrees above the table): render_tabletop's images."""
    rng = np.random.default_rng([seed, 17])
    X_WO = RigidTransform(RollPitchYaw(0, 0, rng.uniform(-math.pi, math.pi)),
                          [rng.uniform(0.4, 0.55), rng.uniform(-0.1, 0.1), 0.0])
    return render_tabletop([(name, X_WO)], random_view_of(X_WO.translation() + [0, 0, 0.03], rng, elevation_deg=(45, 85)))


def middle_pixel(mask: np.ndarray) -> tuple[int, int]:
    """(u, v) of the mask's pixel nearest its centroid: where a pinch would point."""
    v, u = np.nonzero(mask)
    k = int(np.argmin((u - u.mean()) ** 2 + (v - v.mean()) ** 2))
    return int(u[k]), int(v[k])


def _pieces(gt: np.ndarray, masks) -> dict:
    n = max(int(gt.sum()), 1)
    shares = sorted((float((m & gt).sum()) / n for m in masks), reverse=True)
    pieces = sum(1 for x in shares if x >= 0.05)
    iou = max((mask_iou(gt, m) for m in masks), default=0.0)
    return {"pieces": pieces, "largest_share": shares[0] if shares else 0.0, "iou": iou,
            "whole": bool(pieces == 1 and shares[0] >= 0.9)}


def _views_summary(rows: list[dict], prompted: bool = False) -> dict:
    out = {
        "n": len(rows),
        "whole_rate": float(np.mean([r["whole"] for r in rows])) if rows else None,
        "pieces_histogram": np.bincount([r["pieces"] for r in rows]).tolist() if rows else [],
        "mean_iou": float(np.mean([r["iou"] for r in rows])) if rows else None,
        "median_segment_s": median([r["segment_s"] for r in rows]),
        "rows": rows,
    }
    if prompted:
        ious = [r["prompted_iou"] for r in rows]
        out["prompted_mean_iou"] = float(np.mean(ious)) if ious else None
        out["prompted_fraction_iou_ge_0.9"] = _frac_ge(ious, 0.9)
        out["prompted_whole_rate"] = float(np.mean([r["prompted_whole"] for r in rows])) if rows else None
    return out


def _generate_scene(seed: int, candidates: list[str]):
    """A clutter scene holding every one of `candidates` (run in the child process)."""
    cfg = ClutterConfig(min_objects=len(candidates), max_objects=len(candidates))
    return generate_clutter_scene(seed, candidates, cfg)


_POOL = None


def _close_pool() -> None:
    global _POOL
    if _POOL is not None:
        _POOL.shutdown()
        _POOL = None


def _scene_in_child(seed: int, candidates: list[str]):
    """generate_clutter_scene in a child process (None when it dies: a Drake abort)."""
    global _POOL
    if _POOL is None:
        _POOL = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
    try:
        return _POOL.submit(_generate_scene, seed, list(candidates)).result()
    except BrokenProcessPool:
        _POOL = None  # the next scene starts a fresh child
        return None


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
