"""Closed-loop execution of a plan, many runs at once (docs/execution.md).

Every run is one column of arrays of shape ``runs x robots``; a step advances
all runs together, so 1,000 runs cost about as much Python as one.

The robot model (per run and robot):

- its *nominal* position ``N`` is what its own controller drives (its
  odometry): speed in ``[0, v_max(N)]`` (speed limits, turn speeds and, for a
  robot that parks, the braking curve to its goal), acceleration in
  ``[a_min, a_max]``, never backwards;
- its true position is ``X = N + E``, ``E`` the tracking error: a Brownian
  motion on the robot's noise clock (docs/model.md section 3) that grows while
  the robot moves (``distance``: by the distance driven; ``time``: by the time
  spent moving). A robot at rest does not creep, so its error stays as it is
  (for ``time`` robots that the plan has waiting this is less drift than the
  model assumes);
- it *tracks its planned timing*: while it is on its plan it drives the plan
  exactly (so without faults and without the supervisor ``X`` is the model's
  ``p(t) + sigma W(tau(t))``); once held or slowed it catches up, at most at
  ``v_max``, with a gap law ``v = v_plan + min(sqrt(2 b g), g / tau)`` (``b``
  half its weaker acceleration bound, ``tau`` 0.5 s), and rejoins the plan
  when within 1 mm and 1 cm/s of it;
- the floor is its path: its true position is never behind its start, and
  it has arrived when its nominal or its true position reaches its goal (a
  ``leave`` robot leaves the floor there; a robot that parks creeps on until
  it truly is at its goal, and stands there).

The supervisor (``supervisor=True``) reads the true positions. For each
robot it takes the lowest *limit* over the dependencies whose leader has not
yet left: the stop line (crossing zones) or the headway limit (band zones);
the robot may not be where it could not stop before that limit braking at
``a_min``: ``X + v^2 / (2 |a_min|) <= limit``. Each step keeps that exactly
for the nominal motion (braking within the step when needed); only noise can
push a robot past its limit, and the margin is there for that. A leader has
left once it is its own margin beyond the zone's exit (or off the floor, or
parked beyond the exit). Known obstacles hold a robot before them while they
are closed, if its plan passes after them or it is too late to pass before.
When robots hold one another at rest in a cycle, their margins are dropped
(:meth:`_Edges.resolve`; docs/model.md section 8.3: without margins no such
cycle can last).

Faults (:mod:`.faults`) stop or slow robots; a stopped robot brakes at
``a_min``.

Collisions are footprint overlaps, tested exactly (:func:`.footprints.overlap`)
on the footprints *swept during the step*: each robot's rectangle is
lengthened by the distance it moved in the step and centred on the middle of
that stretch, so that an overlap between two steps is not missed (on straight
paths that rectangle is exactly the area the footprint swept; at a polyline
corner it is the mid-step heading's). At the default step of 0.05 s a robot
moves at most ``0.05 v_max`` (15 cm at 3 m/s) per step.

A run is *deadlocked* when for 1 s every robot on the floor that has not
parked is at rest, held by the supervisor (it would move otherwise), with no
fault to wait out and no robot yet to start: nothing can change any more.
When one of them is held by a known obstacle that never opens (a closed
area, too late to pass it before it closed), the run is *blocked* instead.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from ..model import ConflictZone, Plan, Scenario
from .deps import DependencyGraph, Margins, Track, dependency_graph, plan_tracks, robot_margins
from .faults import Fault, RandomStops, Slowdown, Stop
from .footprints import Paths, overlap
from .results import Collision, ExecutionReport, Trace

__all__ = ["DEFAULT_DT", "Replanner", "execute_plan", "planned_stops"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: s. Default simulation step.
DEFAULT_DT = 0.05

_RELEASE_TOL = 1e-6  # m: a leader within this of its release position has left
_CHASE_TAU = 0.5  # s: the catch-up law is linear in the gap below 2 b tau^2
_SNAP_P = 1e-3  # m
_SNAP_V = 1e-2  # m/s
_FREEZE_S = 1.0  # s of frozen state that make a deadlock
_HELD_EPS = 1e-9  # m/s: a speed lowered by more than this was held
_DOCK_TOL = 1e-6  # m: a robot this close to its goal is there
_WAIT_BIN = 1.0  # s: time bins of the waiting profile

#: A replanning hook: (run, t, measured states {id: (s, v)}, current tracks) -> new tracks, or None to keep.
Replanner = Callable[[int, float, Mapping[str, tuple[float, float]], Mapping[str, Track]],
                     "Mapping[str, Track] | None"]


def planned_stops(track: Track) -> int:
    """Times the planned motion comes to rest before its goal."""
    segs = track.traj.segments
    n = 0
    for seg in segs[:-1]:
        if seg.v > 1e-9 and seg.v_end <= 1e-9:
            n += 1
    return n


@dataclass(frozen=True)
class _Fleet:
    """Per-robot constants, robot k in column k."""

    ids: tuple[str, ...]
    L: FloatArray
    B: FloatArray
    A: FloatArray
    vmax: FloatArray
    sigma: FloatArray
    time_clock: BoolArray
    stay: BoolArray
    half_len: FloatArray
    half_wid: FloatArray
    # speed limits as pieces (robots, pieces): [lo, hi) at v; padding lo = inf
    lim_lo: FloatArray
    lim_hi: FloatArray
    lim_v: FloatArray

    @staticmethod
    def of(scenario: Scenario, tracks: Mapping[str, Track]) -> "_Fleet":
        robots = scenario.robots
        pieces = [r.effective_speed_limits for r in robots]
        m = max((len(p) for p in pieces), default=0)
        lo = np.full((len(robots), m), np.inf)
        hi = np.full((len(robots), m), np.inf)
        lv = np.full((len(robots), m), np.inf)
        for k, ps in enumerate(pieces):
            for j, sl in enumerate(ps):
                lo[k, j], hi[k, j], lv[k, j] = sl.p_lo, sl.p_hi, sl.v_max
        return _Fleet(
            ids=scenario.ids,
            L=np.array([tracks[r.id].length for r in robots]),
            B=np.array([-r.limits.a_min for r in robots]),
            A=np.array([r.limits.a_max for r in robots]),
            vmax=np.array([r.limits.v_max for r in robots]),
            sigma=np.array([r.sigma for r in robots]),
            time_clock=np.array([r.noise == "time" for r in robots]),
            stay=np.array([r.at_goal == "stay" for r in robots]),
            half_len=np.array([0.5 * r.length for r in robots]),
            half_wid=np.array([0.5 * r.width for r in robots]),
            lim_lo=lo, lim_hi=hi, lim_v=lv,
        )

    def speed_cap(self, n: FloatArray) -> FloatArray:
        """Highest speed at nominal positions ``n`` (runs, robots) from which every
        speed limit ahead can still be met braking at a_min."""
        cap = np.broadcast_to(self.vmax, n.shape).copy()
        for j in range(self.lim_lo.shape[1]):
            lo, hi, v = self.lim_lo[:, j], self.lim_hi[:, j], self.lim_v[:, j]
            ahead = np.sqrt(v * v + 2.0 * self.B * np.maximum(lo - n, 0.0))
            here = np.where(n < hi, np.where(n >= lo, v, ahead), np.inf)
            np.minimum(cap, here, out=cap)
        return cap


class _Reference:
    """The planned positions and speeds at every step: shared by all runs
    (shape (steps, robots)) until a run is replanned, then per run."""

    def __init__(self, times: FloatArray, tracks: Mapping[str, Track], ids: Sequence[str]) -> None:
        self.times = times
        self.P, self.V = _sample(times, [tracks[rid] for rid in ids])
        self.per_run: dict[int, tuple[int, FloatArray, FloatArray]] = {}

    def replace(self, run: int, k0: int, tracks: Sequence[Track]) -> None:
        P, V = _sample(self.times[k0:], tracks)
        self.per_run[run] = (k0, P, V)

    def at(self, k: int, runs: int) -> tuple[FloatArray, FloatArray]:
        if not self.per_run:
            return self.P[k], self.V[k]
        P = np.broadcast_to(self.P[k], (runs, self.P.shape[1])).copy()
        V = np.broadcast_to(self.V[k], (runs, self.V.shape[1])).copy()
        for r, (k0, pr, vr) in self.per_run.items():
            P[r], V[r] = pr[k - k0], vr[k - k0]
        return P, V


def _sample(times: FloatArray, tracks: Sequence[Track]) -> tuple[FloatArray, FloatArray]:
    P = np.empty((times.size, len(tracks)))
    V = np.empty((times.size, len(tracks)))
    for j, tr in enumerate(tracks):
        p, v, _a = tr.traj.at(times)
        P[:, j] = tr.offset + p
        V[:, j] = v
        if tr.robot.at_goal == "leave":
            # a late robot that drives off keeps its arrival speed past the goal
            after = times > tr.traj.arrival_time
            va = tr.traj.v_arrival
            P[after, j] = tr.length + va * (times[after] - tr.traj.arrival_time)
            V[after, j] = va
    return P, V


class _Edges:
    """The supervisor's dependencies as arrays: two directed edges per zone
    (zone k's a leads b: edge 2k; b leads a: 2k + 1), active per run."""

    def __init__(self, zones: Sequence[ConflictZone], ids: Sequence[str], runs: int,
                 margins: Mapping[str, float], lengths: FloatArray) -> None:
        index = {rid: k for k, rid in enumerate(ids)}
        n = 2 * len(zones)
        self.runs = runs
        self.zones = tuple(zones)
        self.n_robots = len(ids)
        self.follower = np.empty(n, dtype=np.intp)
        self.leader = np.empty(n, dtype=np.intp)
        self.entry = np.empty(n)
        self.margin = np.empty(n)
        self.lead_margin = np.empty(n)
        self.goal = np.empty(n)
        self.band = np.zeros(n, dtype=bool)
        self.offset = np.zeros(n)
        self.half = np.zeros(n)
        for k, z in enumerate(zones):
            for side, (lead, fol) in enumerate(((z.a, z.b), (z.b, z.a))):
                e = 2 * k + side
                self.follower[e], self.leader[e] = index[fol], index[lead]
                self.entry[e] = z.zone_of(fol)[0]
                self.margin[e] = margins[fol]
                self.lead_margin[e] = margins[lead]
                self.goal[e] = lengths[index[fol]]
                band = z.band_for(fol) if getattr(z, "band", None) is not None else None
                if band is not None:
                    self.band[e] = True
                    self.offset[e], self.half[e] = band.offset, band.half
        self.exit = np.full(n, np.inf)
        self.active = np.zeros((runs, n), dtype=bool)
        self.released = np.zeros((runs, n), dtype=bool)
        self.relaxed = np.zeros((runs, n), dtype=bool)  # the follower's margin dropped
        self.relaxed_exit = np.zeros((runs, n), dtype=bool)  # the leader's margin beyond the exit dropped
        self.relaxations = 0
        self._group()

    def load(self, graph: DependencyGraph, runs: slice | int) -> None:
        """Put ``graph``'s dependencies in place for ``runs``."""
        self.active[runs] = False
        self.released[runs] = False
        self.relaxed[runs] = False
        self.relaxed_exit[runs] = False
        for d in graph.dependencies:
            z = self.zones[d.zone]
            e = 2 * d.zone + (0 if d.leader == z.a else 1)
            self.active[runs, e] = True
            self.exit[e] = d.release

    def compress(self) -> None:
        """Drop the edges no run uses (for the one-plan case)."""
        keep = np.flatnonzero(self.active.any(axis=0))
        for name in ("follower", "leader", "entry", "margin", "lead_margin", "goal", "band", "offset", "half",
                     "exit"):
            setattr(self, name, getattr(self, name)[keep])
        for name in ("active", "released", "relaxed", "relaxed_exit"):
            setattr(self, name, getattr(self, name)[:, keep])
        self._group()

    def _group(self) -> None:
        self.band_edges = np.flatnonzero(self.band)
        self.stop = self.entry - self.margin
        order = np.argsort(self.follower, kind="stable")
        self.order = order
        f = self.follower[order]
        self.starts = np.flatnonzero(np.r_[True, f[1:] != f[:-1]]) if f.size else np.zeros(0, dtype=np.intp)
        self.groups = f[self.starts] if f.size else np.zeros(0, dtype=np.intp)

    def limits(self, X: FloatArray, gone: BoolArray, parked: BoolArray) -> tuple[FloatArray, FloatArray]:
        """Each robot's limit (runs, robots) and each edge's (runs, edges).

        A leader has left once it is its own margin beyond the zone's exit
        (noise may carry a slow robot back a little), or has left the floor, or
        stands parked beyond the exit."""
        lead = self.leader
        Xl = X[:, lead]
        beyond = np.where(self.relaxed_exit, self.exit, self.exit + self.lead_margin)
        self.released |= (Xl >= beyond - _RELEASE_TOL) | gone[:, lead] | (parked[:, lead] & (Xl >= self.exit - _RELEASE_TOL))
        exact = np.broadcast_to(self.entry, X.shape[:1] + self.entry.shape)
        if self.band_edges.size:
            exact = exact.copy()
            for e in self.band_edges:
                exact[:, e] = np.maximum(self.entry[e], X[:, int(lead[e])] + self.offset[e] - self.half[e])
        lim = np.where(self.relaxed, exact, exact - self.margin)
        if self.band_edges.size:
            # a follower may always reach its own goal if the exact headway allows it
            b = self.band_edges
            goal = self.goal[b]
            lim[:, b] = np.maximum(lim[:, b], np.where(goal <= exact[:, b], goal, -np.inf))
        lim_e = np.where(self.active & ~self.released, lim, np.inf)
        out = np.full((X.shape[0], self.n_robots), np.inf)
        if self.order.size:
            out[:, self.groups] = np.minimum.reduceat(lim_e[:, self.order], self.starts, axis=1)
        return out, lim_e

    def resolve(self, lim_e: FloatArray, Lim: FloatArray, held_at_rest: BoolArray) -> None:
        """Drop the margins of every robot on a cycle of robots held at rest,
        each by the next (docs/model.md, section 8: without margins such a
        cycle cannot last)."""
        runs, k = held_at_rest.shape
        f, lead = self.follower, self.leader
        binding = np.isfinite(lim_e) & (lim_e <= Lim[:, f] + 1e-12) & held_at_rest[:, f]
        if not binding.any():
            return
        nxt = np.full((runs, k + 1), k, dtype=np.intp)  # column k: "waits for nobody"
        r, e = np.nonzero(binding)
        nxt[r, f[e]] = lead[e]
        flat = nxt.ravel()
        base = (np.arange(runs) * (k + 1))[:, None]
        cur = nxt[:, :k].copy()
        own = np.arange(k)
        on_cycle = np.zeros((runs, k), dtype=bool)
        for _ in range(k):
            on_cycle |= cur == own
            cur = flat[base + cur]
            if (cur == k).all():
                break
        if on_cycle.any():
            live = self.active & ~self.released
            fresh = live & ((~self.relaxed & on_cycle[:, f]) | (~self.relaxed_exit & on_cycle[:, lead]))
            self.relaxations += int(fresh.any(axis=1).sum())
            self.relaxed |= live & on_cycle[:, f]
            self.relaxed_exit |= live & on_cycle[:, lead]


class _Closures:
    """Known obstacles (closed stretches of a robot's path for a time) as holds:
    a robot planned to pass after one may not pass its stop line before it
    until it opens; a robot planned to pass before one that can no longer
    clear it in time at full speed waits for it to open too. Also counts the
    runs in which a robot was inside one while it was closed."""

    def __init__(self, scenario: Scenario, tracks: Mapping[str, Track], runs: int, margins: Mapping[str, float],
                 vmax: FloatArray) -> None:
        index = {rid: k for k, rid in enumerate(scenario.ids)}
        rows = [(index[ob.robot], ob) for ob in scenario.obstacles if ob.t[0] < ob.t[1] and ob.p[0] < ob.p[1]]
        self.robot = np.array([k for k, _ in rows], dtype=np.intp)
        self.t_lo = np.array([ob.t[0] for _, ob in rows])
        self.t_hi = np.array([ob.t[1] for _, ob in rows])
        self.p_lo = np.array([ob.p[0] for _, ob in rows])
        self.p_hi = np.array([ob.p[1] for _, ob in rows])
        self.margin = np.array([margins[scenario.robots[k].id] for k in self.robot])
        self.vmax = vmax[self.robot] if rows else np.zeros(0)
        self.after = np.ones((runs, len(rows)), dtype=bool)
        self.set_sides(tracks, slice(None), scenario.ids)
        self.intruded = np.zeros(runs, dtype=bool)

    def set_sides(self, tracks: Mapping[str, Track], runs: slice | int, ids: Sequence[str]) -> None:
        """Which side of each closure the tracks pass (after: below its lower-right corner)."""
        for j, k in enumerate(self.robot):
            tr = tracks[ids[int(k)]]
            t_lo = float(np.clip(self.t_lo[j], -1e12, 1e12))
            self.after[runs, j] = not tr.position(t_lo) >= self.p_hi[j] - 1e-6

    def limits(self, t: float, X: FloatArray, Lim: FloatArray) -> tuple[FloatArray, BoolArray, BoolArray]:
        """The robots' limits with the closures' holds, and which robots a
        closure holds that never opens, and one that will (runs, robots)."""
        forever = np.zeros(Lim.shape, dtype=bool)
        for_now = np.zeros(Lim.shape, dtype=bool)
        if not self.robot.size:
            return Lim, forever, for_now
        Xo = X[:, self.robot]
        late = self.after | (t + (self.p_hi - Xo) / self.vmax > self.t_lo)
        hold = (t < self.t_hi) & (Xo < self.p_lo) & late
        lim = np.where(hold, self.p_lo - self.margin, np.inf)
        out = Lim.copy()
        for j, k in enumerate(self.robot):
            out[:, k] = np.minimum(out[:, k], lim[:, j])
            forever[:, k] |= hold[:, j] & ~np.isfinite(self.t_hi[j])
            for_now[:, k] |= hold[:, j] & np.isfinite(self.t_hi[j])
        return out, forever, for_now

    def check(self, t0: float, t1: float, X0: FloatArray, X1: FloatArray, exists: BoolArray) -> None:
        if not self.robot.size:
            return
        lo = np.minimum(X0, X1)[:, self.robot]
        hi = np.maximum(X0, X1)[:, self.robot]
        closed = (t1 > self.t_lo) & (t0 < self.t_hi)
        inside = (hi > self.p_lo + 1e-6) & (lo < self.p_hi - 1e-6) & closed & exists[:, self.robot]
        self.intruded |= inside.any(axis=1)


class _Faults:
    """Injected faults sampled per run; ``at(t)`` says who is stopped and each robot's speed cap."""

    def __init__(self, faults: Sequence[Fault], ids: Sequence[str], tracks: Sequence[Track], runs: int,
                 rng: np.random.Generator, vmax: FloatArray) -> None:
        index = {rid: k for k, rid in enumerate(ids)}
        t0 = np.array([tr.traj.t_start for tr in tracks])
        t1 = np.array([tr.traj.arrival_time for tr in tracks])
        self.rows = np.arange(runs)
        self.timed: list[tuple[bool, IntArray, FloatArray, FloatArray, float]] = []
        self.random: list[RandomStops] = []
        self.vmax = vmax
        for f in faults:
            if isinstance(f, RandomStops):
                self.random.append(f)
                continue
            who = (np.full(runs, index[f.robot], dtype=np.intp) if f.robot is not None
                   else rng.integers(0, len(ids), size=runs).astype(np.intp))
            at = np.full(runs, f.at) if f.at is not None else rng.uniform(t0[who], t1[who])
            frac = f.fraction if isinstance(f, Slowdown) else 0.0
            self.timed.append((isinstance(f, Stop), who, at, at + f.duration, frac))
        self.until = np.full((runs, len(ids)), -np.inf)  # random stops in progress
        self.rng = rng
        self.stop_count = np.zeros((runs, len(ids)), dtype=np.int64)

    @property
    def any(self) -> bool:
        return bool(self.timed or self.random)

    def at(self, t: float, dt: float, on_way: BoolArray) -> tuple[BoolArray, FloatArray]:
        runs, k = on_way.shape
        stopped = np.zeros((runs, k), dtype=bool)
        cap = np.broadcast_to(self.vmax, (runs, k)).copy()
        for is_stop, who, start, end, frac in self.timed:
            act = (t >= start) & (t < end)
            if is_stop:
                stopped[self.rows, who] |= act
            else:
                cap[self.rows, who] = np.where(act, np.minimum(cap[self.rows, who], frac * self.vmax[who]),
                                               cap[self.rows, who])
        for rs in self.random:
            fresh = on_way & (self.until <= t) & (self.rng.random((runs, k)) < -math.expm1(-rs.rate * dt))
            if fresh.any():
                dur = self.rng.uniform(rs.lo, rs.hi, size=(runs, k))
                self.until = np.where(fresh, t + dur, self.until)
                self.stop_count += fresh
        stopped |= self.until > t
        return stopped, cap

    def pending(self, t: float) -> BoolArray:
        """(runs,) whether a timed fault is still to come or under way (a frozen
        run then is not yet a deadlock: the fault may be what holds it)."""
        out = np.zeros(self.rows.size, dtype=bool)
        for _is_stop, _who, _start, end, _frac in self.timed:
            out |= t < end
        return out


def _horizon(plan_end: float, faults: Sequence[Fault]) -> float:
    extra = 0.0
    for f in faults:
        if isinstance(f, Stop):
            extra += f.duration
        elif isinstance(f, Slowdown):
            extra += f.duration / f.fraction
        else:
            extra += 10.0 * f.hi + 5.0 * f.rate * plan_end * f.hi
    return plan_end + max(60.0, 2.0 * plan_end) + 2.0 * extra


def execute_plan(
    scenario: Scenario,
    plan: Plan | Mapping[str, Track],
    *,
    runs: int = 1000,
    faults: Sequence[Fault] = (),
    supervisor: bool = True,
    margin: Margins = None,
    dt: float = DEFAULT_DT,
    seed: int | np.random.Generator = 0,
    trace_runs: int = 0,
    horizon: float | None = None,
    graph: DependencyGraph | None = None,
    replanner: Replanner | None = None,
    replan_every: float | None = None,
    resolve: bool = True,
    label: str = "",
    progress: Callable[[float, float], None] | None = None,
) -> ExecutionReport:
    """Execute ``plan`` ``runs`` times on the floor the scenario describes.

    plan: a solved Plan, or every robot's :class:`Track`.
    runs: closed-loop runs (vectorised together).
    faults: injected faults (:func:`pvtplan.execute.parse_fault`).
    supervisor: apply the order-preserving rule (False: every robot just
        tracks its timetable, whatever the others do).
    margin: m, the supervisor's margin before a zone: one number, per robot,
        or None for each robot's default (:func:`pvtplan.execute.default_margin`).
    dt: s, the simulation step (> 0, at most 0.2).
    seed: random seed or Generator (noise, random faults).
    trace_runs: keep the executed motions of the first this many runs.
    horizon: s, when to give up on a run (default: well beyond the plan's
        makespan and the injected delays).
    graph: the dependencies to enforce (default: the plan's,
        :func:`pvtplan.execute.dependency_graph`).
    replanner, replan_every: replan every run every ``replan_every`` s from
        its measured states (see :func:`pvtplan.execute.closed_loop_replanner`).
    resolve: drop the margins of a cycle of robots that hold one another at
        rest (docs/model.md section 8); False only to show what it prevents.
    label: names the report (figures, tables).
    progress: called with (simulated time, horizon) now and then.

    Returns an :class:`ExecutionReport`.
    """
    t_wall = time.perf_counter()
    if runs < 1:
        raise InvalidInput(f"runs must be >= 1, got {runs}")
    if not (math.isfinite(dt) and 0.0 < dt <= 0.2):
        raise InvalidInput(f"dt must be in (0, 0.2] s, got {dt}")
    if (replanner is None) != (replan_every is None):
        raise InvalidInput("replanner and replan_every go together")
    if replan_every is not None and not (replan_every >= dt):
        raise InvalidInput(f"replan_every must be >= dt ({dt} s), got {replan_every}")
    tracks = plan_tracks(scenario, plan) if isinstance(plan, Plan) else dict(plan)
    if graph is None and supervisor:
        graph = dependency_graph(scenario, tracks, margin=margin)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    loop = _Loop(scenario, tracks, runs, list(faults), supervisor, margin, dt, rng, trace_runs, horizon,
                 graph, replanner, replan_every)
    loop.resolve = resolve
    return loop.run(progress, tuple(f.spec for f in faults), label, t_wall)


class _Loop:
    def __init__(self, scenario: Scenario, tracks: dict[str, Track], runs: int, faults: list[Fault],
                 supervisor: bool, margin: Margins, dt: float, rng: np.random.Generator, trace_runs: int,
                 horizon: float | None, graph: DependencyGraph | None, replanner: Replanner | None,
                 replan_every: float | None) -> None:
        self.scenario, self.runs, self.dt, self.rng = scenario, runs, dt, rng
        self.ids = scenario.ids
        self.tracks = [dict(tracks) for _ in range(runs)] if replanner is not None else [tracks]
        ordered = [tracks[rid] for rid in self.ids]
        self.fleet = _Fleet.of(scenario, tracks)
        self.paths = Paths.of(scenario.robots)
        t0 = min(tr.traj.t_start for tr in ordered)
        t_end = max(tr.traj.arrival_time for tr in ordered)
        self.plan_makespan = t_end
        end = _horizon(t_end, faults) if horizon is None else float(horizon)
        n_steps = max(1, int(math.ceil((end - t0) / dt)))
        self.times: FloatArray = np.asarray(t0 + dt * np.arange(n_steps + 1), dtype=float)
        self.ref = _Reference(self.times, tracks, self.ids)
        self.t_start = np.array([tr.traj.t_start for tr in ordered])
        # per run: a replanned run has its own timetable
        self.arr_plan = np.tile(np.array([tr.traj.arrival_time for tr in ordered]), (runs, 1))
        self.present = np.array([tr.robot.at_start == "present" or tr.offset > 0 for tr in ordered])
        self.faults = _Faults(faults, self.ids, ordered, runs, rng, self.fleet.vmax)
        self.supervisor = supervisor
        self.margin = margin
        self.margins = dict(graph.margins) if graph is not None else robot_margins(scenario, margin)
        self.edges: _Edges | None = None
        if supervisor and graph is not None:
            self.edges = _Edges(graph.zones, self.ids, runs, graph.margins, self.fleet.L)
            self.edges.load(graph, slice(None))
            if replanner is None:
                self.edges.compress()
        self.replanner, self.replan_every = replanner, replan_every
        self.resolve = True
        self.trace_runs = min(max(int(trace_runs), 0), runs)
        zones = graph.zones if graph is not None else ()
        index = {rid: k for k, rid in enumerate(self.ids)}
        if graph is None:
            from ..geometry import scenario_zones

            pairs = sorted({(index[a], index[b]) for (a, b), zs in scenario_zones(scenario).items() if zs})
        else:
            pairs = sorted({(index[z.a], index[z.b]) for z in zones})
        self.pair_a = np.array([p[0] for p in pairs], dtype=np.intp)
        self.pair_b = np.array([p[1] for p in pairs], dtype=np.intp)
        self.planned = np.array([planned_stops(tr) for tr in ordered], dtype=np.int64)
        self.closures = _Closures(scenario, tracks, runs, self.margins, self.fleet.vmax)

    def run(self, progress: Callable[[float, float], None] | None, faults: tuple[str, ...], label: str,
            t_wall: float) -> ExecutionReport:
        R, K = self.runs, len(self.ids)
        fl = self.fleet
        offsets = np.array([self.tracks[0][rid].offset for rid in self.ids])
        N = np.broadcast_to(offsets, (R, K)).copy()
        v = np.broadcast_to(np.array([self.tracks[0][rid].traj.v_start for rid in self.ids]), (R, K)).copy()
        E = np.zeros((R, K))
        X = N + E
        on_plan = np.ones((R, K), dtype=bool)
        started = np.zeros((R, K), dtype=bool)
        done = np.zeros((R, K), dtype=bool)
        arrival = np.full((R, K), np.nan)
        waiting = np.zeros((R, K))
        stops = np.zeros((R, K), dtype=np.int64)
        collided = np.zeros(R, dtype=bool)
        pair_hit = np.zeros((R, self.pair_a.size), dtype=bool)
        collisions: list[Collision] = []
        deadlocked = np.zeros(R, dtype=bool)
        blocked = np.zeros(R, dtype=bool)
        frozen_for = np.zeros(R)
        n_bins = int(math.ceil((self.times[-1] - self.times[0]) / _WAIT_BIN)) + 1
        wait_profile = np.zeros((n_bins, K))
        noisy = bool(np.any(fl.sigma > 0))
        tr_X: list[FloatArray] = []
        tr_v: list[FloatArray] = []
        tr_ex: list[BoolArray] = []
        tr_t: list[float] = []
        Rt = self.trace_runs
        exists = self.present[None, :] & np.ones((R, K), dtype=bool)
        if Rt:
            tr_X.append(X[:Rt].copy())
            tr_v.append(np.where(exists[:Rt], v[:Rt], 0.0))
            tr_ex.append(exists[:Rt].copy())
            tr_t.append(float(self.times[0]))
        replans = 0
        next_replan = (self.times[0] + self.replan_every) if self.replan_every is not None else math.inf
        dt = self.dt
        Bc = 0.5 * np.minimum(fl.A, fl.B)
        last = 0
        for k in range(self.times.size - 1):
            t0, t1 = float(self.times[k]), float(self.times[k + 1])
            if self.replanner is not None and t0 >= next_replan - 1e-9:
                replans += self._replan(k, t0, X, v, done | deadlocked[:, None], started, N, E, on_plan)
                next_replan += float(self.replan_every or math.inf)
            P0, _V0 = self.ref.at(k, R)
            P1, V1 = self.ref.at(k + 1, R)
            starting = ~started & (t1 > self.t_start)
            started |= starting
            act = started & ~done
            gone = done & ~fl.stay
            stopped, slow_cap = self.faults.at(t0, dt, act)
            if self.edges is not None:
                Lim, lim_e = self.edges.limits(X, gone, done & fl.stay)
            else:
                Lim = np.full((R, K), np.inf)
                lim_e = np.zeros((R, 0))
            if self.supervisor:
                Lim, shut_out, shut_for_now = self.closures.limits(t0, X, Lim)
            else:
                shut_out = shut_for_now = np.zeros((R, K), dtype=bool)
            B = fl.B
            # a robot that parks and whose timetable is done but which stands
            # short of its goal docks: it creeps on until it truly is there
            docking = act & fl.stay & (N >= fl.L - 1e-9) & (X < fl.L - _DOCK_TOL)
            cand = (on_plan & act & ~stopped & ~docking & (V1 <= slow_cap + 1e-12)
                    & (P1 + E + V1 * V1 / (2.0 * B) <= Lim + 1e-12))
            # catching up with the timetable (or slowing down when ahead)
            g = np.where(docking, fl.L - X, P0 - N)
            ag = np.abs(g)
            v_des = np.where(docking, 0.0, V1) + np.sign(g) * np.minimum(np.sqrt(2.0 * Bc * ag), ag / _CHASE_TAU)
            cap = np.minimum(fl.speed_cap(N), slow_cap)
            goal_room = np.where(docking, fl.L - X, fl.L - N)
            cap = np.where(fl.stay, np.minimum(cap, np.sqrt(2.0 * B * np.maximum(goal_room, 0.0))), cap)
            v_t = np.where(stopped, 0.0, np.clip(v_des, 0.0, cap))
            lo = np.maximum(v - B * dt, 0.0)
            v_free = np.minimum(np.maximum(v_t, lo), v + fl.A * dt)
            room = Lim - X
            c = 0.5 * B * dt
            rad = c * c + 2.0 * B * (room - 0.5 * v * dt)
            with np.errstate(invalid="ignore"):
                v_sup = np.where(rad >= 0.0, np.sqrt(np.maximum(rad, 0.0)) - c, -np.inf)
            v_new = np.maximum(np.minimum(v_free, v_sup), lo)
            held = act & ~cand & ~stopped & (v_new < v_free - _HELD_EPS)
            stopping = (v_new <= 0.0) & (v > 0.0)
            stop_room = np.where(stopped, 0.0, np.minimum(room, np.where(fl.stay, goal_room, np.inf)))
            with np.errstate(divide="ignore", invalid="ignore"):
                decel = np.clip(v * v / (2.0 * np.maximum(stop_room, 1e-12)), v / dt, B)
                disp_stop = np.where(stopping, v * v / (2.0 * decel), 0.0)
            disp = np.where(stopping, disp_stop, 0.5 * (v + v_new) * dt)
            N_new = np.where(cand, P1, N + disp)
            v_new = np.where(cand, V1, np.where(stopping, 0.0, v_new))
            N_new = np.where(act, N_new, N)
            v_new = np.where(act, v_new, v)
            on_new = np.where(act, cand, on_plan)
            # the nominal goal; a robot that parks may go on until its true position is there
            N_new = np.minimum(N_new, np.where(act, np.where(fl.stay, fl.L - np.minimum(E, 0.0), fl.L), np.inf))
            moved = N_new - N
            # the tracking error grows while the robot moves
            if noisy:
                dt_eff = t1 - np.maximum(t0, self.t_start)
                dtau = np.where(fl.time_clock, dt_eff * ((v > 0.0) | (v_new > 0.0)), moved)
                dtau = np.where(act, np.maximum(dtau, 0.0), 0.0)
                E_new = E + fl.sigma * np.sqrt(dtau) * self.rng.standard_normal((R, K))
            else:
                E_new = E
            # the floor is the path: nobody is behind its start, and a robot has
            # arrived when its nominal or its true position reaches the goal
            # (one that parks only once it truly is at its goal)
            X_new = np.where(act, np.maximum(N_new + E_new, 0.0), N_new + E_new)
            there = X_new >= fl.L - np.where(fl.stay, _DOCK_TOL, 0.0)
            by_plan = act & (N_new >= fl.L - 1e-9) & (~fl.stay | there) & ~docking
            by_floor = act & there & ~by_plan
            arrive = by_plan | by_floor
            if arrive.any():
                with np.errstate(divide="ignore", invalid="ignore"):
                    f_plan = np.clip((fl.L - N) / np.where(moved > 0, moved, np.inf), 0.0, 1.0)
                    f_floor = np.clip((fl.L - X) / np.where(X_new > X, X_new - X, np.inf), 0.0, 1.0)
                on_time = cand & (t0 < self.arr_plan) & (t1 >= self.arr_plan)
                t_plan = np.where(on_time, self.arr_plan, t0 + dt * f_plan)
                t_arr = np.where(by_plan, t_plan, t0 + dt * f_floor)
                arrival = np.where(arrive, t_arr, arrival)
                X_new = np.where(arrive, np.minimum(X_new, fl.L), X_new)
                v_new = np.where(arrive & fl.stay, 0.0, v_new)
            E_new = np.where(act, X_new - N_new, E_new)
            done_new = done | arrive
            # back on the timetable when close enough
            snap = (act & ~done_new & ~on_new & ~stopped & (np.abs(P1 - N_new) < _SNAP_P)
                    & (np.abs(V1 - v_new) < _SNAP_V) & (V1 <= slow_cap)
                    & (P1 + E_new + V1 * V1 / (2.0 * B) <= Lim))
            if snap.any():
                N_new = np.where(snap, P1, N_new)
                v_new = np.where(snap, V1, v_new)
                on_new = on_new | snap
                X_new = N_new + E_new
            gone_new = done_new & ~fl.stay
            exists_new = (self.present | started) & ~gone_new
            exists_old = (self.present | (started & ~starting)) & ~gone
            self.closures.check(t0, t1, X, X_new, exists_old | exists_new)
            # collisions on the footprints swept during the step
            if self.pair_a.size:
                hit = self._overlaps(X, X_new, exists_old | exists_new)
                fresh = hit & ~pair_hit
                if fresh.any():
                    for r, p in zip(*np.nonzero(fresh)):
                        collisions.append(Collision(int(r), t1, self.ids[self.pair_a[p]], self.ids[self.pair_b[p]]))
                    pair_hit |= hit
                    collided |= hit.any(axis=1)
            # statistics
            waiting += held * dt
            stops += act & (v > 0.0) & (v_new <= 0.0) & ~done_new
            wait_profile[int((t0 - self.times[0]) / _WAIT_BIN)] += held.mean(axis=0) * (dt / _WAIT_BIN)
            frozen = (done_new | (started & (v <= 0.0) & (v_new <= 0.0) & held)).all(axis=1)
            frozen &= started.all(axis=1) & ~done_new.all(axis=1) & ~self.faults.pending(t1)
            frozen &= ~(shut_for_now & ~done_new).any(axis=1)  # a closure that will open is a wait, not a deadlock
            frozen_for = np.where(frozen, frozen_for + dt, 0.0)
            stuck = frozen_for >= _FREEZE_S - 1e-9
            # frozen behind an area closed for ever is not a deadlock: nothing will open it
            shut = stuck & (shut_out & ~done_new).any(axis=1)
            blocked |= shut
            deadlocked |= stuck & ~shut
            if self.edges is not None:
                rest_held = held & (v <= 0.0) & (v_new <= 0.0)
                if self.resolve and rest_held.any():
                    self.edges.resolve(lim_e, Lim, rest_held)
            N, v, E, X, on_plan, done = N_new, v_new, E_new, X_new, on_new, done_new
            if Rt:
                tr_X.append(X[:Rt].copy())
                tr_v.append(np.where(exists_new[:Rt], v[:Rt], 0.0))
                tr_ex.append(exists_new[:Rt].copy())
                tr_t.append(t1)
            last = k + 1
            if progress is not None and k % 200 == 0:
                progress(t1, float(self.times[-1]))
            if (done.all(axis=1) | deadlocked | blocked).all():
                break
        finished = done.all(axis=1)
        makespan = np.where(finished, np.nanmax(np.where(done, arrival, -np.inf), axis=1), np.nan)
        unfinished = ~finished & ~deadlocked & ~blocked
        if unfinished.any():
            log.warning("%d of %d runs did not finish by t=%.1f s", int(unfinished.sum()), R, float(self.times[last]))
        trace = self._trace(tr_t, tr_X, tr_v, tr_ex) if Rt else None
        used = min(n_bins, int(math.ceil((self.times[last] - self.times[0]) / _WAIT_BIN)) + 1)
        return ExecutionReport(
            ids=self.ids, plan_makespan=self.plan_makespan, supervisor=self.supervisor, faults=faults, dt=dt,
            margins=self.margins, makespan=makespan, arrival=arrival, waiting=waiting, stops=stops,
            planned_stops=self.planned, collided=collided, collisions=tuple(collisions), deadlocked=deadlocked,
            unfinished=unfinished, wait_times=self.times[0] + _WAIT_BIN * (np.arange(used) + 0.5),
            wait_profile=wait_profile[:used], seconds=time.perf_counter() - t_wall, replans=replans,
            relaxations=0 if self.edges is None else self.edges.relaxations, trace=trace, label=label,
            intruded=self.closures.intruded, blocked=blocked,
        )

    def _overlaps(self, X0: FloatArray, X1: FloatArray, exists: BoolArray) -> BoolArray:
        """(runs, pairs) whether the footprints swept during the step overlap."""
        fl = self.fleet
        mid = 0.5 * (X0 + X1)
        hl = fl.half_len + 0.5 * np.abs(X1 - X0)
        c, u = self.paths.poses(mid)
        ia, ib = self.pair_a, self.pair_b
        # circles around the rectangles first: most pairs are far apart most of the time
        rad = np.hypot(hl, fl.half_wid)
        dx = c[:, ib, 0] - c[:, ia, 0]
        dy = c[:, ib, 1] - c[:, ia, 1]
        reach = rad[:, ia] + rad[:, ib]
        near = (dx * dx + dy * dy < reach * reach) & exists[:, ia] & exists[:, ib]
        out = np.zeros(near.shape, dtype=bool)
        r, p = np.nonzero(near)
        if r.size:
            a, b = ia[p], ib[p]
            out[r, p] = overlap(c[r, a], u[r, a], hl[r, a], fl.half_wid[a], c[r, b], u[r, b], hl[r, b], fl.half_wid[b])
        return out

    def _trace(self, ts: list[float], xs: list[FloatArray], vs: list[FloatArray], ex: list[BoolArray]) -> Trace:
        s = np.stack(xs)
        pts, u = self.paths.poses(s)
        return Trace(self.ids, np.asarray(ts), s, np.stack(vs), pts[..., 0], pts[..., 1],
                     np.arctan2(u[..., 1], u[..., 0]), np.stack(ex))

    def _replan(self, k: int, t: float, X: FloatArray, v: FloatArray, finished: BoolArray, started: BoolArray,
                N: FloatArray, E: FloatArray, on_plan: BoolArray) -> int:
        """Replan every run still under way from its measured states; the robots on
        their way re-localise (their error is reset: the new plan starts where they are)."""
        if self.replanner is None:
            return 0
        count = 0
        for r in range(self.runs):
            if finished[r].all():
                continue
            states = {rid: (float(X[r, j]), float(v[r, j])) for j, rid in enumerate(self.ids)}
            new = self.replanner(r, t, states, self.tracks[r])
            if new is None:
                continue
            count += 1
            self.tracks[r] = dict(new)
            self.ref.replace(r, k, [new[rid] for rid in self.ids])
            self.arr_plan[r] = [new[rid].traj.arrival_time for rid in self.ids]
            moving = started[r] & ~finished[r]
            N[r] = np.where(moving, X[r], N[r])
            E[r] = np.where(moving, 0.0, E[r])
            on_plan[r] = True
            if self.edges is not None:
                self.edges.load(dependency_graph(self.scenario, new, margin=self.margin), r)
            self.closures.set_sides(new, r, self.ids)
        return count
