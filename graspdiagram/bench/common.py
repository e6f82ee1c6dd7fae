"""Shared benchmark plumbing: machine facts and medians (JSON goes out through graspdiagram.atomic)."""

from __future__ import annotations

import os
import platform
import time

import numpy as np
import torch


def machine_info() -> dict:
    return {
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None
