"""Report layer: figures and tables from statics results (matplotlib, no pyplot state)."""

from aerotow.report.workspace_figures import boundary_points, plot_workspace

__all__ = ["boundary_points", "plot_workspace"]
