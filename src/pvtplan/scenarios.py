"""Scenario generators, and the v1 file mapping of a scenario.

:func:`grid` builds the paper's experiment (Section 5.1, Fig. 1): ``n``
horizontal and ``n`` vertical lanes crossing in a square. :func:`crossing`
builds two robots whose straight paths cross at a given angle.
:func:`scenario_to_dict` gives the version 1 scenario mapping (see
DESIGN.md section 5), ready to be written as YAML or JSON.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np
import shapely

from .errors import InvalidInput
from .geometry import floor_polygon, polygon_interval, swept_area
from .model import (
    Cover,
    Interval,
    KnownObstacle,
    Limits,
    Robot,
    Safety,
    Scenario,
    WorldObstacle,
    ZoneModel,
)

__all__ = [
    "GRID_CLEARANCE",
    "SCENARIO_VERSION",
    "crossing",
    "grid",
    "grid_side",
    "lane_positions",
    "random_crossings",
    "scenario_to_dict",
    "with_world_obstacles",
    "world_obstacle_boxes",
]

SCENARIO_VERSION = 1

#: The paper's robots (its Section 5): they appear at their start, drive off at
#: their goal, their drift grows with the elapsed time, and no turn speed
#: applies. The generators here build the paper's experiments, so they write
#: these fields explicitly (docs/model.md, docs/reproduction.md).
PAPER_MODEL: dict[str, Any] = {"at_start": "absent", "at_goal": "leave", "noise": "time", "turn_speed": None}

ROBOT_FIELDS: tuple[str, ...] = (
    "length",
    "width",
    "v_min",
    "v_max",
    "a_min",
    "a_max",
    "v_start",
    "v_goal",
    "sigma",
    "t_start",
    "at_start",
    "at_goal",
    "noise",
    "speed_limits",
    "turn_speed",
    "turn_angle",
)


#: m. The least free space between the footprints of robots on neighbouring
#: lanes of a grid (the lane centres are at least width + this apart).
GRID_CLEARANCE = 0.5


def lane_positions(n: int, side: float = 70.0, spacing: float | Sequence[float] | None = None) -> list[float]:
    """Positions of the ``n`` lanes of a grid.

    spacing: left out, lane k (k = 1..n) sits at ``side * k / (n + 1)`` in a
    square of ``side`` metres (the paper's layout); a number is the gap
    between neighbouring lanes, lane k at ``spacing * k``, in a square whose
    side grows to ``spacing * (n + 1)`` (``side`` is then not used); a
    sequence gives the n positions themselves.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInput(f"n must be an integer >= 1, got {n!r}")
    if spacing is None:
        return [side * k / (n + 1) for k in range(1, n + 1)]
    if isinstance(spacing, (int, float)):
        gap = float(spacing)
        if not (math.isfinite(gap) and gap > 0):
            raise InvalidInput(f"spacing must be > 0, got {spacing!r}")
        return [gap * k for k in range(1, n + 1)]
    positions = [float(x) for x in spacing]
    if len(positions) != n:
        raise InvalidInput(f"spacing must list n = {n} lane positions, got {len(positions)}")
    for k, x in enumerate(positions):
        if not math.isfinite(x):
            raise InvalidInput(f"spacing[{k}] must be finite, got {x}")
    return positions


def grid_side(n: int, side: float = 70.0, spacing: float | Sequence[float] | None = None) -> float:
    """The side of the square of a grid: ``spacing * (n + 1)`` for a number spacing, else ``side``."""
    if isinstance(spacing, (int, float)) and not isinstance(spacing, bool):
        return float(spacing) * (n + 1)
    return side


def _check_lanes(n: int, lanes: Sequence[float], side: float, spacing: float | Sequence[float] | None,
                 width: float) -> None:
    """Refuse neighbouring lanes closer than the footprints need (width + GRID_CLEARANCE)."""
    need = width + GRID_CLEARANCE
    ordered = sorted(lanes)
    gaps = [b - a for a, b in zip(ordered, ordered[1:])]
    if not gaps or min(gaps) >= need:
        return
    gap = min(gaps)
    if spacing is None:
        fits = max(int(side / need) - 1, 1)
        while fits > 1 and side / (fits + 1) < need:
            fits -= 1
        raise InvalidInput(
            f"grid: {n} lanes across {side:g} m are {gap:.3g} m apart, closer than the robots need "
            f"(width {width:g} m + {GRID_CLEARANCE:g} m clearance = {need:g} m): at most n = {fits} fits, "
            f"or give spacing >= {need:g} m (the side then grows to spacing * (n + 1))"
        )
    if isinstance(spacing, (int, float)):
        raise InvalidInput(
            f"grid: spacing {gap:g} m is closer than the robots need "
            f"(width {width:g} m + {GRID_CLEARANCE:g} m clearance): the smallest spacing is {need:g} m"
        )
    raise InvalidInput(
        f"grid: spacing puts two lanes {gap:.3g} m apart, closer than the robots need "
        f"(width {width:g} m + {GRID_CLEARANCE:g} m clearance = {need:g} m)"
    )


def grid(
    n: int,
    *,
    sigma: float = 0.0,
    p_eps: float = 0.01,
    zones: ZoneModel = "geometric",
    cover: Cover = "safe",
    spacing: float | Sequence[float] | None = None,
    side: float = 70.0,
    length: float = 2.0,
    width: float = 1.0,
    v_min: float = 0.0,
    v_max: float = 3.0,
    a_min: float = -3.0,
    a_max: float = 2.0,
    horizon: float | None = None,
    name: str | None = None,
) -> Scenario:
    """The paper's grid experiment: ``2 n`` robots on ``n`` horizontal and ``n`` vertical lanes.

    Horizontal robots ``h1..hn`` drive left to right, from (0, y_k) to
    (side, y_k); vertical robots ``v1..vn`` top to bottom, from (x_k, side)
    to (x_k, 0); lane positions come from :func:`lane_positions`. The k-th
    robot of each family (k = 0..n-1) starts at ``k / n * v_max``; goal speeds
    are free. Every path is ``side`` metres long (70 m in the paper). The
    robots follow the paper's model (:data:`PAPER_MODEL`: absent before their
    start, gone after their goal, noise growing with time, no turn speed).

    sigma: velocity noise of every robot, m/sqrt(s).
    p_eps, cover, zones: the scenario's safety settings.
    spacing: left out, the paper's lanes across ``side``; a number, the gap
        between neighbouring lanes, m, and the side grows to
        ``spacing * (n + 1)`` (give spacing or side, not both); a sequence,
        the lane positions in the ``side`` square.
    length, width: footprint, m (2 x 1 in the paper).
    v_min, v_max, a_min, a_max: bounds, m/s and m/s^2 ([0, 3] and [-3, 2] in the paper).
    horizon: optional planning horizon, s.
    name: left out, ``f"grid-n{n}"``.

    InvalidInput when neighbouring lanes are closer than ``width +
    GRID_CLEARANCE`` (the robots on them would touch side by side): the
    message gives the largest n that fits, or the smallest spacing.
    """
    number_spacing = isinstance(spacing, (int, float)) and not isinstance(spacing, bool)
    if number_spacing and side != 70.0:
        raise InvalidInput(f"give spacing or side, not both: spacing {spacing} sets the side to spacing * (n + 1)")
    lanes = lane_positions(n, side, spacing)
    side = grid_side(n, side, spacing)
    _check_lanes(n, lanes, side, spacing, width)
    limits = Limits(v_min=v_min, v_max=v_max, a_min=a_min, a_max=a_max)
    common: dict[str, Any] = dict(length=length, width=width, limits=limits, sigma=sigma, **PAPER_MODEL)
    robots: list[Robot] = []
    for k, y in enumerate(lanes):
        v0 = k / n * v_max
        robots.append(Robot(f"h{k + 1}", ((0.0, y), (side, y)), v_start=(v0, v0), **common))
    for k, x in enumerate(lanes):
        v0 = k / n * v_max
        robots.append(Robot(f"v{k + 1}", ((x, side), (x, 0.0)), v_start=(v0, v0), **common))
    return Scenario(
        robots=tuple(robots),
        safety=Safety(p_eps=p_eps, cover=cover, zones=zones),
        horizon=horizon,
        name=name if name is not None else f"grid-n{n}",
    )


def crossing(
    angle: float,
    *,
    arm: float = 35.0,
    sigma: float = 0.0,
    p_eps: float = 0.01,
    zones: ZoneModel = "geometric",
    cover: Cover = "safe",
    length: float = 2.0,
    width: float = 1.0,
    v_start: float = 0.0,
    name: str | None = None,
) -> Scenario:
    """Two robots on straight paths crossing at their midpoints at ``angle`` degrees.

    Robot ``a`` drives along the x axis from (-arm, 0) to (arm, 0); robot
    ``b`` crosses the origin heading at ``angle`` degrees from a's heading.
    Both paths are ``2 * arm`` metres long and cross at arc length ``arm``.
    """
    theta = math.radians(float(angle))
    if not (0.0 < theta < math.pi):
        raise InvalidInput(f"angle must be in (0, 180) degrees, got {angle!r}")
    c, s = arm * math.cos(theta), arm * math.sin(theta)
    common: dict[str, Any] = dict(length=length, width=width, sigma=sigma, v_start=(v_start, v_start),
                                  **PAPER_MODEL)
    robots = (
        Robot("a", ((-arm, 0.0), (arm, 0.0)), **common),
        Robot("b", ((-c, -s), (c, s)), **common),
    )
    return Scenario(
        robots=robots,
        safety=Safety(p_eps=p_eps, cover=cover, zones=zones),
        name=name if name is not None else f"crossing-{float(angle):g}deg",
    )


def random_crossings(
    k: int,
    seed: int | np.random.Generator = 0,
    *,
    arm: float = 20.0,
    spread: float = 5.0,
    sigmas: Sequence[float] = (0.0, 0.2),
    p_eps: float = 0.01,
    zones: ZoneModel = "geometric",
    cover: Cover = "safe",
) -> Scenario:
    """``k`` robots on straight paths of length ``2 * arm`` through random points
    within ``spread`` of the origin, at random headings and start speeds, each
    with a sigma drawn from ``sigmas``: dense random intersections for tests."""
    if k < 1:
        raise InvalidInput(f"k must be >= 1, got {k}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    lim = Limits()
    robots = []
    for i in range(k):
        ang = float(rng.uniform(0.0, math.pi))
        cx, cy = (float(x) for x in rng.uniform(-spread, spread, size=2))
        dx, dy = math.cos(ang) * arm, math.sin(ang) * arm
        v0 = float(rng.uniform(lim.v_min, lim.v_max))
        robots.append(Robot(f"r{i}", ((cx - dx, cy - dy), (cx + dx, cy + dy)), limits=lim,
                            v_start=(v0, v0), sigma=float(rng.choice(np.asarray(sigmas))), **PAPER_MODEL))
    return Scenario(tuple(robots), safety=Safety(p_eps, cover, zones), name=f"random-{k}")


def _interval_out(value: Interval) -> float | list[float]:
    lo, hi = value
    return lo if lo == hi else [lo, hi]


def _robot_fields(robot: Robot) -> dict[str, Any]:
    lim = robot.limits
    return {
        "length": robot.length,
        "width": robot.width,
        "v_min": lim.v_min,
        "v_max": lim.v_max,
        "a_min": lim.a_min,
        "a_max": lim.a_max,
        "v_start": _interval_out(robot.v_start),
        "v_goal": None if robot.v_goal is None else _interval_out(robot.v_goal),
        "sigma": robot.sigma,
        "t_start": robot.t_start,
        "at_start": robot.at_start,
        "at_goal": robot.at_goal,
        "noise": robot.noise,
        # the user's limits only: turn speeds follow from turn_speed and the path
        "speed_limits": [{"p": [sl.p_lo, sl.p_hi], "v_max": sl.v_max} for sl in robot.speed_limits],
        "turn_speed": robot.turn_speed,
        "turn_angle": robot.turn_angle,
    }


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The version 1 scenario file mapping of ``scenario`` (plain dicts, lists, floats, strings).

    A robot field with the same value on every robot goes to ``defaults``;
    the others are written on each robot, so every field is explicit.
    ``horizon`` appears only when set; ``obstacles`` is always a list.
    """
    per_robot = [_robot_fields(r) for r in scenario.robots]
    first = per_robot[0]
    defaults = {k: first[k] for k in ROBOT_FIELDS if all(f[k] == first[k] for f in per_robot)}
    robots: list[dict[str, Any]] = []
    for robot, fields in zip(scenario.robots, per_robot):
        entry: dict[str, Any] = {"id": robot.id, "path": [[x, y] for x, y in robot.path]}
        entry.update({k: v for k, v in fields.items() if k not in defaults})
        robots.append(entry)
    out: dict[str, Any] = {
        "version": SCENARIO_VERSION,
        "name": scenario.name,
        "defaults": defaults,
        "safety": {
            "p_eps": scenario.safety.p_eps,
            "cover": scenario.safety.cover,
            "zones": scenario.safety.zones,
        },
    }
    if scenario.safety.whole_run:  # docs/model.md 7
        out["safety"].update(mode="whole-run", p_fleet=scenario.safety.fleet_budget, split=scenario.safety.split)
    if scenario.horizon is not None:
        out["horizon"] = scenario.horizon
    out["robots"] = robots
    # boxes standing for a world obstacle are written as its polygon, once
    out["obstacles"] = [_obstacle_out(o) for o in scenario.obstacles if o.world is None]
    out["obstacles"] += [_world_out(w) for w in scenario.world_obstacles]
    if scenario.roadmap is not None:  # routed robots are written as their paths, the roadmap for figures
        out["roadmap"] = scenario.roadmap.to_dict()
    return out


def _obstacle_out(ob: KnownObstacle) -> dict[str, Any]:
    return {"robot": ob.robot, "p": [ob.p[0], ob.p[1]], "t": [ob.t[0], ob.t[1]]}


def _world_out(ob: WorldObstacle) -> dict[str, Any]:
    return {"polygon": [[x, y] for x, y in ob.polygon], "t": [ob.t[0], ob.t[1]]}


def world_obstacle_boxes(robots: Sequence[Robot], world: Sequence[WorldObstacle]) -> tuple[KnownObstacle, ...]:
    """The path-time boxes that floor polygons make: for each world obstacle (in
    order) and each robot whose footprint can touch it (in order), the box
    ``polygon_interval(robot, polygon) x t``, with ``world`` = the obstacle's index.

    The risk model widens these boxes by the robot's noise like any known obstacle.
    """
    if not world:
        return ()
    areas = [swept_area(r) for r in robots]
    tree = shapely.STRtree(areas)
    out: list[KnownObstacle] = []
    for k, ob in enumerate(world):
        poly = floor_polygon(ob.polygon)
        for i in sorted(int(j) for j in tree.query(poly, predicate="intersects")):
            interval = polygon_interval(robots[i], poly)
            if interval is not None:
                out.append(KnownObstacle(robots[i].id, interval, ob.t, world=k))
    return tuple(out)


def with_world_obstacles(scenario: Scenario, world: Sequence[WorldObstacle]) -> Scenario:
    """``scenario`` with these world obstacles (replacing any it had) and their boxes."""
    own = tuple(o for o in scenario.obstacles if o.world is None)
    return dataclasses.replace(scenario, obstacles=own + world_obstacle_boxes(scenario.robots, world),
                               world_obstacles=tuple(world))
