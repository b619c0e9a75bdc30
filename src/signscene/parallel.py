"""Running independent work items in processes, results in input order.

The benchmark, the simulator's dataset writer and the navigation benchmark all do the same:
``jobs`` processes when more than one is asked for and there is more than one item, else in
this process; results come back in the order of the items (so outputs do not depend on
``jobs``), each as soon as it and those before it are done.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

__all__ = ["ordered_map"]

T = TypeVar("T")
R = TypeVar("R")


def ordered_map(fn: Callable[[T], R], items: Iterable[T], jobs: int = 1) -> Iterator[R]:
    """``fn`` over ``items`` in ``jobs`` processes (``fn`` and items must pickle), in order.

    >>> list(ordered_map(abs, [-2, 1, -3]))
    [2, 1, 3]
    """
    work = list(items)
    if jobs > 1 and len(work) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            yield from pool.map(fn, work)
    else:
        for item in work:
            yield fn(item)
