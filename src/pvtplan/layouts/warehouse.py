"""A warehouse: aisles and cross aisles on a lattice, robots between stations beside them.

``aisles`` horizontal aisles (y = 0, S, 2S, ...) cross ``cross`` vertical
cross aisles (x = 0, S, 2S, ...), S the ``spacing``; every aisle is a chain of
roadmap edges through the intersections (``r{i}c{j}``: aisle i, cross aisle j)
and the midpoints between them (``r{i}c{j}e``, east of r{i}c{j} on aisle i;
``r{i}c{j}n``, north of it on cross aisle j), all with ``lanes`` lanes.

Spots: robots start and end at intersections and midpoints. On two-lane
aisles a midpoint has a spot on each lane (a station on each side, the robot
leaving or arriving in that lane's direction: it takes the lane its shortest
route leaves or arrives by when that spot is free, else it turns back at the
next node, and is then drawn again, see below); an intersection has one spot whatever the lanes. Spots are kept only if the footprints of robots standing
at them are at least ``clearance`` apart (a robot at an intersection, whose
heading the route decides, counts as the disc its footprint may turn in): on
one lane that is centre distance >= length + clearance. Each robot gets its
own start spot and its own goal spot (starts distinct, goals distinct, never
its own start's node), drawn at random from the seed, and the shortest route
between them (:meth:`pvtplan.roadmap.Roadmap.shortest_route`). Of a pair that
no plan could separate (:mod:`.blocking`: both starting in one conflict zone,
e.g. head-on on one lane; or, parked, both at their goal in one, or one
standing in the other's way from its start to its goal) one robot is drawn
again, and so is a robot whose route turns back at a node (a U-turn into
the other lane: its conflict zone with that lane's robots covers its whole
path, with a headway band many metres wide), in the same rounds. Generating
fails (naming ``robots``) only when a hopeless pair remains after 100 rounds;
a route that still turns back then is kept.

Presence: in a warehouse robots come from and go to stations beside the
aisles, so by default a robot waits at its ``station`` (off the aisle, from
t = 0 until it departs, when the planner decides) and ``leave`` s at its
goal: a robot parked on an aisle would block it for ever. ``park=True``
makes them ``present`` at their start and ``stay`` at their goal instead
(docs/model.md, section 2).

Noise: the model's default clock (``distance``), sigma 0.1 sqrt(m); p_eps 0.01.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

from ..errors import InvalidInput
from ..model import Cover, Limits, Robot, Safety, Scenario, ZoneModel
from ..roadmap import CLEARANCE, Edge, Node, Roadmap, lane_offset_for
from .blocking import blocked_pairs

__all__ = ["Spot", "warehouse", "warehouse_roadmap", "warehouse_spots"]

logger = logging.getLogger(__name__)

#: The issue's reference layout (and the CLI's defaults).
AISLES, CROSS, SPACING, LANES = 10, 6, 8.0, 2


@dataclass(frozen=True)
class Spot:
    """Where a robot may start or end.

    node: the roadmap node.
    leave_to: the node a robot starting here drives to first (its lane's
        direction), None when the route decides.
    arrive_from: the node a robot ending here comes from, None when the route decides.
    shape: the area its footprint takes there (a shapely geometry).
    """

    node: str
    leave_to: str | None
    arrive_from: str | None
    shape: Any


def _check_int(name: str, value: int, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InvalidInput(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _check_positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise InvalidInput(f"{name} must be > 0, got {value!r}")
    return float(value)


def min_spacing(lanes: int, width: float = 1.0, clearance: float = CLEARANCE) -> float:
    """The smallest spacing at which robots on neighbouring parallel aisles keep
    ``clearance`` apart: width + clearance on one lane, 2 (width + clearance) on two."""
    return (width + clearance) * (2.0 if lanes == 2 else 1.0)


def warehouse_roadmap(
    aisles: int = AISLES,
    cross: int = CROSS,
    spacing: float = SPACING,
    lanes: int = LANES,
    *,
    width: float = 1.0,
    clearance: float = CLEARANCE,
) -> Roadmap:
    """The lattice's roadmap (see the module); lane offset (width + clearance) / 2."""
    aisles = _check_int("aisles", aisles, 2)
    cross = _check_int("cross", cross, 2)
    spacing = _check_positive("spacing", spacing)
    if isinstance(lanes, bool) or lanes not in (1, 2):
        raise InvalidInput(f"lanes must be 1 or 2, got {lanes!r}")
    width = _check_positive("width", width)
    clearance = _check_positive("clearance", clearance)
    least = min_spacing(lanes, width, clearance)
    if spacing < least - 1e-12:
        kind = "two lanes" if lanes == 2 else "one lane"
        raise InvalidInput(
            f"spacing {spacing:g} m is too small for {kind}: robots on neighbouring aisles must keep "
            f"{clearance:g} m apart, so the spacing must be >= {least:g} m"
        )
    nodes: list[Node] = []
    edges: list[Edge] = []
    for i in range(aisles):
        for j in range(cross):
            here = f"r{i}c{j}"
            nodes.append(Node(here, j * spacing, i * spacing))
            if j + 1 < cross:
                mid = f"r{i}c{j}e"
                nodes.append(Node(mid, (j + 0.5) * spacing, i * spacing))
                edges += [Edge(here, mid, lanes=lanes), Edge(mid, f"r{i}c{j + 1}", lanes=lanes)]
            if i + 1 < aisles:
                mid = f"r{i}c{j}n"
                nodes.append(Node(mid, j * spacing, (i + 0.5) * spacing))
                edges += [Edge(here, mid, lanes=lanes), Edge(mid, f"r{i + 1}c{j}", lanes=lanes)]
    return Roadmap(tuple(nodes), tuple(edges), lane_offset_for(width, clearance))


def _footprint_at(x: float, y: float, dx: float, dy: float, length: float, width: float) -> Any:
    hl, hw = length / 2, width / 2
    nx_, ny_ = -dy, dx
    return Polygon([(x + sl * hl * dx + sw * hw * nx_, y + sl * hl * dy + sw * hw * ny_)
                    for sl, sw in ((1, 1), (-1, 1), (-1, -1), (1, -1))])


def warehouse_spots(
    roadmap: Roadmap, *, length: float = 2.0, width: float = 1.0, clearance: float = CLEARANCE
) -> list[Spot]:
    """The spots of a :func:`warehouse_roadmap` (see the module), in node order,
    intersections before midpoints, each kept only when its footprint area is
    ``clearance`` or more from every spot kept before it."""
    g = roadmap.lane_graph
    two_lanes = any(e.lanes == 2 for e in roadmap.edges)
    off = roadmap.lane_offset if two_lanes else 0.0
    radius = math.hypot(length / 2, width / 2) + off
    candidates: list[Spot] = []
    mids: list[Spot] = []
    for n in roadmap.nodes:
        if n.id.endswith(("e", "n")):
            a, b = sorted(g.successors(n.id))  # its two neighbours along the aisle; both directions get a spot
            (ax, ay), (bx, by) = roadmap.position(a), roadmap.position(b)
            d = math.hypot(bx - ax, by - ay)
            dx, dy = (bx - ax) / d, (by - ay) / d
            if two_lanes:
                for ux, uy, to, frm in ((dx, dy, b, a), (-dx, -dy, a, b)):
                    # its lane is `off` to the right of its direction of travel, (uy, -ux)
                    cx, cy = n.x + off * uy, n.y - off * ux
                    mids.append(Spot(n.id, to, frm, _footprint_at(cx, cy, ux, uy, length, width)))
            else:
                mids.append(Spot(n.id, None, None, _footprint_at(n.x, n.y, dx, dy, length, width)))
        else:
            candidates.append(Spot(n.id, None, None, ShapelyPoint(n.x, n.y).buffer(radius, 64)))
    ordered = candidates + mids
    shapes = [s.shape for s in ordered]
    tree = shapely.STRtree(shapes)
    kept: list[int] = []
    taken: set[int] = set()
    for k, shape in enumerate(shapes):
        near = tree.query(shape, predicate="dwithin", distance=clearance)
        # dwithin is <=: a spot exactly `clearance` away is kept
        if any(int(j) in taken and float(shapely.distance(shapes[int(j)], shape)) < clearance - 1e-9 for j in near):
            continue
        kept.append(k)
        taken.add(k)
    return [ordered[k] for k in kept]


def _draw_goals(rng: np.random.Generator, spots: list[Spot], starts: list[int]) -> list[int]:
    """Distinct goal spots, none on its robot's start node."""
    n = len(starts)
    goals = [int(k) for k in rng.permutation(len(spots))[:n]]
    taken = set(goals)
    unused = [k for k in range(len(spots)) if k not in taken]
    for i in range(n):
        if spots[goals[i]].node != spots[starts[i]].node:
            continue
        swap = next((j for j in range(n) if j != i and spots[goals[j]].node != spots[starts[i]].node
                     and spots[goals[i]].node != spots[starts[j]].node), None)
        if swap is not None:
            goals[i], goals[swap] = goals[swap], goals[i]
            continue
        spare = next((k for k in unused if spots[k].node != spots[starts[i]].node), None)
        if spare is None:
            raise InvalidInput("robots: no goal spot left away from its start")
        unused.remove(spare)
        goals[i] = spare
    return goals


_MAX_REDRAWS = 100


def _redraw(rng: np.random.Generator, spots: list[Spot], starts: list[int], goals: list[int], k: int) -> bool:
    """Draw robot k's start (when a spot is free) and goal again; False when nothing changed."""
    free_starts = sorted(set(range(len(spots))) - set(starts))
    new_start = starts[k] if not free_starts else int(free_starts[int(rng.integers(len(free_starts)))])
    node = spots[new_start].node
    taken = set(goals)
    free_goals = [g for g in range(len(spots)) if g not in taken and spots[g].node != node]
    if spots[goals[k]].node != node:
        free_goals.append(goals[k])
    if not free_goals or (new_start == starts[k] and free_goals == [goals[k]]):
        return False
    starts[k] = new_start
    goals[k] = int(free_goals[int(rng.integers(len(free_goals)))])
    return True


def warehouse(
    aisles: int = AISLES,
    cross: int = CROSS,
    spacing: float = SPACING,
    lanes: int = LANES,
    robots: int = 20,
    seed: int | np.random.Generator = 0,
    *,
    park: bool = False,
    sigma: float = 0.1,
    p_eps: float = 0.01,
    length: float = 2.0,
    width: float = 1.0,
    clearance: float = CLEARANCE,
    limits: Limits | None = None,
    cover: Cover = "safe",
    zones: ZoneModel = "geometric",
    name: str | None = None,
) -> Scenario:
    """A warehouse scenario (see the module): ``robots`` robots routed on an
    ``aisles`` x ``cross`` lattice, ``spacing`` m apart, with ``lanes`` lanes.

    seed: an integer or a numpy Generator; the same seed gives the same scenario.
    park: robots present at their start and parked at their goal (default:
        absent before the start, leaving at the goal).
    sigma, p_eps, cover, zones: noise (sqrt(m), distance clock) and safety.
    length, width: footprint, m; clearance: kept between spots and lanes, m.
    limits: speed and acceleration bounds (default: Limits()).
    name: left out, ``warehouse-{aisles}x{cross}-{lanes}lane-n{robots}-s{seed}``.
    Raises InvalidInput naming the parameter (too many robots for the spots,
    a spacing too small for the lanes).
    """
    count = _check_int("robots", robots, 1)
    length = _check_positive("length", length)
    roadmap = warehouse_roadmap(aisles, cross, spacing, lanes, width=width, clearance=clearance)
    spots = warehouse_spots(roadmap, length=length, width=width, clearance=clearance)
    if count > len(spots):
        raise InvalidInput(
            f"robots: {count} robots need {count} start spots, the {aisles} x {cross} layout "
            f"({lanes} lane{'s' if lanes == 2 else ''}, spacing {spacing:g} m) has {len(spots)}"
        )
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    starts = [int(k) for k in rng.choice(len(spots), size=count, replace=False)]
    goals = _draw_goals(rng, spots, starts)
    presence: dict[str, Any] = {"at_start": "present", "at_goal": "stay"} if park else {
        "at_start": "station", "at_goal": "leave"}
    lim = limits if limits is not None else Limits()
    digits = len(str(count))

    lane_spot = {(sp.node, sp.leave_to): k for k, sp in enumerate(spots) if sp.leave_to is not None}
    goal_spot = {(sp.node, sp.arrive_from): k for k, sp in enumerate(spots) if sp.arrive_from is not None}

    def align(k: int) -> None:
        """Robot k on the lanes of its start and goal nodes that its shortest route takes, when
        those spots are free: a robot drawn on the other lane would have to turn back."""
        start, goal = spots[starts[k]], spots[goals[k]]
        if start.leave_to is not None:
            first = roadmap.shortest_route(start.node, goal.node, arrive_from=goal.arrive_from)[1]
            other = lane_spot.get((start.node, first))
            if other is not None and other not in starts:
                starts[k] = other
                start = spots[other]
        if goal.arrive_from is not None:
            last = roadmap.shortest_route(start.node, goal.node, leave_to=start.leave_to)[-2]
            other = goal_spot.get((goal.node, last))
            if other is not None and other not in goals:
                goals[k] = other

    turns_back: set[int] = set()

    def robot(k: int) -> Robot:
        align(k)
        start, goal = spots[starts[k]], spots[goals[k]]
        route = roadmap.shortest_route(start.node, goal.node, leave_to=start.leave_to, arrive_from=goal.arrive_from)
        turns_back.discard(k)
        if any(route[i] == route[i + 2] for i in range(len(route) - 2)):
            turns_back.add(k)
        rp = roadmap.route_path(route)
        return Robot(f"r{k + 1:0{digits}d}", rp.path, length=length, width=width, limits=lim, sigma=sigma,
                     speed_limits=rp.speed_limits, **presence)

    fleet = [robot(k) for k in range(count)]
    changed = set(range(count))
    for _ in range(_MAX_REDRAWS):
        stuck = {b.drop for b in blocked_pairs(fleet, changed, zones, p_eps)}
        # a route that turns back at a node (its lane spot was taken) shares its
        # whole aisle with the other lane's robots, with headway bands many
        # metres wide: drawn again too while the rounds last (never a failure)
        redraw = stuck | turns_back
        if not redraw:
            break
        redrawn = False
        for k in sorted(redraw):
            if _redraw(rng, spots, starts, goals, k):
                fleet[k] = robot(k)
                redrawn = True
        if not redrawn:
            break
        changed = redraw  # the robots drawn again, and those that could not be, are checked again
    else:
        stuck = {b.drop for b in blocked_pairs(fleet, changed, zones, p_eps)}
    if stuck:
        raise InvalidInput(
            f"robots: could not place {count} robots so that no pair is hopeless (both starting or parking in "
            f"one conflict zone, or one standing in the other's way for ever); try fewer robots or two lanes"
        )
    label = name if name is not None else (
        f"warehouse-{aisles}x{cross}-{lanes}lane-n{count}-s{seed if isinstance(seed, int) else 'rng'}")
    logger.debug("warehouse %s: %d spots, %d robots", label, len(spots), count)
    return Scenario(tuple(fleet), safety=Safety(p_eps=p_eps, cover=cover, zones=zones), name=label,
                    roadmap=roadmap)
