"""Guards of the command line that run before typer parses anything: options of several numbers
checked for their count, output streams that print any path, and a closed stdout pipe."""

from __future__ import annotations

import contextlib
import os
import sys

from aerotow.errors import AerotowError


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _numeric(p) -> bool:
    """An option whose values are all numbers (click's float and integer types, ranges too); an
    option of other values (``--export FORMAT DIR``) is left to click."""
    import typing

    ann = getattr(getattr(p, "type_descriptor", None), "annotation", None)
    if ann is None:
        return True
    for alt in (ann, *typing.get_args(ann)):  # the tuple, or the tuple of an Optional
        if typing.get_origin(alt) is tuple:
            return all(t in (int, float) for t in typing.get_args(alt))
    return True


def check_arity(cmd, argv: list[str]) -> None:
    """Options that take several numbers (--pose X Y Z ROLL PITCH YAW, ...): count the numbers
    that follow each one, so five or seven values are named as such instead of click reading the
    next option as a number or a stray negative number as an option."""
    # typer vendors its own click: look at commands and parameters by what they have
    i = 0
    while isinstance(getattr(cmd, "commands", None), dict) and i < len(argv):
        sub = cmd.commands.get(argv[i])
        if sub is None:
            if argv[i].startswith("-"):
                i += 1
                continue
            return
        cmd, i = sub, i + 1
    if isinstance(getattr(cmd, "commands", None), dict):
        return
    arity = {
        name: p
        for p in cmd.params
        if p.param_type_name == "option" and p.nargs > 1 and _numeric(p)
        for name in p.opts
    }
    has_arguments = any(p.param_type_name == "argument" for p in cmd.params)
    for k in range(i, len(argv)):
        if argv[k] == "--":
            return
        p = arity.get(argv[k])
        if p is None:
            continue
        got = []
        for tok in argv[k + 1 :]:
            if not _is_number(tok):
                break
            got.append(tok)
        if len(got) < p.nargs or (len(got) > p.nargs and not has_arguments):
            what = f" {p.metavar}" if p.metavar else ""
            shown = " ".join(got[: p.nargs + 3]) + (" ..." if len(got) > p.nargs + 3 else "")
            raise AerotowError(
                f"{argv[k]} takes {p.nargs} numbers{what}; got {len(got)}"
                + (f": {shown}" if got else "")
            )


def printable_streams() -> None:
    # paths and names typed by a user may hold bytes that are not UTF-8 (surrogates in Python):
    # print them as escapes rather than fail while reporting
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="backslashreplace")


def stdout_closed() -> int:
    # the reader went away (`aerotow ... | head`): not an error of ours; exit as a shell would
    # report SIGPIPE, without a word, and keep Python from failing again on the final flush
    with contextlib.suppress(OSError, ValueError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 141
