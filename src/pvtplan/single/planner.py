"""The corner-by-corner propagation of the single-robot planner.

:class:`Planner` visits the box corners in time order. A corner holds one
entry per homotopy class that reaches it (the class label is a bit per box:
set when the box is passed after, i.e. below), each with a node of
:mod:`.rebuild` (the interval of arrival speeds and their provenance).
Expanding a corner tries the goal from each entry, then propagates each
entry to every later corner in one vectorised pass: select the reachable
corners, propagate the two extremal profiles, classify them against the
boxes, record what they reach.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..model import Limits, Trajectory
from ..tolerances import POS_TOL, TIME_TOL
from .profiles import BArr, Dyn, Extreme, Extremes, FArr, extremes, goal_profile, phase_accelerations, sides
from .rebuild import Motion, Node, Prov, finish, rebuild, segments

log = logging.getLogger("pvtplan.single")

IArr = NDArray[np.intp]

#: (class label, node id) of one entry at a corner.
Entry = tuple[bytes, int]

#: Expand, at a corner, only the entries whose speed interval no other entry
#: there contains. What a motion can do after a corner depends on its state
#: there (time, position, speed) alone, never on the class it came by; so
#: every motion continuing from a contained interval's speeds continues just
#: as well from the containing entry's, and the classes grown from that entry
#: are searched as exactly as before (their labels carry its past instead).
#: The earliest arrival is the same (tests/test_single_pruning.py checks it
#: against the planner without pruning); re-planning each robot of a
#: 100-robot warehouse fleet against all the others takes 0.8 of the time
#: (benchmarks/bench_prune.py). OFF for now: the other paths it takes through
#: the speed-limited rebuild reach a rounding fault there (a braking phase of
#: a few 1e-13 m lasting 2% too long, then a wait at -2.4e-8 m/s; the risk
#: model refuses such a motion), on one call of a one-lane 50-robot fleet
#: (tests/data/backward_wait.json, tests/test_single_pruning.py). Turn it on
#: once the rebuild clamps its phases.
PRUNE_NESTED = False


@dataclass
class _Pieces:
    """The reachable (entry, later corner) problems of one expansion, one per
    element: the entry's index in the corner's list, the target corner, and
    the two extremal profiles from the entry's speeds to that corner."""

    entry: IArr
    target: IArr
    slowest: Extreme
    fastest: Extreme


@dataclass
class _Classes:
    """What the boxes make of each piece's two profiles: collision-free or
    not, the class each runs through, and whether both are free and in one
    class (then every speed between their end speeds is reached too)."""

    slowest_free: BArr
    fastest_free: BArr
    slowest_label: NDArray[np.uint8]
    fastest_label: NDArray[np.uint8]
    same_class: BArr


class Planner:
    """One plan_motion call with at least one relevant box (see :mod:`pvtplan.single`).

    bx: the relevant boxes, rows (t_lo, t_hi, p_lo, p_hi), clipped to t >= t_start
    (and to p <= length unless the robot stays at its goal); vs, vg: start and
    goal speed intervals; t_park: earliest admissible arrival (a robot that
    stays may not park inside a box), -inf when none.
    """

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
        t_park: float = -math.inf,
    ) -> None:
        self.dyn, self.lim, self.L, self.vs, self.vg = dyn, lim, length, vs, vg
        self.t0 = t_start
        self.bx = bx
        self.t_park = t_park
        self.best_t = math.inf if horizon is None else horizon + POS_TOL
        self.best: tuple[int, float, tuple[float, float, float]] | None = None
        self.nodes: list[Node] = []
        self.n_box = bx.shape[0]
        self.nbytes = (self.n_box + 7) // 8
        self.acc_slowest, self.acc_fastest = phase_accelerations(dyn)
        self.acc_slowest_t = tuple(float(a) for a in self.acc_slowest)
        self.acc_fastest_t = tuple(float(a) for a in self.acc_fastest)
        self.acc_goal = np.array([dyn.A, 0.0, -dyn.B])
        self.acc_goal4 = np.array([dyn.A, 0.0, -dyn.B, 0.0])
        self.entries: list[dict[bytes, int]] = []
        self._corners()

    def _corners(self) -> None:
        """The corners worth visiting, sorted by time: upper-left and
        lower-right of every box, after the start, not inside another box."""
        bx = self.bx
        pts = np.concatenate([bx[:, [0, 3]], bx[:, [1, 2]]])  # upper-left, lower-right
        keep = np.isfinite(pts).all(axis=1) & (pts[:, 0] > self.t0 + TIME_TOL) & (pts[:, 1] >= 0.0)
        keep &= pts[:, 1] <= self.L + POS_TOL  # upper-left corners above a parked robot's goal
        pts = pts[keep]
        inside = (
            (pts[:, None, 0] > bx[None, :, 0] + TIME_TOL)
            & (pts[:, None, 0] < bx[None, :, 1] - TIME_TOL)
            & (pts[:, None, 1] > bx[None, :, 2] + POS_TOL)
            & (pts[:, None, 1] < bx[None, :, 3] - POS_TOL)
        ).any(axis=1)
        pts = pts[~inside]
        pts = np.unique(pts, axis=0)  # sorted by time, then position
        self.ct = pts[:, 0].copy()
        self.cp = pts[:, 1].copy()
        # earliest arrival from each corner, at v_max all the way: a bound to prune by
        self.lbv = np.maximum(self.ct + (self.L - self.cp) / self.dyn.vmax, self.t_park)
        self.entries = [{} for _ in range(self.ct.size)]

    def solve(self) -> Trajectory | None:
        """The earliest collision-free motion, or None when none arrives (by the horizon)."""
        self._start_node()
        self._expand(self.t0, 0.0, [(bytes(self.nbytes), 0)])
        for ci in range(self.ct.size):
            if self.lbv[ci] <= self.best_t:
                items = self._items(ci)
                if PRUNE_NESTED and len(items) > 1:
                    items = self._widest(items)
                if items:
                    self._expand(float(self.ct[ci]), float(self.cp[ci]), items)
        if self.best is None:
            return None
        nid, w, durs = self.best
        if log.isEnabledFor(logging.DEBUG):
            log.debug(
                "plan_motion: %d boxes, %d corners, %d (corner, class) nodes, arrival %.6g s",
                self.n_box, self.ct.size, len(self.nodes), self.best_t,
            )
        return Trajectory(finish(segments(self._rebuild(nid, w, durs), self.t0), self.vg))

    def _start_node(self) -> None:
        self.nodes.append(Node(self.t0, 0.0, self.vs[0], self.vs[1], None, None))

    def _widest(self, items: list[Entry]) -> list[Entry]:
        """``items`` without those whose speed interval lies inside another's
        (see PRUNE_NESTED), in their own order."""
        nodes = self.nodes
        ranked = sorted(range(len(items)), key=lambda k: (nodes[items[k][1]].lo, -nodes[items[k][1]].hi, k))
        keep, top = [], -math.inf
        for k in ranked:
            hi = nodes[items[k][1]].hi
            if hi > top:
                keep.append(k)
                top = hi
        if len(keep) == len(items):
            return items
        keep.sort()
        return [items[k] for k in keep]

    def _items(self, ci: int) -> list[Entry]:
        return list(self.entries[ci].items())

    def _rebuild(self, nid: int, w: float, durs: tuple[float, ...]) -> Motion:
        nd = self.nodes[nid]
        return rebuild(self.nodes, self.t0, nid, w).extend(nd.t - self.t0, nd.p, w, tuple(self.acc_goal), durs)

    def _goal(self, t_c: float, p_c: float, items: list[Entry]) -> None:
        """Try the fastest admissible profile to the goal from every entry; keep
        the earliest collision-free arrival that beats the best so far."""
        cands = []
        for _, nid in items:
            nd = self.nodes[nid]
            prof = goal_profile(self.dyn, self.L - p_c, nd.lo, nd.hi, self.vg[0], self.vg[1])
            if prof is not None:
                t_arr = t_c + sum(prof[1])
                if self.t_park - TIME_TOL <= t_arr <= self.best_t:
                    cands.append((t_arr, nid, prof[0], prof[1]))
        if not cands:
            return
        cands.sort()
        w = np.array([c[2] for c in cands])
        dur = np.array([c[3] + (0.0,) for c in cands])
        ends = np.array([c[0] for c in cands])
        ((hit, _),) = sides(t_c, p_c, ends, np.full(ends.size, self.L), [(w, dur, self.acc_goal4)], self.bx)
        free = np.nonzero(~hit.any(axis=1))[0]
        if free.size:
            t_arr, nid, w0, durs = cands[int(free[0])]
            if self.best is None or t_arr < self.best_t - TIME_TOL:
                self.best_t = t_arr
                self.best = (nid, w0, durs)

    def _expand(self, t_c: float, p_c: float, items: list[Entry]) -> None:
        """Propagate every entry of the corner at (t_c, p_c) to the goal and to
        all later corners, in one vectorised pass."""
        self._goal(t_c, p_c, items)
        targets = self._reachable_corners(t_c, p_c)
        if targets.size == 0:
            return
        pieces = self._propagate(t_c, p_c, items, targets)
        if pieces is None:
            return
        classes = self._classify(t_c, p_c, items, pieces)
        self._record(items, pieces, classes)

    def _reachable_corners(self, t_c: float, p_c: float) -> IArr:
        """Later corners inside the speed cone [v_min, v_max] of (t_c, p_c) from
        which the goal could still be reached before the best arrival so far."""
        j0 = int(np.searchsorted(self.ct, t_c + TIME_TOL, side="right"))
        idx = np.arange(j0, self.ct.size)
        if idx.size == 0:
            return idx
        dT = self.ct[idx] - t_c
        dP = self.cp[idx] - p_c
        dyn = self.dyn
        sel = (self.cp[idx] >= p_c - POS_TOL) & (self.lbv[idx] <= self.best_t)
        sel &= (dP - dyn.vmin * dT >= -POS_TOL) & (dP <= dyn.vmax * dT + POS_TOL)
        return idx[sel]

    def _propagate(self, t_c: float, p_c: float, items: list[Entry], targets: IArr) -> _Pieces | None:
        """The VIP of every (entry, target) pair, keeping the reachable ones (None: none is)."""
        n_entries, n_targets = len(items), targets.size
        lo = np.array([self.nodes[nid].lo for _, nid in items])
        hi = np.array([self.nodes[nid].hi for _, nid in items])
        entry = np.repeat(np.arange(n_entries), n_targets)
        target = np.tile(targets, n_entries)
        dT = self.ct[target] - t_c
        dP = np.maximum(self.cp[target] - p_c, 0.0)
        ok, slowest, fastest = self._extremes(lo[entry], hi[entry], p_c, dT, dP)
        keep = np.nonzero(ok)[0]
        if keep.size == 0:
            return None

        def kept(e: Extreme) -> Extreme:
            return Extreme(e.start[keep], e.durations[keep], e.end[keep])

        return _Pieces(entry[keep], target[keep], kept(slowest), kept(fastest))

    def _extremes(self, lo: FArr, hi: FArr, p_c: float, dT: FArr, dP: FArr) -> Extremes:
        return extremes(self.dyn, lo, hi, dT, dP)

    def _profile(self, w: FArr, dur: FArr, acc: FArr) -> tuple[FArr, FArr, FArr]:
        """A profile as sides() takes it (the four fixed phases here)."""
        return w, dur, acc

    def _classify(self, t_c: float, p_c: float, items: list[Entry], pieces: _Pieces) -> _Classes:
        """Check both profiles of every piece against the boxes they can meet,
        and extend the entry's class label by the boxes each passes after."""
        ends, p_ends = self.ct[pieces.target], self.cp[pieces.target]
        bx = self.bx
        near = np.nonzero(
            (bx[:, 1] > t_c) & (bx[:, 0] < ends.max()) & (bx[:, 3] > p_c) & (bx[:, 2] < p_ends.max())
        )[0]
        n = pieces.target.size
        labels = b"".join(lab for lab, _ in items)
        base = np.frombuffer(labels, dtype=np.uint8).reshape(len(items), self.nbytes)[pieces.entry]
        if near.size == 0:
            free = np.ones(n, dtype=bool)
            return _Classes(free, free, base, base, free)
        s, f = pieces.slowest, pieces.fastest
        (hit_s, after_s), (hit_f, after_f) = sides(
            t_c, p_c, ends, p_ends,
            [self._profile(s.start, s.durations, self.acc_slowest), self._profile(f.start, f.durations, self.acc_fastest)],
            bx[near],
        )
        slowest_free: BArr = np.asarray(~hit_s.any(axis=1), dtype=np.bool_)
        fastest_free: BArr = np.asarray(~hit_f.any(axis=1), dtype=np.bool_)
        after = np.zeros((n, self.n_box), dtype=bool)
        after[:, near] = after_s
        slowest_label = np.packbits(after, axis=1) | base
        after[:, near] = after_f
        fastest_label = np.packbits(after, axis=1) | base
        same = slowest_free & fastest_free & (slowest_label == fastest_label).all(axis=1)
        return _Classes(slowest_free, fastest_free, slowest_label, fastest_label, same)

    def _record(self, items: list[Entry], pieces: _Pieces, classes: _Classes) -> None:
        """Add each free profile's end speed to its class at the target corner;
        both ends as one interval when they share a class."""
        # plain Python lists: this loop runs once per piece, and numpy scalars are slow
        sources = [nid for _, nid in items]
        entry, target = pieces.entry.tolist(), pieces.target.tolist()
        s, f = pieces.slowest, pieces.fastest
        s_start, s_end, f_start, f_end = s.start.tolist(), s.end.tolist(), f.start.tolist(), f.end.tolist()
        s_free, f_free = classes.slowest_free.tolist(), classes.fastest_free.tolist()
        same = classes.same_class.tolist()
        s_label, f_label = classes.slowest_label, classes.fastest_label
        for r in range(len(target)):
            if not (s_free[r] or f_free[r]):
                continue
            j, src = target[r], sources[entry[r]]
            if s_free[r]:
                prov_s: Prov = (src, s_start[r], self.acc_slowest_t, tuple(s.durations[r].tolist()))
            if f_free[r]:
                prov_f: Prov = (src, f_start[r], self.acc_fastest_t, tuple(f.durations[r].tolist()))
            if same[r]:
                self._add_interval(j, s_label[r].tobytes(), s_end[r], prov_s, f_end[r], prov_f)
                continue
            if s_free[r]:
                self._add_interval(j, s_label[r].tobytes(), s_end[r], prov_s, s_end[r], prov_s)
            if f_free[r]:
                self._add_interval(j, f_label[r].tobytes(), f_end[r], prov_f, f_end[r], prov_f)

    def _add_interval(self, j: int, key: bytes, lo: float, plo: Prov, hi: float, phi: Prov) -> None:
        """Merge the speeds [lo, hi] into class ``key`` at corner j (only the hull is kept)."""
        ent = self.entries[j]
        nid = ent.get(key)
        if nid is None:
            ent[key] = len(self.nodes)
            self.nodes.append(Node(float(self.ct[j]), float(self.cp[j]), lo, hi, plo, phi))
            return
        nd = self.nodes[nid]
        if lo < nd.lo:
            nd.lo, nd.prov_lo = lo, plo
        if hi > nd.hi:
            nd.hi, nd.prov_hi = hi, phi
