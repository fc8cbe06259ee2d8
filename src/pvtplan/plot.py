"""Figures of plans: each robot's path-time plane, and speed over time.

The only module that imports matplotlib, and only inside functions (Agg
canvas, no pyplot state), so importing pvtplan never pulls in a GUI toolkit.
Figures are rendered to memory and written with :func:`atomic_write_bytes`.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from .errors import InvalidInput
from .io import atomic_write_bytes
from .model import Box, Plan, Robot, Scenario, Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["PlanFigure", "SweepFigure", "animate_plan", "induced_regions", "obstacle_covers", "plot_plan",
           "plot_profile", "plot_sweep"]

_DPI = 110
_PANEL_W, _PANEL_H = 4.6, 3.4
_MAX_LEGEND_SOURCES = 8


@dataclass(frozen=True)
class PlanFigure:
    """What :func:`plot_plan` drew: the panel count, the shared time range,
    and per robot the boxes drawn (regions, obstacles, covers), each cut to
    its panel, and the number of exact (raw) regions shaded."""

    panels: int
    t_range: tuple[float, float]
    boxes: dict[str, tuple[Box, ...]]
    raw: dict[str, int] = field(default_factory=dict)


def obstacle_covers(scenario: Scenario) -> dict[str, list[Box]]:
    """Per robot, the covers of its known obstacles under its noise (DESIGN.md section 3).

    Without noise a cover is the obstacle itself, so risk.py is only needed
    for robots with sigma > 0.
    """
    out: dict[str, list[Box]] = {r.id: [] for r in scenario.robots}
    noisy = [r for r in scenario.robots if r.sigma > 0 and scenario.obstacles_of(r.id)]
    if noisy:
        from .risk import obstacle_cover

        for r in noisy:
            for ob in scenario.obstacles_of(r.id):
                out[r.id].extend(
                    obstacle_cover(ob.box(), r.sigma, r.t_start, scenario.safety.p_eps, scenario.safety.cover)
                )
    return out


def induced_regions(scenario: Scenario, plan: Plan) -> dict[str, list[Box]]:
    """Per robot, the boxes that the other robots' planned trajectories forbid in its plane."""
    from .coordinate.domain import RiskDomain
    from .geometry import scenario_zones

    domain = RiskDomain(scenario, scenario_zones(scenario))
    out: dict[str, list[Box]] = {}
    for rid in scenario.ids:
        boxes: list[Box] = []
        for other in domain.neighbours[rid]:
            traj = plan.trajectories.get(other)
            if traj is not None:
                boxes.extend(domain.constraint(rid, other, traj))
        out[rid] = boxes
    return out


def _robots(scenario: Scenario, robot: str | None) -> list[Robot]:
    if robot is None:
        return list(scenario.robots)
    if robot not in scenario.ids:
        raise InvalidInput(f"robot {robot!r} is not in scenario {scenario.name!r}")
    return [scenario.robot(robot)]


def _grid(n: int) -> tuple[int, int]:
    cols = max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / cols)
    return rows, cols


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    atomic_write_bytes(path, buf.getvalue())


def _samples(traj: Trajectory, per_segment: int = 24) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """Exact points of the trajectory (dense inside each parabolic segment)."""
    ts = [np.linspace(s.t, s.t_end, per_segment if s.a != 0 else 2) for s in traj.segments]
    t = np.concatenate(ts)
    return t, traj.position(t)


def _box_key(b: Box) -> tuple[float, float, float, float]:
    return (round(b.t_lo, 9), round(b.t_hi, 9), round(b.p_lo, 9), round(b.p_hi, 9))


def _clipped(b: Box, t_range: tuple[float, float], p_range: tuple[float, float]) -> Box | None:
    """``b`` cut to the panel's time and position range (infinite ends become
    the panel's edges); None when nothing of it is left to draw."""
    t_lo, t_hi = max(b.t_lo, t_range[0]), min(b.t_hi, t_range[1])
    p_lo, p_hi = max(b.p_lo, p_range[0]), min(b.p_hi, p_range[1])
    if not (t_lo < t_hi and p_lo < p_hi):
        return None
    return Box(t_lo, t_hi, p_lo, p_hi, kind=b.kind, source=b.source)


def _rect(ax: Axes, b: Box, drawn: list[Box], **style: Any) -> None:
    """Draw ``b`` cut to the axes' limits (so boxes reaching to -inf or +inf
    show up to the panel's edge); what was drawn is appended to ``drawn``."""
    from matplotlib.patches import Rectangle

    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    c = _clipped(b, (x0, x1), (y0, y1))
    if c is None:
        return
    ax.add_patch(Rectangle((c.t_lo, c.p_lo), c.t_hi - c.t_lo, c.p_hi - c.p_lo, **style))
    drawn.append(c)


def _time_range(scenario: Scenario, plan: Plan, boxes: Sequence[Box]) -> tuple[float, float]:
    """The time axis of every panel: from the first start past the last
    arrival and the last finite box end; infinite box ends are ignored."""
    t0 = min([0.0] + [r.t_start for r in scenario.robots])
    ends = [tr.arrival_time for tr in plan.trajectories.values()]
    ends += [t for b in boxes for t in (b.t_lo, b.t_hi) if math.isfinite(t)]
    t1 = max(ends, default=1.0)
    return t0, t0 + 1.05 * max(t1 - t0, 1e-9)


def _source_palette(n: int) -> list[Any]:
    """``n`` colours for the sources of induced regions, never grey (grey is
    for known obstacles): tab10 without its grey, or tab20 without its greys."""
    from matplotlib import colormaps

    if n <= 9:
        tab10 = colormaps["tab10"]
        return [tab10(k) for k in range(10) if k != 7][:max(n, 0)]
    tab20 = colormaps["tab20"]
    colours = [tab20(k) for k in range(20) if k not in (14, 15)]
    return [colours[k % len(colours)] for k in range(n)]


def _robot_palette(n: int) -> list[Any]:
    """``n`` colours for robots in animations: no grey (obstacles, faded
    robots), orange or red (zone states); tab10's seven, then their light
    tab20 variants, then round again."""
    from matplotlib import colormaps

    tab10, tab20 = colormaps["tab10"], colormaps["tab20"]
    colours = [tab10(k) for k in (0, 2, 4, 5, 6, 8, 9)] + [tab20(k) for k in (1, 5, 9, 11, 13, 17, 19)]
    return [colours[k % len(colours)] for k in range(n)]


def _panel(
    ax: Axes,
    robot: Robot,
    scenario: Scenario,
    plan: Plan,
    covers: Sequence[Box],
    regions: Sequence[Box],
    t_range: tuple[float, float],
    colours: Mapping[str, Any],
) -> list[Box]:
    """Draw one robot's path-time plane; returns the boxes drawn, as drawn (cut to the panel)."""
    length = robot.path_length
    drawn: list[Box] = []
    ax.set_xlim(*t_range)
    ax.set_ylim(-0.02 * length, 1.05 * length)
    ax.axhline(length, color="0.5", lw=0.8, ls=":")

    cover_keys = {_box_key(b) for b in covers}
    for b in regions:
        if b.empty or _box_key(b) in cover_keys:
            continue
        colour = colours.get(b.source, "tab:blue")
        label = f"induced by {b.source}" if b.kind == "robot" and b.source else f"region ({b.kind})"
        _rect(ax, b, drawn, facecolor=colour, edgecolor=colour, alpha=0.3, lw=1.0, label=label)
    for ob in scenario.obstacles_of(robot.id):
        _rect(ax, ob.box(), drawn, facecolor="0.8", edgecolor="0.35", hatch="///", lw=0.8, label="known obstacle")
    for b in covers:
        if not b.empty:
            _rect(ax, b, drawn, fill=False, edgecolor="tab:red", ls="--", lw=1.2, label="obstacle cover")

    traj = plan.trajectories.get(robot.id)
    if traj is not None:
        t, p = _samples(traj)
        ax.plot(t, p, color="black", lw=1.6, label="plan")
        ax.plot([traj.arrival_time], [traj.path_length], marker="o", color="tab:green", ms=6, zorder=5,
                label=f"arrival {traj.arrival_time:.2f} s")
        ax.axvline(traj.arrival_time, color="tab:green", lw=0.8, ls=":")
        title = f"{robot.id}: arrival {traj.arrival_time:.2f} s"
    else:
        title = f"{robot.id}: no trajectory ({plan.status})"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.set_ylabel("path position (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    if unique:
        ax.legend(list(unique.values()), list(unique.keys()), fontsize=6, loc="best")
    return drawn


def _raw_regions(
    ax: Axes, robot: Robot, scenario: Scenario, plan: Plan, t_range: tuple[float, float],
    colours: Mapping[str, Any],
) -> int:
    """Shade the exact forbidden regions in ``robot``'s plane; returns how many were non-empty."""
    from .geometry import scenario_zones
    from .risk import exact_forbidden, obstacle_forbidden

    p_eps = scenario.safety.p_eps
    ts = np.linspace(t_range[0], t_range[1], 480)
    qs = np.linspace(-0.02 * robot.path_length, 1.05 * robot.path_length, 360)
    shown = 0

    def shade(mask: np.ndarray[Any, Any], colour: Any) -> None:
        nonlocal shown
        if mask.any():
            shown += 1
            ax.contourf(ts, qs, mask.T.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.55,
                        zorder=1)

    for (a, b), zones in scenario_zones(scenario).items():
        if robot.id not in (a, b):
            continue
        other = b if a == robot.id else a
        traj = plan.trajectories.get(other)
        if traj is None:
            continue
        them = scenario.robot(other)
        for z in zones:
            shade(exact_forbidden(traj, them.sigma, z.zone_of(other), z.zone_of(robot.id), robot.sigma,
                                  robot.t_start, p_eps, ts, qs), colours.get(other, "tab:blue"))
    for ob in scenario.obstacles_of(robot.id):
        shade(obstacle_forbidden(ob.box(), robot.sigma, robot.t_start, p_eps, ts, qs), "0.55")
    return shown


def plot_plan(
    scenario: Scenario,
    plan: Plan,
    path: str | os.PathLike[str],
    robot: str | None = None,
    regions: Mapping[str, Sequence[Box]] | None = None,
    raw: bool = False,
) -> PlanFigure:
    """Write a PNG with one path-time panel per robot (or only ``robot``).

    raw: also shade the exact regions (before covering) that the other
    robots' planned trajectories forbid, {(t, q): P_i(t) P_j(q, t) > p_eps},
    and the exact noise region of each known obstacle, on a fine grid (the
    paper's Fig. 5(d) and 6 show these shapes next to their rectangles).

    Each panel shows the known obstacles (hatched grey), their noise covers
    (dashed outline), the optional ``regions`` (robot id -> boxes, e.g. from
    :func:`induced_regions`; coloured by source robot, never grey; boxes
    equal to a cover are not drawn twice), the planned trajectory and its
    arrival. Boxes are cut to the panel, so one that starts at -inf (another
    robot already in the zone at the start) or ends at +inf (a robot that
    stays in the zone) is drawn up to the panel's edge. All panels share the
    time axis. Returns what was drawn (for tests and reports).
    """
    robots = _robots(scenario, robot)
    covers = obstacle_covers(scenario)
    regions = regions or {}
    sources = sorted({b.source for boxes in regions.values() for b in boxes if b.source})
    colours = dict(zip(sources, _source_palette(len(sources))))
    every_box = [b for r in robots for b in (*covers[r.id], *regions.get(r.id, ()))]
    every_box += [ob.box() for r in robots for ob in scenario.obstacles_of(r.id)]
    t_range = _time_range(scenario, plan, every_box)

    rows, cols = _grid(len(robots))
    fig = _new_figure(_PANEL_W * cols, _PANEL_H * rows + 0.4)
    axes = fig.subplots(rows, cols, squeeze=False)
    drawn: dict[str, tuple[Box, ...]] = {}
    shaded: dict[str, int] = {}
    for k, ax in enumerate(axes.flat):
        if k >= len(robots):
            ax.set_visible(False)
            continue
        r = robots[k]
        if raw:
            shaded[r.id] = _raw_regions(ax, r, scenario, plan, t_range, colours)
        drawn[r.id] = tuple(_panel(ax, r, scenario, plan, covers[r.id], regions.get(r.id, ()), t_range, colours))
    makespan = "-" if plan.makespan is None else f"{plan.makespan:.2f} s"
    fig.suptitle(f"{plan.scenario} — {plan.method} — {plan.status}, makespan {makespan}", fontsize=11)
    _save(fig, path)
    return PlanFigure(panels=len(robots), t_range=t_range, boxes=drawn, raw=shaded)


def plot_profile(
    scenario: Scenario,
    plan: Plan,
    path: str | os.PathLike[str],
    robot: str | None = None,
) -> None:
    """Write a PNG of speed over time for every robot (or only ``robot``), with its speed limits."""
    robots = [r for r in _robots(scenario, robot) if r.id in plan.trajectories]
    fig = _new_figure(7.5, 4.0)
    ax = fig.add_subplot()
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for k, r in enumerate(robots):
        traj = plan.trajectories[r.id]
        t = [s.t for s in traj.segments] + [traj.arrival_time]
        v = [s.v for s in traj.segments] + [traj.v_arrival]
        colour = cmap(k % 10)
        ax.plot(t, v, color=colour, lw=1.4, label=r.id if len(robots) <= _MAX_LEGEND_SOURCES * 2 else None)
        ax.plot([traj.arrival_time], [traj.v_arrival], marker="o", color=colour, ms=4)
    v_max = max((r.limits.v_max for r in robots), default=1.0)
    for limit in sorted({r.limits.v_max for r in robots} | {r.limits.v_min for r in robots}):
        ax.axhline(limit, color="0.6", lw=0.8, ls="--")
    ax.set_ylim(-0.05 * v_max, 1.1 * v_max)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (m/s)")
    ax.set_title(f"{plan.scenario} — {plan.method}: speed profiles", fontsize=10)
    if robots and len(robots) <= _MAX_LEGEND_SOURCES * 2:
        ax.legend(fontsize=7, ncol=2)
    _save(fig, path)


# --------------------------------------------------------------------------
# Sweeps (the paper's Fig. 7 and Fig. 8)

_SWEPT = {"sigma": "noise intensity sigma (m/sqrt(s))", "p_eps": "conflict threshold p_eps"}
_SWEEP_PANEL_W, _SWEEP_PANEL_H = 5.0, 3.8
_METHOD_STYLE = {"prior": ("--", "s", "PRIOR"), "pcbs": ("-", "o", "P-CBS")}


@dataclass(frozen=True)
class SweepFigure:
    """What :func:`plot_sweep` drew: panels, one line per series, and the
    markers in panel (a) for points without a solution (never dropped)."""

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
    path: str | os.PathLike[str],
    title: str | None = None,
) -> SweepFigure:
    """Write a PNG of a sweep laid out like the paper's Fig. 7 / Fig. 8.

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
    the bound p_eps. Returns what was drawn (for tests and reports).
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
    fig = _new_figure(_SWEEP_PANEL_W * panels, _SWEEP_PANEL_H)
    axes = fig.subplots(1, panels, squeeze=False)[0]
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
    fig.suptitle(title, fontsize=11)
    _save(fig, path)
    # counted from what panel (a) really shows, so a marker that is not drawn is not counted
    shown = {m: sum(len(line.get_xdata()) for line in ax_m.get_lines() if line.get_marker() == m)
             for m in ("x", "X", "^")}
    return SweepFigure(panels=panels, series=len(groups), infeasible=shown["x"] + shown["X"], limit=shown["^"])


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


# --------------------------------------------------------------------------
# Animation of a plan, top-down

_ANIM_SIZE_IN, _ANIM_DPI = 7.0, 90
_ANIM_AXES = (0.085, 0.13, 0.895, 0.82)  # left, bottom, width, height (figure fractions); legend below
_ANIM_LABEL_PT = 7.0
_BAND_POINTS = 12
# zone colours: free, its robot inside its half, both robots inside (a conflict at this instant)
_ZONE_RGBA = ((1.0, 0.6, 0.2, 0.3), (1.0, 0.55, 0.0, 0.75), (0.85, 0.0, 0.0, 0.95))


@dataclass
class _Mover:
    """Everything one robot needs per frame, precomputed for all frames."""

    robot: Robot
    corners: np.ndarray[Any, Any]  # (frames, 4, 2) footprint
    centre: np.ndarray[Any, Any]  # (frames, 2)
    band: np.ndarray[Any, Any]  # (frames, _BAND_POINTS, 2) the +-2 sigma stretch
    parked: np.ndarray[Any, Any]  # (frames,) bool: arrived (or no trajectory), shown faded
    model_p: np.ndarray[Any, Any]  # (frames,) position as the planner models it


def _frame_times(t0: float, t1: float, fps: float, duration: float | None, max_frames: int) -> np.ndarray[Any, Any]:
    if duration is None:
        wanted = math.ceil(round((t1 - t0) * fps, 9)) + 1
        if wanted <= max_frames:
            return t0 + np.arange(wanted) / fps  # real time: one frame every 1/fps s of the plan
        count = max_frames
    else:
        count = min(max_frames, math.ceil(round(duration * fps, 9)) + 1)
    return np.linspace(t0, t1, count) if count > 1 else np.array([t1])


def _mover(robot: Robot, traj: Trajectory | None, times: np.ndarray[Any, Any]) -> _Mover:
    """The robot where the plan models it at every frame time: before its start
    it comes in at its start speed, after its arrival it keeps going at its
    arrival speed along the straight extension of its last segment (it stays
    at the goal only when that speed is 0). Without a trajectory it stays at
    its start."""
    from .geometry import points_at

    length = robot.path_length
    if traj is None:
        model_p = np.zeros_like(times)
        parked = np.ones(times.shape, dtype=bool)
    else:
        model_p = traj.position(times)
        parked = times >= traj.arrival_time
    centre = points_at(robot.path, model_p)
    eps = 1e-3 * max(length, 1.0)
    ahead = points_at(robot.path, model_p + eps) - points_at(robot.path, model_p - eps)
    d = ahead / np.maximum(np.hypot(ahead[:, 0], ahead[:, 1]), 1e-12)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
    hl, hw = robot.length / 2, robot.width / 2
    corners = np.stack([centre + sl * hl * d + sw * hw * nrm
                        for sl, sw in ((1, 1), (-1, 1), (-1, -1), (1, -1))], axis=1)
    spread = 2.0 * robot.sigma * np.sqrt(np.maximum(times - robot.t_start, 0.0))
    u = np.linspace(-1.0, 1.0, _BAND_POINTS)
    band = points_at(robot.path, model_p[:, None] + spread[:, None] * u[None, :])
    return _Mover(robot, corners, centre, band, parked, model_p)


def _label_positions(anchors: np.ndarray[Any, Any], widths: Sequence[float], height: float) -> np.ndarray[Any, Any]:
    """Label corners (frames, robots, 2) so that no two labels overlap.

    anchors: (frames, robots, 2) where each label would go (lower left, m);
    widths: each label's width (m); height: a label's height (m). In robot
    order, a label that would overlap one placed before is moved up by a line
    until it overlaps none (robots at the same point get stacked labels).
    """
    out = np.array(anchors, dtype=float, copy=True)
    w = np.asarray(widths, dtype=float)
    for i in range(1, out.shape[1]):
        for _ in range(i):  # i labels before it: at most i moves
            dx = out[:, i:i + 1, 0] - out[:, :i, 0]  # (frames, i): its left edge from theirs
            dy = np.abs(out[:, i:i + 1, 1] - out[:, :i, 1])
            clash = np.any((dx > -w[i]) & (dx < w[None, :i]) & (dy < height), axis=1)
            if not np.any(clash):
                break
            out[clash, i, 1] += height
    return out


def _stretch_outline(path: Sequence[tuple[float, float]], lo: float, hi: float, half: float) -> np.ndarray[Any, Any]:
    """Polygon (k, 2) around the path stretch [lo, hi] (arc length), ``half`` m to each side."""
    from .geometry import points_at

    s = np.linspace(lo, hi, 16)
    centre = points_at(path, s)
    eps = 1e-3 * max(hi - lo, 1e-3)
    ahead = points_at(path, s + eps) - points_at(path, s - eps)
    d = ahead / np.maximum(np.hypot(ahead[:, 0], ahead[:, 1]), 1e-12)[:, None]
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1)
    out: np.ndarray[Any, Any] = np.concatenate([centre + half * nrm, (centre - half * nrm)[::-1]])
    return out


def animate_plan(
    scenario: Scenario,
    plan: Plan,
    path: str | os.PathLike[str],
    fps: float = 10,
    duration: float | None = None,
    max_frames: int = 300,
) -> int:
    """Write an animation of ``plan`` seen from above; returns the frame count.

    Shows each robot's path, its footprint (length x width, along the path
    tangent) at its planned position, a translucent band over the path
    stretch p +- 2 sigma sqrt(t - t_start) (where noise puts it 95% of the
    time), the conflict zones of every pair (each as the stretch of each
    robot's path its zone interval covers: light while free, amber while its
    robot is inside it, red while both robots are inside their intervals at
    that instant, planned positions), the known obstacles (the stretch of
    their robot's path, hatched black while active, dotted otherwise), robot
    ids, a clock and a legend. Robots move as the planner models them: after
    its arrival a robot is drawn faded and keeps going at its arrival speed
    past its goal (leaving the scene), staying at the goal only when that
    speed is 0.

    path: ``.gif`` (Pillow) or ``.mp4`` (needs ``ffmpeg`` on PATH).
    fps: frames per second of playback (and of plan time, see below).
    duration: playback length in seconds; left out, the plan plays in real
        time. Either way the count is capped at ``max_frames``
        (ceil(seconds * fps) + 1 frames), the plan then playing faster.
    """
    import shutil

    target = os.fspath(path)
    suffix = os.path.splitext(target)[1].lower()
    if suffix not in (".gif", ".mp4"):
        raise InvalidInput(f"animation file must end in .gif or .mp4, got {target!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise InvalidInput(f"{target}: mp4 needs ffmpeg on PATH; write a .gif instead")
    if not (math.isfinite(fps) and fps > 0):
        raise InvalidInput(f"fps must be > 0, got {fps}")
    if max_frames < 1:
        raise InvalidInput(f"max_frames must be >= 1, got {max_frames}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInput(f"duration must be > 0 s, got {duration}")
    makespan = plan.makespan
    if makespan is None:
        raise InvalidInput(f"plan {plan.scenario!r} is {plan.status} and has no trajectories to animate")

    t0 = min(r.t_start for r in scenario.robots)
    times = _frame_times(t0, max(makespan, t0), fps, duration, max_frames)
    movers = [_mover(r, plan.trajectories.get(r.id), times) for r in scenario.robots]
    blit = suffix == ".gif"
    fig, update = _scene(scenario, plan, movers, times, fps, animated=blit)
    if suffix == ".gif":
        data = _render_gif(fig, update, len(times), fps)
        atomic_write_bytes(target, data)
    else:
        _render_mp4(fig, update, len(times), fps, target)
    return len(times)


def _scene(
    scenario: Scenario, plan: Plan, movers: Sequence[_Mover], times: np.ndarray[Any, Any], fps: float,
    animated: bool,
) -> tuple[Figure, Callable[[int], list[Any]]]:
    """Build the figure once; ``update(k)`` moves its artists to frame k and returns them
    (in drawing order)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Polygon

    from .geometry import points_at, scenario_zones
    from .model import ZONE_MODELS

    fig = Figure(figsize=(_ANIM_SIZE_IN, _ANIM_SIZE_IN), dpi=_ANIM_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes(_ANIM_AXES)
    # the scene: every path plus a margin; whatever leaves it (robots going on
    # past their goals) is cut at the axes
    pts = np.concatenate([np.asarray(m.robot.path) for m in movers])
    margin = 1.5 + max(max(m.robot.length, m.robot.width) for m in movers)
    (x0, y0), (x1, y1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    half = max(x1 - x0, y1 - y0) / 2
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.set_title(f"{plan.scenario} — {plan.method} — makespan {plan.makespan or 0.0:.2f} s", fontsize=9)
    # the axes are square (equal aspect, square limits): its side in inches sets points per metre
    side_in = min(_ANIM_AXES[2], _ANIM_AXES[3]) * _ANIM_SIZE_IN
    per_metre = 72.0 * side_in / (2 * half)

    colours = _robot_palette(len(movers))
    for m, colour in zip(movers, colours):
        xy = np.asarray(m.robot.path)
        ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.8, alpha=0.6, zorder=1)
        ax.plot([xy[-1, 0]], [xy[-1, 1]], marker="o", ms=3, color=colour, alpha=0.6, zorder=1)

    model = plan.settings.get("zones")
    zones = scenario_zones(scenario, model if model in ZONE_MODELS else None)
    index = {m.robot.id: k for k, m in enumerate(movers)}
    stretches: list[np.ndarray[Any, Any]] = []
    state_parts: list[np.ndarray[Any, Any]] = []  # per stretch, (frames,) zone state
    for (a, b), pair in zones.items():
        ma, mb = movers[index[a]], movers[index[b]]
        for z in pair:
            (alo, ahi), (blo, bhi) = z.zone_a, z.zone_b
            on = (ma.model_p >= alo) & (ma.model_p <= ahi) & (mb.model_p >= blo) & (mb.model_p <= bhi)
            for mover, (lo, hi) in ((ma, z.zone_a), (mb, z.zone_b)):
                stretches.append(points_at(mover.robot.path, np.linspace(lo, hi, 8)))
                inside = (mover.model_p >= lo) & (mover.model_p <= hi)
                # 0 free, 1 its robot inside, 2 both robots inside: a conflict at this instant
                state_parts.append(np.where(on, 2, np.where(inside, 1, 0)))
    state = np.array(state_parts, dtype=int).reshape(len(state_parts), len(times))
    width = min(m.robot.width for m in movers)
    zone_lw = (max(2.0, 1.4 * width * per_metre),) * 2 + (max(3.0, 2.2 * width * per_metre),)
    band_lw = max(4.0, 2.0 * width * per_metre)
    zone_lines = LineCollection(stretches, colors=[_ZONE_RGBA[0]] * len(stretches), linewidths=zone_lw[0],
                                zorder=2, capstyle="butt", animated=animated)
    ax.add_collection(zone_lines)

    # known obstacles: a dotted outline of the stretch all along, hatched black while active
    obstacles: list[tuple[Polygon, float, float]] = []
    for ob in scenario.obstacles:
        r = movers[index[ob.robot]].robot
        outline = _stretch_outline(r.path, ob.p[0], ob.p[1], 0.5 * max(r.width, 1.0) + 0.3)
        ax.add_patch(Polygon(outline, closed=True, fill=False, edgecolor="0.35", ls=":", lw=0.8, zorder=2.5))
        active = Polygon(outline, closed=True, facecolor=(0.55, 0.55, 0.55, 0.5), edgecolor="black",
                         hatch="////", lw=1.2, zorder=3.5, animated=animated, visible=False)
        ax.add_patch(active)
        obstacles.append((active, ob.t[0], ob.t[1]))

    bands, bodies, labels = [], [], []
    for m, colour in zip(movers, colours):
        (band,) = ax.plot([], [], color=colour, lw=band_lw, alpha=0.3, solid_capstyle="butt", zorder=3,
                          animated=animated)
        body = Polygon(m.corners[0], closed=True, facecolor=colour, edgecolor="black", lw=0.6, zorder=4,
                       animated=animated)
        ax.add_patch(body)
        label = ax.text(0.0, 0.0, m.robot.id, fontsize=_ANIM_LABEL_PT, zorder=5, animated=animated,
                        ha="left", va="bottom", clip_on=True)
        bands.append(band)
        bodies.append(body)
        labels.append(label)
    clock = ax.text(0.02, 0.975, "", transform=ax.transAxes, fontsize=10, va="top", zorder=6,
                    animated=animated, bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85})
    step = float(np.min(np.diff(times))) if len(times) > 1 else 1.0 / fps
    # enough decimals that consecutive frames never show the same clock
    digits = max(1, min(4, math.ceil(-math.log10(max(step, 1e-4)) - 1e-9)))

    # labels up and to the right of each robot; stacked where robots (nearly) meet
    reach = np.array([0.6, 0.6]) + max(max(m.robot.length, m.robot.width) for m in movers) / 2
    line_m = 1.25 * _ANIM_LABEL_PT / per_metre
    widths = [(0.62 * len(m.robot.id) + 0.3) * _ANIM_LABEL_PT / per_metre for m in movers]
    anchors = np.stack([m.centre for m in movers], axis=1) + reach
    label_at = _label_positions(anchors, widths, line_m)

    handles: list[Any] = [
        Line2D([], [], color=_ZONE_RGBA[0], lw=5, solid_capstyle="butt", label="conflict zone, free"),
        Line2D([], [], color=_ZONE_RGBA[1], lw=5, solid_capstyle="butt", label="zone: its robot inside"),
        Line2D([], [], color=_ZONE_RGBA[2], lw=5, solid_capstyle="butt", label="zone: both robots inside"),
        Line2D([], [], color="0.3", alpha=0.3, lw=5, solid_capstyle="butt", label="±2σ band (95% of noise)"),
        Patch(facecolor="0.5", edgecolor="black", alpha=0.3, lw=0.6, label="arrived (faded, goes on)"),
    ]
    if obstacles:
        handles.append(Patch(facecolor=(0.55, 0.55, 0.55, 0.5), edgecolor="black", hatch="////",
                             label="known obstacle, active"))
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, 0.0), handlelength=2.2, columnspacing=1.2)

    artists: list[Any] = [zone_lines, *bands, *(a for a, _, _ in obstacles), *bodies, *labels, clock]

    def update(k: int) -> list[Any]:
        zone_lines.set_colors([_ZONE_RGBA[z] for z in state[:, k]])
        zone_lines.set_linewidth([zone_lw[z] for z in state[:, k]])
        t = times[k]
        for active, lo, hi in obstacles:
            active.set_visible(bool(lo <= t <= hi))
        for i, (m, band, body, label) in enumerate(zip(movers, bands, bodies, labels)):
            parked = bool(m.parked[k])
            body.set_xy(m.corners[k])
            body.set_alpha(0.3 if parked else 0.95)
            if parked or m.robot.sigma == 0:
                band.set_data([], [])
            else:
                band.set_data(m.band[k, :, 0], m.band[k, :, 1])
            label.set_position(tuple(label_at[k, i]))
            label.set_alpha(0.4 if parked else 1.0)
        clock.set_text(f"t = {t:.{digits}f} s")
        return artists

    return fig, update


def _render_gif(fig: Figure, update: Callable[[int], list[Any]], frames: int, fps: float) -> bytes:
    from PIL import Image

    canvas = fig.canvas
    canvas.draw()  # the static scene once; animated artists are drawn per frame over it
    background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    ax = fig.axes[0]
    images = []
    for k in range(frames):
        canvas.restore_region(background)  # type: ignore[attr-defined]
        for artist in update(k):
            ax.draw_artist(artist)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])  # type: ignore[attr-defined]
        # a palette per frame: a zone turning red later still gets its own colour
        images.append(rgb.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=1000.0 / fps, loop=0, disposal=1)
    return buf.getvalue()


def _render_mp4(fig: Figure, update: Callable[[int], list[Any]], frames: int, fps: float, target: str) -> None:
    import tempfile

    from matplotlib.animation import FFMpegWriter

    # ffmpeg takes fractional rates; the stub says int
    writer = FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])  # type: ignore[arg-type]
    directory = os.path.dirname(os.path.abspath(target))
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        scratch = os.path.join(tmp, "animation.mp4")
        with writer.saving(fig, scratch, dpi=_ANIM_DPI):
            for k in range(frames):
                update(k)
                writer.grab_frame()
        with open(scratch, "rb") as fh:
            atomic_write_bytes(target, fh.read())
