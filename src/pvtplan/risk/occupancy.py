"""One robot's occupancy of an interval of its path, as a function of time.

For robot i following its plan q(t) with noise sigma, the chance of being in
the path interval (a, b) at time t is P(t) = P(q(t), s(t)) (gaussian.py,
the paper's eq. 3 and 10). :class:`Occupancy` holds that function for one
(trajectory, sigma, zone) and what the searches need of it: values and
slopes at arrays of times, the open time interval where the planned position
is inside (exact, for sigma = 0 and for the time before the start), the
first time a position is reached, closed-form windows outside which
P <= level, and the exact active windows {t : P(t) > level}.

Windows first. P > level needs the planned position within k s(t) of the
zone (k = Phi^-1(1 - level)) and s(t) < L / (level sqrt(2 pi)); with the
trajectory's first-reach times (and a closed form in the run-out) this gives
a time interval outside which P <= level (Occupancy.proximity). Every search
starts on such an interval.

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

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtri

from ..errors import InvalidInput
from ..model import Interval, Trajectory
from ._arrays import Array
from .bnb import _INITIAL_PIECES, _ROOT_WIDTH, _bracket_roots, _dense_partition, _level_set, _merge
from .gaussian import _prob, _prob_lower, _prob_upper

__all__ = ["Occupancy", "OccupancyCache", "occupancy_of"]


class Occupancy:
    """P(t): one robot's chance of being inside (a, b) on its path at time t.

    tr: the planned trajectory (non-decreasing); its t_start is the noise's t0.
    sigma: noise, m/sqrt(s), finite and >= 0.
    zone: the path interval (a, b), m, finite with a < b.
    det_tol: with sigma = 0, the zone is taken this much narrower on each
        side (the pair-check tolerance, tolerances.DET_TOL); covers use 0.
    who: prefix of the error messages ("robot i: ").
    second_order: whether the searches may use the second-order bound of
        gaussian._log_curvature_lower, which assumes s = sigma sqrt(t - t0);
        off, they rely on the rectangle bounds alone (same guarantees, more
        splits).

    Everything reads the robot through two pairs of methods: position(t) /
    kinematics(t), the planned motion (pvtplan.motion, as Trajectory.at),
    and std(t) / std_and_rate(t), the noise clock. A presence window (the
    robot exists only over [t_a, t_b]) changes the motion's run-in and
    run-out; a robot that is gone can be sent to p = +inf, where P is 0
    exactly and the rectangle bounds (which need only q non-decreasing)
    still hold. A noise clock s = sigma sqrt(tau(t)) changes the clock
    methods (std, std_and_rate, _std_at, _time_std_exceeds, _run_out_exit);
    the rectangle bounds need only s non-decreasing, while the second-order
    bound must then be turned off.

    Windows and proximities are kept per level with the object. The
    evaluation methods are the searches' inner loop and leave numpy's error
    state alone (s = 0 and t = inf divide by zero on purpose, and the results
    are right): call them under np.errstate(all="ignore"), as the module
    functions do.
    """

    __slots__ = ("tr", "sigma", "t0", "a", "b", "second_order", "_position", "_kinematics", "_first_reach",
                 "_occ", "_bps", "_windows", "_prox")

    def __init__(self, tr: Trajectory, sigma: float, zone: Interval, *, det_tol: float = 0.0, who: str = "",
                 second_order: bool = True) -> None:
        self.sigma, self.a, self.b = _checked(sigma, zone, det_tol, who)
        _check_monotone(tr, who)
        self.tr = tr
        self.t0 = tr.t_start
        self.second_order = second_order
        # bound once: the searches call these thousands of times
        motion = tr.motion
        self._position = motion.position
        self._kinematics = motion.kinematics
        self._first_reach = motion.first_reach
        self._occ = (self._first_reach(self.a, strict=True), self._first_reach(self.b, strict=False))
        bps = [g.t for g in tr.segments] + [tr.arrival_time, self.t0]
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
        """Planned position, drift std, speed and acceleration at times t (1-D)."""
        q, v, acc = self._kinematics(t)
        return q, self.std(t), v, acc

    def first_reach(self, x: float, strict: bool) -> float:
        """inf{t : p(t) >= x} (strict: p(t) > x), including the extensions."""
        return self._first_reach(x, strict)

    def time_inside(self) -> Interval:
        """The open time interval (possibly empty or unbounded) of a < p(t) < b."""
        return self._occ

    def breakpoints(self) -> list[float]:
        """Times where the motion or the noise changes form: segment starts,
        arrival, t0, and the ends of time_inside() (searches cut there, so
        every interval lies within one piece)."""
        return self._bps

    # -- the noise clock: s(t) = sigma sqrt(t - t0) --------------------------

    def std(self, t: Array) -> Array:
        """Drift std at times t (1-D), m."""
        if self.sigma == 0.0:
            return np.zeros(t.shape)
        out: Array = self.sigma * np.sqrt(np.maximum(t - self.t0, 0.0))
        return out

    def std_and_rate(self, t: Array) -> tuple[Array, Array]:
        """Drift std and its time derivative at finite times t > t0 (noisy only)."""
        s = self.std(t)
        return s, (0.5 * self.sigma * self.sigma) / s

    def _std_at(self, t: float) -> float:
        return self.sigma * math.sqrt(max(t - self.t0, 0.0))

    def _time_std_exceeds(self, level: float) -> float:
        """A time after which P <= L / (s sqrt(2 pi)) <= level."""
        return self.t0 + ((self.b - self.a) / (level * self.sigma * math.sqrt(2.0 * math.pi))) ** 2

    def _run_out_exit(self, k: float) -> float | None:
        """A time after which the run-out has q - k s > b (None: no run-out)."""
        tr, t0, sigma = self.tr, self.t0, self.sigma
        ve, ta = tr.v_arrival, tr.arrival_time
        if not (ve > 0.0 and ta > t0):
            return None
        # In the run-out q = L + ve (t - ta): with u = sqrt(t - t0),
        # q - k s - b = ve u^2 - k sigma u + (L - b - ve (ta - t0)) is
        # > 0 beyond its larger root (and everywhere when it has none).
        c = tr.path_length - self.b - ve * (ta - t0)
        disc = (k * sigma) ** 2 - 4.0 * ve * c
        t_out = ta
        if disc >= 0.0:
            u = (k * sigma + math.sqrt(disc)) / (2.0 * ve)
            t_out = max(ta, t0 + u * u)
        return t_out

    # -- probabilities ----------------------------------------------------------

    def eval(self, t: Array) -> tuple[Array, Array]:
        """Planned position and drift std at times t (1-D)."""
        return self._position(t), self.std(t)

    def prob(self, t: ArrayLike) -> Array:
        """P at time(s) t (any shape)."""
        tt = np.asarray(t, dtype=float)
        flat = tt.ravel()
        return _prob(self._position(flat), self.std(flat), self.a, self.b).reshape(tt.shape)

    def prob_and_slope(self, t: Array) -> tuple[Array, Array]:
        """P(t) and dP/dt at finite times t > t0 (1-D; noisy only)."""
        q, dq, _ = self._kinematics(t)
        s, ds = self.std_and_rate(t)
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
        the hull of time_inside() before t0 (s = 0 there) and proximity()."""
        o_lo, o_hi = self._occ
        p_lo, p_hi = self.proximity(level)
        pre = o_lo < min(o_hi, self.t0)
        if p_lo < p_hi:
            return (min(o_lo, p_lo), p_hi) if pre else (p_lo, p_hi)
        return (o_lo, min(o_hi, self.t0)) if pre else (math.inf, -math.inf)

    def proximity(self, level: float) -> Interval:
        """A time interval [lo, hi] within [t0, inf) outside which P(t) <= level
        for every t >= t0 (closed form, conservative; empty when lo >= hi).

        P > level needs the planned position within k s(t) of the zone, k =
        Phi^-1(1 - level) (P <= Phi((q - a)/s) and <= Phi((b - q)/s)), and
        s(t) < L / (level sqrt(2 pi)) (P <= L / (s sqrt(2 pi))). With S an
        upper bound of s over the candidate times, q(t) < b + k S bounds the
        last time (iterated, each step only shrinks it) and q(t) > a - k S the
        first; q is non-decreasing, so both are first-reach times. In the
        run-out (constant speed) q - k s - b is a quadratic in sqrt(t - t0),
        so the last time there has a closed form. Memoised per level.
        """
        hit = self._prox.get(level)
        if hit is None:
            hit = self._prox[level] = self._proximity(level)
        return hit

    def _proximity(self, level: float) -> Interval:
        k = max(float(-ndtri(level)), 0.0)
        t_hi = self._time_std_exceeds(level)
        t_out = self._run_out_exit(k)
        if t_out is not None:
            t_hi = min(t_hi, t_out * (1.0 + 1e-12) + 1e-12)
        for _ in range(2):
            t_new = self._first_reach(self.b + k * self._std_at(t_hi), strict=False)
            if not t_new < t_hi:
                break
            t_hi = t_new
        t_lo = max(self.t0, self._first_reach(self.a - k * self._std_at(t_hi), strict=True))
        return (t_lo, t_hi)

    def windows(self, level: float) -> list[Interval]:
        """The open time intervals where P(t) > level (0 < level < 1), each end
        on its outer side; ends may be +-inf. With sigma 0 exactly
        time_inside(). Memoised per level (a fresh list each call)."""
        with np.errstate(all="ignore"):
            return self._windows_at(level)

    def _windows_at(self, level: float) -> list[Interval]:
        # windows() for callers that already silence numpy (errstate costs ~2 us)
        hit = self._windows.get(level)
        if hit is None:
            hit = self._windows[level] = _compute_windows(self, level)
        return list(hit)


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
        self._entries: OrderedDict[tuple[int, float, float, float, float], Occupancy] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        self._entries.clear()

    def get(self, tr: Trajectory, sigma: float, zone: Interval, *, det_tol: float = 0.0, who: str = "") -> Occupancy:
        """Occupancy(tr, sigma, zone, det_tol=det_tol, who=who), built once."""
        sigma_f, a, b = _checked(sigma, zone, det_tol, who)
        key = (id(tr), sigma_f, a, b, tr.t_start)
        hit = self._entries.get(key)
        if hit is not None and hit.tr is tr:
            self._entries.move_to_end(key)
            return hit
        occ = Occupancy(tr, sigma, zone, det_tol=det_tol, who=who)
        self._entries[key] = occ
        if len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return occ


def occupancy_of(tr: Trajectory, sigma: float, zone: Interval, *, cache: OccupancyCache | None = None,
                 det_tol: float = 0.0, who: str = "") -> Occupancy:
    """The occupancy of ``zone`` by the robot following ``tr``: from ``cache``
    when one is given, else built afresh."""
    if cache is None:
        return Occupancy(tr, sigma, zone, det_tol=det_tol, who=who)
    return cache.get(tr, sigma, zone, det_tol=det_tol, who=who)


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


def _check_monotone(tr: Trajectory, who: str) -> None:
    for k, seg in enumerate(tr.segments):
        if min(seg.v, seg.v_end) < -1e-9 or seg.dt < 0:
            raise InvalidInput(
                f"{who}trajectory segment {k} must be non-decreasing with dt >= 0, "
                f"got v={seg.v}, v_end={seg.v_end}, dt={seg.dt}"
            )


def _compute_windows(ti: Occupancy, p_eps: float) -> list[Interval]:
    o_lo, o_hi = ti.time_inside()
    if ti.deterministic:
        return [(o_lo, o_hi)] if o_lo < o_hi else []
    pre: list[Interval] = []
    if o_lo < min(o_hi, ti.t0):
        pre = [(o_lo, min(o_hi, ti.t0))]
    w_lo, w_hi = ti.proximity(p_eps)
    post = _level_set_of(ti, w_lo, w_hi, p_eps) if w_lo < w_hi else []
    if not pre:
        return post
    allw = pre + post
    return _merge(np.array([w[0] for w in allw]), np.array([w[1] for w in allw]))


def _level_set_of(ti: Occupancy, w_lo: float, w_hi: float, level: float) -> list[Interval]:
    """{t in [w_lo, w_hi] : P(t) > level} for a noisy occupancy (w_hi finite), as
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
    vals = ti.prob(pts)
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

