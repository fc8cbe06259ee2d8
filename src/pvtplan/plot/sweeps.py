"""The sweep figures laid out like the paper's Fig. 7 (noise) and Fig. 8 (threshold)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from ..errors import InvalidInput
from .common import new_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["SweepFigure", "plot_sweep"]

_SWEPT = {"sigma": "noise intensity sigma (m/sqrt(s))", "p_eps": "conflict threshold p_eps"}
_SWEEP_PANEL_W, _SWEEP_PANEL_H = 5.0, 3.8
_METHOD_STYLE = {"prior": ("--", "s", "PRIOR"), "pcbs": ("-", "o", "P-CBS")}


@dataclass(frozen=True)
class SweepFigure:
    """What :func:`plot_sweep` drew: the figure, its panels, one line per
    series, and the markers in panel (a) for points without a solution
    (never dropped)."""

    figure: Figure
    panels: int
    series: int
    infeasible: int
    limit: int


def _value(row: Mapping[str, Any], key: str) -> float | None:
    """A number from a CSV string or a fresh value; empty, missing or NaN -> None."""
    raw = row.get(key)
    if raw is None or (isinstance(raw, str) and not raw.strip()):
        return None
    try:
        x = float(raw)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


@dataclass
class _Point:
    x: float
    status: str
    makespan: float | None
    compute: float | None
    analytic: float | None
    mc_freq: float | None
    mc_ci_hi: float | None
    mc_ci_lo: float | None
    mc_p_any: float | None
    p_eps: float | None


def _mc_estimate(row: Mapping[str, Any]) -> dict[str, float | None]:
    at = _value(row, "mc_at_analytic_peak")
    if at is not None:
        return {"mc_freq": at, "mc_ci_lo": _value(row, "mc_at_analytic_peak_ci_lo"),
                "mc_ci_hi": _value(row, "mc_at_analytic_peak_ci_hi")}
    return {"mc_freq": _value(row, "mc_worst_freq"), "mc_ci_lo": None, "mc_ci_hi": _value(row, "mc_worst_ci_hi")}


def _sweep_groups(
    rows: Sequence[Mapping[str, Any]], swept: str
) -> dict[tuple[str, int, str], list[_Point]]:
    """Rows grouped into series by (method, n, other settings that vary), sorted by the swept value."""
    varying = [k for k in ("zones", "cover", "p_eps" if swept == "sigma" else "sigma")
               if len({str(r.get(k, "")) for r in rows}) > 1]
    groups: dict[tuple[str, int, str], list[_Point]] = {}
    for k, row in enumerate(rows):
        x = _value(row, swept)
        n = _value(row, "n")
        if x is None or n is None:
            raise InvalidInput(f"sweep row {k}: needs numeric 'n' and {swept!r}, got {dict(row)!r}")
        extra = ", ".join(f"{key} {row.get(key)}" for key in varying)
        key = (str(row.get("method", "?")), int(n), extra)
        groups.setdefault(key, []).append(_Point(
            x=x,
            status=str(row.get("status", "")).strip() or "?",
            makespan=_value(row, "makespan"),
            compute=_value(row, "compute_time_s"),
            analytic=_value(row, "analytic_worst"),
            # the frequency at the analytic peak instant is the unbiased
            # estimate of the analytic value; older CSVs only have the maximum
            **_mc_estimate(row),
            mc_p_any=_value(row, "mc_p_any"),
            p_eps=_value(row, "p_eps"),
        ))
    for pts in groups.values():
        pts.sort(key=lambda p: p.x)
    return groups


def _mark_unsolved(ax: Axes, xs: Sequence[float], where: str, marker: str, colour: Any) -> None:
    """Markers pinned to the bottom (or top) edge of the axes at data x."""
    if not xs:
        return
    y = 0.03 if where == "bottom" else 0.97
    ax.plot(list(xs), [y] * len(xs), ls="none", marker=marker, ms=8, mew=2.0, color=colour,
            transform=ax.get_xaxis_transform(), clip_on=False, zorder=6)


def plot_sweep(
    rows: Sequence[Mapping[str, Any]],
    swept: str,
    title: str | None = None,
    fig: Figure | None = None,
) -> SweepFigure:
    """A sweep laid out like the paper's Fig. 7 / Fig. 8, drawn into ``fig``
    (default: a new figure sized for the panels).

    rows: sweep rows (:data:`pvtplan.experiments.COLUMNS`), values as CSV
        strings or numbers.
    swept: ``"sigma"`` (noise sweep) or ``"p_eps"`` (threshold sweep; log x).
    title: left out, one naming the swept value and the fixed one.

    Panel (a) is the makespan, panel (b) the compute time (log y), one line
    per (method, n): PRIOR dashed, P-CBS solid, one colour per n. Points
    without a solution are marked: an ``x`` at the bottom of (a) for
    ``infeasible``, a triangle at the top for ``limit``, and the same marker
    over their compute time in (b). When rows carry Monte Carlo columns, panel
    (c) shows the worst per-instant conflict frequency with its 95% upper
    bound, the analytic worst, the whole-run probability of any conflict, and
    the bound p_eps. Returns the figure and what was drawn.
    """
    if swept not in _SWEPT:
        raise InvalidInput(f"swept must be 'sigma' or 'p_eps', got {swept!r}")
    if not rows:
        raise InvalidInput("no sweep rows to plot")
    groups = _sweep_groups(rows, swept)
    has_mc = any(p.mc_freq is not None for pts in groups.values() for p in pts)
    panels = 3 if has_mc else 2

    from matplotlib import colormaps
    from matplotlib.lines import Line2D

    cmap = colormaps["tab10"]
    ns = sorted({n for _, n, _ in groups})
    colour_of = {n: cmap(k % 10) for k, n in enumerate(ns)}
    figure = fig if fig is not None else new_figure(_SWEEP_PANEL_W * panels, _SWEEP_PANEL_H)
    axes = figure.subplots(1, panels, squeeze=False)[0]
    ax_m, ax_c = axes[0], axes[1]
    log_x = swept == "p_eps"
    counts = {"infeasible": 0, "limit": 0}

    for (method, n, extra), pts in sorted(groups.items(), key=lambda kv: (kv[0][1], kv[0][0], kv[0][2])):
        ls, marker, name = _METHOD_STYLE.get(method, (":", "d", method))
        colour = colour_of[n]
        label = f"{name}, n = {n}" + (f" ({extra})" if extra else "")
        xs = [p.x for p in pts]
        # NaN breaks the line where there is no makespan, as the paper's figures do
        ax_m.plot(xs, [p.makespan if p.status == "solved" and p.makespan is not None else math.nan
                       for p in pts], ls=ls, marker=marker, ms=4, color=colour, label=label)
        ax_c.plot([p.x for p in pts if p.compute is not None],
                  [max(p.compute, 1e-4) for p in pts if p.compute is not None],
                  ls=ls, marker=marker, ms=4, color=colour, label=label)
        for status, where, unsolved_marker in (("infeasible", "bottom", "x"), ("limit", "top", "^")):
            bad = [p for p in pts if p.status == status]
            counts[status] += len(bad)
            _mark_unsolved(ax_m, [p.x for p in bad], where, unsolved_marker, colour)
            timed = [p for p in bad if p.compute is not None]
            if timed:
                ax_c.plot([p.x for p in timed], [max(p.compute or 0.0, 1e-4) for p in timed], ls="none",
                          marker=unsolved_marker, ms=8, mew=2.0, color=colour, zorder=6)
        other = [p for p in pts if p.status not in ("solved", "infeasible", "limit")]
        _mark_unsolved(ax_m, [p.x for p in other], "bottom", "X", colour)
        counts["infeasible"] += len(other)

    ax_m.set_ylabel("makespan (s)")
    ax_c.set_ylabel("compute time (s)")
    ax_c.set_yscale("log")
    handles, labels = ax_m.get_legend_handles_labels()
    for status, marker in (("infeasible", "x"), ("limit", "^")):
        if counts[status]:
            handles.append(Line2D([], [], ls="none", marker=marker, ms=8, mew=2.0, color="0.2"))
            labels.append(f"{status} ({counts[status]})")
    ax_m.legend(handles, labels, fontsize=7, loc="best")

    if has_mc:
        _mc_panel(axes[2], groups, swept, colour_of)
    xs_all = sorted({p.x for pts in groups.values() for p in pts})
    for k, ax in enumerate(axes):
        ax.set_xlabel(_SWEPT[swept])
        if log_x:
            ax.set_xscale("log")
        elif len(xs_all) <= 12:
            ax.set_xticks(xs_all)
        ax.grid(True, which="major", color="0.9", lw=0.6)
        ax.set_title(f"({'abc'[k]})", fontsize=10, loc="left")
    if title is None:
        fixed = "p_eps" if swept == "sigma" else "sigma"
        values = sorted({str(r.get(fixed, "")) for r in rows})
        title = f"makespan and compute time against {swept} ({fixed} = {', '.join(values)})"
    figure.suptitle(title, fontsize=11)
    # counted from what panel (a) really shows, so a marker that is not drawn is not counted
    shown = {m: sum(len(line.get_xdata()) for line in ax_m.get_lines() if line.get_marker() == m)
             for m in ("x", "X", "^")}
    return SweepFigure(figure=figure, panels=panels, series=len(groups), infeasible=shown["x"] + shown["X"], limit=shown["^"])


def _mc_panel(
    ax: Axes, groups: Mapping[tuple[str, int, str], Sequence[_Point]], swept: str, colour_of: Mapping[int, Any]
) -> None:
    """Panel (c): per series (colour = n as in (a); marker and line = method as
    in (a)) the Monte Carlo frequency with its 95% interval, the whole-run
    probability of any conflict (hollow triangle) and the analytic worst
    (star), each series shifted a little sideways; the legend sits below."""
    from matplotlib.lines import Line2D

    keys = sorted(groups, key=lambda k: (k[1], k[0], k[2]))
    log_x = swept == "p_eps"
    span = _span(groups)
    positive: list[float] = []
    for g, key in enumerate(keys):
        method, n, _ = key
        ls, marker, _ = _METHOD_STYLE.get(method, (":", "d", method))
        colour = colour_of[n]
        # a small sideways shift per series keeps the error bars apart
        shift = 1.0 + 0.04 * (g - (len(keys) - 1) / 2)

        def moved(x: float, shift: float = shift) -> float:
            return x * shift if log_x else x + 0.5 * (shift - 1.0) * span

        pts = [p for p in groups[key] if p.mc_freq is not None]
        if pts:
            xs = [moved(p.x) for p in pts]
            freq = [p.mc_freq or 0.0 for p in pts]
            upper = [max((p.mc_ci_hi if p.mc_ci_hi is not None else f) - f, 0.0) for p, f in zip(pts, freq)]
            lower = [max(f - (p.mc_ci_lo if p.mc_ci_lo is not None else f), 0.0) for p, f in zip(pts, freq)]
            ax.errorbar(xs, freq, yerr=[lower, upper], ls=ls, marker=marker, ms=4.5, color=colour,
                        capsize=2, lw=0.9, elinewidth=0.8, zorder=4)
            any_pts = [(x, p.mc_p_any) for x, p in zip(xs, pts) if p.mc_p_any is not None]
            if any_pts:
                ax.plot([x for x, _ in any_pts], [y for _, y in any_pts], ls="none", marker="^", ms=4.5,
                        color=colour, mfc="none", zorder=4)
            positive += [v for v in freq + [p.mc_ci_hi or 0.0 for p in pts] if v > 0]
            positive += [y for _, y in any_pts if y is not None and y > 0]
        solved = [p for p in groups[key] if p.analytic is not None]
        if solved:
            ax.plot([moved(p.x) for p in solved], [p.analytic or 0.0 for p in solved], ls="none", marker="*",
                    ms=6, color=colour, mec="black", mew=0.3, zorder=5)
            positive += [p.analytic for p in solved if p.analytic is not None and p.analytic > 0]

    every = [p for pts in groups.values() for p in pts]
    p_epss = sorted({p.p_eps for p in every if p.p_eps is not None})
    positive += [p for p in p_epss if p > 0]
    if swept == "p_eps":
        xs = sorted({p.x for p in every})
        ax.plot(xs, xs, color="tab:red", lw=1.2, ls="-.", zorder=1)
    else:
        for p_eps in p_epss:
            ax.axhline(p_eps, color="tab:red", lw=1.2, ls="-.", zorder=1)
    # symlog keeps zero frequencies (nothing observed) at 0 instead of dropping
    # them, and the axis starts a little below 0 so markers there show whole
    floor = 10.0 ** math.floor(math.log10(min(positive))) if positive else 1e-4
    ax.set_yscale("symlog", linthresh=floor, linscale=1.0)
    ax.set_ylim(-0.5 * floor, 2.0 * max(positive, default=1.0))
    ax.axhline(0.0, color="0.75", lw=0.6, zorder=0)
    ax.set_ylabel("conflict probability")
    methods = sorted({m for m, _, _ in keys}, key=lambda m: (m not in _METHOD_STYLE, m))
    handles = [Line2D([], [], color="0.2", ls=_METHOD_STYLE.get(m, (":", "d", m))[0],
                      marker=_METHOD_STYLE.get(m, (":", "d", m))[1], ms=4.5,
                      label=f"{_METHOD_STYLE.get(m, (':', 'd', m))[2]}: MC freq. at analytic peak, 95% CI")
               for m in methods]
    handles += [
        Line2D([], [], color="0.2", marker="^", mfc="none", ms=4.5, ls="none", label="MC P(any conflict in run)"),
        Line2D([], [], color="0.5", marker="*", mec="black", mew=0.3, ms=6, ls="none",
               label="analytic worst per-instant"),
        Line2D([], [], color="tab:red", ls="-.", label="p_eps" if swept == "sigma" else "p = p_eps"),
    ]
    # below the plot, where it hides no point; colours are n, as in (a)
    ax.legend(handles=handles, fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.19), ncol=2,
              frameon=False, handlelength=2.4, columnspacing=1.0)


def _span(groups: Mapping[tuple[str, int, str], Sequence[_Point]]) -> float:
    xs = [p.x for pts in groups.values() for p in pts]
    return (max(xs) - min(xs)) or 1.0

