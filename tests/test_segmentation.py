"""The default tabletop segmenter on rendered scenes (touching pairs, clutter, colour only), its
point prompts, the LeafSystem and the `segment` command. SAM: tests/test_sam.py."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from graspdiagram.cli import main
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
from graspdiagram.simulated.scenes import (
    ClutterConfig,
    best_iou_per_object,
    generate_clutter_scene,
    mask_iou,
    render_scene,
    touching_scene,
)
from graspdiagram.station.objects import object_names

PAIRS = [("mug", "small_box"), ("banana", "spoon")]


@pytest.fixture(scope="module", params=PAIRS, ids=["-".join(p) for p in PAIRS])
def touching(request):
    return render_scene(touching_scene(request.param, seed=0))


@pytest.fixture(scope="module")
def segmenter():
    return TabletopSegmenter()


def test_two_touching_objects_come_apart(touching, segmenter):
    gt = touching.object_masks(1)
    assert len(gt) == 2
    # they really touch: one piece above the table in depth
    a, b = (np.asarray(m, np.uint8) for m in gt.values())
    assert (cv2.dilate(a, np.ones((3, 3), np.uint8)) & b).any()
    segments = segmenter.segment(touching.color, touching.depth, touching.intrinsics)
    ious = best_iou_per_object(gt, [s.mask for s in segments])
    assert min(ious.values()) >= 0.9, ious
    # and by different segments
    best = [max(range(len(segments)), key=lambda i: mask_iou(m, segments[i].mask)) for m in gt.values()]
    assert best[0] != best[1]


def test_segments_carry_crop_centroid_and_axis(touching, segmenter):
    seg = segmenter.segment(touching.color, touching.depth, touching.intrinsics)[0]
    u0, v0, u1, v1 = seg.bbox
    assert seg.crop_rgb.shape == (v1 - v0, u1 - u0, 3) and seg.crop_mask.shape == (v1 - v0, u1 - u0)
    assert (seg.crop_rgb[~seg.crop_mask] == 0).all()
    assert seg.mask[v0:v1, u0:u1].sum() == seg.mask.sum() == seg.crop_mask.sum()
    assert -np.pi / 2 <= seg.principal_axis < np.pi / 2
    # the 3D centroid projects near the pixel centroid, and lies in front of the camera
    assert seg.centroid_C is not None and seg.centroid_C[2] > 0
    assert np.linalg.norm(touching.intrinsics.project(seg.centroid_C) - seg.centroid_px) < 15
    assert abs(np.linalg.norm(seg.axis_C) - 1) < 1e-6


def test_principal_axis_of_a_bar():
    from graspdiagram.perception.segmentation.base import principal_axis_px

    mask = np.zeros((100, 100), bool)
    for t in np.linspace(-30, 30, 400):  # a bar at +30 degrees from +u toward +v
        u, v = 50 + t * np.cos(np.radians(30)), 50 + t * np.sin(np.radians(30))
        mask[int(v) - 2 : int(v) + 2, int(u) - 2 : int(u) + 2] = True
    _, angle = principal_axis_px(mask)
    assert abs(np.degrees(angle) - 30) < 2


def test_point_prompt_picks_the_object_under_it(touching, segmenter):
    for name, gt in touching.object_masks(1).items():
        v, u = np.nonzero(gt)
        k = np.argmin((u - u.mean()) ** 2 + (v - v.mean()) ** 2)  # a pixel on the object
        (seg,) = segmenter.segment(touching.color, touching.depth, touching.intrinsics,
                                   points=[(u[k], v[k])])
        assert mask_iou(seg.mask, gt) >= 0.9, name
    # a prompt on the bare table far from both selects nothing
    corner = [(2, touching.color.shape[0] - 3)]
    assert segmenter.segment(touching.color, touching.depth, touching.intrinsics, points=corner) == []


def test_excluded_pixels_never_join_a_segment(touching, segmenter):
    gt = list(touching.object_masks(1).values())[0]
    segments = segmenter.segment(touching.color, touching.depth, touching.intrinsics, exclude_mask=gt)
    assert all(not (s.mask & gt).any() for s in segments)


def test_no_depth_still_finds_objects_apart_from_each_other(segmenter):
    cfg = ClutterConfig(min_objects=3, max_objects=3, touch_probability=0.0, stack_probability=0.0,
                        randomize_table_colour=False)
    scene = render_scene(generate_clutter_scene(5, ["small_box", "cup", "tape_roll"], cfg))
    segments = segmenter.segment(scene.color)
    gt = scene.object_masks(150)
    ious = best_iou_per_object(gt, [s.mask for s in segments])
    # measured: 0.98-0.99 for each of the three
    assert len(ious) == 3 and min(ious.values()) >= 0.95, ious
    # each object found once, and nothing else (no table patch, no shadow)
    assert len(segments) == 3
    assert sorted(_majority_object(s.mask, gt) for s in segments) == sorted(gt)
    assert min(_share_on_objects(s.mask, scene) for s in segments) >= 0.95


def _objects_union(scene) -> np.ndarray:
    union = np.zeros(scene.label.shape, bool)
    for mask in scene.object_masks(1).values():
        union |= mask
    return union


def _share_on_objects(mask: np.ndarray, scene) -> float:
    """Share of a segment's pixels that the renderer labels as some object (not the table)."""
    return float((mask & _objects_union(scene)).sum() / mask.sum())


def _majority_object(mask: np.ndarray, gt: dict[str, np.ndarray]) -> str:
    return max(gt, key=lambda name: int((mask & gt[name]).sum()))


CLUTTER_SEEDS = range(4)  # development seeds (docs/evaluation.md): the bench's reported ones are others


@pytest.fixture(scope="module")
def clutter():
    return [render_scene(generate_clutter_scene(seed, object_names())) for seed in CLUTTER_SEEDS]


def test_cluttered_scenes_reach_the_benchmarked_mask_quality(clutter, segmenter):
    """Touching, stacked and occluded household objects, with depth."""
    pooled = []
    for scene in clutter:
        segments = segmenter.segment(scene.color, scene.depth, scene.intrinsics)
        gt = scene.object_masks(150)
        ious = best_iou_per_object(gt, [s.mask for s in segments])
        pooled += ious.values()
        # no segment is a patch of table
        assert min(_share_on_objects(s.mask, scene) for s in segments) >= 0.95, scene.scene.seed
        union = _objects_union(scene)
        for name, mask in gt.items():
            covering = [s for s in segments if (s.mask & mask).sum() > 0.05 * mask.sum()]
            assert covering, f"seed {scene.scene.seed}: {name} not found"
            near_other = cv2.dilate(mask.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool) & union & ~mask
            if not near_other.any():  # an object standing apart in the image: found once, whole
                assert len(covering) == 1 and ious[name] >= 0.9, (scene.scene.seed, name, ious[name])
    # measured on these seeds: median 0.975 (bench registration, 50 scenes: 0.976)
    assert np.median(pooled) >= 0.95, pooled


def _segmenter_system(segmenter, intrinsics, h, w, color=None, depth=None):
    from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

    from graspdiagram.offload import OffloadConfig
    from graspdiagram.perception.segmentation.system import SegmenterSystem

    system = SegmenterSystem(segmenter, intrinsics, period=0.1, offload=OffloadConfig())  # no latency modelled
    context = system.CreateDefaultContext()
    image = ImageRgba8U(w, h)
    if color is not None:
        image.mutable_data[:, :, :3] = color
    d = ImageDepth32F(w, h)
    if depth is not None:
        d.mutable_data[:, :, 0] = depth
    system.GetInputPort("color_image").FixValue(context, image)
    system.GetInputPort("depth_image").FixValue(context, d)
    return system, context


def test_segmenter_system_holds_segments_in_state(touching, segmenter):
    h, w = touching.depth.shape
    system, context = _segmenter_system(segmenter, touching.intrinsics, h, w, touching.color, touching.depth)
    system.GetInputPort("look").FixValue(context, 0)
    assert system.GetOutputPort("segments").Eval(context) == []
    system.ExecuteForcedEvents(context, publish=False)
    out = system.GetOutputPort("segments").Eval(context)
    direct = segmenter.segment(touching.color, touching.depth, touching.intrinsics)
    assert len(out) == len(direct) >= 2
    assert all((a.mask == b.mask).all() for a, b in zip(out, direct))
    frame = system.GetOutputPort("segmented").Eval(context)
    assert frame.look == 0 and np.array_equal(frame.depth, touching.depth) and not frame.depth.flags.writeable
    # with a prompt, one segment
    gt = list(touching.object_masks(1).values())[0]
    v, u = np.nonzero(gt)
    system.GetInputPort("prompt_points").FixValue(context, np.array([[u.mean(), v.mean()]]))
    system.GetInputPort("look").FixValue(context, 1)
    system.ExecuteForcedEvents(context, publish=False)
    assert len(system.GetOutputPort("segments").Eval(context)) == 1


def test_segmenter_system_segments_once_per_look(touching):
    class Counting:
        calls = 0

        def segment(self, rgb, depth, intrinsics, points=None, exclude_mask=None):
            Counting.calls += 1
            return [f"segment of look {Counting.calls}"]

    h, w = touching.depth.shape
    system, context = _segmenter_system(Counting(), touching.intrinsics, h, w)
    look = system.GetInputPort("look")
    look.FixValue(context, -1)  # not looking
    for _ in range(3):
        system.ExecuteForcedEvents(context, publish=False)
    assert Counting.calls == 0 and system.GetOutputPort("segments").Eval(context) == []
    look.FixValue(context, 4)
    for _ in range(3):
        system.ExecuteForcedEvents(context, publish=False)
    assert Counting.calls == 1 and system.GetOutputPort("segments").Eval(context) == ["segment of look 1"]
    assert system.GetOutputPort("segmented").Eval(context).look == 4  # the look it answers
    look.FixValue(context, 5)
    system.ExecuteForcedEvents(context, publish=False)
    assert Counting.calls == 2 and system.GetOutputPort("segments").Eval(context) == ["segment of look 2"]


def test_segment_command_writes_masks(touching, tmp_path, capsys):
    img, dep = tmp_path / "scene.png", tmp_path / "depth.npy"
    cv2.imwrite(str(img), touching.color[:, :, ::-1])
    np.save(dep, touching.depth)
    K = touching.intrinsics
    intr = f"{K.fx},{K.fy},{K.cx},{K.cy}"
    out = tmp_path / "labels.png"
    assert main(["segment", str(img), "--depth", str(dep), "--intrinsics", intr, "--out", str(out),
                 "--json", "-"]) == 0
    rows = json.loads(capsys.readouterr().out)["segments"]
    labels = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert labels.max() == len(rows) >= 2
    gt = list(touching.object_masks(1).values())[0]
    v, u = np.nonzero(gt)
    one = tmp_path / "one.png"
    assert main(["segment", str(img), "--depth", str(dep), "--intrinsics", intr,
                 "--point", f"{u.mean():.0f},{v.mean():.0f}", "--out", str(one)]) == 0
    mask = cv2.imread(str(one), cv2.IMREAD_UNCHANGED) > 0
    assert mask_iou(mask, gt) >= 0.9
    # depth without intrinsics: a clear error, nothing written
    bad = tmp_path / "bad.png"
    assert main(["segment", str(img), "--depth", str(dep), "--out", str(bad)]) == 2
    assert "--intrinsics" in capsys.readouterr().err and not bad.exists()
