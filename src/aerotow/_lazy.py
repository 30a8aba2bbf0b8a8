"""Imports on use: a package names what it exports and from which module, and each name is
imported the first time it is used (so ``import aerotow`` or a command's start loads only what
that command needs; ``aerotow --help`` loads no numerical library but numpy)."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(
    package: str,
    namespace: dict,
    exports: dict[str, str],
    wrap: Callable[[str, object], object] | None = None,
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package whose public ``name`` lives in module
    ``exports[name]``; an imported name is cached in ``namespace`` (the package's globals).
    wrap: ``wrap(name, value)`` is what the package exports instead (e.g. the function with its
    arguments checked, ``aerotow._boundary``)."""

    def getattr_(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        if wrap is not None:
            value = wrap(name, value)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return getattr_, dir_


class LazyModule:
    """A module imported on first attribute access: ``np = LazyModule("numpy")`` at the top of a
    module whose functions use numpy, so importing it (e.g. for ``--help``) does not."""

    def __init__(self, name: str):
        self._name = name
        self._module = None

    def __getattr__(self, attr: str):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)
