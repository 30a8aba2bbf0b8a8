"""Report layer: figures and tables from statics results and runs (matplotlib, no pyplot state),
the 3D replay (replay.py) and the HTML reports (html.py). Names are imported
on first use (matplotlib loads only for a figure)."""

from typing import TYPE_CHECKING

from aerotow._lazy import lazy_exports

if TYPE_CHECKING:  # the lazy map's names, for type checkers and editors (a test keeps
    # them the same; F401: they are exported, through __all__, not used here)
    from aerotow.report.direct_figures import (  # noqa: F401
        plot_equilibria,
        table_markdown,
        table_rows,
    )
    from aerotow.report.figure_process import FigureProcess  # noqa: F401
    from aerotow.report.run_figures import plot_run, run_figure, swing_spectrum  # noqa: F401
    from aerotow.report.workspace_figures import (  # noqa: F401
        boundary_points,
        plot_workspace,
        workspace_figure,
    )

_MODULES = {
    "aerotow.report.direct_figures": ["plot_equilibria", "table_markdown", "table_rows"],
    "aerotow.report.figure_process": ["FigureProcess"],
    "aerotow.report.run_figures": ["plot_run", "run_figure", "swing_spectrum"],
    "aerotow.report.workspace_figures": ["boundary_points", "plot_workspace", "workspace_figure"],
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
