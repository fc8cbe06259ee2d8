"""The analytic core of the checks: where a robot is and how sure we are of it
(docs/model.md sections 2-4), event instants, and bounded maxima over time.

Shared with :mod:`pvtplan.simulate` (its analytic column and its time grid)
but with nothing in the planner, the covers or ``risk``: the Gaussian is
computed here, and the model's three rules (existence, noise clock, pair
probability) are written out again from docs/model.md.

Maxima over all time are found from events, never from a grid in time.
Between two consecutive events (segment breakpoints, starts, arrivals,
crossings of a zone's ends and centre, crossings of a headway band's edges
and centre, a window's ends) every robot's position is one parabola, its
noise clock is monotone and its existence is constant, so the curve is smooth
there. :func:`bounded_peak` evaluates it at both ends and a fixed set of
seeds per elementary interval (uniform, and clustered geometrically towards
both ends, where the drift grows from zero or an indicator switches), then
refines the best local seed maxima by a fixed number of golden-section steps.
Before the first event and after the last nothing moves and no clock runs
(every robot is at rest at its start or its goal, or does not exist), so each
tail is one evaluation. The cost is per interval, whatever the length of time:
a robot that starts 1e6 s late, or an obstacle closed until further notice,
costs what a prompt one does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from ..errors import InvalidInput
from ..model import ConflictZone, Interval, Robot, Scenario, Trajectory

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Zones = Mapping[tuple[str, str], Sequence[ConflictZone]]
CurveFn = Callable[[FloatArray], FloatArray]

#: Seeds per elementary interval, as fractions of its length: 17 uniform ones
#: and 12 per end at 10^-k of the length from it, where a drift that starts
#: from zero rises like sqrt and where indicators switch.
_SEEDS = np.unique(
    np.concatenate([np.linspace(0.0, 1.0, 17), 10.0 ** -np.arange(1.0, 13.0), 1.0 - 10.0 ** -np.arange(1.0, 13.0)])
)
_REFINE_PER_INTERVAL = 2  # local seed maxima refined per elementary interval
_GOLDEN_STEPS = 40  # brackets shrink by 0.618^40 ~ 5e-9 of two seed spacings
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


class BandLike(Protocol):
    """A following zone's headway band (docs/model.md section 4): the robots can
    touch there only when |p_b - p_a - offset| < half (a is the zone's ``a``)."""

    @property
    def offset(self) -> float: ...
    @property
    def half(self) -> float: ...


def zone_band(zone: ConflictZone) -> BandLike | None:
    """The zone's headway band (pvtplan.geometry gives following zones one), or
    None for a crossing or head-on zone; read by attribute, so any zone-like
    object without one is a crossing."""
    band: BandLike | None = getattr(zone, "band", None)
    return band


# --------------------------------------------------------------------------- one robot


def gaussian_inside(q: ArrayLike, s: ArrayLike, lo: float, hi: float, tol: float = 0.0) -> FloatArray:
    """P(lo < q + s Z < hi), Z standard normal; where s == 0, the indicator of
    lo + tol < q < hi - tol. Computed in the tail that avoids cancellation."""
    qq = np.asarray(q, dtype=float)
    ss = np.broadcast_to(np.asarray(s, dtype=float), qq.shape)
    noisy = ss > 0
    safe = np.where(noisy, ss, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        z_lo = (lo - qq) / safe
        z_hi = (hi - qq) / safe
        gauss = np.where(z_lo > 0, ndtr(-z_lo) - ndtr(-z_hi), ndtr(z_hi) - ndtr(z_lo))
    exact = ((qq > lo + tol) & (qq < hi - tol)).astype(float)
    # fmin/fmax drop NaN: a value that cannot be computed counts as inside (1),
    # never silently as safe
    return np.asarray(np.where(noisy, np.fmax(np.fmin(gauss, 1.0), 0.0), exact), dtype=float)


@dataclass(frozen=True)
class Track:
    """One robot's planned motion as the checks read it (docs/model.md 2-3).

    Existence: a robot ``present`` at its start exists before ``t_start``
    (at rest at p = 0), an ``absent`` one from ``t_start`` on; one that
    ``stay``s exists after its arrival (at rest at p = L), one that ``leave``s
    until its arrival, inclusive. Noise clock tau: ``time`` is
    clamp(t, t_start, arrival) - t_start, ``distance`` is p(t); so the drift
    is frozen while a ``distance`` robot waits and after every arrival, and
    is zero before the start. The drift's standard deviation is sigma sqrt(tau).
    """

    robot: Robot
    traj: Trajectory

    @property
    def id(self) -> str:
        return self.robot.id

    @property
    def sigma(self) -> float:
        return self.robot.sigma

    def exists(self, t: FloatArray) -> BoolArray:
        out = np.ones(np.shape(t), dtype=bool)
        if self.robot.at_start != "present":  # absent, or at its station until it departs
            out &= t >= self.traj.t_start
        if self.robot.at_goal == "leave":
            out &= t <= self.traj.arrival_time
        return out

    def position(self, t: FloatArray) -> FloatArray:
        return np.asarray(self.traj.position(t), dtype=float)

    def _clock(self, t: FloatArray, q: FloatArray) -> FloatArray:
        if self.robot.noise == "time":
            t0 = self.traj.t_start
            return np.asarray(np.clip(t, t0, self.traj.arrival_time) - t0, dtype=float)
        return np.asarray(np.maximum(q, 0.0), dtype=float)  # round-off can dip a hair below 0

    def clock(self, t: FloatArray) -> FloatArray:
        """The noise clock tau(t): s for ``time``, m for ``distance``."""
        return self._clock(t, self.position(t))

    def state(self, t: FloatArray) -> tuple[BoolArray, FloatArray, FloatArray]:
        """(exists, planned position, drift standard deviation) at times t."""
        q = self.position(t)
        s = np.asarray(self.sigma * np.sqrt(self._clock(t, q)), dtype=float)
        return self.exists(t), q, s

    def drift_sd(self, t: FloatArray) -> FloatArray:
        return self.state(t)[2]

    def inside(self, interval: Interval, t: FloatArray, tol: float = 0.0) -> FloatArray:
        """Probability that the executed robot exists and lies in ``interval`` at times t."""
        e, q, s = self.state(t)
        return np.asarray(np.where(e, gaussian_inside(q, s, interval[0], interval[1], tol), 0.0), dtype=float)

    def breakpoints(self) -> FloatArray:
        """Segment starts and the arrival: where the parabola, the clock or the existence changes."""
        return np.array([g.t for g in self.traj.segments] + [self.traj.arrival_time], dtype=float)

    def situation(self, t: float) -> str:
        """What the robot is doing at t, for messages ('' while it drives)."""
        if t < self.traj.t_start:
            return "waits at its start"
        if t > self.traj.arrival_time:
            return "is parked at its goal"
        return ""


def tracks(scenario: Scenario, trajectories: Mapping[str, Trajectory]) -> dict[str, Track]:
    """A Track for every scenario robot that has a trajectory."""
    return {r.id: Track(r, trajectories[r.id]) for r in scenario.robots if r.id in trajectories}


# --------------------------------------------------------------------------- events


Kinematics = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


def _level_crossings(kin: Kinematics, bounds: FloatArray, levels: Sequence[float]) -> FloatArray:
    """Instants at which a piecewise-parabolic h(t) equals each level, where
    ``bounds`` holds every breakpoint of h (sorted) and h is one parabola
    between consecutive ones; ``kin`` gives h, h' and h'' at times.

    Each piece is re-expanded at its midpoint m, h = P + V x + A x^2 / 2 with
    x = t - m, and solved in the form without cancellation; an acceleration
    that underflows (5e-324) leaves the linear root, and roots that overflow
    or leave the piece are dropped (numpy arithmetic: no ZeroDivisionError)."""
    if bounds.size < 2:
        return np.zeros(0)
    u, w = bounds[:-1], bounds[1:]
    keep = w > u
    u, w = u[keep], w[keep]
    if u.size == 0:
        return np.zeros(0)
    m = 0.5 * u + 0.5 * w
    P, V, A = kin(m)
    half = 0.5 * A
    out: list[FloatArray] = []
    with np.errstate(all="ignore"):
        for level in levels:
            c = P - level
            lin = -c / V
            disc = V * V - 4.0 * half * c
            root = np.sqrt(np.maximum(disc, 0.0))
            q = -0.5 * (V + np.where(V >= 0, root, -root))
            r1 = q / half
            r2 = c / q
            curved = half != 0
            real = disc >= 0
            for x in (np.where(curved, np.where(real, r1, np.nan), lin), np.where(curved & real, r2, np.nan)):
                t = m + x
                ok = np.isfinite(t) & (t >= u) & (t <= w)
                out.append(t[ok])
    return np.concatenate(out) if out else np.zeros(0)


def _finite_sorted(parts: Sequence[FloatArray]) -> FloatArray:
    ev = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts]) if parts else np.zeros(0)
    return np.asarray(np.unique(ev[np.isfinite(ev)]), dtype=float)


def crossing_times(traj: Trajectory, level: float, t_lo: float = -math.inf, t_hi: float = math.inf) -> FloatArray:
    """Every time in [t_lo, t_hi] at which the planned position equals ``level``
    on the trajectory's segments (the rests before and after do not move)."""
    bounds = _finite_sorted([np.array([g.t for g in traj.segments] + [traj.arrival_time])])
    ts = _level_crossings(traj.at, bounds, [level])
    return np.asarray(np.unique(ts[(ts >= t_lo) & (ts <= t_hi)]), dtype=float)


def robot_events(track: Track, interval: Interval) -> FloatArray:
    """Breakpoints of one robot and its crossings of an interval's ends and centre."""
    lo, hi = interval
    bounds = _finite_sorted([track.breakpoints()])
    return _finite_sorted([bounds, _level_crossings(track.traj.at, bounds, [lo, hi, 0.5 * lo + 0.5 * hi])])


def pair_events(a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike | None = None) -> FloatArray:
    """Every instant at which the pair's curve can change its form: both
    robots' breakpoints, their crossings of their zone's ends and centre, and
    with a band, the crossings of the gap p_b - p_a of offset -+ half and offset."""
    parts = [robot_events(a, zone_a), robot_events(b, zone_b)]
    if band is not None:
        bounds = _finite_sorted([a.breakpoints(), b.breakpoints()])

        def gap(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            pa, va, aa = a.traj.at(t)
            pb, vb, ab = b.traj.at(t)
            return pb - pa, vb - va, ab - aa

        d, c = float(band.offset), float(band.half)
        parts.append(_level_crossings(gap, bounds, [d - c, d, d + c]))
    return _finite_sorted(parts)


# --------------------------------------------------------------------------- curves


def pair_curve(
    a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike | None = None, tol: float = 0.0
) -> CurveFn:
    """t -> the pair's per-instant conflict probability at one zone
    (docs/model.md section 4): P_a P_b while both exist, and with a headway
    band min(P_a P_b, P(|X_b - X_a - offset| < half)); 0 when either does not exist."""
    lo_a, hi_a = zone_a
    lo_b, hi_b = zone_b

    def fn(t: FloatArray) -> FloatArray:
        ea, qa, sa = a.state(t)
        eb, qb, sb = b.state(t)
        p = gaussian_inside(qa, sa, lo_a, hi_a, tol) * gaussian_inside(qb, sb, lo_b, hi_b, tol)
        if band is not None:
            g = qb - qa - float(band.offset)
            c = float(band.half)
            p = np.minimum(p, gaussian_inside(g, np.hypot(sa, sb), -c, c, tol))
        return np.asarray(np.where(ea & eb, p, 0.0), dtype=float)

    return fn


@dataclass(frozen=True)
class Peak:
    """The largest value found, an instant where it is reached, and the number
    of evaluations it took."""

    value: float
    t: float
    evaluations: int


def _lerp(a: FloatArray, b: FloatArray, f: FloatArray | float) -> FloatArray:
    """a + f (b - a), kept inside [a, b] even when b - a overflows (ends near
    -+1e308): then the convex combination a (1 - f) + b f."""
    with np.errstate(over="ignore", invalid="ignore"):
        x = a + f * (b - a)
        if not np.all(np.isfinite(x)):
            x = np.where(np.isfinite(x), x, a * (1.0 - f) + b * f)
    return np.asarray(np.minimum(np.maximum(x, a), b), dtype=float)


def _outside(edge: float, direction: float) -> float:
    """A time in the constant tail beyond ``edge`` (direction -1: before, +1: after)."""
    t = edge + direction * max(1.0, abs(edge))
    return t if math.isfinite(t) else float(np.nextafter(edge, direction * math.inf))


def bounded_peak(fn: CurveFn, events: ArrayLike, t_lo: float = -math.inf, t_hi: float = math.inf) -> Peak:
    """Maximum of ``fn`` over [t_lo, t_hi] (closed; infinite ends allowed),
    where ``fn`` is smooth between consecutive ``events`` and constant before
    the first and after the last (see the module docstring). Cost: a fixed
    number of evaluations per elementary interval. Never below the value at
    any event, seed or window end."""
    ev = np.asarray(events, dtype=float).ravel()
    ends = [x for x in (t_lo, t_hi) if math.isfinite(x)]
    ev = _finite_sorted([ev[(ev >= t_lo) & (ev <= t_hi)], np.array(ends)])
    points: list[FloatArray] = [ev]
    if ev.size == 0:
        points.append(np.array([0.0 if t_lo <= 0.0 <= t_hi else (t_lo if math.isfinite(t_lo) else t_hi)]))
    else:
        if t_lo == -math.inf:
            points.append(np.array([_outside(float(ev[0]), -1.0)]))
        if t_hi == math.inf:
            points.append(np.array([_outside(float(ev[-1]), 1.0)]))
    flat = np.concatenate(points)
    vals = fn(flat)
    n_eval = int(flat.size)
    k = int(np.argmax(vals))
    best_v, best_t = float(vals[k]), float(flat[k])
    if ev.size >= 2:
        u, w = ev[:-1, None], ev[1:, None]
        seeds = _lerp(u, w, _SEEDS[None, :])
        sv = fn(seeds.ravel()).reshape(seeds.shape)
        n_eval += int(seeds.size)
        k = int(np.argmax(sv))
        if sv.flat[k] > best_v:
            best_v, best_t = float(sv.flat[k]), float(seeds.flat[k])
        lo, hi = _brackets(seeds, sv)
        if lo.size:
            v_r, t_r, n_r = _golden_max(fn, lo, hi)
            n_eval += n_r
            if v_r > best_v:
                best_v, best_t = v_r, t_r
    return Peak(best_v, best_t, n_eval)


def _brackets(seeds: FloatArray, sv: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per interval, the neighbours of its best local seed maxima (value > 0)."""
    pad = np.full((sv.shape[0], 1), -np.inf)
    left = np.concatenate([pad, sv[:, :-1]], axis=1)
    right = np.concatenate([sv[:, 1:], pad], axis=1)
    score = np.where((sv >= left) & (sv >= right) & (sv > 0), sv, -np.inf)
    top = np.argsort(-score, axis=1)[:, :_REFINE_PER_INTERVAL]
    rows = np.repeat(np.arange(sv.shape[0]), top.shape[1])
    cols = top.ravel()
    ok = np.isfinite(score[rows, cols])
    rows, cols = rows[ok], cols[ok]
    last = seeds.shape[1] - 1
    lo = seeds[rows, np.maximum(cols - 1, 0)]
    hi = seeds[rows, np.minimum(cols + 1, last)]
    wide = hi > lo
    return lo[wide], hi[wide]


def _golden_max(fn: CurveFn, a: FloatArray, b: FloatArray) -> tuple[float, float, int]:
    """Golden-section maximisation on every bracket at once, a fixed number of
    steps; returns the best value seen, its time, and the evaluations."""
    c, d = _lerp(a, b, 1.0 - _GOLDEN), _lerp(a, b, _GOLDEN)
    fc, fd = fn(c), fn(d)
    both = np.concatenate([fc, fd])
    k = int(np.argmax(both))
    best_v, best_t = float(both[k]), float(np.concatenate([c, d])[k])
    for _ in range(_GOLDEN_STEPS):
        left = fc >= fd  # the maximum lies in [a, d]
        a = np.where(left, a, c)
        b = np.where(left, d, b)
        keep, f_keep = np.where(left, c, d), np.where(left, fc, fd)
        new = np.where(left, _lerp(a, b, 1.0 - _GOLDEN), _lerp(a, b, _GOLDEN))
        f_new = fn(new)
        c, fc = np.where(left, new, keep), np.where(left, f_new, f_keep)
        d, fd = np.where(left, keep, new), np.where(left, f_keep, f_new)
        k = int(np.argmax(f_new))
        if f_new[k] > best_v:
            best_v, best_t = float(f_new[k]), float(new[k])
    return best_v, best_t, int(a.size * (2 + _GOLDEN_STEPS))


def analytic_pair_peak(
    a: Track, zone_a: Interval, b: Track, zone_b: Interval, band: BandLike | None = None, tol: float = 0.0
) -> Peak:
    """Largest per-instant conflict probability of one zone over all time
    (before the starts and after the arrivals included) and an instant where
    it is reached: event-based bounded search (module docstring)."""
    return bounded_peak(pair_curve(a, zone_a, b, zone_b, band, tol), pair_events(a, zone_a, b, zone_b, band))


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
