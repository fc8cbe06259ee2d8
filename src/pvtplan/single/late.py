"""A station robot's latest departure among its time-optimal motions.

The planner returns *a* time-optimal motion; for a robot that waits at a
station (``at_start='station'``, docs/model.md section 2) many share its
arrival, and they differ for everyone else. A motion that departs at once and
then stands on the floor, waiting before a box, holds every conflict zone it
stands in for the whole wait, and each of those robots has to wait in turn.
The same motion departing later, by the length of the wait, arrives at the
same place at the same time having stood nowhere: it waits at its station,
where it is in nobody's way.

:func:`depart_late` does that shift, wait by wait: the part of the motion
before the first standstill on the floor, moved later by the standstill's
length (or by the most that keeps clear of every box, found by bisection,
when the whole length does not), then the same with the next standstill.
Only the moved part changes, and only to positions at or behind the old
ones at every instant, so the arrival, the speeds and accelerations, and the
side of every box passed after the moved part stay as they were; each box
the moved part meets is checked exactly by the before/after rule (positions
are non-decreasing: a motion misses an open box iff it is past ``p_hi`` at
``t_lo`` or short of ``p_lo`` at ``t_hi``).
"""

from __future__ import annotations

import numpy as np

from ..model import Segment, Trajectory
from ..tolerances import POS_TOL
from .profiles import FArr

#: A segment without acceleration and with |v| below this stands still (the
#: planner's waits carry speeds of a few ulps of v_max).
_STILL_V = 1e-9

#: Bisection steps for a partial shift (the shift found is within 2^-20 of
#: the largest one bisection can reach).
_BISECT = 20


def _standstill(g: Segment) -> bool:
    return g.a == 0.0 and abs(g.v) <= _STILL_V and g.p > 0.0 and g.dt > 0.0


def _first_wait(segs: tuple[Segment, ...], start: int) -> tuple[int, int] | None:
    """[k, m): the first run of standstill segments at or after ``start``."""
    k = start
    while k < len(segs) and not _standstill(segs[k]):
        k += 1
    if k >= len(segs) - 1:
        return None  # none, or the last segment (nothing after it to keep)
    m = k
    while m < len(segs) and _standstill(segs[m]):
        m += 1
    return k, m


def _shifted(segs: tuple[Segment, ...], k: int, m: int, delta: float) -> tuple[Segment, ...]:
    """``segs`` with segments [0, k) ``delta`` later and the wait [k, m) that much shorter."""
    wait_end = segs[m - 1].t_end
    head = [g._replace(t=g.t + delta) for g in segs[:k]]
    t = head[-1].t_end if head else segs[0].t + delta
    if wait_end - t > 0.0:
        head.append(Segment(t, segs[k].p, 0.0, 0.0, wait_end - t))
    return (*head, *segs[m:])


def _clear(traj: Trajectory, rows: FArr) -> bool:
    """Whether ``traj`` (which exists from its first instant on) misses every box row."""
    if rows.shape[0] == 0:
        return True
    t0 = traj.t_start
    gone = rows[:, 1] <= t0  # boxes that end before it departs (station: it is not on the path)
    at_lo = traj.position(np.maximum(rows[:, 0], t0))
    at_hi = traj.position(rows[:, 1])
    ok = gone | (at_lo >= rows[:, 3] - POS_TOL) | (at_hi <= rows[:, 2] + POS_TOL)
    return bool(np.all(ok))


def depart_late(traj: Trajectory, rows: FArr) -> Trajectory:
    """``traj`` (a station robot's motion from its departure) departing as
    late as its standstills on the floor allow, with the same arrival.

    rows: the boxes as the planner saw them, (t_lo, t_hi, p_lo, p_hi) each,
    clipped for the robot's presence (the planner's own view of them).
    """
    segs = traj.segments
    start = 0
    while True:
        wait = _first_wait(segs, start)
        if wait is None:
            break
        k, m = wait  # k >= 1: the motion starts at p = 0, and a standstill is at p > 0
        lo_t, hi_t = segs[0].t, segs[m - 1].t_end
        # only boxes over the changed stretch of time can be met anew
        near = rows[(rows[:, 0] < hi_t) & (rows[:, 1] > lo_t)]
        length = hi_t - segs[k].t
        candidate = _shifted(segs, k, m, length)
        if _clear(Trajectory(candidate), near):
            segs = candidate
            start = k  # the wait is gone: the next one is now the first
            continue
        lo, hi = 0.0, length
        for _ in range(_BISECT):
            mid = 0.5 * (lo + hi)
            if _clear(Trajectory(_shifted(segs, k, m, mid)), near):
                lo = mid
            else:
                hi = mid
        if lo > 0.0:
            segs = _shifted(segs, k, m, lo)
        start = k + 1  # a box holds the rest of this wait on the floor; later ones may still move
    return traj if segs is traj.segments else Trajectory(segs)


__all__ = ["depart_late"]
