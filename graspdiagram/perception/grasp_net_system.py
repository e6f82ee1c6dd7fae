"""GraspNetSystem: runs the single-demo grasp network on every camera frame.

The forward pass happens in a periodic unrestricted update at the camera rate and its result
(a GraspActivation) is held in state, so output evaluation is free and the simulation's
cost of the network is one forward pass per frame. It is the one perception step that runs in
its own update rather than on a worker thread (graspdiagram/offload.py): a forward pass takes
about 3 ms on 2 cores (bench single-demo's frame_ms), and a worker would add up to a camera
period of delay to every frame the servo closes its loop on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from graspdiagram.learning.grasp_net import GraspNet, angle_from_outputs, cell_centers, image_to_tensor


@dataclass
class GraspActivation:
    """The network's view of one frame. `valid` is False before a model or a frame exists."""

    valid: bool = False
    peak_uv: np.ndarray | None = None  # sub-cell peak of Q, in pixels
    peak_quality: float = 0.0
    angle: float = 0.0  # θ at the peak: the object appears turned by θ (CCW as displayed)
    quality_map: np.ndarray | None = None  # (H', W')
    frame_time: float = -1.0  # simulation time of the frame
    forward_ms: float = 0.0


def analyse(net: GraspNet, rgb: np.ndarray, radius: int = 3) -> GraspActivation:
    """Forward a full frame and locate the object: the centroid of Q - 0.5 (where positive)
    over a (2 radius + 1)^2 window around the maximum. Several neighbouring cells saturate
    near an object; their centroid stays on it where the arg-max alone would wander."""
    start = time.perf_counter()
    with torch.inference_mode():
        out = net(image_to_tensor(rgb).contiguous(memory_format=torch.channels_last))[0].numpy()
    ms = 1000.0 * (time.perf_counter() - start)
    q, c, s = out
    i, j = np.unravel_index(int(np.argmax(q)), q.shape)
    i0, i1 = max(i - radius, 0), min(i + radius + 1, q.shape[0])
    j0, j1 = max(j - radius, 0), min(j + radius + 1, q.shape[1])
    weights = np.clip(q[i0:i1, j0:j1] - 0.5, 0.0, None)
    if weights.sum() <= 0:  # nothing above chance: fall back on the maximum itself
        weights = (q[i0:i1, j0:j1] >= q[i, j]).astype(float)
    weights /= weights.sum()
    u_cells, v_cells = cell_centers(*q.shape)
    peak_u = float((weights.sum(axis=0) * u_cells[j0:j1]).sum())
    peak_v = float((weights.sum(axis=1) * v_cells[i0:i1]).sum())
    # The angle: averaged over the same cells, as a vector (cos 2θ, sin 2θ).
    cos2 = float((weights * c[i0:i1, j0:j1]).sum())
    sin2 = float((weights * s[i0:i1, j0:j1]).sum())
    return GraspActivation(
        valid=True,
        peak_uv=np.array([peak_u, peak_v]),
        peak_quality=float(q[i, j]),
        angle=angle_from_outputs(cos2, sin2),
        quality_map=q,
        forward_ms=ms,
    )


class GraspNetSystem(LeafSystem):
    """color_image, model (an object with a `net`: the TrainedNet in use, or None) ->
    activation (GraspActivation), updated every `period` seconds."""

    def __init__(self, period: float = 0.1, threads: int = 2):
        super().__init__()
        self._threads = threads
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self._model = self.DeclareAbstractInputPort("model", AbstractValue.Make(None))
        self._state = self.DeclareAbstractState(AbstractValue.Make(GraspActivation()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("activation", self._state)

    def _update(self, context, state):
        model = self._model.Eval(context) if self._model.HasValue(context) else None
        if model is None:  # no model yet: nothing to look at (and no frame rendered for it)
            return
        net = model.net
        image = self._image.Eval(context)
        if image.width() == 0:
            return
        torch.set_num_threads(self._threads)
        activation = analyse(net, image.data[:, :, :3])
        activation.frame_time = context.get_time()
        state.get_mutable_abstract_state(int(self._state)).set_value(activation)
