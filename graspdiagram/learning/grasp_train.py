"""Training the grasp network: MSE on (Q, cos 2θ, sin 2θ), Adam, batch 128 (Sec. IV-C).

The angle terms count only for positive crops (a negative crop has no grasp angle). Beside a
running simulation or robot, training runs in a child process (single_demo/trainer.py), waited
on from a background thread (TrainingJob) or a diagram's worker.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import torch

from graspdiagram.learning.grasp_dataset import CropSet, jittered_batch, to_tensor
from graspdiagram.learning.grasp_net import GraspNet, GraspNetConfig


@dataclass(frozen=True)
class TrainConfig:
    iterations: int = 2000  # the paper's count from scratch; half of it after a Reptile init
    # Stop early once the held-out accuracy has reached this on `patience` consecutive checks
    # (None: always run all iterations, as for the paper's training curves).
    early_stop_accuracy: float | None = 0.99
    patience: int = 3
    batch_size: int = 128
    lr: float = 1e-3
    seed: int = 0
    eval_every: int = 100
    threads: int = 2
    # bfloat16 convolutions (fp32 weights and loss) where the CPU has native bf16 (AVX512-BF16
    # / AMX): ~15% faster here. "auto", "on" or "off".
    bf16: str = "auto"


@dataclass
class TrainResult:
    history: list[dict] = field(default_factory=list)  # {"iteration", "loss", "val_accuracy"}
    seconds: float = 0.0
    iterations: int = 0
    stopped_early: bool = False

    @property
    def final_accuracy(self) -> float | None:
        accs = [h["val_accuracy"] for h in self.history if h.get("val_accuracy") is not None]
        return accs[-1] if accs else None


def use_bfloat16(setting: str) -> bool:
    if setting == "auto":
        return torch.backends.mkldnn.is_available() and torch.cpu._is_avx512_bf16_supported()
    return setting == "on"


def grasp_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """pred, target: (N, 3). MSE on Q for all crops, on the angle terms for positives."""
    q_loss = torch.mean((pred[:, 0] - target[:, 0]) ** 2)
    positive = target[:, 0] > 0.5
    if positive.any():
        angle_loss = torch.mean((pred[positive, 1:] - target[positive, 1:]) ** 2)
    else:
        angle_loss = pred.new_zeros(())
    return q_loss + angle_loss


@torch.inference_mode()
def accuracy(net: GraspNet, crops: CropSet, batch_size: int = 512) -> float:
    """Share of crops whose Q is on the right side of 0.5."""
    net.eval()
    correct = 0
    for start in range(0, len(crops), batch_size):
        q = net(to_tensor(crops.images[start:start + batch_size]))[:, 0, 0, 0].numpy()
        correct += int(np.sum((q > 0.5) == (crops.quality[start:start + batch_size] > 0.5)))
    return correct / max(len(crops), 1)


def train_grasp_net(
    train: CropSet,
    val: CropSet | None = None,
    config: TrainConfig = TrainConfig(),
    net_config: GraspNetConfig = GraspNetConfig(),
    init_state: dict | None = None,
    on_progress: Callable[[int, int, float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> tuple[GraspNet, TrainResult]:
    """Trains a GraspNet on 128x128 crops; returns it and the loss/accuracy history."""
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    net = GraspNet(net_config).to(memory_format=torch.channels_last)
    if init_state is not None:
        net.load_state_dict(init_state)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr)
    targets = torch.from_numpy(train.targets())
    use_bf16 = use_bfloat16(config.bf16)
    result = TrainResult()
    start = time.perf_counter()
    running = 0.0
    good_checks = 0
    for it in range(1, config.iterations + 1):
        if should_stop is not None and should_stop():
            break
        net.train()
        index = rng.integers(0, len(train), config.batch_size)
        x = jittered_batch(train, index, generator)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=use_bf16):
            pred = net(x)[:, :, 0, 0].float()
        loss = grasp_loss(pred, targets[torch.from_numpy(index)])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        value = float(loss.detach())
        running = 0.9 * running + 0.1 * value if it > 1 else value
        if it % config.eval_every == 0 or it == config.iterations:
            entry = {"iteration": it, "loss": running, "seconds": time.perf_counter() - start}
            entry["val_accuracy"] = accuracy(net, val) if val is not None else None
            result.history.append(entry)
            if config.early_stop_accuracy is not None and entry["val_accuracy"] is not None:
                good_checks = good_checks + 1 if entry["val_accuracy"] >= config.early_stop_accuracy else 0
        if on_progress is not None:
            on_progress(it, config.iterations, running)
        result.iterations = it
        if config.early_stop_accuracy is not None and good_checks >= config.patience:
            result.stopped_early = True
            if on_progress is not None:
                on_progress(config.iterations, config.iterations, running)
            break
    result.seconds = time.perf_counter() - start
    net.eval()
    return net, result


class TrainingJob:
    """Runs a training function in a background thread; poll `progress` and `done`.

    `fn(**kwargs, on_progress=callback)` is e.g. a wrapper that trains in a child process and
    waits for it; the callback receives (iteration, total, loss). Training on the thread itself,
    beside a simulator stepping in the main thread, crashed the process (CI, 2026-12-20).
    """

    def __init__(self, fn: Callable, **kwargs):
        self._fn, self._kwargs = fn, kwargs
        self.progress = 0.0  # fraction of iterations done
        self.loss: float | None = None
        self.value = None  # what fn returned
        self.error: BaseException | None = None
        self._finished = threading.Event()
        self._thread = threading.Thread(target=self._run, name="grasp-net-training", daemon=True)

    def start(self) -> "TrainingJob":
        self._thread.start()
        return self

    def _on_progress(self, it: int, total: int, loss: float) -> None:
        self.progress, self.loss = it / total, loss

    def _run(self) -> None:
        try:
            self.value = self._fn(on_progress=self._on_progress, **self._kwargs)
        except BaseException as err:  # surfaced to the caller through .error / wait()
            self.error = err
        finally:
            self._finished.set()

    @property
    def done(self) -> bool:
        return self._finished.is_set()

    def wait(self, timeout: float | None = None):
        if not self._finished.wait(timeout):
            raise TimeoutError("training has not finished")
        if self.error is not None:
            raise self.error
        return self.value
