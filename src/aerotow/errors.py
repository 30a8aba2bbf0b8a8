"""Errors raised for bad input.

Every message is one line that names the field, the offending value and the reason, so the CLI can
print it as it is and a script can log it without a traceback.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from aerotow._lazy import LazyModule

if TYPE_CHECKING:
    import numpy as np
else:
    np = LazyModule("numpy")  # errors are raised where numpy is loaded; importing them is free


class AerotowError(ValueError):
    """Bad input or an impossible request; the message is one line meant for a person.

    The message reads ``FIELD = VALUE: why`` (or ``SOURCE: FIELD ...`` for a file), so the CLI
    prints it as it is and a script can log it without a traceback. It subclasses ``ValueError``
    so that callers that already catch bad values catch it too.
    """


class InfeasibleError(AerotowError):
    """A well-formed request that no configuration can satisfy; says which bound binds.

    Raised, for example, when no tensions within the limits hold a pose
    (``aerotow.statics.allocate``): the input is valid, the physics refuses it. Catch it apart
    from ``AerotowError`` to tell "try another pose or limit" from "fix the input".
    """


def fmt(value: Any) -> str:
    """Short one-line rendering of a value for an error message."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(value)
    arr = np.asarray(value)
    if arr.ndim == 0:
        try:
            return f"{float(arr):.6g}"
        except (TypeError, ValueError):
            return str(value)
    flat = np.array2string(arr, precision=4, separator=", ", threshold=12)
    return " ".join(flat.split())


def fail(field: str, value: Any, reason: str, cls: type[AerotowError] = AerotowError) -> None:
    """Raise ``cls`` with the standard ``field = value: reason`` message."""
    raise cls(f"{field} = {fmt(value)}: {reason}")


def require_finite(field: str, value: Any) -> np.ndarray:
    """Return ``value`` as a float array, or fail if it holds NaN or inf."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        fail(field, value, "is not a number or array of numbers")
    if not np.all(np.isfinite(arr)):
        fail(field, value, "contains NaN or inf")
    return arr


def check_number(
    field: str,
    value: Any,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as a float, or fail naming the field, the value and the allowed interval.

    lo, hi: bounds (None: unbounded on that side); lo_open, hi_open: exclude the bound itself.
    NaN and inf are always refused.
    """
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        fail(field, value, "must be a number")
    if not np.isfinite(v):
        fail(field, v, "must be a finite number (NaN and inf are refused)")
    below = lo is not None and (v <= lo if lo_open else v < lo)
    above = hi is not None and (v >= hi if hi_open else v > hi)
    if below or above:
        unit_text = f" {unit}" if unit else ""
        if lo is not None and hi is not None:
            interval = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        elif lo is not None:
            interval = f"{'>' if lo_open else '>='} {lo:g}"
        else:
            interval = f"{'<' if hi_open else '<='} {hi:g}"
        fail(field, v, f"must be {interval}{unit_text}")
    return v


def check_int(field: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int within [lo, hi], or fail naming the field, value and interval."""
    if isinstance(value, bool) or int(value) != value:
        fail(field, value, "must be a whole number")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        span = (
            f"in [{lo}, {hi}]"
            if lo is not None and hi is not None
            else (f">= {lo}" if lo is not None else f"<= {hi}")
        )
        raise AerotowError(f"{field} = {v}: must be {span}")
    return v


def memory_budget() -> int:
    """Bytes one request may use: half of this machine's physical memory (8 GiB if unknown)."""
    import os

    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (OSError, ValueError, AttributeError):
        return 8 << 30


def human_bytes(n: float) -> str:
    """1536 -> '1.5 KiB'."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def check_memory(field: str, value: Any, need: float, what: str) -> None:
    """Fail up front when a request would need more than ``memory_budget()`` bytes.

    need: bytes the request would allocate; what: what they are for (in the message)."""
    budget = memory_budget()
    if need > budget:
        fail(
            field,
            value,
            f"{what} would need {human_bytes(need)}; the limit is {human_bytes(budget)} "
            "(half this machine's memory)",
        )
