"""SAM behind the project's loader: a tiny checkpoint built here, point-prompted and automatic
segmentation, the fallback without a checkpoint, and the errors for missing or bad files."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from safetensors.torch import save_file
from segment_anything import sam_model_registry
from segment_anything.build_sam import _build_sam

import graspdiagram.perception.segmentation.sam as sam_module
from graspdiagram.errors import GraspDiagramError, ModelFileError
from graspdiagram.perception.segmentation.sam import (
    NO_CHECKPOINT_MESSAGE,
    SamConfig,
    SamSegmenter,
    make_segmenter,
)
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
from graspdiagram.values import CameraIntrinsics, Segment

TINY_DIM = 32  # the image encoder's width (vit_b: 768); everything else as SAM builds it


def _build_tiny(checkpoint=None):
    return _build_sam(encoder_embed_dim=TINY_DIM, encoder_depth=2, encoder_num_heads=2,
                      encoder_global_attn_indexes=[1], checkpoint=checkpoint)


@pytest.fixture
def tiny_variant(monkeypatch):
    """SAM's own builder at tiny dims, registered as a variant the loader tells apart by the
    width of image_encoder.pos_embed, exactly as it tells vit_b from vit_h."""
    monkeypatch.setitem(sam_model_registry, "vit_tiny", _build_tiny)
    monkeypatch.setitem(sam_module._EMBED_DIM_TO_TYPE, TINY_DIM, "vit_tiny")
    return "vit_tiny"


@pytest.fixture(scope="module")
def tiny_state():
    torch.manual_seed(0)
    return {k: v.clone() for k, v in _build_tiny().state_dict().items()}


@pytest.fixture
def tiny_checkpoint(tiny_state, tiny_variant, tmp_path):
    path = tmp_path / "sam_tiny.pth"
    torch.save(tiny_state, path)  # a plain state dict, as the official .pth files are
    return path


def _scene():
    rng = np.random.default_rng(0)
    rgb = np.full((96, 128, 3), (150, 130, 110), np.uint8)
    rgb[30:70, 40:90] = (200, 40, 40)
    rgb = np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.full((96, 128), 0.6, np.float32)
    depth[30:70, 40:90] = 0.55
    intrinsics = CameraIntrinsics(width=128, height=96, fx=110.0, fy=110.0, cx=63.5, cy=47.5)
    return rgb, depth, intrinsics


def _check_segment(seg: Segment, shape: tuple[int, int]):
    assert isinstance(seg, Segment) and seg.source == "sam"
    assert seg.mask.shape == shape and seg.mask.dtype == bool and seg.mask.any()
    u0, v0, u1, v1 = seg.bbox
    assert 0 <= u0 < u1 <= shape[1] and 0 <= v0 < v1 <= shape[0]
    assert seg.crop_mask.shape == (v1 - v0, u1 - u0) and seg.crop_rgb.shape == (v1 - v0, u1 - u0, 3)
    assert seg.crop_rgb.dtype == np.uint8 and (seg.crop_rgb[~seg.crop_mask] == 0).all()
    assert seg.crop_mask.sum() == seg.mask.sum()
    assert np.isfinite(seg.score) and -np.pi / 2 <= seg.principal_axis < np.pi / 2


def test_a_tiny_checkpoint_loads_with_its_variant_and_its_weights(tiny_checkpoint, tiny_state):
    segmenter = SamSegmenter(tiny_checkpoint)
    assert segmenter.variant == "vit_tiny"
    loaded = segmenter.model.state_dict()
    assert loaded.keys() == tiny_state.keys()
    assert all(torch.equal(loaded[k], tiny_state[k]) for k in tiny_state)
    assert not segmenter.model.training


def test_point_prompt_gives_one_segment_with_depth_fields(tiny_checkpoint):
    rgb, depth, intrinsics = _scene()
    segmenter = SamSegmenter(tiny_checkpoint)
    (seg,) = segmenter.segment(rgb, depth, intrinsics, points=[(64, 50)])
    _check_segment(seg, rgb.shape[:2])
    assert seg.centroid_C is not None and seg.centroid_C.shape == (3,) and seg.centroid_C[2] > 0
    # an excluded region never joins the mask
    exclude = np.zeros(rgb.shape[:2], bool)
    exclude[:, :64] = True
    out = segmenter.segment(rgb, depth, intrinsics, points=[(64, 50)], exclude_mask=exclude)
    assert all(not (s.mask & exclude).any() for s in out)
    # an RGBA frame (as the camera port gives) is the same image
    rgba = np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])
    (again,) = segmenter.segment(rgba, depth, intrinsics, points=[(64, 50)])
    assert (again.mask == seg.mask).all()


def test_automatic_masks_respect_the_area_limit(tiny_checkpoint):
    rgb, _, _ = _scene()
    # the random tiny model is never sure of itself: accept every mask, only cap the area
    config = SamConfig(points_per_side=4, pred_iou_thresh=0.0, stability_score_thresh=0.0,
                       min_mask_region_area=0, max_area_fraction=0.9)
    segments = SamSegmenter(tiny_checkpoint, config).segment(rgb)
    assert segments, "the generator kept no mask at all"
    areas = [int(s.mask.sum()) for s in segments]
    assert areas == sorted(areas, reverse=True)
    assert max(areas) <= 0.9 * rgb.shape[0] * rgb.shape[1]
    for seg in segments:
        _check_segment(seg, rgb.shape[:2])
        assert seg.centroid_C is None  # no depth given


def test_safetensors_and_wrapped_checkpoints_load_the_same_weights(tiny_state, tiny_variant, tmp_path):
    rgb, depth, intrinsics = _scene()
    plain = tmp_path / "plain.pth"
    torch.save(tiny_state, plain)
    safe = tmp_path / "tiny.safetensors"
    save_file({k: v.contiguous() for k, v in tiny_state.items()}, str(safe))
    wrapped = tmp_path / "wrapped.pth"
    torch.save({"model": tiny_state}, wrapped)
    masks = [SamSegmenter(p).segment(rgb, depth, intrinsics, points=[(64, 50)])[0].mask
             for p in (plain, safe, wrapped)]
    assert all((m == masks[0]).all() for m in masks[1:])


def test_sam_without_checkpoint_falls_back_with_a_message():
    notes = []
    seg = make_segmenter("sam", None, warn=notes.append)
    assert isinstance(seg, TabletopSegmenter)
    assert notes == [NO_CHECKPOINT_MESSAGE] and "--sam-checkpoint" in notes[0]


def _error(path) -> GraspDiagramError:
    with pytest.raises(GraspDiagramError) as info:
        SamSegmenter(path)
    assert isinstance(info.value, ModelFileError) and info.value.fix
    return info.value


class _Payload:
    """Pickled code: weights_only loading must refuse it."""


def test_missing_corrupt_and_foreign_checkpoints_are_errors_that_name_the_fix(tmp_path, tiny_state, tiny_variant):
    err = _error(tmp_path / "nope.pth")
    assert "does not exist" in err.problem and "sam_vit_b" in err.fix
    corrupt = tmp_path / "corrupt.pth"
    corrupt.write_bytes(b"\x80\x02 not a checkpoint")
    err = _error(corrupt)
    assert "cannot read SAM checkpoint" in err.problem and "official SAM checkpoint" in err.fix
    truncated = tmp_path / "truncated.pth"
    torch.save(tiny_state, truncated)
    truncated.write_bytes(truncated.read_bytes()[:2000])
    assert "cannot read SAM checkpoint" in _error(truncated).problem
    pickled = tmp_path / "pickled.pth"
    torch.save({"image_encoder.pos_embed": _Payload()}, pickled)
    assert "as plain tensors" in _error(pickled).problem
    bad_safetensors = tmp_path / "bad.safetensors"
    bad_safetensors.write_bytes(b"not a safetensors file")
    err = _error(bad_safetensors)
    assert "cannot read SAM checkpoint" in err.problem and ".safetensors" in err.fix
    incomplete = tmp_path / "incomplete.pth"  # the right variant, most tensors missing
    torch.save({"image_encoder.pos_embed": tiny_state["image_encoder.pos_embed"]}, incomplete)
    err = _error(incomplete)
    assert "does not fit SAM vit_tiny" in err.problem and "complete official SAM checkpoint" in err.fix
    foreign = tmp_path / "foreign.pth"
    torch.save({"some.weight": torch.zeros(3)}, foreign)
    err = _error(foreign)
    assert "not a Segment Anything model" in err.problem and "vit_b" in err.fix
