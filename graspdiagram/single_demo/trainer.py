"""Training the grasp network for a new demonstration, as the single-demo diagram's heavy step:
the Trainer's `train` runs on a worker thread (graspdiagram/offload.py: the TrainerSystem), so
the diagram, and the arm, keep running meanwhile; the supervisor asks on its `train_request`
port and reads the TrainedNet on `train_result`. The training itself, and the Reptile
initialisation, run in a child process that the worker thread waits on
(graspdiagram/child_process.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from graspdiagram.child_process import run_in_child
from graspdiagram.learning.grasp_net import GraspNet
from graspdiagram.offload import OffloadConfig, RequestedWork
from graspdiagram.single_demo.pipeline import SingleDemoConfig, meta_init_for, train_for_demonstration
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

    def train(self, demo: Demonstration) -> TrainedNet:
        """Trains for `demo` in a child process; the caller's thread (the worker's) waits."""
        self.progress, self.loss = 0.0, None
        state, info = run_in_child(_train, (demo, self.earlier, self.config, self.seed, _as_arrays(self.meta_init)),
                                   self._on_progress, name="grasp network training")
        net = GraspNet(self.config.net)
        net.load_state_dict(_as_tensors(state))
        net.eval()
        self.progress = 1.0
        return TrainedNet(net, info)

    def _on_progress(self, iteration: int, total: int, loss: float) -> None:
        self.progress, self.loss = iteration / total, loss


def meta_init_in_child(demos: list[Demonstration], config: SingleDemoConfig, seed: int) -> dict | None:
    """pipeline.meta_init_for, in a child process (the calling thread waits)."""
    return _as_tensors(run_in_child(_meta_init, (demos, config, seed), name="Reptile initialisation"))


def _as_arrays(state: dict | None) -> dict | None:
    return None if state is None else {k: v.detach().cpu().numpy() for k, v in state.items()}


def _as_tensors(state: dict | None) -> dict | None:
    return None if state is None else {k: torch.from_numpy(v) for k, v in state.items()}


def _train(send, demo, earlier, config, seed, meta_init) -> None:
    """In the child: train, sending progress, then the weights and the training record."""
    net, result, info = train_for_demonstration(
        demo, earlier=earlier, config=config, seed=seed, meta_init=_as_tensors(meta_init),
        on_progress=lambda iteration, total, loss: send.send(("progress", iteration, total, loss)))
    send.send(("done", (_as_arrays(net.state_dict()), {**info, "history": result.history})))


def _meta_init(send, demos, config, seed) -> None:
    send.send(("done", _as_arrays(meta_init_for(demos, config, seed))))


def trainer_system(trainer: Trainer, period_s: float, offload: OffloadConfig) -> RequestedWork:
    """The diagram's training step: input `request` (WorkRequest of a Demonstration), output
    `result` (WorkResult of a TrainedNet)."""
    return RequestedWork("trainer", trainer.train, period_s, offload)
