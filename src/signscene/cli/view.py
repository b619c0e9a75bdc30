"""The ``view`` command (Rerun viewer), and the ``--rerun FILE.rrd`` option of build, ground, navigate."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from signscene.cli.common import add_recording_arguments, add_rosbag_arguments, recording_options_from, rosbag_options_from
from signscene.cli.lazy import LazySubcommands
from signscene.errors import SignSceneError

log = logging.getLogger("signscene")

RERUN_HELP = ("also write a Rerun recording (.rrd) of what this command sees and decides, as it runs; open it with "
              "`rerun FILE.rrd` or `signscene view`'s viewer (needs pip install 'signscene[viz]')")

_DESCRIPTION = """\
Show a SignScene input in Rerun, the 3D viewer (https://rerun.io), or save it as an .rrd file.

INPUT is one of
  a .signscene file        signs (6-DoF frames, boards labelled with their cues), structures
                           (oriented boxes, class, up/down), path voxels, each sign's 2D map
  a recording              a scenario folder (SiGNgapore / Stray layout), a ROS bag, a Record3D
                           .r3d file or a TUM RGB-D folder, read by the same readers as `build`:
                           camera trajectory, then RGB, depth and pose of every --stride-th
                           frame on the 'frame' timeline
  a `bench --out` folder   one query per step of the 'query' timeline: the scenario's scene and
                           maps, the subgoal, the query's options in 3D and the chosen one
  a `navigate --out` folder (or one episode JSON of navigate-bench): the signs read, every
                           decision (map, options, chosen, subgoal) on the 'decision' and
                           'robot_time' timelines, and the robot's path

Entity paths: world/camera/{trajectory,view,view/rgb,view/depth}, world/signs/<id>,
world/structures/<class>_<id>, world/paths, world/candidates/<sign id>, map/<sign id>,
world/subgoal, world/options, world/chosen, world/robot/{position,path}, decisions.
World z up, metres; camera axes OpenCV (Rerun: RDF).
"""


def open_viz(save: str | None, spawn: bool = False) -> Any:
    """A :class:`~signscene.viz.RerunLogger` (ConfigError naming the extra when rerun-sdk is missing)."""
    from signscene.viz import RerunLogger

    return RerunLogger(save=save, spawn=spawn)


def _cmd_view(args: argparse.Namespace) -> int:
    from signscene.map.scene import SignScene
    from signscene.viz import outputs

    kind = outputs.input_kind(args.input)
    overlay = SignScene.load(args.scene) if args.scene else None
    if overlay is not None and kind != "recording":
        log.warning("--scene is drawn over a recording only; %s is a %s", args.input, kind)
    sequence = None
    if kind == "recording":
        from signscene.io import open_sequence

        sequence = open_sequence(args.input, camera_convention=args.camera_convention, strict=args.strict,
                                 bad_poses="raise" if args.strict else "skip", **rosbag_options_from(args),
                                 **recording_options_from(args))
    viz = open_viz(args.save, spawn=args.spawn or not args.save)
    try:
        if kind == "scene":
            counts = outputs.log_scene_file(viz, args.input)
        elif kind == "bench":
            counts = outputs.log_bench_run(viz, args.input)
        elif kind == "episode":
            counts = outputs.log_episode(viz, args.input)
        else:
            counts = outputs.log_sequence(viz, sequence, stride=args.stride, scene=overlay)
    except SignSceneError:
        viz.close()
        if args.save:
            # A half-written recording would look like a whole one.
            Path(args.save).unlink(missing_ok=True)
        raise
    finally:
        close = getattr(sequence, "close", None)
        if close is not None:
            close()
    viz.close()
    where = args.save if args.save else "the viewer"
    print(f"{kind} {args.input} -> {where}: " + ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in counts.items()))
    return 0


def add_rerun_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--rerun FILE.rrd`` (see :data:`RERUN_HELP`)."""
    parser.add_argument("--rerun", metavar="FILE.rrd", default=None, help=RERUN_HELP)


def _add_view_arguments(view: argparse.ArgumentParser) -> None:
    view.add_argument("input", help=".signscene file, scenario folder, ROS bag, Record3D .r3d, TUM RGB-D folder, "
                                    "bench --out folder or navigate --out folder")
    view.add_argument("--save", metavar="FILE.rrd", default=None, help="write the recording to this file (no display needed)")
    view.add_argument("--spawn", action="store_true", help="open a Rerun viewer (the default when --save is not given)")
    view.add_argument("--stride", type=int, default=1, help="log every n-th frame of a recording (default: 1)")
    view.add_argument("--scene", metavar="S.signscene", default=None,
                      help="a built scene to draw over a recording (e.g. the one `build` made from it)")
    view.add_argument("--camera-convention", choices=["opencv", "opengl"], default="opencv",
                      help="camera axes of a scenario's stored poses (default: opencv)")
    add_rosbag_arguments(view)
    add_recording_arguments(view)
    view.set_defaults(func=_cmd_view)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``view`` command."""
    sub.add_parser(
        "view",
        help="show a scene, recording, bench or navigate output in the Rerun viewer (or save an .rrd)",
        description=_DESCRIPTION,
        epilog=("Examples:\n  signscene view s1.signscene                        # opens the viewer\n"
                "  signscene view data/E1/S1 --scene s1.signscene --stride 5 --save s1.rrd   # no display needed\n"
                "  signscene view bench-out --save bench.rrd && rerun bench.rrd\n"
                "Needs the viz extra: pip install 'signscene[viz]'."),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        arguments=_add_view_arguments,
    )
