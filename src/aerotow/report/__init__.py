"""Report layer: figures and tables from statics results and runs (matplotlib, no pyplot state),
the 3D replay (replay.py) and the HTML reports (html.py). Names are imported
on first use (matplotlib loads only for a figure)."""

from aerotow._lazy import lazy_exports

_MODULES = {
    "aerotow.report.direct_figures": ["plot_equilibria", "table_markdown", "table_rows"],
    "aerotow.report.figure_process": ["FigureProcess"],
    "aerotow.report.run_figures": ["plot_run", "run_figure", "swing_spectrum"],
    "aerotow.report.workspace_figures": ["boundary_points", "plot_workspace", "workspace_figure"],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
