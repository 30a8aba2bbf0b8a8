"""A run's (or a campaign's) output folder, taken for its whole life: a lock file
(``.aerotow.lock``, holding the pid, under an advisory ``flock`` that the kernel releases when the
process ends, however it ends) so a second run or campaign into the same folder is refused, naming
the first; then the previous run's outputs are removed, so the folder never holds a mix of two
runs (``clear_outputs``; a campaign keeps its finished runs, which it resumes)."""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from aerotow.errors import AerotowError

LOCK = ".aerotow.lock"
#: every file a run (and ``aerotow simulate``) writes into its folder, and the pages made of it
OUTPUTS = (
    "log.parquet",
    "log.partial.arrows",
    "summary.json",
    "scenario.yaml",
    "run.png",
    "replay.html",
    "report.html",
)
#: every file ``aerotow plan`` writes into its folder, and the pages made of it
PLAN_OUTPUTS = (
    "plan.parquet",
    "plan.json",
    "plan.png",
    "scenario.yaml",
    "replay.html",
    "report.html",
)
#: the files that say which kind of result a folder holds
MARKERS = {
    "run": ("log.parquet", "log.partial.arrows", "summary.json"),
    "plan": ("plan.parquet", "plan.json"),
    "campaign": ("results.parquet", "campaign.json", "campaign.yaml"),
}


def held_kind(folder: str | Path) -> tuple[str, str] | None:
    """(kind, the file that shows it) of the result ``folder`` holds: run, plan or campaign; None
    for a folder without one."""
    folder = Path(folder)
    for kind, names in MARKERS.items():
        for name in names:
            if (folder / name).is_file():
                return kind, name
    return None


_held: dict[Path, list[int]] = {}  # folder -> [lock fd, depth]: re-entrant within a process


def _os_error(folder: Path, err: OSError) -> AerotowError:
    return AerotowError(f"--out {folder}: cannot use it as the run's folder: {err.strerror}")


@contextmanager
def claim(folder: str | Path, kind: str | None = None, option: str = "--out") -> Iterator[Path]:
    """Hold ``folder`` for a run (created if missing); re-entrant in one process. A folder held by
    another live process is refused with one line naming its pid (every writer of a result
    folder takes it: simulate, plan, campaign, replay, report). kind: the result about to be
    written (run, plan, campaign): a folder holding another kind is refused (a folder holds
    one kind of result). option: how the folder was given, for the messages."""
    folder = Path(folder)
    key = folder.resolve()
    if key in _held:
        _held[key][1] += 1
        try:
            yield folder
        finally:
            _held[key][1] -= 1
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _os_error(folder, err) from None
    path = folder / LOCK
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise _os_error(folder, err) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise AerotowError(
                f"{option} {folder}: another aerotow command (pid {other}) is writing there; "
                "wait for it to end or choose another folder"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed the file as we opened it: take the new one
    if kind is not None:
        held = held_kind(folder)
        if held is not None and held[0] != kind:
            path.unlink(missing_ok=True)
            os.close(fd)
            raise AerotowError(
                f"{option} {folder}: holds a {held[0]} ({held[1]}); a {kind} there would mix "
                f"with it: choose another folder"
            )
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    _held[key] = [fd, 1]
    try:
        yield folder
    finally:
        del _held[key]
        try:
            path.unlink(missing_ok=True)
        finally:
            os.close(fd)


def clear_outputs(folder: Path, names: tuple[str, ...] = OUTPUTS) -> None:
    """Remove what an earlier run (or plan: ``PLAN_OUTPUTS``) left in ``folder``: only the files
    it writes, the pages made of them included, so nothing of the earlier one stays beside the
    new one."""
    for name in names:
        (folder / name).unlink(missing_ok=True)
