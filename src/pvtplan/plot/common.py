"""What the figure modules share: a figure on an Agg canvas, panel grids."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Resolution of every figure this package makes (save_figure writes at the figure's dpi).
DPI = 110


def new_figure(width: float, height: float, dpi: float = DPI, constrained: bool = True) -> Figure:
    """A figure of ``width`` x ``height`` inches on its own Agg canvas: no pyplot
    state and no GUI toolkit, so it can be drawn and saved from any thread."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi, layout="constrained" if constrained else None)
    FigureCanvasAgg(fig)
    return fig


def panel_grid(n: int) -> tuple[int, int]:
    """Rows and columns for ``n`` panels, as square as possible."""
    cols = max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / cols)
    return rows, cols
