"""What the start-up and the user's run were made faster with gives the same results: the log
reader without pandas reads the same values, run.png drawn on blank panels has the same pixels,
the external forces with their drag kernel bound once add the same forces, and the CLI's
garbage-collection switch changes nothing outside the program (bench/startup.py measures the
speed; bench/digests.py the logs bit for bit)."""

from __future__ import annotations

import gc
import textwrap

import mujoco
import numpy as np
import pyarrow as pa
import pytest

from aerotow.sim.log import float_values
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario
from tests.fresh_python import fresh_python


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A 3 s hover (robots flying) and 3 s of the free oscillation (robots held: the spectrum
    panel), with their logs."""
    root = tmp_path_factory.mktemp("startup")
    out = {}
    for name in ("hover", "free-oscillation"):
        run(load_scenario(name), root / name, progress=False, duration=3.0)
        out[name] = root / name
    return out


@pytest.mark.parametrize(
    "values",
    [
        pa.chunked_array([pa.array([1.0, None, 3.0]), pa.array([4.5, None, -2.0])]),
        pa.array([1, 2, None, -7], type=pa.int32()),
        pa.array([0.5, 1.5, None, 3.5, 4.5]).slice(1, 3),
        pa.array([7, 8, 9], type=pa.int64()),
        pa.array([], type=pa.float64()),
    ],
)
def test_float_values_match_pyarrow(values):
    """Chunks, nulls (NaN), integers, a slice's offset, empty: the values pyarrow's own
    conversion gives (which imports pandas)."""
    want = np.asarray(values.to_numpy(zero_copy_only=False), dtype=float)
    got = float_values(values)
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, want)


def test_log_reader_reads_the_file_and_imports_no_pandas(runs):
    """The checked reader gives the columns pyarrow reads, and loads no pandas for them."""
    log = runs["hover"] / "log.parquet"
    code = textwrap.dedent(
        f"""
        import sys
        import numpy as np
        import pyarrow.parquet as pq
        from aerotow.sim.folders import read_parquet_log
        table = read_parquet_log({str(log)!r})
        assert "pandas" not in sys.modules, "the reader imported pandas"
        with pq.ParquetFile({str(log)!r}) as f:
            ref = f.read()
        assert table.column_names == ref.column_names
        for name in ref.column_names:  # (pyarrow's own conversion, pandas and all, from here)
            a = table.column(name).to_numpy()
            assert np.array_equal(a, ref.column(name).to_numpy()), name
        print("ok")
        """
    )
    stdout = fresh_python(code)
    assert stdout.strip() == "ok"


@pytest.mark.parametrize("name", ["hover", "free-oscillation"])
def test_figure_on_blank_panels_has_the_same_pixels(runs, name):
    """run.png drawn on the panels its process built while waiting (``blank_run_figure``) is the
    figure built from nothing, pixel for pixel (flying robots, and held ones with the spectrum)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from aerotow.report.run_figures import blank_run_figure, run_figure

    def pixels(fig):
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba()).copy()

    log = runs[name] / "log.parquet"
    fresh = pixels(run_figure(log, "t"))
    blank = pixels(run_figure(log, "t", figure=blank_run_figure()))
    assert fresh.shape == blank.shape
    assert np.array_equal(fresh, blank)
    # and not trivially: another title changes pixels
    assert not np.array_equal(fresh, pixels(run_figure(log, "other title")))


def test_external_forces_add_the_drag_of_apply_quadratic_drag():
    """The forces with the drag kernel's arguments bound once add what
    ``mjcf.apply_quadratic_drag`` adds, bit for bit, in a moving state."""
    from aerotow.sim.disturbances import ExternalForces
    from aerotow.sim.mjcf import apply_quadratic_drag
    from aerotow.sim.sensors import noise_streams
    from aerotow.sim.setup import setup

    sc = load_scenario("hover")
    s = setup(sc)
    assert s.index.has_quadratic_drag
    m, ix = s.model, s.index
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    d.qpos[:] += 0.01 * rng.normal(size=m.nq)
    d.qvel[:] = rng.normal(size=m.nv)
    mujoco.mj_forward(m, d)
    forces = ExternalForces(s.disturbances, s.team.n, noise_streams(0)[2], 0.01, ix)
    forces.apply(d, ix.payload_body, ix.robot_body, 0.0, True)
    got = d.xfrc_applied.copy()
    d.xfrc_applied[:] = 0.0
    apply_quadratic_drag(d, ix)
    assert np.abs(got).max() > 0
    assert np.array_equal(got, d.xfrc_applied)


def test_cli_collection_switch_only_in_the_program():
    """In a process that only imports the CLI (a test, a library user) garbage collection is
    left alone; in the program it is off until the modules are loaded, then on again."""
    import aerotow.cli as cli

    assert gc.isenabled()
    with cli.loading():
        assert gc.isenabled()
    cli.loaded()
    assert gc.isenabled()
    code = (
        "import sys, gc; sys.argv = ['aerotow']; import aerotow.cli as c; a = gc.isenabled(); "
        "c.loaded(); b = gc.isenabled(); gc.disable()\n"
        "with c.loading():\n    inside = gc.isenabled()\n"
        "print(a, b, inside, gc.isenabled())"
    )
    stdout = fresh_python(code)
    assert stdout.split() == ["False", "True", "False", "True"]


@pytest.mark.parametrize("name", ["hover", "free-oscillation"])
def test_figure_process_draws_sent_panels_as_plot_run(runs, name, tmp_path):
    """The figure's process, sent the panels' series (``run_panels``), gives the bytes
    ``plot_run`` writes here, flying and with the robots held (the spectrum); the series survive
    the message bit for bit."""
    from aerotow.report import FigureProcess
    from aerotow.report.run_figures import plot_run, run_panels
    from aerotow.report.run_panels import RunPanels

    log = runs[name] / "log.parquet"
    panels = run_panels(log, "t")
    back = RunPanels.from_message(panels.to_message())
    for key in ("time", "pos", "ang", "rot_err", "tension", "robot_err", "spectra"):
        a, b = getattr(panels, key), getattr(back, key)
        assert (a is None) == (b is None), key
        if a is not None:
            assert np.asarray(a).tobytes() == b.tobytes() and a.shape == b.shape, key
    assert back.phases == panels.phases and back.title == panels.title
    here = plot_run(log, tmp_path / "here.png", "t")
    with FigureProcess() as fp:
        there = fp.draw(log, tmp_path / "there.png", "t")
    assert there.read_bytes() == here.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here.png", "there.png"]


def test_figure_process_loads_no_run_reader():
    """While it waits, the figure's process has loaded matplotlib and the panels' code but
    neither pyarrow, pydantic, YAML nor the simulator's modules (the caller reads the run)."""
    code = textwrap.dedent(
        """
        import sys
        import aerotow.report.figure_process as fp
        fp._load()
        heavy = ("pyarrow", "pydantic", "yaml", "aerotow.sim", "aerotow.io", "aerotow.model")
        print("matplotlib.figure" in sys.modules, sorted(m for m in heavy if m in sys.modules))
        """
    )
    stdout = fresh_python(code)
    assert stdout.strip() == "True []"
