"""Ctrl-C (SIGINT) and SIGTERM: a run stops at its next event and keeps its log.

Outside a run's stepping both raise at once (``KeyboardInterrupt``; ``Terminated`` for SIGTERM,
so a command can exit 143 instead of 130). While a run holds ``Interrupts`` with ``deferred`` set,
a signal only marks it and the run's loop stops at the next event: no exception lands in the
middle of a log write, and none can be swallowed by a library (the mark stays).
"""

from __future__ import annotations

import signal
import threading


class Terminated(KeyboardInterrupt):
    """Stopped by SIGTERM (handled as Ctrl-C is: what was done is kept).

    A ``KeyboardInterrupt``, so code that catches Ctrl-C catches it too; a separate class so a
    command can exit 143 (SIGTERM) instead of 130 (Ctrl-C). ``aerotow.sim.run`` raises it after
    writing the log so far and the summary (``interrupted: true``).
    """


def raise_terminated(signum, frame) -> None:
    """A SIGTERM handler that raises ``Terminated`` (what the CLI installs)."""
    raise Terminated()


# handlers a run may replace for its duration (a caller's own handlers are left in place)
_REPLACEABLE = {
    signal.SIGINT: (signal.default_int_handler,),
    signal.SIGTERM: (signal.SIG_DFL, raise_terminated),
}


class Interrupts:
    """Installed in the main thread over Python's default handlers (and the CLI's); elsewhere,
    or under a caller's own handlers (e.g. a campaign's Dask workers), nothing is replaced and a
    ``KeyboardInterrupt`` raised there is caught by the run as an interrupt."""

    def __init__(self):
        self.signum: int | None = None
        self.deferred = False
        self._saved: dict[int, object] = {}

    def exception(self) -> KeyboardInterrupt:
        return Terminated() if self.signum == signal.SIGTERM else KeyboardInterrupt()

    def check(self) -> None:
        """Raise the interrupt a signal marked, if any."""
        if self.signum is not None:
            raise self.exception()

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
        if not self.deferred:
            raise self.exception()

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig, replaceable in _REPLACEABLE.items():
                if any(signal.getsignal(sig) is h for h in replaceable):
                    self._saved[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)
