"""Segment Anything (the `segment-anything` package) with a checkpoint the user gives.

No wheel ships SAM weights, so the checkpoint is a path: the official sam_vit_{b,l,h}_*.pth
files (read with torch.load(weights_only=True): tensors only, never pickled code) or a
.safetensors file of the same state dict. The variant (vit_b / vit_l / vit_h) is read from the
weights. Point prompts give one mask (the best-scoring of SAM's three); without prompts the
automatic mask generator segments the whole scene ("focused segmentation").

`make_segmenter("sam", checkpoint=None)` says clearly that SAM needs a checkpoint and returns
the default tabletop segmenter instead.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from graspdiagram.errors import ModelFileError, PerceptionError
from graspdiagram.perception.segmentation.base import check_images, make_segment, parse_points
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
from graspdiagram.values import CameraIntrinsics, Segment

# image_encoder.pos_embed's last dimension tells the variant apart
_EMBED_DIM_TO_TYPE = {768: "vit_b", 1024: "vit_l", 1280: "vit_h"}
NO_CHECKPOINT_MESSAGE = (
    "SAM needs a checkpoint file and none was given (no package ships SAM weights); using the "
    "default tabletop segmenter instead. Pass --sam-checkpoint PATH (e.g. sam_vit_b_01ec64.pth) "
    "to use SAM."
)


@dataclass
class SamConfig:
    points_per_side: int = 16  # automatic masks: prompt grid (32 is SAM's default; slower)
    pred_iou_thresh: float = 0.86
    stability_score_thresh: float = 0.92
    min_mask_region_area: int = 100
    max_area_fraction: float = 0.3  # automatic masks larger than this (table, wall) are dropped
    device: str = "cpu"


def load_sam_state_dict(path: Path) -> dict:
    if path.suffix == ".safetensors":
        from safetensors import SafetensorError  # deferred, like torch below (imports torch)
        from safetensors.torch import load_file

        try:
            return load_file(str(path))
        except SafetensorError as err:
            raise ModelFileError(
                f"cannot read SAM checkpoint {path} as a safetensors file ({err})",
                "pass an official SAM checkpoint (sam_vit_b_01ec64.pth, ...) or a .safetensors file",
            ) from err
    import torch  # deferred: SAM is optional, and torch costs seconds to import

    try:
        state = torch.load(str(path), map_location="cpu", weights_only=True)
    except Exception as err:  # a corrupt file or one holding pickled code
        raise ModelFileError(
            f"cannot read SAM checkpoint {path} as plain tensors ({err})",
            "pass an official SAM checkpoint (sam_vit_b_01ec64.pth, ...) or a .safetensors file",
        ) from err
    if isinstance(state, dict) and "model" in state and isinstance(state["model"], dict):
        state = state["model"]
    if not isinstance(state, dict):
        raise ModelFileError(f"SAM checkpoint {path} holds no state dict", "pass a SAM checkpoint")
    return state


def sam_variant(state: dict) -> str:
    pos = state.get("image_encoder.pos_embed")
    if pos is None or int(pos.shape[-1]) not in _EMBED_DIM_TO_TYPE:
        raise ModelFileError(
            "the checkpoint is not a Segment Anything model (no image_encoder.pos_embed of a known size)",
            "pass a SAM checkpoint (vit_b, vit_l or vit_h); SAM 2 checkpoints need the sam2 package",
        )
    return _EMBED_DIM_TO_TYPE[int(pos.shape[-1])]


class SamSegmenter:
    name = "sam"

    def __init__(self, checkpoint: str | Path, config: SamConfig | None = None):
        self.config = config or SamConfig()
        path = Path(checkpoint).expanduser()
        if not path.is_file():
            raise ModelFileError(
                f"SAM checkpoint {path} does not exist",
                "download a SAM checkpoint once (e.g. sam_vit_b_01ec64.pth) and pass its path",
            )
        try:  # deferred: optional and heavy (imports torch); only when a checkpoint is used
            from segment_anything import SamAutomaticMaskGenerator, SamPredictor, sam_model_registry
        except ImportError as err:  # pragma: no cover - depends on the install
            raise ModelFileError(f"segment-anything is not installed ({err})",
                                 "pip install segment-anything==1.0") from err
        state = load_sam_state_dict(path)
        self.variant = sam_variant(state)
        model = sam_model_registry[self.variant](checkpoint=None)  # its own loader uses pickle
        try:
            model.load_state_dict(state)
        except RuntimeError as err:  # missing, unexpected or mis-shaped tensors
            raise ModelFileError(
                f"SAM checkpoint {path} does not fit SAM {self.variant} ({str(err).splitlines()[0]})",
                "pass a complete official SAM checkpoint (sam_vit_b_01ec64.pth, ...), unmodified",
            ) from err
        model.to(self.config.device).eval()
        self.model = model
        self._predictor = SamPredictor(model)
        self._generator_cls = SamAutomaticMaskGenerator
        self._generator = None

    def segment(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        intrinsics: CameraIntrinsics | None = None,
        points: Sequence[Sequence[float]] | None = None,
        exclude_mask: np.ndarray | None = None,
    ) -> list[Segment]:
        import torch  # deferred: see load_sam_state_dict

        rgb, depth = check_images(rgb, depth)
        prompts = parse_points(points, rgb.shape[:2])
        exclude = None if exclude_mask is None else np.asarray(exclude_mask, bool)
        with torch.inference_mode():
            if prompts is not None:
                self._predictor.set_image(rgb)
                masks, scores, _ = self._predictor.predict(
                    point_coords=prompts, point_labels=np.ones(len(prompts)), multimask_output=True)
                order = np.argsort(-scores)
                for k in order:
                    mask = masks[k].astype(bool)
                    if exclude is not None:
                        mask &= ~exclude
                    if mask.any():
                        return [make_segment(mask, rgb, depth, intrinsics, float(scores[k]), self.name)]
                return []
            generator = self._automatic()
            results = generator.generate(rgb)
        area_limit = self.config.max_area_fraction * rgb.shape[0] * rgb.shape[1]
        out = []
        for r in sorted(results, key=lambda r: -r["area"]):
            mask = np.asarray(r["segmentation"], bool)
            if exclude is not None:
                mask &= ~exclude
            if mask.sum() < self.config.min_mask_region_area or mask.sum() > area_limit:
                continue
            out.append(make_segment(mask, rgb, depth, intrinsics, float(r["predicted_iou"]), self.name))
        return out

    def _automatic(self):
        if self._generator is None:
            cfg = self.config
            self._generator = self._generator_cls(
                self.model,
                points_per_side=cfg.points_per_side,
                pred_iou_thresh=cfg.pred_iou_thresh,
                stability_score_thresh=cfg.stability_score_thresh,
                min_mask_region_area=cfg.min_mask_region_area,
            )
        return self._generator


def make_segmenter(kind: str = "tabletop", checkpoint: str | Path | None = None, warn=None):
    """The segmenter a user asked for. SAM without a checkpoint: a clear note and the default."""

    kind = (kind or "tabletop").lower()
    if kind == "tabletop":
        return TabletopSegmenter()
    if kind == "sam":
        if checkpoint is None:
            (warn or (lambda msg: print(f"note: {msg}", file=sys.stderr)))(NO_CHECKPOINT_MESSAGE)
            return TabletopSegmenter()
        return SamSegmenter(checkpoint)
    raise PerceptionError(f"unknown segmenter '{kind}'", "use 'tabletop' (default) or 'sam'")
