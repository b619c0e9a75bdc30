"""Record a navigation episode's junction decisions as scenarios in the SiGNgapore layout.

``signscene navigate --record DIR`` writes one scenario per decision, ``DIR/E1/S<k>/`` for the
``k``-th decision, so that ``signscene bench DIR --signs annotations --paths annotations``
grades them. A scenario holds the robot's frames from the previous decision (or the start)
up to this one, taken in the junction where it decided (frames from another junction start
the scenario over), all at one resolution: images, dense depth with its confidence,
odometry (the robot's estimate, in the junction's local frame, the frame of its world
description) and intrinsics. Like :func:`signscene.sim.record.record_scenario` it then takes
as the query frame the one that sees the route branch's option point (the branch the
destination is on), then the most of the junction's branch option points, then the widest
spread, letters those options, and asks for every destination on the signs the
frames read (face within 60 degrees of head-on, large enough, in two frames) whose branch has
an option; ``annotations/`` gets the instance masks, the junction's world and the queries'
truth. A decision whose frames see fewer than two options gets a scenario without a query.
"""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.geometry import invert
from signscene.io import Query, QueryOption, ScenarioWriter
from signscene.io.annotations import AnnotationWriter
from signscene.sim.instances import InstanceKind, decode_instance
from signscene.sim.nav.robot import SimRobot
from signscene.sim.queries import make_query, option_points, readable_signs, visible_options
from signscene.sim.record import default_intrinsics
from signscene.types import Frame

__all__ = ["DecisionRecorder"]

log = logging.getLogger(__name__)

_PENDING = ".pending"


@dataclass(slots=True)
class _Segment:
    junction: int
    root: Path
    writer: ScenarioWriter
    annotations: AnnotationWriter
    points: dict[int, np.ndarray]
    frames: int = 0
    instances: dict[int, dict[str, object]] = field(default_factory=dict)
    readable: dict[int, int] = field(default_factory=dict)
    best: tuple[bool, int, float, int, dict[int, tuple[float, float]]] | None = None
    """(route branch seen, options seen, their spread in pixels, frame, options' image points) of the best query frame."""


class DecisionRecorder:
    """Writes each decision of a :class:`~signscene.sim.nav.robot.SimRobot` episode as a scenario (see the module docstring).

    Set :meth:`on_frame` as the robot's ``on_frame`` and call :meth:`on_decision` at each
    decision, :meth:`close` at the end.

    Args:
        root: The dataset folder (``root/E1/S<k>/`` are written).
        robot: The robot whose frames are recorded.
        width: Image width of the scenarios (frames are resized to it).
        height: Image height.
        max_options: Lettered options per query at most.
        option_depth_m: How far into a path branch its option point lies.

    Raises:
        ConfigError: ``root/E1`` already holds scenarios.
    """

    def __init__(self, root: str | Path, robot: SimRobot, *, width: int = 640, height: int = 480,
                 max_options: int = 4, option_depth_m: float = 0.0) -> None:
        self.root = Path(root)
        if any((self.root / "E1").glob("S*")):
            raise ConfigError(f"--record folder {self.root / 'E1'} already holds scenarios; "
                              "record into an empty or new folder")
        self.robot = robot
        self.k = default_intrinsics(width, height, robot.config.hfov_deg)
        self.max_options = max_options
        self.option_depth_m = option_depth_m
        self.scenarios: list[dict[str, Any]] = []
        """One entry per decision written: scenario folder, junction, frames, query frame, queries."""
        self._segment: _Segment | None = None
        self._pending = 0

    def _start(self, junction: int) -> _Segment:
        self._discard()
        self._pending += 1
        root = self.root / _PENDING / f"{self._pending:03d}"
        if root.exists():
            shutil.rmtree(root)
        world = self.robot.nav.junctions[junction].world
        self._segment = _Segment(junction=junction, root=root, writer=ScenarioWriter(root, intrinsics=self.k),
                                 annotations=AnnotationWriter(root),
                                 points=option_points(world, depth_m=self.option_depth_m))
        return self._segment

    def _discard(self) -> None:
        if self._segment is not None:
            shutil.rmtree(self._segment.root, ignore_errors=True)
            self._segment = None

    def on_frame(self, frame: Frame) -> None:
        """Add one of the robot's frames to the current scenario."""
        found = self.robot.render_of(frame.index)
        assert found is not None, "the robot keeps the render of the frame it is observing"
        junction, res = found
        seg = self._segment if self._segment is not None and self._segment.junction == junction else self._start(junction)
        k = self.k
        size = (k.width, k.height)
        same = (frame.intrinsics.width, frame.intrinsics.height) == size
        rgb = frame.rgb if same else cv2.resize(frame.rgb, size, interpolation=cv2.INTER_LINEAR)
        depth = res.depth.astype(np.float32)
        ids = res.instance_ids
        if not same:
            depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
            ids = cv2.resize(ids.astype(np.int32), size, interpolation=cv2.INTER_NEAREST)
        # The junction's local frame: the frame its world description (the truth) is in.
        local_from_global = invert(self.robot.nav.junctions[junction].global_from_local)
        i = seg.frames
        seg.writer.write_frame(Frame(index=i, timestamp=frame.timestamp, rgb=rgb, intrinsics=k,
                                     world_from_camera=local_from_global @ frame.world_from_camera, depth=depth,
                                     confidence=np.where(depth > 0, 2, 0).astype(np.uint8)))
        seg.annotations.write_mask(i, ids)
        world = self.robot.nav.junctions[junction].world
        for iid in np.unique(ids).tolist():
            if iid and iid not in seg.instances:
                ref = decode_instance(int(iid))
                info: dict[str, object] = {"kind": ref.kind.value, "object_id": ref.object_id}
                if ref.kind is InstanceKind.STRUCTURE and ref.object_id is not None:
                    info["class"] = world.structures[ref.object_id].structure_class.value
                seg.instances[int(iid)] = info
        true_pose = res.world_from_camera  # rendered from the true pose, junction frame
        for sign in readable_signs(world, ids, true_pose, k.width * k.height):
            seg.readable[sign] = seg.readable.get(sign, 0) + 1
        visible = visible_options(depth, true_pose, k, seg.points)
        route = self.robot.nav.junctions[junction].route_branch
        key = (route in visible, len(visible), float(np.ptp([u for u, _ in visible.values()])) if visible else 0.0)
        if seg.best is None or key > seg.best[:3]:
            seg.best = (*key, i, visible)
        seg.frames += 1

    def on_decision(self, *, decision: int, goal: str) -> dict[str, Any] | None:
        """Close the current scenario as the next ``S<k>``; returns its entry (None: no frames)."""
        seg = self._segment
        if seg is None or seg.frames == 0:
            return None
        self._segment = None
        nav = self.robot.nav
        world = nav.junctions[seg.junction].world
        read = {s for s, n in seg.readable.items() if n >= 2}
        best = None if seg.best is None else (seg.best[3], 0, seg.best[4])
        queries, letters, query_frame = make_query(world, best, self.max_options, read)
        if letters:
            assert best is not None
            seg.writer.write_query(Query(options=tuple(QueryOption(letter=l, point_uv=best[2][b], frame_id=best[0])
                                                       for l, b in letters.items())))
        seg.writer.close()
        seg.annotations.write_instances(env_type=world.env.value, instances=seg.instances, world=world.to_json_dict(),
                                        queries=queries)
        n = len(self.scenarios) + 1
        dest = self.root / "E1" / f"S{n}"
        dest.parent.mkdir(parents=True, exist_ok=True)
        seg.root.rename(dest)
        entry = {"scenario": f"E1/S{n}", "decision": decision, "junction": seg.junction, "frames": seg.frames,
                 "query_frame": query_frame, "options": {l: int(b) for l, b in letters.items()},
                 "queries": len(queries), "goal_queried": any(q.destination == goal for q in queries)}
        self.scenarios.append(entry)
        log.info("recorded decision %d as %s (%d frames, %d queries)", n, dest, seg.frames, len(queries))
        return entry

    def close(self) -> None:
        """Drop the frames after the last decision."""
        self._discard()
        shutil.rmtree(self.root / _PENDING, ignore_errors=True)
