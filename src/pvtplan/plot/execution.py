"""Figures of closed-loop executions (:mod:`pvtplan.execute`): the makespan
distribution against the plan's, and when the supervisor held which robot."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..errors import InvalidInput
from .common import new_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..execute import ExecutionReport

__all__ = ["plot_execution", "plot_makespans", "plot_waiting"]

_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")


def _label(report: ExecutionReport) -> str:
    if report.label:
        return report.label
    return "supervisor" if report.supervisor else "timetable only"


_DASHES = ("-", "--", ":", "-.")


def plot_makespans(reports: Sequence[ExecutionReport], ax: Axes | None = None) -> Figure:
    """The distribution of the executed makespan of each report (the fraction
    of runs finished by each time), the plan's makespan as a dashed line, each
    report's median and 95th percentile marked; runs with a collision are
    counted in the legend, runs that never finished (deadlock) leave their
    curve below 1."""
    if not reports:
        raise InvalidInput("plot_makespans needs at least one report")
    fig, ax = _axes(ax, 6.0, 3.8)
    plan = reports[0].plan_makespan
    hi = plan
    for k, rep in enumerate(reports):
        colour = _COLOURS[k % len(_COLOURS)]
        ms = np.sort(rep.makespan[np.isfinite(rep.makespan)])
        if ms.size:
            hi = max(hi, float(ms[-1]))
            frac = np.arange(1, ms.size + 1) / rep.runs
            # wider lines first, each its own dash: equal distributions stay visible
            ax.step(np.r_[plan, ms], np.r_[0.0, frac], where="post", color=colour,
                    lw=max(2.6 - 0.7 * k, 1.0), ls=_DASHES[k % len(_DASHES)],
                    label=f"{_label(rep)}: median {np.median(ms):.1f} s, "
                          f"collisions in {rep.n_collisions} of {rep.runs} runs")
            for q, style in ((0.5, "o"), (0.95, "^")):
                x = rep.makespan_quantile(q)
                if x is not None:
                    ax.plot([x], [q], marker=style, color=colour, ms=5, ls="none")
    ax.axvline(plan, color="0.3", ls="--", lw=1.0, label=f"plan: {plan:.1f} s")
    ax.set_xlim(plan - 0.02 * max(hi - plan, 1.0), hi + 0.05 * max(hi - plan, 1.0))
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("makespan (s)")
    ax.set_ylabel("fraction of runs finished")
    ax.grid(True, color="0.9", lw=0.6)
    ax.legend(fontsize=7, loc="lower right")
    faults = ", ".join(reports[0].faults) or "no faults"
    ax.set_title(f"makespan of each run ({faults}); o median, ^ 95th percentile", fontsize=8, loc="left")
    return fig


def plot_waiting(report: ExecutionReport, ax: Axes | None = None) -> Figure:
    """When the supervisor held each robot: per robot (rows) and second
    (columns), the fraction of runs in which it was held."""
    fig, ax = _axes(ax, 6.0, 0.8 + 0.28 * len(report.ids))
    prof = report.wait_profile
    if prof.size == 0:
        prof = np.zeros((1, len(report.ids)))
    t = report.wait_times
    half = 0.5 * (t[1] - t[0]) if t.size > 1 else 0.5
    extent = (float(t[0] - half) if t.size else 0.0, float(t[-1] + half) if t.size else 1.0,
              len(report.ids) - 0.5, -0.5)
    im = ax.imshow(prof.T, aspect="auto", origin="upper", extent=extent, cmap="Reds", vmin=0.0,
                   vmax=max(float(prof.max()), 1e-9), interpolation="nearest")
    ax.set_yticks(range(len(report.ids)))
    ax.set_yticklabels(report.ids, fontsize=7)
    ax.axvline(report.plan_makespan, color="0.3", ls="--", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_title(f"held by the supervisor ({_label(report)}): fraction of runs; total "
                 f"{float(report.waiting.sum(axis=1).mean()):.1f} s per run on average", fontsize=8, loc="left")
    fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
    return fig


def plot_execution(reports: Sequence[ExecutionReport], axes: Sequence[Axes] | None = None) -> Figure:
    """Both figures: the makespan distributions of ``reports``, and the waiting
    of the first report with the supervisor on (if any)."""
    if not reports:
        raise InvalidInput("plot_execution needs at least one report")
    held = next((r for r in reports if r.supervisor), None)
    panels = 2 if held is not None else 1
    if axes is None:
        height = 3.8 + (0.8 + 0.28 * len(reports[0].ids) if held is not None else 0.0)
        fig = new_figure(7.0, height)
        rows = [3.8] + ([0.8 + 0.28 * len(reports[0].ids)] if held is not None else [])
        axes = list(fig.subplots(panels, 1, squeeze=False, gridspec_kw={"height_ratios": rows})[:, 0])
    elif len(axes) < panels:
        raise InvalidInput(f"plot_execution needs {panels} axes, got {len(axes)}")
    fig = plot_makespans(reports, axes[0])
    if held is not None:
        plot_waiting(held, axes[1])
    return fig


def _axes(ax: Axes | None, width: float, height: float) -> tuple[Figure, Axes]:
    if ax is not None:
        figure = ax.figure
        return figure, ax  # type: ignore[return-value]
    fig = new_figure(width, max(height, 1.5))
    return fig, fig.add_subplot(1, 1, 1)
