"""scipy's compiled routines loaded without their packages.

Importing a scipy package (``scipy.interpolate``, ``scipy.spatial``, ``scipy.optimize``) runs its
``__init__``, which imports most of scipy and parses hundreds of docstrings: 0.3-0.5 CPU-s
each, where a command needs one or two compiled functions. ``compiled_module(name, check)``
loads the extension module ``name`` (e.g. ``scipy.interpolate._dierckx``) from scipy's
installation on its own (milliseconds), runs ``check`` on it (a call with a known answer, so a
scipy whose routine takes other arguments is refused instead of called wrongly) and registers
it under its name, so a later import of its package uses the same module; the outcome is kept
for the process (one load and one check per routine). The callers call
the routines with the arguments scipy's own Python code gives them, so the results are scipy's
to the bit (their tests compare them with the public functions), and fall back to the public
functions where this returns None.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

_cache: dict[str, ModuleType | None] = {}


def compiled_module(name: str, check: Callable[[ModuleType], object]) -> ModuleType | None:
    """scipy's extension module ``name`` loaded without its package and checked, or None where
    it cannot be found, loaded or fails ``check`` (the caller then uses scipy's public API);
    the first call's outcome for ``name`` serves every later one."""
    if name not in _cache:
        _cache[name] = _load(name, check)
    return _cache[name]


def _load(name: str, check: Callable[[ModuleType], object]) -> ModuleType | None:
    mod = sys.modules.get(name)
    loaded = mod is None
    try:
        if mod is None:
            spec = importlib.util.find_spec("scipy")
            assert spec is not None and spec.origin is not None
            rel = name.split(".")[1:]
            folder = Path(spec.origin).parent.joinpath(*rel[:-1])
            (path,) = [p for p in folder.glob(rel[-1] + ".*") if p.suffix in (".so", ".pyd")]
            loader = importlib.machinery.ExtensionFileLoader(name, str(path))
            mspec = importlib.util.spec_from_file_location(name, path, loader=loader)
            assert mspec is not None
            mod = importlib.util.module_from_spec(mspec)
            loader.exec_module(mod)
        check(mod)
    except Exception:  # another layout of scipy: the public functions
        return None
    if loaded:
        sys.modules[name] = mod
    return mod
