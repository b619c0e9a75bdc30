"""Executors: :class:`Executor` (ordering, retries, failures, shared), :class:`LocalExecutor`
(processes here), the ``--executor`` spec, :func:`open_executor` and :func:`ordered_map`.

:class:`~signscene.parallel.ray_executor.RayExecutor` (Ray actors) lives in its own module,
imported only when asked for.
"""

from __future__ import annotations

import enum
import logging
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from types import TracebackType
from typing import Self, TypeVar

from signscene.errors import ConfigError
from signscene.parallel.workers import inline_task, mark_worker_process

__all__ = [
    "Executor", "ExecutorKind", "ExecutorSpec", "LocalExecutor", "TaskFailure", "error_text", "open_executor", "ordered_map",
]

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")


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


def error_text(exc: BaseException) -> str:
    """``"TypeName: message"`` of an exception, as failure records show it."""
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
                    log.warning("task %d raised %s; retrying it (attempt %d of %d)", i, error_text(exc), attempts[i] + 1,
                                retries + 1)
                    pending.appendleft(i)
                else:
                    log.error("task %d raised %s on all %d attempts; recorded as failed", i, error_text(exc), attempts[i])
                    results[i] = TaskFailure(index=i, attempts=attempts[i], error=error_text(exc))
            while next_out in results:
                yield results.pop(next_out)
                next_out += 1


def _run_inline(fn: Callable[[T], R], item: T) -> Future[R]:
    future: Future[R] = Future()
    with inline_task():
        try:
            future.set_result(fn(item))
        except Exception as exc:  # noqa: BLE001 - any error: map retries the task, then records a TaskFailure
            future.set_exception(exc)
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
            self._pool = ProcessPoolExecutor(max_workers=self.slots, initializer=mark_worker_process)

    def submit(self, fn: Callable[[T], R], item: T) -> Future[R]:
        if self._pool is None:
            return _run_inline(fn, item)
        try:
            return self._pool.submit(fn, item)
        except BrokenProcessPool:
            log.warning("a worker process died; starting %d new ones", self.slots)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = ProcessPoolExecutor(max_workers=self.slots, initializer=mark_worker_process)
            return self._pool.submit(fn, item)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def open_executor(spec: str | ExecutorSpec = "local", *, jobs: int = 1) -> Executor:
    """The executor ``spec`` names (``local``, ``ray``, ``ray:auto``, ``ray:HOST:PORT``) with ``jobs`` workers.

    Raises:
        ConfigError: an unknown executor name.
        BackendError: ``ray`` without Ray installed (``pip install 'signscene[ray]'``).
    """
    spec = ExecutorSpec.parse(spec) if isinstance(spec, str) else spec
    if spec.kind is ExecutorKind.RAY:
        from signscene.parallel.ray_executor import RayExecutor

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
