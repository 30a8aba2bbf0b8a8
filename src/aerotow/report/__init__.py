"""Report layer: figures and tables (matplotlib, no pyplot state), the 3D replay (replay.py) and the
HTML reports (html.py)."""

from aerotow.report.direct_figures import plot_equilibria, table_markdown, table_rows
from aerotow.report.run_figures import plot_run, run_figure, swing_spectrum
from aerotow.report.workspace_figures import boundary_points, plot_workspace, workspace_figure

__all__ = [
    "boundary_points",
    "plot_equilibria",
    "plot_run",
    "plot_workspace",
    "run_figure",
    "swing_spectrum",
    "table_markdown",
    "table_rows",
    "workspace_figure",
]
