"""Report layer: figures and tables from statics results (matplotlib, no pyplot state)."""

from aerotow.report.direct_figures import plot_equilibria, table_markdown, table_rows
from aerotow.report.run_figures import plot_run
from aerotow.report.workspace_figures import boundary_points, plot_workspace

__all__ = [
    "boundary_points",
    "plot_equilibria",
    "plot_run",
    "plot_workspace",
    "table_markdown",
    "table_rows",
]
