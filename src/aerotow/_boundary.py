"""Argument checks at the public boundary of a package (``aerotow.sim``, ``aerotow.statics``).

A public function reached through its package (``from aerotow.statics import wrench_matrix``) is
wrapped once, when first imported, by ``checked``: before it runs, every argument is checked
against its annotation and the shapes its docstring gives, with the CLI's one-line errors
(``function: name = value: why``), so a wrong type, shape or a NaN never reaches numpy, scipy or
MuJoCo as a deep error. The modules' own functions stay unwrapped: the library calls them
millions of times with arrays it made itself, and pays nothing for these checks.

Checks, from the annotation (the text, as ``from __future__ import annotations`` leaves it):

* ``np.ndarray`` (also ``float | np.ndarray``): numbers only (not text, not booleans), finite,
  within ``aerotow.io.MAX_COMPONENT``; ``shapes`` gives the trailing axes a parameter needs
  (``("n", 3)``: n rows of three, the same n across parameters), the leading (batch) axes of all
  of them must broadcast;
* ``float``, ``int``, ``bool``, ``str``: the type (a whole number for int, never a bool for a
  number), finite;
* a class (``Team``, ``Pose``, ``Limits``, ...): an instance of it;
* ``| None``: None passes.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from aerotow.errors import AerotowError, fmt

#: Largest absolute value of an array element at the boundary: a thousand times the bound of every
#: input file (1e6), so positions derived from those (a robot a cable away from a payload at 1e6 m)
#: pass, and squares and sums stay far from overflow.
MAX_ABS = 1e9
#: Largest absolute value of a scalar number (durations, masses, bounds; the functions bound
#: them further where they mean something physical).
MAX_SCALAR = 1e12
#: Ranges of the parameters that mean the same in every function, by name: a mass of 5e-324 kg
#: or a gravity of 0 is no statics problem (a residual relative to m g divides by zero).
RANGES: dict[str, tuple[float, float, str]] = {
    "mass": (1e-6, 1e6, "kg"),
    "gravity": (1e-3, 1e3, "m/s^2"),
}

_SIMPLE = {"float", "int", "bool", "str"}


def _shown(value: Any) -> str:
    try:
        text = (
            fmt(value) if isinstance(value, (int, float, list, tuple, np.ndarray)) else repr(value)
        )
    except (TypeError, ValueError, OverflowError):
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= 60 else text[:57] + "..."


def _alternatives(annotation: str) -> list[str]:
    return [a.strip() for a in annotation.replace("Optional[", "").rstrip("]").split("|")]


def _resolve(name: str, func: Callable, names: dict[str, type]) -> type | None:
    """The class an annotation names: given by the package (``names``: the classes its functions
    take, imported there, at its own rank or lower), else from the function's module."""
    obj = names.get(name) or func.__globals__.get(name)
    return obj if isinstance(obj, type) else None


class _Check:
    """What one parameter accepts."""

    def __init__(
        self,
        annotation: str,
        func: Callable,
        shape: tuple | None,
        bounds: tuple | None = None,
        names: dict[str, type] | None = None,
    ):
        alts = _alternatives(annotation) if isinstance(annotation, str) else []
        self.none_ok = "None" in alts
        # an array itself (a tuple or list of arrays is left to the function)
        self.array = any(a in ("np.ndarray", "ndarray", "numpy.ndarray") for a in alts)
        self.simple = [a for a in alts if a in _SIMPLE]
        self.classes = [
            c
            for a in alts
            if a not in _SIMPLE and "[" not in a and "ndarray" not in a and a != "None"
            for c in [_resolve(a.split("[")[0], func, names or {})]
            if c is not None
        ]
        self.opaque = (
            not alts
            or any(a in ("Any", "object") for a in alts)
            or (
                not self.array
                and not self.simple
                and len(self.classes) < len([a for a in alts if a != "None"])
            )
        )
        self.shape = shape
        self.bounds = bounds

    def __call__(self, where: str, name: str, value: Any, sizes: dict, batches: list) -> None:
        def bad(why: str) -> AerotowError:
            return AerotowError(f"{where}: {name} = {_shown(value)}: {why}")

        if value is None:
            if self.none_ok or self.opaque:
                return
            raise bad("is required (None given)")
        if self.classes and isinstance(value, tuple(self.classes)):
            return
        if "bool" in self.simple and isinstance(value, (bool, np.bool_)):
            return
        if "str" in self.simple and isinstance(value, (str, os.PathLike)):
            return  # a name or a path: the functions that take one read both
        if self.classes and "Path" in {c.__name__ for c in self.classes} and isinstance(value, str):
            return
        numeric = self.array or "float" in self.simple or "int" in self.simple
        if numeric:
            if isinstance(value, (bool, np.bool_)):
                raise bad("a yes/no value where a number is needed")
            if isinstance(value, (str, bytes, dict, set)) or callable(value):
                raise bad(
                    f"must be a number{' or an array of numbers' if self.array else ''}, "
                    f"not {type(value).__name__}"
                )
            if not self.array:
                if "int" in self.simple and "float" not in self.simple:
                    if not isinstance(value, (int, np.integer)):
                        raise bad(f"must be a whole number, not {type(value).__name__}")
                    return
                if not isinstance(value, (int, float, np.integer, np.floating)):
                    raise bad(f"must be a number, not {type(value).__name__}")
                if not math.isfinite(float(value)) or abs(float(value)) > MAX_SCALAR:
                    raise bad(f"must be a finite number within +-{MAX_SCALAR:g}")
                self._range(np.asarray(float(value)), bad)
                return
            self._array(value, bad, sizes, batches, name)
            return
        if self.opaque:
            return
        wanted = [*self.simple, *(c.__name__ for c in self.classes)]
        raise bad(f"must be {' or '.join(wanted)}, not {type(value).__name__}")

    def _range(self, arr: np.ndarray, bad) -> None:
        if self.bounds is None or not arr.size:
            return
        lo, hi, unit = self.bounds
        if np.min(arr) < lo or np.max(arr) > hi:
            raise bad(f"must be in [{lo:g}, {hi:g}] {unit}")

    def _array(self, value, bad, sizes: dict, batches: list, name: str) -> None:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as err:
            raise bad(f"not an array of numbers ({' '.join(str(err).split())[:60]})") from None
        if arr.dtype == object or arr.dtype.kind not in "iuf":
            if arr.dtype.kind == "b":
                raise bad("yes/no values where numbers are needed")
            raise bad("must hold numbers only (a ragged or mixed list?)")
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise bad("contains NaN or inf")
        if arr.size and np.max(np.abs(arr)) > MAX_ABS:
            raise bad(f"holds values beyond +-{MAX_ABS:g}")
        self._range(arr, bad)
        if self.shape is None:
            return
        need = self.shape
        if arr.ndim < len(need):
            raise bad(f"has shape {arr.shape}; needs (..., {', '.join(map(str, need))})")
        tail = arr.shape[arr.ndim - len(need) :]
        for want, got in zip(need, tail, strict=True):
            if isinstance(want, str):
                if sizes.setdefault(want, (got, name))[0] != got:
                    other = sizes[want]
                    raise bad(f"has {got} rows where {other[1]} has {other[0]}")
            elif want != got:
                raise bad(f"has shape {arr.shape}; needs (..., {', '.join(map(str, need))})")
        batches.append((name, arr.shape[: arr.ndim - len(need)]))


def checked(
    func: Callable,
    shapes: dict[str, tuple] | None = None,
    where: str | None = None,
    names: dict[str, type] | None = None,
):
    """``func`` with its arguments checked first (see the module docstring). shapes: parameter ->
    trailing axes (ints, or names that must agree across parameters); names: the classes the
    annotations name (the package's own imports: nothing here imports upward)."""
    sig = inspect.signature(func)
    shapes = shapes or {}
    checks = {
        name: _Check(p.annotation, func, shapes.get(name), RANGES.get(name), names)
        for name, p in sig.parameters.items()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }
    label = where or func.__name__

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            bound = sig.bind(*args, **kwargs)
        except TypeError as err:
            raise AerotowError(f"{label}: {err}") from None
        sizes: dict = {}
        batches: list = []
        for name, value in bound.arguments.items():
            check = checks.get(name)
            if check is not None:
                check(label, name, value, sizes, batches)
        if len(batches) > 1:
            # the leading (batch) axes: every argument's must broadcast to those of the first
            # array argument, which set the shape of the result
            shown = ", ".join(f"{n} {b}" for n, b in batches)
            try:
                full = np.broadcast_shapes(*(b for _, b in batches))
            except ValueError:
                raise AerotowError(f"{label}: batch shapes do not broadcast ({shown})") from None
            if full != tuple(batches[0][1]):
                raise AerotowError(
                    f"{label}: batch shapes ({shown}) must broadcast to {batches[0][0]}'s "
                    f"{tuple(batches[0][1])}"
                )
        return func(*bound.args, **bound.kwargs)

    wrapper.__aerotow_checked__ = True
    return wrapper
