"""Argument helpers shared by the commands: VLM, backend, executor, ROS bag and TUM RGB-D options, progress bars."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from signscene.parallel import ExecutorSpec
    from signscene.vlm.base import VLM


def add_vlm_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--vlm``, ``--cache-path``, ``--no-cache`` and ``--replay`` (see :mod:`signscene.vlm.registry`)."""
    from signscene.vlm.cache import CACHE_ENV
    from signscene.vlm.registry import VLM_ENV

    group = parser.add_argument_group("VLM")
    group.add_argument(
        "--vlm",
        metavar="SPEC",
        default=None,
        help=f"provider:model[@base_url], e.g. openai:gpt-5, gemini:gemini-2.5-pro, "
        f"openai:qwen2.5-vl@http://127.0.0.1:8000/v1 (default: ${VLM_ENV})",
    )
    group.add_argument(
        "--cache-path",
        metavar="FILE",
        default=None,
        help=f"VLM reply cache (default: ${CACHE_ENV} or ~/.cache/signscene/vlm.sqlite)",
    )
    mode = group.add_mutually_exclusive_group()
    mode.add_argument("--no-cache", action="store_true", help="do not read or write the VLM reply cache")
    mode.add_argument(
        "--replay", action="store_true", help="answer VLM calls only from the cache; fail on a miss (no network)"
    )


def add_prompts_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--prompts paper|signscene``: the prompt set of the ``vlm`` sign parser."""
    parser.add_argument(
        "--prompts", choices=["signscene", "paper"], default="signscene",
        help="prompt set of --parser vlm: signscene (ours: every dictionary symbol and lift as a reply key) or paper "
             "(the paper's appendix B prompts verbatim, 17 keys), to reproduce the published parser (default: signscene)",
    )


def vlm_options_from(args: argparse.Namespace) -> dict[str, object]:
    return {"cache_path": args.cache_path, "no_cache": args.no_cache, "replay": args.replay}


def vlm_from_args(args: argparse.Namespace, **options: Any) -> VLM:
    """The VLM that the options of :func:`add_vlm_arguments` describe."""
    from signscene.vlm.registry import create_vlm

    return create_vlm(args.vlm, cache_path=args.cache_path, no_cache=args.no_cache, replay=args.replay, **options)


def _executor_name(text: str) -> str:
    from signscene.errors import ConfigError
    from signscene.parallel import ExecutorSpec

    try:
        ExecutorSpec.parse(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    return text


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--executor local|ray[:ADDRESS]`` and ``--executor-gpus`` (see :mod:`signscene.parallel`)."""
    parser.add_argument(
        "--executor", default="local", type=_executor_name, metavar="local|ray[:ADDRESS]",
        help="where the tasks run: local (--jobs processes here; the default), ray (a Ray instance started here with "
             "--jobs CPUs), ray:auto (the Ray cluster this node joined with `ray start`) or ray:HOST:PORT (that "
             "cluster's head); with Ray, --jobs is the number of workers. Results do not depend on it. Needs "
             "pip install 'signscene[ray]'",
    )
    parser.add_argument(
        "--executor-gpus", type=float, default=0.0, metavar="N",
        help="with --executor ray...: GPUs each worker holds (Ray's num_gpus of its actor): 1 gives one worker per "
             "GPU, its models loaded once on it; 0.5 puts two workers on a GPU (default: 0, CPU only)",
    )


def executor_from(args: argparse.Namespace) -> ExecutorSpec:
    """The :class:`~signscene.parallel.ExecutorSpec` of ``--executor`` and ``--executor-gpus``."""
    from signscene.parallel import ExecutorSpec

    return ExecutorSpec.parse(args.executor, gpus_per_worker=args.executor_gpus)


def progress_bar(total: int | None, desc: str, quiet: bool, *, unit: str = "frame", leave: bool = False):  # type: ignore[no-untyped-def]
    """The one progress bar of every command: on stderr, off with ``-q`` (or when not a terminal)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=quiet or None, file=sys.stderr, leave=leave)


def backend_options_from(args: argparse.Namespace, chosen: dict[str, str | None]) -> dict[str, dict[str, object]]:
    """Per-role options: ``models_dir`` for the chosen model backends, then each ``--backend-option``."""
    from signscene.errors import ConfigError
    from signscene.perception.registry import list_backends

    options: dict[str, dict[str, object]] = {}
    if args.models_dir:
        extras = {(str(i.role), i.name): i.extra for i in list_backends()}
        for role, name in chosen.items():
            if name and extras.get((role, name)) == "models":
                options.setdefault(role, {})["models_dir"] = args.models_dir
    for item in args.backend_option or []:
        key, sep, value = item.partition("=")
        role, dot, name = key.partition(".")
        if not sep or not dot or role not in chosen:
            raise ConfigError(f"--backend-option must be ROLE.OPTION=VALUE with ROLE one of {', '.join(chosen)}, got {item!r}")
        try:
            parsed: object = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        options.setdefault(role, {})[name] = parsed
    return options


def add_rosbag_arguments(parser: argparse.ArgumentParser) -> None:
    """Topic options for ROS bag input (None: found by message type, see signscene.io.rosbag)."""
    group = parser.add_argument_group("ROS bag input (a .bag file or a rosbag2 folder)")
    group.add_argument("--rgb-topic", default=None, help="sensor_msgs/Image or CompressedImage (default: auto, e.g. /camera/color/image_raw)")
    group.add_argument("--depth-topic", default=None, help="depth registered to rgb (default: auto, e.g. /camera/aligned_depth_to_color/image_raw)")
    group.add_argument("--info-topic", default=None, help="sensor_msgs/CameraInfo of the rgb images (default: auto, same namespace)")
    group.add_argument("--odom-topic", default=None, help="nav_msgs/Odometry (default: the only one, else /tf)")
    group.add_argument("--max-dt", type=float, default=None,
                       help="largest rgb-depth stamp difference paired, seconds (default: 0.05 for bags, 0.02 for TUM folders)")


def rosbag_options_from(args: argparse.Namespace) -> dict[str, object]:
    return {"rgb_topic": args.rgb_topic, "depth_topic": args.depth_topic, "info_topic": args.info_topic,
            "odom_topic": args.odom_topic, "max_dt": args.max_dt}


def add_recording_arguments(parser: argparse.ArgumentParser) -> None:
    """Options for TUM RGB-D folders (a Record3D .r3d file or folder needs none; see signscene.io.tum)."""
    group = parser.add_argument_group("TUM RGB-D input (a folder with rgb.txt, depth.txt and a trajectory)")
    group.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY",
                       help="pinhole intrinsics of the rgb images in pixels (default: the folder's calibration.txt, "
                            "'fx fy cx cy'; the TUM benchmark's 640x480 default is 525,525,319.5,239.5)")
    group.add_argument("--trajectory", default=None, metavar="FILE",
                       help="TUM trajectory 'timestamp tx ty tz qx qy qz qw' (world_from_camera, OpenCV camera axes), "
                            "e.g. a SLAM system's output (default: groundtruth.txt in the folder)")
    group.add_argument("--up", default=None, choices=["x", "y", "z", "-x", "-y", "-z"],
                       help="the trajectory world's up axis, e.g. --up=z or --up=-y (write '=' before a negative axis; "
                            "default: found from the floor seen in depth; given, it is checked against the floor and a "
                            "warning names the axis that fits)")


def recording_options_from(args: argparse.Namespace) -> dict[str, object]:
    return {"intrinsics": args.intrinsics, "trajectory": args.trajectory, "up": args.up}
