"""A pool maps a job function over jobs and returns the results in job order, whichever worker
ran each and whenever it finished: results depend on the jobs' own arguments (their seeds),
never on the backend or the worker count.

`fn(shared, *job.args)` is a module-level function (workers import it by name); `shared` is
the heavy state every job reads (a scenario, a view cache, weights): the Ray pool puts it into
the object store once per map, not once per task. A map with a journal name keeps each
finished row (a JSON value) in the journal and skips the rows a previous, interrupted run
finished. One progress bar counts every job of the map.
"""

from __future__ import annotations

from typing import Callable, Sequence

from tqdm import tqdm

from graspdiagram.scaleout.journal import Journal, as_json
from graspdiagram.scaleout.plan import Job, Resources, ScaleOut

IN_PROCESS = "in-process"


class Pool:
    """The backend-independent part of a pool: journal, progress, order."""

    kind = IN_PROCESS

    def __init__(self, scaleout: ScaleOut):
        self.scaleout = scaleout
        self.journal = Journal(scaleout.partial, scaleout.identity) if scaleout.partial else None

    @property
    def workers(self) -> int:
        return 1

    def cluster(self) -> dict:
        return {"backend": IN_PROCESS}

    def describe(self) -> dict:
        """What a report records about where it ran: `workers` and `cluster`."""
        return {"workers": self.workers, "cluster": self.cluster()}

    def map(self, fn: Callable, jobs: Sequence[Job], shared=None, resources: Resources = Resources(),
            journal: str | None = None, journal_extra: dict | None = None, desc: str = "jobs",
            unit: str = "job", progress: bool = True) -> list:
        """[fn(shared, *job.args) for job in jobs], computed here or on the workers. With
        `journal` (a name) and a journal folder, rows are JSON values, kept as they finish."""
        if not jobs:
            return []
        keys = [job.key for job in jobs]
        if len(set(keys)) != len(keys):
            raise ValueError("job keys repeat within one map")
        kept = self.journal if journal is not None else None
        done = kept.finished(journal, journal_extra) if kept else {}
        results = {k: v for k, v in done.items() if k in set(keys)}
        todo = [job for job in jobs if job.key not in results]
        bar = tqdm(total=sum(j.size for j in jobs), initial=sum(j.size for j in jobs if j.key in results),
                   desc=desc, unit=unit, disable=not progress)
        sizes = {job.key: job.size for job in jobs}

        def finished(key: str, value) -> None:
            if journal is not None:
                value = as_json(value)
                if kept:
                    kept.record(journal, key, value)
            results[key] = value
            bar.update(sizes[key])

        try:
            if todo:
                self._run(fn, shared, todo, resources, finished)
        finally:
            bar.close()
        return [results[k] for k in keys]

    def _run(self, fn, shared, todo: list[Job], resources: Resources, finished) -> None:
        raise NotImplementedError

    def close(self) -> None:
        pass


class InProcessPool(Pool):
    """Every job in this process, one after the other (torch keeps the caller's threads)."""

    def _run(self, fn, shared, todo, resources, finished) -> None:
        for job in todo:
            finished(job.key, fn(shared, *job.args))


def in_process() -> InProcessPool:
    """The pool of a call that asked for no scale-out (no journal)."""
    return InProcessPool(ScaleOut())
