"""Invented place names styled like real signage, for the standalone board painter.

Names are made up from small word lists and templates of our own (not copied from any
dataset): facilities, wings and towers, level and exit tags (``@L2``, ``B1/B2``,
``(EXIT C)``), ranges (``WARDS 12 TO 30``), lists with commas, and one to five words. They
are upper case; a board family sets them in its own case
(:func:`signscene.sim.board_families.apply_case`).

Example:
    >>> import numpy as np
    >>> name = random_place_name(np.random.default_rng(0))
    >>> name == name.upper() and 1 <= len(name.split()) <= 7
    True
"""

from __future__ import annotations

import numpy as np

__all__ = ["random_place_name", "random_header_name"]

_FACILITIES = (
    "PHARMACY", "CLINIC", "RADIOLOGY", "DAY SURGERY", "BLOOD TESTS", "SPECIALIST CENTRE",
    "FOOD HALL", "CAFE", "TOILETS", "NURSING ROOM", "TAXI STAND", "BUS BAY", "CARPARK",
    "LIFT LOBBY", "LIBRARY", "LECTURE HALL", "SPORTS HALL", "STUDENT SERVICES", "CONCOURSE",
    "TICKET OFFICE", "CUSTOMER SERVICE", "INFORMATION", "BAGGAGE CLAIM", "CHECK-IN",
    "TRANSFER DESK", "ARRIVAL HALL", "DEPARTURE HALL", "PRAYER ROOM", "ATM", "LOCKERS",
    "DROP-OFF POINT", "PICK-UP POINT", "BICYCLE PARKING", "VISITOR CENTRE", "ADMISSIONS",
    "OUTPATIENTS", "REHAB GYM", "EYE CENTRE", "DENTAL SUITE", "FIRST AID", "POST OFFICE",
    "SUPERMARKET", "CINEMA", "FOUNTAIN COURT", "AMPHITHEATRE", "LOADING BAY", "SHUTTLE BUS",
)
_PLACES = ("TOWER", "BLOCK", "WING", "ZONE", "HALL", "PIER", "TERMINAL", "COURT", "ANNEX",
           "BUILDING", "PAVILION", "PLAZA")
_QUALIFIERS = ("NORTH", "SOUTH", "EAST", "WEST", "MAIN", "UPPER", "LOWER", "CENTRAL", "OLD",
               "NEW", "INNER", "OUTER")
_NOUNS = ("GARDEN", "RIVER", "STATION", "MARKET", "HARBOUR", "HILL", "PARK", "LAKE", "BRIDGE",
          "CROSS", "FIELD", "GATE")
_PLURALS = ("WARDS", "GATES", "ROOMS", "PLATFORMS", "BAYS", "SUITES", "STALLS")
_LETTERS = "ABCDEFGHJK"


def _pick(rng: np.random.Generator, pool: tuple[str, ...] | str) -> str:
    return pool[int(rng.integers(len(pool)))]


def _two(rng: np.random.Generator, pool: tuple[str, ...]) -> str:
    first, second = rng.choice(len(pool), size=2, replace=False)
    return f"{pool[int(first)]} {pool[int(second)]}"


def _letter(rng: np.random.Generator) -> str:
    return _pick(rng, _LETTERS)


def random_place_name(rng: np.random.Generator, *, structure: bool = False) -> str:
    """A random destination name, upper case.

    Args:
        rng: The only source of randomness.
        structure: A name for a row with a structure pictogram (where the stairs, escalator
            or lift lead), such as ``"TO CARPARK B1/B2"`` or ``"LEVELS 3 TO 5"``.
    """
    if structure:
        kind = int(rng.integers(5))
        if kind == 0:
            return f"TO {_pick(rng, _FACILITIES)}"
        if kind == 1:
            low = int(rng.integers(1, 5))
            return f"LEVELS {low} TO {low + int(rng.integers(2, 6))}"
        if kind == 2:
            return f"TO CARPARK B{int(rng.integers(1, 3))}/B{int(rng.integers(3, 5))}"
        if kind == 3:
            return f"{_pick(rng, _FACILITIES)} @L{int(rng.integers(1, 9))}"
        return f"TO {_pick(rng, _QUALIFIERS)} {_pick(rng, _PLACES)}"
    kind = int(rng.integers(12))
    facility = _pick(rng, _FACILITIES)
    if kind == 0:
        return facility
    if kind == 1:
        return f"{_pick(rng, _PLACES)} {_letter(rng)}"
    if kind == 2:
        return f"{facility} {int(rng.integers(1, 10))}{_letter(rng)}"
    if kind == 3:
        return f"{facility} @L{int(rng.integers(1, 12))}"
    if kind == 4:
        return f"{facility} (EXIT {_letter(rng)})"
    if kind == 5:
        low = int(rng.integers(1, 40))
        return f"{_pick(rng, _PLURALS)} {low} TO {low + int(rng.integers(4, 30))}"
    if kind == 6:
        other = _pick(rng, _FACILITIES)
        return f"{facility}, {other}" if other != facility else facility
    if kind == 7:
        return f"{_two(rng, _NOUNS)} {_pick(rng, _PLACES)}"
    if kind == 8:
        return (f"{_pick(rng, _QUALIFIERS)} {_pick(rng, _PLACES)} {facility}"
                f" {_pick(rng, ('CENTRE', 'ENTRANCE', 'LOUNGE', 'OFFICE'))}")
    if kind == 9:
        return f"{facility} B{int(rng.integers(1, 3))}/B{int(rng.integers(3, 5))}"
    if kind == 10:
        return f"{_pick(rng, _PLACES)} {_letter(rng)} {facility}"
    return f"{_pick(rng, _NOUNS)} {_pick(rng, _PLACES)}"


def random_header_name(rng: np.random.Generator) -> str:
    """A random "you are here" line: a level, zone, building or station name, upper case."""
    kind = int(rng.integers(5))
    if kind == 0:
        return f"LEVEL {int(rng.integers(1, 12))}"
    if kind == 1:
        return f"{_pick(rng, _PLACES)} {_letter(rng)}, LEVEL {int(rng.integers(1, 9))}"
    if kind == 2:
        return f"BASEMENT {int(rng.integers(1, 4))}"
    if kind == 3:
        return f"{_two(rng, _NOUNS)} STATION"
    return f"{_pick(rng, _QUALIFIERS)} {_pick(rng, _PLACES)}"
