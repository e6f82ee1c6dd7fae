"""Training the grasp network for a new demonstration, as the single-demo diagram's heavy step:
the Trainer's `train` runs on a worker thread (graspdiagram/offload.py: the TrainerSystem), so
the diagram, and the arm, keep running meanwhile; the supervisor asks on its `train_request`
port and reads the TrainedNet on `train_result`."""

from __future__ import annotations

from dataclasses import dataclass

# torch's optimizers import torch._dynamo (and the native libraries under it) on their first
# step. Imported here, on the thread that imports this module, so the worker thread that trains
# never loads them beside the running simulator: that import in the worker crashed the process
# (a segfault in the main thread's simulator step, CI on 2026-12-20).
import torch._dynamo  # noqa: F401

from graspdiagram.learning.grasp_net import GraspNet
from graspdiagram.offload import OffloadConfig, RequestedWork
from graspdiagram.single_demo.pipeline import SingleDemoConfig, train_for_demonstration
from graspdiagram.values import Demonstration

TRAINING_LATENCY_S = 30.0  # modelled: about a training's median on 2 cores (docs/results single-demo)


@dataclass(frozen=True)
class TrainedNet:
    """A trained network and its training record; never changed once made, so the diagram's
    state references it rather than copying it."""

    net: GraspNet
    info: dict

    def __deepcopy__(self, memo):
        return self


class Trainer:
    """Earlier demonstrations of other objects give the Reptile initialisation (or pass one
    learned beforehand as `meta_init`) and extra negatives; `seed` seeds the training.
    `progress` and `loss` follow the training in flight (for a progress bar)."""

    def __init__(self, config: SingleDemoConfig = SingleDemoConfig(), earlier: list[Demonstration] = (),
                 seed: int = 0, meta_init: dict | None = None):
        self.config, self.earlier, self.seed, self.meta_init = config, list(earlier), seed, meta_init
        self.progress = 0.0
        self.loss: float | None = None

    def _on_progress(self, iteration: int, total: int, loss: float) -> None:
        self.progress, self.loss = iteration / total, loss

    def train(self, demo: Demonstration) -> TrainedNet:
        """Trains for `demo` (on the caller's thread: the worker's)."""
        self.progress, self.loss = 0.0, None
        net, result, info = train_for_demonstration(demo, earlier=self.earlier, config=self.config, seed=self.seed,
                                                    meta_init=self.meta_init, on_progress=self._on_progress)
        self.progress = 1.0
        return TrainedNet(net, {**info, "history": result.history})


def trainer_system(trainer: Trainer, period_s: float, offload: OffloadConfig) -> RequestedWork:
    """The diagram's training step: input `request` (WorkRequest of a Demonstration), output
    `result` (WorkResult of a TrainedNet)."""
    return RequestedWork("trainer", trainer.train, period_s, offload)
