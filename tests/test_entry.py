"""The command line's entry point: SIGTERM acts as Ctrl-C does in every command, exiting 143
(SIGINT 130) with one stderr line naming what was interrupted, never a traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from aerotow.cli.main import _command_name
from aerotow.sim import load_run

from .test_runs import _stream_bytes, _wait

CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "aerotow.cli.main", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        # a test runner may ignore SIGINT in its children: the command must see it as a user would
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_to_a_running_simulation(tmp_path, sig):
    """The user's run with its figure process (no --no-plot): a signal while it steps ends it
    with 143 / 130 and one line naming the log kept; the log and summary are complete."""
    out = tmp_path / "run"
    proc = _start("simulate", "hover", "--duration", "60", "--out", str(out))
    # the first block of the log (500 rows, 0.3 MB) is written: the run is stepping
    _wait(proc, lambda: _stream_bytes(out) > 300_000)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == CODES[sig], err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted: ") and "Traceback" not in err
    assert str(out / "log.parquet") in lines[0]
    log, summary = load_run(out)
    assert summary.interrupted and 0 < summary.sim_time_s < 60 and summary.log_rows == len(log)
    assert not (out / "run.png").exists()  # no figure of an interrupted run


def test_sigterm_in_a_command_that_does_not_catch_it(tmp_path):
    """A command with no interrupt handling of its own (a long connectivity study): SIGTERM,
    once it computes, exits 143 with the one line of the entry point, naming the command."""
    proc = _start("connectivity", "--grid", "201", "--angles", "41", "--json")
    # the study imports numpy, numba and the statics before it computes: give it time to start
    time.sleep(6.0)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 143, err
    assert err.splitlines() == ["interrupted: aerotow connectivity"], err
    assert out == b""


def test_the_interrupt_line_names_the_command():
    from typer.main import get_command

    from aerotow.cli.app import app

    cmd = get_command(app)
    assert _command_name(cmd, ["scenarios", "list", "--json"]) == "aerotow scenarios list"
    assert _command_name(cmd, ["simulate", "hover", "--out", "x"]) == "aerotow simulate"
    assert _command_name(cmd, ["--help"]) == "aerotow"


def test_help_does_not_load_numpy(tmp_path: Path):
    """``aerotow --help`` builds every command group without numpy, YAML or pydantic (the
    start-up bar: heavy imports stay inside the commands)."""
    code = (
        "import sys; from aerotow.cli.main import main; main(['--help']);"
        "bad = [m for m in ('numpy', 'yaml', 'pydantic', 'mujoco') if m in sys.modules];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


# A real SIGINT delivered inside code run by exec() of a string (where dataclasses, typing and
# pydantic build their methods while they import: where Ctrl-C often meets a command's imports).
# "cli": inside a command of the real app, the interrupt left for the CLI to catch, and the
# process ends through ``aerotow.cli.main.run``; "exit" (the control): caught at once, then plain
# ``sys.exit(0)``. Both under ``python -m``, as the campaign tests start the CLI.
_PROBE = """
import os, signal, sys

def interrupted_inside_an_exec():
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    os.kill(os.getpid(), signal.SIGINT)  # pending until the exec'd code unblocks it
    exec("import signal\\nsignal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})\\n"
         "while True: pass")

signal.signal(signal.SIGINT, signal.default_int_handler)  # whatever the test runner left
if sys.argv[1] == "cli":
    from aerotow.cli.main import app, run
    app.command("probe")(interrupted_inside_an_exec)
    sys.argv = ["aerotow", "probe"]
    run()
try:
    interrupted_inside_an_exec()
except KeyboardInterrupt:
    sys.stderr.write("caught\\n")
sys.exit(0)
"""


def test_an_interrupt_caught_after_an_exec_keeps_the_exit_status(tmp_path):
    """The campaign's flaky Ctrl-C (-2 after its one line): CPython marks a KeyboardInterrupt
    that left an exec'd string as unhandled, caught later or not, and under ``python -m`` kills
    itself with SIGINT at exit. The control shows this interpreter does; the CLI exits 130 with
    its one line all the same."""
    (tmp_path / "probe.py").write_text(textwrap.dedent(_PROBE))
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent / "src")}

    def probe(how: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "probe", how],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            timeout=60,
        )

    control = probe("exit")
    assert control.stderr == b"caught\n", control.stderr
    assert control.returncode == -signal.SIGINT, (
        f"exit {control.returncode}: this Python no longer ends a process whose Ctrl-C was "
        "caught after an exec with SIGINT; aerotow.cli.main._forget_interrupt_mark can go"
    )
    cli = probe("cli")
    assert cli.stderr == b"interrupted: aerotow probe\n", cli.stderr.decode()[-1000:]
    assert cli.returncode == 130
