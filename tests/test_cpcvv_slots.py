"""CP-CVV class partition: Eq. 1-4 and no test class in any training set."""

import pytest

from graspdiagram.data.fss import split_classes
from graspdiagram.learning.cpcvv.slots import (PartitionError, SlotPartition, check_partition,
                                               partition_classes)


def _classes(n):
    return [f"c{i:04d}" for i in range(n)]


@pytest.mark.parametrize("n,k", [(1000, 5), (23, 5), (10, 2), (8, 7)])
def test_partition_satisfies_eq1_to_4(n, k):
    names = _classes(n)
    split = split_classes(names, test_fraction=0.1, seed=3)
    part = partition_classes(list(split.train), list(split.test), k, seed=11)
    tau, lam, beta = set(names), set(part.training), set(part.test)
    assert lam | beta == tau  # Eq. 1
    assert not lam & beta
    assert set().union(*map(set, part.slots)) == lam  # Eq. 2
    for i in range(k):  # Eq. 3, pairwise
        for j in range(i + 1, k):
            assert not set(part.slots[i]) & set(part.slots[j])
    for i in range(k):  # Eq. 4 and no test class in training
        t = set(part.train_classes(i))
        assert t == lam - set(part.validation(i))
        assert not t & beta and not set(part.validation(i)) & beta
    sizes = [len(s) for s in part.slots]
    assert max(sizes) - min(sizes) <= 1
    check_partition(part, tau)


def test_paper_sizes_for_fss1000():
    split = split_classes(_classes(1000), test_fraction=0.1, seed=0)
    assert (len(split.train), len(split.test)) == (900, 100)
    part = partition_classes(list(split.train), list(split.test), 5, seed=0)
    assert [len(part.train_classes(i)) for i in range(5)] == [720] * 5
    assert [len(s) for s in part.slots] == [180] * 5


def test_slots_are_shuffled_and_seeded():
    names = _classes(100)
    a = partition_classes(names, [], 5, seed=1)
    b = partition_classes(names, [], 5, seed=1)
    c = partition_classes(names, [], 5, seed=2)
    assert a.slots == b.slots and a.slots != c.slots
    # Shuffled: a slot is not a run of neighbouring names.
    assert a.slots[0] != tuple(names[:20])


def test_broken_partitions_are_caught():
    names = _classes(10)
    good = partition_classes(names[:8], names[8:], 2, seed=0)
    overlap = SlotPartition(good.training, good.test, (good.slots[0], good.slots[1] + good.slots[0][:1]), 0)
    with pytest.raises(PartitionError, match="overlap|Eq. 2"):
        check_partition(overlap, set(names))
    leak = SlotPartition(good.training + ("c0009",), good.test, (good.slots[0], good.slots[1] + ("c0009",)), 0)
    with pytest.raises(PartitionError, match="test classes"):
        check_partition(leak, set(names))
    missing = SlotPartition(good.training, good.test, (good.slots[0], good.slots[1][:-1]), 0)
    with pytest.raises(PartitionError, match="Eq. 2"):
        check_partition(missing, set(names))
    with pytest.raises(PartitionError):
        partition_classes(names[:3], [], 5)
