"""YAML at the edge: parse with line numbers in errors, and pydantic errors as one line."""

from __future__ import annotations

import yaml
from pydantic import ValidationError

from aerotow.errors import AerotowError, fmt


def parse_yaml(text: str, source: str) -> object:
    """yaml.safe_load with a one-line error naming the file, line and column."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or "cannot parse"
        raise AerotowError(f"{source}: malformed YAML{where}: {problem}") from None


def pydantic_message(err: ValidationError, source: str) -> str:
    """The first validation error as ``source: field.path = value: reason``."""
    first = err.errors()[0]
    msg = first["msg"].removeprefix("Value error, ")
    if not first["loc"] and first["type"] == "value_error":
        return f"{source}: {msg}"  # a check across fields names its fields itself
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    value = first.get("input")
    shown = fmt(value) if isinstance(value, (int, float, list)) else repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return f"{source}: {loc} = {shown}: {msg}"
