"""Command-line interface (typer); wiring only, no physics here.

Until ``main`` runs (while the command's modules load), Ctrl-C and SIGTERM end the process at
once with status 130 / 143 and one line, not a traceback: nothing has been started yet.

While the program starts, automatic garbage collection is off: the hundreds of thousands of
objects the modules create (numba's and pydantic's registries, typer's parameters) live as long
as the process, and the collections that walk them again and again as they accumulate took
about an eighth of ``aerotow simulate``'s CPU time (measured against collection on). Once they
are loaded they are frozen out of later collections (``gc.freeze``) and collection resumes
(``loaded``)."""

import gc
import os
import signal
import sys
from contextlib import contextmanager


def _early(signum, frame) -> None:
    sys.stderr.write("interrupted\n")
    sys.stderr.flush()
    os._exit(143 if signum == signal.SIGTERM else 130)


# only as the program itself (the console script, or ``python -m aerotow.cli.main``), never
# when a library user, another program or a test imports the CLI
_orig = getattr(sys, "orig_argv", [])
_program = (sys.argv and os.path.basename(sys.argv[0]) == "aerotow") or (
    "-m" in _orig and "aerotow.cli.main" in _orig
)
if _program and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _early)
    signal.signal(signal.SIGTERM, _early)
if _program:
    gc.disable()  # until ``loaded`` (the module's docstring)


def loaded() -> None:
    """The modules are loaded: what they made is frozen out of later collections and automatic
    garbage collection resumes. In the program only (a library user's or a test's process is
    left as it is)."""
    if _program:
        gc.freeze()
        gc.enable()


@contextmanager
def loading():
    """Automatic garbage collection off while a command loads its own modules (the program's
    start-up, again: the objects they make live as long as the process), then ``loaded``."""
    if not _program:
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        loaded()


@contextmanager
def exit_on_interrupt():
    """While a command only loads (modules, its input), Ctrl-C and SIGTERM end the process at once
    with one line: an interrupt raised inside an import can be swallowed or turned into another
    error by the module being loaded. Main thread only; elsewhere nothing changes."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {sig: signal.signal(sig, _early) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
