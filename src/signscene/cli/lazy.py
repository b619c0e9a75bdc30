"""Subcommands whose arguments are added when the command is chosen, not when the parser is built.

A command's flags come from its config dataclasses (:func:`~signscene.cli.options.add_config_option`),
and importing those imports the pipeline behind them. Added eagerly, every command would pay for
every other command's imports, ``signscene --help`` included. Here a command's parser is made at
once with what ``signscene --help`` lists (its name and one-line help; its description and epilog
too, plain strings), and its arguments the first time it is parsed::

    sub = parser.add_subparsers(dest="command", action=LazySubcommands)
    sub.add_parser("build", help="build a SignScene", arguments=_add_build_arguments)
    parser.parse_args(["build", "--help"])  # calls _add_build_arguments(build's parser), then parses
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["AddArguments", "LazySubcommands"]

AddArguments = Callable[[argparse.ArgumentParser], None]
"""What adds a command's arguments (and its ``func`` default) to the command's parser."""


class LazySubcommands(argparse._SubParsersAction):  # type: ignore[type-arg]
    """The ``action`` of ``add_subparsers`` whose commands get their arguments when parsed.

    :meth:`add_parser` takes ``arguments``, called with the new parser the first time its command
    is parsed (``signscene NAME ...``, ``signscene NAME --help``); :meth:`add_all_arguments` calls
    the pending ones at once, for code that walks every command's actions.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._pending: dict[str, AddArguments] = {}

    def add_parser(self, name: str, *, arguments: AddArguments, **kwargs: Any) -> argparse.ArgumentParser:  # type: ignore[override]
        """Add command ``name`` (``kwargs`` as :meth:`argparse._SubParsersAction.add_parser`); ``arguments`` waits."""
        parser: argparse.ArgumentParser = super().add_parser(name, **kwargs)
        self._pending[name] = arguments
        return parser

    def add_all_arguments(self) -> None:
        """Add the arguments of every command not parsed yet."""
        for name in list(self._pending):
            self._add_arguments(name)

    def _add_arguments(self, name: str) -> None:
        arguments = self._pending.pop(name, None)
        if arguments is not None:
            arguments(self._name_parser_map[name])

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        # argparse has checked values[0] against the command names before calling the action.
        assert isinstance(values, list) and values, values
        self._add_arguments(values[0])
        super().__call__(parser, namespace, values, option_string)
