"""Command-line interface (typer); wiring only, no physics here.

Until ``main`` runs (while the command's modules load), Ctrl-C and SIGTERM end the process at
once with status 130 / 143 and one line, not a traceback: nothing has been started yet."""

import os
import signal
import sys


def _early(signum, frame) -> None:
    sys.stderr.write("interrupted\n")
    sys.stderr.flush()
    os._exit(143 if signum == signal.SIGTERM else 130)


# only as the program itself (the console script, or ``python -m aerotow.cli.main`` while its
# package loads), never when a library user or a test imports the CLI
_program = os.path.basename(sys.argv[0]) if sys.argv else ""
if _program in ("aerotow", "-m") and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _early)
    signal.signal(signal.SIGTERM, _early)
