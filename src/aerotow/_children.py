"""Child processes that end with their parent: a forked or spawned helper (the OMPL planner's
child) asks the kernel for SIGKILL when the thread that started it dies, so a parent killed
outright (SIGKILL, where no handler runs) leaves nothing working on behind it. Linux's
``prctl(PR_SET_PDEATHSIG)``; elsewhere the child checks its parent once and otherwise relies on
its pipe to the parent."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable

_PR_SET_PDEATHSIG = 1

# a helper's niceness: where the helpers and the caller want more cores than there are, the
# caller's own steps (the user's critical path) go first and the helpers take what is left
# (nice 10 weighs about a tenth of nice 0); while the caller waits for them they run at full speed
HELPER_NICE = 10


def end_with_parent(parent_pid: int) -> None:
    """Call first in a child: it gets SIGKILL when its parent dies; a parent already gone (it died
    before this call) ends the child at once."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(1)


class Helper:
    """One call of ``fn`` in a process forked now, which first runs ``preload`` (its imports)
    while the caller works on (on another core): a command's finishing steps (its figure, its slower summaries)
    then start with their imports done and run beside the caller's own steps.

    ``submit(*args)`` sends the arguments (pickled) and returns at once; ``result()`` waits for
    ``fn(*args)``'s value, or raises its exception (an exception that cannot be pickled comes back
    as ``RuntimeError`` with its message); ``close()`` ends the process (nothing run when nothing
    was submitted). Where no process can be forked (or the child died before the request), ``fn``
    runs in the caller's process at ``result()``. Ctrl-C is the caller's: the child ignores it,
    and a caller killed outright takes the child along (``end_with_parent``)."""

    def __init__(self, fn: Callable, preload: Callable[[], object] | None = None) -> None:
        import multiprocessing as mp

        self._fn, self._args, self._done = fn, None, False
        try:
            ctx = mp.get_context(_start_method())
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(
                target=_helper_child, args=(child, fn, preload, os.getpid()), daemon=True
            )
            self._proc.start()
            child.close()
        except (OSError, ValueError):
            self._proc = None

    def submit(self, *args) -> None:
        """Start ``fn(*args)`` in the child (or, without one, keep the arguments for ``result``)."""
        self._args = args
        if self._proc is not None and self._proc.is_alive():
            try:
                self._conn.send(args)
                return
            except (OSError, ValueError):
                pass
        self._stop()

    def result(self) -> object:
        """``fn(*args)``'s value (waits for the child), or its exception raised here."""
        if self._args is None:
            raise RuntimeError("Helper.result: nothing submitted")
        if self._proc is None:
            return self._fn(*self._args)
        try:
            kind, value = self._conn.recv()
        except EOFError:
            code = self._proc.exitcode
            self._stop()
            raise RuntimeError(f"the helper process died (exit code {code})") from None
        except BaseException:  # interrupted while waiting: the child is of no more use
            self._stop()
            raise
        self._proc.join(5)
        self._stop()
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        """End the child if it still waits or runs (what it was writing is its own to clean)."""
        if self._proc is None:
            return
        if self._proc.is_alive():
            with contextlib.suppress(OSError, ValueError):
                self._conn.send(None)  # "nothing to do": it ends at once
            self._proc.join(0.5)
        self._stop()

    def _stop(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.is_alive():
            proc.terminate()  # SIGTERM: raised in the child, a temporary file is removed
            proc.join(2)
            if proc.is_alive():
                proc.kill()
                proc.join()
        self._conn.close()

    def __enter__(self) -> Helper:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _start_method() -> str:
    """``fork`` (the child starts with the caller's imports), unless this process already runs
    OpenMP or TBB threads (numba's threading layer, started by a parallel kernel, e.g. in a test
    session or a notebook): libgomp terminates a forked child that uses OpenMP in turn (the
    direct problem's kernels do), so then ``spawn`` (``fn`` and ``preload`` must be importable
    by name)."""
    numba = sys.modules.get("numba")
    if numba is None:
        return "fork"
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run: no threads yet
        return "fork"
    return "fork" if layer == "workqueue" else "spawn"


def _helper_child(conn, fn: Callable, preload: Callable | None, parent_pid: int) -> None:
    import pickle

    end_with_parent(parent_pid)
    with contextlib.suppress(OSError):
        os.nice(HELPER_NICE)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller decides about Ctrl-C
    signal.signal(signal.SIGTERM, _terminated)
    try:
        if preload is not None:  # the point of the process: imported while the caller works
            with contextlib.suppress(Exception):  # fn then meets the failure and reports it
                preload()
        args = conn.recv()
        if args is None:
            return
        try:
            reply = ("ok", fn(*args))
        except Exception as err:  # back to the caller, not a traceback here
            reply = ("error", err)
            try:
                pickle.dumps(err)
            except Exception:
                reply = ("error", RuntimeError(f"{type(err).__name__}: {err}"))
        conn.send(reply)
    except (EOFError, OSError, SystemExit):
        pass
    finally:
        os._exit(0)  # skip the inherited interpreter's teardown


def _terminated(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)
