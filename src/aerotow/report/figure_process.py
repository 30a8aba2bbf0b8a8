"""A run's figure drawn by a second Python process that starts before the run.

Importing the plotting stack (matplotlib and the figure code) takes about as long as simulating a
10 s hover. ``FigureProcess()`` starts ``python -m aerotow.report.figure_process`` at once: it
imports matplotlib and the panels' code (``run_panels``: numpy and matplotlib only, no reader of
runs), and builds the figure's empty panels (``run_panels.blank_run_figure``; not when the request
is already waiting by then), while the caller sets up and runs the simulation on another core.
Then ``draw`` reads the run in the caller, where the reader is loaded
(``run_figures.run_panels``), and sends the panels' series as one JSON line on the child's
standard input; the child draws them and answers with one JSON line, the PNG's bytes, which the
caller writes (a temporary file, then a rename). A log too long to send
(``MAX_SENT_ROWS``) is read by the child itself, which then writes the file. What is left after
the run is reading the log and drawing the data: what the user waits for beyond the run itself
(``bench/startup.py``). Closing it without a request (the run failed or was interrupted) ends it
and writes nothing.

The caller owns the process: Ctrl-C reaches both (the terminal signals the whole process group),
and this process ignores it, so that the caller alone decides; the caller ends it with SIGTERM,
on which a figure half-written is removed; a caller that dies closes this process's input, which
ends it. On a single core the two processes take turns and nothing is
gained; where no process can be started the figure is drawn in the caller's process.
"""

from __future__ import annotations

import gc
import json
import os
import signal
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

from aerotow.errors import AerotowError

if TYPE_CHECKING:
    from aerotow.report.timeline import Phase


#: Log rows up to which the caller sends the panels' series (a few hundred bytes a row) and
#: writes the PNG the child draws; beyond, the child reads the log and writes the file itself.
MAX_SENT_ROWS = 100_000


class FigureProcess:
    """A second Python process that imports the plotting stack now and draws one run figure later.

    Importing matplotlib and the figure code takes about as long as simulating a 10 s hover, so
    ``FigureProcess()`` starts ``python -m aerotow.report.figure_process`` at once, to import
    while the caller simulates on another core; ``draw`` then sends it one request. Use it as a
    context manager, or call ``close``: closing it without a request ends it and writes nothing.
    Where no process can be started, ``draw`` plots in the caller's process.
    """

    def __init__(self) -> None:
        import aerotow

        env = dict(os.environ)
        # the child imports aerotow from where this process did (a checkout on sys.path, say)
        root = str(Path(aerotow.__file__).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        try:
            self._proc: subprocess.Popen | None = subprocess.Popen(
                [sys.executable, "-m", __name__],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
        except OSError:
            self._proc = None

    def draw(
        self,
        log_path: str | Path,
        png: str | Path,
        title: str = "",
        phases: list[Phase] | None = None,
    ) -> Path:
        """Write the figure of the run whose log is ``log_path`` to ``png`` and wait for it.

        The same figure as ``plot_run`` (the same bytes), written to a temporary file and renamed:
        this process reads the run, the child draws it. One request per process: after ``draw``
        the process has ended.

        Args:
            log_path: the run's ``log.parquet`` (its folder's summary.json and scenario.yaml are
                read too, if present).
            png: the PNG file to write.
            title: the figure's title ("": the scenario's name).
            phases: the run's phases to shade (None: from the scenario).

        Returns:
            path: the PNG written.

        Raises:
            AerotowError: the figure could not be drawn or written (the child's one-line error),
                or the process failed (its last line of stderr, or its exit status); without a
                process (none could be started), the errors of ``plot_run``.
        """
        from aerotow.report.run_figures import plot_run, run_panels

        if self._proc is None:
            return plot_run(log_path, png, title, phases=phases)
        try:
            # read here, where the reader is loaded: the child only draws (``run_panels``)
            panels = run_panels(log_path, title, phases=phases)
        except Exception as err:
            self.close()
            if isinstance(err, AerotowError):
                raise
            raise AerotowError(f"{png}: {type(err).__name__}: {err}") from None
        if len(panels.time) <= MAX_SENT_ROWS:
            request: dict = {"panels": panels.to_message(), "png": str(png)}
        else:  # a long log: the child reads it itself (and writes the file)
            request = {
                "log": str(log_path),
                "png": str(png),
                "title": title,
                "phases": None if phases is None else [asdict(p) for p in phases],
            }
        proc, self._proc = self._proc, None
        try:
            out, err = proc.communicate(json.dumps(request) + "\n")
        except BaseException:  # interrupted while it draws: stop it (it removes the partial file)
            _end(proc)
            raise
        lines = out.strip().splitlines()
        reply = json.loads(lines[-1]) if lines else {}
        if "png_b64" in reply:
            import base64

            from aerotow.io import atomic_write

            data = base64.b64decode(reply["png_b64"])
            return atomic_write(Path(png), lambda f: f.write(data))
        if "ok" in reply:
            return Path(reply["ok"])
        if "error" in reply:
            raise AerotowError(reply["error"])
        why = (err.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise AerotowError(f"{png}: the figure process failed: {why}")

    def close(self) -> None:
        """End the process if it is still waiting (nothing is written)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            _end(proc)

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _end(proc: subprocess.Popen) -> None:
    """Stop the child if it still runs: SIGTERM (it removes a half-written figure), then, if it
    has not ended within two seconds, SIGKILL."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.communicate(timeout=2.0)
        except subprocess.TimeoutExpired:
            proc.kill()
    proc.communicate()


def _terminated(signum: int, frame: object) -> None:
    # raised where the figure is being written: atomic_write removes its temporary file
    raise SystemExit(128 + signum)


def _png(fig) -> str:
    """The figure as PNG bytes (``plot_run``'s settings), base64."""
    import base64
    import io

    buf = io.BytesIO()
    # zlib level 1, as plot_run: a third of the encoding time for a file 5% larger
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})
    return base64.b64encode(buf.getvalue()).decode()


def _input_waiting() -> bool:
    """Whether the caller has written (or closed) this process's input already."""
    import select

    try:
        return bool(select.select([sys.stdin], [], [], 0.0)[0])
    except (OSError, ValueError):  # no pollable input: wait for it as usual
        return False


def _load():
    """What the child loads while the run goes on: matplotlib, the panels' code and PIL's PNG
    encoder (the caller reads the run and sends the series: no pyarrow, pydantic or scenario
    schemas here). Returns ``RunPanels``, ``blank_run_figure`` and ``draw_run_panels``."""
    import matplotlib.backends.backend_agg
    import matplotlib.figure  # noqa: F401
    import PIL.PngImagePlugin  # noqa: F401

    from aerotow.report.run_panels import RunPanels, blank_run_figure, draw_run_panels

    return RunPanels, blank_run_figure, draw_run_panels


def _serve() -> int:
    """The child: import, wait for one request, draw, answer."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller decides, and ends this process
    signal.signal(signal.SIGTERM, _terminated)
    # no garbage collection walks the modules while they load (they live as long as this process)
    gc.disable()
    RunPanels, blank_run_figure, draw_run_panels = _load()
    # the empty panels make the draw after the run cheaper, but building them takes longer than
    # they save: only while nothing is asked yet (a request already waiting, the run of a short
    # scenario done first, is drawn at once on a new figure: the same pixels, test)
    blank = None if _input_waiting() else blank_run_figure()
    gc.freeze()  # what is loaded and built stays out of the collections while it draws
    gc.enable()
    line = sys.stdin.readline()
    if not line:
        return 0
    req: dict = {}
    try:
        req = json.loads(line)
        if "panels" in req:
            reply = {"png_b64": _png(draw_run_panels(RunPanels.from_message(req["panels"]), blank))}
        else:  # a log to read here (a long one), and the file to write
            from aerotow.report.run_figures import plot_run
            from aerotow.report.timeline import Phase

            phases = None if req["phases"] is None else [Phase(**p) for p in req["phases"]]
            png = plot_run(req["log"], req["png"], req["title"], phases=phases, figure=blank)
            reply = {"ok": str(png)}
    except AerotowError as err:
        reply = {"error": str(err)}
    except Exception as err:  # one line back to the caller, not a traceback in this process
        reply = {"error": f"{req.get('png', 'run.png')}: {type(err).__name__}: {err}"}
    sys.stdout.write(json.dumps(reply) + "\n")
    sys.stdout.flush()
    # the figure is written and renamed: skip the interpreter's shutdown (matplotlib's objects
    # would take a tenth of a second to collect while the caller waits)
    os._exit(0)


def _main() -> None:
    """Serve, then end without the interpreter's shutdown, also when SIGTERM stopped the figure
    (``_terminated``; the half-written file is removed by then): collecting matplotlib's objects
    took up to a second on a loaded machine, past the caller's two seconds before SIGKILL."""
    try:
        code = _serve()
    except SystemExit as err:
        code = err.code if isinstance(err.code, int) else 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # the caller closed the pipes
        pass
    os._exit(code)


if __name__ == "__main__":
    _main()
