"""What a plan's path-time planes hold: the regions each robot must avoid.

For every robot: the covers of its known obstacles under its noise, the
boxes the other robots' planned trajectories induce in its plane (the covers
the planner avoids, DESIGN.md section 3), and, on a grid, the exact regions
those boxes cover. This is computation only; :mod:`pvtplan.plot` draws it.

The risk model is imported inside the functions that need it: the plotting
package imports this module for :class:`Regions` and the plane's extent, and
importing it must stay cheap.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Literal, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import COVERS, ZONE_MODELS, Box, ConflictZone, Plan, Robot, Scenario

if TYPE_CHECKING:
    from .coordinate.domain import RiskDomain

__all__ = ["ExactRegion", "Regions", "plan_regions", "plan_scenario", "plan_zones", "position_span", "time_span"]

FloatArray = NDArray[np.float64]

#: Grid of the exact regions, when none is given: instants over the plane's
#: time span, positions over its position span.
T_POINTS, Q_POINTS = 480, 360


@dataclass(frozen=True)
class ExactRegion:
    """One exact forbidden region of a robot's plane, sampled on its grid.

    kind: ``robot`` (where the other robot's plan makes a conflict likelier
        than p_eps) or ``obstacle`` (where a known obstacle is hit with
        probability above p_eps).
    source: the robot whose plan induces it, or for an obstacle its robot.
    mask: (len(t_grid), len(q_grid)), True inside the region.
    """

    kind: Literal["robot", "obstacle"]
    source: str
    mask: NDArray[np.bool_] = field(repr=False, compare=False)

    @property
    def empty(self) -> bool:
        return not bool(self.mask.any())


@dataclass(frozen=True)
class Regions:
    """Everything one robot's path-time plane holds besides its trajectory.

    covers: covers of its known obstacles under its noise (a noiseless
        robot's cover is the obstacle itself).
    induced: the boxes the other robots' planned trajectories forbid, each
        with ``source`` the robot that induces it.
    exact: the exact regions on the grid (t_grid, q_grid); None when they
        were not computed.
    """

    covers: tuple[Box, ...] = ()
    induced: tuple[Box, ...] = ()
    exact: tuple[ExactRegion, ...] | None = None
    t_grid: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    q_grid: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)


def time_span(scenario: Scenario, plan: Plan, boxes: Iterable[Box] = ()) -> tuple[float, float]:
    """The time axis of a plan's planes: from the first start to a little past
    the last arrival and the last finite box end (infinite ends are ignored)."""
    t0 = min([0.0] + [r.t_start for r in scenario.robots])
    ends = [tr.arrival_time for tr in plan.trajectories.values()]
    ends += [t for b in boxes for t in (b.t_lo, b.t_hi) if math.isfinite(t)]
    t1 = max(ends, default=1.0)
    return t0, t0 + 1.05 * max(t1 - t0, 1e-9)


def position_span(robot: Robot) -> tuple[float, float]:
    """The position axis of a robot's plane: its path and a margin each side
    (a region at either end of the path reaches past it)."""
    return -0.02 * robot.path_length, 1.05 * robot.path_length


def plan_scenario(scenario: Scenario, plan: Plan) -> Scenario:
    """``scenario`` with the cover and zone model the plan was made with (``pvtplan plan
    --cover/--zones`` override the file's); settings a plan does not record keep the file's."""
    settings = plan.settings
    changes: dict[str, Any] = {}
    if settings.get("cover") in COVERS:
        changes["cover"] = settings["cover"]
    if settings.get("zones") in ZONE_MODELS:
        changes["zones"] = settings["zones"]
    if not changes:
        return scenario
    return dataclasses.replace(scenario, safety=dataclasses.replace(scenario.safety, **changes))


def plan_zones(scenario: Scenario, plan: Plan) -> dict[tuple[str, str], list[ConflictZone]]:
    """The conflict zones of every pair under the zone model the plan was made with."""
    from .geometry import scenario_zones

    return scenario_zones(plan_scenario(scenario, plan))


def plan_regions(
    scenario: Scenario,
    plan: Plan,
    *,
    induced: bool = True,
    exact: bool = True,
    t_grid: ArrayLike | None = None,
    q_points: int = Q_POINTS,
) -> dict[str, Regions]:
    """Per robot id, the regions of its path-time plane under ``plan``.

    induced: compute the boxes the other robots' trajectories induce (the
        constraints P-CBS and prioritized planning add); otherwise only the
        obstacle covers.
    exact: also sample the exact regions (the induced ones when ``induced``,
        and the known obstacles') on a grid: instants ``t_grid`` (default
        T_POINTS over :func:`time_span` of every box), ``q_points`` positions
        over each robot's :func:`position_span`.

    The cover and zone model are the ones the plan records (its settings),
    so the boxes are those its planner avoided. A robot without a trajectory
    induces nothing.
    """
    from .coordinate.domain import RiskDomain

    sc = plan_scenario(scenario, plan)
    zones = plan_zones(scenario, plan)
    domain = RiskDomain(sc, zones)
    boxes = {rid: _induced(domain, plan, rid) if induced else () for rid in sc.ids}
    out = {rid: Regions(covers=domain.static_boxes(rid), induced=boxes[rid]) for rid in sc.ids}
    if not exact:
        return out
    if t_grid is None:
        every = [b for reg in out.values() for b in (*reg.covers, *reg.induced)]
        every += [ob.box() for ob in sc.obstacles]
        ts = np.linspace(*time_span(sc, plan, every), T_POINTS)
    else:
        ts = np.asarray(t_grid, dtype=float)
    for robot in sc.robots:
        qs = np.linspace(*position_span(robot), q_points)
        masks = _exact(sc, plan, zones, robot, ts, qs, induced)
        out[robot.id] = dataclasses.replace(out[robot.id], exact=masks, t_grid=ts, q_grid=qs)
    return out


def _induced(domain: RiskDomain, plan: Plan, rid: str) -> tuple[Box, ...]:
    boxes: list[Box] = []
    for other in domain.neighbours[rid]:
        traj = plan.trajectories.get(other)
        if traj is not None:
            boxes.extend(domain.constraint(rid, other, traj))
    return tuple(boxes)


def _exact(
    scenario: Scenario,
    plan: Plan,
    zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
    robot: Robot,
    ts: FloatArray,
    qs: FloatArray,
    induced: bool,
) -> tuple[ExactRegion, ...]:
    """The exact regions in ``robot``'s plane: {(t, q): P_other(t) P_robot(q, t) > p_eps}
    per zone it shares with a planned robot (for a following zone, where its
    headway band's gap probability exceeds p_eps too: a band along the other's
    motion), and each known obstacle's."""
    from .risk import Occupancy, RobotModel, exact_forbidden, obstacle_forbidden
    from .risk.bands import band_forbidden

    p_eps = scenario.safety.p_eps
    found: list[ExactRegion] = []
    if induced:
        for (a, b), pair in zones.items():
            if robot.id not in (a, b):
                continue
            other = b if a == robot.id else a
            traj = plan.trajectories.get(other)
            if traj is None:
                continue
            them = scenario.robot(other)
            for z in pair:
                mask = exact_forbidden(traj, them.sigma, z.zone_of(other), z.zone_of(robot.id), robot.sigma,
                                       robot.t_start, p_eps, ts, qs, model_i=RobotModel.of(them),
                                       model_j=RobotModel.of(robot))
                band = z.band_for(robot.id)
                if band is not None:
                    occ = Occupancy(traj, them.sigma, z.zone_of(other), model=RobotModel.of(them))
                    mask &= band_forbidden(occ, band, robot.sigma, RobotModel.of(robot), robot.t_start,
                                           robot.path_length, p_eps, ts, qs)
                found.append(ExactRegion("robot", other, mask))
    for ob in scenario.obstacles_of(robot.id):
        found.append(ExactRegion("obstacle", robot.id,
                                 obstacle_forbidden(ob.box(), robot.sigma, robot.t_start, p_eps, ts, qs,
                                                    model=RobotModel.of(robot))))
    return tuple(found)
