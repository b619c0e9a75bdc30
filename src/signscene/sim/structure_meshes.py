"""Triangles of escalators, stairs, travelators and lifts.

Built in each structure's floor frame: origin on the floor below the box centre, x along the
box (entry at ``-L/2``), y across, z up; see :mod:`signscene.sim.structures`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from signscene.geometry import se3, yaw_rotation
from signscene.instructions import StructureClass
from signscene.sim.meshbuilder import MeshBuilder
from signscene.sim.structures import profile
from signscene.sim.world import Structure

__all__ = ["StructureMaterials", "add_structure"]


@dataclass(frozen=True, slots=True, kw_only=True)
class StructureMaterials:
    """Material ids used for structures."""

    steps: int
    metal: int
    dark_metal: int
    glass: int
    rubber: int
    floor: int
    wall: int


class _Local:
    """Adds quads given in a structure's floor frame."""

    def __init__(self, builder: MeshBuilder, structure: Structure, instance: int) -> None:
        c = structure.box.centre
        self.world_from_local = se3(yaw_rotation(structure.box.yaw_rad), [c[0], c[1], 0.0])
        self.b = builder
        self.instance = instance

    def quad(self, pts: list[tuple[float, float, float]], material: int) -> None:
        local = np.asarray(pts, dtype=np.float64)
        world = local @ self.world_from_local[:3, :3].T + self.world_from_local[:3, 3]
        self.b.quad(world, material=material, instance=self.instance)

    def box(self, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float,
            material: int, top: int | None = None) -> None:
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
        frame = self.world_from_local @ se3(np.eye(3), centre)
        self.b.box(frame, (x1 - x0, y1 - y0, z1 - z0), material=material, instance=self.instance,
                   top_material=top)


def _segments(structure: Structure) -> list[tuple[float, float, float, float]]:
    """(x_start, z_start, x_end, z_end) of the walking surface: landing, incline, landing."""
    p = profile(structure)
    half = structure.box.size[0] / 2
    xa = -half + p.landing_m
    xb = xa + p.run_m
    return [(-half, 0.0, xa, 0.0), (xa, 0.0, xb, p.rise_m), (xb, p.rise_m, half, p.rise_m)]


def _side_panels(q: _Local, segs: list[tuple[float, float, float, float]], y: float,
                 lo: float, hi: float, material: int) -> None:
    """A panel along the profile at lateral ``y``, from profile+lo to profile+hi."""
    for xs, zs, xe, ze in segs:
        q.quad([(xs, y, zs + lo), (xe, y, ze + lo), (xe, y, ze + hi), (xs, y, zs + hi)], material)


def _balustrades(q: _Local, segs: list[tuple[float, float, float, float]], half_w: float,
                 m: StructureMaterials) -> None:
    for side in (-1.0, 1.0):
        y = side * (half_w - 0.06)
        _side_panels(q, segs, y, 0.0, 0.12, m.metal)
        _side_panels(q, segs, y, 0.12, 0.9, m.glass)
        _side_panels(q, segs, y, 0.9, 1.0, m.rubber)


def _cladding(q: _Local, segs: list[tuple[float, float, float, float]], half_w: float,
              m: StructureMaterials, rise: float) -> None:
    """Solid sides below an up-going structure, and its far end."""
    for y in (-half_w, half_w):
        for xs, zs, xe, ze in segs:
            if max(zs, ze) > 1e-6:
                q.quad([(xs, y, 0.0), (xe, y, 0.0), (xe, y, ze), (xs, y, zs)], m.metal)
    end = segs[-1][2]
    q.quad([(end, -half_w, 0.0), (end, half_w, 0.0), (end, half_w, rise), (end, -half_w, rise)], m.metal)


def _opening(q: _Local, structure: Structure, m: StructureMaterials, outdoor: bool) -> None:
    """Walls, bottom and a glass parapet around a down-going structure's floor opening."""
    p = profile(structure)
    half_l, half_w = structure.box.size[0] / 2, structure.box.size[1] / 2
    x0, x1 = -half_l + p.landing_m, half_l
    bottom = p.rise_m - 0.02
    ring = [(x0, -half_w), (x1, -half_w), (x1, half_w), (x0, half_w)]
    for (xa, ya), (xb, yb) in zip(ring, ring[1:] + ring[:1], strict=True):
        q.quad([(xa, ya, bottom), (xb, yb, bottom), (xb, yb, 0.0), (xa, ya, 0.0)], m.wall)
    q.quad([(x0, -half_w, bottom), (x1, -half_w, bottom), (x1, half_w, bottom),
            (x0, half_w, bottom)], m.floor)
    rail = 1.0 if not outdoor else 0.9
    for (xa, ya), (xb, yb) in zip(ring[:3], ring[1:4], strict=True):
        q.quad([(xa, ya, 0.0), (xb, yb, 0.0), (xb, yb, rail), (xa, ya, rail)], m.glass)


def _escalator(q: _Local, s: Structure, m: StructureMaterials) -> None:
    segs = _segments(s)
    half_w = s.box.size[1] / 2
    band = half_w - 0.15
    for xs, zs, xe, ze in segs:
        q.quad([(xs, -band, zs + 0.03), (xe, -band, ze + 0.03), (xe, band, ze + 0.03),
                (xs, band, zs + 0.03)], m.steps)
    _balustrades(q, segs, half_w, m)


def _stairs(q: _Local, s: Structure, m: StructureMaterials) -> None:
    p = profile(s)
    half_l = s.box.size[0] / 2
    half_w = s.box.size[1] / 2 - 0.08
    xa = -half_l + p.landing_m
    tread = p.run_m / p.steps
    riser = p.rise_m / p.steps
    q.quad([(-half_l, -half_w, 0.01), (xa, -half_w, 0.01), (xa, half_w, 0.01), (-half_l, half_w, 0.01)],
           m.floor)
    for i in range(p.steps):
        xs = xa + i * tread
        z_lo, z_hi = i * riser, (i + 1) * riser
        q.quad([(xs, -half_w, z_lo), (xs, half_w, z_lo), (xs, half_w, z_hi), (xs, -half_w, z_hi)], m.wall)
        q.quad([(xs, -half_w, z_hi), (xs + tread, -half_w, z_hi), (xs + tread, half_w, z_hi),
                (xs, half_w, z_hi)], m.steps)
    xb = xa + p.run_m
    q.quad([(xb, -half_w, p.rise_m), (half_l, -half_w, p.rise_m), (half_l, half_w, p.rise_m),
            (xb, half_w, p.rise_m)], m.floor)
    segs = _segments(s)
    for side in (-1.0, 1.0):
        y = side * (half_w + 0.04)
        _side_panels(q, segs, y, 0.0, 0.95, m.wall)
        _side_panels(q, segs, y, 0.95, 1.02, m.rubber)


def _travelator(q: _Local, s: Structure, m: StructureMaterials) -> None:
    half_l, half_w = s.box.size[0] / 2, s.box.size[1] / 2
    q.box(-half_l, half_l, -half_w, half_w, 0.0, 0.1, m.dark_metal, top=m.dark_metal)
    band = half_w - 0.15
    q.quad([(-half_l + 0.4, -band, 0.105), (half_l - 0.4, -band, 0.105), (half_l - 0.4, band, 0.105),
            (-half_l + 0.4, band, 0.105)], m.steps)
    segs = [(-half_l, 0.1, half_l, 0.1)]
    _balustrades(q, segs, half_w, m)


def _lift(q: _Local, s: Structure, m: StructureMaterials) -> None:
    half_l, half_w = s.box.size[0] / 2, s.box.size[1] / 2
    x = -half_l
    doors = 2 if s.box.size[1] > 2.5 else 1
    door_w = 1.1
    centres = [0.0] if doors == 1 else [-(door_w / 2 + 0.3), door_w / 2 + 0.3]
    q.quad([(x, half_w, 0.0), (x, -half_w, 0.0), (x, -half_w, 2.55), (x, half_w, 2.55)], m.metal)
    for yc in centres:
        q.quad([(x - 0.01, yc + door_w / 2 + 0.08, 0.0), (x - 0.01, yc - door_w / 2 - 0.08, 0.0),
                (x - 0.01, yc - door_w / 2 - 0.08, 2.25), (x - 0.01, yc + door_w / 2 + 0.08, 2.25)],
               m.dark_metal)
        for y0, y1 in ((yc + door_w / 2, yc + 0.008), (yc - 0.008, yc - door_w / 2)):
            q.quad([(x - 0.02, y0, 0.0), (x - 0.02, y1, 0.0), (x - 0.02, y1, 2.15), (x - 0.02, y0, 2.15)],
                   m.steps)
        q.quad([(x - 0.02, yc + 0.25, 2.32), (x - 0.02, yc - 0.25, 2.32), (x - 0.02, yc - 0.25, 2.47),
                (x - 0.02, yc + 0.25, 2.47)], m.rubber)
    yb = centres[-1] - door_w / 2 - 0.2
    q.quad([(x - 0.02, yb, 1.0), (x - 0.02, yb - 0.1, 1.0), (x - 0.02, yb - 0.1, 1.25),
            (x - 0.02, yb, 1.25)], m.rubber)


def add_structure(builder: MeshBuilder, structure: Structure, instance: int,
                  materials: StructureMaterials, *, outdoor: bool) -> None:
    """Add one structure's triangles (all with ``instance``)."""
    q = _Local(builder, structure, instance)
    kind = structure.structure_class
    if kind is StructureClass.LIFT:
        _lift(q, structure, materials)
        return
    if kind is StructureClass.TRAVELATOR:
        _travelator(q, structure, materials)
        return
    p = profile(structure)
    if kind is StructureClass.ESCALATOR:
        _escalator(q, structure, materials)
    else:
        _stairs(q, structure, materials)
    half_w = structure.box.size[1] / 2
    if p.rise_m > 0:
        _cladding(q, _segments(structure), half_w, materials, p.rise_m)
        if outdoor:
            half_l = structure.box.size[0] / 2
            q.box(half_l, half_l + 3.0, -half_w - 1.0, half_w + 1.0, 0.0, p.rise_m,
                  materials.wall, top=materials.floor)
    else:
        _opening(q, structure, materials, outdoor)
