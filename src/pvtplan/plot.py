"""Figures of plans: each robot's path-time plane, and speed over time.

The only module that imports matplotlib, and only inside functions (Agg
canvas, no pyplot state), so importing pvtplan never pulls in a GUI toolkit.
Figures are rendered to memory and written with :func:`atomic_write_bytes`.
"""

from __future__ import annotations

import io
import math
import os
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from .errors import InvalidInput
from .io import atomic_write_bytes
from .model import Box, Plan, Robot, Scenario, Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["induced_regions", "obstacle_covers", "plot_plan", "plot_profile"]

_DPI = 110
_PANEL_W, _PANEL_H = 4.6, 3.4
_MAX_LEGEND_SOURCES = 8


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


def _rect(ax: Axes, b: Box, **style: Any) -> None:
    from matplotlib.patches import Rectangle

    t_hi = b.t_hi if math.isfinite(b.t_hi) else ax.get_xlim()[1]
    ax.add_patch(Rectangle((b.t_lo, b.p_lo), t_hi - b.t_lo, b.p_hi - b.p_lo, **style))


def _time_range(scenario: Scenario, plan: Plan, boxes: Sequence[Box]) -> tuple[float, float]:
    t0 = min([0.0] + [r.t_start for r in scenario.robots])
    ends = [tr.arrival_time for tr in plan.trajectories.values()]
    ends += [b.t_hi for b in boxes if math.isfinite(b.t_hi)]
    t1 = max(ends, default=1.0)
    return t0, t0 + 1.05 * max(t1 - t0, 1e-9)


def _panel(
    ax: Axes,
    robot: Robot,
    scenario: Scenario,
    plan: Plan,
    covers: Sequence[Box],
    regions: Sequence[Box],
    t_range: tuple[float, float],
    colours: Mapping[str, Any],
) -> None:
    length = robot.path_length
    ax.set_xlim(*t_range)
    ax.set_ylim(-0.02 * length, 1.05 * length)
    ax.axhline(length, color="0.5", lw=0.8, ls=":")

    cover_keys = {_box_key(b) for b in covers}
    for b in regions:
        if b.empty or _box_key(b) in cover_keys:
            continue
        colour = colours.get(b.source, "tab:blue")
        label = f"induced by {b.source}" if b.kind == "robot" and b.source else f"region ({b.kind})"
        _rect(ax, b, facecolor=colour, edgecolor=colour, alpha=0.3, lw=1.0, label=label)
    for ob in scenario.obstacles_of(robot.id):
        _rect(ax, ob.box(), facecolor="0.8", edgecolor="0.35", hatch="///", lw=0.8, label="known obstacle")
    for b in covers:
        if not b.empty:
            _rect(ax, b, fill=False, edgecolor="tab:red", ls="--", lw=1.2, label="obstacle cover")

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


def plot_plan(
    scenario: Scenario,
    plan: Plan,
    path: str | os.PathLike[str],
    robot: str | None = None,
    regions: Mapping[str, Sequence[Box]] | None = None,
) -> None:
    """Write a PNG with one path-time panel per robot (or only ``robot``).

    Each panel shows the known obstacles (hatched), their noise covers
    (dashed outline), the optional ``regions`` (robot id -> boxes, e.g. from
    :func:`induced_regions`; coloured by source robot; boxes equal to a cover
    are not drawn twice), the planned trajectory and its arrival.
    """
    robots = _robots(scenario, robot)
    covers = obstacle_covers(scenario)
    regions = regions or {}
    sources = sorted({b.source for boxes in regions.values() for b in boxes if b.source})
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    colours = {s: cmap(k % 10) for k, s in enumerate(sources)}
    every_box = [b for r in robots for b in (*covers[r.id], *regions.get(r.id, ()))]
    every_box += [ob.box() for r in robots for ob in scenario.obstacles_of(r.id)]
    t_range = _time_range(scenario, plan, every_box)

    rows, cols = _grid(len(robots))
    fig = _new_figure(_PANEL_W * cols, _PANEL_H * rows + 0.4)
    axes = fig.subplots(rows, cols, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(robots):
            ax.set_visible(False)
            continue
        r = robots[k]
        _panel(ax, r, scenario, plan, covers[r.id], regions.get(r.id, ()), t_range, colours)
    makespan = "-" if plan.makespan is None else f"{plan.makespan:.2f} s"
    fig.suptitle(f"{plan.scenario} — {plan.method} — {plan.status}, makespan {makespan}", fontsize=11)
    _save(fig, path)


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
