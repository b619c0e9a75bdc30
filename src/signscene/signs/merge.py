"""Temporal merge: one set of cues from the parses of several views of the same sign.

As in the paper (section 3.3), each referenced location keeps its most frequently predicted
instruction. Locations are unified across views by fuzzy matching of their keys (upper
case, no spaces; normalised Levenshtein ratio at least ``min_similarity``, or a single
edit in a key of five or more characters: one misread letter), never joining
two locations read in the same view, nor two whose numbers differ ("Platform 1" /
"Platform 2") or whose short last words differ ("Exit B" / "Exit C"). Ties, in the
instruction vote and in the spelling kept, go to the better-ranked view.

Example:
    >>> a = ParseResult(cues=(Cue(location="Exit B", instruction="left"),))
    >>> b = ParseResult(cues=(Cue(location="EXIT B", instruction="forward-left"),))
    >>> c = ParseResult(cues=(Cue(location="Exlt B", instruction="forward-left"),))
    >>> merge_parses([a, b, c])
    (Cue(location='Exit B', instruction=<Instruction.FORWARD_LEFT: 'forward-left'>),)
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from rapidfuzz import fuzz
from rapidfuzz.distance import Levenshtein

from signscene.errors import ConfigError
from signscene.instructions import Instruction
from signscene.signs.base import ParseResult
from signscene.signs.text import location_key
from signscene.types import Cue

__all__ = ["merge_parses"]

_DIGITS = re.compile(r"\d+")
_T = TypeVar("_T")


@dataclass(slots=True)
class _Cluster:
    keys: list[str] = field(default_factory=list)
    spellings: list[tuple[str, int]] = field(default_factory=list)
    votes: dict[int, Instruction] = field(default_factory=dict)
    first: tuple[int, int] = (0, 0)


def _similarity(a: str, b: str) -> float:
    """Normalised Levenshtein ratio of two keys; one edit in a key of 5+ characters counts as 0.9."""
    ratio = float(fuzz.ratio(a, b)) / 100.0
    if min(len(a), len(b)) >= 5 and Levenshtein.distance(a, b) <= 1:
        return max(ratio, 0.9)
    return ratio


def _compatible(a: str, b: str) -> bool:
    if _DIGITS.findall(location_key(a)) != _DIGITS.findall(location_key(b)):
        return False
    wa, wb = a.split(), b.split()
    if wa and wb and len(wa[-1]) <= 2 and len(wb[-1]) <= 2 and wa[-1].upper() != wb[-1].upper():
        return False
    return True


def merge_parses(
    parses: Sequence[ParseResult],
    ranks: Sequence[float] | None = None,
    *,
    min_similarity: float = 0.85,
    min_votes: int = 1,
) -> tuple[Cue, ...]:
    """Merge per-view parses of one sign into its cues.

    Args:
        parses: One parse per view.
        ranks: One number per parse, smaller is better (e.g. ``-rank_score``, or the view's
            position in a best-first list); None: the order of ``parses``.
        min_similarity: Lowest key similarity (in [0, 1]) for two readings to be one place.
        min_votes: Drop places read in fewer views than this (1 keeps every place).

    Returns:
        Merged cues, ordered as first read in the best-ranked views.

    Raises:
        ConfigError: ``ranks`` has another length than ``parses``, or an option is out of range.
    """
    if ranks is not None and len(ranks) != len(parses):
        raise ConfigError(f"got {len(ranks)} ranks for {len(parses)} parses")
    if not 0.0 <= min_similarity <= 1.0 or min_votes < 1:
        raise ConfigError("min_similarity must be in [0, 1] and min_votes at least 1")
    order = sorted(range(len(parses)), key=lambda i: (ranks[i] if ranks is not None else i, i))
    clusters: list[_Cluster] = []
    for position, view in enumerate(order):
        for index, cue in enumerate(parses[view].cues):
            key = location_key(cue.location)
            best, best_sim = None, min_similarity
            for cluster in clusters:
                if position in cluster.votes:
                    continue
                sim = max(_similarity(key, k) for k in cluster.keys)
                if sim >= best_sim and all(_compatible(cue.location, s) for s, _ in cluster.spellings):
                    best, best_sim = cluster, sim
            if best is None:
                best = _Cluster(first=(position, index))
                clusters.append(best)
            best.keys.append(key)
            best.spellings.append((cue.location, position))
            best.votes[position] = cue.instruction
    out = []
    for cluster in sorted(clusters, key=lambda c: c.first):
        if len(cluster.votes) < min_votes:
            continue
        votes = [(instruction, position) for position, instruction in cluster.votes.items()]
        out.append(Cue(location=_most_common(cluster.spellings), instruction=_most_common(votes)))
    return tuple(out)


def _most_common(items: list[tuple[_T, int]]) -> _T:
    """The most frequent value; ties go to the value seen at the lowest position."""
    counts: dict[_T, list[int]] = {}
    for value, position in items:
        counts.setdefault(value, []).append(position)
    return min(counts, key=lambda v: (-len(counts[v]), min(counts[v])))
