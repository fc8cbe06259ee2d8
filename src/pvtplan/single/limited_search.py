"""The corner-by-corner search under speed limits (see :mod:`.limited` for the theory).

:class:`LimitedPlanner` is :class:`.planner.Planner` with three changes:
the propagation and the goal use the phase-plane profiles of
:class:`.limited.Limited`; a (corner, class) keeps a union of disjoint speed
intervals (one node each), merging only overlapping ones, because speeds
from different predecessors need not fill the gap between them; and the
rebuild walks one chain of pieces, building a piece for a speed inside an
interval from a start speed found by bisection and a lambda-combination of
the two extreme curves, instead of mixing two motions in time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import Limits
from ..tolerances import TIME_TOL
from .limited import Limited
from .planner import Entry, Planner
from .profiles import Dyn, Extremes, FArr, sides
from .rebuild import Motion, Prov

_Prov = tuple[int, float, tuple[float, ...], tuple[float, ...]]


@dataclass
class Part:
    """Speeds [lo, hi] reached by one propagation: both ends' pieces (the same
    predecessor; lo == hi when only one end was collision-free)."""

    lo: float
    hi: float
    prov_lo: Prov
    prov_hi: Prov


@dataclass
class LNode:
    """One disjoint interval [lo, hi] of a (corner, class), the union of its parts."""

    t: float
    p: float
    lo: float
    hi: float
    parts: list[Part] = field(default_factory=list)


class LimitedPlanner(Planner):
    """One plan_motion call with speed limits and at least one relevant box."""

    def __init__(
        self,
        dyn: Dyn,
        lim: Limits,
        length: float,
        vs: tuple[float, float],
        vg: tuple[float, float],
        t_start: float,
        horizon: float | None,
        bx: FArr,
        t_park: float,
        prof: Limited,
    ) -> None:
        self.prof = prof
        super().__init__(dyn, lim, length, vs, vg, t_start, horizon, bx, t_park)
        self.acc_slowest, self.acc_fastest = prof.acc_slowest, prof.acc_fastest
        self.acc_slowest_t = tuple(float(a) for a in self.acc_slowest)
        self.acc_fastest_t = tuple(float(a) for a in self.acc_fastest)
        self.acc_goal_t = tuple(float(a) for a in prof.acc_goal)
        # time along the ceiling to the goal: a tighter bound than v_max all the way
        self.lbv = np.maximum(self.ct + prof.time_to_goal_bound(self.cp), self.t_park)
        self.lentries: list[dict[bytes, list[int]]] = [{} for _ in range(self.ct.size)]
        self.lnodes: list[LNode] = []

    def _start_node(self) -> None:
        self.lnodes.append(LNode(self.t0, 0.0, self.vs[0], self.vs[1]))
        self.nodes = self.lnodes  # type: ignore[assignment]  # the base reads .lo and .hi only

    def _items(self, ci: int) -> list[Entry]:
        return [(key, nid) for key, ids in self.lentries[ci].items() for nid in ids]

    def _extremes(self, lo: FArr, hi: FArr, p_c: float, dT: FArr, dP: FArr) -> Extremes:
        return self.prof.extremes(lo, hi, p_c, dT, dP)

    def _profile(self, w: FArr, dur: FArr, acc: FArr) -> tuple[FArr, FArr, FArr]:
        """Without the phases no row uses (most pieces of G, for most propagations):
        sides() integrates phase by phase, and a phase of zero duration adds nothing."""
        used = dur.any(axis=0)
        return w, dur[:, used], acc[used]

    def _goal(self, t_c: float, p_c: float, items: list[Entry]) -> None:
        ids = [nid for _, nid in items]
        lo = np.array([self.lnodes[i].lo for i in ids])
        hi = np.array([self.lnodes[i].hi for i in ids])
        ok, w, dur, _ = self.prof.goal(p_c, lo, hi, self.vg[0], self.vg[1], self.L)
        t_arr = t_c + dur.sum(axis=1)
        cand = np.nonzero(ok & (t_arr >= self.t_park - TIME_TOL) & (t_arr <= self.best_t))[0]
        if cand.size == 0:
            return
        cand = cand[np.argsort(t_arr[cand], kind="stable")]
        ((hit, _),) = sides(
            t_c, p_c, t_arr[cand], np.full(cand.size, self.L), [self._profile(w[cand], dur[cand], self.prof.acc_goal)],
            self.bx,
        )
        free = np.nonzero(~hit.any(axis=1))[0]
        if free.size:
            k = int(cand[free[0]])
            if self.best is None or t_arr[k] < self.best_t - TIME_TOL:
                self.best_t = float(t_arr[k])
                self.best = (ids[k], float(w[k]), tuple(dur[k].tolist()))

    def _add_interval(self, j: int, key: bytes, lo: float, plo: Prov, hi: float, phi: Prov) -> None:
        """Add [lo, hi] to class ``key`` at corner j, merging it with the intervals it overlaps."""
        ids = self.lentries[j].setdefault(key, [])
        part = Part(lo, hi, plo, phi)
        # only real overlaps (or exact touching): a node's parts must cover it
        # without gaps, or the rebuild could meet a speed that no part reaches
        touching = [i for i in ids if self.lnodes[i].lo <= hi and lo <= self.lnodes[i].hi]
        if not touching:
            ids.append(len(self.lnodes))
            self.lnodes.append(LNode(float(self.ct[j]), float(self.cp[j]), lo, hi, [part]))
            return
        keep = self.lnodes[touching[0]]
        keep.parts.append(part)
        keep.lo, keep.hi = min(keep.lo, lo), max(keep.hi, hi)
        for i in touching[1:]:
            other = self.lnodes[i]
            keep.parts.extend(other.parts)
            keep.lo, keep.hi = min(keep.lo, other.lo), max(keep.hi, other.hi)
            ids.remove(i)

    # -- rebuild ----------------------------------------------------------------

    def _rebuild(self, nid: int, w: float, durs: tuple[float, ...]) -> Motion:
        chain: list[tuple[_Prov, int]] = []
        cur, speed = nid, w
        while self.lnodes[cur].parts:
            nd = self.lnodes[cur]
            part = min(nd.parts, key=lambda pt: max(pt.lo - speed, speed - pt.hi, 0.0))
            prov = self._piece_to(nd, part, speed)
            chain.append((prov, cur))
            cur, speed = prov[0], prov[1]
        t0 = self.t0
        motion = Motion.at_rest(0.0, speed)
        for prov, node_id in reversed(chain):
            pred, node = self.lnodes[prov[0]], self.lnodes[node_id]
            motion = motion.extend(pred.t - t0, pred.p, prov[1], prov[2], prov[3], end=(node.t - t0, node.p))
        nd = self.lnodes[nid]
        return motion.extend(nd.t - t0, nd.p, w, self.acc_goal_t, durs)

    def _piece_to(self, nd: LNode, part: Part, w: float) -> _Prov:
        """The piece that reaches node nd with speed w, from the predecessor of ``part``."""
        assert part.prov_lo is not None and part.prov_hi is not None  # parts never come from the start itself
        tol = 1e-12 * max(1.0, abs(w))
        if w <= part.lo + tol:
            return part.prov_lo
        if w >= part.hi - tol:
            return part.prov_hi
        pid = part.prov_lo[0]
        pred = self.lnodes[pid]
        T = nd.t - pred.t
        v0 = self._start_speed(pred.p, nd.p, T, w, part.prov_hi[1], part.prov_lo[1])
        built = self.prof.piece(pred.p, v0, nd.p, w, T)
        if built is None:
            raise RuntimeError(
                f"plan_motion: no piece from ({pred.t}, {pred.p}) at {v0} m/s to ({nd.t}, {nd.p}) at {w} m/s "
                "although the propagation reached it (please report this instance)"
            )
        accs, ds = built
        return (pid, v0, tuple(accs), tuple(ds))

    def _start_speed(self, p0: float, p1: float, T: float, w: float, a: float, b: float) -> float:
        """A start speed in [a, b] from which w is reachable at p1 in time T:
        T_min and T_max both fall as the start speed rises, so bisect (the two
        extremes' own start speeds first: one of them usually does)."""
        D = p1 - p0
        lo, hi = min(a, b), max(a, b)
        best, gap = lo, math.inf

        def miss(v0: float) -> tuple[float, bool]:
            """How far T lies outside [T_min, T_max] of v0, and whether v0 is too low."""
            t_min, t_max, joinable = self.prof.curve_bounds(p0, v0, p1, w)
            if not joinable:
                return math.inf, w * w > v0 * v0 + 2.0 * self.dyn.A * D
            return max(t_min - T, T - t_max, 0.0), t_min > T

        for k in range(100):
            v0 = a if k == 0 else b if k == 1 else 0.5 * (lo + hi)
            m, too_low = miss(v0)
            if m <= TIME_TOL * max(1.0, T):
                return v0
            if m < gap:
                best, gap = v0, m
            if k >= 2:
                if too_low:
                    lo = v0
                else:
                    hi = v0
                if hi - lo <= 1e-15 * max(1.0, hi):
                    break
        return best
