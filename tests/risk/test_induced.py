"""pvtplan.risk.induced: covers of the region one robot's plan forbids to another (eq. 12-15).

Covers are checked against brute force on fine (t, q) grids: every grid point
of the exact forbidden region must lie inside some box. The region is
evaluated here from the model's definition (risk_cases.ref_prob for i, j's
drift at (t, q) by its clock), not by risk. Boxes are open; the check allows
a slack of 1e-9 (relative) at box edges for rounding of the brute-force
probability itself. A robot j that stays on the time clock may be parked at
its goal L with any drift up to s_j(t): the line q = L is checked apart,
with the supremum over that drift taken on a dense grid of drifts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from risk_cases import MODELS, area, inside_any, random_model, random_traj, ref_prob, traj
from scipy.special import ndtr

from pvtplan import risk
from pvtplan.model import Box, Trajectory
from pvtplan.risk import PAPER, RobotModel


def _prob(q: np.ndarray, s: np.ndarray, zone: tuple[float, float]) -> np.ndarray:
    with np.errstate(all="ignore"):
        p = ndtr((zone[1] - q) / s) - ndtr((zone[0] - q) / s)
    return np.where(s > 0.0, np.maximum(p, 0.0), ((zone[0] < q) & (q < zone[1])).astype(float))


def ref_region(tr_i: Trajectory, si: float, zi: tuple[float, float], mi: RobotModel, zj: tuple[float, float],
               sj: float, t0_j: float, mj: RobotModel, p_eps: float, ts: np.ndarray, qs: np.ndarray) -> np.ndarray:
    """{(t, q) : P_i(t) P_j(q; t) > p_eps} by the definition (j not parked)."""
    mask = np.zeros((ts.size, qs.size), dtype=bool)
    p_i = ref_prob(tr_i, si, zi, ts, mi)
    rows = p_i > p_eps  # P_j <= 1: nothing elsewhere
    if not mj.present:
        rows &= ts >= t0_j
    if not rows.any():
        return mask
    t_r = ts[rows]
    if mj.noise == "distance":
        s_j = np.broadcast_to(sj * np.sqrt(np.maximum(qs, 0.0))[None, :], (t_r.size, qs.size))
    else:
        s_j = np.broadcast_to(sj * np.sqrt(np.maximum(t_r - t0_j, 0.0))[:, None], (t_r.size, qs.size))
    mask[rows] = p_i[rows][:, None] * _prob(np.broadcast_to(qs[None, :], s_j.shape), s_j, zj) > p_eps
    return mask


def ref_parked(tr_i: Trajectory, si: float, zi: tuple[float, float], mi: RobotModel, zj: tuple[float, float],
               sj: float, t0_j: float, length_j: float, p_eps: float, ts: np.ndarray,
               arrive_j: float | None = None) -> np.ndarray:
    """Times at which j, parked at L since some arrival t_a in [arrive_j, t)
    (so with a drift sj sqrt(t_a - t0_j)), conflicts with i."""
    arrive = t0_j if arrive_j is None else arrive_j
    p_i = ref_prob(tr_i, si, zi, ts, mi)
    s_top = sj * np.sqrt(np.maximum(ts - t0_j, 0.0))
    s_min = sj * math.sqrt(arrive - t0_j)
    frac = np.linspace(0.0, 1.0, 400)[None, :]
    ss = np.maximum(s_min + (s_top[:, None] - s_min) * frac, 1e-12)
    best = _prob(np.full(ss.shape, length_j), ss, zj).max(axis=1)
    return (p_i * best > p_eps) & (ts > arrive)


def _grid_for(tr_i: Trajectory, zone_j: tuple[float, float], boxes: list[Box], extra_q: float
              ) -> tuple[np.ndarray, np.ndarray]:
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
    nonempty = parked = 0
    for case in range(48):
        tr_i = random_traj(rng)
        li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        zi, zj = (ai, ai + li), (10.0, 10.0 + lj)
        si = float(rng.choice([0.0, rng.uniform(0.0, 0.9)], p=[0.2, 0.8]))
        sj = float(rng.choice([0.0, rng.uniform(0.0, 0.9)], p=[0.2, 0.8]))
        t0_j = float(rng.uniform(-2.0, 6.0))
        p_eps = float(10 ** rng.uniform(-4.0, -1.0))
        mi, mj = MODELS[case % len(MODELS)], random_model(rng)
        length_j = float(rng.choice([rng.uniform(10.0, 10.0 + lj), rng.uniform(10.0 + lj, 20.0 + lj)]))
        arrive_j = t0_j + float(rng.choice([0.0, rng.uniform(0.0, 10.0)]))
        kw = dict(model_i=mi, model_j=mj, length_j=length_j, arrive_j=arrive_j)
        safe = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="safe", source="i", **kw)
        tight = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="tight", pieces=5, **kw)
        extra = max([b.p_hi - zj[1] for b in safe] + [0.0]) + 2.0
        ts, qs = _grid_for(tr_i, zj, safe, extra)
        mask = ref_region(tr_i, si, zi, mi, zj, sj, t0_j, mj, p_eps, ts, qs)
        # risk's own brute force (for plots) is the same region
        same = risk.exact_forbidden(tr_i, si, zi, zj, sj, t0_j, p_eps, ts[::7], qs, model_i=mi, model_j=mj)
        assert np.mean(same != mask[::7]) < 1e-3  # (rounding at the edges of a noiseless occupancy)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        for boxes in (safe, tight):
            assert np.all(inside_any(boxes, tt[mask], qq[mask])), f"case {case}"
            assert all(b.kind == "robot" for b in boxes)
            if mj.stays and mj.noise == "time" and sj > 0.0:
                t_park = ts[ref_parked(tr_i, si, zi, mi, zj, sj, t0_j, length_j, p_eps, ts, arrive_j)]
                assert np.all(inside_any(boxes, t_park, np.full(t_park.size, length_j))), f"case {case} parked"
                parked += t_park.size > 0
        assert all(b.source == "i" for b in safe)
        windows = risk.active_windows(tr_i, si, zi, p_eps, model=mi)
        if not mj.present:
            windows = [(max(lo, t0_j), hi) for lo, hi in windows if hi > t0_j]
        thick = [b for b in safe if b.p_hi - b.p_lo > 1e-3]
        # Safe boxes span exactly the active windows, and are not loose: the
        # half-width is within the stated tolerance of max h(t) over the box.
        assert {(b.t_lo, b.t_hi) for b in thick} <= set(windows)
        if mj.noise == "time":
            for b in thick:
                if b.t_hi - b.t_lo < 1e3 and math.isfinite(b.t_lo):
                    fine = np.linspace(b.t_lo, b.t_hi, 5001)[1:-1]
                    r = p_eps / risk.zone_probability(tr_i, si, zi, fine, model=mi)
                    h = risk.region_half_width(risk.drift_std(sj, fine, t0_j), r, lj)
                    half = 0.5 * (b.p_hi - b.p_lo)
                    assert float(h.max()) - 1e-9 <= half <= float(h.max()) * (1 + 1e-3) + 1e-3
        assert area([b for b in tight if math.isfinite(area([b]))]) <= area(
            [b for b in safe if math.isfinite(area([b]))]
        ) * (1 + 1e-9) + 1e-9
        nonempty += bool(mask.any())
    assert nonempty >= 24 and parked >= 2


def test_distance_clock_covers_are_the_superlevel_sets() -> None:
    # j's drift depends on its position alone, so the region over a time piece
    # is one set of positions: every cover (the paper's too) contains it on a
    # fine grid, and is no wider than that set at the piece's peak of P_i.
    rng = np.random.default_rng(51)
    mj = RobotModel("distance", "present", "stay")
    checked = 0
    for case in range(24):
        tr_i = random_traj(rng)
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        zi = (ai, ai + float(rng.uniform(1.0, 4.0)))
        aj = float(rng.uniform(-1.0, 8.0))
        zj = (aj, aj + float(rng.uniform(1.0, 4.0)))
        si, sj = float(rng.uniform(0.05, 0.8)), float(rng.uniform(0.05, 0.8))
        mi, p_eps = random_model(rng), float(10 ** rng.uniform(-4.0, -1.0))
        covers = {c: risk.induced_region_cover(tr_i, si, zi, zj, sj, 1.0, p_eps, cover=c, model_i=mi, model_j=mj)
                  for c in ("paper", "safe", "tight")}
        ends = [e for boxes in covers.values() for b in boxes for e in (b.t_lo, b.t_hi) if math.isfinite(e)]
        ts = np.concatenate((np.linspace(tr_i.t_start - 5.0, tr_i.arrival_time + 5.0, 800), ends))
        qs = np.linspace(zj[0] - 12.0, zj[1] + 12.0, 1601)
        step = qs[1] - qs[0]
        mask = ref_region(tr_i, si, zi, mi, zj, sj, 1.0, mj, p_eps, ts, qs)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        s_j = sj * np.sqrt(np.maximum(qs, 0.0))
        for cover, boxes in covers.items():
            assert np.all(inside_any(boxes, tt[mask], qq[mask])), f"case {case} {cover}"
            for b in boxes:
                fine = np.linspace(max(b.t_lo, ts[0]), min(b.t_hi, ts[-1]), 20001)
                top = float(ref_prob(tr_i, si, zi, fine, mi).max())
                if top <= p_eps:
                    continue
                cols = np.flatnonzero(_prob(qs, s_j, zj) > p_eps / top)
                # exact but for the grids: the ends of the set at the piece's peak
                assert b.p_lo >= qs[cols[0]] - step - 1e-3 and b.p_hi <= qs[cols[-1]] + step + 1e-3, (case, b)
                checked += 1
    assert checked >= 40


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
    # Robot i enters its zone and waits inside for 200 s: P_i peaks right
    # after it enters and then slowly decays as s_i grows, but s_j keeps
    # growing, so the forbidden region keeps widening after the peak. The
    # paper takes the width at the peak only.
    tr_i = traj(0.0, 2.0, [(-1.0, 2.0), (0.0, 200.0), (1.0, 1.0)])  # waits at p = 2, inside (1, 3)
    zi, zj = (1.0, 3.0), (0.0, 2.0)
    si, sj, t0_j, p_eps = 0.05, 0.5, 0.0, 0.01
    paper = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="paper")
    safe = risk.induced_region_cover(tr_i, si, zi, zj, sj, t0_j, p_eps, cover="safe")
    assert len(paper) == 1 and len(safe) == 1
    ts = np.linspace(0.0, 200.0, 4001)
    qs = np.linspace(-15.0, 17.0, 1601)
    mask = ref_region(tr_i, si, zi, PAPER, zj, sj, t0_j, PAPER, p_eps, ts, qs)
    tt, qq = np.meshgrid(ts, qs, indexing="ij")
    outside_paper = ~inside_any(paper, tt[mask], qq[mask])
    assert outside_paper.any()  # the brute force finds forbidden points the paper box misses
    assert np.all(inside_any(safe, tt[mask], qq[mask]))
    assert safe[0].p_hi > paper[0].p_hi + 0.5


def test_two_separate_active_windows_give_two_safe_boxes() -> None:
    # i passes its zone (10, 12) at 2 m/s and stops 2 m past it, then waits.
    # P_i drops after it leaves, then rises again as s_i grows (time clock)
    # and the Gaussian reaches back into the zone, then decays: two windows.
    tr_i = traj(0.0, 2.0, [(0.0, 6.5), (-2.0, 1.0), (0.0, 100.0), (1.0, 1.0)])  # waits at p = 14 from t = 7.5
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
    # on the distance clock the drift stands still while i waits: one window
    dist = RobotModel("distance", "absent", "leave")
    assert len(risk.active_windows(tr_i, si, zi, p_eps, model=dist)) == 1


def test_robot_parked_in_its_zone_forbids_it_forever() -> None:
    tr_i = traj(0.0, 1.0, [(-0.5, 2.0)])  # p = t - t^2/4: stops at p = 1 inside (0.5, 1.5) at t = 2
    stay = RobotModel("time", "absent", "stay")
    boxes = risk.induced_region_cover(tr_i, 0.0, (0.5, 1.5), (0.0, 2.0), 0.0, 0.0, 0.01, model_i=stay)
    assert len(boxes) == 1
    assert boxes[0].t_lo == pytest.approx(2.0 - math.sqrt(2.0), abs=1e-15)  # p = 0.5 there
    assert boxes[0] == Box(boxes[0].t_lo, math.inf, 0.0, 2.0, kind="robot")
    # with noise its drift is frozen once parked: still forever
    boxes = risk.induced_region_cover(tr_i, 0.1, (0.5, 1.5), (0.0, 2.0), 0.1, 0.0, 0.01, model_i=stay)
    assert len(boxes) == 1 and boxes[0].t_hi == math.inf
    # the paper's robot is gone once it arrives: the window ends at t = 2
    boxes = risk.induced_region_cover(tr_i, 0.1, (0.5, 1.5), (0.0, 2.0), 0.1, 0.0, 0.01)
    assert len(boxes) == 1 and boxes[0].t_hi == 2.0


def test_present_robot_at_its_start_forbids_the_zone_before_it_starts() -> None:
    # i stands at p = 0 inside its zone (-1, 1) until it starts at t = 10
    tr_i = traj(10.0, 0.0, [(1.0, 4.0)])
    present = RobotModel("time", "present", "leave")
    boxes = risk.induced_region_cover(tr_i, 0.3, (-1.0, 1.0), (5.0, 7.0), 0.2, 0.0, 0.01, model_i=present,
                                      model_j=present)
    assert boxes and boxes[0].t_lo == -math.inf and boxes[0].t_hi > 10.0
    assert not risk.induced_region_cover(tr_i, 0.3, (-1.0, 1.0), (5.0, 7.0), 0.2, 0.0, 0.01)[0].t_lo < 10.0
    # a j that is absent until t = 4 is forbidden nothing before then
    late_j = RobotModel("time", "absent", "leave")
    boxes = risk.induced_region_cover(tr_i, 0.3, (-1.0, 1.0), (5.0, 7.0), 0.2, 4.0, 0.01, model_i=present,
                                      model_j=late_j)
    assert boxes[0].t_lo == 4.0


def test_parking_boxes_keep_a_staying_robot_off_its_goal() -> None:
    # j's goal L = 10 is the centre of its zone (8.5, 11.5): parked there it
    # conflicts with i whenever i is in its zone, whatever drift j arrived with.
    tr_i = traj(0.0, 1.0, [(0.0, 40.0)])  # in (19, 22) during (19, 22)
    stay = RobotModel("time", "absent", "stay")
    boxes = risk.induced_region_cover(tr_i, 0.2, (19.0, 22.0), (8.5, 11.5), 0.3, 0.0, 0.01, model_j=stay,
                                      length_j=10.0)
    thin = [b for b in boxes if b.p_hi - b.p_lo < 1e-3]
    assert len(thin) == 1 and thin[0].p_lo < 10.0 < thin[0].p_hi
    window = risk.active_windows(tr_i, 0.2, (19.0, 22.0), 0.01)[0]
    assert thin[0].t_lo == pytest.approx(window[0], abs=1e-9) and thin[0].t_hi == pytest.approx(window[1], abs=1e-9)
    # j cannot be parked before it can arrive, nor with less drift than then:
    # the box starts no earlier, and with the drift of a late earliest
    # arrival (L at the zone's centre, P falls with the drift) it is shorter
    late = risk.induced_region_cover(tr_i, 0.2, (19.0, 22.0), (8.5, 11.5), 0.3, 0.0, 0.01, model_j=stay,
                                     length_j=10.0, arrive_j=20.0)
    thin_late = [b for b in late if b.p_hi - b.p_lo < 1e-3]
    assert len(thin_late) == 1 and thin_late[0].t_lo >= 20.0 - 1e-12
    assert thin_late[0].t_hi - thin_late[0].t_lo < thin[0].t_hi - thin[0].t_lo
    ts = np.linspace(0.0, 40.0, 40001)
    need = ts[ref_parked(tr_i, 0.2, (19.0, 22.0), PAPER, (8.5, 11.5), 0.3, 0.0, 10.0, 0.01, ts, 20.0)]
    assert need.size and np.all(inside_any(thin_late, need, np.full(need.size, 10.0)))
    # a goal far from the zone needs none; a robot that leaves needs none
    assert all(b.p_hi - b.p_lo > 1e-3 for b in risk.induced_region_cover(
        tr_i, 0.2, (19.0, 22.0), (8.5, 11.5), 0.3, 0.0, 0.01, model_j=stay, length_j=40.0))
    assert all(b.p_hi - b.p_lo > 1e-3 for b in risk.induced_region_cover(
        tr_i, 0.2, (19.0, 22.0), (8.5, 11.5), 0.3, 0.0, 0.01, length_j=10.0))
    with pytest.raises(risk.InvalidInput if hasattr(risk, "InvalidInput") else ValueError, match="length_j"):
        risk.induced_region_cover(tr_i, 0.2, (19.0, 22.0), (8.5, 11.5), 0.3, 0.0, 0.01, model_j=stay)
