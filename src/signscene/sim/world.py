"""A simulated world's ground truth: plain frozen dataclasses, JSON round trip.

World frame: right-handed, z up, metres; the floor (or outdoor ground) is ``z = 0``. The
junction's hub is at the origin. Nothing here is random: :func:`signscene.sim.generate`
builds a :class:`World` from a seed, and :meth:`World.to_json_dict` /
:meth:`World.from_json_dict` round-trip it exactly (floats are written with ``repr``
precision), so the renderer can be rebuilt from the JSON alone.

Sign frame (README, "Conventions"): origin at the board centre, +x horizontal from the reader
into the face, +z up, +y = z x x (the reader's left); ``SignBoard.world_from_sign`` maps
sign-frame points to the world.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np
from shapely.geometry import Polygon, mapping, shape

from signscene.errors import DataError
from signscene.instructions import Instruction, StructureClass, as_instruction
from signscene.sim.envs import EnvType, Look, Mount, SymbolLayout, Topology
from signscene.sim.objects import OrientedBox, Prop, Vec2, Vec3, Wall, as_vec2, as_vec3

__all__ = [
    "WORLD_SCHEMA",
    "Vec2",
    "Vec3",
    "OrientedBox",
    "BranchKind",
    "Branch",
    "Structure",
    "SignRow",
    "SignBoard",
    "Wall",
    "Prop",
    "World",
]

WORLD_SCHEMA = "signscene-sim-world/1"
"""Value of the ``schema`` key of :meth:`World.to_json_dict`."""

class BranchKind(enum.StrEnum):
    """What a branch of the junction is."""

    PATH = "path"
    """A corridor or path leaving the junction."""
    STRUCTURE = "structure"
    """A navigational structure (escalator, stairs, lift, travelator)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Branch:
    """One way out of the junction, and the destinations it truly leads to.

    Attributes:
        id: Index in ``World.branches``.
        kind: Path or structure.
        centreline_xy: Polyline from the hub centre along the branch to ``exit_point``.
        width_m: Corridor or bay width.
        entry_point: Where one enters the branch, just past the hub (floor level).
        exit_point: For a path, where it leaves the local region (floor level; the floor
            goes on ``extension_m`` further, open-ended); for a structure, where one steps
            onto it (its foot, or the lift door).
        turn_point: For an L-shaped path (reached by a compound arrow), the corner.
        destinations: Names of places reached through this branch.
        structure_id: The structure, for structure branches.
        extension_m: How far the rendered floor continues past ``exit_point``.
    """

    id: int
    kind: BranchKind
    centreline_xy: tuple[Vec2, ...]
    width_m: float
    entry_point: Vec3
    exit_point: Vec3
    turn_point: Vec3 | None
    destinations: tuple[str, ...]
    structure_id: int | None = None
    extension_m: float = 0.0

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "id": self.id,
            "kind": self.kind.value,
            "centreline_xy": [list(p) for p in self.centreline_xy],
            "width_m": self.width_m,
            "entry_point": list(self.entry_point),
            "exit_point": list(self.exit_point),
            "turn_point": None if self.turn_point is None else list(self.turn_point),
            "destinations": list(self.destinations),
            "structure_id": self.structure_id,
            "extension_m": self.extension_m,
        }

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> Branch:
        """Inverse of :meth:`to_json_dict`."""
        return cls(
            id=int(data["id"]),
            kind=BranchKind(data["kind"]),
            centreline_xy=tuple(as_vec2(p) for p in data["centreline_xy"]),
            width_m=float(data["width_m"]),
            entry_point=as_vec3(data["entry_point"]),
            exit_point=as_vec3(data["exit_point"]),
            turn_point=None if data["turn_point"] is None else as_vec3(data["turn_point"]),
            destinations=tuple(str(d) for d in data["destinations"]),
            structure_id=None if data["structure_id"] is None else int(data["structure_id"]),
            extension_m=float(data["extension_m"]),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class Structure:
    """A navigational structure.

    Attributes:
        id: Index in ``World.structures``.
        structure_class: Escalator, stairs, lift or travelator.
        level_change: +1 leads up a level, -1 down, 0 stays (travelator) or both (lift).
        box: True oriented bounding box; its x axis points from the entry to the far end.
        branch_id: The branch this structure is.
        entry_point: Floor-level point where one steps on (in front of a lift's doors).
        far_point: Where it leads to (top or bottom landing, far end of a travelator).
    """

    id: int
    structure_class: StructureClass
    level_change: int
    box: OrientedBox
    branch_id: int
    entry_point: Vec3
    far_point: Vec3

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "id": self.id,
            "structure_class": self.structure_class.value,
            "level_change": self.level_change,
            "box": self.box.to_json_dict(),
            "branch_id": self.branch_id,
            "entry_point": list(self.entry_point),
            "far_point": list(self.far_point),
        }

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> Structure:
        """Inverse of :meth:`to_json_dict`."""
        return cls(
            id=int(data["id"]),
            structure_class=StructureClass(data["structure_class"]),
            level_change=int(data["level_change"]),
            box=OrientedBox.from_json_dict(data["box"]),
            branch_id=int(data["branch_id"]),
            entry_point=as_vec3(data["entry_point"]),
            far_point=as_vec3(data["far_point"]),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class SignRow:
    """One line of a sign: a place and the instruction to reach it.

    Attributes:
        location: The text, e.g. ``"Discharge Pharmacy"`` or, for locational rows, ``"Level 1"``.
        instruction: The symbol, read in the sign's own frame.
        branch_id: The branch that truly reaches ``location``; ``None`` for locational rows.
    """

    location: str
    instruction: Instruction
    branch_id: int | None

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"location": self.location, "instruction": self.instruction.value,
                "branch_id": self.branch_id}

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> SignRow:
        """Inverse of :meth:`to_json_dict`."""
        branch = data["branch_id"]
        return cls(location=str(data["location"]), instruction=as_instruction(data["instruction"]),
                   branch_id=None if branch is None else int(branch))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SignBoard:
    """A sign board's readable face.

    Attributes:
        id: Index in ``World.signs``.
        mount: Wall, hanging or totem.
        world_from_sign: (4, 4) float64, the sign frame (see module docstring).
        width_m: Board width (along sign -y, the reader's right), metres.
        height_m: Board height, metres.
        thickness_m: Board depth (along sign +x, behind the face), metres.
        rows: The board's lines, top to bottom; locational rows first.
        reader_branch_id: The branch a reader of this face arrives from.
        symbol_layout: Symbol placement on this board.
    """

    id: int
    mount: Mount
    world_from_sign: np.ndarray
    width_m: float
    height_m: float
    thickness_m: float
    rows: tuple[SignRow, ...]
    reader_branch_id: int
    symbol_layout: SymbolLayout

    @property
    def centre(self) -> np.ndarray:
        """(3,) board centre, world."""
        return self.world_from_sign[:3, 3].copy()

    @property
    def face_normal(self) -> np.ndarray:
        """(3,) outward normal of the face (towards the reader), world."""
        return -self.world_from_sign[:3, 0]

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "id": self.id,
            "mount": self.mount.value,
            "world_from_sign": self.world_from_sign.tolist(),
            "width_m": self.width_m,
            "height_m": self.height_m,
            "thickness_m": self.thickness_m,
            "rows": [row.to_json_dict() for row in self.rows],
            "reader_branch_id": self.reader_branch_id,
            "symbol_layout": self.symbol_layout.value,
        }

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> SignBoard:
        """Inverse of :meth:`to_json_dict`."""
        return cls(
            id=int(data["id"]),
            mount=Mount(data["mount"]),
            world_from_sign=np.asarray(data["world_from_sign"], dtype=np.float64).reshape(4, 4),
            width_m=float(data["width_m"]),
            height_m=float(data["height_m"]),
            thickness_m=float(data["thickness_m"]),
            rows=tuple(SignRow.from_json_dict(r) for r in data["rows"]),
            reader_branch_id=int(data["reader_branch_id"]),
            symbol_layout=SymbolLayout(data["symbol_layout"]),
        )


def _polygon_json(poly: Polygon) -> dict[str, Any]:
    geo = mapping(poly)
    return {"type": geo["type"], "coordinates": [[list(p) for p in ring] for ring in geo["coordinates"]]}


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class World:
    """One simulated scenario's scene: a junction region with its signs, and ground truth.

    Attributes:
        seed: The seed it was generated from.
        env: Environment type.
        topology: Junction layout.
        outdoor: Paths in grass under the sky (no walls or ceiling).
        look: Colours and materials.
        ceiling_height_m: Indoor wall and ceiling height (outdoors: nominal 3 m, unused).
        walkable: Walkable floor (or path surface), world xy; structures' footprints excluded.
        floor: Everything at ``z = 0`` that is floor, walkable or not (indoors the walkable
            area plus what lies under up-going structures), world xy.
        arrival_branch_id: The branch the recording arrives along (the reader of sign 0).
        branches: Ways out of the junction.
        structures: Navigational structures.
        signs: Sign faces.
        walls: Indoor walls (empty outdoors).
        props: Clutter.
    """

    seed: int
    env: EnvType
    topology: Topology
    outdoor: bool
    look: Look
    ceiling_height_m: float
    walkable: Polygon
    floor: Polygon
    arrival_branch_id: int
    branches: tuple[Branch, ...]
    structures: tuple[Structure, ...]
    signs: tuple[SignBoard, ...]
    walls: tuple[Wall, ...]
    props: tuple[Prop, ...]

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (``json.dumps`` of it is byte-identical for equal worlds)."""
        return {
            "schema": WORLD_SCHEMA,
            "seed": self.seed,
            "env": self.env.value,
            "topology": self.topology.value,
            "outdoor": self.outdoor,
            "look": self.look.to_json_dict(),
            "ceiling_height_m": self.ceiling_height_m,
            "walkable": _polygon_json(self.walkable),
            "floor": _polygon_json(self.floor),
            "arrival_branch_id": self.arrival_branch_id,
            "branches": [b.to_json_dict() for b in self.branches],
            "structures": [s.to_json_dict() for s in self.structures],
            "signs": [s.to_json_dict() for s in self.signs],
            "walls": [w.to_json_dict() for w in self.walls],
            "props": [p.to_json_dict() for p in self.props],
        }

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> World:
        """Inverse of :meth:`to_json_dict`.

        Raises:
            signscene.errors.DataError: the dict is not a world of this schema.
        """
        if data.get("schema") != WORLD_SCHEMA:
            raise DataError(f"expected schema {WORLD_SCHEMA!r}, got {data.get('schema')!r}",
                            field="schema")
        try:
            return cls(
                seed=int(data["seed"]),
                env=EnvType(data["env"]),
                topology=Topology(data["topology"]),
                outdoor=bool(data["outdoor"]),
                look=Look.from_json_dict(data["look"]),
                ceiling_height_m=float(data["ceiling_height_m"]),
                walkable=shape(data["walkable"]),
                floor=shape(data["floor"]),
                arrival_branch_id=int(data["arrival_branch_id"]),
                branches=tuple(Branch.from_json_dict(b) for b in data["branches"]),
                structures=tuple(Structure.from_json_dict(s) for s in data["structures"]),
                signs=tuple(SignBoard.from_json_dict(s) for s in data["signs"]),
                walls=tuple(Wall.from_json_dict(w) for w in data["walls"]),
                props=tuple(Prop.from_json_dict(p) for p in data["props"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"malformed world JSON: {exc}") from exc

    def branch(self, branch_id: int) -> Branch:
        """The branch with this id."""
        return self.branches[branch_id]

    def sign_rows_for(self, location: str) -> list[tuple[SignBoard, SignRow]]:
        """Every (sign, row) whose text is exactly ``location``."""
        return [(s, r) for s in self.signs for r in s.rows if r.location == location]
