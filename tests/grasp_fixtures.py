"""Synthetic frames for the single-demo tests: a 'table' with one object at a known pose."""

import cv2
import numpy as np


def synthetic_frame(shape: str = "bar", color=(200, 40, 40), center=(320, 240), angle_deg=0.0, seed=0):
    """A 640x480 'table' with one object: a bar, an L or a ring, plus some clutter."""
    rng = np.random.default_rng(seed)
    frame = np.full((480, 640, 3), (150, 130, 110), np.uint8)
    frame = np.clip(frame + rng.normal(0, 4, frame.shape), 0, 255).astype(np.uint8)
    for _ in range(3):  # distractor blobs far from the centre
        c = (int(rng.uniform(40, 600)), int(rng.choice([rng.uniform(20, 120), rng.uniform(360, 460)])))
        cv2.circle(frame, c, int(rng.uniform(10, 25)), tuple(int(v) for v in rng.uniform(60, 220, 3)), -1)
    canvas = np.zeros_like(frame)
    if shape == "bar":
        cv2.rectangle(canvas, (center[0] - 60, center[1] - 12), (center[0] + 60, center[1] + 12), color, -1)
    elif shape == "L":
        cv2.rectangle(canvas, (center[0] - 50, center[1] - 10), (center[0] + 50, center[1] + 10), color, -1)
        cv2.rectangle(canvas, (center[0] + 30, center[1] - 50), (center[0] + 50, center[1] + 10), color, -1)
    elif shape == "ring":
        cv2.circle(canvas, center, 35, color, 12)
        cv2.rectangle(canvas, (center[0] - 8, center[1] + 30), (center[0] + 8, center[1] + 60), color, -1)
    else:
        cv2.ellipse(canvas, center, (55, 20), 0, 0, 360, color, -1)
        cv2.circle(canvas, (center[0] + 45, center[1]), 14, (color[2], color[1], color[0]), -1)
    M = cv2.getRotationMatrix2D(center, angle_deg, 1.0)
    canvas = cv2.warpAffine(canvas, M, (640, 480))
    mask = canvas.any(axis=2)
    frame[mask] = canvas[mask]
    return frame
