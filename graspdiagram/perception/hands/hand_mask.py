"""A pixel mask of the hand drawn from its 21 landmarks (to keep the hand out of segments).

The palm is the filled polygon of the wrist, thumb CMC and the four knuckles; each bone is a
thick line. Widths scale with the hand's size in the image (wrist to middle knuckle), so the
same code serves near and far hands. With `rgb`, the drawn mask grows into the skin-coloured
regions it touches (colour near the drawn pixels' median): the rest of the hand and the arm.
"""

from __future__ import annotations

import cv2
import numpy as np

from graspdiagram.values import MIDDLE_MCP, WRIST, HandLandmarks

BONES = [
    (0, 1), (1, 2), (2, 3), (3, 4),
    (0, 5), (5, 6), (6, 7), (7, 8),
    (9, 10), (10, 11), (11, 12),
    (13, 14), (14, 15), (15, 16),
    (0, 17), (17, 18), (18, 19), (19, 20),
    (5, 9), (9, 13), (13, 17),
]
PALM = (0, 1, 5, 9, 13, 17)


def hand_mask_from_landmarks(
    hand: HandLandmarks,
    shape: tuple[int, int],
    finger_width: float = 0.28,
    rgb: np.ndarray | None = None,
    grow_px: int = 2,
    colour_tolerance: float = 18.0,
    max_growth: float = 4.0,
) -> np.ndarray:
    """(H, W) bool mask of the hand; finger_width is a fraction of wrist-to-middle-knuckle."""
    h, w = shape
    px = np.asarray(hand.pixels, float)
    scale = float(np.linalg.norm(px[MIDDLE_MCP] - px[WRIST]))
    thickness = max(int(round(finger_width * scale)), 3)
    mask = np.zeros((h, w), np.uint8)
    pts = np.round(px).astype(np.int32)
    cv2.fillPoly(mask, [cv2.convexHull(pts[list(PALM)])], 1)
    for a, b in BONES:
        cv2.line(mask, tuple(map(int, pts[a])), tuple(map(int, pts[b])), 1, thickness)
    for tip in (4, 8, 12, 16, 20):
        cv2.circle(mask, tuple(map(int, pts[tip])), thickness // 2, 1, -1)
    out = mask > 0
    if rgb is not None and out.any():
        # Grow into the skin-coloured regions the drawing touches (the rest of the palm, the
        # wrist and forearm), but never into a region much larger than the hand itself (a
        # table of similar colour).
        lab = cv2.cvtColor(np.ascontiguousarray(rgb[:, :, :3]), cv2.COLOR_RGB2LAB).astype(np.float32)
        skin = np.median(lab[out], axis=0)
        alike = (np.linalg.norm(lab - skin, axis=-1) < colour_tolerance).astype(np.uint8)
        n, comp, stats, _ = cv2.connectedComponentsWithStats(alike, connectivity=4)
        touched = np.unique(comp[out & (alike > 0)])
        limit = max_growth * out.sum()
        for k in touched:
            if k > 0 and stats[k, cv2.CC_STAT_AREA] <= limit:
                out |= comp == k
        if grow_px > 0:
            kernel = np.ones((3, 3), np.uint8)
            grown = cv2.dilate(out.astype(np.uint8), kernel, iterations=grow_px) > 0
            out |= grown & (alike > 0)
    return out
