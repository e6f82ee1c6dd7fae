"""open_pool: the pool one command runs its jobs in, chosen by its ScaleOut."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

from graspdiagram.scaleout.plan import ScaleOut
from graspdiagram.scaleout.pool import InProcessPool, Pool
from graspdiagram.scaleout.ray_pool import RayPool


@contextmanager
def open_pool(scaleout: ScaleOut) -> Iterator[Pool]:
    """The pool `scaleout` asks for. When the block ends without an error the journal's rows
    are removed (the report now holds them); after an error they stay for the resume."""
    if scaleout.ray is None:
        pool = InProcessPool(scaleout)
    else:
        pool = RayPool(scaleout)  # imports Ray (only here)
    try:
        yield pool
        if pool.journal is not None:
            pool.journal.remove()
    finally:
        pool.close()
