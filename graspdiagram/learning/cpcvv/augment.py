"""From an image and its mask to what a Siamese net sees, with and without augmentation.

The net input is the segmented object only (background zero, as in the paper's Fig. 4), in
canonical inertia-axis pose (align.py), centred in a square and resized. Training views add
the paper's augmentations (perspective, rotation, translation, illumination) plus mask
errors (eroded/dilated masks let background in, as a generic segmenter's would) and sensor
blur/noise. Colour changes stay mild: colour is much of an object's identity.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from graspdiagram.data.fss import masked_crop
from graspdiagram.learning.cpcvv.align import align_canonical, canonical_rotation, rotate_crop

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class AugmentConfig:
    perspective: float = 0.08  # corner jitter, fraction of the image side
    rotation_deg: float = 20.0  # residual in-plane rotation after alignment
    flip180_prob: float = 0.15  # alignment picked the other end of the axis
    scale_range: tuple[float, float] = (0.8, 1.05)  # object extent / square side
    shift: float = 0.06  # fraction of the square side
    brightness: float = 0.25
    contrast: float = 0.2
    gamma_range: tuple[float, float] = (0.8, 1.25)
    channel_gain: float = 0.05
    mask_morph_px: int = 3
    blur_prob: float = 0.2
    noise_std: float = 4.0


def square_input(crop_rgb: np.ndarray, crop_mask: np.ndarray, size: int, fill: float = 0.95,
                 shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Places a masked crop in a size x size black square, its longer side = fill x size."""
    h, w = crop_mask.shape
    s = fill * size / max(h, w)
    nw, nh = max(1, int(round(w * s))), max(1, int(round(h * s)))
    small = cv2.resize(np.ascontiguousarray(crop_rgb), (nw, nh), interpolation=cv2.INTER_AREA
                       if s < 1 else cv2.INTER_LINEAR)
    out = np.zeros((size, size, 3), np.uint8)
    u0 = int(round((size - nw) / 2 + shift[0] * size))
    v0 = int(round((size - nh) / 2 + shift[1] * size))
    us, vs = max(0, u0), max(0, v0)
    ue, ve = min(size, u0 + nw), min(size, v0 + nh)
    if ue > us and ve > vs:
        out[vs:ve, us:ue] = small[vs - v0:ve - v0, us - u0:ue - u0]
    return out


def net_input(rgb: np.ndarray, mask: np.ndarray, size: int) -> np.ndarray:
    """The deterministic net input (validation, benchmarks, the matcher)."""
    crop, cmask = masked_crop(rgb, mask, margin=0.0)
    a_rgb, a_mask, _ = align_canonical(crop, cmask)
    return square_input(a_rgb, a_mask, size)


def _photometric_lut(rng: np.random.Generator, cfg: AugmentConfig, mean: np.ndarray) -> np.ndarray:
    """Brightness, per-channel gain, contrast about the object's mean and gamma, folded into
    one 256-entry table per channel (cheap to apply to uint8 pixels)."""
    x = np.arange(256, dtype=np.float32)[:, None]
    gain = (1 + rng.uniform(-cfg.brightness, cfg.brightness)) * (1 + rng.normal(0, cfg.channel_gain, 3))
    y = x * gain
    m = mean * gain
    y = (y - m) * (1 + rng.uniform(-cfg.contrast, cfg.contrast)) + m
    y = 255.0 * (np.clip(y, 0, 255) / 255.0) ** rng.uniform(*cfg.gamma_range)
    return np.clip(y + 0.5, 0, 255).astype(np.uint8).reshape(1, 256, 3)


def augmented_input(rgb: np.ndarray, mask: np.ndarray, size: int, rng: np.random.Generator,
                    cfg: AugmentConfig = AugmentConfig()) -> np.ndarray:
    """One random training view of (rgb, mask): full image in, square net input out."""
    m = np.asarray(mask, bool)
    if not m.any():
        raise ValueError("empty mask")
    # Work on the object's neighbourhood only (room for mask growth and the warp).
    vs, us = np.nonzero(m)
    h, w = m.shape
    pad = cfg.mask_morph_px + 2 + int(0.5 * cfg.perspective * max(np.ptp(vs), np.ptp(us)))
    v0, v1 = max(0, vs.min() - pad), min(h, vs.max() + 1 + pad)
    u0, u1 = max(0, us.min() - pad), min(w, us.max() + 1 + pad)
    img = np.ascontiguousarray(rgb[v0:v1, u0:u1])
    m = m[v0:v1, u0:u1]
    ch, cw = m.shape
    img = cv2.LUT(img, _photometric_lut(rng, cfg, img[m].mean(axis=0)))
    # Perspective: jitter the four corners of the neighbourhood.
    src = np.float32([[0, 0], [cw, 0], [cw, ch], [0, ch]])
    dst = src + (rng.uniform(-cfg.perspective, cfg.perspective, (4, 2)) * [cw, ch]).astype(np.float32)
    P = cv2.getPerspectiveTransform(src, dst)
    img = cv2.warpPerspective(img, P, (cw, ch), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    m_w = cv2.warpPerspective(m.astype(np.uint8), P, (cw, ch), flags=cv2.INTER_NEAREST) > 0
    if m_w.sum() < 20:  # the warp pushed the object out: fall back to the clean view
        return net_input(rgb, mask, size)
    m = m_w
    # Mask errors: grow or shrink by a few pixels.
    r = int(rng.integers(-cfg.mask_morph_px, cfg.mask_morph_px + 1))
    if r != 0 and m.sum() > 50:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * abs(r) + 1, 2 * abs(r) + 1))
        m2 = (cv2.dilate if r > 0 else cv2.erode)(m.astype(np.uint8), kernel) > 0
        if m2.sum() > 20:
            m = m2
    if rng.random() < cfg.blur_prob:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.2))
    sigma = rng.uniform(0, cfg.noise_std)
    if sigma > 0.5:
        noise = rng.standard_normal(img.shape, dtype=np.float32) * sigma
        img = np.clip(img + noise, 0, 255).astype(np.uint8)
    crop, cmask = masked_crop(img, m, margin=0.0)
    # Canonical pose, then a residual rotation (and sometimes the other end of the axis).
    rot = canonical_rotation(cmask) + np.radians(rng.uniform(-cfg.rotation_deg, cfg.rotation_deg))
    if rng.random() < cfg.flip180_prob:
        rot += np.pi
    a_rgb, a_mask = rotate_crop(crop, cmask, rot)
    fill = rng.uniform(*cfg.scale_range)
    shift = tuple(rng.uniform(-cfg.shift, cfg.shift, 2))
    return square_input(a_rgb, a_mask, size, fill=fill, shift=shift)


def to_tensor(batch_uint8: np.ndarray):
    """(N, S, S, 3) uint8 -> (N, 3, S, S) uint8 torch tensor (normalising happens in the net)."""
    return torch.from_numpy(np.ascontiguousarray(batch_uint8)).permute(0, 3, 1, 2).contiguous()
