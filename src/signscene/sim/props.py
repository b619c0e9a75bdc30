"""Clutter: pillars, benches, planters, bins, posters, kiosks; trees, lamps, buildings outdoors.

Props make scenes less trivially easy (occluders, text that is not a sign, edges that are not
paths) without changing the ground truth: they keep out of structure bays, out of the space
in front of every sign, and out of the hub, so the walkable topology stays the planned one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from signscene.sim.envs import EnvSpec, PropKind, Rgb, Topology
from signscene.sim.layout import Layout
from signscene.sim.world import Branch, OrientedBox, Prop, SignBoard, Structure

__all__ = ["POSTER_TEXTS", "place_props"]

POSTER_TEXTS = (
    "SALE", "NEW IN", "KOPI", "Wash Your Hands", "Welcome", "Free Wi-Fi", "50% OFF",
    "Stay Safe", "Open Daily", "Members Day", "Great Deals", "Keep Left",
)
"""Text on posters: readable words that are not destinations (distractors for OCR)."""

_SIZES: dict[PropKind, tuple[float, float, float]] = {
    PropKind.BENCH: (1.6, 0.5, 0.45),
    PropKind.PLANTER: (0.8, 0.8, 0.8),
    PropKind.BIN: (0.4, 0.4, 0.9),
    PropKind.KIOSK: (1.6, 1.0, 1.1),
    PropKind.LAMP: (0.25, 0.25, 4.5),
}


def _rgb(rng: np.random.Generator, base: Rgb, spread: float = 20.0) -> Rgb:
    c = np.clip(np.asarray(base) + rng.uniform(-spread, spread, 3), 0, 255).round().astype(int)
    return (int(c[0]), int(c[1]), int(c[2]))


_COLOURS: dict[PropKind, Rgb] = {
    PropKind.PILLAR: (214, 210, 200), PropKind.BENCH: (140, 100, 62), PropKind.PLANTER: (96, 96, 100),
    PropKind.BIN: (60, 64, 66), PropKind.KIOSK: (170, 60, 50), PropKind.POSTER: (200, 60, 60),
    PropKind.TREE: (70, 110, 50), PropKind.LAMP: (54, 56, 60), PropKind.BUILDING: (196, 190, 178),
}


class _Placer:
    """Collects props, rejecting any that overlaps the keep-out area or an earlier prop."""

    def __init__(self, hard: Polygon, hub: Polygon, allowed: Polygon | None) -> None:
        self.hard = hard
        self.keep_out = hard.union(hub.buffer(0.6))
        self.allowed = allowed
        self.props: list[Prop] = []
        self._taken: list[Polygon] = []

    def add(self, kind: PropKind, box: OrientedBox, rgb: Rgb, label: str = "", *,
            check_allowed: bool = True) -> bool:
        fp = box.footprint()
        if fp.intersects(self.keep_out) or any(fp.buffer(0.3).intersects(t) for t in self._taken):
            return False
        if check_allowed and self.allowed is not None and not self.allowed.contains(fp):
            return False
        self.props.append(Prop(id=len(self.props), kind=kind, box=box, rgb=rgb, label=label))
        self._taken.append(fp)
        return True


def _keep_out(layout: Layout, branches: Sequence[Branch], structures: Sequence[Structure],
              signs: Sequence[SignBoard], outdoor: bool) -> Polygon:
    """Where no prop may stand: structures and their entries, the space in front of every
    sign, and a lane along every branch (the hub is added by the caller)."""
    parts = []
    for s in structures:
        parts.append(s.box.footprint().buffer(0.8))
        parts.append(Point(s.entry_point[:2]).buffer(1.5))
    for sign in signs:
        c, n = sign.centre[:2], sign.face_normal[:2]
        t = np.array([-n[1], n[0]])
        half = sign.width_m / 2 + 0.6
        parts.append(Polygon([c + t * half, c - t * half, c - t * 2.0 + n * 4.5,
                              c + t * 2.0 + n * 4.5]).buffer(0.1))
    for br in branches:
        line = LineString(br.centreline_xy)
        parts.append(line.buffer(br.width_m / 2 + 0.2 if outdoor else 0.9))
    return unary_union(parts)


def _along_wall(rng: np.random.Generator, layout: Layout, depth: float, offset: float
                ) -> tuple[np.ndarray, float] | None:
    segs = layout.wall_segments
    lengths = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) if len(segs) else np.zeros(0)
    good = np.flatnonzero(lengths > 2.5)
    if len(good) == 0:
        return None
    k = int(rng.choice(good))
    a, b = segs[k]
    t = (b - a) / lengths[k]
    n = np.array([-t[1], t[0]])
    xy = a + t * lengths[k] * rng.uniform(0.2, 0.8) + n * (depth / 2 + offset)
    return xy, math.atan2(t[1], t[0])


def _indoor(p: _Placer, rng: np.random.Generator, spec: EnvSpec, layout: Layout, topology: Topology,
            ceiling: float, wall_rgb: Rgb) -> None:
    kinds = set(spec.props)
    if PropKind.PILLAR in kinds and topology is Topology.PLAZA:
        general = p.keep_out
        # Pillars may stand inside a plaza, but not near its edge (nor anywhere else kept clear).
        p.keep_out = p.hard.union(layout.hub.buffer(0.6).difference(layout.hub.buffer(-1.5)))
        for _ in range(int(rng.integers(2, 5)) * 4):
            r = layout.hub_radius_m * math.sqrt(rng.uniform(0.15, 0.8))
            a = rng.uniform(-math.pi, math.pi)
            box = OrientedBox(centre=(r * math.cos(a), r * math.sin(a), ceiling / 2),
                              size=(0.7, 0.7, ceiling), yaw_rad=float(rng.uniform(0, math.pi)))
            p.add(PropKind.PILLAR, box, _rgb(rng, wall_rgb, 12))
        p.keep_out = general
    for kind, n in ((PropKind.BENCH, 3), (PropKind.PLANTER, 3), (PropKind.BIN, 2), (PropKind.KIOSK, 1)):
        if kind not in kinds and kind is not PropKind.KIOSK:
            continue
        if kind is PropKind.KIOSK and topology is not Topology.PLAZA:
            continue
        for _ in range(int(rng.integers(0, n + 1)) * 3):
            size = _SIZES[kind]
            placed = _along_wall(rng, layout, size[1], 0.15)
            if placed is None:
                break
            xy, yaw = placed
            box = OrientedBox(centre=(float(xy[0]), float(xy[1]), size[2] / 2), size=size,
                              yaw_rad=yaw)
            p.add(kind, box, _rgb(rng, _COLOURS[kind]))
    if PropKind.POSTER in kinds:
        for _ in range(int(rng.integers(1, 5)) * 3):
            w, h = float(rng.uniform(0.7, 1.3)), float(rng.uniform(0.9, 1.5))
            placed = _along_wall(rng, layout, 0.02, 0.005)
            if placed is None:
                break
            xy, yaw = placed
            box = OrientedBox(centre=(float(xy[0]), float(xy[1]), float(rng.uniform(1.3, 1.7))),
                              size=(w, 0.02, h), yaw_rad=yaw)
            r, g, b = (int(c) for c in rng.integers(40, 230, 3))
            colour = (r, g, b)
            p.add(PropKind.POSTER, box, colour, str(rng.choice(POSTER_TEXTS)), check_allowed=False)


def _outdoor(p: _Placer, rng: np.random.Generator, spec: EnvSpec, layout: Layout,
             branches: Sequence[Branch]) -> None:
    paths = layout.region
    for _ in range(int(rng.integers(5, 12)) * 3):
        r, a = rng.uniform(3.0, 22.0), rng.uniform(-math.pi, math.pi)
        size = float(rng.uniform(2.0, 4.0))
        height = float(rng.uniform(4.0, 8.0))
        box = OrientedBox(centre=(r * math.cos(a), r * math.sin(a), height / 2),
                          size=(size, size, height), yaw_rad=float(rng.uniform(0, math.pi)))
        if box.footprint().distance(paths) > 0.8:
            p.add(PropKind.TREE, box, _rgb(rng, _COLOURS[PropKind.TREE]), check_allowed=False)
    for br in branches:
        line = LineString(br.centreline_xy)
        if line.length < 4.0 or rng.random() < 0.4:
            continue
        for kind in (PropKind.LAMP, PropKind.BENCH, PropKind.BIN):
            if rng.random() < 0.5:
                continue
            s = line.interpolate(float(rng.uniform(0.35, 0.9)), normalized=True)
            q = line.interpolate(min(line.length, line.project(s) + 0.1))
            t = np.array([q.x - s.x, q.y - s.y])
            t /= max(np.linalg.norm(t), 1e-9)
            n = np.array([-t[1], t[0]]) * rng.choice([-1.0, 1.0])
            size = _SIZES[kind]
            xy = np.array([s.x, s.y]) + n * (br.width_m / 2 + 0.3 + size[1] / 2)
            box = OrientedBox(centre=(float(xy[0]), float(xy[1]), size[2] / 2), size=size,
                              yaw_rad=math.atan2(t[1], t[0]))
            p.add(kind, box, _rgb(rng, _COLOURS[kind]), check_allowed=False)
    for _ in range(int(rng.integers(3, 7)) * 3):
        r, a = rng.uniform(30.0, 55.0), rng.uniform(-math.pi, math.pi)
        size = (float(rng.uniform(10, 30)), float(rng.uniform(8, 20)), float(rng.uniform(8, 25)))
        box = OrientedBox(centre=(r * math.cos(a), r * math.sin(a), size[2] / 2), size=size,
                          yaw_rad=float(a + math.pi / 2))
        if box.footprint().distance(paths) > 3.0:
            p.add(PropKind.BUILDING, box, _rgb(rng, _COLOURS[PropKind.BUILDING], 30),
                  check_allowed=False)


def place_props(layout: Layout, branches: Sequence[Branch], structures: Sequence[Structure],
                signs: Sequence[SignBoard], spec: EnvSpec, topology: Topology, *,
                ceiling_m: float, wall_rgb: Rgb, rng: np.random.Generator) -> list[Prop]:
    """Scatter props that leave the hub, structures, branches and sign views clear."""
    keep_out = _keep_out(layout, branches, structures, signs, spec.outdoor)
    placer = _Placer(keep_out, layout.hub, None if spec.outdoor else layout.region.buffer(-0.02))
    if spec.outdoor:
        _outdoor(placer, rng, spec, layout, branches)
    else:
        _indoor(placer, rng, spec, layout, topology, ceiling_m, wall_rgb)
    return placer.props
