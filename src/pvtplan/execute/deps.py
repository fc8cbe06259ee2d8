"""Who passes each zone first: the plan's orders as a dependency graph.

A plan is a timetable; what keeps it safe when the timetable drifts is the
order it chose at every zone. For every conflict zone of every pair this
module reads, from the planned motions alone, which robot occupies the zone
first (docs/model.md section 8; the action dependency graph of Hönig et al.,
"Persistent and robust execution of MAPF schedules in warehouses", RA-L 2019;
the coordination orders of Gregoire et al. 2014 and Cap et al. 2016):

- a robot *occupies* its zone interval ``[a, b]`` from the first instant its
  planned position is above ``a`` until the first instant it reaches ``b``
  (positions within ``DET_TOL`` of either end count as outside, as in the pair
  checks); a ``present`` robot standing in the zone before its start occupies it
  from the beginning, a robot that parks (``stay``) with its goal in the zone
  occupies it for ever, an ``absent`` robot only from its start and a
  ``leave`` robot only until its arrival;
- at a crossing zone (also a head-on shared stretch) the *leader* is the robot
  that leaves before the other enters; the *follower* may enter only after the
  leader has left (:class:`Dependency` of kind ``crossing``);
- at a following zone (a same-direction shared stretch with a headway band)
  the leader is the robot ahead; the follower keeps its headway behind it
  until it has left the zone (kind ``band``).

Each dependency carries the follower's *stop line*: ``margin`` before the
zone entry (the supervisor adds the braking distance at run time). The
default margin of a robot is 0.25 m plus four standard deviations of the
drift its noise can add while it brakes from ``v_max`` to rest
(:func:`default_margin`), so that noise rarely carries it past the line.
A dependency is released once its leader is beyond the zone's exit by the
leader's margin (at run time, :mod:`.closedloop`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Literal, Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..geometry import scenario_zones
from ..model import ConflictZone, Plan, Robot, Scenario, Trajectory, interior_point
from ..tolerances import DET_TOL

__all__ = ["BASE_MARGIN", "Dependency", "DependencyGraph", "Kind", "Track", "default_margin", "dependency_graph",
           "explicit_graph", "plan_tracks"]

log = logging.getLogger(__name__)

Kind = Literal["crossing", "band"]

#: m. The part of the default margin that is not noise (:func:`default_margin`).
BASE_MARGIN = 0.25

#: Standard deviations of braking drift in the default margin.
MARGIN_SIGMAS = 4.0

Margins = float | Mapping[str, float] | None

#: s. Planned leave and entry instants closer than this count as simultaneous
#: (optimal plans touch: the follower enters exactly when the leader leaves).
TIME_EPS = 1e-6


@dataclass(frozen=True)
class Track:
    """One robot's planned motion, in its own path's arc length.

    traj: the planned trajectory; offset: m added to its positions (a
    replanned robot's trajectory starts at the position where it was
    measured, ``offset`` along its original path). A robot with a positive
    offset is on the floor, so it exists from the beginning.
    """

    robot: Robot
    traj: Trajectory
    offset: float = 0.0

    @property
    def exists_from(self) -> float:
        if self.offset > 0.0 or self.robot.at_start == "present":
            return -math.inf
        return self.traj.t_start

    @property
    def exists_until(self) -> float:
        return math.inf if self.robot.at_goal == "stay" else self.traj.arrival_time

    @property
    def length(self) -> float:
        """Arc length of the goal on the robot's own path, m."""
        return self.offset + self.traj.path_length

    def position(self, t: float) -> float:
        return self.offset + float(self.traj.position(t))

    def first_above(self, x: float) -> float:
        """inf{t : p(t) > x} (-inf when already beyond before the start, inf when never)."""
        return self.traj.motion.first_reach(x - self.offset, strict=True)

    def first_at(self, x: float) -> float:
        """inf{t : p(t) >= x}."""
        return self.traj.motion.first_reach(x - self.offset, strict=False)

    def occupancy(self, lo: float, hi: float) -> tuple[float, float] | None:
        """When the robot is planned strictly inside ``(lo, hi)`` (less DET_TOL at
        both ends) while it exists: ``(enter, leave)``, or None when never."""
        t_in = max(self.first_above(lo + DET_TOL), self.exists_from)
        t_out = min(self.first_at(hi - DET_TOL), self.exists_until)
        if not t_in < t_out:
            return None
        return (t_in, t_out)

    def release_position(self, hi: float) -> float:
        """Where the robot counts as having left a zone ending at ``hi`` (m along
        its path; beyond its goal for a zone that reaches past it: a robot that
        leaves the floor at its goal has also left the zone then)."""
        return hi


def plan_tracks(scenario: Scenario, plan: Plan) -> dict[str, Track]:
    """Every robot's planned track (InvalidInput when the plan lacks one)."""
    missing = [r.id for r in scenario.robots if r.id not in plan.trajectories]
    if missing:
        why = f" (plan status {plan.status}: {plan.reason})" if not plan.solved else ""
        raise InvalidInput(f"the plan has no trajectory for robot(s) {', '.join(map(repr, missing))}{why}")
    return {r.id: Track(r, plan.trajectories[r.id]) for r in scenario.robots}


@dataclass(frozen=True)
class Dependency:
    """``follower`` waits for ``leader`` at one zone.

    zone: index into :attr:`DependencyGraph.zones`.
    kind: ``crossing`` (enter only after the leader has left) or ``band``
        (keep the headway behind the leader until it has left).
    entry: the follower's zone entry (m along its path).
    stop: the follower's stop line (m along its path): it must be able to
        stop here, its braking distance before it, while the leader has not left.
    release: the leader has left once it is beyond this position (m along
        the leader's path: the zone's end), or has left the floor; the
        supervisor waits until it is its own margin beyond, as noise may
        carry a slow robot back a little.
    t_entry, t_release: the planned instants the follower enters and the
        leader leaves (s; t_release <= t_entry unless ``overlap``).
    offset, half: for ``band``: the follower may not be where
        |p_follower - p_leader - offset| < half (the zone's band, seen from the follower).
    overlap: the plan has both robots inside the zone at once (an unsafe
        plan); the order is then the planned order of entry.
    """

    zone: int
    follower: str
    leader: str
    kind: Kind
    entry: float
    stop: float
    release: float
    t_entry: float
    t_release: float
    offset: float = 0.0
    half: float = 0.0
    overlap: bool = False

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "zone": self.zone, "wait_for": self.leader, "kind": self.kind, "entry": self.entry,
            "stop": self.stop, "leader_release": self.release, "t_entry": _finite_or_none(self.t_entry),
            "t_release": _finite_or_none(self.t_release),
        }
        if self.kind == "band":
            out["headway"] = {"offset": self.offset, "half": self.half}
        if self.overlap:
            out["overlap"] = True
        return out


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class DependencyGraph:
    """The orders of a plan: for each robot, whom it waits for where.

    ids: robots in scenario order; zones: every conflict zone (the indices
    that dependencies name); dependencies: in zone order; margins: m, each
    robot's margin as used for its stop lines; warnings: what the plan does
    that the deadlock-freedom argument does not cover (empty for plans from
    ``prior`` and ``pcbs``).
    """

    ids: tuple[str, ...]
    zones: tuple[ConflictZone, ...]
    dependencies: tuple[Dependency, ...]
    margins: Mapping[str, float]
    warnings: tuple[str, ...] = ()
    _by_follower: dict[str, tuple[Dependency, ...]] = field(default_factory=dict, repr=False, compare=False)

    def waits_for(self, rid: str) -> tuple[Dependency, ...]:
        """The dependencies in which ``rid`` is the follower, in zone order."""
        if not self._by_follower:
            grouped: dict[str, list[Dependency]] = {r: [] for r in self.ids}
            for d in self.dependencies:
                grouped[d.follower].append(d)
            self._by_follower.update({r: tuple(v) for r, v in grouped.items()})
        if rid not in self.ids:
            raise KeyError(rid)
        return self._by_follower[rid]

    def order(self, zone: int) -> tuple[str, str] | None:
        """(leader, follower) at a zone, or None when the two never both occupy it."""
        for d in self.dependencies:
            if d.zone == zone:
                return (d.leader, d.follower)
        return None

    def cycle(self) -> list[tuple[str, str]] | None:
        """A cycle of the event graph, or None when it is acyclic.

        Nodes are events "robot passes position x": a follower's zone entry and a
        leader's release. Each robot's events are chained in the order of their
        positions (a release at the same position as an entry first); each
        dependency adds leader release -> follower entry. An execution can
        deadlock only if this graph has a cycle (docs/model.md, section 8); the
        search here does not use the planned times, so it checks them.
        Returns the cycle as (robot, "entry"|"release"@position) labels.
        """
        events: dict[str, list[tuple[float, int, int]]] = {r: [] for r in self.ids}
        nodes: list[tuple[str, str]] = []
        succ: list[list[int]] = []

        def add(rid: str, pos: float, kind: int, label: str) -> int:
            nodes.append((rid, label))
            succ.append([])
            events[rid].append((pos, kind, len(nodes) - 1))
            return len(nodes) - 1

        for d in self.dependencies:
            rel = add(d.leader, d.release, 0, f"release@{d.release:.6g}")
            ent = add(d.follower, d.entry, 1, f"entry@{d.entry:.6g}")
            succ[rel].append(ent)
        for evs in events.values():
            evs.sort()
            for (_p0, _k0, n0), (_p1, _k1, n1) in zip(evs, evs[1:]):
                succ[n0].append(n1)
        return _find_cycle(nodes, succ)

    def band_cycle(self) -> list[str] | None:
        """A cycle of robots each following the next on a band zone, or None
        (such a ring is the one case the deadlock argument excludes)."""
        follows: dict[str, set[str]] = {r: set() for r in self.ids}
        for d in self.dependencies:
            if d.kind == "band":
                follows[d.follower].add(d.leader)
        index = {r: k for k, r in enumerate(self.ids)}
        nodes = [(r, r) for r in self.ids]
        succ = [sorted(index[o] for o in follows[r]) for r in self.ids]
        found = _find_cycle(nodes, succ)
        return None if found is None else [r for r, _ in found]

    def to_dict(self) -> dict[str, Any]:
        """The ``pvtplan.deps/1`` mapping: per robot, whom it waits for at which zone."""
        return {
            "format": "pvtplan.deps/1",
            "margins": dict(self.margins),
            "rule": ("a robot may pass its stop line (plus its braking distance v^2 / (2 |a_min|)) "
                     "towards a zone only after every robot it waits for there has reached its "
                     "release position; on a band zone it keeps p <= p_leader + offset - half - margin "
                     "instead (see docs/execution.md)"),
            "zones": [
                {"index": k, "a": z.a, "b": z.b, "zone_a": list(z.zone_a), "zone_b": list(z.zone_b),
                 "band": None if z.band is None else {"offset": z.band.offset, "half": z.band.half}}
                for k, z in enumerate(self.zones)
            ],
            "robots": {rid: [d.to_dict() for d in self.waits_for(rid)] for rid in self.ids},
            "warnings": list(self.warnings),
        }


def _find_cycle(nodes: Sequence[tuple[str, str]], succ: Sequence[Sequence[int]]) -> list[tuple[str, str]] | None:
    """A directed cycle (iterative depth-first search), or None."""
    colour = [0] * len(nodes)  # 0 new, 1 on the stack, 2 done
    parent = [-1] * len(nodes)
    for root in range(len(nodes)):
        if colour[root]:
            continue
        stack = [(root, 0)]
        colour[root] = 1
        while stack:
            node, k = stack[-1]
            if k < len(succ[node]):
                stack[-1] = (node, k + 1)
                nxt = succ[node][k]
                if colour[nxt] == 0:
                    colour[nxt] = 1
                    parent[nxt] = node
                    stack.append((nxt, 0))
                elif colour[nxt] == 1:
                    cyc = [node]
                    while cyc[-1] != nxt:
                        cyc.append(parent[cyc[-1]])
                    return [nodes[n] for n in reversed(cyc)]
            else:
                colour[node] = 2
                stack.pop()
    return None


# --------------------------------------------------------------------------- building


@dataclass
class _Order:
    zone: int
    leader: str
    follower: str
    kind: Kind
    t_entry: float
    t_release: float
    overlap: bool


def _decide(k: int, zone: ConflictZone, ta: Track, tb: Track, warnings: list[str]) -> _Order | None:
    oa = ta.occupancy(*zone.zone_a)
    ob = tb.occupancy(*zone.zone_b)
    if oa is None or ob is None:
        return None
    band = zone.band_for(zone.b)
    kind: Kind = "crossing" if band is None else "band"
    a, b = zone.a, zone.b
    if oa[1] <= ob[0] + TIME_EPS:
        return _Order(k, a, b, kind, ob[0], oa[1], False)
    if ob[1] <= oa[0] + TIME_EPS:
        return _Order(k, b, a, kind, oa[0], ob[1], False)
    lo, hi = max(oa[0], ob[0]), min(oa[1], ob[1])
    if band is not None:
        t = interior_point(lo, hi)
        rel = tb.position(t) - ta.position(t) - band.offset  # seen from b
        if rel <= -band.half + DET_TOL:
            return _Order(k, a, b, kind, ob[0], oa[1], False)
        if rel >= band.half - DET_TOL:
            return _Order(k, b, a, kind, oa[0], ob[1], False)
    first, second = (a, b) if oa[0] <= ob[0] else (b, a)
    warnings.append(f"zone {k} ({a!r}/{b!r}): the plan has both robots inside it from t={lo:.3f} s; "
                    f"{first!r} (who enters first) leads")
    t_entry, t_release = (ob[0], oa[1]) if first == a else (oa[0], ob[1])
    return _Order(k, first, second, kind, t_entry, t_release, True)


def _headway_kept(order: _Order, zone: ConflictZone, tracks: Mapping[str, Track], samples: int = 400) -> bool:
    """Whether the plan keeps the follower behind the leader's headway limit
    whenever the follower is inside its zone and the leader has not left."""
    band = zone.band_for(order.follower)
    if band is None:
        return True
    offset, half = band.offset, band.half
    f, lead = tracks[order.follower], tracks[order.leader]
    a_f = zone.zone_of(order.follower)[0]
    n_l = lead.release_position(zone.zone_of(order.leader)[1])
    t0 = max(f.first_above(a_f + DET_TOL), f.exists_from, lead.exists_from)
    t1 = min(lead.first_at(n_l - DET_TOL), lead.exists_until)
    if not t0 < t1:
        return True
    t0 = t0 if math.isfinite(t0) else min(f.traj.t_start, lead.traj.t_start)
    t1 = t1 if math.isfinite(t1) else max(f.traj.arrival_time, lead.traj.arrival_time)
    times = np.linspace(t0, t1, samples)
    pf = f.offset + f.traj.position(times)
    pl = lead.offset + lead.traj.position(times)
    inside = pf > a_f + DET_TOL
    return bool(np.all(~inside | (pf <= pl + offset - half + 1e-6)))


def default_margin(robot: Robot) -> float:
    """The default margin of a robot, m: :data:`BASE_MARGIN` plus
    :data:`MARGIN_SIGMAS` standard deviations of the drift its noise adds over
    a stop from v_max (by the distance or the time it takes to brake)."""
    lim = robot.limits
    brake = lim.v_max * lim.v_max / (-2.0 * lim.a_min) if robot.noise == "distance" else lim.v_max / -lim.a_min
    return BASE_MARGIN + MARGIN_SIGMAS * robot.sigma * math.sqrt(brake)


def robot_margins(scenario: Scenario, margin: Margins) -> dict[str, float]:
    """Each robot's margin: ``margin`` for all (a number), per robot (a
    mapping, the others at their default), or the defaults (None)."""
    out = {r.id: default_margin(r) for r in scenario.robots}
    if margin is None:
        return out
    if isinstance(margin, Mapping):
        for rid, m in margin.items():
            if rid not in out:
                raise InvalidInput(f"margin names unknown robot {rid!r}")
            out[rid] = _check_margin(m, f"margin of robot {rid!r}")
        return out
    m = _check_margin(margin, "margin")
    return {rid: m for rid in out}


def _check_margin(value: float, name: str) -> float:
    m = float(value)
    if not (math.isfinite(m) and m >= 0.0):
        raise InvalidInput(f"{name} must be finite and >= 0 m, got {value}")
    return m


def dependency_graph(
    scenario: Scenario,
    plan: Plan | Mapping[str, Track],
    *,
    margin: Margins = None,
    zones: Mapping[tuple[str, str], Sequence[ConflictZone]] | None = None,
) -> DependencyGraph:
    """The plan's order at every zone, with each follower's stop line.

    scenario: the fleet (zones from :func:`pvtplan.geometry.scenario_zones`
        unless ``zones`` is given).
    plan: a Plan with every robot's trajectory, or each robot's :class:`Track`
        (a replanned fleet).
    margin: m, >= 0: how far before a zone a follower stops (plus its braking
        distance at run time): one number, a mapping robot -> m, or None for
        each robot's :func:`default_margin`.

    Raises InvalidInput when the plan lacks a robot, or when a follower would
    have to wait for ever (its leader parks inside the zone).
    """
    margins = robot_margins(scenario, margin)
    tracks = plan_tracks(scenario, plan) if isinstance(plan, Plan) else dict(plan)
    for r in scenario.robots:
        if r.id not in tracks:
            raise InvalidInput(f"no planned motion for robot {r.id!r}")
    all_zones = scenario_zones(scenario) if zones is None else zones
    zone_list: list[ConflictZone] = [z for key in sorted(all_zones, key=_pair_key(scenario)) for z in all_zones[key]]
    warnings: list[str] = []
    orders = [o for k, z in enumerate(zone_list)
              if (o := _decide(k, z, tracks[z.a], tracks[z.b], warnings)) is not None]
    deps = []
    for o in orders:
        z = zone_list[o.zone]
        lead = tracks[o.leader]
        n = lead.release_position(z.zone_of(o.leader)[1])
        if not math.isfinite(lead.exists_until) and n > lead.length + DET_TOL:
            raise InvalidInput(
                f"robot {o.follower!r} is planned through zone {o.zone} after robot {o.leader!r}, "
                f"which parks inside it at its goal: the plan does not fit the model (at_goal 'stay')"
            )
        if o.kind == "band" and not o.overlap and not _headway_kept(o, z, tracks):
            warnings.append(f"zone {o.zone} ({z.a!r}/{z.b!r}): the plan does not keep {o.follower!r} "
                            f"behind the headway of {o.leader!r} while both are in the zone")
        entry = z.zone_of(o.follower)[0]
        band = z.band_for(o.follower) if o.kind == "band" else None
        deps.append(Dependency(
            zone=o.zone, follower=o.follower, leader=o.leader, kind=o.kind, entry=entry,
            stop=entry - margins[o.follower], release=n, t_entry=o.t_entry, t_release=o.t_release,
            offset=band.offset if band else 0.0, half=band.half if band else 0.0, overlap=o.overlap,
        ))
    for w in warnings:
        log.warning("%s", w)
    return DependencyGraph(scenario.ids, tuple(zone_list), tuple(deps), margins, tuple(warnings))


def _pair_key(scenario: Scenario) -> Any:
    index = {rid: k for k, rid in enumerate(scenario.ids)}

    def key(pair: tuple[str, str]) -> tuple[int, int]:
        return (index[pair[0]], index[pair[1]])

    return key


def explicit_graph(
    scenario: Scenario, zones: Sequence[ConflictZone], orders: Iterable[tuple[int, str]],
    *, margin: Margins = None,
) -> DependencyGraph:
    """A graph with the orders given, not read from a plan: ``orders`` are
    (zone index, leader id) pairs. For tests and what-if studies: the
    deadlock-freedom argument holds only for orders a plan realises."""
    margins = robot_margins(scenario, margin)
    deps = []
    for k, leader in orders:
        z = zones[k]
        follower = z.other(leader)
        band = z.band_for(follower)
        entry = z.zone_of(follower)[0]
        deps.append(Dependency(k, follower, leader, "crossing" if band is None else "band", entry,
                               entry - margins[follower], z.zone_of(leader)[1], math.nan, math.nan,
                               band.offset if band else 0.0, band.half if band else 0.0))
    return DependencyGraph(scenario.ids, tuple(zones), tuple(deps), margins)
