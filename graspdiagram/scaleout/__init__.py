"""Scale-out: a command's independent jobs (trials, class batches, nets) run in-process or as
Ray tasks, with the same results either way.

plan.py: what to run (Job, Resources) and where (ScaleOut: in-process, a local Ray, a cluster).
journal.py: finished rows kept as files beside the report, so an interrupted sweep resumes.
pool.py: a Pool's map(fn, jobs) returns results in job order; the in-process pool.
ray_pool.py: the Ray pool (Ray is imported there only, when a pool opens).
session.py: open_pool(scaleout), the pool for one command.
"""

from graspdiagram.scaleout.plan import LOCAL, RAY_EXTRA, Job, Resources, ScaleOut
from graspdiagram.scaleout.pool import IN_PROCESS, InProcessPool, Pool, in_process
from graspdiagram.scaleout.session import open_pool

__all__ = ["IN_PROCESS", "LOCAL", "RAY_EXTRA", "InProcessPool", "Job", "Pool", "Resources", "ScaleOut", "in_process", "open_pool"]
