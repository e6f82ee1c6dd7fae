"""The Ray pool: one Ray task per job, with explicit resources, retried where a worker dies.

Ray is imported when a RayPool is made, never at module import, so commands without `--ray`
never load it; without the `ray` extra that gives a GraspDiagramError naming it. A pool joins
the Ray this process already runs (a test's), or starts a local one (`--ray`), or connects to
a cluster (`--ray ADDRESS`), and shuts down only a Ray it started. At most `workers` tasks are
in flight, so `--workers 1` runs one job at a time even on a bigger cluster.

Drake's config structs (in a Scenario) do not pickle; they travel as their own YAML.
"""

from __future__ import annotations

import importlib
import logging
import os

from graspdiagram.errors import GraspDiagramError
from graspdiagram.scaleout.plan import LOCAL, RAY_EXTRA, ScaleOut
from graspdiagram.scaleout.pool import Pool

MAX_RETRIES = 3  # tries after a worker process (or its node) dies mid-task


def import_ray():
    """The ray module, or a GraspDiagramError naming the extra to install."""
    try:
        return importlib.import_module("ray")
    except ImportError:
        raise GraspDiagramError("--ray needs Ray, which is not installed",
                                f"{RAY_EXTRA}, or run without --ray (in-process)") from None


def _run_job(fn, shared, args, threads: int):
    """A task's body on a worker: the job with the task's share of torch threads."""
    import torch  # a worker's threads follow the CPUs its task holds

    torch.set_num_threads(threads)
    return fn(shared, *args)


def _load_struct(schema, text: str):
    from pydrake.common.yaml import yaml_load_typed

    return yaml_load_typed(schema=schema, data=text, retain_map_defaults=False)


def _register_drake_structs(ray) -> None:
    """Drake's config structs cross as YAML (they cannot be pickled)."""
    import functools

    from pydrake.common.yaml import yaml_dump_typed
    from pydrake.multibody.plant import MultibodyPlantConfig
    from pydrake.systems.analysis import SimulatorConfig
    from pydrake.systems.sensors import CameraConfig
    from pydrake.visualization import VisualizationConfig

    for schema in (MultibodyPlantConfig, SimulatorConfig, CameraConfig, VisualizationConfig):
        ray.util.register_serializer(schema, serializer=yaml_dump_typed,
                                     deserializer=functools.partial(_load_struct, schema))


class RayPool(Pool):
    kind = "ray"

    def __init__(self, scaleout: ScaleOut):
        super().__init__(scaleout)
        ray = import_ray()
        self.ray = ray
        self.started = False
        if not ray.is_initialized():
            options = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
            try:
                if scaleout.ray == LOCAL:
                    ray.init(num_cpus=scaleout.workers or os.cpu_count(), **options)
                else:
                    ray.init(address=scaleout.ray, **options)
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise GraspDiagramError(
                    f"cannot reach the Ray cluster at {scaleout.ray} ({str(err).splitlines()[0]})",
                    "start it with `ray start --head` on the head node, or pass --ray alone for a local Ray") from None
            self.started = True
        _register_drake_structs(ray)
        self.resources = ray.cluster_resources()
        self._task = ray.remote(_run_job)

    @property
    def workers(self) -> int:
        return self.scaleout.workers or max(1, int(self.resources.get("CPU", 1)))

    def cluster(self) -> dict:
        nodes = [n for n in self.ray.nodes() if n.get("Alive")]
        return {"backend": "ray", "address": self.scaleout.ray, "nodes": len(nodes),
                "cpus": self.resources.get("CPU", 0), "gpus": self.resources.get("GPU", 0)}

    def _run(self, fn, shared, todo, resources, finished) -> None:
        ray = self.ray
        shared_ref = ray.put(shared)
        gpus = 1 if resources.gpu and self.resources.get("GPU", 0) >= 1 else 0
        task = self._task.options(num_cpus=resources.cpus, num_gpus=gpus, max_retries=MAX_RETRIES,
                                  retry_exceptions=False)
        waiting, running = list(todo), {}
        try:
            while waiting or running:
                while waiting and len(running) < self.workers:
                    job = waiting.pop(0)
                    running[task.remote(fn, shared_ref, job.args, resources.threads)] = job.key
                ready, _ = ray.wait(list(running), num_returns=1)
                for ref in ready:
                    key = running.pop(ref)
                    finished(key, self._get(ref))
        finally:
            for ref in running:
                ray.cancel(ref, force=True)

    def _get(self, ref):
        try:
            return self.ray.get(ref)
        except self.ray.exceptions.RayTaskError as err:
            if isinstance(err.cause, GraspDiagramError):  # the user's error, as in-process
                raise err.cause from None
            raise

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()
