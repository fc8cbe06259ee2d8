"""Independent re-check of a plan from its data alone.

:func:`verify_plan` reads nothing but the scenario, the plan's segments and the
conflict zones, and recomputes every requirement the planners are meant to
meet: kinematics (contiguity, start and goal, speed and acceleration bounds,
horizon), known obstacles (the raw box and the per-instant probability of
being inside it), and the per-instant conflict probability of every pair at
every zone (DESIGN.md section 3, the paper's eq. 9-11):

    P_a(t) * P_b(t) <= p_eps for all t,   P_i(t) = P(l_i < q_i(t) + sigma_i W_i(t - t0_i) < h_i),

with t0_i the robot's start and q_i extended before its start and after its
arrival as :class:`~pvtplan.model.Trajectory` does (the same "all t" that the
planners guard).

It deliberately shares no code with the planner, the covers or ``risk``: the
Gaussian is a private helper here, and maxima over time are found on a fine
grid (``grid_dt``) that also holds every segment breakpoint and every instant
at which the planned position crosses a zone or obstacle boundary (so a
deterministic overlap, however short, is sampled), then refined by a bounded
scalar maximiser around the largest grid maxima.

Tolerances: ``tol`` is absolute for positions (m), speeds (m/s),
accelerations (m/s^2) and times (s), and relative for probabilities
(a probability passes when it is <= p_eps * (1 + tol)). A robot without noise
counts as inside an interval (lo, hi) only when lo + tol < q < hi - tol, so
trajectories that touch a zone or an obstacle within round-off pass.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar
from scipy.special import ndtr

from .errors import InvalidInput
from .model import ConflictZone, Interval, Plan, Robot, Scenario, Trajectory

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
Zones = Mapping[tuple[str, str], Sequence[ConflictZone]]

#: Every ``Violation.kind`` that :func:`verify_plan` reports.
KINDS: tuple[str, ...] = (
    "status",  # the plan is not solved: nothing to execute
    "missing",  # a scenario robot has no trajectory
    "unknown_robot",  # a trajectory names no scenario robot
    "non_finite",  # a segment holds NaN or infinity
    "duration",  # a segment has negative duration
    "discontinuity",  # consecutive segments do not join in t, p or v
    "start",  # first segment not at (t_start, 0) or start speed outside v_start
    "goal",  # last segment not at path_length or arrival speed outside v_goal
    "speed",  # speed outside [v_min, v_max]
    "accel",  # acceleration outside [a_min, a_max]
    "horizon",  # arrival after the scenario horizon
    "obstacle",  # the planned trajectory enters a known obstacle's raw box
    "obstacle_risk",  # per-instant probability of being inside a known obstacle > p_eps
    "pair_conflict",  # two noiseless robots are inside their zones at once
    "pair_risk",  # per-instant pair conflict probability > p_eps
)

_REFINE_TOP = 4  # grid maxima refined by the bounded maximiser
_TAIL_POINTS = 400  # log-spaced instants after the last event of a pair


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Violation:
    """One failed requirement.

    kind: one of :data:`KINDS`.
    robots: the robot(s) concerned (two for pair kinds, none for ``status``).
    message: a sentence naming the robot(s), the value, the bound and the time.
    value: the offending value (speed, probability, gap, ...), when there is one.
    t: the time at which it happens, s, when there is one.
    limit: the bound it breaks, when there is one.
    """

    kind: str
    robots: tuple[str, ...]
    message: str
    value: float | None = None
    t: float | None = None
    limit: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "robots": list(self.robots),
            "message": self.message,
            "value": self.value,
            "t": self.t,
            "limit": self.limit,
        }


@dataclass(frozen=True)
class PeakCheck:
    """The largest per-instant probability found for one obstacle or one zone.

    For an obstacle, ``robots`` is one id and ``index`` the obstacle's index in
    ``scenario.obstacles``; for a zone, two ids and the zone's index in its
    pair's list.
    """

    robots: tuple[str, ...]
    index: int
    peak: float
    t_peak: float
    p_eps: float

    @property
    def ok(self) -> bool:
        return self.peak <= self.p_eps

    def to_dict(self) -> dict[str, Any]:
        return {
            "robots": list(self.robots),
            "index": self.index,
            "peak": self.peak,
            "t_peak": self.t_peak,
            "p_eps": self.p_eps,
        }


@dataclass(frozen=True)
class VerifyReport:
    """What :func:`verify_plan` found.

    violations: every failed requirement (empty when the plan is sound).
    checked: how many robots, segments, obstacles, zones and time instants were examined.
    obstacles: per known obstacle, the largest probability of being inside it.
    pairs: per conflict zone, the largest per-instant conflict probability.
    """

    violations: tuple[Violation, ...]
    checked: dict[str, int] = field(default_factory=dict)
    obstacles: tuple[PeakCheck, ...] = ()
    pairs: tuple[PeakCheck, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def kinds(self) -> set[str]:
        return {v.kind for v in self.violations}

    def of_kind(self, kind: str) -> list[Violation]:
        return [v for v in self.violations if v.kind == kind]

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "violations": [v.to_dict() for v in self.violations],
            "checked": dict(self.checked),
            "obstacles": [c.to_dict() for c in self.obstacles],
            "pairs": [c.to_dict() for c in self.pairs],
        }


# --------------------------------------------------------------------------- analytic core


def _num(x: float) -> str:
    """Short decimal for messages: 3.0 -> '3.0', 3.40000001 -> '3.4'."""
    if x != 0 and abs(x) < 1e-3:
        return f"{x:.3g}"
    return str(round(float(x), 4))


def _prob(x: float) -> str:
    return f"{x:.4g}"


def drift_sigma(sigma: float, t0: float, t: ArrayLike) -> FloatArray:
    """Standard deviation of the drift at time(s) t of a robot whose noise starts at t0."""
    tt = np.asarray(t, dtype=float)
    return np.asarray(sigma * np.sqrt(np.maximum(tt - t0, 0.0)), dtype=float)


def gaussian_inside(q: ArrayLike, s: ArrayLike, lo: float, hi: float, tol: float = 0.0) -> FloatArray:
    """P(lo < q + s Z < hi), Z standard normal; where s == 0, the indicator of
    lo + tol < q < hi - tol. Computed in the tail that avoids cancellation."""
    qq = np.asarray(q, dtype=float)
    ss = np.broadcast_to(np.asarray(s, dtype=float), qq.shape)
    noisy = ss > 0
    safe = np.where(noisy, ss, 1.0)
    z_lo = (lo - qq) / safe
    z_hi = (hi - qq) / safe
    gauss = np.where(z_lo > 0, ndtr(-z_lo) - ndtr(-z_hi), ndtr(z_hi) - ndtr(z_lo))
    exact = ((qq > lo + tol) & (qq < hi - tol)).astype(float)
    return np.asarray(np.where(noisy, np.clip(gauss, 0.0, 1.0), exact), dtype=float)


def inside_probability(
    traj: Trajectory, sigma: float, interval: Interval, t: ArrayLike, tol: float = 0.0
) -> FloatArray:
    """Probability that the executed robot is inside ``interval`` at time(s) t;
    its noise starts at the trajectory's start."""
    tt = np.asarray(t, dtype=float)
    q = traj.position(tt)
    return gaussian_inside(q, drift_sigma(sigma, traj.t_start, tt), interval[0], interval[1], tol)


def crossing_times(traj: Trajectory, level: float, t_lo: float, t_hi: float) -> FloatArray:
    """Every time in [t_lo, t_hi] at which the planned position equals ``level``,
    solved exactly per constant-acceleration piece (and on the straight
    extensions before the start and after the arrival)."""
    out: list[float] = []
    for seg in traj.segments:
        d = level - seg.p
        taus: list[float] = []
        if seg.a == 0.0:
            if seg.v != 0.0:
                taus = [d / seg.v]
        else:
            # a/2 tau^2 + v tau - d = 0, in the form without cancellation
            disc = seg.v * seg.v + 2.0 * seg.a * d
            if disc >= 0:
                qq = -0.5 * (seg.v + math.copysign(math.sqrt(disc), seg.v))
                if qq != 0.0:
                    taus = [qq / (0.5 * seg.a), -d / qq]
                else:
                    taus = [0.0]
        out.extend(seg.t + tau for tau in taus if 0.0 <= tau <= seg.dt)
    if traj.v_start != 0.0:
        tb = traj.t_start + level / traj.v_start
        if tb < traj.t_start:
            out.append(tb)
    if traj.v_arrival != 0.0:
        ta = traj.arrival_time + (level - traj.path_length) / traj.v_arrival
        if ta > traj.arrival_time:
            out.append(ta)
    arr = np.asarray(out, dtype=float)
    return arr[(arr >= t_lo) & (arr <= t_hi)]


def event_times(
    items: Sequence[tuple[Trajectory, Interval]], t_lo: float = -math.inf, t_hi: float = math.inf
) -> FloatArray:
    """Instants in [t_lo, t_hi] where something can change: segment breakpoints,
    start and arrival times, crossings of each interval's ends and centre, the
    window's finite ends, and the midpoint between consecutive events (so every
    elementary interval is sampled inside)."""
    pts: list[FloatArray] = [np.array([x for x in (t_lo, t_hi) if math.isfinite(x)], dtype=float)]
    for traj, (lo, hi) in items:
        pts.append(np.array([s.t for s in traj.segments] + [traj.arrival_time], dtype=float))
        for level in (lo, hi, 0.5 * (lo + hi)):
            pts.append(crossing_times(traj, level, t_lo, t_hi))
    ev = np.unique(np.concatenate(pts))
    ev = ev[(ev >= t_lo) & (ev <= t_hi)]
    mids = 0.5 * (ev[1:] + ev[:-1])
    return np.asarray(np.unique(np.concatenate([ev, mids])), dtype=float)


def fine_grid(t_lo: float, t_hi: float, grid_dt: float, extra: FloatArray) -> FloatArray:
    """A regular grid of step at most ``grid_dt`` over [t_lo, t_hi], merged with ``extra``."""
    n = max(1, int(math.ceil((t_hi - t_lo) / grid_dt)))
    base = np.linspace(t_lo, t_hi, n + 1)
    return np.asarray(np.unique(np.concatenate([base, extra])), dtype=float)


def curve_peak(fn: Callable[[FloatArray], FloatArray], times: FloatArray) -> tuple[float, float]:
    """Maximum of ``fn`` over ``times``, refined by a bounded scalar maximiser
    between the neighbours of the largest few local grid maxima.
    Returns (value, time); never less than the grid maximum."""
    vals = fn(times)
    if times.size == 1:
        return float(vals[0]), float(times[0])
    left = np.concatenate([[-np.inf], vals[:-1]])
    right = np.concatenate([vals[1:], [-np.inf]])
    cand = np.flatnonzero((vals >= left) & (vals >= right) & (vals > 0))
    k_best = int(np.argmax(vals))
    best_v, best_t = float(vals[k_best]), float(times[k_best])
    cand = cand[np.argsort(vals[cand])[::-1][:_REFINE_TOP]]
    for k in (int(c) for c in cand):
        a = float(times[max(k - 1, 0)])
        b = float(times[min(k + 1, times.size - 1)])
        if not b > a:
            continue
        res = minimize_scalar(
            lambda x: -float(fn(np.array([x]))[0]),
            bounds=(a, b),
            method="bounded",
            options={"xatol": 1e-9 * max(1.0, abs(b))},
        )
        t_r = float(res.x)
        v_r = float(fn(np.array([t_r]))[0])
        if v_r > best_v:
            best_v, best_t = v_r, t_r
    return best_v, best_t


def pair_curve(
    traj_a: Trajectory,
    sigma_a: float,
    zone_a: Interval,
    traj_b: Trajectory,
    sigma_b: float,
    zone_b: Interval,
    grid_dt: float = 0.005,
    tol: float = 0.0,
) -> tuple[Callable[[FloatArray], FloatArray], FloatArray]:
    """The per-instant conflict probability t -> P_a(t) P_b(t) of one zone and
    the instants on which to maximise it over all t.

    Before the first event both robots are noiseless and move straight without
    crossing a zone end, so the value is constant there; between the first and
    the last event the grid has step ``grid_dt`` plus the events; after the
    last event both move straight (or stay) while their drift grows, so a
    log-spaced tail (35 points per decade, out to 1e9 s) follows the smooth decay.
    """
    ev = event_times([(traj_a, zone_a), (traj_b, zone_b)])
    t_lo, t_hi = float(ev[0]), float(ev[-1])
    tail = t_hi + np.logspace(math.log10(grid_dt), 9.0, _TAIL_POINTS)

    def fn(t: FloatArray) -> FloatArray:
        return inside_probability(traj_a, sigma_a, zone_a, t, tol) * inside_probability(
            traj_b, sigma_b, zone_b, t, tol
        )

    return fn, fine_grid(t_lo, t_hi, grid_dt, np.concatenate([ev, tail]))


def analytic_pair_peak(
    traj_a: Trajectory,
    sigma_a: float,
    zone_a: Interval,
    traj_b: Trajectory,
    sigma_b: float,
    zone_b: Interval,
    grid_dt: float = 0.005,
    tol: float = 0.0,
) -> tuple[float, float]:
    """Largest per-instant conflict probability P_a(t) P_b(t) over all t (the
    extensions before the starts and after the arrivals included) and an
    instant where it is reached: fine grid plus events plus refinement."""
    fn, times = pair_curve(traj_a, sigma_a, zone_a, traj_b, sigma_b, zone_b, grid_dt, tol)
    return curve_peak(fn, times)


def plan_window(plan: Plan, tail: float = 0.0) -> Interval:
    """[earliest start, last arrival + tail] of a plan's trajectories."""
    trs = list(plan.trajectories.values())
    return (min(tr.t_start for tr in trs), max(tr.arrival_time for tr in trs) + tail)


def zones_list(scenario: Scenario, zones: Zones | None) -> list[tuple[tuple[str, str], int, ConflictZone]]:
    """(pair key, index in the pair's list, zone) for every zone, checking the
    robots it names; ``zones=None`` asks :mod:`pvtplan.geometry`."""
    if zones is None:
        from . import geometry  # lazily: verify must not pull geometry in unless asked

        zones = geometry.scenario_zones(scenario)
    ids = set(scenario.ids)
    out: list[tuple[tuple[str, str], int, ConflictZone]] = []
    for key, zl in zones.items():
        for k, z in enumerate(zl):
            for rid in (z.a, z.b):
                if rid not in ids:
                    raise InvalidInput(f"zones[{key!r}][{k}]: names unknown robot {rid!r}")
            if z.a == z.b:
                raise InvalidInput(f"zones[{key!r}][{k}]: a zone needs two robots, got {z.a!r} twice")
            out.append((key, k, z))
    return out


# --------------------------------------------------------------------------- per-robot checks


def _interval_text(iv: Interval) -> str:
    return f"[{_num(iv[0])}, {_num(iv[1])}]"


def _check_robot(robot: Robot, traj: Trajectory, horizon: float | None, tol: float) -> list[Violation]:
    who = f"robot {robot.id!r}"
    rid = (robot.id,)
    out: list[Violation] = []
    segs = traj.segments
    data = np.array([[s.t, s.p, s.v, s.a, s.dt] for s in segs], dtype=float)
    if not np.all(np.isfinite(data)):
        k = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        out.append(Violation("non_finite", rid, f"{who}: segment {k} holds a non-finite value {segs[k]}"))
        return out
    lim = robot.limits

    neg = [k for k, s in enumerate(segs) if s.dt < -tol]
    if neg:
        k = neg[0]
        more = f" (and {len(neg) - 1} more)" if len(neg) > 1 else ""
        out.append(
            Violation(
                "duration", rid, f"{who}: segment {k} has negative duration {_num(segs[k].dt)} s{more}",
                value=segs[k].dt, t=segs[k].t, limit=0.0,
            )
        )

    breaks: list[tuple[int, str, float, float]] = []
    for k in range(len(segs) - 1):
        s0, s1 = segs[k], segs[k + 1]
        for what, end, nxt, unit in (
            ("time", s0.t_end, s1.t, "s"),
            ("position", s0.p_end, s1.p, "m"),
            ("speed", s0.v_end, s1.v, "m/s"),
        ):
            if abs(end - nxt) > tol:
                breaks.append((k, f"{what} {_num(end)} {unit} then {_num(nxt)} {unit}", end, nxt))
                break
    if breaks:
        k, text, end, nxt = breaks[0]
        more = f" (and {len(breaks) - 1} more joints)" if len(breaks) > 1 else ""
        out.append(
            Violation(
                "discontinuity", rid,
                f"{who}: segments {k} and {k + 1} do not join: {text} at t={segs[k].t_end:.2f} s{more}",
                value=abs(end - nxt), t=segs[k].t_end, limit=tol,
            )
        )

    first, last = segs[0], segs[-1]
    if abs(first.t - robot.t_start) > tol:
        out.append(
            Violation(
                "start", rid, f"{who}: starts at t={first.t:.2f} s, not at its t_start {robot.t_start:.2f} s",
                value=first.t, t=first.t, limit=robot.t_start,
            )
        )
    if abs(first.p) > tol:
        out.append(
            Violation("start", rid, f"{who}: starts at p={_num(first.p)} m, not at 0", value=first.p, t=first.t, limit=0.0)
        )
    vs_lo, vs_hi = robot.v_start
    if first.v < vs_lo - tol or first.v > vs_hi + tol:
        out.append(
            Violation(
                "start", rid,
                f"{who}: start speed {_num(first.v)} m/s outside v_start {_interval_text(robot.v_start)}",
                value=first.v, t=first.t,
            )
        )
    length = robot.path_length
    if abs(last.p_end - length) > tol:
        out.append(
            Violation(
                "goal", rid,
                f"{who}: ends at p={_num(last.p_end)} m, not at its path length {_num(length)} m "
                f"(arrival t={last.t_end:.2f} s)",
                value=last.p_end, t=last.t_end, limit=length,
            )
        )
    v_goal = robot.v_goal if robot.v_goal is not None else (lim.v_min, lim.v_max)
    if last.v_end < v_goal[0] - tol or last.v_end > v_goal[1] + tol:
        out.append(
            Violation(
                "goal", rid,
                f"{who}: arrival speed {_num(last.v_end)} m/s outside v_goal {_interval_text(v_goal)} "
                f"at t={last.t_end:.2f} s",
                value=last.v_end, t=last.t_end,
            )
        )

    # speed is linear within a segment, so its extremes sit at segment ends
    ts = np.concatenate([data[:, 0], data[:, 0] + data[:, 4]])
    vs = np.concatenate([data[:, 2], data[:, 2] + data[:, 3] * data[:, 4]])
    k_hi, k_lo = int(np.argmax(vs)), int(np.argmin(vs))
    if vs[k_hi] > lim.v_max + tol:
        out.append(
            Violation(
                "speed", rid,
                f"{who}: speed {_num(vs[k_hi])} m/s above v_max {_num(lim.v_max)} at t={ts[k_hi]:.2f} s",
                value=float(vs[k_hi]), t=float(ts[k_hi]), limit=lim.v_max,
            )
        )
    if vs[k_lo] < lim.v_min - tol:
        out.append(
            Violation(
                "speed", rid,
                f"{who}: speed {_num(vs[k_lo])} m/s below v_min {_num(lim.v_min)} at t={ts[k_lo]:.2f} s",
                value=float(vs[k_lo]), t=float(ts[k_lo]), limit=lim.v_min,
            )
        )

    moving = data[:, 4] > 0  # a zero-length piece carries no motion
    if np.any(moving):
        acc = np.where(moving, data[:, 3], 0.0)
        k_hi, k_lo = int(np.argmax(acc)), int(np.argmin(acc))
        if acc[k_hi] > lim.a_max + tol:
            out.append(
                Violation(
                    "accel", rid,
                    f"{who}: acceleration {_num(acc[k_hi])} m/s^2 above a_max {_num(lim.a_max)} "
                    f"at t={data[k_hi, 0]:.2f} s (segment {k_hi})",
                    value=float(acc[k_hi]), t=float(data[k_hi, 0]), limit=lim.a_max,
                )
            )
        if acc[k_lo] < lim.a_min - tol:
            out.append(
                Violation(
                    "accel", rid,
                    f"{who}: acceleration {_num(acc[k_lo])} m/s^2 below a_min {_num(lim.a_min)} "
                    f"at t={data[k_lo, 0]:.2f} s (segment {k_lo})",
                    value=float(acc[k_lo]), t=float(data[k_lo, 0]), limit=lim.a_min,
                )
            )

    if horizon is not None and traj.arrival_time > horizon + tol:
        out.append(
            Violation(
                "horizon", rid,
                f"{who}: arrives at t={traj.arrival_time:.2f} s, after the horizon {_num(horizon)} s",
                value=traj.arrival_time, t=traj.arrival_time, limit=horizon,
            )
        )
    return out


def _check_obstacle(
    robot: Robot, traj: Trajectory, index: int, p: Interval, t: Interval, p_eps: float, tol: float, grid_dt: float
) -> tuple[list[Violation], PeakCheck | None, int]:
    who = f"robot {robot.id!r}"
    rid = (robot.id,)
    (p_lo, p_hi), (t_lo, t_hi) = p, t
    if not (t_lo < t_hi and p_lo < p_hi):
        return [], None, 0  # an empty open box holds nothing
    out: list[Violation] = []
    desc = f"known obstacle {index} (p {_num(p_lo)}-{_num(p_hi)} m, t {t_lo:.2f}-{t_hi:.2f} s)"
    q_lo = float(traj.position(t_lo))
    q_hi = float(traj.position(t_hi))
    if not (q_lo >= p_hi - tol or q_hi <= p_lo + tol):
        out.append(
            Violation(
                "obstacle", rid,
                f"{who}: enters {desc}: p(t_lo)={_num(q_lo)} m is below p_hi and "
                f"p(t_hi)={_num(q_hi)} m is above p_lo",
                value=q_lo, t=t_lo,
            )
        )

    def fn(tt: FloatArray) -> FloatArray:
        return inside_probability(traj, robot.sigma, p, tt, tol)

    times = fine_grid(t_lo, t_hi, grid_dt, event_times([(traj, p)], t_lo, t_hi))
    peak, t_peak = curve_peak(fn, times)
    check = PeakCheck(rid, index, peak, t_peak, p_eps)
    if peak > p_eps * (1.0 + tol) and robot.sigma > 0:
        out.append(
            Violation(
                "obstacle_risk", rid,
                f"{who}: probability {_prob(peak)} of being inside {desc} at t={t_peak:.2f} s, "
                f"above p_eps {_prob(p_eps)}",
                value=peak, t=t_peak, limit=p_eps,
            )
        )
    return out, check, int(times.size)


# --------------------------------------------------------------------------- entry point


def verify_plan(
    scenario: Scenario,
    plan: Plan,
    zones: Zones | None = None,
    tol: float = 1e-6,
    grid_dt: float = 0.005,
) -> VerifyReport:
    """Re-check ``plan`` against ``scenario`` from the plan's data alone.

    scenario: the fleet, its obstacles, safety (p_eps) and horizon.
    plan: the plan to check; an unsolved plan yields one ``status`` violation.
    zones: conflict zones per pair; None asks ``pvtplan.geometry.scenario_zones``.
    tol: absolute tolerance on p, v, a, t; relative on probabilities (default 1e-6).
    grid_dt: step of the fine time grid for probability maxima, s (default 0.005).

    Pairs are checked only when the plan is solved and has every robot.
    Returns a :class:`VerifyReport`; it never raises on a bad plan, only on
    bad arguments (``InvalidInput``).
    """
    if not (tol >= 0 and math.isfinite(tol)):
        raise InvalidInput(f"tol must be finite and >= 0, got {tol}")
    if not (grid_dt > 0 and math.isfinite(grid_dt)):
        raise InvalidInput(f"grid_dt must be finite and > 0, got {grid_dt}")
    p_eps = scenario.safety.p_eps
    violations: list[Violation] = []
    checked = {"robots": 0, "segments": 0, "obstacles": 0, "zones": 0, "instants": 0}
    obstacle_checks: list[PeakCheck] = []
    pair_checks: list[PeakCheck] = []

    if not plan.solved:
        reason = f" ({plan.reason})" if plan.reason else ""
        violations.append(Violation("status", (), f"plan status is {plan.status!r}{reason}: nothing to execute"))
    ids = set(scenario.ids)
    for rid in plan.trajectories:
        if rid not in ids:
            violations.append(
                Violation("unknown_robot", (rid,), f"plan has a trajectory for robot {rid!r}, which is not in the scenario")
            )
    missing = [r.id for r in scenario.robots if r.id not in plan.trajectories]
    if plan.solved:
        for rid in missing:
            violations.append(Violation("missing", (rid,), f"robot {rid!r}: the plan has no trajectory for it"))

    broken: set[str] = set()
    for robot in scenario.robots:
        traj = plan.trajectories.get(robot.id)
        if traj is None:
            continue
        checked["robots"] += 1
        checked["segments"] += len(traj.segments)
        found = _check_robot(robot, traj, scenario.horizon, tol)
        if any(v.kind == "non_finite" for v in found):
            broken.add(robot.id)
        violations.extend(found)

    for index, ob in enumerate(scenario.obstacles):
        traj = plan.trajectories.get(ob.robot)
        if traj is None or ob.robot in broken:
            continue
        found, check, n_t = _check_obstacle(scenario.robot(ob.robot), traj, index, ob.p, ob.t, p_eps, tol, grid_dt)
        violations.extend(found)
        if check is not None:
            checked["obstacles"] += 1
            checked["instants"] += n_t
            obstacle_checks.append(check)

    if plan.solved and not missing and not broken and plan.trajectories:
        for _key, k, z in zones_list(scenario, zones):
            ra, rb = scenario.robot(z.a), scenario.robot(z.b)
            ta, tb = plan.trajectories[z.a], plan.trajectories[z.b]
            fn, times = pair_curve(ta, ra.sigma, z.zone_a, tb, rb.sigma, z.zone_b, grid_dt, tol)
            peak, t_peak = curve_peak(fn, times)
            checked["zones"] += 1
            checked["instants"] += int(times.size)
            pair_checks.append(PeakCheck((z.a, z.b), k, peak, t_peak, p_eps))
            if peak <= p_eps * (1.0 + tol):
                continue
            where = (
                f"zone {k} of the pair (on {z.a!r}: {_num(z.zone_a[0])}-{_num(z.zone_a[1])} m, "
                f"on {z.b!r}: {_num(z.zone_b[0])}-{_num(z.zone_b[1])} m)"
            )
            if ra.sigma == 0 and rb.sigma == 0:
                violations.append(
                    Violation(
                        "pair_conflict", (z.a, z.b),
                        f"robots {z.a!r} and {z.b!r} are both inside {where} at t={t_peak:.2f} s",
                        value=peak, t=t_peak, limit=p_eps,
                    )
                )
            else:
                violations.append(
                    Violation(
                        "pair_risk", (z.a, z.b),
                        f"robots {z.a!r} and {z.b!r}: conflict probability {_prob(peak)} at t={t_peak:.2f} s "
                        f"in {where}, above p_eps {_prob(p_eps)}",
                        value=peak, t=t_peak, limit=p_eps,
                    )
                )
    log.debug("verify_plan %s: %d violations, checked %s", plan.scenario, len(violations), checked)
    return VerifyReport(tuple(violations), checked, tuple(obstacle_checks), tuple(pair_checks))
