"""Running tasks on Ray actors: :class:`RayExecutor` (``--executor ray``, ``ray:auto``, ``ray:HOST:PORT``).

Each worker is a Ray actor (:class:`RayWorker`) holding one CPU and ``gpus_per_worker``
GPUs; Ray is imported only here, and a missing Ray names the extra to install.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

from signscene.errors import BackendError, ConfigError
from signscene.parallel.executor import Executor
from signscene.parallel.workers import mark_worker_process

__all__ = ["RAY_INSTALL_HINT", "RayExecutor", "RayWorker", "import_ray"]

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

RAY_INSTALL_HINT = "pip install 'signscene[ray]'"


class RayWorker:
    """The body of a Ray actor: runs tasks in its own process, which keeps :func:`worker_cache`."""

    def __init__(self) -> None:
        mark_worker_process()

    def run(self, fn: Callable[[T], R], item: T) -> R:
        return fn(item)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise BackendError(f"--executor ray needs Ray ({exc}): {RAY_INSTALL_HINT}") from exc
    return ray


def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        BackendError: Ray is not installed; the message names the extra.
    """
    try:
        import ray
    except ImportError as exc:
        raise BackendError(f"--executor ray needs Ray ({exc}): {RAY_INSTALL_HINT}") from exc
    return ray


class RayExecutor(Executor):
    """``jobs`` Ray actors, each with one CPU and ``gpus_per_worker`` GPUs.

    Args:
        jobs: Workers (actors). Without ``address``, also the CPUs of the Ray instance started
            here. Fewer are made when the cluster has fewer CPUs or GPUs than they ask for.
        address: The cluster to join (``auto``, ``HOST:PORT``), None to start one here.
        gpus_per_worker: Ray's ``num_gpus`` of each actor; Ray sets ``CUDA_VISIBLE_DEVICES``
            in it, so a worker's models land on its own GPU.

    Ray is connected (or started) on the first map and disconnected (or stopped) by
    :meth:`close`, unless it was already initialised in this process. Tasks read and write
    files by path: on several machines the paths must be on a shared file system.
    """

    def __init__(self, *, jobs: int = 1, address: str | None = None, gpus_per_worker: float = 0.0) -> None:
        if jobs < 1:
            raise ConfigError(f"jobs must be at least 1, got {jobs}")
        self.jobs = jobs
        self.address = address
        self.gpus_per_worker = gpus_per_worker
        self._ray = import_ray()
        self._owns_ray = False
        self._actor_class: Any = None
        self._actors: list[Any] = []
        self._free: list[Any | None] = []
        self._freed = threading.Condition()

    def _start(self, n_items: int) -> None:
        ray = self._ray
        if not ray.is_initialized():
            if self.address is None:
                ray.init(num_cpus=self.jobs, include_dashboard=False)
            else:
                ray.init(address=self.address)
            self._owns_ray = True
        wanted = min(self.jobs, n_items)
        if len(self._actors) >= wanted:
            self.slots = len(self._actors)
            return
        workers = min(wanted, self._capacity())
        if workers < wanted:
            log.warning("the Ray cluster has room for %d worker(s), not the %d asked for; using %d", workers, wanted, workers)
        for _ in range(workers - len(self._actors)):
            self._free.append(self._new_actor())
        self.slots = len(self._actors)

    def _capacity(self) -> int:
        resources = self._ray.cluster_resources()
        room = int(resources.get("CPU", 0))
        if self.gpus_per_worker > 0:
            gpus = float(resources.get("GPU", 0))
            by_gpu = int(gpus / self.gpus_per_worker + 1e-9)
            if by_gpu == 0:
                raise ConfigError(
                    f"each worker asks for {self.gpus_per_worker:g} GPU(s) but the Ray cluster has {gpus:g}; "
                    "start the Ray nodes on GPU machines (ray start ... --num-gpus N) or leave out --executor-gpus"
                )
            room = min(room, by_gpu)
        if room < 1:
            raise ConfigError("the Ray cluster has no CPU for a worker; check `ray status`")
        return room

    def _new_actor(self) -> Any:
        if self._actor_class is None:
            self._actor_class = self._ray.remote(RayWorker)
        actor = self._actor_class.options(num_cpus=1, num_gpus=self.gpus_per_worker).remote()
        self._actors.append(actor)
        return actor

    def submit(self, fn: Callable[[T], R], item: T) -> Future[R]:
        with self._freed:
            while not self._free:
                self._freed.wait()
            actor = self._free.pop()
        if actor is None:  # its actor died: the next task gets a new one
            actor = self._new_actor()
        out: Future[R] = Future()
        exceptions = self._ray.exceptions

        def finished(done: Future[Any]) -> None:
            exc = done.exception()
            with self._freed:
                self._free.append(None if isinstance(exc, exceptions.RayActorError) else actor)
                self._freed.notify()
            if exc is None:
                out.set_result(done.result())
            elif isinstance(exc, exceptions.RayTaskError) and isinstance(exc.cause, Exception):
                out.set_exception(exc.cause)
            else:
                out.set_exception(exc)

        actor.run.remote(fn, item).future().add_done_callback(finished)
        return out

    def close(self) -> None:
        for actor in self._actors:
            self._ray.kill(actor)
        self._actors.clear()
        self._free.clear()
        if self._owns_ray:
            self._ray.shutdown()
            self._owns_ray = False
