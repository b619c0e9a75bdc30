"""The ``signscene`` command. Thin: parse arguments, call the library, print.

Run ``signscene --help`` or ``signscene COMMAND --help``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable, Sequence

from signscene import __version__
from signscene.errors import SignSceneError

log = logging.getLogger("signscene")

EPILOG = """\
Conventions: metres, seconds, radians; world z up; camera OpenCV (x right, y down, z forward);
transforms named a_from_b. Datasets use the SiGNgapore layout: <root>/E<env>/S<n>/ scenarios and
<root>/E<env>/T<n>/ task graphs (see the README).
"""


def _cmd_info(args: argparse.Namespace) -> int:
    from signscene.io.summary import summarize

    summary = summarize(args.path, camera_convention=args.camera_convention, strict=args.strict)
    if args.json:
        print(json.dumps(summary.to_json_dict(), indent=2))
        return 0
    totals = summary.to_json_dict()["totals"]
    assert isinstance(totals, dict)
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
        )
    for t in summary.tasks:
        print(
            f"  {t.env}/{t.task:<5} to {t.destination!r} from S{t.start_id} (destination in S{t.end_id}), "
            f"{t.nodes} nodes, {t.edges} edges"
        )
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    print(
        "signscene demo is not built yet. When it is, it will simulate a small dataset (a few scenarios of\n"
        "different environment types and one task), run the whole offline pipeline (sign detection, parsing,\n"
        "3D fusion, the sign-centric map, grounding), and write summary.json, report.md and the rendered maps\n"
        f"to {args.out}. Until then: `signscene info PATH` summarises a dataset in the SiGNgapore layout.",
        file=sys.stderr,
    )
    return 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="signscene",
        description="SignScene: read navigational signs, build a sign-centric map, ground instructions to subgoals.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"signscene {__version__}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors")
    parser.add_argument("--strict", action="store_true", help="turn recoverable data problems into errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    info = sub.add_parser(
        "info",
        help="summarise a dataset root, an environment folder or one scenario",
        description=(
            "Summarise a dataset in the SiGNgapore layout without loading frames: environments, scenarios, "
            "tasks, frame counts, RGB and depth resolution, duration, trajectory length and queries."
        ),
        epilog="Example: signscene info data/signgapore --json",
    )
    info.add_argument("path", help="dataset root, E<env> folder, or S<n> scenario folder")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    info.add_argument(
        "--camera-convention",
        choices=["opencv", "opengl"],
        default="opencv",
        help="camera axes of the poses in odometry.csv (default: opencv)",
    )
    info.set_defaults(func=_cmd_info)

    demo = sub.add_parser(
        "demo",
        help="run the offline end-to-end demo (not built yet: says what it will do)",
        description="Simulate a small dataset and run the whole offline pipeline on it.",
    )
    demo.add_argument("--out", default="demo-out", help="output folder (default: demo-out)")
    demo.set_defaults(func=_cmd_demo)
    return parser


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``signscene`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _configure_logging(args.verbose, args.quiet)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except SignSceneError as exc:
        print(f"signscene {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
