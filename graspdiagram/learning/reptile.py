"""Reptile meta-learning of the grasp network's initial weights (Nichol et al., 2018).

Each earlier demonstration is a task (its own crop set). For each meta-iteration: take a task,
adapt a copy of the weights with a few Adam steps on it, and move the meta-weights part of the
way toward the adapted ones. Starting from the result, a new object trains in half the
iterations (De Coninck et al., Sec. IV-C).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from graspdiagram.learning.grasp_dataset import CropSet, jittered_batch
from graspdiagram.learning.grasp_net import GraspNet, GraspNetConfig
from graspdiagram.learning.grasp_train import grasp_loss, use_bfloat16


@dataclass(frozen=True)
class ReptileConfig:
    # Measured on demonstrations in simulation: larger meta-steps or longer inner loops pull the
    # initialisation onto the earlier objects so hard that its Q saturates and a new object's
    # training stalls at chance; these gentler settings do not.
    meta_iterations: int = 60
    inner_steps: int = 5
    inner_lr: float = 1e-3
    batch_size: int = 128
    meta_step: float = 0.3  # annealed linearly to 0 over the meta-iterations
    seed: int = 0
    threads: int = 2
    bf16: str = "auto"


def reptile_init(
    tasks: list[CropSet],
    config: ReptileConfig = ReptileConfig(),
    net_config: GraspNetConfig = GraspNetConfig(),
    init_state: dict | None = None,
) -> dict:
    """Meta-learned initial weights (a state dict) from earlier demonstrations' crop sets."""
    if not tasks:
        raise ValueError("Reptile needs at least one earlier demonstration")
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    meta = GraspNet(net_config)
    if init_state is not None:
        meta.load_state_dict(init_state)
    learner = GraspNet(net_config).to(memory_format=torch.channels_last)
    data = [(t, torch.from_numpy(t.targets())) for t in tasks]
    use_bf16 = use_bfloat16(config.bf16)
    for it in range(config.meta_iterations):
        task, targets = data[rng.integers(len(data))]
        learner.load_state_dict(meta.state_dict())
        optimizer = torch.optim.Adam(learner.parameters(), lr=config.inner_lr)
        learner.train()
        for _ in range(config.inner_steps):
            index = rng.integers(0, len(task), config.batch_size)
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=use_bf16):
                pred = learner(jittered_batch(task, index, generator))[:, :, 0, 0].float()
            loss = grasp_loss(pred, targets[torch.from_numpy(index)])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        step = config.meta_step * (1.0 - it / config.meta_iterations)
        with torch.no_grad():
            for p_meta, p_task in zip(meta.parameters(), learner.parameters()):
                p_meta.add_(step * (p_task - p_meta))
    return {k: v.detach().clone() for k, v in meta.state_dict().items()}
