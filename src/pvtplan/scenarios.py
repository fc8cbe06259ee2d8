"""Scenario generators, and the v1 file mapping of a scenario.

:func:`grid` builds the paper's experiment (Section 5.1, Fig. 1): ``n``
horizontal and ``n`` vertical lanes crossing in a square. :func:`crossing`
builds two robots whose straight paths cross at a given angle.
:func:`scenario_to_dict` gives the version 1 scenario mapping (see
DESIGN.md section 5), ready to be written as YAML or JSON.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .errors import InvalidInput
from .model import (
    Cover,
    Interval,
    KnownObstacle,
    Limits,
    Robot,
    Safety,
    Scenario,
    ZoneModel,
)

__all__ = ["SCENARIO_VERSION", "crossing", "grid", "lane_positions", "random_crossings", "scenario_to_dict"]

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
)


def lane_positions(n: int, side: float = 70.0, spacing: float | Sequence[float] | None = None) -> list[float]:
    """Positions of the ``n`` lanes of a grid across a square of ``side`` metres.

    spacing: left out, lane k (k = 1..n) sits at ``side * k / (n + 1)`` (the
    paper's layout); a number is the gap between neighbouring lanes, the lanes
    centred on ``side / 2``; a sequence gives the n positions themselves.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInput(f"n must be an integer >= 1, got {n!r}")
    if spacing is None:
        return [side * k / (n + 1) for k in range(1, n + 1)]
    if isinstance(spacing, (int, float)):
        gap = float(spacing)
        if not (math.isfinite(gap) and gap > 0):
            raise InvalidInput(f"spacing must be > 0, got {spacing!r}")
        return [side / 2 + (k - (n + 1) / 2) * gap for k in range(1, n + 1)]
    positions = [float(x) for x in spacing]
    if len(positions) != n:
        raise InvalidInput(f"spacing must list n = {n} lane positions, got {len(positions)}")
    for k, x in enumerate(positions):
        if not math.isfinite(x):
            raise InvalidInput(f"spacing[{k}] must be finite, got {x}")
    return positions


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
    are free. Every path is ``side`` metres long (70 m in the paper).

    sigma: velocity noise of every robot, m/sqrt(s).
    p_eps, cover, zones: the scenario's safety settings.
    length, width: footprint, m (2 x 1 in the paper).
    v_min, v_max, a_min, a_max: bounds, m/s and m/s^2 ([0, 3] and [-3, 2] in the paper).
    horizon: optional planning horizon, s.
    name: left out, ``f"grid-n{n}"``.
    """
    lanes = lane_positions(n, side, spacing)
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
    if scenario.horizon is not None:
        out["horizon"] = scenario.horizon
    out["robots"] = robots
    out["obstacles"] = [_obstacle_out(o) for o in scenario.obstacles]
    if scenario.roadmap is not None:  # routed robots are written as their paths, the roadmap for figures
        out["roadmap"] = scenario.roadmap.to_dict()
    return out


def _obstacle_out(ob: KnownObstacle) -> dict[str, Any]:
    return {"robot": ob.robot, "p": [ob.p[0], ob.p[1]], "t": [ob.t[0], ob.t[1]]}
