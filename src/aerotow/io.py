"""Input and output at the edge: YAML parsed with one-line errors, pydantic's strict base and
vector types shared by every schema, and files written atomically (a temporary file beside the
target, renamed into place, so an interrupted write never leaves a half-written file)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from aerotow.errors import AerotowError, fmt

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]


class Strict(BaseModel):
    """Base of every schema: unknown keys are errors (a typo never passes silently)."""

    model_config = ConfigDict(extra="forbid")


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


def atomic_write(path: Path, writer: Callable, mode: str = "wb") -> Path:
    """Run ``writer(file)`` on a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            writer(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
