"""The ``aerotow`` command line's entry point: signals, exit codes, one error line.

Every command has ``--help``. ``--json`` prints exactly one JSON object on stdout. Bad input ends
with one ``error: ...`` line on stderr and exit status 2, never a traceback. Ctrl-C ends a command
with status 130 and SIGTERM with 143, each with one ``interrupted: ...`` line naming what was
interrupted (a run keeps its log). The commands are registered in ``aerotow.cli.app``.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading

import typer

from aerotow.cli.app import app
from aerotow.errors import AerotowError

__all__ = ["app", "main", "run"]


def main(argv: list[str] | None = None) -> int:
    """Entry point: runs the typer app and turns bad input into one error line."""
    from aerotow.sim.interrupts import raise_terminated

    # the commands never render: MuJoCo need not load an OpenGL backend (a tenth of a second)
    os.environ.setdefault("MUJOCO_GL", "disable")
    # from here on Ctrl-C raises KeyboardInterrupt and SIGTERM Terminated (a run keeps its log)
    saved = {}
    if threading.current_thread() is threading.main_thread():
        for sig, handler in (
            (signal.SIGINT, signal.default_int_handler),
            (signal.SIGTERM, raise_terminated),
        ):
            saved[sig] = signal.signal(sig, handler)
    try:
        return _main(argv)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _main(argv: list[str] | None) -> int:
    from aerotow.cli import exit_on_interrupt, loaded

    with exit_on_interrupt():  # an interrupt while these load: one line, not a traceback
        from typer._click.exceptions import NoArgsIsHelpError

        from aerotow.cli.guard import check_arity, printable_streams, stdout_closed
        from aerotow.sim.interrupts import Terminated

        printable_streams()
        cmd = typer.main.get_command(app)
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        check_arity(cmd, args)
        # click's own context and invoke, not typer's ``main``: that turns a KeyboardInterrupt
        # (Terminated too) into Exit(130) before it reaches the handler below
        with cmd.make_context("aerotow", args) as ctx:
            loaded()  # the parser's modules: garbage collection resumes for the command
            code = cmd.invoke(ctx)
    except AerotowError as err:
        sys.stderr.write(f"error: {' '.join(str(err).split())}\n")
        return 2
    except BrokenPipeError:
        return stdout_closed()
    except NoArgsIsHelpError as err:
        # `aerotow` (or `aerotow scenarios`) alone: the help, as --help prints it
        sys.stdout.write(err.ctx.get_help() + "\n")
        return 0
    except OSError as err:
        # a file system refusal not caught where it happened (disk full, a path that vanished)
        from aerotow.io import os_error_message

        sys.stderr.write(f"error: {' '.join(os_error_message(err).split())}\n")
        return 2
    except MemoryError:
        sys.stderr.write("error: out of memory; ask for a smaller problem\n")
        return 2
    except typer.Exit as err:
        return err.exit_code
    except typer.TyperException as err:
        # typer's own parser errors (unknown option, wrong number of values, bad type)
        message = err.format_message() if hasattr(err, "format_message") else str(err)
        sys.stderr.write(f"error: {' '.join(message.split())}\n")
        return int(getattr(err, "exit_code", 2))
    except (typer.Abort, KeyboardInterrupt, EOFError) as err:
        sys.stderr.write(f"interrupted: {_command_name(cmd, args)}\n")
        # an Abort raised for an interrupt has the signal as its cause
        return 143 if isinstance(err, Terminated) or isinstance(err.__cause__, Terminated) else 130
    return code if isinstance(code, int) else 0


def _command_name(cmd, args: list[str]) -> str:
    """``aerotow`` and the (sub)command names that lead ``args`` (what an interrupt stopped)."""
    words = ["aerotow"]
    for a in args:
        commands = getattr(cmd, "commands", None)
        if not isinstance(commands, dict) or a not in commands:
            break
        cmd = commands[a]
        words.append(a)
    return " ".join(words)


def run() -> None:
    """Console-script wrapper: exit with ``main``'s status."""
    code = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        from aerotow.cli.guard import stdout_closed

        code = stdout_closed()
    # everything is written and closed: the collections while the interpreter shuts down would
    # only walk the objects numba, MuJoCo and pydantic left (a tenth of a second after a run)
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
