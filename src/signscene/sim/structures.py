"""Navigational structures: their dimensions, placement in a bay, and floor openings.

Every structure stands in a *bay*, an arm of the junction (see :mod:`signscene.sim.layout`).
Its box's x axis points from where one steps on to where it leads; local x runs from
``-L/2`` (entry) to ``+L/2``. Escalators and stairs have a landing at each end and an
inclined run between; the level they lead to is ``far_point`` (its z is the rise, signed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from signscene.instructions import StructureClass
from signscene.sim.envs import StructureOption
from signscene.sim.world import OrientedBox, Structure, Vec3

__all__ = [
    "LANDING_M",
    "ESCALATOR_WIDTH_M",
    "BALUSTRADE_M",
    "STEP_TREAD_M",
    "Profile",
    "bay_dimensions",
    "place_bay",
    "profile",
    "floor_opening",
    "ceiling_opening",
    "footprint",
]

LANDING_M = 1.2
"""Flat landing at each end of an escalator or stairs, metres."""
ESCALATOR_WIDTH_M = 1.6
"""Escalator width including balustrades, metres."""
BALUSTRADE_M = 1.0
"""Balustrade height above the band or steps, metres."""
STEP_TREAD_M = 0.3
"""Stair tread depth, metres."""
_STEP_RISER_M = 0.17
_ESCALATOR_SLOPE_RAD = math.radians(30.0)
_GAP_BEFORE_M = 1.5
_END_MARGIN_M = 1.3
_TRAVELATOR_WIDTH_M = 1.5
_LIFT_DOOR_M = 1.1
_LIFT_DEPTH_M = 2.0
_LIFT_HEIGHT_M = 2.6


@dataclass(frozen=True, slots=True, kw_only=True)
class Profile:
    """The along-axis shape of an escalator, stairs or travelator.

    Attributes:
        landing_m: Flat length at each end (0 for lifts).
        run_m: Horizontal length of the inclined part (travelator: its whole band).
        rise_m: Signed height change, metres (0 for travelators and lifts).
        steps: Number of steps (stairs only, else 0).
    """

    landing_m: float
    run_m: float
    rise_m: float
    steps: int = 0


def _run(kind: StructureClass, rise: float) -> tuple[float, int]:
    if kind is StructureClass.ESCALATOR:
        return rise / math.tan(_ESCALATOR_SLOPE_RAD), 0
    steps = max(3, round(rise / _STEP_RISER_M))
    return steps * STEP_TREAD_M, steps


def bay_dimensions(options: tuple[StructureOption, ...], *, rise_m: float,
                   rng: np.random.Generator) -> tuple[float, float, float]:
    """(bay width, bay length from the hub edge, open extension) for a bay's structures."""
    kind = options[0].structure
    if kind is StructureClass.LIFT:
        return float(rng.uniform(2.8, 3.6)), float(rng.uniform(3.0, 4.0)), 0.0
    if kind is StructureClass.TRAVELATOR:
        return float(rng.uniform(3.2, 4.0)), float(rng.uniform(15.0, 18.0)), 8.0
    run, _ = _run(kind, rise_m)
    width = (ESCALATOR_WIDTH_M * len(options) + 0.2 * (len(options) - 1)
             if kind is StructureClass.ESCALATOR else float(rng.uniform(1.6, 2.4)))
    length = _GAP_BEFORE_M + 2 * LANDING_M + run + _END_MARGIN_M
    return width + 1.2, length, 0.0


def _v3(xy: np.ndarray, z: float) -> Vec3:
    return (float(xy[0]), float(xy[1]), float(z))


def place_bay(options: tuple[StructureOption, ...], *, first_id: int, branch_ids: list[int],
              direction: np.ndarray, start_xy: np.ndarray, bay_width_m: float,
              bay_length_m: float, rise_m: float, ceiling_m: float) -> list[Structure]:
    """The structures standing in one bay.

    Args:
        options: What stands there (two for an escalator pair).
        first_id: Id of the first structure.
        branch_ids: The branch id of each structure.
        direction: (2,) unit bay direction, away from the hub.
        start_xy: (2,) where the bay leaves the hub.
        bay_width_m: Bay width.
        bay_length_m: Bay length from ``start_xy``.
        rise_m: Level height difference (positive).
        ceiling_m: Ceiling height (a lift's other levels are above it).
    """
    u = np.asarray(direction, dtype=np.float64)
    n = np.array([-u[1], u[0]])
    yaw = math.atan2(u[1], u[0])
    kind = options[0].structure
    out: list[Structure] = []
    if kind is StructureClass.LIFT:
        end = start_xy + u * bay_length_m
        doors = 2 if bay_width_m >= 3.2 else 1
        width = doors * _LIFT_DOOR_M + (doors - 1) * 0.6 + 0.5
        centre = end + u * (_LIFT_DEPTH_M / 2.0 - 0.05)
        box = OrientedBox(centre=_v3(centre, _LIFT_HEIGHT_M / 2.0),
                          size=(_LIFT_DEPTH_M, width, _LIFT_HEIGHT_M), yaw_rad=yaw)
        return [Structure(id=first_id, structure_class=kind, level_change=0, box=box,
                          branch_id=branch_ids[0], entry_point=_v3(end - u * 0.8, 0.0),
                          far_point=_v3(centre, ceiling_m + 0.4))]
    if kind is StructureClass.TRAVELATOR:
        length = bay_length_m - 4.0
        lateral = (bay_width_m - _TRAVELATOR_WIDTH_M) / 2.0 - 0.15
        centre = start_xy + u * (1.5 + length / 2.0) + n * lateral
        box = OrientedBox(centre=_v3(centre, 0.55), size=(length, _TRAVELATOR_WIDTH_M, 1.1),
                          yaw_rad=yaw)
        entry = centre - u * (length / 2.0 + 0.6)
        return [Structure(id=first_id, structure_class=kind, level_change=0, box=box,
                          branch_id=branch_ids[0], entry_point=_v3(entry, 0.0),
                          far_point=_v3(centre + u * length / 2.0, 0.0))]
    run, _ = _run(kind, rise_m)
    length = 2 * LANDING_M + run
    width = ESCALATOR_WIDTH_M if kind is StructureClass.ESCALATOR else bay_width_m - 1.2
    offsets = [0.0] if len(options) == 1 else [-(width + 0.2) / 2.0, (width + 0.2) / 2.0]
    for k, (option, offset) in enumerate(zip(options, offsets, strict=True)):
        sign = 1.0 if option.level_change > 0 else -1.0
        centre = start_xy + u * (_GAP_BEFORE_M + length / 2.0) + n * offset
        z_lo = min(0.0, sign * rise_m)
        height = rise_m + BALUSTRADE_M
        box = OrientedBox(centre=_v3(centre, z_lo + height / 2.0), size=(length, width, height),
                          yaw_rad=yaw)
        entry = centre - u * (length / 2.0 + 0.5)
        far = centre + u * (length / 2.0 - LANDING_M / 2.0)
        out.append(Structure(id=first_id + k, structure_class=kind,
                             level_change=int(sign), box=box, branch_id=branch_ids[k],
                             entry_point=_v3(entry, 0.0), far_point=_v3(far, sign * rise_m)))
    return out


def profile(structure: Structure) -> Profile:
    """The along-axis shape of a structure, recovered from its stored box and far point."""
    kind = structure.structure_class
    if kind is StructureClass.LIFT:
        return Profile(landing_m=0.0, run_m=0.0, rise_m=0.0)
    if kind is StructureClass.TRAVELATOR:
        return Profile(landing_m=0.0, run_m=structure.box.size[0], rise_m=0.0)
    rise = structure.far_point[2]
    run, steps = _run(kind, abs(rise))
    return Profile(landing_m=LANDING_M, run_m=run, rise_m=rise, steps=steps)


def _local_rect(structure: Structure, x0: float, x1: float, grow_m: float = 0.0) -> Polygon:
    """Footprint of local x in [x0, x1] (full width), world xy."""
    box = structure.box
    u = box.axis_x
    n = np.array([-u[1], u[0]])
    c = np.asarray(box.centre[:2])
    half_w = box.size[1] / 2.0 + grow_m
    pts = [c + u * x0 - n * half_w, c + u * x1 - n * half_w, c + u * x1 + n * half_w,
           c + u * x0 + n * half_w]
    return Polygon(pts)


def footprint(structure: Structure) -> Polygon | None:
    """Floor area a structure takes from the walkable area (``None`` for lifts)."""
    if structure.structure_class is StructureClass.LIFT:
        return None
    half = structure.box.size[0] / 2.0
    return _local_rect(structure, -half, half)


def floor_opening(structure: Structure) -> Polygon | None:
    """The hole in the floor a down-going structure descends through, else ``None``."""
    p = profile(structure)
    if p.rise_m >= 0:
        return None
    half = structure.box.size[0] / 2.0
    return _local_rect(structure, -half + p.landing_m, half)


def ceiling_opening(structure: Structure, ceiling_m: float) -> Polygon | None:
    """The hole in the ceiling an up-going structure climbs through, else ``None``."""
    p = profile(structure)
    if p.rise_m <= 0:
        return None
    half = structure.box.size[0] / 2.0
    # Open the ceiling where the head room above the incline drops below 2.3 m.
    start = -half + p.landing_m + max(0.0, ceiling_m - 2.3) / p.rise_m * p.run_m
    return _local_rect(structure, start, half, grow_m=0.05)
