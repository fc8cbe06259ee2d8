"""Replanning from measured states, keeping the plan's orders where it can.

At time ``t`` each robot reports where it is along its path and how fast it
goes. :func:`replan` builds the *derived scenario*: every robot on its way
starts at ``t`` where it was measured, on the rest of its path (``present``
there, its speed its measured speed, its tracking error reset: the positions
are measured), with its limits, noise, presence at the goal and speed limits
(turn speeds included, as explicit limits) carried over; a robot that has
not started yet keeps its start; a robot that has left the floor is gone; a
robot parked at its goal stays as a robot at rest on the last millimetre of
its path (so it is a real robot of a real scenario, standing where it
stands). Zones the robots have passed are gone with the part of the path
behind them.

The previous plan's orders (:func:`pvtplan.execute.dependency_graph`) whose
leader has not yet left and whose follower can still stop before the zone
(its braking distance at its measured speed) are *kept*: the follower gets,
besides the usual covers of the region its leader's new motion induces, the
box "not inside the zone until the leader has left it" (kind ``order``). The
fleet is planned by prioritized planning (:func:`pvtplan.coordinate.plan`,
``prior``) in an order in which every kept leader comes before its
followers; the pairs without a kept order are decided by that search. When a
robot has no motion under its kept orders, they are dropped (re-decided) and
the search runs again. An order that would need a later robot before an
earlier one (two robots that meet twice in opposite orders) is re-decided too.

The new plan is a plan of the derived scenario: ``pvtplan.verify`` checks it
against that scenario (``pvtplan replan`` writes both files).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..coordinate import RiskDomain, default_order
from ..coordinate import plan as coordinate_plan
from ..errors import Infeasible, InvalidInput
from ..geometry import arc_lengths, point_at, scenario_zones
from ..model import Box, Plan, Robot, Scenario, SpeedLimit, Trajectory
from .deps import Dependency, Track, dependency_graph, plan_tracks

__all__ = ["KeptOrder", "Replan", "closed_loop_replanner", "derive_scenario", "load_states", "replan"]

log = logging.getLogger(__name__)

#: m. A robot within this of its goal has arrived.
ARRIVED_TOL = 1e-6
#: m. A parked robot stays in the derived scenario on this last stretch of its path.
PARKED_STUB = 1e-3
#: Tolerances when checking measured states: m and m/s.
_STATE_TOL = 1e-6

States = Mapping[str, tuple[float, float]]


@dataclass(frozen=True)
class KeptOrder:
    """The previous plan's order at one zone: ``follower`` after ``leader``.

    zone: index into the previous dependency graph's zones. entry, release: m
    along the original paths (the follower's zone entry, the leader's release).
    why: for an order not kept, why (``violated``: the follower is already
    in; ``cannot stop``: it cannot brake before the zone; ``no motion``: the
    search found none under it; ``cycle``: the priority order cannot honour it).
    """

    zone: int
    leader: str
    follower: str
    entry: float
    release: float
    why: str = ""


@dataclass(frozen=True)
class Replan:
    """The result of :func:`replan`.

    t: s. scenario: the derived scenario. plan: its plan (status as any plan's).
    offsets: robot -> where its derived path starts on its original path (m).
    kept: orders imposed; redecided: the previous orders that were not (with why).
    gone: robots that had left the floor.
    """

    t: float
    scenario: Scenario
    plan: Plan
    offsets: Mapping[str, float]
    kept: tuple[KeptOrder, ...]
    redecided: tuple[KeptOrder, ...]
    gone: tuple[str, ...]
    seconds: float

    def tracks(self, original: Scenario, previous: Mapping[str, Track] | None = None) -> dict[str, Track]:
        """Every original robot's motion on its original path: the new plan's,
        shifted by the robot's offset; a robot that had gone keeps its
        previous track (``previous``; required when some robot had gone)."""
        out: dict[str, Track] = {}
        for r in original.robots:
            if r.id in self.plan.trajectories:
                out[r.id] = Track(r, self.plan.trajectories[r.id], self.offsets[r.id])
            elif previous is not None and r.id in previous:
                out[r.id] = previous[r.id]
            else:
                raise InvalidInput(f"robot {r.id!r}: no motion in the new plan and no previous track")
        return out


# --------------------------------------------------------------------------- states


def check_states(scenario: Scenario, states: Mapping[str, Any], t: float,
                 planned: Mapping[str, Track] | None = None, source: str = "states") -> dict[str, tuple[float, float]]:
    """Validated ``{robot: (s, v)}``: s in [0, L], v in [v_min, v_max], known
    robots only (InvalidInput naming the robot and the field). A robot left
    out takes its planned state at ``t`` (``planned`` must be given then)."""
    if not math.isfinite(float(t)):
        raise InvalidInput(f"t must be finite, got {t}")
    out: dict[str, tuple[float, float]] = {}
    ids = scenario.ids
    for rid, state in states.items():
        if rid not in ids:
            raise InvalidInput(f"{source}: unknown robot {rid!r} (robots: {', '.join(ids)})")
        robot = scenario.robot(rid)
        s, v = _state_numbers(source, rid, state)
        L = robot.path_length
        if not (-_STATE_TOL <= s <= L + _STATE_TOL):
            raise InvalidInput(f"{source}: robot {rid!r}: s must lie on the path, [0, {L:.6g}] m, got {s:g}")
        lim = robot.limits
        if not (lim.v_min - _STATE_TOL <= v <= lim.v_max + _STATE_TOL):
            raise InvalidInput(f"{source}: robot {rid!r}: v must lie in [v_min, v_max] = "
                               f"[{lim.v_min:g}, {lim.v_max:g}] m/s, got {v:g}")
        if t < robot.t_start and s > _STATE_TOL:
            raise InvalidInput(f"{source}: robot {rid!r}: s must be 0 before its start "
                               f"(t_start {robot.t_start:g} s > t {t:g} s), got {s:g}")
        out[rid] = (min(max(s, 0.0), L), min(max(v, lim.v_min), lim.v_max))
    for r in scenario.robots:
        if r.id not in out:
            if planned is None:
                raise InvalidInput(f"{source}: robot {r.id!r} is missing")
            tr = planned[r.id]
            p, vv, _a = tr.traj.at(t)
            out[r.id] = (min(tr.offset + float(p), r.path_length), float(vv))
            log.info("%s: robot %r not given; its planned state at t=%g s is used", source, r.id, t)
    return out


def _state_numbers(source: str, rid: str, state: Any) -> tuple[float, float]:
    if isinstance(state, Mapping):
        unknown = sorted(set(state) - {"s", "v"})
        if unknown:
            raise InvalidInput(f"{source}: robot {rid!r}: unknown field {unknown[0]!r} (fields: s, v)")
        values = []
        for name in ("s", "v"):
            if name not in state:
                raise InvalidInput(f"{source}: robot {rid!r}: field {name!r} is missing")
            values.append(_number(source, rid, name, state[name]))
        return values[0], values[1]
    try:
        s, v = state
    except (TypeError, ValueError):
        raise InvalidInput(f"{source}: robot {rid!r}: a state is {{s: ..., v: ...}}, got {state!r}") from None
    return _number(source, rid, "s", s), _number(source, rid, "v", v)


def _number(source: str, rid: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidInput(f"{source}: robot {rid!r}: {name} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidInput(f"{source}: robot {rid!r}: {name} must be finite, got {x}")
    return x


def load_states(path: str | Path) -> dict[str, Any]:
    """A states file: YAML or JSON, ``{robots: {ID: {s: m, v: m/s}, ...}}`` (or
    the robots mapping alone, or a list of ``{id, s, v}``); or CSV with columns
    ``robot,s,v``. Returns ``{id: {s, v}}`` unchecked (see :func:`check_states`)."""
    from ..io.files import parse, read_text

    p = Path(path)
    text = read_text(p)
    if p.suffix.lower() == ".csv":
        return _csv_states(p, text)
    data = parse(p, text, InvalidInput)
    if isinstance(data, Mapping) and "robots" in data:
        extra = sorted(set(data) - {"robots", "t"})
        if extra:
            raise InvalidInput(f"{p}: unknown field {extra[0]!r} (fields: robots, t)")
        data = data["robots"]
    if isinstance(data, list):
        out: dict[str, Any] = {}
        for k, item in enumerate(data):
            if not isinstance(item, Mapping) or "id" not in item:
                raise InvalidInput(f"{p}: robots[{k}]: expected {{id, s, v}}, got {item!r}")
            rid = str(item["id"])
            if rid in out:
                raise InvalidInput(f"{p}: robots[{k}]: robot {rid!r} appears twice")
            out[rid] = {key: val for key, val in item.items() if key != "id"}
        return out
    if not isinstance(data, Mapping):
        raise InvalidInput(f"{p}: a states file is a mapping of robot ids to {{s, v}}, got {type(data).__name__}")
    return {str(k): v for k, v in data.items()}


def _csv_states(p: Path, text: str) -> dict[str, Any]:
    import csv
    import io

    rows = list(csv.reader(io.StringIO(text)))
    if not rows or [c.strip() for c in rows[0]] != ["robot", "s", "v"]:
        raise InvalidInput(f"{p}: a states CSV starts with the header robot,s,v")
    out: dict[str, Any] = {}
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise InvalidInput(f"{p}: line {n}: expected robot,s,v, got {len(row)} fields")
        rid = row[0].strip()
        if rid in out:
            raise InvalidInput(f"{p}: line {n}: robot {rid!r} appears twice")
        vals: dict[str, Any] = {}
        for name, cell in zip(("s", "v"), row[1:]):
            try:
                vals[name] = float(cell)
            except ValueError:
                raise InvalidInput(f"{p}: line {n}: robot {rid!r}: {name} must be a number, got {cell.strip()!r}") from None
        out[rid] = vals
    return out


# --------------------------------------------------------------------------- the derived scenario


def _cut_path(robot: Robot, s: float) -> tuple[tuple[float, float], ...]:
    """The robot's path from arc length ``s`` on: the point there, then the vertices beyond."""
    cum = arc_lengths(robot.path)
    pts = _dedup(robot.path)
    rest = [pts[k] for k in range(len(pts)) if cum[k] > s + 1e-6]  # no micrometre first leg
    return (point_at(robot.path, s), *rest)


def _dedup(path: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    out = [path[0]]
    for pt in path[1:]:
        if pt != out[-1]:
            out.append(pt)
    return out


def _shift_limits(robot: Robot, s: float) -> tuple[SpeedLimit, ...]:
    """The robot's speed limits (turn speeds included) on the rest of its path."""
    out = []
    for sl in robot.effective_speed_limits:
        lo, hi = sl.p_lo - s, sl.p_hi - s
        if hi > 1e-9:
            out.append(SpeedLimit(max(lo, 0.0), hi, sl.v_max))
    return tuple(out)


def _cut_robot(robot: Robot, s: float, v: float, t: float) -> Robot:
    if robot.at_start == "station" and s <= _STATE_TOL and v == 0.0:
        # still waiting at its station: it departs when the new plan says
        return dataclasses.replace(robot, t_start=t)
    return dataclasses.replace(
        robot, path=_cut_path(robot, s), v_start=(v, v), t_start=t, at_start="present",
        speed_limits=_shift_limits(robot, s), turn_speed=None,
    )


def derive_scenario(scenario: Scenario, states: States, t: float,
                    name: str | None = None) -> tuple[Scenario, dict[str, float], tuple[str, ...]]:
    """The derived scenario from validated states at ``t``: its robots, where
    their paths start on the originals, and the robots that are gone."""
    robots: list[Robot] = []
    offsets: dict[str, float] = {}
    gone: list[str] = []
    for r in scenario.robots:
        s, v = states[r.id]
        L = r.path_length
        if t < r.t_start:
            robots.append(r)
            offsets[r.id] = 0.0
            continue
        if s >= L - ARRIVED_TOL:
            if r.at_goal == "leave":
                gone.append(r.id)
                continue
            s, v = max(L - PARKED_STUB, 0.0), 0.0
        robots.append(_cut_robot(r, s, v, t))
        offsets[r.id] = s
    if not robots:
        raise InvalidInput("every robot has left the floor: nothing to replan")
    obstacles = []
    for ob in scenario.obstacles:
        if ob.robot not in offsets or ob.t[1] <= t:
            continue
        off = offsets[ob.robot]
        lo, hi = ob.p[0] - off, ob.p[1] - off
        if hi <= 0.0:
            continue
        obstacles.append(dataclasses.replace(ob, p=(lo, hi)))
    derived = dataclasses.replace(
        scenario, robots=tuple(robots), obstacles=tuple(obstacles), roadmap=None,
        name=name or f"{scenario.name}@{t:g}",
    )
    return derived, offsets, tuple(gone)


# --------------------------------------------------------------------------- kept orders as constraints


class _KeptOrderDomain:
    """A RiskDomain whose constraints also keep orders: ``constraint(f, l, traj)``
    adds, for every kept order "f after l", the box that keeps f out of its
    zone until l's motion ``traj`` has left it."""

    def __init__(self, base: RiskDomain, t: float, orders: Mapping[str, Sequence[tuple[str, float, float, float]]]) -> None:
        self.base = base
        self.t = t
        # follower -> [(leader, zone lo, zone hi (follower's derived coords), leader's release (derived))]
        self.orders = orders

    @property
    def ids(self) -> tuple[str, ...]:
        return self.base.ids

    @property
    def pairs(self) -> tuple[tuple[str, str], ...]:
        return self.base.pairs

    @property
    def counters(self) -> Any:
        return self.base.counters

    def plan_single(self, rid: str, constraints: Sequence[Box]) -> Trajectory:
        return self.base.plan_single(rid, constraints)

    def conflicts(self, solution: Mapping[str, Trajectory]) -> Any:
        return self.base.conflicts(solution)

    def conflicts_of(self, rid: str, solution: Mapping[str, Trajectory]) -> Any:
        return self.base.conflicts_of(rid, solution)

    def constraint(self, rid: str, other: str, other_traj: Trajectory) -> tuple[Box, ...]:
        boxes = list(self.base.constraint(rid, other, other_traj))
        for leader, lo, hi, release in self.orders.get(rid, ()):
            if leader != other:
                continue
            t_left = other_traj.motion.first_reach(release, strict=False)
            if not math.isfinite(t_left):
                t_left = other_traj.arrival_time
            if t_left > self.t:
                boxes.append(Box(self.t, t_left, lo, hi, kind="order", source=other))
        return tuple(boxes)

    def cuts(self, rid: str, constraints: Sequence[Box], traj: Trajectory) -> bool:
        return self.base.cuts(rid, constraints, traj)

    def cost(self, solution: Mapping[str, Trajectory]) -> tuple[float, float]:
        return self.base.cost(solution)


def _priority(ids: Sequence[str], rank: Mapping[str, int], kept: list[KeptOrder],
              first: Iterable[str]) -> tuple[list[str], list[KeptOrder], list[KeptOrder]]:
    """A priority order with every kept leader before its followers (Kahn's
    algorithm, ties by ``rank``; ``first`` go first); the orders it cannot
    honour are returned apart."""
    order = [r for r in sorted(first, key=rank.__getitem__)]
    placed = set(order)
    remaining = [r for r in ids if r not in placed]
    keep: list[KeptOrder] = []
    dropped: list[KeptOrder] = []
    while remaining:
        ready = [r for r in remaining
                 if all(o.leader in placed for o in kept if o.follower == r and o.leader in remaining + order)]
        pick = min(ready or remaining, key=rank.__getitem__)
        for o in kept:
            if o.follower == pick:
                (keep if o.leader in placed else dropped).append(o)
        order.append(pick)
        placed.add(pick)
        remaining.remove(pick)
    return order, keep, [dataclasses.replace(o, why="cycle") for o in dropped]


def replan(
    scenario: Scenario,
    plan: Plan | Mapping[str, Track],
    states: Mapping[str, Any],
    t: float,
    *,
    method: str = "prior",
    time_limit: float | None = 10.0,
    name: str | None = None,
    source: str = "states",
) -> Replan:
    """A new plan from time ``t`` and the measured ``states`` (robot -> (s, v) or
    {s, v}: position along its path, m, and speed, m/s; a robot left out takes
    its planned state), keeping the previous plan's orders where they are
    still feasible and re-deciding the rest (see the module docstring).

    plan: the previous plan, or every robot's :class:`Track`.
    method: ``prior`` (the one that can keep orders as constraints).
    name: the derived scenario's (default ``"<name>@<t>"``).
    source: how messages about bad states name them (a file name, say).
    Bad states raise InvalidInput naming the robot and the field; a fleet
    that cannot be replanned is a plan whose status says so.
    """
    began = time.perf_counter()
    if method != "prior":
        raise InvalidInput(f"replan method must be 'prior', got {method!r}")
    tracks = plan_tracks(scenario, plan) if isinstance(plan, Plan) else dict(plan)
    t = float(t)
    checked = check_states(scenario, states, t, tracks, source=source)
    derived, offsets, gone = derive_scenario(scenario, checked, t, name)
    previous = dependency_graph(scenario, tracks, margin=0.0)
    candidates, redecided = _candidate_orders(scenario, previous.dependencies, checked, offsets, gone)
    zones = scenario_zones(derived)
    rank = {rid: k for k, rid in enumerate(default_order(derived))}
    parked = [r.id for r in derived.robots if offsets.get(r.id, 0.0) > 0.0
              and r.path_length <= PARKED_STUB + 1e-9]
    result: Plan | None = None
    for _attempt in range(len(derived.robots) + 1):
        order, kept, cyc = _priority(derived.ids, rank, candidates, parked)
        redecided += cyc
        per_follower: dict[str, list[tuple[str, float, float, float]]] = {}
        for o in kept:
            off_f, off_l = offsets[o.follower], offsets[o.leader]
            lo, hi = previous.zones[o.zone].zone_of(o.follower)
            per_follower.setdefault(o.follower, []).append((o.leader, lo - off_f, hi - off_f, o.release - off_l))
        domain = _KeptOrderDomain(RiskDomain(derived, zones), t, per_follower)
        result = coordinate_plan(derived, "prior", domain=domain, order=order, time_limit=time_limit)
        candidates = kept
        failed = result.stats.get("failed_robot")
        if result.solved or failed is None or not any(o.follower == failed for o in kept):
            break
        # no motion keeps this robot's orders: let the search decide them
        redecided += [dataclasses.replace(o, why="no motion") for o in kept if o.follower == failed]
        candidates = [o for o in kept if o.follower != failed]
    if result is None:
        raise InvalidInput("nothing to replan")
    new = dataclasses.replace(
        result, method="replan/prior",
        stats={**result.stats, "replanned_at_s": t, "kept_orders": len(candidates),
               "redecided_orders": len(redecided), "gone": list(gone)},
        settings={**result.settings, "replanned_from": scenario.name, "t": t,
                  "offsets": {rid: offsets[rid] for rid in derived.ids}},
    )
    return Replan(t, derived, new, offsets, tuple(candidates), tuple(redecided), gone,
                  time.perf_counter() - began)


def _candidate_orders(scenario: Scenario, deps: Sequence[Dependency], states: States,
                      offsets: Mapping[str, float], gone: Sequence[str]) -> tuple[list[KeptOrder], list[KeptOrder]]:
    """The previous orders still to keep, and those that cannot be."""
    keep: list[KeptOrder] = []
    drop: list[KeptOrder] = []
    for d in deps:
        s_l = states[d.leader][0]
        if d.leader in gone or s_l >= d.release - 1e-6:
            continue  # the leader has left: nothing to keep
        o = KeptOrder(d.zone, d.leader, d.follower, d.entry, d.release)
        if d.follower not in offsets:
            continue
        s_f, v_f = states[d.follower]
        brake = v_f * v_f / (2.0 * -scenario.robot(d.follower).limits.a_min)
        if s_f > d.entry + 1e-6:
            drop.append(dataclasses.replace(o, why="violated"))
        elif s_f + brake > d.entry + 1e-6:
            drop.append(dataclasses.replace(o, why="cannot stop"))
        else:
            keep.append(o)
    return keep, drop


def closed_loop_replanner(scenario: Scenario, *, time_limit: float | None = 5.0) -> Any:
    """A replanning hook for :func:`pvtplan.execute.execute_plan` (``replanner=``):
    each call replans one run from its measured states and returns the new
    tracks on the original paths (None, keeping the old plan, when the
    replanned fleet has no solution)."""

    def hook(run: int, t: float, states: Mapping[str, tuple[float, float]],
             tracks: Mapping[str, Track]) -> dict[str, Track] | None:
        clean: dict[str, tuple[float, float]] = {}
        for r in scenario.robots:
            s, v = states[r.id]
            lim = r.limits
            clean[r.id] = (0.0 if t < r.t_start else min(max(s, 0.0), r.path_length),
                           min(max(v, lim.v_min), lim.v_max))
        try:
            rp = replan(scenario, tracks, clean, t, time_limit=time_limit)
        except (InvalidInput, Infeasible) as exc:
            log.info("run %d: no replan at t=%.2f s: %s", run, t, exc)
            return None
        if not rp.plan.solved:
            log.info("run %d: replan at t=%.2f s is %s: %s", run, t, rp.plan.status, rp.plan.reason)
            return None
        return rp.tracks(scenario, tracks)

    return hook
