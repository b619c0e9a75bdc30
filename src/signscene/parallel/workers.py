"""Where an executor's task runs, and what a worker keeps between tasks (:func:`worker_cache`).

A worker is one process that lives for a whole map (a local pool process or a Ray actor), so
what is slow to make (models) is made once per worker, not once per item. Tasks run inline
(in this process) count as tasks too, and keep what they made for this process's next tasks.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

__all__ = ["in_task", "in_worker_process", "inline_task", "mark_worker_process", "worker_cache"]

T = TypeVar("T")

_WORKER_CACHE: dict[Hashable, Any] = {}
_IN_WORKER_PROCESS = False
_INLINE_TASKS = 0


def mark_worker_process() -> None:
    """Mark this process as a worker of a multi-process executor (a pool's initializer, a Ray actor's constructor)."""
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


@contextmanager
def inline_task() -> Iterator[None]:
    """While an executor's task runs in this process (not in a worker): :func:`in_task` is True."""
    global _INLINE_TASKS
    _INLINE_TASKS += 1
    try:
        yield
    finally:
        _INLINE_TASKS -= 1
