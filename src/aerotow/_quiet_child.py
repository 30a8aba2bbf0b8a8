"""Run first in every local worker process of a campaign (as its main module): the worker ignores
SIGINT, so a Ctrl-C at the terminal, which reaches every process of the foreground group, ends the
campaign through its client alone (which ends the workers), and no worker prints a traceback of
its own. Imported by nothing else."""

import signal

signal.signal(signal.SIGINT, signal.SIG_IGN)
