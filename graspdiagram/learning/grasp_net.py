"""The single-demonstration grasp network (De Coninck et al., IROS 2019, Fig. 2).

Four 5x5 stride-2 convolutions (8, 8, 16, 16 filters, ReLU), a 5x5 average pooling, and two
fully connected layers written as 1x1 convolutions, so the same weights score a 128x128 crop
(-> 3 x 1 x 1) or a whole 640x480 frame (-> 3 x 23 x 33 activation map). Outputs per cell:
grasp quality Q (sigmoid), cos 2θ and sin 2θ (tanh for sin).

cos 2θ: the paper puts it through a sigmoid, i.e. into [0, 1], which cannot say "turn more than
45 degrees" in one go. `cos_range="paper"` keeps that; the default `"full"` uses the same
logistic curve stretched to [-1, 1] (2·sigmoid - 1), so one frame can ask for any turn in
[-90°, 90°) — the range this project's benchmarks rotate objects over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

CROP = 128  # training crop size (pixels)
STRIDE = 16  # pixels between activation-map cells (four stride-2 layers)
# Receptive field of one output cell, and the pixel its centre sits on for cell (0, 0):
# 4 convs (k5, s2) then a k5 s1 pooling.
FIELD = 5 + 4 * 2 + 4 * 4 + 4 * 8 + 4 * 16  # = 125
OFFSET = (FIELD - 1) / 2.0


@dataclass(frozen=True)
class GraspNetConfig:
    channels: tuple = (8, 8, 16, 16)
    hidden: int = 32
    cos_range: str = "full"  # "full": [-1, 1]; "paper": sigmoid [0, 1]

    def to_dict(self) -> dict:
        return {"channels": list(self.channels), "hidden": self.hidden, "cos_range": self.cos_range}

    @staticmethod
    def from_dict(d: dict) -> "GraspNetConfig":
        return GraspNetConfig(tuple(d["channels"]), int(d["hidden"]), str(d["cos_range"]))


class GraspNet(nn.Module):
    def __init__(self, config: GraspNetConfig = GraspNetConfig()):
        super().__init__()
        if config.cos_range not in ("full", "paper"):
            raise ValueError(f"cos_range must be 'full' or 'paper', not {config.cos_range!r}")
        self.config = config
        layers, c_in = [], 3
        for c_out in config.channels:
            layers += [nn.Conv2d(c_in, c_out, 5, stride=2), nn.ReLU(inplace=True)]
            c_in = c_out
        self.features = nn.Sequential(*layers, nn.AvgPool2d(5, stride=1))
        self.head = nn.Sequential(
            nn.Conv2d(c_in, config.hidden, 1), nn.ReLU(inplace=True), nn.Conv2d(config.hidden, 3, 1)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (N, 3, H, W) in [0, 1]. Returns (N, 3, H', W'): Q, cos 2θ, sin 2θ."""
        z = self.head(self.features(x - 0.5))
        q = torch.sigmoid(z[:, 0:1])
        if self.config.cos_range == "full":
            c = 2.0 * torch.sigmoid(z[:, 1:2]) - 1.0
        else:
            c = torch.sigmoid(z[:, 1:2])
        s = torch.tanh(z[:, 2:3])
        return torch.cat([q, c, s], dim=1)


def cell_centers(map_h: int, map_w: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (u, v) of the centres of an activation map's cells."""
    u = OFFSET + STRIDE * np.arange(map_w)
    v = OFFSET + STRIDE * np.arange(map_h)
    return u, v


def angle_from_outputs(cos2: float, sin2: float) -> float:
    """θ = ½ atan2(sin 2θ, cos 2θ) (the paper's Eq. 1), in [-π/2, π/2)."""
    return 0.5 * float(np.arctan2(sin2, cos2))


def image_to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """(H, W, 3) uint8 -> (1, 3, H, W) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(rgb[:, :, :3])).permute(2, 0, 1)[None].float() / 255.0
