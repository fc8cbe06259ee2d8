"""Whole-run risk: certified upper bounds of the chance that a pair conflicts at
some time during the run (docs/model.md, section 7, is the specification).

The paper bounds each pair's conflict probability at each instant; the chance
that something goes wrong during the run is the probability of the union over
all instants, which is larger. This module bounds that union.

One zone, one order. Write X(t) = p(t) + sigma W(tau(t)) (docs/model.md 3)
and, for the zone, T_e = inf{t : X_e(t) > a_e} (robot e's first arrival past
its zone entry, while it exists) and L_x = sup{t : X_x(t) < b_x} (robot x's
last time before its zone exit, while it exists). A conflict at t needs both
inside, so T_e < t < L_x: whichever robot is called x (the one planned to
pass first) and e,

    P(conflict in the zone during the run) <= P(T_e < L_x).

The robots are independent. On a time partition s_0 < ... < s_K, with
F(s) = P(T_e < s) and G(s) = P(L_x > s), T_e in [s_k, s_k+1) forces
L_x > s_k, so

    P(T_e < L_x) <= F(s_0) + sum_k (F(s_k+1) - F(s_k)) G(s_k) + (1 - F(s_K)) G(s_K).

By Abel summation the right side is sum_k F(s_k) (G(s_k-1) - G(s_k)) +
G(s_K) with non-negative weights, so it only grows when F and G are
replaced by upper bounds F^ >= F (made non-decreasing) and G^ >= G (made
non-increasing): that is the certified bound (:func:`zone_bound` takes the
smaller of the two orders, so it needs no planned order; when the planned
occupancies overlap both are near 1).

Following zones (headway band (d, c)): the gap D = X_j - X_i - d is
p_j - p_i - d plus a Brownian motion on the clock kappa = sigma_i^2 tau_i +
sigma_j^2 tau_j (independent increments, variance kappa), so a follower kept
below the band (or a leader above it) enters it only by a first passage of
that motion across -c - mu (or mu - c), bounded the same way (with lines and
the reflection principle, splits, and a random start). Outside the window
where both can be in their zones, the crossing bound's factors cover the rest.

Cost: a few numpy passes over K x K matrices, K ~ 50 (the windows' points),
~1 ms per pair (benchmarks/bench_risk.py).

The factors are bounded in :mod:`.passage`; the follower's box, which turns
a share of the budget into a path-time box, is in :mod:`.followerbox`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.special import ndtr

from ..errors import InvalidInput
from ..model import Band, Box, ConflictZone, Interval, Scenario, Trajectory
from ..tolerances import DET_TOL
from ._arrays import Array, quiet
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .presence import PAPER, RobotModel
from .passage import _DENSE, _Side, _bl, _gline, _passage_up, _reflect  # noqa: F401 (_bl, _gline: tests)
from .followerbox import BoxCertificate, follower_box

__all__ = ["BoxCertificate", "FleetRisk", "PairRisk", "ZoneRisk", "entry_bound", "exit_bound", "fleet_whole_run",
           "follower_box", "order_bound", "pair_whole_run", "zone_whole_run"]

#: Partition points placed at quantiles of the pair's approximate conflict
#: measure (where the bound's sum gathers its mass).
_PLACED = 36


# --------------------------------------------------------------------------- one zone


def _abel(f: Array, g: Array) -> float:
    """F(s_0) + sum_k (F(s_k+1) - F(s_k)) G(s_k) + (1 - F(s_K)) G(s_K): the
    bound of P(T_e < L_x) on a partition (f non-decreasing, g non-increasing)."""
    val = float(f[0] + np.sum(np.diff(f) * g[:-1]) + (1.0 - f[-1]) * g[-1])
    return min(max(val, 0.0), 1.0)


def _placed(x: _Side, e: _Side, n: int = _PLACED, grid: int = 200) -> Array:
    """Partition points at quantiles of the measure (dF~ G~ + F~ |dG~|) on a
    fine grid, F~ and G~ the one-instant chances P(X_e(s) > a_e) and
    P(X_x(s) < b_x): the cells where the sum's terms (and its slack, which
    is at most (F_k+1 - F_k)(G_k - G_k+1) per cell) gather. Placement only."""
    (xl, xh), (el, eh) = x.window_of_exit(), e.window_of_entry()
    lo, hi = min(xl, el), max(xh, eh)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        return np.zeros(0)
    s = np.linspace(lo, hi, grid)
    qe, se = e.occ.eval(s)
    qx, sx = x.occ.eval(s)
    f = np.where(se > 0, ndtr((qe - e.a) / se), (qe > e.a).astype(float))
    g = np.where(sx > 0, ndtr((x.b - qx) / sx), (qx < x.b).astype(float))
    w = np.maximum(np.diff(f), 0.0) * g[:-1] + f[1:] * np.maximum(-np.diff(g), 0.0)
    c = np.concatenate(([0.0], np.cumsum(w)))
    if not c[-1] > 0.0:
        return np.zeros(0)
    out: Array = np.interp((np.arange(n) + 0.5) / n * c[-1], c, s)
    return out


def _order(first: _Side, second: _Side) -> float:
    """Bound of P(T_second < L_first): ``first`` planned to pass first."""
    pts = np.unique(np.concatenate((first.exit_points(), second.entry_points(), _placed(first, second))))
    pts = pts[np.isfinite(pts)]
    if pts.size == 0:
        pts = np.array([first.t0])
    return _abel(second.entry(pts), first.exit(pts))


@dataclass(frozen=True)
class ZoneRisk:
    """A certified upper bound of the chance that two robots conflict in one
    zone at some time during the run.

    bound: the bound, in [0, 1].
    first: the robot the bound takes to pass first (``"a"`` or ``"b"``, the
        zone's), or None when neither order gives a bound below 1 (their
        planned occupancies overlap).
    t: when the second robot is planned to enter (s; for ordering conflicts).
    kind: ``"crossing"`` (the order argument) or ``"band"`` (the gap's first
        passage into a following zone's headway band).
    """

    bound: float
    first: str | None
    t: float
    kind: str = "crossing"


def _sides(tr_a: Trajectory, sigma_a: float, zone_a: Interval, model_a: RobotModel, tr_b: Trajectory,
           sigma_b: float, zone_b: Interval, model_b: RobotModel, cache: OccupancyCache | None) -> tuple[_Side, _Side]:
    oa = occupancy_of(tr_a, sigma_a, zone_a, model=model_a, cache=cache, det_tol=DET_TOL, who="robot a: ")
    ob = occupancy_of(tr_b, sigma_b, zone_b, model=model_b, cache=cache, det_tol=DET_TOL, who="robot b: ")
    return _Side(oa), _Side(ob)


#: A pair whose one-split bound is below this needs no partition.
_NEGLIGIBLE = 1e-12


def _far_apart(x: _Side, e: _Side) -> float | None:
    """For robots whose passages are far apart in time: the bound on the
    one-point partition {s*}, s* between x's planned exit and e's planned
    entry, F^_e(s*) + G^_x(s*) with the reflection principle for both (x's
    up to its arrival), when it is below _NEGLIGIBLE; None otherwise."""
    if x.sigma == 0.0 or e.sigma == 0.0:
        return None
    t_x, t_e = x.planned_exit(), e.planned_entry()
    if not (math.isfinite(t_x) and math.isfinite(t_e) and t_x < t_e):
        return None
    s = np.array([0.5 * (t_x + t_e)])
    qe, th_e, _v, _w = e._state(np.clip(s, e.t0, e.t1))
    qx, th_x, _v, _w = x._state(np.clip(s, x.t0, x.t1))
    _q, th_end, _v, _w = x._state(np.array([x.t1]))
    f = _reflect((e.a - qe) / e.sigma, th_e) if s[0] > e.t0 else np.zeros(1)
    g = _reflect((qx - x.b) / x.sigma, th_end)
    if x.stays:
        g = np.fmax(g, x.terminal())
    val = float(f[0] + g[0])
    return val if val < _NEGLIGIBLE else None


def _zone(sa: _Side, sb: _Side) -> ZoneRisk:
    """The smaller of the two orders' bounds; the planned order first, the
    other only when the first leaves room to gain."""
    a_first = sa.planned_exit() <= sb.planned_exit()
    x, e = (sa, sb) if a_first else (sb, sa)
    quick = _far_apart(x, e)
    if quick is not None:
        return ZoneRisk(quick, "a" if a_first else "b", e.planned_entry())
    bound = _order(x, e)
    first: str | None = "a" if a_first else "b"
    t = e.planned_entry()
    if bound > 0.25:
        other = _order(e, x)
        if other < bound:
            bound, first, t = other, ("b" if a_first else "a"), x.planned_entry()
    if bound >= 1.0:
        first = None
    return ZoneRisk(bound, first, t)


@quiet
def order_bound(tr_first: Trajectory, sigma_first: float, zone_first: Interval, tr_second: Trajectory,
                sigma_second: float, zone_second: Interval, *, model_first: RobotModel = PAPER,
                model_second: RobotModel = PAPER, cache: OccupancyCache | None = None) -> float:
    """Certified upper bound of P(T_second < L_first) for one zone: the chance
    that the second robot reaches its zone entry before the first has left
    its zone for the last time, which every conflict in the zone needs."""
    sf, ss = _sides(tr_first, sigma_first, zone_first, model_first, tr_second, sigma_second, zone_second,
                    model_second, cache)
    return _order(sf, ss)


@quiet
def zone_whole_run(tr_a: Trajectory, sigma_a: float, zone_a: Interval, tr_b: Trajectory, sigma_b: float,
                   zone_b: Interval, band: Band | None = None, *, model_a: RobotModel = PAPER,
                   model_b: RobotModel = PAPER, cache: OccupancyCache | None = None) -> ZoneRisk:
    """Certified upper bound of the chance that robots a and b conflict in one
    zone at some time during the run (docs/model.md, section 7): the smaller
    of the two orders' bounds (:func:`order_bound`) and, for a following
    zone (``band``, oriented as |p_b - p_a - offset| < half), of the gap's
    first passage into the band.

    tr_a, tr_b, sigma_a, sigma_b, zone_a, zone_b, model_a, model_b, cache: as
    :func:`pvtplan.risk.pair_peak`.
    """
    sa, sb = _sides(tr_a, sigma_a, zone_a, model_a, tr_b, sigma_b, zone_b, model_b, cache)
    risk = _zone(sa, sb)
    if band is not None and risk.bound > 0.0:
        gap = _band(sa, sb, band)
        if gap < risk.bound:
            risk = ZoneRisk(gap, None, risk.t, "band")
    return risk


@dataclass(frozen=True)
class PairRisk:
    """The whole-run bound of one pair: Boole's inequality over its zones.

    a, b: the robots (the zones' a and b); bound: min(1, sum of the zones'
    bounds); zones: each zone's :class:`ZoneRisk`, in the zones' order.
    """

    a: str
    b: str
    bound: float
    zones: tuple[ZoneRisk, ...]


@dataclass(frozen=True)
class FleetRisk:
    """The whole-run bound of a fleet: P(some pair conflicts at some time
    during the run) <= min(1, sum over pairs) (Boole).

    bound: the fleet's bound; pairs: every pair with a zone; worst: the pair
    with the largest bound (None without pairs).
    """

    bound: float
    pairs: tuple[PairRisk, ...]

    @property
    def worst(self) -> PairRisk | None:
        return max(self.pairs, key=lambda p: p.bound) if self.pairs else None


def pair_whole_run(tr_a: Trajectory, sigma_a: float, tr_b: Trajectory, sigma_b: float,
                   zones: Sequence[ConflictZone], *, model_a: RobotModel = PAPER, model_b: RobotModel = PAPER,
                   cache: OccupancyCache | None = None) -> PairRisk:
    """The pair's whole-run bound over ``zones`` (all between the same two
    robots, oriented as their ``a`` and ``b``): each zone by
    :func:`zone_whole_run`, summed (a conflict anywhere needs one in some zone)."""
    if not zones:
        raise InvalidInput("a pair's whole-run bound needs at least one zone")
    a, b = zones[0].a, zones[0].b
    rows: list[ZoneRisk] = []
    for z in zones:
        if {z.a, z.b} != {a, b}:
            raise InvalidInput(f"zones of one pair must name the same two robots, got {z.a!r}, {z.b!r}")
        if z.a == a:
            rows.append(zone_whole_run(tr_a, sigma_a, z.zone_a, tr_b, sigma_b, z.zone_b, z.band, model_a=model_a,
                                       model_b=model_b, cache=cache))
        else:
            rows.append(zone_whole_run(tr_b, sigma_b, z.zone_a, tr_a, sigma_a, z.zone_b, z.band, model_a=model_b,
                                       model_b=model_a, cache=cache))
    return PairRisk(a, b, min(1.0, sum(r.bound for r in rows)), tuple(rows))


def fleet_whole_run(scenario: Scenario, trajectories: Mapping[str, Trajectory],
                    zones: Mapping[tuple[str, str], Sequence[ConflictZone]],
                    cache: OccupancyCache | None = None) -> FleetRisk:
    """Every pair's whole-run bound and the fleet's (their sum, capped at 1),
    for the robots of ``scenario`` following ``trajectories`` (each robot's
    sigma and model from the scenario)."""
    robots = {r.id: r for r in scenario.robots}
    rows: list[PairRisk] = []
    for zl in zones.values():
        if not zl:
            continue
        a, b = zl[0].a, zl[0].b
        if a not in trajectories or b not in trajectories:
            raise InvalidInput(f"no trajectory for robot {a!r} or {b!r}")
        ra, rb = robots[a], robots[b]
        rows.append(pair_whole_run(trajectories[a], ra.sigma, trajectories[b], rb.sigma, zl,
                                   model_a=RobotModel.of(ra), model_b=RobotModel.of(rb), cache=cache))
    return FleetRisk(min(1.0, sum(p.bound for p in rows)), tuple(rows))


def entry_bound(tr: Trajectory, sigma: float, zone: Interval, times: Sequence[float], *,
                model: RobotModel = PAPER, cache: OccupancyCache | None = None) -> Array:
    """Upper bounds of F(s) = P(T < s) at ``times`` (sorted), T the robot's first
    time past the zone's entry (docs/model.md 7); non-decreasing."""
    occ = occupancy_of(tr, sigma, zone, model=model, cache=cache, det_tol=DET_TOL)
    with np.errstate(all="ignore"):
        return _Side(occ).entry(_sorted(times))


def exit_bound(tr: Trajectory, sigma: float, zone: Interval, times: Sequence[float], *,
               model: RobotModel = PAPER, cache: OccupancyCache | None = None) -> Array:
    """Upper bounds of G(s) = P(L > s) at ``times`` (sorted), L the robot's last
    time before the zone's exit (docs/model.md 7); non-increasing."""
    occ = occupancy_of(tr, sigma, zone, model=model, cache=cache, det_tol=DET_TOL)
    with np.errstate(all="ignore"):
        return _Side(occ).exit(_sorted(times))


def _sorted(times: Sequence[float]) -> Array:
    arr = np.asarray(times, dtype=float).ravel()
    if arr.size and not (np.all(np.diff(arr) >= 0) and np.all(np.isfinite(arr))):
        raise InvalidInput("times must be finite and sorted")
    return arr


def _band(sa: _Side, sb: _Side, band: Band) -> float:
    """Bound of the chance that a following zone's pair conflicts, from the
    gap's first passage into the band (|p_b - p_a - offset| < half) within
    the window where both can be in their zones, plus the crossing bound's
    factors for the times outside it (1 when the planned gap enters the
    band there: the band gives no order)."""
    (ael, _aeh), (bel, _beh) = sa.window_of_entry(), sb.window_of_entry()
    (_axl, axh), (_bxl, bxh) = sa.window_of_exit(), sb.window_of_exit()
    lo = max(ael, bel, sa.occ.exists[0], sb.occ.exists[0])
    hi = min(axh, bxh, sa.occ.exists[1], sb.occ.exists[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        return 1.0
    at_lo, at_hi = np.array([lo]), np.array([hi])
    outside = (min(float(sa.entry(at_lo)[0]), float(sb.entry(at_lo)[0]))
               + min(float(sa.exit(at_hi)[0]), float(sb.exit(at_hi)[0])))
    if outside >= 1.0:
        return 1.0
    return min(1.0, outside + _gap_passage(sa, sb, float(band.offset), float(band.half), lo, hi))


def _gap_passage(sa: _Side, sb: _Side, d: float, c: float, lo: float, hi: float) -> float:
    """Bound of P(exists t in [lo, hi] : |X_b - X_a - d| < c) when the planned
    gap mu = p_b - p_a - d stays on one side of the band there (1 otherwise).

    X_b - X_a - d = mu + B(kappa), B a standard Brownian motion on the clock
    kappa = sigma_a^2 tau_a + sigma_b^2 tau_b (the two drifts are
    independent, so the gap's noise has independent Gaussian increments of
    that variance). Entering the band from below needs B >= -c - mu; from
    above, -B >= mu - c."""
    pts = np.concatenate((np.linspace(lo, hi, 4 * _DENSE), sa.breaks, sb.breaks, [sa.t0, sb.t0]))
    pts = np.unique(pts[(pts >= lo) & (pts <= hi)])
    if pts.size < 2:
        pts = np.array([lo, hi]) if hi > lo else np.array([lo])
    qa, _sa, va, aa = sa.occ.kinematics(pts)
    qb, _sb, vb, ab = sb.occ.kinematics(pts)
    mu = qb - qa - d
    dmu = vb - va
    # the planned gap's extremes per cell: ends, and the vertex of its parabola
    acc = (ab - aa)[:-1]
    width = np.diff(pts)
    with np.errstate(all="ignore"):
        tv = np.where(acc != 0.0, -dmu[:-1] / acc, np.inf)
    inside = (tv > 0.0) & (tv < width)
    vertex = np.where(inside, mu[:-1] + dmu[:-1] * tv + 0.5 * acc * tv * tv, mu[:-1])
    cell_hi = np.fmax(np.fmax(mu[:-1], mu[1:]), vertex)
    cell_lo = np.fmin(np.fmin(mu[:-1], mu[1:]), vertex)
    if float(np.max(cell_hi)) <= -c:
        sign = 1.0  # b stays behind the band: B must rise to -c - mu
        beta, cmin = -c - mu, -c - cell_hi
    elif float(np.min(cell_lo)) >= c:
        sign = -1.0  # b stays ahead of it: -B must rise to mu - c
        beta, cmin = mu - c, cell_lo - c
    else:
        return 1.0
    kappa = np.zeros(pts.size)
    for side, q in ((sa, qa), (sb, qb)):
        var = side.sigma ** 2
        if var > 0.0:
            kappa += var * (np.maximum(q, 0.0) if side.distance else np.clip(pts, side.t0, side.t1) - side.t0)
    # the clock's rate, and the boundary's rate of descent d(sign mu)/d kappa,
    # per cell: both linear within a cell (every breakpoint, start and
    # arrival is a cut; rates read just inside each end), so the ratio is
    # monotone and its least value is at an end, unless the clock stops there
    dk_lo = _rate_inside(sa, sb, pts[:-1], pts[1:], 0)
    dk_hi = _rate_inside(sa, sb, pts[:-1], pts[1:], 1)
    num_lo, num_hi = sign * dmu[:-1], sign * dmu[1:]
    with np.errstate(all="ignore"):
        rate = np.where((dk_lo > 0.0) & (dk_hi > 0.0), np.fmin(num_lo / dk_lo, num_hi / dk_hi), -np.inf)
    # cells where the clock stands still collapse onto their end: the
    # boundary there is at least its least value on the cell
    th = [float(kappa[0])]
    be = [float(beta[0])]
    rt: list[float] = []
    cm: list[float] = []
    for m in range(pts.size - 1):
        if kappa[m + 1] > th[-1] * (1.0 + 1e-12) + 1e-300:
            th.append(float(kappa[m + 1]))
            be.append(float(beta[m + 1]))
            rt.append(float(rate[m]))
            cm.append(float(cmin[m]))
        else:
            be[-1] = min(be[-1], float(cmin[m]), float(beta[m + 1]))
    theta = np.array(th)
    if theta[-1] <= 0.0:
        return 0.0 if min(be) > 0.0 else 1.0
    bnd = _passage_up(theta, np.array(be), np.array(rt), np.array(cm), 0.0, reflect=True)
    return float(bnd[-1])


def _rate_inside(sa: _Side, sb: _Side, lo: Array, hi: Array, end: int) -> Array:
    """d kappa / dt at the start (end 0) or the end (end 1) of each cell [lo, hi],
    as the cell's own piece has it (a clock that starts or stops at the end
    counts as on the side of the cell)."""
    t_in = lo + (hi - lo) * (1e-9 if end == 0 else 1.0 - 1e-9)
    t_at = lo if end == 0 else hi
    out = np.zeros(lo.size)
    for side in (sa, sb):
        var = side.sigma ** 2
        if var == 0.0:
            continue
        run = (t_in > side.t0) & (t_in < side.t1)
        if side.distance:
            _q, _s, v, _a = side.occ.kinematics(t_at)  # the speed is continuous
            out += var * np.where(run, np.maximum(v, 0.0), 0.0)
        else:
            out += var * run.astype(float)
    return out
