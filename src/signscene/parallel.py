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

import enum
import logging
import threading
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Self, TypeVar

from signscene.errors import BackendError, ConfigError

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

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

RAY_INSTALL_HINT = "pip install 'signscene[ray]'"


class ExecutorKind(str, enum.Enum):
    """Where the tasks run."""

    LOCAL = "local"
    """Processes on this machine."""
    RAY = "ray"
    """Ray actors: a Ray instance started here, or an existing cluster."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ExecutorSpec:
    """An executor as the ``--executor`` option names it.

    Attributes:
        kind: ``local`` or ``ray``.
        address: With ``ray``: the cluster to join (``auto``: the one ``ray start`` set up on
            this node; ``HOST:PORT``: its head), None to start a Ray instance here.
        gpus_per_worker: With ``ray``: the GPUs each worker holds (Ray's ``num_gpus`` of its
            actor; 1: one worker per GPU, 0.5: two workers share one).
    """

    kind: ExecutorKind = ExecutorKind.LOCAL
    address: str | None = None
    gpus_per_worker: float = 0.0

    def __post_init__(self) -> None:
        if self.gpus_per_worker < 0:
            raise ConfigError(f"GPUs per worker must be 0 or more, got {self.gpus_per_worker}")
        if self.kind is ExecutorKind.LOCAL and (self.address is not None or self.gpus_per_worker):
            raise ConfigError(
                "the local executor takes no address and no GPUs per worker; use --executor ray (or ray:auto, "
                "ray:HOST:PORT) to give workers GPUs"
            )

    @classmethod
    def parse(cls, text: str, *, gpus_per_worker: float = 0.0) -> ExecutorSpec:
        """``local``, ``ray``, ``ray:auto`` or ``ray:HOST:PORT``.

        >>> ExecutorSpec.parse("ray:10.0.0.1:6379").address
        '10.0.0.1:6379'
        """
        kind, sep, address = text.strip().partition(":")
        if kind == ExecutorKind.LOCAL.value and not sep:
            return cls(kind=ExecutorKind.LOCAL, gpus_per_worker=gpus_per_worker)
        if kind == ExecutorKind.RAY.value and (not sep or address):
            return cls(kind=ExecutorKind.RAY, address=address or None, gpus_per_worker=gpus_per_worker)
        raise ConfigError(f"unknown executor {text!r}; expected local, ray, ray:auto or ray:HOST:PORT")

    def __str__(self) -> str:
        return self.kind.value + ("" if self.address is None else f":{self.address}")


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskFailure:
    """A task that raised on every attempt; it stands in the results where its result would.

    Attributes:
        index: Position of the item in the input.
        attempts: How many times it ran.
        error: The last attempt's exception, ``"TypeName: message"``.
    """

    index: int
    attempts: int
    error: str

    @property
    def message(self) -> str:
        """One line for a failure record: the error and how many times it happened."""
        return f"{self.error} (raised on all {self.attempts} attempts)"


_WORKER_CACHE: dict[Hashable, Any] = {}
_IN_WORKER_PROCESS = False
_INLINE_TASKS = 0


def _mark_worker_process() -> None:
    global _IN_WORKER_PROCESS
    _IN_WORKER_PROCESS = True


def in_worker_process() -> bool:
    """Whether this process is a worker of a multi-process executor (a local pool process or
    a Ray actor): it shares the machine's cores with other workers, so a model backend should
    run single-threaded (onnxruntime's spinning thread pools cost about 30 % more CPU for the
    same detections when two processes each ask for all cores)."""
    return _IN_WORKER_PROCESS


def in_task() -> bool:
    """Whether an executor's task is running here (in a worker, or inline in this process):
    models made now may be kept in :func:`worker_cache` for the next task."""
    return _IN_WORKER_PROCESS or _INLINE_TASKS > 0


def worker_cache(key: Hashable, make: Callable[[], T]) -> T:
    """``make()``, made once per process and ``key`` (a worker's models, loaded for its first item).

    The key must name everything the object depends on (backend name, options, weights), so
    that items with another configuration get another object. The object lives as long as the
    process: the worker of a map, or this process when tasks run inline.
    """
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = make()
    return _WORKER_CACHE[key]  # type: ignore[no-any-return]


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


class Executor(ABC):
    """Runs tasks on workers; :meth:`map` gives their results in input order.

    Subclasses implement :meth:`submit`; :meth:`map` (ordering, retries, failures) is shared.
    Use as a context manager, or call :meth:`close`.
    """

    slots: int = 1
    """Tasks in flight at once (the number of workers)."""

    @abstractmethod
    def submit(self, fn: Callable[[T], R], item: T) -> Future[R]:
        """Start ``fn(item)`` on a free worker; at most :attr:`slots` are in flight."""

    def _start(self, n_items: int) -> None:
        """Get the workers ready for a map of ``n_items`` items (and set :attr:`slots`)."""

    def close(self) -> None:
        """Stop the workers."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def map(self, fn: Callable[[T], R], items: Iterable[T], *, retries: int = 1) -> Iterator[R | TaskFailure]:
        """``fn`` over ``items``, in input order; a task that raises ``retries + 1`` times yields a :class:`TaskFailure`.

        ``fn`` and the items must pickle (a module-level function, plain data).
        """
        work = list(items)
        if not work:
            return
        self._start(len(work))
        pending = deque(range(len(work)))
        attempts = [0] * len(work)
        running: dict[Future[R], int] = {}
        results: dict[int, R | TaskFailure] = {}
        next_out = 0
        while next_out < len(work):
            while pending and len(running) < self.slots:
                i = pending.popleft()
                attempts[i] += 1
                running[self.submit(fn, work[i])] = i
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=running.__getitem__):
                i = running.pop(future)
                exc = future.exception()
                if exc is None:
                    results[i] = future.result()
                elif attempts[i] <= retries:
                    log.warning("task %d raised %s; retrying it (attempt %d of %d)", i, _error_text(exc), attempts[i] + 1,
                                retries + 1)
                    pending.appendleft(i)
                else:
                    log.error("task %d raised %s on all %d attempts; recorded as failed", i, _error_text(exc), attempts[i])
                    results[i] = TaskFailure(index=i, attempts=attempts[i], error=_error_text(exc))
            while next_out in results:
                yield results.pop(next_out)
                next_out += 1


def _run_inline(fn: Callable[[T], R], item: T) -> Future[R]:
    global _INLINE_TASKS
    future: Future[R] = Future()
    _INLINE_TASKS += 1
    try:
        future.set_result(fn(item))
    except Exception as exc:  # noqa: BLE001 - any error: map retries the task, then records a TaskFailure
        future.set_exception(exc)
    finally:
        _INLINE_TASKS -= 1
    return future


class LocalExecutor(Executor):
    """``jobs`` processes on this machine (inline when ``jobs`` is 1 or there is one item).

    The processes live for the whole map, so a worker keeps what :func:`worker_cache` made.
    A worker that dies (killed, out of memory) breaks the pool: the tasks it had count one
    attempt, and a new pool runs the rest.
    """

    def __init__(self, *, jobs: int = 1) -> None:
        if jobs < 1:
            raise ConfigError(f"jobs must be at least 1, got {jobs}")
        self.jobs = jobs
        self._pool: ProcessPoolExecutor | None = None

    def _start(self, n_items: int) -> None:
        self.slots = min(self.jobs, n_items)
        if self.slots > 1 and self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.slots, initializer=_mark_worker_process)

    def submit(self, fn: Callable[[T], R], item: T) -> Future[R]:
        if self._pool is None:
            return _run_inline(fn, item)
        try:
            return self._pool.submit(fn, item)
        except BrokenProcessPool:
            log.warning("a worker process died; starting %d new ones", self.slots)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = ProcessPoolExecutor(max_workers=self.slots, initializer=_mark_worker_process)
            return self._pool.submit(fn, item)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class _Worker:
    """The body of a Ray actor: runs tasks in its own process, which keeps :func:`worker_cache`."""

    def __init__(self) -> None:
        _mark_worker_process()

    def run(self, fn: Callable[[T], R], item: T) -> R:
        return fn(item)


def _import_ray() -> Any:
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
        self._ray = _import_ray()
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
            self._actor_class = self._ray.remote(_Worker)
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


def open_executor(spec: str | ExecutorSpec = "local", *, jobs: int = 1) -> Executor:
    """The executor ``spec`` names (``local``, ``ray``, ``ray:auto``, ``ray:HOST:PORT``) with ``jobs`` workers.

    Raises:
        ConfigError: an unknown executor name.
        BackendError: ``ray`` without Ray installed (``pip install 'signscene[ray]'``).
    """
    spec = ExecutorSpec.parse(spec) if isinstance(spec, str) else spec
    if spec.kind is ExecutorKind.RAY:
        return RayExecutor(jobs=jobs, address=spec.address, gpus_per_worker=spec.gpus_per_worker)
    return LocalExecutor(jobs=jobs)


def ordered_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    jobs: int = 1,
    *,
    executor: str | ExecutorSpec | Executor = "local",
    retries: int = 1,
) -> Iterator[R | TaskFailure]:
    """``fn`` over ``items`` with ``jobs`` workers of ``executor``, in input order (see :meth:`Executor.map`).

    ``executor`` may be an open :class:`Executor`, whose workers (and what they cached) then
    serve several maps; it keeps its own number of workers and stays open.

    >>> list(ordered_map(abs, [-2, 1, -3]))
    [2, 1, 3]
    >>> [type(r).__name__ for r in ordered_map(int, ["1", "x"])]
    ['int', 'TaskFailure']
    """
    if isinstance(executor, Executor):
        yield from executor.map(fn, items, retries=retries)
        return
    with open_executor(executor, jobs=jobs) as ex:
        yield from ex.map(fn, items, retries=retries)
