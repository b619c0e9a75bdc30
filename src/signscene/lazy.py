"""Names a package exports but imports only on first use, so importing it stays light.

Example (a package's ``__init__.py``)::

    _LAZY = {"SceneBuilder": "signscene.fuse.builder"}
    __getattr__ = lazy_attributes(__name__, _LAZY)

``signscene.fuse.SceneBuilder`` then imports ``signscene.fuse.builder`` the first time it is
read and keeps the value in the package's namespace; any other unknown name raises
``AttributeError`` as a module's would.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(module: str, table: Mapping[str, str]) -> Callable[[str], Any]:
    """A module-level ``__getattr__`` for ``module`` that imports each name of ``table`` (name
    -> the module that defines it) on first use and caches it in ``module``'s namespace.

    Example:
        >>> get = lazy_attributes("signscene", {"DataError": "signscene.errors"})
        >>> get("DataError").__name__
        'DataError'
        >>> get("nothing")
        Traceback (most recent call last):
        ...
        AttributeError: module 'signscene' has no attribute 'nothing'
    """

    def __getattr__(name: str) -> Any:
        if name in table:
            value = getattr(importlib.import_module(table[name]), name)
            setattr(sys.modules[module], name, value)
            return value
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
