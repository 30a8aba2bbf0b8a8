"""Test helper: run code in a fresh interpreter that imports aerotow from this checkout's src/
(what a user's new process loads, with nothing imported by the tests before it)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")


def fresh_python(code: str) -> str:
    """``python -c code`` in a new process; returns its stdout (the process must exit 0)."""
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": SRC},
    )
    assert out.returncode == 0, out.stderr
    return out.stdout
