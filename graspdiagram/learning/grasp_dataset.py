"""Crop datasets from one demonstration frame (De Coninck et al., Sec. III-A, Fig. 1).

Positives: 128x128 crops centred on the frame centre (where the demonstrator framed the
object), each rotated by a random angle θ about that centre and labelled with it. Negatives:
crops centred elsewhere in the frame, and anywhere in other demonstrations' frames. Random
brightness and contrast are drawn afresh for every training batch (jittered_batch), so the
stored crops stay uint8 and a batch costs one gather (jittered_batch).

Rotation convention: a crop labelled θ shows the object turned by θ counter-clockwise as the
image is displayed (u right, v down), i.e. by -θ about the camera's +Z axis. To line the
gripper up again, the camera must turn by -θ about its +Z.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from graspdiagram.learning.grasp_net import CROP, OFFSET


@dataclass(frozen=True)
class DatasetConfig:
    positives: int = 2048
    negatives: int = 2048
    jitter_px: float = 2.0  # positives' centre jitter (pixels)
    negative_min_offset_px: float = 20.0  # negatives' centres at least this far from the centre
    max_angle: float = np.pi / 2  # positives' rotations drawn from [-max_angle, max_angle)
    other_frame_share: float = 0.4  # share of negatives from other demonstrations' frames


@dataclass
class CropSet:
    images: np.ndarray  # (N, CROP, CROP, 3) uint8
    quality: np.ndarray  # (N,) 1 positive, 0 negative
    angle: np.ndarray  # (N,) rotation label (rad); 0 for negatives
    means: np.ndarray | None = None  # (N,) mean intensity in [0, 1], for the jitter

    def __post_init__(self):
        if self.means is None:
            self.means = self.images.reshape(len(self.images), -1).mean(axis=1, dtype=np.float32) / 255.0

    def __len__(self) -> int:
        return len(self.quality)

    def targets(self) -> np.ndarray:
        """(N, 3): Q, cos 2θ, sin 2θ."""
        return np.stack([self.quality, np.cos(2 * self.angle), np.sin(2 * self.angle)], axis=1).astype(np.float32)


def crop_at(frame: np.ndarray, center_uv: tuple[float, float], angle: float) -> np.ndarray:
    """A CROP x CROP crop whose receptive-field centre is `center_uv`, rotated by `angle`
    (counter-clockwise as displayed) about that point. Outside the frame: edge pixels."""
    u, v = center_uv
    M = cv2.getRotationMatrix2D((float(u), float(v)), float(np.degrees(angle)), 1.0)
    # Shift so that the rotation centre lands on the crop's receptive-field centre.
    M[:, 2] += np.array([OFFSET - u, OFFSET - v])
    return cv2.warpAffine(frame, M, (CROP, CROP), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def to_tensor(images: np.ndarray):
    """(N, H, W, 3) uint8 -> (N, 3, H, W) float in [0, 1], channels-last in memory (the fast
    layout for these small convolutions on CPU)."""
    return torch.from_numpy(images).permute(0, 3, 1, 2).float().div_(255.0)


def jittered_batch(crops: "CropSet", index: np.ndarray, generator, brightness: float = 0.25, contrast: float = 0.3):
    """Crops `index` as a float batch with random per-crop contrast (about the crop's mean)
    and brightness, clamped to [0, 1]: (x - m) g + m + b, written as one multiply-add on the
    uint8 values, x g / 255 + (m (1 - g) + b), with the means computed once per crop set."""
    n = len(index)
    gain = 1.0 + (torch.rand(n, 1, 1, 1, generator=generator) * 2 - 1) * contrast
    bias = (torch.rand(n, 1, 1, 1, generator=generator) * 2 - 1) * brightness
    mean = torch.from_numpy(crops.means[index]).view(n, 1, 1, 1)
    x = torch.from_numpy(crops.images[index]).permute(0, 3, 1, 2).float()
    return torch.addcmul(mean * (1.0 - gain) + bias, x, gain / 255.0).clamp_(0.0, 1.0)


def _random_far_center(shape, rng, min_offset: float, center: np.ndarray) -> np.ndarray:
    h, w = shape[:2]
    for _ in range(100):
        uv = rng.uniform([0, 0], [w - 1, h - 1])
        if np.linalg.norm(uv - center) >= min_offset:
            return uv
    return np.array([0.0, 0.0])


def make_crop_set(
    frame: np.ndarray,
    other_frames: list[np.ndarray] = (),
    config: DatasetConfig = DatasetConfig(),
    seed: int = 0,
) -> CropSet:
    """Positives and negatives from one hover frame (H, W, 3 uint8) and earlier demos' frames."""
    if frame.ndim != 3 or frame.shape[2] < 3:
        raise ValueError(f"expected an (H, W, 3) colour frame, got shape {frame.shape}")
    frame = np.ascontiguousarray(frame[:, :, :3])
    others = [np.ascontiguousarray(f[:, :, :3]) for f in other_frames]
    rng = np.random.default_rng(seed)
    h, w = frame.shape[:2]
    center = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    n = config.positives + config.negatives
    images = np.empty((n, CROP, CROP, 3), np.uint8)
    quality = np.zeros(n, np.float32)
    angle = np.zeros(n, np.float32)
    for i in range(config.positives):
        theta = rng.uniform(-config.max_angle, config.max_angle)
        uv = center + rng.uniform(-config.jitter_px, config.jitter_px, 2)
        images[i] = crop_at(frame, uv, theta)
        quality[i], angle[i] = 1.0, theta
    for i in range(config.positives, n):
        theta = rng.uniform(-np.pi, np.pi)
        if others and rng.uniform() < config.other_frame_share:
            source = others[rng.integers(len(others))]
            sh, sw = source.shape[:2]
            uv = rng.uniform([0, 0], [sw - 1, sh - 1])
        else:
            source = frame
            uv = _random_far_center(frame.shape, rng, config.negative_min_offset_px, center)
        images[i] = crop_at(source, uv, theta)
    order = rng.permutation(n)
    return CropSet(images[order], quality[order], angle[order])
