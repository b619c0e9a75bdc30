"""Small statistics for benchmark reports: Wilson intervals and the exact McNemar test."""

from __future__ import annotations

import math

__all__ = ["wilson_interval", "mcnemar_exact"]


def wilson_interval(correct: int, total: int, *, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion (``(0, 1)`` when ``total`` is 0).

    >>> [round(v, 4) for v in wilson_interval(101, 114)]
    [0.8146, 0.9321]
    """
    if total <= 0:
        return (0.0, 1.0)
    p = correct / total
    denom = 1 + z * z / total
    centre = (p + z * z / (2 * total)) / denom
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pair counts.

    >>> round(mcnemar_exact(10, 2), 4)
    0.0386
    """
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)
