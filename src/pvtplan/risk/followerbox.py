"""The follower's box (docs/model.md, section 7): :func:`follower_box` turns
"the follower enters late enough that the bound is below its share" into one path-time box in the
follower's plane, certified on both sides: passing after it (still behind
a_j - w at t_hi), the worst follower waits at that edge, whose crossing by
time s is at most 2 Phi(-w / s_j(s)) (reflection); passing before it (past
b_j + w' at t_lo), the other robot has not arrived by t_lo except with
F^_i(t_lo), the follower falls back behind b_j before t_c only with
2 Phi(-w' / s_j(t_c)), and the other is still in its zone after t_c only with
G^_i(t_c).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from ..errors import InvalidInput
from ..model import Box, Interval, Trajectory
from ..tolerances import DET_TOL
from ._arrays import Array, quiet
from .occupancy import Occupancy, OccupancyCache, occupancy_of
from .presence import PAPER, RobotModel

__all__ = ["BoxCertificate", "follower_box"]
from .passage import _Side, _bl, _reflect


#: The follower's staircase: the first step's drop (in j's drift when i
#: leaves), the growth of the drops, and the most steps (boxes).
_STAIR_DROP = 0.5
_STAIR_GROWTH = 1.15
_STAIR_STEPS = 10
#: Points of i's exit and entry windows in the follower's certificates.
_BOX_POINTS = 120
#: How far back the staircase reaches (in j's drift): beyond it one box holds.
_STAIR_REACH = 5.0


@dataclass(frozen=True)
class BoxCertificate:
    """Boxes in robot j's plane that keep a zone's whole-run bound at or below
    ``share`` whichever way j passes them, given robot i's plan.

    boxes: a staircase (t_lo_1, t_hi_1) x (p_lo_1, p_hi), ..., contiguous in
        time, p_lo rising, one p_hi: j passes after them all (p_j(t_hi_m) <=
        p_lo_m for every m: it approaches the zone no faster than the
        staircase allows, and is behind a_j - w at the last t_hi) or before
        them all (p_j(t_lo_1) >= p_hi, or gone by then); no motion can pass
        some after and others before.
    after, before: the certified bound when j passes after / before (<= share,
        or 1 when that side is impossible: the boxes then reach t = +inf, or
        start no later than j's start).
    share: the budget they were built for.
    leaves: j leaves at its goal (past the boxes may mean gone).
    """

    boxes: tuple[Box, ...]
    after: float
    before: float
    share: float
    leaves: bool = False

    def bound_for(self, tr: Trajectory, tol: float = 1e-7) -> float | None:
        """The certified bound for j moving along ``tr``: the side it takes, or
        None when it enters a box (``tol``, m: the planner's touching)."""
        if not self.boxes:
            return None
        after_ok = all(b.t_hi < math.inf and float(tr.position(b.t_hi)) <= b.p_lo + tol for b in self.boxes)
        first = self.boxes[0]
        p_before = min(first.p_hi, tr.path_length) if self.leaves else first.p_hi
        before_ok = first.t_lo > -math.inf and float(tr.position(first.t_lo)) >= p_before - tol
        if after_ok and before_ok:
            return min(self.after, self.before)
        if after_ok:
            return self.after
        if before_ok:
            return self.before
        return None


def _staircase(w: float, t_hi: float, a_j: float, s_ref: float, v_max: float, t_lo: float) -> list[tuple[float, float]]:
    """The after side's frontier as steps (t_end, D), t_end increasing, D the
    least distance behind a_j that j keeps until t_end: D = w at t_hi, each
    step back adds a drop (_STAIR_DROP s_ref, growing by _STAIR_GROWTH) and
    lasts drop / v_max (the frontier moves at about top speed), up to
    _STAIR_REACH s_ref behind the zone, never behind j's start, and no step
    ends before t_lo (the boxes start there: their first one takes the rest)."""
    steps = [(t_hi, w)]
    t, dist, drop = t_hi, w, _STAIR_DROP * s_ref
    if s_ref > 0.0 and math.isfinite(t_hi):
        for _ in range(_STAIR_STEPS - 1):
            nxt = dist + drop
            t -= drop / v_max
            if t <= t_lo or nxt > a_j or dist >= w + _STAIR_REACH * s_ref:
                break
            steps.append((t, nxt))
            dist, drop = nxt, drop * _STAIR_GROWTH
    return steps[::-1]


def _stair_shape(w: float, a_j: float, s_ref: float, v_max: float) -> tuple[Array, Array]:
    """The staircase ending at time 0 (see _staircase), unclipped: step end
    offsets (<= 0, increasing) and distances (decreasing to w)."""
    steps = _staircase(w, 0.0, a_j, s_ref, v_max, -math.inf)
    return np.array([t for t, _d in steps]), np.array([d for _t, d in steps])


def _stair_certificates(offsets: Array, dists: Array, t_his: Array, t_lo: float, sigma_j: float, distance: bool,
                        t0_j: float, a_j: float, pts: Array, g: Array) -> Array:
    """The after side's certificate for the staircase (offsets, dists) moved to
    end at each of ``t_his``, clipped at t_lo (no step ends before it: the
    first box takes the rest), on the partition ``pts`` with G^_i = g there:
    the Abel sum with F^_j from _stair_entry's bound, for all at once."""
    n_c, m = t_his.size, offsets.size
    ends = t_his[:, None] + offsets[None, :]  # [c, step]
    kept = (ends > t_lo) | (np.arange(m)[None, :] == m - 1)
    k0 = np.argmax(kept, axis=1)  # the first step kept
    rows = np.arange(n_c)
    cap_end = ends[rows, k0]
    cap_dist = dists[k0]
    s = pts[None, :]
    late = s > t_his[:, None]
    if sigma_j == 0.0:
        f = late.astype(float)
    elif distance:
        # j's clock is its position, at most a_j - D of the step s falls in
        idx = np.minimum(np.sum(s[:, :, None] > ends[:, None, :], axis=2), m - 1)
        idx = np.maximum(idx, k0[:, None])
        q = np.maximum(a_j - dists[idx], 0.0)
        f = np.where(late, 1.0, _bl((a_j - q) / sigma_j, 1.0 / sigma_j, np.where(s > t0_j, q, 0.0)))
    else:
        tau = np.maximum(s - t0_j, 0.0)
        cap_tau = np.where(s <= cap_end[:, None], tau, np.maximum(cap_end - t0_j, 0.0)[:, None])
        cap = _reflect(cap_dist[:, None] / sigma_j, cap_tau)
        f = np.where(s <= cap_end[:, None], cap, 1.0)
        # the line under the inner corners of the steps kept (per first step kept)
        slope_of = np.zeros(m)
        for k in range(m):
            e_t, e_d = offsets[k:], dists[k:]
            if e_t.size >= 3:
                slope_of[k] = float(np.min((e_d[1:-1] - e_d[-1]) / (e_t[-2] - e_t[:-2])))
        slope = slope_of[k0][:, None]
        t_c = (t_his + (offsets[-2] if m >= 2 else 0.0))[:, None]
        line = dists[-1] + slope * (t_c - s)
        ramp = (s > cap_end[:, None]) & ~late & (k0 < m - 1)[:, None]
        f = np.where(ramp, np.fmin(1.0, cap + _bl(line / sigma_j, slope / sigma_j, tau)), f)
        f = np.where(late, 1.0, f)
    f = np.maximum.accumulate(f, axis=1)
    val = f[:, 0] + np.sum(np.diff(f, axis=1) * g[None, :-1], axis=1) + (1.0 - f[:, -1]) * g[-1]
    out: Array = np.clip(val, 0.0, 1.0)
    return out


@quiet
def follower_box(tr_i: Trajectory, sigma_i: float, zone_i: Interval, zone_j: Interval, sigma_j: float,
                 t0_j: float, length_j: float, v_max_j: float, share: float, *, model_i: RobotModel = PAPER,
                 model_j: RobotModel = PAPER, cache: OccupancyCache | None = None,
                 source: str = "") -> BoxCertificate:
    """The boxes in robot j's plane (docs/model.md 7) that keep the zone's
    whole-run bound at or below ``share`` given robot i's plan: j either
    keeps behind a staircase that ends at a_j - w at t_hi (it approaches no
    faster than the staircase allows; i has then left, but for G^_i(t_hi)),
    or is past b_j + w' by t_lo (i has not arrived, but for F^_i(t_lo)).

    tr_i, sigma_i, zone_i, model_i: robot i, its plan and its zone interval;
    zone_j, sigma_j, model_j, t0_j, length_j: robot j's zone interval, noise,
    model, start time and path length; v_max_j: j's top speed, m/s (the
    staircase's pace, and to trade a wider margin against a later time);
    share: in (0, 1).

    The margins w, w' are chosen from a few multiples of j's drift when i
    leaves, each side's time as early (late) as its certificate allows, the
    ones that let j pass soonest kept.
    """
    if not (isinstance(share, (int, float)) and 0.0 < share < 1.0):
        raise InvalidInput(f"share must be in (0, 1), got {share!r}")
    if not (v_max_j > 0.0 and math.isfinite(v_max_j)):
        raise InvalidInput(f"v_max_j must be finite and > 0, got {v_max_j!r}")
    occ = occupancy_of(tr_i, sigma_i, zone_i, model=model_i, cache=cache, det_tol=DET_TOL, who="robot i: ")
    x = _Side(occ)
    a_j, b_j = float(zone_j[0]), float(zone_j[1])
    distance = model_j.noise == "distance"
    leaves = model_j.at_goal == "leave"
    t_exit = x.planned_exit()
    # j's drift when i is planned to leave: the scale of the margins and steps
    if distance:
        s_ref = sigma_j * math.sqrt(max(min(a_j, length_j), 0.0))
    else:
        s_ref = sigma_j * math.sqrt(max(t_exit - t0_j, 0.0)) if math.isfinite(t_exit) else 0.0
    mult = (0.0,) if s_ref == 0.0 else (0.25, 0.5, 1.0)
    # i's exit and entry bounds on its windows (a parked robot's exit bound is
    # a constant after its arrival, a leaving one's 0)
    xl, xh = x.window_of_exit()
    el, eh = x.window_of_entry()
    dense = 1 if sigma_i == 0.0 else _BOX_POINTS
    ok_x = math.isfinite(xl) and math.isfinite(xh)
    # the exit partition reaches past i's exit window by the time j needs to
    # cover its own drift at top speed (the latest t_hi worth trying)
    s_exit = np.linspace(xl, xh + 4.0 * s_ref / v_max_j, max(dense, 2)) if ok_x else np.zeros(0)
    s_entry = np.linspace(el, eh, max(dense, 2)) if math.isfinite(el) and math.isfinite(eh) else np.zeros(0)
    s_exit = np.unique(np.concatenate((s_exit, [x.t1, x.t1 + 1.0])))
    s_exit = s_exit[np.isfinite(s_exit)]
    s_entry = np.unique(s_entry[np.isfinite(s_entry)])
    g_exit = x.exit(s_exit)
    f_entry = x.entry(s_entry) if s_entry.size else np.zeros(0)
    # -- before: past b_j + w' by t_lo -------------------------------------------
    best_before = (-math.inf, -math.inf, 0.0, 1.0)  # (value, t_lo, w', certificate)
    # margins past b_j: multiples of j's drift when i leaves, and on the
    # distance clock of its drift at b_j and at its goal (the fall-back bound
    # below runs the clock to the goal; a zone j starts in has no drift at a_j)
    scales = [s_ref]
    if distance:
        scales += [sigma_j * math.sqrt(max(min(b_j, length_j), 0.0)), sigma_j * math.sqrt(max(length_j, 0.0))]
    margins = sorted({k * sc for sc in scales if sc > 0.0 for k in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)}) or [0.0]
    if s_entry.size:
        for wb in margins:
            if sigma_j == 0.0 or (leaves and b_j + wb >= length_j):
                back = 0.0  # past the zone without drift, or gone
            else:
                # j falls back behind b_j before t_c, or i is still in its zone after t_c
                cap = np.full(s_exit.size, length_j) if distance else np.maximum(s_exit - t0_j, 0.0)
                back = float(np.min(_reflect(np.full(s_exit.size, wb / sigma_j), cap) + g_exit))
            room = share - back
            ok = np.flatnonzero(f_entry <= room)
            if ok.size and room > 0.0:
                t_lo = float(s_entry[ok[-1]])
                value = t_lo - wb / v_max_j
                if value > best_before[0]:
                    best_before = (value, t_lo, wb, float(f_entry[ok[-1]] + back))
    t_lo_b = best_before[1] if math.isfinite(best_before[1]) else -math.inf
    # -- after: behind the staircase, a_j - w at t_hi ---------------------------------
    cands, g_cands = s_exit, g_exit  # the partition of every certificate below (and the t_hi tried)
    best_after: tuple[float, float, list[tuple[float, float]], float] = (math.inf, math.inf, [], 1.0)
    for k in mult:
        w = min(k * s_ref, max(a_j, 0.0))
        offsets, dists = _stair_shape(w, a_j, s_ref, v_max_j)
        # every fourth candidate first, then the bracket: the certificate falls
        # as the whole staircase moves later
        coarse = cands[::4]
        cert = _stair_certificates(offsets, dists, coarse, t_lo_b, sigma_j, distance, t0_j, a_j, cands, g_cands)
        ok = np.flatnonzero(cert <= share)
        if ok.size == 0:
            continue
        hi_c = int(ok[0]) * 4
        lo_c = max(hi_c - 4, 0)
        fine = cands[lo_c: hi_c + 1]
        cert_f = _stair_certificates(offsets, dists, fine, t_lo_b, sigma_j, distance, t0_j, a_j, cands, g_cands)
        pick = int(np.flatnonzero(cert_f <= share)[0])
        t_pick = float(fine[pick])
        cost = t_pick + w / v_max_j
        if cost < best_after[0]:
            best_after = (cost, t_pick, _staircase(w, t_pick, a_j, s_ref, v_max_j, t_lo_b), float(cert_f[pick]))
        if w >= a_j:
            break
    _c, t_hi, steps, cert_after = best_after
    _v, t_lo, wb, cert_before = best_before
    if not steps:  # no after side: i may be in its zone for ever
        steps = [(math.inf, max(a_j, 0.0) if s_ref == 0.0 else max(a_j - _STAIR_REACH * s_ref, 0.0))]
    if not math.isfinite(t_lo):
        t_lo = min(t0_j, steps[0][0])  # no before side: passing it would mean starting past it
    p_hi = b_j + wb
    boxes: list[Box] = []
    start = t_lo
    for t_end, dist in steps:
        lo_t, hi_t = min(start, t_end), max(start, t_end)
        boxes.append(Box(lo_t, hi_t, max(a_j - dist, 0.0) if a_j >= 0.0 else a_j - dist, p_hi, kind="whole-run",
                         source=source))
        start = t_end
    return BoxCertificate(tuple(boxes), cert_after if math.isfinite(t_hi) else 1.0,
                          cert_before if math.isfinite(best_before[1]) else 1.0, float(share), leaves)
