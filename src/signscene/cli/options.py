"""Command-line options derived from config dataclass fields, so a flag's default cannot drift.

:func:`add_config_option` adds one ``--flag`` for one field of a config dataclass: the default
is the field's default, the help text is the field's line in the class docstring's
``Attributes:`` section (Sphinx markup removed), and the type comes from the field's
annotation. A bool field whose default is False becomes a ``store_true`` switch; one whose
default is True needs a ``--no-NAME`` flag, a ``store_false`` switch into ``NAME``::

    add_config_option(parser, BuildConfig, "signs")                       # --signs, default "ocr"
    add_config_option(parser, KeyframeConfig, "enabled", "--no-keyframes")  # args.keyframes, default True

Each action it adds carries ``config_field`` (the class and the field name), so a test can
check every derived flag against its dataclass (:func:`config_default`).
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from typing import Any

__all__ = ["add_config_option", "config_default", "config_help"]

_ROLE = re.compile(r":[a-z]+:`~?([^`<]*?)\s*(?:<[^`>]*>)?`")
"""A Sphinx cross-reference (``:mod:`~a.b``` or ``:class:`text <target>```); group 1 is what a reader sees."""


def _plain(text: str) -> str:
    """Docstring markup as terminal text: roles to their last name, ````x```` to ```x```."""
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1] if "~" in m.group(0) else m.group(1), text)
    text = re.sub(r'``"([^`"]*)"``', r"'\1'", text)
    text = text.replace("``", "`")
    return text[:1].lower() + text[1:] if text[1:2].islower() else text


@cache
def config_help(cls: type) -> Mapping[str, str]:
    """The ``Attributes:`` section of ``cls``'s docstring: field name to its text on one line.

    >>> from signscene.pipeline.config import BuildConfig
    >>> config_help(BuildConfig)["stride"]
    'use every n-th frame.'
    """
    doc = cls.__doc__ or ""
    lines = doc.expandtabs().splitlines()
    out: dict[str, str] = {}
    inside, indent, item_depth, name = False, 0, 0, None
    for line in lines:
        stripped = line.strip()
        if not inside:
            if stripped == "Attributes:":
                inside, indent = True, len(line) - len(line.lstrip())
            continue
        if not stripped:
            name = None
            continue
        depth = len(line) - len(line.lstrip())
        if depth <= indent:
            break
        head = re.match(r"(\w+)(?: \([^)]*\))?:\s*(.*)", stripped)
        if head and (name is None or depth <= item_depth):
            name, item_depth = head.group(1), depth
            out[name] = head.group(2)
        elif name is not None:
            out[name] = f"{out[name]} {stripped}".strip()
    return types.MappingProxyType({k: _plain(v) for k, v in out.items()})


def config_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls`` (its factory called, if it has one)."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            raise TypeError(f"{cls.__name__}.{name} has no default to derive a flag's default from")
    raise TypeError(f"{cls.__name__} has no field {name!r}")


def _scalar_type(cls: type, name: str) -> Callable[[str], Any]:
    """``str``, ``int`` or ``float`` from the field's annotation (``X | None`` counts as ``X``)."""
    hint = typing.get_type_hints(cls)[name]
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = args[0] if len(args) == 1 else hint
    if hint in (str, int, float):
        return hint  # type: ignore[no-any-return]
    raise TypeError(f"{cls.__name__}.{name} is {hint!r}: give add_config_option a type= that parses it")


def add_config_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: type,
    name: str,
    *flags: str,
    type: Callable[[str], Any] | None = None,  # noqa: A002 - argparse's own name
    choices: Sequence[Any] | None = None,
    metavar: str | None = None,
    more_help: str = "",
) -> argparse.Action:
    """Add an option for field ``name`` of config dataclass ``cls``; returns the action.

    Args:
        parser: the parser or argument group to add it to.
        cls: the config dataclass; its docstring's ``Attributes:`` section must describe ``name``.
        name: the field.
        flags: the option strings (default: ``--name`` with ``_`` as ``-``). A bool field
            with default True needs one ``--no-NAME`` flag; its value goes to ``NAME``.
        type: what parses the text (default: from the field's annotation).
        choices: the allowed values.
        metavar: the value's name in ``--help``.
        more_help: text appended to the docstring's (something only the command line has).

    Raises:
        TypeError: ``name`` is not a field with a default and a docstring line, or a
            True bool has no ``--no-`` flag.
    """
    default = config_default(cls, name)
    text = config_help(cls).get(name)
    if not text:
        raise TypeError(f"{cls.__name__}'s docstring has no 'Attributes:' line for {name!r} to use as --help")
    flags = flags or (f"--{name.replace('_', '-')}",)
    text = text.rstrip(".") + (f"; {more_help}" if more_help else "")
    kwargs: dict[str, Any] = {}
    if isinstance(default, bool):
        if default:
            if len(flags) != 1 or not flags[0].startswith("--no-"):
                raise TypeError(f"{cls.__name__}.{name} defaults to True: give one --no-NAME flag to turn it off")
            kwargs.update(action="store_false", dest=flags[0][len("--no-"):].replace("-", "_"))
        else:
            kwargs.update(action="store_true")
        text += f" (default: {'on' if default else 'off'})"
    else:
        kwargs.update(type=type or _scalar_type(cls, name), choices=choices, metavar=metavar)
        if default is not None and "default" not in text:
            text += f" (default: {default:g})" if isinstance(default, float) else f" (default: {default})"
    action = parser.add_argument(*flags, default=default, help=text.replace("%", "%%"), **kwargs)
    action.config_field = (cls, name)  # type: ignore[attr-defined]
    return action
