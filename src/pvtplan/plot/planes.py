"""Figures of a plan: each robot's path-time plane, and speed over time.

The planes draw what they are given: the known obstacles come from the
scenario, every computed region (covers, induced boxes, exact masks) from
:func:`pvtplan.regions.plan_regions`. Nothing here writes a file; save the
returned figure with :func:`pvtplan.io.save_figure`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..model import Box, Plan, Robot, Scenario, Trajectory
from ..regions import ExactRegion, Regions, position_span, time_span
from .common import new_figure, panel_grid

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["PlanFigure", "plot_plan", "plot_profile"]

_PANEL_W, _PANEL_H = 4.6, 3.4
_MAX_LEGEND_ROBOTS = 16
_NO_REGIONS = Regions()


@dataclass(frozen=True)
class PlanFigure:
    """What :func:`plot_plan` drew.

    figure: the figure; axes: each robot's panel.
    panels: how many robots have a panel; t_range: their shared time axis.
    boxes: per robot the boxes drawn (induced boxes, known obstacles, covers,
        in that order), each cut to its panel.
    raw: per robot whose exact regions were given, how many were shaded
        (non-empty); empty when none were given.
    """

    figure: Figure
    axes: dict[str, Axes]
    panels: int
    t_range: tuple[float, float]
    boxes: dict[str, tuple[Box, ...]]
    raw: dict[str, int]


def _robots(scenario: Scenario, robot: str | None) -> list[Robot]:
    if robot is None:
        return list(scenario.robots)
    if robot not in scenario.ids:
        raise InvalidInput(f"robot {robot!r} is not in scenario {scenario.name!r}")
    return [scenario.robot(robot)]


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


#: Above this many robots inducing regions in one plane, their names are
#: written on the regions rather than listed in a legend.
LEGEND_SOURCES = 6


def _area(b: Box) -> float:
    return (b.t_hi - b.t_lo) * (b.p_hi - b.p_lo)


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


def _shade(ax: Axes, regions: Regions, exact: Sequence[ExactRegion], colours: Mapping[str, Any]) -> int:
    """Shade the non-empty exact regions; returns how many there were."""
    shown = 0
    for region in exact:
        if region.empty:
            continue
        shown += 1
        colour = colours.get(region.source, "tab:blue") if region.kind == "robot" else "0.55"
        ax.contourf(regions.t_grid, regions.q_grid, region.mask.T.astype(float), levels=[0.5, 1.5],
                    colors=[colour], alpha=0.55, zorder=1)
    return shown


def _panel(
    ax: Axes,
    robot: Robot,
    scenario: Scenario,
    plan: Plan,
    regions: Regions,
    t_range: tuple[float, float],
    colours: Mapping[str, Any],
) -> list[Box]:
    """Draw one robot's path-time plane; returns the boxes drawn, as drawn (cut to the panel)."""
    drawn: list[Box] = []
    ax.set_xlim(*t_range)
    ax.set_ylim(*position_span(robot))
    ax.axhline(robot.path_length, color="0.5", lw=0.8, ls=":")

    obstacles = [ob.box() for ob in scenario.obstacles_of(robot.id)]
    # a box equal to one drawn in another role is drawn once: an induced box
    # equal to a cover as the cover, a noiseless robot's cover as its obstacle
    cover_keys = {_box_key(b) for b in regions.covers}
    obstacle_keys = {_box_key(b) for b in obstacles}
    largest: dict[str, Box] = {}  # per source robot, its largest box as drawn (where its name goes)
    for b in regions.induced:
        if b.empty or _box_key(b) in cover_keys:
            continue
        colour = colours.get(b.source, "tab:blue")
        label = f"induced by {b.source}" if b.kind == "robot" and b.source else f"region ({b.kind})"
        before = len(drawn)
        _rect(ax, b, drawn, facecolor=colour, edgecolor=colour, alpha=0.3, lw=1.0, label=label)
        if b.kind == "robot" and b.source and len(drawn) > before:
            cut = drawn[-1]
            old = largest.get(b.source)
            if old is None or _area(cut) > _area(old):
                largest[b.source] = cut
    # many sources: colours repeat and a legend would hide the plane, so each
    # source's name is written on its largest region instead
    named = len(largest) > LEGEND_SOURCES
    if named:
        for source, b in largest.items():
            ax.text(0.5 * (b.t_lo + b.t_hi), 0.5 * (b.p_lo + b.p_hi), source, fontsize=6, ha="center",
                    va="center", zorder=6, color="black",
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.6, "pad": 0.5})
    for b in obstacles:
        _rect(ax, b, drawn, facecolor="0.8", edgecolor="0.35", hatch="///", lw=0.8, label="known obstacle")
    for b in regions.covers:
        if not b.empty and _box_key(b) not in obstacle_keys:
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
    unique = {label: h for label, h in zip(labels, handles) if not (named and label.startswith("induced by "))}
    if unique:
        ax.legend(list(unique.values()), list(unique.keys()), fontsize=6, loc="best")
    return drawn


def plot_plan(
    scenario: Scenario,
    plan: Plan,
    regions: Mapping[str, Regions] | None = None,
    *,
    robot: str | None = None,
    fig: Figure | None = None,
) -> PlanFigure:
    """One path-time panel per robot (or only ``robot``), drawn into ``fig``
    (default: a new figure sized for the panels).

    regions: per robot id what its plane holds, from
        :func:`pvtplan.regions.plan_regions`; left out (or a robot left out),
        only the known obstacles and the plan are drawn.

    Each panel shows the exact regions the other robots' trajectories forbid,
    {(t, q): P_i(t) P_j(q, t) > p_eps}, and those of the known obstacles,
    shaded (the paper's Fig. 5(d) and 6 show these shapes next to their
    rectangles), the induced boxes that cover them (coloured by source robot,
    never grey), the known obstacles (hatched grey), their noise covers
    (dashed outline), the planned trajectory and its arrival. Boxes are cut
    to the panel, so one that starts at -inf (another robot already in the
    zone at the start) or ends at +inf (a robot that stays in the zone) is
    drawn up to the panel's edge. All panels share the time axis.
    """
    robots = _robots(scenario, robot)
    given = regions or {}
    planes = {r.id: given.get(r.id, _NO_REGIONS) for r in robots}
    sources = sorted({b.source for reg in planes.values() for b in reg.induced if b.source}
                     | {x.source for reg in planes.values() for x in (reg.exact or ()) if x.kind == "robot"})
    colours = dict(zip(sources, _source_palette(len(sources))))
    every_box = [b for reg in planes.values() for b in (*reg.covers, *reg.induced)]
    every_box += [ob.box() for r in robots for ob in scenario.obstacles_of(r.id)]
    t_range = time_span(scenario, plan, every_box)

    rows, cols = panel_grid(len(robots))
    figure = fig if fig is not None else new_figure(_PANEL_W * cols, _PANEL_H * rows + 0.4)
    grid = figure.subplots(rows, cols, squeeze=False)
    axes: dict[str, Axes] = {}
    drawn: dict[str, tuple[Box, ...]] = {}
    shaded: dict[str, int] = {}
    for k, ax in enumerate(grid.flat):
        if k >= len(robots):
            ax.set_visible(False)
            continue
        r = robots[k]
        reg = planes[r.id]
        axes[r.id] = ax
        if reg.exact is not None:
            shaded[r.id] = _shade(ax, reg, reg.exact, colours)
        drawn[r.id] = tuple(_panel(ax, r, scenario, plan, reg, t_range, colours))
    makespan = "-" if plan.makespan is None else f"{plan.makespan:.2f} s"
    figure.suptitle(f"{plan.scenario} — {plan.method} — {plan.status}, makespan {makespan}", fontsize=11)
    return PlanFigure(figure=figure, axes=axes, panels=len(robots), t_range=t_range, boxes=drawn, raw=shaded)


def plot_profile(scenario: Scenario, plan: Plan, robot: str | None = None, ax: Axes | None = None) -> Figure:
    """Speed over time of every robot (or only ``robot``) with its speed limits,
    on ``ax`` (default: a new figure); returns the figure."""
    robots = [r for r in _robots(scenario, robot) if r.id in plan.trajectories]
    if ax is None:
        ax = new_figure(7.5, 4.0).add_subplot()
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    labelled = len(robots) <= _MAX_LEGEND_ROBOTS
    for k, r in enumerate(robots):
        traj = plan.trajectories[r.id]
        t = [s.t for s in traj.segments] + [traj.arrival_time]
        v = [s.v for s in traj.segments] + [traj.v_arrival]
        colour = cmap(k % 10)
        ax.plot(t, v, color=colour, lw=1.4, label=r.id if labelled else None)
        ax.plot([traj.arrival_time], [traj.v_arrival], marker="o", color=colour, ms=4)
    v_max = max((r.limits.v_max for r in robots), default=1.0)
    for limit in sorted({r.limits.v_max for r in robots} | {r.limits.v_min for r in robots}):
        ax.axhline(limit, color="0.6", lw=0.8, ls="--")
    ax.set_ylim(-0.05 * v_max, 1.1 * v_max)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (m/s)")
    ax.set_title(f"{plan.scenario} — {plan.method}: speed profiles", fontsize=10)
    if robots and labelled:
        ax.legend(fontsize=7, ncol=2)
    return _root_figure(ax)


def _root_figure(ax: Axes) -> Figure:
    """The figure ``ax`` is drawn in (the whole figure when ``ax`` is in a subfigure)."""
    from matplotlib.figure import Figure

    owner = ax.get_figure()
    if owner is None:
        raise InvalidInput("the axes to draw on belong to no figure")
    return owner if isinstance(owner, Figure) else owner.figure
