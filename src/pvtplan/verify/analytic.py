"""The analytic core of the checks: Gaussian inside-probabilities, event
instants, fine grids and bounded maxima over time.

Shared with :mod:`pvtplan.simulate` (its analytic column) but with nothing
in the planner, the covers or ``risk``: the Gaussian is computed here.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar
from scipy.special import ndtr

from ..errors import InvalidInput
from ..model import ConflictZone, Interval, Plan, Scenario, Trajectory

FloatArray = NDArray[np.float64]
Zones = Mapping[tuple[str, str], Sequence[ConflictZone]]

_REFINE_TOP = 4  # grid maxima refined by the bounded maximiser
_TAIL_POINTS = 400  # log-spaced instants after the last event of a pair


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
        from .. import geometry  # lazily: verify must not pull geometry in unless asked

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
