"""A campaign's progress as its user sees it: a rich bar on a terminal, status lines otherwise (a
log file, a pipe), each with runs done, ok and failed, elapsed and remaining time."""

from __future__ import annotations

import contextlib
import sys
import time

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

#: Seconds between two status lines when stderr is not a terminal (a log file, a pipe).
STATUS_EVERY_S = 5.0


def _clock(seconds: float) -> str:
    h, rest = divmod(round(seconds), 3600)
    m, sec = divmod(rest, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class StatusLines:
    """What a campaign does, for a stderr that is not a terminal (the rich bar draws only on
    one): a line as each stage starts (cluster, warm-up, runs), then one at least every
    ``STATUS_EVERY_S`` seconds from a daemon thread, whatever the main thread waits on: runs
    done / total, ok and failed, elapsed, estimated remaining."""

    def __init__(self, total: int, stream=None, every: float = STATUS_EVERY_S) -> None:
        import threading

        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self.t0 = time.perf_counter()
        self.stage = "starting"
        self.ok = self.failed = 0
        self.running = False
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._tick, daemon=True, name="aerotow-status")

    def say(self, text: str) -> None:
        with self._lock:
            self.stream.write(f"campaign: {text}\n")
            self.stream.flush()

    def line(self) -> str:
        elapsed = time.perf_counter() - self.t0
        if not self.running:
            return f"{self.stage}, {_clock(elapsed)} elapsed"
        done = self.ok + self.failed
        left = _clock(elapsed / done * (self.total - done)) if done else "unknown"
        return (
            f"{done} of {self.total} runs done ({self.ok} ok, {self.failed} failed), "
            f"{_clock(elapsed)} elapsed, about {left} remaining"
        )

    def _tick(self) -> None:
        while not self._stop.wait(self.every):
            with contextlib.suppress(Exception):  # a closed stream: stay silent
                self.say(self.line())

    def start(self, stage: str) -> None:
        self.stage = stage
        self.say(stage)
        self._thread.start()

    def runs_started(self) -> None:
        self.t0 = time.perf_counter()
        self.running = True
        self.say(self.line())

    def update(self, ok: int, failed: int) -> None:
        self.ok, self.failed = ok, failed

    def stop(self, final: bool = False) -> None:
        self._stop.set()
        if final and self.running:
            self.say(self.line())


def progress_bar(enabled: bool) -> Progress | None:
    """A rich bar of runs done on stderr, when asked and stderr is a terminal; else None."""
    if not enabled or not sys.stderr.isatty():
        return None
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[detail]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
