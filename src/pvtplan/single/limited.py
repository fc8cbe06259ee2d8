"""Exact profiles under piecewise-constant speed limits, in the phase plane.

Work with x = v^2 as a function of position p. Then dx/dp = 2a, so the bounds
a_min <= a <= a_max are slopes in [-2B, 2A] (B = -a_min, A = a_max), and
v <= v_max(p) is x <= v_max(p)^2: every constraint is linear in x, so convex
combinations of feasible curves x(p) are feasible. The time of a curve is
T = int dp / sqrt(x), exact on a linear piece as 2 dp / (sqrt(x_a) + sqrt(x_b))
(a form without cancellation, used everywhere here). The robot may wait
where x = 0 (v_min = 0 is required with speed limits).

The ceiling. The largest x that any feasible motion can have at p is
G(p) = min(v_max^2, min_k cone_k(p)), cone_k = l_k + max(0, 2B (a_k - p),
2A (p - b_k)) for a limit l_k = v_k^2 on [a_k, b_k]: the largest function
below the limits with slopes in [-2B, 2A] (an inf-convolution with the slope
cone). G is continuous, piecewise linear with slopes in {2A, 0, -2B}, and
every feasible motion stays below it. From a state (p0, x0) with x0 <= G(p0)
the highest curve is min(L0, G), L0 = x0 + 2A (p - p0): L0 - G does not
decrease (slopes 0, 2A, 2A + 2B), so they cross once. Into an end state
(p1, x1) the highest curve is min(G, R), R = x1 + 2B (p1 - p), again one
crossing. So the highest curve between two states is min(L0, G, R): a start
line, a stretch of G, an end ramp (or L0 and R alone).

One propagation (VIP) from a corner (t0, p0) with start speeds [va, vb] to
a corner (t1, p1), duration T, distance D. For start speed v0 and end speed
w let T_min(v0, w) be the time of the highest curve and T_max(v0, w) that of
the lowest one, max(v0^2 - 2B (p - p0), w^2 - 2A (p1 - p), 0), infinite when
it touches 0 (the robot can wait there). Both are non-increasing in v0 and in
w (higher ends give pointwise higher extreme curves). Every duration in
[T_min, T_max] is reached: the lambda-combination (1 - lam) x_lo + lam x_hi
is feasible with a time continuous in lam, and waiting covers the rest. So
for fixed v0 the reachable w form an interval, moving monotonically with v0,
and their union over [va, vb] is an interval too. Its ends come from the
lowest and highest motions in the path-time plane, which are the pointwise
envelopes of all feasible motions to (t1, p1):

- highest motion (lowest end speed): from the highest admissible start speed,
  min(L0, G, R(u)) with the end speed u chosen so that the time is T, or
  braking to rest at p1 and waiting there when even u = 0 arrives early;
- lowest motion (highest end speed): from the lowest admissible start speed,
  brake to u, then min(line, G) to p1 with time T; or brake to rest, wait,
  and leave on min(2A (p - q), G) when a full stop fits.

Each is a one-parameter family whose time is monotone in the parameter;
between two consecutive breakpoints of G the time has the form
alpha + beta u + gamma u^2 (the crossing lies on a flat of G) or
alpha + beta u + delta sqrt(eps u^2 + zeta) (on a ramp), so the parameter is a
root of a quadratic: the time is evaluated at every breakpoint (one array
operation), the bracket found, the quadratic solved and polished by one
Newton step. The channel test on the two extreme examples stays valid: they
bound every motion of the propagation.

What convexity no longer gives: a class's speeds at a corner coming from
DIFFERENT predecessors need not form one interval (the speed limit is not
convex in the time domain), so :mod:`.limited_search` keeps a union of
disjoint intervals per (corner, class) and merges only overlapping ones. And the
rebuild no longer mixes motions in time (that can break a speed limit): for
a speed w inside an interval from predecessor P it finds a start speed v0 in
P's interval from which w is reachable in time T (monotone in v0: bisection)
and builds the piece as the lambda-combination of the two extreme curves of
(v0, w) whose duration is T (bisection on lambda). When x_lo rests at 0 over
a stretch its time is infinite, so some lam > 0 always fits; when it only
touches 0 at a point and lam = 0 is still too fast, the robot waits there.

Where G = v_max^2 over a propagation's whole span the limits play no part,
and the closed-form extremes of :mod:`.profiles` are used (the same curves,
several times cheaper). The argument above was checked numerically before
being relied on: the extreme end speeds against a brute-force search over
start and end speeds with the independent phase-plane reference of
tests/reference/topp.py, and the planner against the MILP with speed zones.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable, NamedTuple, Sequence, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..tolerances import POS_TOL, TIME_TOL
from .profiles import BArr, Dyn, Extreme, Extremes, FArr
from .profiles import extremes as plain_extremes

IArr = NDArray[np.intp]



def _clip(x: FArr, lo: FArr | float, hi: FArr | float) -> FArr:
    """np.clip without its dispatch overhead (a fifth of the planner's time)."""
    out: FArr = np.minimum(np.maximum(x, lo), hi)
    return out


_F = TypeVar("_F", bound=Callable[..., Any])


def _quiet(fn: _F) -> _F:
    """Run fn with numpy's floating-point warnings off: masked-out elements
    (unreachable targets, degenerate brackets) divide by zero on the way, and
    one errstate per entry point is far cheaper than one per helper."""

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return fn(*args, **kwargs)

    return run  # type: ignore[return-value]


def _with_last(row: FArr, last: FArr) -> FArr:
    """Rows [row..., last_i], one per element of last."""
    out: FArr = np.empty((last.size, row.size + 1))
    out[:, :-1] = row
    out[:, -1] = last
    return out


def _phase_time(dp: FArr, va: FArr, vb: FArr) -> FArr:
    """Time of a phase of constant acceleration over dp from speed va to vb,
    2 dp / (va + vb); 0 when both are 0: such a phase (full acceleration or
    braking, between two rests) has no length, and a dp of a few ulps left by
    rounding would give an infinite duration (a motion with dt = inf after a stop)."""
    s = va + vb
    out: FArr = np.where(s > 0.0, 2.0 * dp / np.where(s > 0.0, s, 1.0), 0.0)
    return out


class Ceiling:
    """G(p) on [0, length]: breakpoints gp (M+1), values gx = G(gp), speeds gv,
    the acceleration of each piece (M: A, 0 or -B) and the time along G from
    0 to each breakpoint (cum)."""

    def __init__(self, pieces: Sequence[tuple[float, float, float]], length: float, dyn: Dyn) -> None:
        A, B = dyn.A, dyn.B
        vm2 = dyn.vmax * dyn.vmax
        lo: FArr = np.array([z[0] for z in pieces], dtype=float)
        hi: FArr = np.array([z[1] for z in pieces], dtype=float)
        lv: FArr = np.array([z[2] * z[2] for z in pieces], dtype=float)
        self.lo, self.hi, self.lv = lo, hi, lv
        self.A, self.B, self.vm2, self.length = A, B, vm2, length
        flats = np.concatenate([[vm2], lv])
        cands = [np.array([0.0, length]), lo, hi]
        for c in flats:
            cands.append(hi + (c - lv) / (2.0 * A))
            cands.append(lo - (c - lv) / (2.0 * B))
        cands.append(((lv[None, :] + 2.0 * B * lo[None, :]) - (lv[:, None] - 2.0 * A * hi[:, None])).ravel() / (2.0 * (A + B)))
        p = np.concatenate(cands)
        p = np.unique(np.clip(p[np.isfinite(p)], 0.0, length))
        keep = np.concatenate([[True], np.diff(p) > 1e-12 * max(1.0, length)])
        p = p[keep]
        p[-1] = length
        x = self.value(p)
        # drop interior points where the slope does not change (fewer phases)
        if p.size > 2:
            s = np.diff(x) / np.diff(p)
            bend = np.abs(np.diff(s)) > 1e-9 * (A + B)
            p = np.concatenate([[p[0]], p[1:-1][bend], [p[-1]]])
            x = np.concatenate([[x[0]], x[1:-1][bend], [x[-1]]])
        self.gp: FArr = p
        self.inner: FArr = p[1:-1].copy()
        self.gx: FArr = x
        self.gv: FArr = np.sqrt(x)
        self.slope: FArr = np.diff(x) / np.diff(p)
        slope = self.slope / 2.0
        choices = np.array([A, 0.0, -B])
        self.acc: FArr = choices[np.argmin(np.abs(slope[:, None] - choices[None, :]), axis=1)]
        seg_t = 2.0 * np.diff(p) / (self.gv[:-1] + self.gv[1:])
        self.cum: FArr = np.concatenate([[0.0], np.cumsum(seg_t)])
        self.m = self.acc.size
        # G - 2A p never rises and G + 2B p never falls (up to round-off, removed here)
        self.rise: FArr = np.minimum.accumulate(x - 2.0 * A * p)
        self.neg_rise: FArr = -self.rise
        self.fall: FArr = np.maximum.accumulate(x + 2.0 * B * p)

    def value(self, p: FArr) -> FArr:
        """G at p, from its definition (the min over the cones and v_max^2)."""
        if self.lv.size == 0:
            return np.full(np.shape(p), self.vm2)
        pp = np.asarray(p, dtype=float)[..., None]
        cone = self.lv + np.maximum(
            0.0, np.maximum(2.0 * self.B * (self.lo - pp), 2.0 * self.A * (pp - self.hi))
        )
        out: FArr = np.minimum(self.vm2, cone.min(axis=-1))
        return out

    def _seg(self, p: FArr) -> IArr:
        # searching the interior breakpoints gives the piece directly, in [0, M - 1]
        out: IArr = self.inner.searchsorted(p, side="right")
        return out

    def x_at(self, p: FArr) -> FArr:
        j = self._seg(p)
        out: FArr = self.gx[j] + self.slope[j] * (p - self.gp[j])
        return out

    def t_at(self, p: FArr) -> FArr:
        """Time along G from 0 to p."""
        return self.xt(p)[1]

    def xt(self, p: FArr) -> tuple[FArr, FArr]:
        """G(p) and the time along G from 0 to p, with one search."""
        j = self._seg(p)
        dp = p - self.gp[j]
        x = self.gx[j] + self.slope[j] * dp
        t: FArr = self.cum[j] + 2.0 * dp / (self.gv[j] + np.sqrt(x))
        return x, t

    def durations(self, pa: FArr, pb: FArr) -> FArr:
        """Time spent on each piece of G while following it from pa to pb (n x M;
        zero outside [pa, pb], and everywhere when pb <= pa)."""
        a = np.maximum(self.gp[None, :-1], pa[:, None])
        b = np.minimum(self.gp[None, 1:], pb[:, None])
        on = b > a
        a = np.where(on, a, self.gp[None, :-1])
        b = np.where(on, b, self.gp[None, :-1])
        xa, xb = self.x_at(a), self.x_at(b)
        d = 2.0 * (b - a) / (np.sqrt(xa) + np.sqrt(xb))
        return np.where(on, d, 0.0)

    # -- crossings ----------------------------------------------------------

    def rise_cross(self, h: FArr, p_c: FArr, p_from: FArr) -> FArr:
        """First p >= p_from where the line x = h + 2A (p - p_c) meets G
        (inf when it stays below G up to the path's end).

        Written x = H + 2A p, the line is above G at breakpoint k when H >=
        gx_k - 2A gp_k, and that sequence never increases (G rises no faster
        than 2A): the first such k is one binary search.
        """
        A = self.A
        H = h - 2.0 * A * p_c
        d_from = H + 2.0 * A * p_from - self.x_at(p_from)
        k = np.maximum(self.neg_rise.searchsorted(-H, side="left"), self.gp.searchsorted(p_from, side="right"))
        found = k <= self.m
        k = np.minimum(k, self.m)
        km = np.maximum(k - 1, 0)
        s = np.maximum(self.gp[km], p_from)
        ds = np.where(self.gp[km] >= p_from, H - self.rise[km], d_from)
        dk = H - self.rise[k]
        cross = s + (-ds) * (self.gp[k] - s) / (dk - ds)
        cross = _clip(np.where(np.isfinite(cross), cross, self.gp[k]), s, self.gp[k])
        out = np.where(found, cross, np.inf)
        return np.where(d_from >= 0.0, p_from, out)

    def fall_cross(self, x1: FArr, p1: FArr, p_to: FArr) -> FArr:
        """The point p_r in [p_to, p1] where the ramp x = x1 + 2B (p1 - p) passes
        below G going forward (min(G, ramp) is G before it, the ramp after);
        p1 when the ramp is not below G at p1, p_to when it is below G there.

        The ramp is above G at breakpoint k when x1 + 2B p1 >= gx_k + 2B gp_k,
        a sequence that never decreases: the last such k is one binary search.
        """
        B = self.B
        r = x1 + 2.0 * B * p1
        e1 = x1 - self.x_at(p1)
        e_to = r - 2.0 * B * p_to - self.x_at(p_to)
        k_last = self.fall.searchsorted(r, side="right") - 1
        k_max = self.gp.searchsorted(p1, side="left") - 1  # last breakpoint before p1
        k = np.minimum(k_last, k_max)
        k = np.maximum(k, 0)
        inside = self.gp[k] > p_to
        a = np.where(inside, self.gp[k], p_to)
        ea = np.where(inside, r - self.fall[k], e_to)
        kn = np.minimum(k + 1, self.m)
        nxt = np.where(inside, kn, np.minimum(self.gp.searchsorted(p_to, side="right"), self.m))
        b = np.minimum(self.gp[nxt], p1)
        eb = np.where(self.gp[nxt] < p1, r - self.fall[nxt], e1)
        cross = a + ea * (b - a) / (ea - eb)
        cross = _clip(np.where(np.isfinite(cross), cross, a), a, b)
        out = np.where(e1 >= 0.0, p1, cross)
        return np.where((e1 < 0.0) & (e_to < 0.0), p_to, out)


# --------------------------------------------------------------------------
# one-parameter families: time alpha + beta u + gamma u^2 + delta sqrt(eps u^2 + zeta)


class _Coef(NamedTuple):
    alpha: FArr
    beta: FArr
    gamma: FArr
    delta: FArr
    eps: FArr
    zeta: FArr


def _time(c: _Coef, u: FArr) -> FArr:
    return c.alpha + c.beta * u + c.gamma * u * u + c.delta * np.sqrt(np.maximum(c.eps * u * u + c.zeta, 0.0))


def _solve(c: _Coef, T: FArr, u_lo: FArr, u_hi: FArr) -> FArr:
    """The u in [u_lo, u_hi] with time T (the time is monotone on the bracket)."""
    k = T - c.alpha
    sq = c.delta != 0.0
    qa = np.where(sq, c.delta * c.delta * c.eps - c.beta * c.beta, c.gamma)
    qb = np.where(sq, 2.0 * k * c.beta, c.beta)
    qc = np.where(sq, c.delta * c.delta * c.zeta - k * k, -k)
    disc = np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
    q = -0.5 * (qb + np.where(qb >= 0.0, disc, -disc))
    r1 = q / qa
    r2 = qc / q
    lin = np.abs(qa) <= 1e-14 * (np.abs(qb) + np.abs(qc) / np.maximum(np.abs(u_hi), 1e-300))
    r1 = np.where(lin, -qc / qb, r1)
    r2 = np.where(lin, r1, r2)

    def score(r: FArr) -> FArr:
        bad = ~np.isfinite(r) | (sq & (k - c.beta * r < -1e-9 * (np.abs(k) + 1.0)))
        gap = np.maximum(u_lo - r, 0.0) + np.maximum(r - u_hi, 0.0)
        return np.where(bad, np.inf, gap)

    s1, s2 = score(r1), score(r2)
    u = np.where(s1 <= s2, r1, r2)
    u = np.where(np.isfinite(np.minimum(s1, s2)), u, 0.5 * (u_lo + u_hi))
    u = _clip(u, u_lo, u_hi)
    # one Newton step on the true (unsquared) time
    rt = np.sqrt(np.maximum(c.eps * u * u + c.zeta, 1e-300))
    f = _time(c, u) - T
    df = c.beta + 2.0 * c.gamma * u + c.delta * c.eps * u / rt
    step = np.where(np.abs(df) > 0.0, f / df, 0.0)
    u2 = _clip(u - step, u_lo, u_hi)
    better = np.abs(_time(c, u2) - T) <= np.abs(f)
    return np.where(better & np.isfinite(u2), u2, u)


def _meet(p0: float, x0: float, p1: float, x1: float, A: float, B: float) -> float:
    """Where braking from (p0, x0), x = x0 - 2B (p - p0), meets accelerating into
    (p1, x1), x = x1 - 2A (p1 - p): the kink of the lowest curve between them."""
    return (x0 - x1 + 2.0 * B * p0 + 2.0 * A * p1) / (2.0 * (A + B))


# --------------------------------------------------------------------------
# the extreme curves of a propagation


class Limited:
    """The phase-plane profiles of one plan_motion call with speed limits."""

    def __init__(self, dyn: Dyn, pieces: Sequence[tuple[float, float, float]], length: float) -> None:
        self.dyn = dyn
        self.G = Ceiling(pieces, length, dyn)
        A, B, M = dyn.A, dyn.B, self.G.m
        self.M = M
        # accelerations of the phases of each profile kind (see extremes, goal)
        self.acc_slowest = np.concatenate([[A], self.G.acc, [-B, 0.0]])
        self.acc_fastest = np.concatenate([[-B, 0.0, A], self.G.acc])
        self.acc_goal = np.concatenate([[A], self.G.acc, [-B]])

    def v_cap(self, p: float) -> float:
        """The highest speed any feasible motion can have at p."""
        return float(math.sqrt(self.G.x_at(np.array([p]))[0]))

    @_quiet
    def time_to_goal_bound(self, p: FArr) -> FArr:
        """A lower bound on the time from p to the path's end (along G)."""
        return self.G.t_at(np.full_like(p, self.G.length)) - self.G.t_at(p)

    # -- highest curve between two states ------------------------------------

    def highest(self, p0: FArr, x0: FArr, p1: FArr, x1: FArr) -> tuple[FArr, FArr, FArr, FArr]:
        """min(L0, G, R) from (p0, x0) to (p1, x1): returns the time, the end of the
        start line pm, the start of the end ramp pr (pm == pr at an apex without
        G), and the curve's value there."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        pm = G.rise_cross(x0, p0, p0)
        pr = G.fall_cross(x1, p1, p0)
        tri = ~(pm <= pr)
        apex = (x1 + 2.0 * B * p1 - x0 + 2.0 * A * p0) / (2.0 * (A + B))
        apex = _clip(apex, p0, p1)
        pm = np.where(tri, apex, np.minimum(pm, p1))
        pr = np.where(tri, apex, pr)
        gm, tm = G.xt(pm)
        gr, tr = G.xt(pr)
        xm = np.where(tri, x0 + 2.0 * A * (apex - p0), gm)
        xr = np.where(tri, xm, gr)
        v0, v1, vm, vr = np.sqrt(x0), np.sqrt(x1), np.sqrt(np.maximum(xm, 0.0)), np.sqrt(np.maximum(xr, 0.0))
        t = _phase_time(pm - p0, v0, vm) + (tr - tm) + _phase_time(p1 - pr, vr, v1)
        return t, pm, pr, xm

    def free_time(self, p_c: FArr, u: FArr, p1: FArr, t1: FArr | None = None) -> FArr:
        """Time of min(L(u), G) from p_c (speed u) to p1, end speed free (t1: the
        time along G to p1, when known)."""
        G, A = self.G, self.dyn.A
        x0 = u * u
        pm = G.rise_cross(x0, p_c, p_c)
        cross = pm < p1
        pmc = np.minimum(pm, p1)
        gm, tm = G.xt(pmc)
        if t1 is None:
            t1 = G.t_at(p1)
        vm = np.sqrt(np.where(cross, gm, x0 + 2.0 * A * (pmc - p_c)))
        out: FArr = _phase_time(pmc - p_c, u, vm) + np.where(cross, t1 - tm, 0.0)
        return out

    # -- the VIP -------------------------------------------------------------

    def free_end(self, p_c: float) -> float:
        """The end of the stretch from p_c on where G = v_max^2 (p_c itself when G < v_max^2 there)."""
        G = self.G
        j = int(G._seg(np.array([p_c]))[0])
        if not (G.gx[j] >= G.vm2 and G.gx[j + 1] >= G.vm2):
            return p_c
        low = np.nonzero((G.gx < G.vm2) & (G.gp > p_c))[0]
        return float(G.gp[low[0] - 1]) if low.size else G.length

    def extremes(self, k_lo: FArr, k_hi: FArr, p_c: float, dT: FArr, dP: FArr) -> Extremes:
        """VIP from (t_c, p_c) with start speeds [k_lo, k_hi] to the points
        (t_c + dT, p_c + dP) (one problem per element)."""
        # where G = v_max^2 over a whole piece the limits play no part, and the
        # closed-form four-phase extremes are exact (and several times cheaper):
        # their cruise at v_max becomes the phase of that flat piece of G
        free = dP <= self.free_end(p_c) - p_c
        if free.all():
            return self._plain(k_lo, k_hi, p_c, dT, dP)
        # masked-out elements (unreachable, degenerate brackets) divide by zero on the way
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if not free.any():
                return self._extremes(k_lo, k_hi, p_c, dT, dP)
            a = self._plain(k_lo[free], k_hi[free], p_c, dT[free], dP[free])
            b = self._extremes(k_lo[~free], k_hi[~free], p_c, dT[~free], dP[~free])
        n, K = dT.size, self.M + 3

        def put(x: Extreme, y: Extreme) -> Extreme:
            start, end, dur = np.empty(n), np.empty(n), np.empty((n, K))
            start[free], start[~free] = x.start, y.start
            end[free], end[~free] = x.end, y.end
            dur[free], dur[~free] = x.durations, y.durations
            return Extreme(start, dur, end)

        ok = np.empty(n, dtype=bool)
        ok[free], ok[~free] = a.ok, b.ok
        return Extremes(ok, put(a.slowest, b.slowest), put(a.fastest, b.fastest))

    def _plain(self, k_lo: FArr, k_hi: FArr, p_c: float, dT: FArr, dP: FArr) -> Extremes:
        """The no-limit extremes, in this class's phase layout."""
        e = plain_extremes(self.dyn, k_lo, k_hi, dT, dP)
        j = 1 + int(self.G._seg(np.array([p_c]))[0])  # the flat piece's column
        n, M = dT.size, self.M
        ds = np.zeros((n, M + 3))
        ds[:, 0] = e.slowest.durations[:, 0]
        ds[:, j] = e.slowest.durations[:, 1]
        ds[:, M + 1] = e.slowest.durations[:, 2]
        ds[:, M + 2] = e.slowest.durations[:, 3]
        df = np.zeros((n, M + 3))
        df[:, 0:3] = e.fastest.durations[:, 0:3]
        df[:, 2 + j] = e.fastest.durations[:, 3]
        return Extremes(e.ok, Extreme(e.slowest.start, ds, e.slowest.end), Extreme(e.fastest.start, df, e.fastest.end))

    def _extremes(self, k_lo: FArr, k_hi: FArr, p_c: float, dT: FArr, dP: FArr) -> Extremes:
        G, A, B = self.G, self.dyn.A, self.dyn.B
        n = dT.size
        pc = np.full(n, p_c)
        D = np.maximum(dP, 0.0)
        p1 = pc + D
        T = dT
        vcap = math.sqrt(float(G.x_at(np.array([p_c]))[0]))
        ok = (dT > TIME_TOL) & (dP >= -POS_TOL) & (D <= self.dyn.vmax * dT + POS_TOL)
        # highest start speed that does not overshoot p1 by t1 (braking, then rest)
        half_b = 0.5 * B * T * T
        w_hi = np.minimum(np.where(D <= half_b, np.sqrt(2.0 * B * D), (D + half_b) / T), vcap)
        # the lowest admissible start speed matters only where the fastest motion
        # from k_lo itself arrives late; elsewhere it is at most k_lo
        late = self.free_time(pc, np.minimum(k_lo, vcap), p1) > T
        w_lo = np.zeros(n)
        if late.any():
            li = np.nonzero(late)[0]
            w_lo[li] = self._lowest_start(pc[li], D[li], p1[li], T[li], vcap)
        wL = np.minimum(w_hi, np.minimum(k_hi, vcap))
        wU = np.maximum(w_lo, k_lo)
        ok &= np.isfinite(w_lo) & (wU <= wL + POS_TOL)
        wU = np.minimum(wU, wL)
        K = self.M + 3
        slow = Extreme(np.zeros(n), np.zeros((n, K)), np.full(n, np.nan))
        fast = Extreme(np.zeros(n), np.zeros((n, K)), np.full(n, np.nan))
        idx = np.nonzero(ok)[0]
        if idx.size:  # the profiles only where the corner is reachable at all
            for out, part in (
                (slow, self._slowest(pc[idx], p1[idx], D[idx], T[idx], wL[idx])),
                (fast, self._fastest(pc[idx], p1[idx], D[idx], T[idx], wU[idx])),
            ):
                out.start[idx], out.durations[idx], out.end[idx] = part.start, part.durations, part.end
        okk = ok & np.isfinite(slow.end) & np.isfinite(fast.end)
        return Extremes(okk, slow, fast)

    def _lowest_start(self, pc: FArr, D: FArr, p1: FArr, T: FArr, vcap: float) -> FArr:
        """Lowest start speed whose fastest motion (min(L0, G), free end) reaches
        p1 within T (inf: none does, not even from the cap)."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        n = pc.size
        t_cap = self.free_time(pc, np.full(n, vcap), p1)
        t_zero = self.free_time(pc, np.zeros(n), p1)
        if not ((t_zero > T) & (t_cap <= T + TIME_TOL)).any():  # from rest, or not at all
            return np.where(t_zero <= T, 0.0, np.where(t_cap <= T + TIME_TOL, 0.0, np.inf))
        # candidates: the line through each breakpoint inside (pc, p1), and through (p1, G(p1))
        P = _with_last(G.gp, p1)
        inside = (P > pc[:, None]) & (P <= p1[:, None])
        xP = G.x_at(np.minimum(P, p1[:, None]))
        u2 = xP - 2.0 * A * (P - pc[:, None])
        valid = inside & (u2 >= 0.0) & (u2 <= vcap * vcap)
        uP = np.sqrt(np.maximum(u2, 0.0))
        tP = 2.0 * (P - pc[:, None]) / (uP + np.sqrt(xP)) + (G.t_at(p1)[:, None] - G.t_at(np.minimum(P, p1[:, None])))
        # bracket: the smallest candidate u whose time is <= T
        tP = np.where(valid, tP, np.inf)
        uP = np.where(valid, uP, np.inf)
        good = tP <= T[:, None]
        u_right = np.where(good, uP, np.inf).min(axis=1)  # smallest u fast enough
        # the largest u slower than T, below u_right
        slow_c = valid & ~good & (uP < u_right[:, None])
        u_left = np.where(slow_c, uP, -np.inf).max(axis=1)
        u_right = np.where(np.isfinite(u_right), u_right, vcap)
        u_left = np.where(np.isfinite(u_left), u_left, 0.0)
        # no breakpoint is crossed inside the bracket: its middle tells on which
        # piece of G the line meets it (or that it does not before p1)
        u_mid = 0.5 * (u_left + u_right)
        pm_mid = G.rise_cross(u_mid * u_mid, pc, pc)
        no_cross = ~(pm_mid < p1)
        j = G._seg(np.where(no_cross, pc, pm_mid))
        e = np.minimum(G.gp[j + 1], p1)
        xe = G.x_at(e)
        ve = np.sqrt(xe)
        C = G.t_at(p1) - G.t_at(e)
        acc = G.acc[j]
        one = np.ones(n)
        zero = np.zeros(n)
        # flat: T = (u - vl)^2 / (2 A vl) + (e - pc) / vl + C
        c_flat = _Coef(ve / (2.0 * A) + (e - pc) / ve + C, -one / A, one / (2.0 * A * ve), zero, zero, zero)
        # down ramp through (e, xe): Q = xe + 2B (e - pc)
        Q = xe + 2.0 * B * (e - pc)
        c_down = _Coef(-ve / B + C, -one / A, zero, one * (1.0 / A + 1.0 / B), one * B / (A + B), A * Q / (A + B))
        # no crossing: T = (sqrt(u^2 + 2AD) - u) / A
        c_none = _Coef(zero, -one / A, zero, one / A, one, 2.0 * A * D)
        flat = acc == 0.0
        c = _Coef(*(np.where(no_cross, cn, np.where(flat, cf, cd)) for cn, cf, cd in zip(c_none, c_flat, c_down)))
        u = _solve(c, T, u_left, u_right)
        u = np.where(t_zero <= T, 0.0, u)
        return np.where(t_cap <= T + TIME_TOL, u, np.inf)

    def _slowest(self, pc: FArr, p1: FArr, D: FArr, T: FArr, wL: FArr) -> Extreme:
        """Highest motion from wL: min(L0, G, R(u)) with time T (u = 0 and a wait
        at p1 when even stopping there arrives early)."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        n = pc.size
        x0 = wL * wL
        pm0 = np.minimum(G.rise_cross(x0, pc, pc), p1)
        t_stop, _, _, _ = self.highest(pc, x0, p1, np.zeros(n))
        t_free = self.free_time(pc, wL, p1)
        v_top = np.sqrt(np.minimum(x0 + 2.0 * A * D, G.x_at(p1)))
        rest = t_stop <= T
        if not (~rest & (t_free < T)).any():  # every row stops and waits, or cannot brake at all
            return self._slowest_profile(pc, p1, T, wL, np.where(rest, 0.0, v_top), rest)
        # candidates: R through each breakpoint in (pm0, p1), and through (pm0, G(pm0))
        P = _with_last(G.gp, pm0)
        inside = (P >= pm0[:, None]) & (P < p1[:, None])
        Pc = _clip(P, pc[:, None], p1[:, None])
        xP = G.x_at(Pc)
        u2 = xP - 2.0 * B * (p1[:, None] - P)
        valid = inside & (u2 >= 0.0)
        uP = np.sqrt(np.maximum(u2, 0.0))
        t_before = 2.0 * (pm0 - pc) / (wL + np.sqrt(G.x_at(pm0)))
        t_before = np.where(pm0 > pc, t_before, 0.0)
        tP = t_before[:, None] + (G.t_at(Pc) - G.t_at(pm0)[:, None]) \
            + 2.0 * (p1[:, None] - P) / (np.sqrt(xP) + uP)
        tP = np.where(valid, tP, -np.inf)
        uP = np.where(valid, uP, -np.inf)
        # bracket: the largest candidate u still too slow (time >= T) ...
        slow_c = tP >= T[:, None]
        u_floor = np.sqrt(np.maximum(x0 - 2.0 * B * D, 0.0))  # plain braking from wL
        u_left = np.maximum(np.where(slow_c, uP, -np.inf).max(axis=1), u_floor)
        fast_c = valid & ~slow_c & (uP > u_left[:, None])
        u_right = np.where(fast_c, uP, np.inf).min(axis=1)
        u_right = np.where(np.isfinite(u_right), u_right, v_top)
        # no breakpoint inside the bracket: its middle tells whether R meets L0
        # before G (the triangle) or on which piece of G it meets G
        u_mid = 0.5 * (u_left + u_right)
        pr_mid = G.fall_cross(u_mid * u_mid, p1, pm0)
        tri = (u_mid**2 + 2.0 * B * (p1 - pm0) < G.x_at(pm0)) | (pm0 >= p1)
        j = G._seg(np.maximum(pr_mid, pm0))
        s = np.where(tri, pc, np.minimum(np.maximum(pm0, G.gp[j]), p1))
        xs = np.where(tri, x0, G.x_at(s))
        vs = np.sqrt(xs)
        Cp = np.where(tri, 0.0, t_before + G.t_at(s) - G.t_at(pm0))
        one, zero = np.ones(n), np.zeros(n)
        # flat at l = xs: T = C' + (p1 - s)/vl + (u - vl)^2 / (2 B vl)
        c_flat = _Coef(Cp + (p1 - s) / vs + vs / (2.0 * B), -one / B, one / (2.0 * B * vs), zero, zero, zero)
        # up ramp (or L0 itself, the triangle) through (s, xs): Q' = xs + 2A (p1 - s)
        Qp = xs + 2.0 * A * (p1 - s)
        c_up = _Coef(Cp - vs / A, -one / B, zero, one * (1.0 / A + 1.0 / B), one * A / (A + B), B * Qp / (A + B))
        flat = (G.acc[j] == 0.0) & ~tri
        c = _Coef(*(np.where(flat, cf, cu) for cf, cu in zip(c_flat, c_up)))
        u = _solve(c, T, u_left, u_right)
        u = np.where(rest, 0.0, u)
        u = np.where(t_free >= T, v_top, u)
        return self._slowest_profile(pc, p1, T, wL, u, rest)

    def _slowest_profile(self, pc: FArr, p1: FArr, T: FArr, wL: FArr, u: FArr, rest: BArr) -> Extreme:
        """L0 from wL to pm, G to pr, the ramp down to u at p1, then the wait."""
        G = self.G
        x0 = wL * wL
        _, pm, pr, xm = self.highest(pc, x0, p1, u * u)
        vm = np.sqrt(np.maximum(xm, 0.0))
        xr = np.where(pm == pr, xm, G.x_at(pr))
        vr = np.sqrt(np.maximum(xr, 0.0))
        d_up = _phase_time(pm - pc, wL, vm)
        d_down = _phase_time(p1 - pr, vr, u)
        dG = G.durations(pm, pr)
        used = d_up + dG.sum(axis=1) + d_down
        wait = np.where(rest, np.maximum(T - used, 0.0), 0.0)
        dur = np.concatenate([d_up[:, None], dG, d_down[:, None], wait[:, None]], axis=1)
        return Extreme(wL, dur, u)

    def _fastest(self, pc: FArr, p1: FArr, D: FArr, T: FArr, wU: FArr) -> Extreme:
        """Lowest motion from wU: brake to u, then min(line, G) to p1 in time T; or
        brake to rest, wait, and leave on min(2A (p - q), G) when a stop fits."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        n = pc.size
        one, zero = np.ones(n), np.zeros(n)
        q_s = pc + wU * wU / (2.0 * B)
        can_stop = q_s <= p1
        qs = np.minimum(q_s, p1)
        t_go = self.free_time(qs, zero, p1)
        t_stop = wU / B + t_go
        stop = can_stop & (t_stop <= T)
        if stop.all():
            return self._fastest_profile(pc, p1, T, wU, zero, stop, qs)
        u_min = np.sqrt(np.maximum(wU * wU - 2.0 * B * D, 0.0))

        # the line after braking to u: x = h(u) + 2A (p - pc), h = u^2 (A+B)/B - (A/B) wU^2
        def u_of_h(h: FArr) -> FArr:
            return np.sqrt(np.maximum((h + (A / B) * wU[..., None] ** 2 if h.ndim == 2 else h + (A / B) * wU**2)
                                      * B / (A + B), 0.0))

        P = _with_last(G.gp, p1)
        inside = (P > pc[:, None]) & (P <= p1[:, None])
        Pc = np.minimum(P, p1[:, None])
        xP = G.x_at(Pc)
        hP = xP - 2.0 * A * (Pc - pc[:, None])
        uP = u_of_h(hP)
        qP = pc[:, None] + (wU[:, None] ** 2 - uP * uP) / (2.0 * B)
        # a line through (P, G(P)) that would need u^2 < 0 belongs to no member of
        # the family (u_of_h clips it to 0, whose line lies higher): not a candidate
        real = hP + (A / B) * wU[:, None] ** 2 >= 0.0
        valid = inside & real & (uP >= u_min[:, None]) & (uP <= wU[:, None]) & (qP <= Pc)
        tP = (wU[:, None] - uP) / B + 2.0 * (Pc - qP) / (uP + np.sqrt(xP)) + (G.t_at(p1)[:, None] - G.t_at(Pc))
        tP = np.where(valid, tP, np.inf)
        uP = np.where(valid, uP, np.inf)
        good = tP <= T[:, None]
        u_right = np.where(good, uP, np.inf).min(axis=1)
        slow_c = valid & ~good & (uP < u_right[:, None])
        u_left = np.where(slow_c, uP, -np.inf).max(axis=1)
        u_right = np.where(np.isfinite(u_right), u_right, wU)
        u_left = np.where(np.isfinite(u_left), u_left, np.where(can_stop, 0.0, u_min))
        u_mid = 0.5 * (u_left + u_right)
        h_mid = u_mid**2 * (A + B) / B - (A / B) * wU**2
        q_mid = pc + (wU**2 - u_mid**2) / (2.0 * B)
        pm_mid = G.rise_cross(h_mid, pc, np.minimum(q_mid, p1))
        no_cross = ~(pm_mid < p1)
        j = G._seg(np.where(no_cross, pc, pm_mid))
        e = np.where(no_cross, p1, np.minimum(G.gp[j + 1], p1))
        xe = G.x_at(e)
        ve = np.sqrt(xe)
        C = G.t_at(p1) - G.t_at(e)
        k = A / B
        c_none = _Coef(wU / B, -one * (1.0 / A + 1.0 / B), zero, one / A, one * (A + B) / B, -k * wU**2 + 2.0 * A * D)
        c_flat = _Coef(wU / B + ve / A + (e - pc) / ve - xe / (2.0 * A * ve) - wU**2 / (2.0 * B * ve) + C,
                       -one * (1.0 / A + 1.0 / B), one * (A + B) / (2.0 * A * B * ve), zero, zero, zero)
        Q = xe + 2.0 * B * (e - pc)
        c_down = _Coef(wU / B - ve / B + C, -one * (1.0 / A + 1.0 / B), zero, one * (1.0 / A + 1.0 / B), one,
                       A * (Q - wU**2) / (A + B))
        flat = G.acc[j] == 0.0
        c = _Coef(*(np.where(no_cross, cn, np.where(flat, cf, cd)) for cn, cf, cd in zip(c_none, c_flat, c_down)))
        u = _solve(c, T, u_left, u_right)
        u = np.where(stop, 0.0, u)
        return self._fastest_profile(pc, p1, T, wU, u, stop, qs)

    def _fastest_profile(self, pc: FArr, p1: FArr, T: FArr, wU: FArr, u: FArr, stop: BArr, qs: FArr) -> Extreme:
        """Brake from wU to u (to rest at qs and wait, when stop), then min(line, G) to p1."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        q = np.where(stop, qs, pc + (wU**2 - u * u) / (2.0 * B))
        q = np.minimum(q, p1)
        h = u * u - 2.0 * A * (q - pc)
        pm = np.minimum(G.rise_cross(h, pc, q), p1)
        xm = np.minimum(h + 2.0 * A * (pm - pc), G.x_at(pm))
        vm = np.sqrt(np.maximum(xm, 0.0))
        d_line = _phase_time(pm - q, u, vm)
        d_brake = np.maximum(wU - u, 0.0) / B
        dG = G.durations(pm, p1)
        wait = np.where(stop, np.maximum(T - d_brake - d_line - dG.sum(axis=1), 0.0), 0.0)
        v_end = np.where(pm < p1, np.sqrt(G.x_at(p1)), vm)
        dur = np.concatenate([d_brake[:, None], wait[:, None], d_line[:, None], dG], axis=1)
        return Extreme(wU, dur, v_end)

    # -- to the goal ---------------------------------------------------------

    @_quiet
    def goal(self, p_c: float, k_lo: FArr, k_hi: FArr, g_lo: float, g_hi: float, length: float
             ) -> tuple[BArr, FArr, FArr, FArr]:
        """Fastest motion from p_c with a start speed in [k_lo, k_hi] to the path's
        end with an end speed in [g_lo, g_hi], per element: (ok, start speed,
        phase durations (n x M+2, accelerations acc_goal), end speed)."""
        G, A, B = self.G, self.dyn.A, self.dyn.B
        n = k_lo.size
        pc = np.full(n, p_c)
        p1 = np.full(n, length)
        D = length - p_c
        cap = min(float(G.x_at(np.array([p_c]))[0]), g_hi * g_hi + 2.0 * B * D)
        w = np.minimum(k_hi, math.sqrt(cap))
        ok = w >= k_lo - POS_TOL
        w = np.maximum(w, k_lo)
        x0 = w * w
        f_end = np.minimum(x0 + 2.0 * A * D, float(G.x_at(np.array([length]))[0]))
        ok &= np.sqrt(f_end) >= g_lo - POS_TOL
        x1 = np.minimum(f_end, g_hi * g_hi)
        v1 = np.sqrt(x1)
        if D <= 0.0:
            return ok, w, np.zeros((n, self.M + 2)), w
        _, pm, pr, xm = self.highest(pc, x0, p1, x1)
        vm = np.sqrt(np.maximum(xm, 0.0))
        xr = np.where(pm == pr, xm, G.x_at(pr))
        vr = np.sqrt(np.maximum(xr, 0.0))
        d_up = _phase_time(pm - pc, w, vm)
        d_down = _phase_time(p1 - pr, vr, v1)
        dG = G.durations(pm, pr)
        return ok, w, np.concatenate([d_up[:, None], dG, d_down[:, None]], axis=1), v1

    # -- rebuild: one piece with given end speeds and duration ----------------

    @_quiet
    def piece(self, p0: float, v0: float, p1: float, w: float, T: float) -> tuple[list[float], list[float]] | None:
        """A feasible motion from (p0, v0) to (p1, w) lasting T: accelerations and
        durations; None when (v0, w) cannot be joined in time T."""
        A, B = self.dyn.A, self.dyn.B
        D = p1 - p0
        # from rest to rest over a few ulps (rounding): a wait, where both extreme
        # curves would be 0 and the phases 2 dp / 0 = inf
        if D <= 0.0 or (v0 == 0.0 and w == 0.0 and D <= 8.0 * math.ulp(p1)):
            return ([0.0], [T]) if v0 <= POS_TOL and w <= POS_TOL else None
        t_hi, pm, pr, xm = self.highest(np.array([p0]), np.array([v0 * v0]), np.array([p1]), np.array([w * w]))
        # breakpoints of the highest curve
        hp = [p0, float(pm[0])]
        inner = self.G.gp[(self.G.gp > pm[0]) & (self.G.gp < pr[0])]
        hp += inner.tolist() + [float(pr[0]), p1]
        hx = [v0 * v0] + self.G.x_at(np.asarray(hp[1:-1])).tolist() + [w * w]
        if pm[0] == pr[0]:
            hx[1] = hx[-2] = float(xm[0])
        # lowest curve: max(brake from v0, accelerate into w, 0)
        lp = [p0, p0 + v0 * v0 / (2.0 * B), p1 - w * w / (2.0 * A), p1]
        meet = _meet(p0, v0 * v0, p1, w * w, A, B)
        touches = lp[1] <= lp[2]
        if not touches:
            lp = [p0, meet, p1]
        ps = np.unique(np.clip(np.concatenate([hp, lp]), p0, p1))
        hi_x = np.interp(ps, np.asarray(hp), np.asarray(hx))
        lo_x = np.maximum(np.maximum(v0 * v0 - 2.0 * B * (ps - p0), w * w - 2.0 * A * (p1 - ps)), 0.0)
        lo_x[0], lo_x[-1] = v0 * v0, w * w
        hi_x[0], hi_x[-1] = v0 * v0, w * w
        lo_x = np.minimum(lo_x, hi_x)
        dp = np.diff(ps)

        def times(lam: FArr) -> FArr:
            x = (1.0 - lam)[:, None] * lo_x[None, :] + lam[:, None] * hi_x[None, :]
            v = np.sqrt(np.maximum(x, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                seg = 2.0 * dp[None, :] / (v[:, :-1] + v[:, 1:])
            out: FArr = np.where(dp[None, :] > 0.0, seg, 0.0).sum(axis=1)
            return out

        t_lo = float(times(np.zeros(1))[0])
        if not t_lo >= 0.0:
            t_lo = math.inf
        if float(t_hi[0]) > T + TIME_TOL * max(1.0, T) * 1e3:
            return None
        wait = 0.0
        if T >= t_lo:
            if not touches and T > t_lo + 1e-9 * max(1.0, T):
                return None
            lam = 0.0
            wait = max(T - t_lo, 0.0) if touches else 0.0
        else:
            a, b = 0.0, 1.0
            for _ in range(10):
                grid = np.linspace(a, b, 65)
                tg = times(grid)
                k = int(np.searchsorted(-tg, -T))  # times decrease with lam
                k = min(max(k, 1), 64)
                a, b = float(grid[k - 1]), float(grid[k])
                if b - a <= 1e-16:
                    break
            lam = 0.5 * (a + b)
        x = (1.0 - lam) * lo_x + lam * hi_x
        v = np.sqrt(np.maximum(x, 0.0))
        accs: list[float] = []
        durs: list[float] = []
        stop_at = lp[1] if touches else None
        for i in range(dp.size):
            if stop_at is not None and wait > 0.0 and ps[i] >= stop_at - 1e-15 and wait >= 0.0:
                accs.append(0.0)
                durs.append(wait)
                wait = -1.0
            if dp[i] <= 0.0:
                continue
            d = 2.0 * dp[i] / (v[i] + v[i + 1])
            accs.append(float((x[i + 1] - x[i]) / (2.0 * dp[i])))
            durs.append(float(d))
        if wait > 0.0:
            accs.append(0.0)
            durs.append(wait)
        accs = [min(max(a, -B), A) for a in accs]
        return accs, durs

    @_quiet
    def curve_bounds(self, p0: float, v0: float, p1: float, w: float) -> tuple[float, float, bool]:
        """(T_min, T_max, joinable) for start speed v0 at p0 and end speed w at p1:
        joinable says whether any feasible curve connects them."""
        A, B = self.dyn.A, self.dyn.B
        D = p1 - p0
        x1 = w * w
        up = min(v0 * v0 + 2.0 * A * D, float(self.G.x_at(np.array([p1]))[0]))
        down = v0 * v0 - 2.0 * B * D
        if x1 > up * (1.0 + 1e-12) + 1e-18 or x1 < down - 1e-12 * (v0 * v0 + 1e-300):
            return math.inf, -math.inf, False
        t_min = float(self.highest(np.array([p0]), np.array([v0 * v0]), np.array([p1]), np.array([x1]))[0][0])
        if p0 + v0 * v0 / (2.0 * B) <= p1 - x1 / (2.0 * A):
            return t_min, math.inf, True
        meet = _meet(p0, v0 * v0, p1, x1, A, B)
        vm = math.sqrt(max(v0 * v0 - 2.0 * B * (meet - p0), 0.0))
        t_max = 2.0 * (meet - p0) / (v0 + vm) if meet > p0 else 0.0
        t_max += 2.0 * (p1 - meet) / (vm + w) if p1 > meet else 0.0
        return t_min, t_max, True
