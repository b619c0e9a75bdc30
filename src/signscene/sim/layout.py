"""The floor plan of a junction: arms, hub, walls, structure bays.

A layout is planned relative to the arrival heading ``h`` (the direction the recording walks
into the junction) and then placed in the world with ``h`` drawn at random, so nothing is
axis-aligned. Each way out of the hub is an *arm*: a strip of floor (a corridor, a path in
grass, or a bay holding a structure) that starts at the hub and ends either open (the floor
goes on out of the local region) or closed by a wall (a structure bay).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon

from signscene.instructions import StructureClass
from signscene.sim.envs import EnvSpec, StructureOption, Topology
from signscene.sim.structures import bay_dimensions

__all__ = [
    "ArmPlan", "Arm", "Layout", "plan_arms", "build_layout", "level_rise_m", "LayoutRejected",
]

_DEG = math.pi / 180.0


class LayoutRejected(Exception):
    """A random draw gave an unusable layout; the generator retries with the next draw."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ArmPlan:
    """One planned arm, angles relative to the arrival heading (counter-clockwise +).

    Attributes:
        rel_angle_rad: Direction of the first leg, leaving the hub.
        width_m: Strip width.
        first_leg_m: From where the arm leaves the hub to the turn point (or to the exit
            without a turn).
        turn_rad: Signed turn at the end of the first leg, 0 for none.
        second_leg_m: Length after the turn.
        extension_m: Floor past the exit (open arms), 0 for closed ones.
        structures: Structures standing in this arm (a bay), side by side; empty for paths.
        is_arrival: The arm the recording arrives along.
    """

    rel_angle_rad: float
    width_m: float
    first_leg_m: float
    turn_rad: float = 0.0
    second_leg_m: float = 0.0
    extension_m: float = 12.0
    structures: tuple[StructureOption, ...] = ()
    is_arrival: bool = False


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Arm:
    """A placed arm, world frame.

    Attributes:
        plan: What it was planned as.
        direction: (2,) unit direction of the first leg.
        centreline: (K, 2) polyline from the hub centre to the local exit.
        strip: Its floor polygon (including the extension).
        start_m: Distance from the hub centre where the strip starts.
        cap: For closed arms the end segment ((2, 2) array), else ``None``.
        open_cap: For open arms the far end segment, else ``None``.
    """

    plan: ArmPlan
    direction: np.ndarray
    centreline: np.ndarray
    strip: Polygon
    start_m: float
    cap: np.ndarray | None
    open_cap: np.ndarray | None

    @property
    def exit_xy(self) -> np.ndarray:
        """(2,) the local exit (end of the centreline)."""
        return self.centreline[-1]

    @property
    def turn_xy(self) -> np.ndarray | None:
        """(2,) the corner of an L-shaped arm, else ``None``."""
        return self.centreline[-2] if self.plan.turn_rad != 0.0 else None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Layout:
    """A placed floor plan.

    Attributes:
        heading_rad: Arrival heading, world yaw.
        hub: Hub polygon around the origin.
        hub_radius_m: Distance from the origin where arms leave the hub.
        arms: Arms; ``arms[0]`` is the arrival.
        region: Union of hub and strips (floor area including structure footprints).
        wall_segments: (N, 2, 2) wall segments, walkable on the left of start -> end.
    """

    heading_rad: float
    hub: Polygon
    hub_radius_m: float
    arms: tuple[Arm, ...]
    region: Polygon
    wall_segments: np.ndarray


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _jitter(rng: np.random.Generator, lo_deg: float, hi_deg: float) -> float:
    """A random magnitude in [lo, hi] degrees with a random sign, radians."""
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo_deg, hi_deg) * _DEG)


def _path(rng: np.random.Generator, spec: EnvSpec, angle: float, *, turn: float = 0.0,
          width: float | None = None) -> ArmPlan:
    w = float(rng.uniform(*spec.path_width_m)) if width is None else width
    if turn != 0.0:
        return ArmPlan(rel_angle_rad=angle, width_m=w, first_leg_m=float(rng.uniform(5.0, 7.0)),
                       turn_rad=turn, second_leg_m=float(rng.uniform(5.0, 8.0)))
    return ArmPlan(rel_angle_rad=angle, width_m=w, first_leg_m=float(rng.uniform(7.0, 10.0)))


def _compound_turn(rng: np.random.Generator, towards_left: bool) -> float:
    magnitude = 90 * _DEG + _jitter(rng, 5, 15)
    return float(magnitude if towards_left else -magnitude)


def _path_arms(spec: EnvSpec, topology: Topology, rng: np.random.Generator,
               n_bays: int, spread: float = 0.0) -> list[ArmPlan]:
    """Path arms for a topology (without the arrival arm), leaving room for ``n_bays`` bays.

    ``spread`` in [0, 1] widens the angle jitter so that arms may come closer together (0: the
    easy layouts; the draws are the same in number and order whatever it is).
    """
    p = lambda angle, **kw: _path(rng, spec, angle, **kw)  # noqa: E731
    if topology is Topology.T:
        left = 90 * _DEG + _jitter(rng, 8, 28 + 20 * spread)
        right = -90 * _DEG + _jitter(rng, 8, 28 + 20 * spread)
        arms = [p(left), p(right)]
        if rng.random() < 0.4:
            k = int(rng.integers(2))
            # left-then-forward turns right onto "forward"; right-then-forward turns left.
            arms[k] = p(arms[k].rel_angle_rad, turn=_compound_turn(rng, towards_left=k == 1))
        return arms
    if topology is Topology.Y:
        return [p(rng.uniform(28 - 14 * spread, 55) * _DEG), p(-rng.uniform(28 - 14 * spread, 55) * _DEG)]
    if topology is Topology.X:
        forward = _jitter(rng, 3, 15 + 20 * spread)
        arms = [p(90 * _DEG + _jitter(rng, 5, 25)), p(-90 * _DEG + _jitter(rng, 5, 25))]
        if rng.random() < 0.4:
            arms.append(p(forward, turn=_compound_turn(rng, towards_left=bool(rng.random() < 0.5))))
        else:
            arms.append(p(forward))
        return arms
    if topology is Topology.BEND:
        side = float(rng.choice([-1.0, 1.0]))
        main = p(side * rng.uniform(30, 52) * _DEG)
        return [main, p(-side * (90 * _DEG + _jitter(rng, 8, 25)))]
    # Plaza: 3-5 exits near the eight arrow directions, never straight back.
    base = np.array([-135, -90, -45, 0, 45, 90, 135], dtype=np.float64)
    count = max(2, int(rng.integers(3, 6)) - n_bays)
    chosen = np.sort(rng.choice(base, size=count, replace=False))
    return [p(a * _DEG + _jitter(rng, 4, 10 + 10 * spread)) for a in chosen]


def _structure_bay(rng: np.random.Generator, spec: EnvSpec, angle: float,
                   options: tuple[StructureOption, ...], ceiling_m: float) -> ArmPlan:
    """An arm holding one structure (or an up/down escalator pair side by side)."""
    width, length, extension = bay_dimensions(options, rise_m=level_rise_m(spec, ceiling_m),
                                              rng=rng)
    return ArmPlan(rel_angle_rad=angle, width_m=width, first_leg_m=length,
                   extension_m=extension, structures=options)


def level_rise_m(spec: EnvSpec, ceiling_m: float) -> float:
    """Height between this level and the next: ceiling plus slab indoors, a terrace outdoors."""
    return 2.6 if spec.outdoor else ceiling_m + 0.4


def _choose_structures(spec: EnvSpec, rng: np.random.Generator) -> list[tuple[StructureOption, ...]]:
    """Which structures the world has, grouped by bay."""
    if not spec.structures or rng.random() >= spec.structure_probability:
        return []
    count = int(rng.integers(1, spec.max_structures + 1))
    weights = np.array([o.weight for o in spec.structures])
    picks = rng.choice(len(spec.structures), size=min(count, len(spec.structures)),
                       replace=False, p=weights / weights.sum())
    options = [spec.structures[int(i)] for i in sorted(picks)]
    escalators = [o for o in options if o.structure is StructureClass.ESCALATOR]
    if len(escalators) == 2 and rng.random() < 0.6:
        rest = [(o,) for o in options if o.structure is not StructureClass.ESCALATOR]
        return [tuple(escalators), *rest]
    return [(o,) for o in options]


def _close_pair(arms: list[ArmPlan], rng: np.random.Generator, gap_deg: tuple[float, float]) -> list[ArmPlan]:
    """The arms with one path arm (not the arrival) turned to ``gap_deg`` (drawn uniformly) from
    its nearest neighbour, away from the others: a narrow fork, as real junctions have."""
    k = 1 + int(rng.integers(len(arms) - 1))
    gap = float(rng.uniform(*gap_deg)) * _DEG
    angle = arms[k].rel_angle_rad
    offsets = [(a.rel_angle_rad - angle + math.pi) % (2 * math.pi) - math.pi for a in arms]
    j = min((i for i in range(len(arms)) if i != k), key=lambda i: (abs(offsets[i]), i))
    side = -1.0 if offsets[j] > 0 else 1.0  # stay on this arm's side of its neighbour
    out = list(arms)
    out[k] = dataclasses.replace(arms[k], rel_angle_rad=arms[j].rel_angle_rad + side * gap)
    return out


def plan_arms(spec: EnvSpec, topology: Topology, rng: np.random.Generator, *,
              ceiling_m: float, spread: float = 0.0, close_pair_probability: float = 0.0,
              close_pair_deg: tuple[float, float] = (30.0, 36.0)) -> list[ArmPlan]:
    """Plan the arms of a junction: arrival first, then paths, then structure bays.

    ``spread`` lets arms come closer together (see :func:`_path_arms`). With probability
    ``close_pair_probability`` one path arm is turned to ``close_pair_deg`` from its nearest
    neighbour (:func:`_close_pair`); at 0 nothing is drawn for it.

    Raises:
        LayoutRejected: no free direction for a structure bay.
    """
    arrival_turn = _jitter(rng, 18, 35) if rng.random() < 0.3 else 0.0
    arrival = ArmPlan(rel_angle_rad=math.pi, width_m=float(rng.uniform(*spec.path_width_m)),
                      first_leg_m=float(rng.uniform(8.0, 11.0)) if arrival_turn == 0.0
                      else float(rng.uniform(6.0, 8.0)),
                      turn_rad=arrival_turn, second_leg_m=6.0 if arrival_turn else 0.0,
                      is_arrival=True)
    bays = _choose_structures(spec, rng)
    arms = [arrival, *_path_arms(spec, topology, rng, len(bays), spread)]
    if close_pair_probability > 0 and rng.random() < close_pair_probability:
        arms = _close_pair(arms, rng, close_pair_deg)
    for options in bays:
        taken = np.array([a.rel_angle_rad for a in arms])
        for _ in range(40):
            angle = float(rng.uniform(-150, 150) * _DEG)
            gaps = np.abs((taken - angle + math.pi) % (2 * math.pi) - math.pi)
            if gaps.min() > 40 * _DEG:
                arms.append(_structure_bay(rng, spec, angle, options, ceiling_m))
                break
        else:
            raise LayoutRejected("no free direction for a structure bay")
    return arms


def _hub_radius(plans: list[ArmPlan], heading: float) -> float:
    angles = np.array([heading + a.rel_angle_rad for a in plans])
    order = np.argsort(angles % (2 * math.pi))
    radius = max(a.width_m for a in plans) * 0.5
    for i, j in zip(order, np.roll(order, -1), strict=True):
        gap = (angles[j] - angles[i]) % (2 * math.pi)
        half_w = max(plans[i].width_m, plans[j].width_m) / 2.0
        radius = max(radius, 1.05 * half_w / math.tan(min(gap, math.pi - 1e-3) / 2.0))
    return radius


def _strip(points: np.ndarray, width: float) -> Polygon:
    return LineString(points).buffer(width / 2.0, cap_style="flat", join_style="mitre",
                                     mitre_limit=4.0)


def _place_arm(plan: ArmPlan, heading: float, start_m: float) -> Arm:
    u = _unit(heading + plan.rel_angle_rad)
    turn_xy = u * (start_m + plan.first_leg_m)
    if plan.turn_rad != 0.0:
        v = _unit(heading + plan.rel_angle_rad + plan.turn_rad)
        end = turn_xy + v * plan.second_leg_m
        centreline = np.stack([np.zeros(2), turn_xy, end])
        far_dir = v
    else:
        end = turn_xy
        centreline = np.stack([np.zeros(2), end])
        far_dir = u
    far = end + far_dir * plan.extension_m
    pts = [u * start_m, *centreline[1:-1], far] if plan.extension_m > 0 else \
        [u * start_m, *centreline[1:]]
    strip = _strip(np.asarray(pts), plan.width_m)
    normal = np.array([-far_dir[1], far_dir[0]]) * plan.width_m / 2.0
    end_segment = np.stack([far - normal, far + normal])
    closed = plan.extension_m <= 0
    return Arm(plan=plan, direction=u, centreline=centreline, strip=strip, start_m=start_m,
               cap=end_segment if closed else None, open_cap=None if closed else end_segment)


def _plaza_hub(rng: np.random.Generator, radius: float) -> Polygon:
    n = int(rng.integers(8, 13))
    angles = (np.arange(n) + rng.uniform(-0.25, 0.25, size=n)) * (2 * math.pi / n)
    radii = radius * rng.uniform(0.9, 1.1, size=n)
    ring = np.stack([np.cos(angles) * radii, np.sin(angles) * radii], axis=1)
    return MultiPoint(ring).convex_hull


def _wall_segments(region: Polygon, open_caps: list[np.ndarray]) -> np.ndarray:
    """Boundary edges of the region, minus the open ends of corridors."""
    segments = []
    rings = [region.exterior, *region.interiors]
    caps = [LineString(c).buffer(0.02) for c in open_caps]
    for ring in rings:
        xy = np.asarray(ring.coords)
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            if np.linalg.norm(b - a) < 1e-3:
                continue
            mid = Point((a + b) / 2.0)
            if any(cap.contains(mid) for cap in caps):
                continue
            segments.append((a, b))
    return np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)


def build_layout(plans: list[ArmPlan], topology: Topology, heading_rad: float,
                 rng: np.random.Generator) -> Layout:
    """Place planned arms in the world and derive the hub, region and walls.

    Raises:
        LayoutRejected: two arms overlap outside the hub.
    """
    if topology is Topology.PLAZA:
        hub_radius = float(rng.uniform(6.0, 9.0))
        hub = _plaza_hub(rng, hub_radius)
        starts = [hub_radius * 0.8] * len(plans)
    else:
        hub_radius = _hub_radius(plans, heading_rad)
        # Start strips a little inside the hub so they overlap it (no slivers in the union).
        starts = [hub_radius - 0.2] * len(plans)
    arms = [_place_arm(p, heading_rad, s) for p, s in zip(plans, starts, strict=True)]
    if topology is not Topology.PLAZA:
        corners = []
        for arm in arms:
            n = np.array([-arm.direction[1], arm.direction[0]]) * arm.plan.width_m / 2.0
            corners += [arm.direction * hub_radius + n, arm.direction * hub_radius - n]
        hub = MultiPoint(np.asarray(corners)).convex_hull
    grown_hub = hub.buffer(0.05)
    for i in range(len(arms)):
        for j in range(i + 1, len(arms)):
            overlap = arms[i].strip.intersection(arms[j].strip).difference(grown_hub)
            if overlap.area > 0.01:
                raise LayoutRejected(f"arms {i} and {j} overlap outside the hub")
    region = shapely.union_all([hub, *[a.strip for a in arms]])
    region = shapely.simplify(region, 0.005)
    if not isinstance(region, Polygon) or not region.is_valid:
        raise LayoutRejected("floor region is not one valid polygon")
    region = shapely.geometry.polygon.orient(region, 1.0)
    walls = _wall_segments(region, [a.open_cap for a in arms if a.open_cap is not None])
    return Layout(heading_rad=heading_rad, hub=hub, hub_radius_m=hub_radius, arms=tuple(arms),
                  region=region, wall_segments=walls)
