"""pvtplan.risk.obstacles: covers of known obstacles against brute force (paper eq. 4-8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from risk_cases import area, inside_any

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Box
from pvtplan.risk import RobotModel


def test_obstacle_sigma_zero_is_unchanged() -> None:
    box = Box(2.0, 5.0, 3.0, 4.0, kind="obstacle", source="x")
    for cover in ("paper", "safe", "tight"):
        assert risk.obstacle_cover(box, 0.0, 0.0, 0.01, cover=cover) == [box]
        assert risk.obstacle_cover(box, 0.0, 0.0, 0.01, cover=cover, model=RobotModel("distance", "present",
                                                                                      "stay")) == [box]
    # Entirely before the robot's start there is no drift either (time clock).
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



def test_distance_clock_obstacle_cover_is_one_exact_box() -> None:
    # the drift depends on the position alone: every cover is the window times
    # the hull of {q : P(q) > p_eps} and of the obstacle, checked on a fine grid
    rng = np.random.default_rng(8)
    dist = RobotModel("distance", "present", "stay")
    for _ in range(30):
        t_lo = float(rng.uniform(-2.0, 20.0))
        p_lo = float(rng.uniform(-1.0, 30.0))
        box = Box(t_lo, t_lo + float(rng.uniform(0.2, 30.0)), p_lo, p_lo + float(rng.uniform(0.2, 5.0)))
        sigma, p_eps = float(rng.uniform(0.02, 1.0)), float(10 ** rng.uniform(-4.0, -1.0))
        covers = [risk.obstacle_cover(box, sigma, 0.0, p_eps, cover=c, model=dist) for c in ("paper", "safe", "tight")]
        assert covers[0] == covers[1] == covers[2] and len(covers[0]) == 1
        got = covers[0][0]
        assert (got.t_lo, got.t_hi) == (box.t_lo, box.t_hi) and got.p_lo <= box.p_lo and got.p_hi >= box.p_hi
        qs = np.linspace(box.p_lo - 20.0, box.p_hi + 20.0, 40001)
        s = sigma * np.sqrt(np.maximum(qs, 0.0))
        p = risk.prob_inside(qs, s, box.p_lo, box.p_hi)
        inside = qs[p > p_eps]
        step = qs[1] - qs[0]
        if inside.size:
            assert got.p_lo <= inside[0] and got.p_hi >= inside[-1]
            assert got.p_lo >= min(inside[0], box.p_lo) - step - 1e-6
            assert got.p_hi <= max(inside[-1], box.p_hi) + step + 1e-6
        mask = risk.obstacle_forbidden(box, sigma, 0.0, p_eps, np.linspace(box.t_lo, box.t_hi, 50), qs[::20],
                                       model=dist)
        assert mask.any() == bool(inside.size)


def test_staying_robot_gets_a_parking_box_on_the_time_clock() -> None:
    # the obstacle holds the goal L = 10 from t = 5 to 40: parked there with
    # any drift it arrived with, the robot would be hit
    box = Box(5.0, 40.0, 9.0, 11.0)
    stay = RobotModel("time", "absent", "stay")
    boxes = risk.obstacle_cover(box, 0.3, 0.0, 0.01, model=stay, length=10.0)
    thin = [b for b in boxes if b.p_hi - b.p_lo < 1e-3]
    assert len(thin) == 1 and thin[0].p_lo < 10.0 < thin[0].p_hi and (thin[0].t_lo, thin[0].t_hi) == (5.0, 40.0)
    # a goal 3 m past the obstacle: only once the drift can reach back (s(t) above s_a)
    boxes = risk.obstacle_cover(box, 0.3, 0.0, 0.01, model=stay, length=14.0)
    thin = [b for b in boxes if b.p_hi - b.p_lo < 1e-3]
    assert len(thin) == 1 and 5.0 < thin[0].t_lo < 40.0
    ss = 0.3 * np.sqrt(np.linspace(thin[0].t_lo * 0.999, 0.0, 2000))  # all drifts it could have had earlier
    assert np.all(risk.prob_inside(14.0, ss, 9.0, 11.0) <= 0.01 * (1 + 1e-9))
    s_top = 0.3 * math.sqrt(thin[0].t_lo * 1.01)
    assert float(np.max(risk.prob_inside(14.0, np.linspace(1e-6, s_top, 4000), 9.0, 11.0))) > 0.01
    # it cannot be parked before its earliest arrival (here 20 s), with less drift than then
    late = [b for b in risk.obstacle_cover(box, 0.3, 0.0, 0.01, model=stay, length=14.0, arrive=30.0)
            if b.p_hi - b.p_lo < 1e-3]
    assert len(late) == 1 and late[0].t_lo == 30.0
    # far away: never; and a robot that leaves never parks
    assert all(b.p_hi - b.p_lo > 1e-3 for b in risk.obstacle_cover(box, 0.3, 0.0, 0.01, model=stay, length=60.0))
    assert risk.obstacle_cover(box, 0.3, 0.0, 0.01, length=10.0) == risk.obstacle_cover(box, 0.3, 0.0, 0.01)
    with pytest.raises(InvalidInput, match="length"):
        risk.obstacle_cover(box, 0.3, 0.0, 0.01, model=stay)
