"""Saving and loading grasp-network weights: safetensors with JSON metadata, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import save_file

from graspdiagram.atomic import replacing
from graspdiagram.errors import ModelFileError
from graspdiagram.learning.grasp_net import GraspNet, GraspNetConfig

FORMAT = "graspdiagram.grasp_net.v1"


def save_grasp_net(path: str | Path, net: GraspNet, metadata: dict | None = None) -> Path:
    path = Path(path)
    meta = {"format": FORMAT, "config": json.dumps(net.config.to_dict())}
    meta.update({k: json.dumps(v) for k, v in (metadata or {}).items()})
    tensors = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    with replacing(path) as tmp:
        save_file(tensors, str(tmp), metadata=meta)
    return path


def load_grasp_net(path: str | Path) -> tuple[GraspNet, dict]:
    """A GraspNet and its metadata from a safetensors file (no pickle is ever loaded)."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"grasp network weights {path} do not exist", "train one with `graspdiagram demo --method single-demo` or give the right path")
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}
    except Exception as err:  # safetensors raises its own error types
        raise ModelFileError(f"{path} is not a readable safetensors file ({err})", "re-train, or restore the file") from err
    if meta.get("format") != FORMAT:
        raise ModelFileError(f"{path} is not a graspdiagram grasp network (format {meta.get('format')!r})", "give a file written by graspdiagram's single-demo training")
    net = GraspNet(GraspNetConfig.from_dict(json.loads(meta["config"])))
    net.load_state_dict(tensors)
    net.eval()
    info = {k: json.loads(v) for k, v in meta.items() if k not in ("format", "config")}
    return net, info
