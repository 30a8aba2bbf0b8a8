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
    """Bad input or an impossible request; the message is one line meant for a person."""


class InfeasibleError(AerotowError):
    """A well-formed request that no configuration can satisfy; says which bound binds."""


def fmt(value: Any) -> str:
    """Short one-line rendering of a value for an error message."""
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
