"""pvtplan.motion: the one evaluator of planned motion, against per-segment formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pvtplan.model import Segment, Trajectory
from pvtplan.motion import Motion
from pvtplan.risk import Occupancy


def random_segments(rng: np.random.Generator) -> tuple[Segment, ...]:
    """Contiguous pieces that never reverse, sometimes waiting or stopping."""
    t, p = float(rng.uniform(-3.0, 3.0)), 0.0
    v = float(rng.choice([0.0, rng.uniform(0.0, 3.0)]))
    segs = []
    for _ in range(int(rng.integers(1, 6))):
        a = float(rng.choice([0.0, rng.uniform(-2.0, 2.0)]))
        dt = float(rng.choice([0.0, rng.uniform(0.0, 3.0)], p=[0.1, 0.9]))
        if a < 0.0 and v + a * dt < 0.0:
            dt = -v / a  # brake to a stop
        seg = Segment(t, p, v, a, dt)
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, max(seg.v_end, 0.0)
    return tuple(segs)


def reference(segs: tuple[Segment, ...], t: float) -> tuple[float, float, float]:
    """(p, v, a) at t from the documented rules, one scalar at a time: at rest
    at p = 0 before the start and at p = L after the arrival; the arrival
    instant itself belongs to the last segment."""
    first, last = segs[0], segs[-1]
    if t < first.t:
        return 0.0, 0.0, 0.0
    if t > last.t_end:
        return last.p_end, 0.0, 0.0
    seg = [g for g in segs if g.t <= t][-1]  # the last piece that has begun
    tau = min(t - seg.t, seg.dt)
    return seg.p + seg.v * tau + 0.5 * seg.a * tau * tau, seg.v + seg.a * tau, seg.a


def test_evaluation_matches_the_segment_formulas() -> None:
    rng = np.random.default_rng(21)
    for _ in range(300):
        segs = random_segments(rng)
        m = Motion(segs)
        ts = np.concatenate((rng.uniform(segs[0].t - 4.0, segs[-1].t_end + 4.0, 60), [g.t for g in segs],
                             [segs[-1].t_end]))
        p, v, a = m.kinematics(ts)
        np.testing.assert_array_equal(m.position(ts), p)
        for k, t in enumerate(ts):
            rp, rv, ra = reference(segs, float(t))
            assert p[k] == pytest.approx(rp, rel=1e-12, abs=1e-12)
            assert v[k] == pytest.approx(rv, rel=1e-12, abs=1e-12)
            assert a[k] == ra


def test_trajectory_and_risk_evaluate_the_same_positions() -> None:
    rng = np.random.default_rng(22)
    for _ in range(100):
        tr = Trajectory(random_segments(rng))
        ts = rng.uniform(tr.t_start - 5.0, tr.arrival_time + 5.0, 200)
        occ = Occupancy(tr, 0.3, (1.0, 2.0))
        np.testing.assert_array_equal(tr.position(ts), occ.position(ts))
        q, _, v, a = occ.kinematics(ts)
        p2, v2, a2 = tr.at(ts)
        np.testing.assert_array_equal(q, p2)
        np.testing.assert_array_equal(v, v2)
        np.testing.assert_array_equal(a, a2)


def test_arrival_speed_a_hair_below_zero_stays_at_the_goal() -> None:
    # braking to a stop leaves v_end = -1e-17 by round-off: the robot stays
    tr = Trajectory((Segment(0.0, 0.0, 1.0, -1.0, 1.0), Segment(1.0, 0.5, -1e-17, 0.0, 1.0)))
    assert tr.v_arrival < 0.0
    p, v, _ = tr.at([2.0 + 1e-9, 50.0, math.inf])
    assert list(p) == [tr.path_length] * 3 and list(v) == [0.0] * 3


def test_first_reach_bisection_matches_the_scan_and_the_positions() -> None:
    rng = np.random.default_rng(23)
    for _ in range(1500):
        segs = random_segments(rng)
        fast = Motion(segs)
        scan = Motion(segs)
        scan._sorted = False  # the path taken when a speed is a hair below 0
        length = fast.path_length
        xs = [*rng.uniform(-3.0, length + 3.0, 6), 0.0, length, *(g.p for g in segs)]
        for x in xs:
            for strict in (True, False):
                t = fast.first_reach(float(x), strict)
                assert t == scan.first_reach(float(x), strict)
                if not math.isfinite(t):
                    # -inf: already there from the start; +inf: never reached
                    far = np.array([-1e6 if t < 0 else 1e6])
                    reached = fast.position(far)[0] > x if strict else fast.position(far)[0] >= x
                    assert reached == (t < 0)
                    continue
                # just before t the position is short of x, at or just after it reaches x
                eps = 1e-9 * (1.0 + abs(t))
                before, after = fast.position(np.array([t - eps, t + eps]))
                assert before <= x + 1e-9
                assert after >= x - 1e-9


def test_motion_needs_a_segment() -> None:
    with pytest.raises(ValueError, match="at least one segment"):
        Motion(())
