"""``signscene.parallel.ordered_map``: the same results, in input order, for any number of jobs."""

from __future__ import annotations

import math

from signscene.parallel import ordered_map


def test_results_come_in_input_order_whatever_the_jobs():
    items = [7, 3, 12, 0, 5]
    expected = [5040, 6, 479001600, 1, 120]
    assert list(ordered_map(math.factorial, items)) == expected
    assert list(ordered_map(math.factorial, items, jobs=2)) == expected
    assert list(ordered_map(math.factorial, iter(items), jobs=2)) == expected  # any iterable
    assert list(ordered_map(math.factorial, [], jobs=2)) == []
