"""The tabletop segmenter's prompted whole object (TabletopConfig.prompt_whole_object): a
multi-part object under a prompt is one segment; an object beside it, touching it, hiding its
foot or lying against it, stays apart. Rendered scenes of development objects and seeds."""

from __future__ import annotations

import pytest

from graspdiagram.bench.registration import middle_pixel, object_alone_view
from graspdiagram.perception.segmentation.tabletop import TabletopConfig, TabletopSegmenter
from graspdiagram.simulated.scenes import mask_iou, render_scene, touching_scene


@pytest.fixture(scope="module")
def whole():
    return TabletopSegmenter()


@pytest.fixture(scope="module")
def one_segment():
    return TabletopSegmenter(TabletopConfig(prompt_whole_object=False))


def _prompted(segmenter, images, gt):
    (seg,) = segmenter.segment(images.color, images.depth, images.intrinsics, points=[middle_pixel(gt)])
    return seg.mask


# Views (bench registration --object toy_car, dev seeds) where the car comes apart: cabin and
# chassis (5), and a top view with the chassis in front of and behind the cabin (36)
@pytest.mark.parametrize("seed", [5, 36])
def test_the_toy_car_under_a_prompt_is_one_segment(seed, whole, one_segment):
    images = object_alone_view("toy_car", seed)
    gt = images.label == images.labels["toy_car"]
    pieces = whole.segment(images.color, images.depth, images.intrinsics)
    assert sum((s.mask & gt).sum() >= 0.05 * gt.sum() for s in pieces) >= 2, "the car comes apart unprompted"
    assert mask_iou(_prompted(one_segment, images, gt), gt) < 0.8  # the part under the prompt only
    assert mask_iou(_prompted(whole, images, gt), gt) >= 0.9


def test_the_whole_object_is_the_same_from_any_of_its_parts(whole):
    images = object_alone_view("toy_car", 5)
    gt = images.label == images.labels["toy_car"]
    masks = []
    for s in whole.segment(images.color, images.depth, images.intrinsics):
        if (s.mask & gt).sum() >= 0.05 * gt.sum():
            masks.append(_prompted(whole, images, s.mask))
    assert len(masks) >= 2 and all(mask_iou(m, masks[0]) >= 0.98 for m in masks)


def _objects(scene):
    return {name: mask for name, mask in scene.object_masks(1).items()}


@pytest.mark.parametrize("names", [
    ("toy_car", "mug"),  # the mug hides the car's middle: the car is in three pieces
    ("mug", "small_box"),  # the box hides the mug's foot: the mug seems to float beside it
    ("screwdriver", "mug"),  # the screwdriver's handle lies against the mug, half behind it
], ids="-".join)
def test_an_object_beside_the_prompted_one_stays_apart(names, whole):
    scene = render_scene(touching_scene(names, seed=0))
    gts = _objects(scene)
    assert len(gts) == 2
    for name, gt in gts.items():
        if name == "screwdriver":
            continue  # cut into handle and shaft at the label stage (not a whole-object matter)
        (other,) = [m for n, m in gts.items() if n != name]
        mask = _prompted(whole, scene, gt)
        assert mask_iou(mask, gt) >= 0.9, name
        assert (mask & other).sum() <= 0.02 * other.sum(), f"{name}'s segment took in the other object"


def test_the_car_pieces_beside_a_mug_join_the_car_not_the_mug(whole, one_segment):
    scene = render_scene(touching_scene(("toy_car", "mug"), seed=0))
    car = _objects(scene)["toy_car"]
    assert mask_iou(_prompted(one_segment, scene, car), car) < 0.7  # the cabin alone
    assert mask_iou(_prompted(whole, scene, car), car) >= 0.9


def test_without_depth_the_prompted_segment_is_returned_as_it_is(whole, one_segment):
    images = object_alone_view("toy_car", 5)
    gt = images.label == images.labels["toy_car"]
    a = whole.segment(images.color, points=[middle_pixel(gt)])
    b = one_segment.segment(images.color, points=[middle_pixel(gt)])
    assert len(a) == len(b) == 1
    # no heights, no footprints: nothing tells a part from an object beside it, so nothing joins
    assert (a[0].mask == b[0].mask).all() and (a[0].mask & gt).sum() > 0
