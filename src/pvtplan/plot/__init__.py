"""Figures: path-time planes and speed profiles (:mod:`.planes`), the sweep
panels of the paper's Fig. 7/8 (:mod:`.sweeps`), the top-down animation
(:mod:`.animation`).

Every function draws from data it is given (regions and zones are computed
by :mod:`pvtplan.regions`), into a figure or axes it is given or a new one,
and returns the figure with what it drew; none writes a file (use
:func:`pvtplan.io.save_figure`). matplotlib is imported only inside the
functions, on an Agg canvas without pyplot state, so importing pvtplan never
pulls in a GUI toolkit.
"""

from __future__ import annotations

from .animation import Animation, animate_plan
from .planes import PlanFigure, plot_plan, plot_profile
from .sweeps import SweepFigure, plot_sweep

__all__ = ["Animation", "PlanFigure", "SweepFigure", "animate_plan", "plot_plan", "plot_profile", "plot_sweep"]
