"""Tests of pvtplan.risk: the drift model, the covers and the pair peak.

Covers are checked against brute force on fine (t, q) grids: every grid point
of the exact forbidden region must lie inside some box. Boxes are open; the
check allows a slack of 1e-9 (relative) at box edges for rounding of the
brute-force probability itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Box, Segment, Trajectory

SLACK = 1e-9


def traj(t0: float, v0: float, pieces: list[tuple[float, float]]) -> Trajectory:
    """A trajectory from p = 0 at t0 with speed v0 through (acceleration, duration) pieces."""
    segs = []
    t, p, v = t0, 0.0, v0
    for a, dt in pieces:
        seg = Segment(t, p, v, a, dt)
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, max(seg.v_end, 0.0)
    return Trajectory(tuple(segs))


def random_traj(rng: np.random.Generator) -> Trajectory:
    """A few constant-acceleration pieces, never reversing, sometimes waiting or stopping."""
    t0 = float(rng.uniform(0.0, 3.0))
    v0 = float(rng.choice([0.0, rng.uniform(0.0, 2.5)]))
    v = v0
    pieces: list[tuple[float, float]] = []
    for _ in range(int(rng.integers(1, 5))):
        if rng.random() < 0.15:
            if v > 0.0:
                pieces.append((-v / 0.5, 0.5))  # brake to a stop, then wait
                v = 0.0
            pieces.append((0.0, float(rng.uniform(0.5, 4.0))))
            continue
        a = float(rng.uniform(-2.0, 2.0))
        dt = float(rng.uniform(0.3, 3.0))
        if a < 0.0 and v + a * dt < 0.0:
            if v > 0.0:
                dt = -v / a
            else:
                a = -a
        pieces.append((a, dt))
        v = max(v + a * dt, 0.0)
    return traj(t0, v0, pieces)


def occupancy(tr: Trajectory, zone: tuple[float, float], ts: np.ndarray) -> np.ndarray:
    p = tr.position(ts)
    return (zone[0] < p) & (p < zone[1])


def inside_any(boxes: list[Box], t: np.ndarray, q: np.ndarray) -> np.ndarray:
    hit = np.zeros(t.shape, dtype=bool)
    for b in boxes:
        st = SLACK * (1.0 + abs(t))
        sq = SLACK * (1.0 + abs(q))
        hit |= (t > b.t_lo - st) & (t < b.t_hi + st) & (q > b.p_lo - sq) & (q < b.p_hi + sq)
    return hit


def area(boxes: list[Box]) -> float:
    return float(sum((b.t_hi - b.t_lo) * (b.p_hi - b.p_lo) for b in boxes))


# --------------------------------------------------------------------------
# The noise model
# --------------------------------------------------------------------------


def test_drift_std_values_and_sigma_zero() -> None:
    np.testing.assert_allclose(risk.drift_std(0.5, [1.0, 5.0, 0.0, -3.0], 1.0), [0.0, 1.0, 0.0, 0.0])
    assert np.all(risk.drift_std(0.0, [1.0, math.inf, -math.inf], 0.0) == 0.0)
    with pytest.raises(InvalidInput):
        risk.drift_std(-0.1, 1.0, 0.0)


def test_prob_inside_matches_scipy_norm() -> None:
    rng = np.random.default_rng(1)
    n = 20000
    q = rng.uniform(-30.0, 30.0, n)
    s = 10 ** rng.uniform(-2.0, 1.0, n)
    a = rng.uniform(-10.0, 10.0, n)
    b = a + rng.uniform(0.01, 5.0, n)
    got = risk.prob_inside(q, s, a, b)
    # Reference in the tail that keeps relative accuracy.
    right = a > q
    ref = np.where(
        right,
        norm.sf((a - q) / s) - norm.sf((b - q) / s),
        norm.cdf((b - q) / s) - norm.cdf((a - q) / s),
    )
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-300)
    assert np.all((got >= 0.0) & (got <= 1.0))
    # Far tail keeps relative accuracy (a naive cdf difference would give 0).
    assert risk.prob_inside(0.0, 1.0, 20.0, 21.0) == pytest.approx(norm.sf(20.0) - norm.sf(21.0), rel=1e-10)
    assert risk.prob_inside(0.0, 1.0, 20.0, 21.0) > 0.0


def test_prob_inside_is_the_open_indicator_when_s_is_zero() -> None:
    q = np.array([0.0, 1.0, 1.5, 2.0, 3.0])
    np.testing.assert_array_equal(risk.prob_inside(q, 0.0, 1.0, 2.0), [0.0, 0.0, 1.0, 0.0, 0.0])


def test_region_half_width_solves_the_level_and_never_falls_short() -> None:
    rng = np.random.default_rng(2)
    for _ in range(400):
        length = float(rng.uniform(0.5, 5.0))
        s = float(10 ** rng.uniform(-2.0, 1.5))
        r = float(10 ** rng.uniform(-8.0, -0.01))
        h = float(risk.region_half_width(s, r, length))
        centre = float(risk.prob_inside(0.0, s, -length / 2, length / 2))
        if centre <= r:
            assert h == 0.0
            continue
        assert h > 0.0
        # Beyond h the probability is <= r; a little inside it is > r.
        assert risk.prob_inside(h * (1 + 1e-10) + 1e-12, s, -length / 2, length / 2) <= r
        assert risk.prob_inside(h * (1 - 1e-7), s, -length / 2, length / 2) > r
    assert risk.region_half_width(0.0, 0.3, 2.0) == 1.0
    assert risk.region_half_width(0.0, 1.0, 2.0) == 0.0


# --------------------------------------------------------------------------
# Known obstacles
# --------------------------------------------------------------------------


def test_obstacle_sigma_zero_is_unchanged() -> None:
    box = Box(2.0, 5.0, 3.0, 4.0, kind="obstacle", source="x")
    for cover in ("paper", "safe", "tight"):
        assert risk.obstacle_cover(box, 0.0, 0.0, 0.01, cover=cover) == [box]
    # Entirely before the robot's start there is no drift either.
    assert risk.obstacle_cover(box, 0.7, 6.0, 0.01) == [box]


def test_obstacle_covers_contain_the_exact_region() -> None:
    rng = np.random.default_rng(3)
    for _ in range(40):
        t_lo = float(rng.uniform(-2.0, 20.0))
        box = Box(t_lo, t_lo + float(rng.uniform(0.2, 30.0)), 5.0, 5.0 + float(rng.uniform(0.2, 5.0)))
        sigma = float(rng.uniform(0.02, 1.0))
        t0 = float(rng.uniform(-5.0, 5.0))
        p_eps = float(10 ** rng.uniform(-4.0, -1.0))
        safe = risk.obstacle_cover(box, sigma, t0, p_eps, cover="safe")
        tight = risk.obstacle_cover(box, sigma, t0, p_eps, cover="tight", pieces=int(rng.integers(2, 10)))
        paper = risk.obstacle_cover(box, sigma, t0, p_eps, cover="paper")
        assert len(safe) == 1 and len(paper) == 1
        z = safe[0].p_hi - box.p_hi
        ts = np.linspace(box.t_lo, box.t_hi, 900)
        qs = np.linspace(box.p_lo - z - 3.0, box.p_hi + z + 3.0, 600)
        mask = risk.obstacle_forbidden(box, sigma, t0, p_eps, ts, qs)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        for boxes in (safe, tight):
            assert np.all(inside_any(boxes, tt[mask], qq[mask]))
            for b in boxes:  # never smaller than the obstacle
                assert b.p_lo <= box.p_lo and b.p_hi >= box.p_hi
            assert min(b.t_lo for b in boxes) == box.t_lo and max(b.t_hi for b in boxes) == box.t_hi
        assert area(tight) <= area(safe) * (1 + 1e-9)
        # The certified maximum is not below the paper's sampled one.
        assert paper[0].p_hi <= safe[0].p_hi + 1e-9
        # Not loose either: within the stated tolerance of the widest exact half-width.
        fine = np.linspace(max(box.t_lo, t0), box.t_hi, 5001)
        h = risk.region_half_width(risk.drift_std(sigma, fine, t0), p_eps, box.p_hi - box.p_lo)
        z_true = max(float(h.max()) - 0.5 * (box.p_hi - box.p_lo), 0.0)
        assert z_true - 1e-9 <= z <= z_true + 1e-4 * float(h.max()) + 1e-6


def test_obstacle_extension_grows_then_shrinks() -> None:
    # A long window: z peaks inside it, so the certified max beats both ends.
    box = Box(0.0, 400.0, 0.0, 1.0)
    sigma, p_eps = 0.3, 0.01
    safe = risk.obstacle_cover(box, sigma, 0.0, p_eps)[0]
    ends = risk.region_half_width(risk.drift_std(sigma, [1e-9, 400.0], 0.0), p_eps, 1.0)
    assert safe.p_hi - 0.5 > float(np.max(ends)) - 0.5 + 1e-3


# --------------------------------------------------------------------------
# Robot-robot risk
# --------------------------------------------------------------------------


def test_pair_peak_deterministic_is_exactly_one_or_zero() -> None:
    tr_i = traj(0.0, 1.0, [(0.0, 10.0)])  # in (4, 6) during (4, 6)
    tr_j = traj(0.0, 2.0, [(0.0, 10.0)])  # in (9, 11) during (4.5, 5.5)
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (9.0, 11.0))
    assert pk.p == 1.0 and 4.5 < pk.t < 5.5
    assert float(risk.zone_probability(tr_i, 0.0, (4.0, 6.0), pk.t)) == 1.0
    # Touching but not overlapping in time (open zones): exactly 0.
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (12.0, 14.0))  # j in (6, 7)
    assert pk.p == 0.0
    # A noisy robot before its start is deterministic too.
    late = traj(10.0, 2.0, [(0.0, 5.0)])  # comes in at 2 m/s, p = 2 (t - 10) before t = 10
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), late, 0.8, (-11.0, -9.0))  # late in zone during (4.5, 5.5)
    assert pk.p == 1.0


def test_pair_peak_against_dense_grid() -> None:
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(60):
        tr_i, tr_j = random_traj(rng), random_traj(rng)
        li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
        zi, zj = (ai, ai + li), (aj, aj + lj)
        si = float(rng.choice([0.0, rng.uniform(0.0, 0.9)]))
        sj = float(rng.uniform(0.0, 0.9))
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
        t_end = max(tr_i.arrival_time, tr_j.arrival_time)
        ts = np.concatenate((np.linspace(-5.0, t_end + 20.0, 40001), np.geomspace(t_end + 20.0, 1e6, 3000)))
        dense = risk.zone_probability(tr_i, si, zi, ts) * risk.zone_probability(tr_j, sj, zj, ts)
        tol = max(1e-12, 1e-5 * pk.p)
        assert float(dense.max()) <= pk.p + tol
        attained = float(risk.zone_probability(tr_i, si, zi, pk.t) * risk.zone_probability(tr_j, sj, zj, pk.t))
        assert attained == pk.p
        checked += pk.p > 1e-6
    assert checked >= 15  # the sweep did exercise real peaks


def test_pair_peak_stopped_robots_search_the_infinite_tail() -> None:
    # i stops just short of its zone; j stops in its zone. P_i rises as s
    # grows, so the peak is long after both arrivals.
    tr_i = traj(0.0, 1.0, [(-0.5, 2.0)])  # stops at p = 1
    tr_j = traj(0.0, 0.0, [(0.0, 1.0)])  # waits at 0 forever
    pk = risk.pair_peak(tr_i, 0.2, (3.0, 5.0), tr_j, 0.05, (-1.0, 1.0))
    ts = np.geomspace(1.0, 1e6, 200001)
    dense = risk.zone_probability(tr_i, 0.2, (3.0, 5.0), ts) * risk.zone_probability(tr_j, 0.05, (-1.0, 1.0), ts)
    assert pk.t > 50.0
    assert float(dense.max()) <= pk.p * (1 + 1e-5)
    assert pk.p >= float(dense.max()) * (1 - 1e-6)


def _grid_for(tr_i: Trajectory, zone_j: tuple[float, float], boxes: list[Box], extra_q: float) -> tuple[np.ndarray, np.ndarray]:
    t_end = tr_i.arrival_time
    ts = np.concatenate((np.linspace(tr_i.t_start - 8.0, t_end + 25.0, 1500), np.geomspace(t_end + 25.0, 1e5, 300)))
    for b in boxes:  # also sample densely around each box's ends
        for e in (b.t_lo, b.t_hi):
            if math.isfinite(e):
                ts = np.concatenate((ts, e + np.linspace(-0.05, 0.05, 101)))
    c = 0.5 * (zone_j[0] + zone_j[1])
    half = 0.5 * (zone_j[1] - zone_j[0]) + extra_q
    return np.sort(ts), np.linspace(c - half, c + half, 700)


def test_induced_covers_contain_the_exact_region() -> None:
    rng = np.random.default_rng(5)
    nonempty = 0
    for case in range(36):
        tr_i = random_traj(rng)
        li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        zi, zj = (ai, ai + li), (10.0, 10.0 + lj)
        si = float(rng.choice([0.0, rng.uniform(0.0, 0.9)], p=[0.2, 0.8]))
        sj = float(rng.choice([0.0, rng.uniform(0.0, 0.9)], p=[0.2, 0.8]))
        t0_j = float(rng.uniform(-2.0, 6.0))
        p_eps = float(10 ** rng.uniform(-4.0, -1.0))
        safe = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="safe", source="i")
        tight = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="tight", pieces=5)
        extra = max([b.p_hi - zj[1] for b in safe] + [0.0]) + 2.0
        ts, qs = _grid_for(tr_i, zj, safe, extra)
        mask = risk.exact_forbidden(tr_i, si, zi, zj, sj, t0_j, p_eps, ts, qs)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        for boxes in (safe, tight):
            assert np.all(inside_any(boxes, tt[mask], qq[mask])), f"case {case}"
            assert all(b.kind == "robot" for b in boxes)
        assert all(b.source == "i" for b in safe)
        # Safe boxes span exactly the active windows, and are not loose: the
        # half-width is within the stated tolerance of max h(t) over the box.
        windows = risk.active_windows(tr_i, si, zi, p_eps)
        assert {(b.t_lo, b.t_hi) for b in safe} <= set(windows)
        for b in safe:
            if b.t_hi - b.t_lo < 1e3:
                fine = np.linspace(b.t_lo, b.t_hi, 5001)[1:-1]
                r = p_eps / risk.zone_probability(tr_i, si, zi, fine)
                h = risk.region_half_width(risk.drift_std(sj, fine, t0_j), r, lj)
                half = 0.5 * (b.p_hi - b.p_lo)
                assert float(h.max()) - 1e-9 <= half <= float(h.max()) * (1 + 1e-3) + 1e-3
        assert area([b for b in tight if math.isfinite(area([b]))]) <= area(
            [b for b in safe if math.isfinite(area([b]))]
        ) * (1 + 1e-9) + 1e-9
        nonempty += bool(mask.any())
    assert nonempty >= 20


def test_induced_sigma_j_zero_is_the_zone_during_the_window() -> None:
    tr_i = traj(0.0, 2.0, [(0.0, 10.0)])  # in (6, 8) during (3, 4)
    boxes = risk.induced_region_cover(tr_i, 0.0, (6.0, 8.0), (1.0, 3.0), 0.0, 0.0, 0.01)
    assert boxes == [Box(3.0, 4.0, 1.0, 3.0, kind="robot")]
    for cover in ("paper", "tight"):
        assert risk.induced_region_cover(tr_i, 0.0, (6.0, 8.0), (1.0, 3.0), 0.0, 0.0, 0.01, cover=cover) == boxes
    # With sigma_i > 0 and sigma_j = 0 it is still the zone, over the wider window.
    boxes = risk.induced_region_cover(tr_i, 0.3, (6.0, 8.0), (1.0, 3.0), 0.0, 0.0, 0.01)
    assert len(boxes) == 1 and (boxes[0].p_lo, boxes[0].p_hi) == (1.0, 3.0)
    assert boxes[0].t_lo < 3.0 and boxes[0].t_hi > 4.0
    for t in (boxes[0].t_lo, boxes[0].t_hi):
        assert float(risk.zone_probability(tr_i, 0.3, (6.0, 8.0), t)) == pytest.approx(0.01, rel=1e-9)


def test_induced_sigma_i_zero_window_is_the_exact_occupancy() -> None:
    # Accelerating from rest: p = t^2 / 2 from t = 1, zone (2, 8): inside for t in (3, 5).
    tr_i = traj(1.0, 0.0, [(1.0, 6.0)])
    assert risk.active_windows(tr_i, 0.0, (2.0, 8.0), 0.05) == [(3.0, 5.0)]
    boxes = risk.induced_region_cover(tr_i, 0.0, (2.0, 8.0), (0.0, 2.0), 0.4, 0.0, 0.05)
    assert [(b.t_lo, b.t_hi) for b in boxes] == [(3.0, 5.0)]
    # The width is the obstacle-like extension: the largest over the window.
    h = risk.region_half_width(risk.drift_std(0.4, np.linspace(3.0, 5.0, 2001), 0.0), 0.05, 2.0)
    assert boxes[0].p_hi - 1.0 == pytest.approx(float(h.max()), rel=2e-4)
    assert boxes[0].p_hi - 1.0 >= float(h.max())


def test_induced_all_deterministic_is_fast_and_exact() -> None:
    import time

    tr_i = traj(0.0, 2.0, [(0.0, 10.0)])
    t = time.perf_counter()
    for _ in range(200):
        risk.induced_region_cover(tr_i, 0.0, (6.0, 8.0), (1.0, 3.0), 0.0, 0.0, 0.01)
    assert (time.perf_counter() - t) / 200 < 1e-3


def test_paper_cover_is_not_always_a_cover() -> None:
    # Robot i enters its zone and stops inside: P_i peaks right after it
    # enters and then slowly decays as s_i grows, but s_j keeps growing, so
    # the forbidden region keeps widening after the peak. The paper takes the
    # width at the peak only.
    tr_i = traj(0.0, 2.0, [(-1.0, 2.0)])  # stops at p = 2 at t = 2, inside (1, 3)
    zi, zj = (1.0, 3.0), (0.0, 2.0)
    si, sj, t0_j, p_eps = 0.05, 0.5, 0.0, 0.01
    paper = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="paper")
    safe = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="safe")
    assert len(paper) == 1 and len(safe) == 1
    ts = np.linspace(0.0, 200.0, 4001)
    qs = np.linspace(-15.0, 17.0, 1601)
    mask = risk.exact_forbidden(tr_i, si, zi, zj, sj, t0_j, p_eps, ts, qs)
    tt, qq = np.meshgrid(ts, qs, indexing="ij")
    outside_paper = ~inside_any(paper, tt[mask], qq[mask])
    assert outside_paper.any()  # the brute force finds forbidden points the paper box misses
    assert np.all(inside_any(safe, tt[mask], qq[mask]))
    assert safe[0].p_hi > paper[0].p_hi + 0.5


def test_two_separate_active_windows_give_two_safe_boxes() -> None:
    # i passes its zone (10, 12) at 2 m/s and stops 2 m past it. P_i drops
    # after it leaves, then rises again as s_i grows and the Gaussian reaches
    # back into the zone, then decays: two separate windows.
    tr_i = traj(0.0, 2.0, [(0.0, 6.5), (-2.0, 1.0)])  # stops at p = 14 at t = 7.5
    zi, zj = (10.0, 12.0), (0.0, 2.0)
    si, p_eps = 0.3, 0.05
    windows = risk.active_windows(tr_i, si, zi, p_eps)
    assert len(windows) == 2
    gap = 0.5 * (windows[0][1] + windows[1][0])
    assert float(risk.zone_probability(tr_i, si, zi, gap)) < p_eps
    for w in windows:
        mid = 0.5 * (w[0] + w[1])
        assert float(risk.zone_probability(tr_i, si, zi, mid)) > p_eps
    safe = risk.induced_region_cover(tr_i, si, zi, zj, 0.2, 0.0, p_eps, cover="safe")
    assert [(b.t_lo, b.t_hi) for b in safe] == windows
    paper = risk.induced_region_cover(tr_i, si, zi, zj, 0.2, 0.0, p_eps, cover="paper")
    assert len(paper) == 1 and paper[0].t_lo == windows[0][0] and paper[0].t_hi == windows[1][1]


def test_robot_waiting_in_its_zone_forever() -> None:
    tr_i = traj(0.0, 1.0, [(-0.5, 2.0)])  # p = t - t^2/4: stops at p = 1 inside (0.5, 1.5)
    boxes = risk.induced_region_cover(tr_i, 0.0, (0.5, 1.5), (0.0, 2.0), 0.0, 0.0, 0.01)
    assert len(boxes) == 1
    assert boxes[0].t_lo == pytest.approx(2.0 - math.sqrt(2.0), abs=1e-15)  # p = 0.5 there
    assert boxes[0] == Box(boxes[0].t_lo, math.inf, 0.0, 2.0, kind="robot")
    # With noise on i the window ends: P_i decays like 1 / s.
    boxes = risk.induced_region_cover(tr_i, 0.1, (0.5, 1.5), (0.0, 2.0), 0.1, 0.0, 0.01)
    assert len(boxes) == 1 and math.isfinite(boxes[0].t_hi)
    assert float(risk.zone_probability(tr_i, 0.1, (0.5, 1.5), boxes[0].t_hi)) == pytest.approx(0.01, rel=1e-6)


def test_invalid_input_is_rejected() -> None:
    tr = traj(0.0, 1.0, [(0.0, 5.0)])
    with pytest.raises(InvalidInput, match="cover"):
        risk.induced_region_cover(tr, 0.1, (1.0, 2.0), (0.0, 1.0), 0.1, 0.0, 0.01, cover="loose")
    with pytest.raises(InvalidInput, match="p_eps"):
        risk.obstacle_cover(Box(0, 1, 0, 1), 0.1, 0.0, 1.5)
    with pytest.raises(InvalidInput, match="zone"):
        risk.pair_peak(tr, 0.1, (2.0, 1.0), tr, 0.1, (0.0, 1.0))
    backwards = Trajectory((Segment(0.0, 0.0, 1.0, -1.0, 3.0),))
    with pytest.raises(InvalidInput, match="non-decreasing"):
        risk.zone_probability(backwards, 0.1, (0.0, 1.0), 1.0)


# --------------------------------------------------------------------------
# Conflict detection and the search's building blocks
# --------------------------------------------------------------------------


def _random_pair(rng: np.random.Generator) -> tuple[Trajectory, float, tuple[float, float], Trajectory, float, tuple[float, float]]:
    tr_i, tr_j = random_traj(rng), random_traj(rng)
    li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
    ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
    aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
    si = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    sj = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.15, 0.85]))
    return tr_i, si, (ai, ai + li), tr_j, sj, (aj, aj + lj)


def _dense_product(tr_i: Trajectory, si: float, zi: tuple[float, float], tr_j: Trajectory, sj: float,
                   zj: tuple[float, float]) -> float:
    t_end = max(tr_i.arrival_time, tr_j.arrival_time)
    ts = np.concatenate((np.linspace(-5.0, t_end + 20.0, 60001), np.geomspace(t_end + 20.0, 1e6, 4000)))
    dense = risk.zone_probability(tr_i, si, zi, ts) * risk.zone_probability(tr_j, sj, zj, ts)
    return float(dense.max())


def test_pair_conflict_agrees_with_pair_peak() -> None:
    rng = np.random.default_rng(11)
    found = none = near = 0
    for _ in range(120):
        tr_i, si, zi, tr_j, sj, zj = _random_pair(rng)
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
        tol = max(1e-12, 1e-5 * pk.p)
        levels = [float(10 ** rng.uniform(-6.0, -0.5))]
        if 1e-9 < pk.p < 0.999:
            # just below and just above the peak: the hard cases
            levels += [pk.p * (1.0 - 1e-3), pk.p * (1.0 + 1e-3), pk.p * 0.5, pk.p * 2.0]
            near += 1
        for level in levels:
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level)
            if pk.p > level + tol:
                assert hit is not None, (pk, level)
            if hit is None:
                none += 1
                assert pk.p <= level + tol  # pair_peak says the supremum is <= pk.p + tol
            else:
                found += 1
                assert hit.p > level
                # the same peak, within the tolerance, and attained where it says
                assert abs(hit.p - pk.p) <= max(1e-12, 1e-5 * max(hit.p, pk.p)) * 1.0001
                attained = float(risk.zone_probability(tr_i, si, zi, hit.t) * risk.zone_probability(tr_j, sj, zj, hit.t))
                assert attained == hit.p
    assert found >= 40 and none >= 40 and near >= 20


def test_pair_conflict_none_is_certified_by_brute_force() -> None:
    rng = np.random.default_rng(12)
    nones = 0
    for _ in range(60):
        tr_i, si, zi, tr_j, sj, zj = _random_pair(rng)
        dense = _dense_product(tr_i, si, zi, tr_j, sj, zj)
        for level in (float(10 ** rng.uniform(-6.0, -0.5)), dense * (1.0 + 1e-4), dense * 1.5):
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level)
            if hit is None:
                nones += 1
                assert dense <= level  # no dense sample beats a certified level
            else:
                assert hit.p > level
            if dense > level:
                assert hit is not None and hit.p >= dense * (1.0 - 1e-5)
    assert nones >= 40


def test_pair_conflict_exits_early_and_checks_its_level() -> None:
    tr_i = traj(0.0, 1.0, [(0.0, 10.0)])  # in (4, 6) during (4, 6)
    tr_j = traj(0.0, 1.0, [(0.0, 40.0)])  # in (30, 32) during (30, 32)
    assert risk.pair_conflict(tr_i, 0.1, (4.0, 6.0), tr_j, 0.1, (30.0, 32.0), 0.01) is None
    hit = risk.pair_conflict(tr_i, 0.1, (4.0, 6.0), tr_j, 0.1, (4.0, 6.0), 0.01)
    assert hit is not None and hit.p > 0.9
    # deterministic: exactly the occupancy overlap
    assert risk.pair_conflict(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (30.0, 32.0), 0.5) is None
    hit = risk.pair_conflict(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (4.5, 6.5), 0.5)
    assert hit is not None and hit.p == 1.0
    for bad in (0.0, 1.0, -0.1, float("nan")):
        with pytest.raises(InvalidInput, match="level"):
            risk.pair_conflict(tr_i, 0.1, (4.0, 6.0), tr_j, 0.1, (4.0, 6.0), bad)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_proximity_windows_hold_every_time_above_the_level() -> None:
    rng = np.random.default_rng(13)
    for _ in range(200):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.uniform(0.02, 0.9))
        level = float(10 ** rng.uniform(-12.0, -0.3))
        term = risk._make_term(tr, sigma, zone)
        lo, hi = term.proximity(level)
        t_end = tr.arrival_time
        ts = np.concatenate((np.linspace(term.t0, t_end + 30.0, 4001), np.geomspace(t_end + 30.0, 1e7, 400)))
        p = risk.zone_probability(tr, sigma, zone, ts)
        outside = (ts < lo) | (ts > hi)
        assert np.all(p[outside] <= level), (lo, hi)
        w_lo, w_hi = term.cover_window(level)
        pre = np.linspace(tr.t_start - 20.0, term.t0, 500)
        p_pre = risk.zone_probability(tr, sigma, zone, pre)
        assert np.all(p_pre[(pre < w_lo) | (pre > w_hi)] <= level)
        assert np.all(p[(ts < w_lo) | (ts > w_hi)] <= level)


def test_fast_first_reach_matches_the_reference() -> None:
    rng = np.random.default_rng(14)
    for _ in range(1500):
        tr = random_traj(rng)
        term = risk._make_term(tr, 0.3, (1.0, 2.0))
        xs = [*rng.uniform(-3.0, tr.path_length + 3.0, 6), 0.0, tr.path_length, *(s.p for s in tr.segments)]
        for x in xs:
            for strict in (True, False):
                assert term._first_reach(float(x), strict) == risk._first_reach(tr, float(x), strict)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_log_curvature_bound_holds() -> None:
    # (log P)'' along the trajectory never falls below the interval bound
    # (checked by central differences inside each interval).
    rng = np.random.default_rng(15)
    checked = 0
    for _ in range(150):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.uniform(0.05, 0.9))
        term = risk._make_term(tr, sigma, zone)
        seg = tr.segments[int(rng.integers(len(tr.segments)))]
        if seg.dt < 0.05 or seg.t_end <= term.t0 + 0.05:
            continue
        t_lo = max(seg.t, term.t0 + 0.02)
        t1 = float(rng.uniform(t_lo, seg.t_end - 0.01))
        t2 = float(min(seg.t_end, t1 + rng.uniform(1e-3, 1.0)))
        xl = np.array(term.kinematics(np.array([t1])))
        xh = np.array(term.kinematics(np.array([t2])))
        bound = float(risk._log_curvature_lower(
            np.array([zone[0]]), np.array([zone[1]]), np.array([term.t0]), np.array([t1]), np.array([t2]), xl, xh
        )[0])
        h = 1e-4 * (t2 - t1)
        ts = np.linspace(t1 + h, t2 - h, 41)
        lp = np.log(np.maximum(risk.zone_probability(tr, sigma, zone, np.concatenate((ts - h, ts, ts + h))), 1e-300))
        lm, l0, lpl = lp[:41], lp[41:82], lp[82:]
        ok = (lm > -600.0) & (lpl > -600.0)
        second = (lpl - 2.0 * l0 + lm) / (h * h)
        scale = 1e-6 * (1.0 + np.abs(l0)) / (h * h)  # rounding of the differences
        assert np.all(second[ok] >= bound - scale[ok] - 1e-6 * abs(bound)), (bound, second.min())
        checked += int(ok.sum())
    assert checked > 2000


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_quadratic_upper_bounds_the_product_inside_intervals() -> None:
    rng = np.random.default_rng(16)
    for _ in range(80):
        tr_i, _, zi, tr_j, _, zj = _random_pair(rng)
        si, sj = float(rng.uniform(0.05, 0.9)), float(rng.uniform(0.05, 0.9))
        ti, tj = risk._make_term(tr_i, si, zi), risk._make_term(tr_j, sj, zj)
        prod = risk._Product((ti, tj))
        t_lo = max(ti.t0, tj.t0) + 0.01
        edges = np.sort(rng.uniform(t_lo, t_lo + 15.0, 30))
        # keep intervals within one segment of each trajectory
        cuts = np.array(sorted({*ti.breakpoints(), *tj.breakpoints()}))
        lo, hi = edges[:-1], edges[1:]
        same = np.searchsorted(cuts, lo, side="right") == np.searchsorted(cuts, hi, side="left")
        lo, hi = lo[same], hi[same]
        if lo.size == 0:
            continue
        ub = prod.refine(prod.feat(lo), prod.feat(hi))
        rect = prod.upper(prod.feat(lo), prod.feat(hi))
        for k in range(lo.size):
            ts = np.linspace(lo[k], hi[k], 401)
            f = prod.value(prod.feat(ts))
            assert float(f.max()) <= float(rect[k]) * (1 + 1e-12) + 1e-300
            if np.isfinite(ub[k]):
                assert float(f.max()) <= float(ub[k]) * (1 + 1e-9) + 1e-300


def test_touching_by_round_off_is_not_a_conflict() -> None:
    # j is in (2, 3) during t in (2, 3); i enters its zone 4e-15 s before j
    # leaves: an exact corner touch, as the planner makes, plus round-off.
    tr = traj(0.0, 1.0, [(0.0, 10.0)])
    zone_i = (3.0 - 4e-15, 10.0)
    assert risk.pair_peak(tr, 0.0, zone_i, tr, 0.0, (2.0, 3.0)).p == 0.0
    assert risk.pair_conflict(tr, 0.0, zone_i, tr, 0.0, (2.0, 3.0), 0.01) is None
    # a real overlap of 1e-3 s is still a conflict
    zone_i = (3.0 - 1e-3, 10.0)
    assert risk.pair_peak(tr, 0.0, zone_i, tr, 0.0, (2.0, 3.0)).p == 1.0
    assert risk.pair_conflict(tr, 0.0, zone_i, tr, 0.0, (2.0, 3.0), 0.01) is not None
    # covers stay exact: i's window is its exact occupancy
    assert risk.active_windows(tr, 0.0, zone_i, 0.01) == [(3.0 - 1e-3, 10.0)]


def test_exceed_window_contains_every_time_above_the_level() -> None:
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(200):
        tr = random_traj(rng)
        sigma = float(rng.choice([0.0, 0.05, 0.3, 0.9]))
        a = float(rng.uniform(0.0, 15.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        level = float(10 ** rng.uniform(-4, -1))
        lo, hi = risk.exceed_window(tr, sigma, zone, level)
        ts = np.linspace(tr.t_start - 2.0, tr.arrival_time + 40.0, 4001)
        p = risk.zone_probability(tr, sigma, zone, ts)
        if sigma == 0.0:
            # the pair-check tolerance: a noiseless robot is inside only 1e-6 m past the edge
            q = tr.position(ts)
            p = ((q > zone[0] + 1e-6) & (q < zone[1] - 1e-6)).astype(float)
        above = ts[p > level]
        checked += above.size
        assert np.all((above >= lo) & (above <= hi)), (sigma, zone, level, lo, hi, above.min(), above.max())
    assert checked > 1000
    with pytest.raises(InvalidInput, match="level"):
        risk.exceed_window(tr, 0.1, (1.0, 2.0), 1.5)
