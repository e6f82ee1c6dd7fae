"""Class partition of CP-CVV (paper Eq. 1-4).

tau (all classes) = lambda (training) U beta (test); lambda is shuffled and dealt into k
validation slots V_1..V_k, pairwise disjoint and covering lambda; net i trains on
T_i = lambda - V_i and validates on V_i. Shuffling first keeps related (adjacent-named)
classes from landing in one slot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class PartitionError(ValueError):
    """A class partition breaks one of Eq. 1-4."""


@dataclass(frozen=True)
class SlotPartition:
    training: tuple[str, ...]  # lambda
    test: tuple[str, ...]  # beta
    slots: tuple[tuple[str, ...], ...]  # V_1..V_k
    seed: int

    @property
    def k(self) -> int:
        return len(self.slots)

    def validation(self, i: int) -> tuple[str, ...]:
        return self.slots[i]

    def train_classes(self, i: int) -> tuple[str, ...]:
        """T_i = lambda - V_i (Eq. 4)."""
        held = set(self.slots[i])
        return tuple(c for c in self.training if c not in held)


def partition_classes(training: list[str], test: list[str], k: int, seed: int = 0) -> SlotPartition:
    """Deals the shuffled training classes round-robin into k slots (sizes differ by <= 1)."""
    if k < 2:
        raise PartitionError("CP-CVV needs k >= 2 slots (each net needs training and validation classes)")
    training = sorted(set(training))
    if len(training) < k:
        raise PartitionError(f"{len(training)} training classes cannot fill {k} slots")
    order = np.random.default_rng(seed).permutation(len(training))
    shuffled = [training[i] for i in order]
    slots = tuple(tuple(sorted(shuffled[i::k])) for i in range(k))
    part = SlotPartition(tuple(training), tuple(sorted(set(test))), slots, seed)
    check_partition(part, set(training) | set(test))
    return part


def check_partition(part: SlotPartition, all_classes: set[str]) -> None:
    """Raises PartitionError unless Eq. 1-4 hold (and no test class is used in training)."""
    lam, beta = set(part.training), set(part.test)
    if lam | beta != set(all_classes):
        raise PartitionError("Eq. 1: training and test classes do not make up all classes")
    if lam & beta:
        raise PartitionError(f"test classes in training: {sorted(lam & beta)[:5]}")
    union = set().union(*map(set, part.slots))
    if union != lam:
        raise PartitionError("Eq. 2: the validation slots do not cover the training classes")
    seen: set[str] = set()
    for s in part.slots:
        if seen & set(s):
            raise PartitionError("Eq. 3: validation slots overlap")
        seen |= set(s)
    for i in range(part.k):
        t = set(part.train_classes(i))
        if t != lam - set(part.slots[i]) or t & beta:
            raise PartitionError(f"Eq. 4 fails for slot {i}")
