"""One robot's occupancy of an interval of its path, as a function of time.

For robot i following its plan q(t) with noise sigma, the chance of being in
the path interval (a, b) at time t is P(t) = P(q(t), s(t)) (gaussian.py,
the paper's eq. 3 and 10) while the robot exists, and 0 when it does not
(docs/model.md, sections 2-3). :class:`Occupancy` holds that function for
one (trajectory, sigma, zone, robot model) and what the searches need of
it: values and slopes at arrays of times, the open time interval where the
planned position is inside (exact, for sigma = 0), the first time a
position is reached, closed-form windows outside which P <= level, the
exact active windows {t : P(t) > level} and certified maxima over times.

Three pieces of time. Before the start (t < t0) the robot, if present,
stands at p = 0 with s = 0: P is a constant, the indicator of 0 in the zone;
after the arrival (t > t1) it stands at p = L with its drift frozen, if it
stays: P is a constant again; absent before, gone after, P is 0. Only
[t0, t1] is searched: every time range the searches meet is finite, and the
constant pieces are values, not searches to infinity.

Windows first. P > level needs the planned position within k s(t) of the
zone (k = Phi^-1(1 - level)) and s(t) < L / (level sqrt(2 pi)); with the
trajectory's first-reach times this gives a time interval of [t0, t1]
outside which P <= level (Occupancy.proximity). Every search starts on such
an interval.

Active windows are level sets found by branch and bound (bnb.py) on the
rectangle bounds of P, cut first at Newton-located crossings graded outward
(x1.5), so one pass of bound classification decides nearly every piece.
Each end is taken on its outer side, within ~1e-13 relative of the true
crossing; a crossing that enters and leaves again within 1e-5 (relative to
the elapsed time) of itself would be missed, which needs P to wiggle across
the level within that width.

Nothing is kept between calls unless the caller owns an OccupancyCache
(the coordinator's domain does) and passes it in: then a trajectory's
occupancy of a zone, with its windows per level, is built once.

Trajectories must be non-decreasing in position (robots never reverse,
DESIGN.md section 1); building an occupancy raises InvalidInput otherwise.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtri

from ..errors import InvalidInput
from ..model import Interval, Trajectory
from ._arrays import Array
from .bnb import _INITIAL_PIECES, _ROOT_WIDTH, _bracket_roots, _dense_partition, _level_set, _maximise, _merge
from .gaussian import Clock, _prob, _prob_lower, _prob_upper, distance_clock, elapsed_clock
from .presence import PAPER, RobotModel

__all__ = ["Occupancy", "OccupancyCache", "backward_segment", "occupancy_of"]


class Occupancy:
    """P(t): one robot's chance of being inside (a, b) on its path at time t.

    tr: the planned trajectory (non-decreasing); its t_start is t0, its
        arrival t1.
    sigma: noise, finite and >= 0 (m/sqrt(s) on the time clock, sqrt(m) on
        the distance clock).
    zone: the path interval (a, b), m, finite with a < b.
    model: presence and noise clock (default: the paper's robot).
    det_tol: a robot without drift (sigma = 0, or a noisy one standing at
        its start before t0) counts as inside only when this far past the
        zone's edges (the pair-check tolerance, tolerances.DET_TOL); covers
        use 0.
    who: prefix of the error messages ("robot i: ").
    second_order: whether the searches may use the second-order bound of
        gaussian._log_curvature_lower (derived for both clocks); off, they
        rely on the rectangle bounds alone (same guarantees, more splits).

    Everything reads the robot through position(t) / kinematics(t), the
    planned motion (pvtplan.motion, as Trajectory.at: clamped to p = 0
    before t0 and p = L after t1), and std(t), the noise clock. These give
    the robot's state as if it existed at every t: searches keep to
    ``exists`` (and prob() applies it). The rectangle bounds need only q and
    s non-decreasing over an interval, which both clocks give.

    Windows and proximities are kept per level with the object. The
    evaluation methods are the searches' inner loop and leave numpy's error
    state alone (s = 0 divides by zero on purpose, and the results are
    right): call them under np.errstate(all="ignore"), as the module
    functions do.
    """

    __slots__ = ("tr", "sigma", "model", "t0", "t1", "length", "a", "b", "second_order", "exists", "pre",
                 "post", "_distance", "_position", "_kinematics", "_first_reach", "_occ", "_bps", "_windows",
                 "_prox")

    def __init__(self, tr: Trajectory, sigma: float, zone: Interval, *, model: RobotModel = PAPER,
                 det_tol: float = 0.0, who: str = "", second_order: bool = True) -> None:
        self.sigma, self.a, self.b = _checked(sigma, zone, det_tol, who)
        if not isinstance(model, RobotModel):
            raise InvalidInput(f"{who}model must be a RobotModel, got {type(model).__name__}")
        _check_monotone(tr, who)
        self.tr = tr
        self.model = model
        self.t0 = tr.t_start
        self.t1 = tr.arrival_time
        self.length = tr.path_length
        self.second_order = second_order
        self._distance = model.noise == "distance"
        # bound once: the searches call these thousands of times
        motion = tr.motion
        self._position = motion.position
        self._kinematics = motion.kinematics
        self._first_reach = motion.first_reach
        #: the closed time interval in which the robot exists
        present, stays = model.at_start == "present", model.at_goal == "stay"
        self.exists: Interval = (-math.inf if present else self.t0, math.inf if stays else self.t1)
        # Before t0 a present robot stands at p = 0 without drift, so it is
        # inside exactly when 0 is det_tol past the edges (for sigma = 0 the
        # zone is already narrowed).
        a_d, b_d = self.a, self.b
        if self.sigma > 0.0 and self.b - self.a > 2.0 * det_tol > 0.0:
            a_d, b_d = self.a + det_tol, self.b - det_tol
        #: P before t0 and after t1 (constants: 0 where the robot does not exist)
        self.pre = 1.0 if present and a_d < 0.0 < b_d else 0.0
        self.post = 0.0
        if stays:
            s_end = self.sigma * math.sqrt(self.length if self._distance else max(self.t1 - self.t0, 0.0))
            with np.errstate(all="ignore"):  # s_end = 0 without noise: the indicator
                self.post = float(_prob(np.array([self.length]), np.array([s_end]), self.a, self.b)[0])
        o_lo = max(self._first_reach(self.a, strict=True), self.exists[0])
        o_hi = min(self._first_reach(self.b, strict=False), self.exists[1])
        self._occ = (o_lo, o_hi)
        bps = [g.t for g in tr.segments] + [self.t1, self.t0]
        bps.extend(x for x in self._occ if math.isfinite(x))
        self._bps = bps
        self._windows: dict[float, list[Interval]] = {}
        self._prox: dict[float, Interval] = {}

    @property
    def deterministic(self) -> bool:
        return self.sigma == 0.0

    # -- the planned motion ---------------------------------------------------

    def position(self, t: Array) -> Array:
        """Planned position at times t (1-D), as Trajectory.at, also at t = +-inf."""
        return self._position(t)

    def kinematics(self, t: Array) -> tuple[Array, Array, Array, Array]:
        """Planned position, drift std, speed and acceleration at times t (1-D)
        where the robot exists (as eval)."""
        q, v, acc = self._kinematics(t)
        return q, self._std(t, q), v, acc

    def first_reach(self, x: float, strict: bool) -> float:
        """inf{t : p(t) >= x} (strict: p(t) > x) of the clamped motion."""
        return self._first_reach(x, strict)

    def time_inside(self) -> Interval:
        """The open time interval (possibly empty or unbounded) in which the
        robot exists with a < p(t) < b: where P = 1 when sigma = 0."""
        return self._occ

    def breakpoints(self) -> list[float]:
        """Times where the motion or the noise changes form: segment starts,
        t1, t0, and the ends of time_inside() (searches cut there, so every
        interval lies within one piece)."""
        return self._bps

    # -- the noise clock ----------------------------------------------------------

    def _std(self, t: Array, q: Array) -> Array:
        # (the searches' inner loop: a robot that leaves is never asked after
        # t1, where it does not exist, so its clock is not clamped there)
        if self.sigma == 0.0:
            return np.zeros(t.shape)
        if self._distance:
            out: Array = self.sigma * np.sqrt(np.maximum(q, 0.0))
            return out
        if self.exists[1] < math.inf:
            out = self.sigma * np.sqrt(np.maximum(t - self.t0, 0.0))
            return out
        out = self.sigma * np.sqrt(np.maximum(np.minimum(t, self.t1) - self.t0, 0.0))
        return out

    def std(self, t: Array) -> Array:
        """Drift std at times t (1-D), m: sigma sqrt(tau(t)), tau the noise
        clock (0 before t0, frozen after t1)."""
        if self._distance:
            return self._std(t, self._position(t))
        return self._std(np.minimum(t, self.t1), t)

    def std_and_rate(self, t: Array) -> tuple[Array, Array]:
        """Drift std and its time derivative at times t in (t0, t1) (noisy only)."""
        q, v, _ = self._kinematics(t)
        return self._std_and_rate(t, q, v)

    def _std_and_rate(self, t: Array, q: Array, v: Array) -> tuple[Array, Array]:
        s = self._std(t, q)
        # d(sigma sqrt(tau))/dt = sigma^2 tau' / (2 s), tau' = v or 1
        rate = (0.5 * self.sigma * self.sigma) / s
        return s, (rate * v if self._distance else rate)

    def _std_at(self, t: float) -> float:
        if self._distance:
            return float(self.std(np.array([t]))[0])
        # (scalar arithmetic: a numpy call costs ten times more here)
        return self.sigma * math.sqrt(min(max(t, self.t0), self.t1) - self.t0)

    def clock_over(self, t_lo: Array, t_hi: Array, xl: Array, xh: Array) -> Clock:
        """The noise clock over intervals [t_lo, t_hi] within one piece (xl, xh:
        rows q, s, v, A at their ends), for the second-order bound."""
        if self._distance:
            return distance_clock(xl, xh)
        return elapsed_clock(t_lo, t_hi, self.t0, self.t1)

    # -- probabilities ----------------------------------------------------------

    def eval(self, t: Array) -> tuple[Array, Array]:
        """Planned position and drift std at times t (1-D) where the robot
        exists (for one that leaves, the std after t1 is not frozen)."""
        q = self._position(t)
        return q, self._std(t, q)

    def prob(self, t: ArrayLike) -> Array:
        """P at time(s) t (any shape): 0 where the robot does not exist."""
        tt = np.asarray(t, dtype=float)
        flat = tt.ravel()
        q, s = self.eval(flat)
        p = _prob(q, s, self.a, self.b)
        e_lo, e_hi = self.exists
        if e_lo > -math.inf:
            p[flat < e_lo] = 0.0
        if e_hi < math.inf:
            p[flat > e_hi] = 0.0
        return p.reshape(tt.shape)

    def prob_and_slope(self, t: Array) -> tuple[Array, Array]:
        """P(t) and dP/dt at times t in (t0, t1) (1-D; noisy only)."""
        q, dq, _ = self._kinematics(t)
        s, ds = self._std_and_rate(t, q, dq)
        u = (self.a - q) / s
        w = (self.b - q) / s
        p = _prob(q, s, self.a, self.b)
        phi_u = np.exp(-0.5 * u * u)
        phi_w = np.exp(-0.5 * w * w)
        slope: Array = (dq * (phi_u - phi_w) + ds * (u * phi_u - w * phi_w)) / (s * math.sqrt(2.0 * math.pi))
        return p, slope

    # -- windows ----------------------------------------------------------------

    def cover_window(self, level: float) -> Interval:
        """An interval outside which P(t) <= level at every t (noisy only):
        the hull of the constant pieces above the level and proximity()."""
        lo, hi = math.inf, -math.inf
        if self.pre > level:
            lo, hi = -math.inf, self.t0
        p_lo, p_hi = self.proximity(level)
        if p_lo <= p_hi:
            lo, hi = min(lo, p_lo), max(hi, p_hi)
        if self.post > level:
            lo, hi = min(lo, self.t1), math.inf
        return (lo, hi)

    def proximity(self, level: float) -> Interval:
        """A time interval [lo, hi] within [t0, t1] outside which P(t) <= level
        for every t in [t0, t1] (closed form, conservative; empty when lo > hi).

        P > level needs the planned position within k s(t) of the zone, k =
        Phi^-1(1 - level) (P <= Phi((q - a)/s) and <= Phi((b - q)/s)), and
        s(t) < L / (level sqrt(2 pi)) (P <= L / (s sqrt(2 pi))), which bounds
        the last time by the clock (s is non-decreasing). With S = s at that
        time, q(t) < b + k S bounds the last time (iterated, each step only
        shrinks it) and q(t) > a - k S the first; q is non-decreasing, so
        both are first-reach times. Memoised per level.
        """
        hit = self._prox.get(level)
        if hit is None:
            hit = self._prox[level] = self._proximity(level)
        return hit

    def _proximity(self, level: float) -> Interval:
        t0, t1 = self.t0, self.t1
        k = max(float(-ndtri(level)), 0.0)
        ratio = (self.b - self.a) / (level * math.sqrt(2.0 * math.pi)) / self.sigma
        tau_cap = ratio * ratio  # (inf rather than an OverflowError for a tiny sigma)
        if self._distance:
            t_hi = min(t1, self._first_reach(tau_cap, strict=False))
        else:
            t_hi = min(t1, t0 + tau_cap)
        for _ in range(2):
            t_new = self._first_reach(self.b + k * self._std_at(t_hi), strict=False)
            if not t_new < t_hi:
                break
            t_hi = t_new
        t_lo = max(t0, self._first_reach(self.a - k * self._std_at(t_hi), strict=True))
        return (t_lo, t_hi)

    def windows(self, level: float) -> list[Interval]:
        """The open time intervals where P(t) > level (0 < level < 1), each end
        on its outer side; ends may be +-inf (a constant piece above the
        level). With sigma 0 exactly time_inside(). Memoised per level (a
        fresh list each call)."""
        with np.errstate(all="ignore"):
            return self._windows_at(level)

    def _windows_at(self, level: float) -> list[Interval]:
        # windows() for callers that already silence numpy (errstate costs ~2 us)
        hit = self._windows.get(level)
        if hit is None:
            hit = self._windows[level] = _compute_windows(self, level)
        return list(hit)

    def max_bound(self, parts: Sequence[Interval], atol: float = 1e-12, rtol: float = 1e-6) -> Array:
        """Certified upper bounds of sup P(t) over each time interval of
        ``parts`` (ends may be infinite), within max(atol, rtol p) of the
        supremum: the constant pieces' values and a branch and bound over
        [t0, t1]. Call under np.errstate(all="ignore")."""
        out = np.zeros(len(parts))
        if self.deterministic:
            o_lo, o_hi = self._occ
            for g, (lo, hi) in enumerate(parts):
                out[g] = 1.0 if max(lo, o_lo) < min(hi, o_hi) else 0.0
            return out
        los: list[Array] = []
        his: list[Array] = []
        grp: list[Array] = []
        for g, (lo, hi) in enumerate(parts):
            if lo < self.t0:
                out[g] = max(out[g], self.pre)
            if hi > self.t1:
                out[g] = max(out[g], self.post)
            d_lo, d_hi = max(lo, self.t0), min(hi, self.t1)
            if d_lo <= d_hi:
                if d_lo == d_hi:
                    p_lo, p_hi = np.array([d_lo]), np.array([d_lo])
                else:
                    p_lo, p_hi = _dense_partition(self._bps, d_lo, d_hi, _INITIAL_PIECES // 2, self.t0)
                los.append(p_lo)
                his.append(p_hi)
                grp.append(np.full(p_lo.size, g, dtype=np.int64))
        if not los:
            return out
        lo_a, hi_a = np.concatenate(los), np.concatenate(his)
        group = np.concatenate(grp)
        single = lo_a == hi_a
        if single.any():
            np.maximum.at(out, group[single], self.prob(lo_a[single]))
        a, b = self.a, self.b

        def feat(t: Array) -> Array:
            return np.vstack(self.eval(t))

        def value(x: Array) -> Array:
            return _prob(x[0], x[1], a, b)

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        res = _maximise(feat, value, upper, lo_a[~single], hi_a[~single], group[~single], len(parts),
                        atol=atol, rtol=rtol, t_ref=self.t0)
        return np.minimum(np.maximum(out, res.bound), 1.0)


class OccupancyCache:
    """Occupancies reused by trajectory identity, for one owner.

    A coordinator pairs one trajectory with many others and asks for its
    windows at the same levels again and again; its domain owns one cache
    and passes it to the pair and cover functions (``cache=``), which
    otherwise build a fresh occupancy per call. Entries are keyed by the
    trajectory's id() and the occupancy's numbers; each holds its
    trajectory, so an id is never reused while its entry lives (trajectories
    are immutable). Beyond ``size`` entries the least recently used goes.
    """

    def __init__(self, size: int = 1024) -> None:
        if not (isinstance(size, int) and size >= 1):
            raise InvalidInput(f"cache size must be an integer >= 1, got {size!r}")
        self.size = size
        self._entries: OrderedDict[tuple[int, float, float, float, float, RobotModel], Occupancy] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        self._entries.clear()

    def get(self, tr: Trajectory, sigma: float, zone: Interval, *, model: RobotModel = PAPER, det_tol: float = 0.0,
            who: str = "") -> Occupancy:
        """Occupancy(tr, sigma, zone, model=model, det_tol=det_tol, who=who), built once."""
        sigma_f, a, b = _checked(sigma, zone, det_tol, who)
        # det_tol changes a noisy robot's occupancy only where it stands at its
        # start next to a zone edge; elsewhere pair checks and covers share one
        tol = det_tol if model.at_start == "present" and min(abs(a), abs(b)) <= det_tol else 0.0
        key = (id(tr), sigma_f, a, b, tol, model)
        hit = self._entries.get(key)
        if hit is not None and hit.tr is tr:
            self._entries.move_to_end(key)
            return hit
        occ = Occupancy(tr, sigma, zone, model=model, det_tol=tol if sigma_f > 0.0 else det_tol, who=who)
        self._entries[key] = occ
        if len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return occ


def occupancy_of(tr: Trajectory, sigma: float, zone: Interval, *, model: RobotModel = PAPER,
                 cache: OccupancyCache | None = None, det_tol: float = 0.0, who: str = "") -> Occupancy:
    """The occupancy of ``zone`` by the robot following ``tr``: from ``cache``
    when one is given, else built afresh."""
    if cache is None:
        return Occupancy(tr, sigma, zone, model=model, det_tol=det_tol, who=who)
    return cache.get(tr, sigma, zone, model=model, det_tol=det_tol, who=who)


def _checked(sigma: float, zone: Interval, det_tol: float, who: str) -> tuple[float, float, float]:
    """sigma and the zone's ends, checked; with sigma 0 the zone narrowed by det_tol."""
    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma >= 0):
        raise InvalidInput(f"{who}sigma must be a finite number >= 0, got {sigma!r}")
    a, b = float(zone[0]), float(zone[1])
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise InvalidInput(f"{who}zone must be a finite interval with a < b, got {zone!r}")
    if sigma == 0.0 and b - a > 2.0 * det_tol > 0.0:
        # for pair checks a noiseless robot counts as inside only when det_tol
        # past the edge: planners pass box corners exactly, and round-off of
        # 1e-15 m must not turn a touch into a conflict (verify and simulate
        # use the same rule); covers keep the exact zone
        a, b = a + det_tol, b - det_tol
    return float(sigma), a, b


def backward_segment(tr: Trajectory) -> int | None:
    """The first segment of ``tr`` that runs backwards (a speed below -1e-9 m/s
    at either end) or back in time (dt < 0), or None: the risk model takes
    non-decreasing motions only."""
    for k, seg in enumerate(tr.segments):
        if min(seg.v, seg.v_end) < -1e-9 or seg.dt < 0:
            return k
    return None


def _check_monotone(tr: Trajectory, who: str) -> None:
    k = backward_segment(tr)
    if k is not None:
        seg = tr.segments[k]
        raise InvalidInput(
            f"{who}trajectory segment {k} must be non-decreasing with dt >= 0, "
            f"got v={seg.v}, v_end={seg.v_end}, dt={seg.dt}"
        )


def _compute_windows(ti: Occupancy, level: float) -> list[Interval]:
    if ti.deterministic:
        o_lo, o_hi = ti.time_inside()
        return [(o_lo, o_hi)] if o_lo < o_hi else []
    found: list[Interval] = []
    if ti.pre > level:
        found.append((-math.inf, ti.t0))
    w_lo, w_hi = ti.proximity(level)
    if w_lo < w_hi:
        found.extend(_level_set_of(ti, w_lo, w_hi, level))
    if ti.post > level:
        found.append((ti.t1, math.inf))
    if len(found) < 2:
        return found
    return _merge(np.array([w[0] for w in found]), np.array([w[1] for w in found]))


def _level_set_of(ti: Occupancy, w_lo: float, w_hi: float, level: float) -> list[Interval]:
    """{t in [w_lo, w_hi] : P(t) > level} for a noisy occupancy ([w_lo, w_hi] within [t0, t1]), as
    merged intervals with each end on its outer side (a cover of the set).

    Same decisions as _level_set, reached in about one pass: the window is
    cut into _INITIAL_PIECES pieces; in each piece whose ends straddle the
    level the crossing is located by Newton steps (vectorised), and ends are
    added at r +- d 1.5^k (d ~ 4e-14 relative) out to the piece's ends.
    Every piece is then classified by its bounds over the (position, s)
    rectangle (wholly above, wholly below); a piece narrower than the root
    width whose end values straddle the level holds the crossing (taken on
    its outer side; the piece at the Newton root is already ~1e-13 wide); any
    other undecided piece goes on to _level_set. The Newton root only places
    the cuts: a poor one costs time, never correctness."""
    a, b, t0 = ti.a, ti.b, ti.t0
    lo, hi = _dense_partition(ti.breakpoints(), w_lo, w_hi, _INITIAL_PIECES, t0)
    pts = np.append(lo, hi[-1])
    vals = _prob(*ti.eval(pts), a, b)  # (within [t0, t1]: the robot exists)
    above = vals > level
    k = np.flatnonzero(above[:-1] != above[1:])
    if k.size:
        k_lo, k_hi = pts[k], pts[k + 1]
        f_lo, f_hi = vals[k] - level, vals[k + 1] - level
        r = k_hi - f_hi * (k_hi - k_lo) / (f_hi - f_lo)
        r = np.where((r > k_lo) & (r < k_hi), r, 0.5 * (k_lo + k_hi))
        for _ in range(6):
            p, dp = ti.prob_and_slope(r)
            step = (p - level) / dp
            r = np.minimum(np.maximum(r - step, k_lo), k_hi)
            if np.all(np.abs(step) <= 1e-13 * (1.0 + np.abs(r))):
                break
        r[~np.isfinite(r)] = 0.5 * (k_lo + k_hi)[~np.isfinite(r)]
        d0 = 4e-14 * (1.0 + np.abs(r))
        n_g = int(np.ceil(math.log(max(float(np.max((k_hi - k_lo) / d0)), 2.0)) / math.log(1.5))) + 1
        off = d0[:, None] * 1.5 ** np.arange(n_g, dtype=float)[None, :]
        new = np.hstack((r[:, None] - off, r[:, None] + off))
        new = new[(new > k_lo[:, None]) & (new < k_hi[:, None])]
        pts = np.sort(np.concatenate((pts, new)))  # a repeated point only makes an empty piece
    q, s = ti.eval(pts)
    v = _prob(q, s, a, b)
    p_lo, p_hi = pts[:-1], pts[1:]
    ub = _prob_upper(q[:-1], q[1:], s[:-1], s[1:], a, b)
    lb = _prob_lower(q[:-1], q[1:], s[:-1], s[1:], a, b)
    inside = lb > level
    und = (ub > level) & ~inside
    v_up = v > level
    width = p_hi - p_lo
    narrow = und & (v_up[:-1] != v_up[1:]) & (width <= _ROOT_WIDTH * (1.0 + np.abs(p_lo - t0)))
    rest = und & ~narrow
    found_lo = [p_lo[inside]]
    found_hi = [p_hi[inside]]

    def feat(t: Array) -> Array:
        return np.vstack(ti.eval(t))

    def value(x: Array) -> Array:
        return _prob(x[0], x[1], a, b)

    if narrow.any():
        rl, rh = p_lo[narrow], p_hi[narrow]
        entering = v_up[1:][narrow]
        if np.all(width[narrow] <= 1e-13 * (1.0 + np.abs(rl))):
            b_lo, b_hi = rl, rh
        else:
            b_lo, b_hi = _bracket_roots(feat, value, level, rl, rh)
        found_lo.append(np.where(entering, b_lo, rl))
        found_hi.append(np.where(entering, rh, b_hi))
    if rest.any():

        def upper(x_lo: Array, x_hi: Array) -> Array:
            return _prob_upper(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        def lower(x_lo: Array, x_hi: Array) -> Array:
            return _prob_lower(x_lo[0], x_hi[0], x_lo[1], x_hi[1], a, b)

        for w in _level_set(feat, value, upper, lower, p_lo[rest], p_hi[rest], level, t0):
            found_lo.append(np.array([w[0]]))
            found_hi.append(np.array([w[1]]))
    return _merge(np.concatenate(found_lo), np.concatenate(found_hi))

