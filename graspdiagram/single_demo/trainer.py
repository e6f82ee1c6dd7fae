"""BackgroundTrainer: trains the grasp network for a new demonstration in a background thread, so
the diagram (and the arm) keeps running meanwhile; the supervisor starts it and polls it."""

from __future__ import annotations

from graspdiagram.learning.grasp_net import GraspNet
from graspdiagram.learning.grasp_train import TrainingJob
from graspdiagram.single_demo.pipeline import SingleDemoConfig, train_for_demonstration
from graspdiagram.values import Demonstration


class BackgroundTrainer:
    """Earlier demonstrations of other objects give the Reptile initialisation (or pass one
    learned beforehand as `meta_init`) and extra negatives; `seed` seeds the training."""

    def __init__(self, config: SingleDemoConfig = SingleDemoConfig(), earlier: list[Demonstration] = (),
                 seed: int = 0, meta_init: dict | None = None):
        self.config, self.earlier, self.seed, self.meta_init = config, list(earlier), seed, meta_init
        self._job: TrainingJob | None = None

    def start(self, demo: Demonstration) -> None:
        self._job = TrainingJob(train_for_demonstration, demo=demo, earlier=self.earlier, config=self.config,
                                seed=self.seed, meta_init=self.meta_init).start()

    @property
    def progress(self) -> float:
        return self._job.progress if self._job is not None else 0.0

    @property
    def loss(self) -> float | None:
        return self._job.loss if self._job is not None else None

    def result(self) -> tuple[GraspNet, dict] | None:
        """(net, training record) once finished, None while training (or never started);
        raises what the training raised."""
        if self._job is None or not self._job.done:
            return None
        net, result, info = self._job.wait()
        return net, {**info, "history": result.history}
