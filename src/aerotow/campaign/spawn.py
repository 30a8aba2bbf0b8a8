"""How a campaign's local worker processes start: spawned through a wrapper that ignores SIGINT,
with ``aerotow._quiet_child`` as their main module instead of the user's script (which spawn would
otherwise re-run in each)."""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

_QUIET_CHILD = "aerotow._quiet_child"  # in the package root: nothing heavy imported first


@contextlib.contextmanager
def main_hidden_from_spawn() -> Iterator[None]:
    """Worker processes are spawned, and spawn re-runs the parent's main module in each: a script
    without an ``if __name__ == "__main__"`` guard would start its campaign again there, and one
    read from stdin (``python -``, path '<stdin>') cannot be found at all. The tasks live in
    aerotow, not in the script: while the cluster lives (restarted workers spawn too), each
    worker runs ``aerotow._quiet_child`` as its main module instead, which makes the
    worker ignore SIGINT (a Ctrl-C reaches every process of the terminal's group; the client
    alone ends the campaign, and no worker prints a KeyboardInterrupt traceback)."""
    main = sys.modules.get("__main__")
    with _spawned_ignoring_sigint():
        if main is None:
            yield
        else:
            with _main_replaced(main):
                yield


@contextlib.contextmanager
def _spawned_ignoring_sigint() -> Iterator[None]:
    """Spawned processes start through a two-line shell wrapper that ignores SIGINT before it
    runs Python (an ignored signal stays ignored through exec, and Python then leaves it so), so
    a worker ignores Ctrl-C from its very first instruction, before ``_quiet_child`` runs."""
    import multiprocessing.spawn as mp_spawn
    import shlex
    import tempfile

    if os.name != "posix" or not os.path.exists("/bin/sh"):
        yield
        return
    folder = tempfile.mkdtemp(prefix="aerotow-spawn-")
    wrapper = Path(folder) / "python"
    wrapper.write_text(f"#!/bin/sh\ntrap '' INT\nexec {shlex.quote(sys.executable)} \"$@\"\n")
    wrapper.chmod(0o755)
    before = mp_spawn.get_executable()
    mp_spawn.set_executable(str(wrapper))
    try:
        yield
    finally:
        mp_spawn.set_executable(before)
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def _main_replaced(main) -> Iterator[None]:
    """``main`` seen by spawn as the module ``_QUIET_CHILD`` (its path hidden)."""
    from importlib.machinery import ModuleSpec

    missing = object()
    path = main.__dict__.get("__file__", missing)
    spec = main.__dict__.get("__spec__", missing)
    if path is not missing:
        del main.__file__
    main.__spec__ = ModuleSpec(_QUIET_CHILD, None)
    try:
        yield
    finally:
        if path is not missing:
            main.__file__ = path
        if spec is missing:
            del main.__spec__
        else:
            main.__spec__ = spec
