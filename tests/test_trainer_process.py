"""The single-demo Trainer trains in a child process (single_demo/trainer.py): the weights come
back, progress is followed, and a child that fails or dies is reported, never waited on forever."""

import multiprocessing
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import torch

from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.grasp_dataset import DatasetConfig
from graspdiagram.learning.grasp_train import TrainConfig
from graspdiagram.single_demo.pipeline import SingleDemoConfig
from graspdiagram.single_demo.trainer import Trainer
from graspdiagram.values import Demonstration
from tests.grasp_fixtures import synthetic_frame

SMALL = SingleDemoConfig(dataset=DatasetConfig(positives=128, negatives=128),
                         validation=DatasetConfig(positives=64, negatives=64),
                         train=TrainConfig(iterations=40, eval_every=20, threads=1))


def _demo(rgb=None) -> Demonstration:
    return Demonstration(object_name="bar", arm="panda", X_WHover=np.eye(4), X_WGrasp=np.eye(4), gripper_width=0.02,
                         gripper_force=40.0, hover_rgb=synthetic_frame("bar") if rgb is None else rgb)


def test_a_training_in_the_child_process_returns_the_weights_it_trained():
    trainer = Trainer(SMALL, seed=3)
    trained = trainer.train(_demo())
    assert trainer.progress == 1.0 and trainer.loss is not None
    assert trained.info["iterations"] == 40 and len(trained.info["history"]) == 2
    with torch.inference_mode():
        out = trained.net(torch.zeros(1, 3, 128, 128))
    assert out.shape[:2] == (1, 3) and torch.isfinite(out).all()
    # the same seed gives the same weights: what trained in the child is what came back
    again = Trainer(SMALL, seed=3).train(_demo())
    for a, b in zip(trained.net.state_dict().values(), again.net.state_dict().values()):
        assert torch.equal(a, b)


def test_the_process_that_asks_never_runs_the_optimizer():
    # torch's optimizers import torch._dynamo on their first step: here that happens in the child
    code = ("import sys; from tests.test_trainer_process import SMALL, _demo; "
            "from graspdiagram.single_demo.trainer import Trainer; Trainer(SMALL).train(_demo()); "
            "print('torch._dynamo' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "False"


def test_a_training_that_raises_in_the_child_is_reported_with_its_trace():
    with pytest.raises(RuntimeError, match="the process raised: Traceback"):
        Trainer(SMALL).train(_demo(rgb="not an image"))


def test_a_training_process_that_dies_is_reported_with_its_exit_code():
    trainer = Trainer(SingleDemoConfig(train=TrainConfig(iterations=100_000, threads=1)))
    outcome = {}

    def train():
        try:
            trainer.train(_demo())
        except GraspDiagramError as err:
            outcome["error"] = err

    thread = threading.Thread(target=train)
    thread.start()
    deadline = time.monotonic() + 120
    while trainer.progress == 0.0 and time.monotonic() < deadline:  # until it trains
        time.sleep(0.1)
    children = [c for c in multiprocessing.active_children() if c.name == "grasp network training"]
    assert len(children) == 1
    children[0].kill()
    thread.join(timeout=60)
    assert not thread.is_alive()
    assert "the process ended without a result (exit code -9)" in str(outcome["error"])
