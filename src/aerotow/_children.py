"""Child processes that end with their parent: a forked or spawned helper (the OMPL planner's
child) asks the kernel for SIGKILL when the thread that started it dies, so a parent killed
outright (SIGKILL, where no handler runs) leaves nothing working on behind it. Linux's
``prctl(PR_SET_PDEATHSIG)``; elsewhere the child checks its parent once and otherwise relies on
its pipe to the parent."""

from __future__ import annotations

import os
import signal
import sys

_PR_SET_PDEATHSIG = 1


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
