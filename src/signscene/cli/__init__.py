"""The ``signscene`` command. Thin: parse arguments, call the library, print.

Run ``signscene --help`` or ``signscene COMMAND --help``.

Commands live in :mod:`~signscene.cli.data` (info, backends, convert, ground, parse), :mod:`~signscene.cli.build` (build),
:mod:`~signscene.cli.bench` (sim, bench, compare, demo) and :mod:`~signscene.cli.navigate`
(navigate, navigate-bench), :mod:`~signscene.cli.eval_signs` (eval-signs); shared argument helpers in
:mod:`~signscene.cli.common`. ``view`` (the Rerun viewer) is in :mod:`~signscene.cli.view`;
``vlm-check`` (try a VLM server) in :mod:`~signscene.cli.vlm_check`. A command's arguments are
added when it is parsed (:mod:`~signscene.cli.lazy`), so a command imports only its own configs.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from signscene import __version__
from signscene.cli import bench, data, eval_signs, navigate, view, vlm_check
from signscene.cli.common import add_rosbag_arguments, add_vlm_arguments
from signscene.cli.lazy import LazySubcommands
from signscene.errors import SignSceneError

__all__ = ["EPILOG", "add_rosbag_arguments", "add_vlm_arguments", "build_parser", "main"]

EPILOG = """\
Conventions: metres, seconds, radians; world z up; camera OpenCV (x right, y down, z forward);
transforms named a_from_b. Datasets use the SiGNgapore layout: <root>/E<env>/S<n>/ scenarios and
<root>/E<env>/T<n>/ task graphs (see the README).
"""


def build_parser(*, lazy: bool = True) -> argparse.ArgumentParser:
    """The ``signscene`` argument parser with every command.

    Args:
        lazy: add a command's arguments only when the command is parsed, so ``signscene --help``
            and each command start without the other commands' imports; False adds them all
            now, for code that walks every command's actions.
    """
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, action=LazySubcommands)
    assert isinstance(sub, LazySubcommands)

    data.add_parsers(sub)
    bench.add_parsers(sub)
    navigate.add_parsers(sub)
    view.add_parsers(sub)
    eval_signs.add_parsers(sub)
    vlm_check.add_parsers(sub)
    if not lazy:
        sub.add_all_arguments()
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
