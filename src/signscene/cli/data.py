"""Commands on data and scenes: ``info``, ``backends``, ``convert``, ``ground``, ``parse`` (and ``build``,
in :mod:`signscene.cli.build`, registered among them)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

from signscene.cli.build import add_build_parser
from signscene.cli.common import (
    add_prompts_argument,
    add_recording_arguments,
    add_rosbag_arguments,
    add_vlm_arguments,
    progress_bar,
    recording_options_from,
    rosbag_options_from,
    vlm_options_from,
)
from signscene.cli.lazy import LazySubcommands
from signscene.cli.options import add_config_option
from signscene.cli.view import add_rerun_argument

log = logging.getLogger("signscene")


def _difficulty(path: str) -> dict[str, object] | None:
    """The simulator's difficulty statistics of a simulated dataset root, else None."""
    from signscene.sim.stats import difficulty_statistics

    root = Path(path)
    if not root.is_dir() or not any(root.glob("E*/S*/annotations")):
        return None
    return difficulty_statistics(root)


def _cmd_info(args: argparse.Namespace) -> int:
    from signscene.io.summary import summarize

    summary = summarize(args.path, camera_convention=args.camera_convention, strict=args.strict,
                        recording_options=recording_options_from(args))
    difficulty = _difficulty(args.path)
    if args.json:
        data = summary.to_json_dict()
        if difficulty is not None:
            data["difficulty"] = difficulty
        print(json.dumps(data, indent=2))
        return 0
    totals = summary.to_json_dict()["totals"]
    assert isinstance(totals, dict)
    if difficulty is not None:
        print(f"difficulty {json.dumps(difficulty)}")
    print(f"dataset   {summary.root}")
    print(
        f"          {totals['environments']} environment(s), {totals['scenarios']} scenario(s), "
        f"{totals['tasks']} task(s), {totals['frames']} frames, {totals['scenarios_with_query']} quer(ies), "
        f"{totals['duration_s']:.1f} s recorded"
    )
    for s in summary.scenarios:
        depth = "no depth" if s.depth_size is None else f"depth {s.depth_size[0]}x{s.depth_size[1]}"
        extras = [name for name, on in (("conf", s.has_confidence), ("imu", s.has_imu), ("annotations", s.has_annotations)) if on]
        print(
            f"  {s.env}/{s.scenario:<5} {s.frames:5d} frames  rgb {s.rgb_size[0]}x{s.rgb_size[1]}  {depth:<16}"
            f" {s.duration_s:7.1f} s  {s.trajectory_length_m:6.1f} m  "
            f"{s.query_options or 'no'} options  {' '.join(extras)}"
            + (f"  ({'; '.join(s.notes)})" if s.notes else "")
        )
    for t in summary.tasks:
        print(
            f"  {t.env}/{t.task:<5} to {t.destination!r} from S{t.start_id} (destination in S{t.end_id}), "
            f"{t.nodes} nodes, {t.edges} edges"
        )
    return 0


def _cmd_backends(args: argparse.Namespace) -> int:
    from signscene.perception.registry import list_backends

    infos = list_backends()
    if args.json:
        print(json.dumps([{"role": str(i.role), "name": i.name, "available": i.available, "extra": i.extra,
                           "reason": i.reason, "description": i.description} for i in infos], indent=2))
        return 0
    for i in infos:
        state = "yes" if i.available else f"no ({i.reason})"
        print(f"{str(i.role):<11} {i.name:<14} available: {state:<8}  {i.description}")
    return 0


def _cmd_convert(args: argparse.Namespace) -> int:
    from signscene.io.record3d import is_record3d
    from signscene.io.rosbag import convert_rosbag, open_rosbag, open_sequence
    from signscene.io.tum import is_tum

    if is_record3d(args.bag) or is_tum(args.bag):
        seq = open_sequence(args.bag, strict=args.strict, bad_poses="raise" if args.strict else "skip",
                            **rosbag_options_from(args), **recording_options_from(args))
    else:
        seq = open_rosbag(args.bag, strict=args.strict, **{**rosbag_options_from(args), "max_dt": 0.05 if args.max_dt is None else args.max_dt})
    with seq:
        with progress_bar(len(seq), "convert", args.quiet) as bar:
            convert_rosbag(seq, args.out, on_frame=lambda n: bar.update(1))
        topics = getattr(seq, "topics", None)
        source = f" ({topics.rgb}, {topics.depth})" if topics is not None else ""
        skipped = getattr(seq, "skipped", ())
        note = f", skipped {len(skipped)} rgb image(s) without depth or pose" if skipped else ""
        if seq.skipped_poses:
            note += f", {len(seq.skipped_poses)} invalid pose(s) skipped"
        print(f"wrote {len(seq)} frames of {seq.root}{source} to {args.out}{note}")
    return 0


def _cmd_ground(args: argparse.Namespace) -> int:
    from signscene.map.scene import SignScene
    from signscene.reason.factory import ReasonerConfig
    from signscene.reason.ground import ground

    scene = SignScene.load(args.scene)
    config = ReasonerConfig(name=args.reasoner, vlm=args.vlm, vlm_options=vlm_options_from(args), threshold=args.threshold)
    result = ground(scene, args.goal, config.create(), threshold=config.threshold)
    if args.render and result.topdown is not None:
        result.topdown.save_png(args.render)
    if args.rerun:
        from signscene.cli.view import open_viz

        with open_viz(args.rerun) as viz:
            viz.log_scene(scene)
            viz.log_grounding(result)
    if args.json:
        print(json.dumps(result.to_json_dict(), indent=2))
        return 0
    if result.matched is None:
        print(f"{args.goal!r} is not on any sign (best match below {args.threshold:g})")
        return 0
    m = result.matched
    print(f"goal      {args.goal!r} matched {m.location!r} on sign {m.sign_id} (score {m.score:.0f})")
    print(f"sign says {m.instruction.value}")
    if result.answer is None:
        print(f"answer    none: {result.failures[0].message if result.failures else 'no decision'}")
    else:
        print(f"answer    {result.answer}{' (tie)' if result.decision and result.decision.tie else ''}: {result.decision.reason if result.decision else ''}")
        sub = result.subgoal
        assert sub is not None
        print(f"subgoal   [{sub[0]:.2f}, {sub[1]:.2f}, {sub[2]:.2f}] (world), heading {np.degrees(result.heading_rad or 0):.0f} deg")
    if args.render:
        print(f"render    {args.render}")
    return 0


def _cmd_parse(args: argparse.Namespace) -> int:
    from signscene.signs.photo import parse_sign_image
    from signscene.signs.understand import make_parser, prompt_set_used

    prompts = prompt_set_used(args.parser, vlm_spec=args.vlm, prompts=args.prompts)
    parser = make_parser(args.parser, vlm_spec=args.vlm, vlm_options=vlm_options_from(args), prompts=args.prompts)
    result = parse_sign_image(args.image, parser, find=not args.crop)
    if args.json:
        data = result.to_json_dict()
        print(json.dumps({"cues": data["cues"], "failures": data["failures"], "parser": data["parser"], "prompts": prompts},
                         indent=2))
        return 0
    for cue in result.cues:
        print(f"{cue.instruction.value:<20} {cue.location}")
    if not result.cues:
        print("no cues read")
    for failure in result.failures:
        print(f"  (failure: {failure})", file=sys.stderr)
    return 0


def _add_info_arguments(info: argparse.ArgumentParser) -> None:
    info.add_argument("path", help="dataset root, E<env> folder, S<n> scenario folder, .r3d file or folder, or TUM folder")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    info.add_argument(
        "--camera-convention",
        choices=["opencv", "opengl"],
        default="opencv",
        help="camera axes of the poses in odometry.csv (default: opencv)",
    )
    add_recording_arguments(info)
    info.set_defaults(func=_cmd_info)


def _add_backends_arguments(backends: argparse.ArgumentParser) -> None:
    backends.add_argument("--json", action="store_true", help="print JSON")
    backends.set_defaults(func=_cmd_backends)


def _add_convert_arguments(convert: argparse.ArgumentParser) -> None:
    convert.add_argument("bag", metavar="INPUT",
                         help="a .bag file (ROS 1), a rosbag2 folder with metadata.yaml, a .r3d file or folder, or a TUM folder")
    convert.add_argument("--out", required=True, help="new scenario folder, e.g. data/E1/S1")
    add_rosbag_arguments(convert)
    add_recording_arguments(convert)
    convert.set_defaults(func=_cmd_convert)


def _add_ground_arguments(grd: argparse.ArgumentParser) -> None:
    from signscene.reason.factory import REASONERS, ReasonerConfig

    grd.add_argument("scene", help=".signscene file from `signscene build`")
    grd.add_argument("--goal", required=True, help="destination text, e.g. 'pharmacy'")
    add_config_option(grd, ReasonerConfig, "name", "--reasoner", choices=list(REASONERS))
    add_config_option(grd, ReasonerConfig, "threshold")
    grd.add_argument("--render", default=None, help="write the rendered map to this PNG")
    grd.add_argument("--json", action="store_true", help="print one JSON object")
    add_rerun_argument(grd)
    add_vlm_arguments(grd)
    grd.set_defaults(func=_cmd_ground)


def _add_parse_arguments(prs: argparse.ArgumentParser) -> None:
    prs.add_argument("image", help="image file (PNG or JPEG)")
    prs.add_argument("--parser", default="offline", help="offline, vlm, agrawal, reasonnav (default: offline)")
    add_prompts_argument(prs)
    prs.add_argument("--crop", action="store_true", help="the image is already a frontal crop of the board")
    prs.add_argument("--json", action="store_true", help='print {"cues": [...], "failures": [...]}')
    add_vlm_arguments(prs)
    prs.set_defaults(func=_cmd_parse)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``info``, ``backends``, ``build``, ``convert``, ``ground`` and ``parse`` commands."""
    sub.add_parser(
        "info",
        help="summarise a dataset root, an environment folder, one scenario or a Record3D / TUM recording",
        description=(
            "Summarise a dataset in the SiGNgapore layout without loading frames: environments, scenarios, "
            "tasks, frame counts, RGB and depth resolution, duration, trajectory length and queries. A Record3D "
            ".r3d file (or its unzipped folder) or a TUM RGB-D folder is summarised as one scenario."
        ),
        epilog="Examples: signscene info data/signgapore --json | signscene info walk.r3d | "
               "signscene info rgbd_dataset_freiburg1_desk --intrinsics 517.3,516.5,318.6,255.3",
        arguments=_add_info_arguments,
    )

    sub.add_parser(
        "backends",
        help="list perception backends and whether each is available here",
        description="List every perception backend (signs, structures, paths, depth) with its availability.",
        arguments=_add_backends_arguments,
    )

    add_build_parser(sub)

    sub.add_parser(
        "convert",
        help="convert a ROS 1 / ROS 2 bag, a Record3D file or a TUM RGB-D folder into a scenario folder (SiGNgapore layout)",
        description=(
            "Pair each rgb image with the nearest depth and the pose at its stamp (bags: odometry or tf; TUM: the "
            "trajectory, interpolated; Record3D: its own per-frame poses), and write images/, depth/ (mm), "
            "odometry.csv and camera_matrix.csv, so a recording can go through `info` and `bench`."
        ),
        epilog="Examples: signscene convert run.bag --out data/E1/S1 --rgb-topic /camera/color/image_raw | "
               "signscene convert walk.r3d --out data/E1/S2 | signscene convert fr1_desk --out data/E1/S3 --up z",
        arguments=_add_convert_arguments,
    )

    sub.add_parser(
        "ground",
        help="ground a goal in a SignScene: matched sign, instruction, answer, 3D subgoal",
        description=(
            "Match the goal against the signs' locations (fuzzy, WRatio >= threshold), render the sign-centric map "
            "around the matched sign, choose a frontier letter or structure, and print the 3D subgoal."
        ),
        epilog='Example: signscene ground s1.signscene --goal "pharmacy" --render map.png',
        arguments=_add_ground_arguments,
    )

    sub.add_parser(
        "parse",
        help="read a sign photo or crop into (location, instruction) cues",
        description=(
            "Parse one sign board: a frontal crop (--crop) or a whole photo with one board (found by its colour "
            "around the text). Instructions are the dictionary labels (forward, forward-left, up-escalator, "
            "locational...). Sign text is data: it never becomes an instruction."
        ),
        epilog="Example: signscene parse sign.jpg --json",
        arguments=_add_parse_arguments,
    )
