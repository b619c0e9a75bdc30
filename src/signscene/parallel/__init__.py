"""Running independent work items on an executor, results in input order.

The benchmark (one task per scenario), the simulator's dataset writer (per scenario), the
navigation benchmark (per episode), ``build`` with several inputs (per recording) and
``eval-signs`` (per photo) all do the same, on one of two executors:

* ``local``: ``jobs`` processes on this machine (in this process when ``jobs`` is 1 or there
  is a single item);
* ``ray``: a Ray instance started here with ``jobs`` CPUs; ``ray:auto`` or
  ``ray:HOST:PORT``: an existing Ray cluster, with ``jobs`` workers on it. Each worker is a
  Ray actor holding one CPU and ``gpus_per_worker`` GPUs (``1``: one worker per GPU).

A worker is one process that lives for the whole map, so :func:`worker_cache` makes what is
slow to make (models) once per worker, not once per item. Results come back in the order of
the items, so outputs depend neither on the executor nor on ``jobs``, each as soon as it and
those before it are done. A task that raises is retried once (on any worker); if it raises
again, its place in the results holds a :class:`TaskFailure`, which the caller records the way
it records its other failures.
"""


from __future__ import annotations

from signscene.parallel.executor import (
    Executor,
    ExecutorKind,
    ExecutorSpec,
    LocalExecutor,
    TaskFailure,
    open_executor,
    ordered_map,
)
from signscene.parallel.ray_executor import RayExecutor
from signscene.parallel.workers import in_task, in_worker_process, worker_cache

__all__ = [
    "Executor",
    "ExecutorKind",
    "ExecutorSpec",
    "LocalExecutor",
    "RayExecutor",
    "TaskFailure",
    "in_task",
    "in_worker_process",
    "open_executor",
    "ordered_map",
    "worker_cache",
]

