"""pvtplan.risk.induced: covers of the region one robot's plan forbids to another (eq. 12-15).

Covers are checked against brute force on fine (t, q) grids: every grid point
of the exact forbidden region must lie inside some box. Boxes are open; the
check allows a slack of 1e-9 (relative) at box edges for rounding of the
brute-force probability itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from risk_cases import area, inside_any, random_traj, traj

from pvtplan import risk
from pvtplan.model import Box, Trajectory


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

