"""Core data: Trajectory evaluation and its before/after conventions."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pvtplan import InvalidInput, Segment, Trajectory


def test_at_matches_segment_ends_and_is_vectorised() -> None:
    tr = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.5), Segment(1.5, 2.25, 3.0, 0.0, 2.0)))
    p, v, a = tr.at(np.array([0.0, 0.75, 1.5, 2.5, 3.5]))
    assert p == pytest.approx([0.0, 0.5625, 2.25, 5.25, 8.25])
    assert v == pytest.approx([0.0, 1.5, 3.0, 3.0, 3.0])
    assert tr.arrival_time == 3.5 and tr.path_length == pytest.approx(8.25)
    assert tr.at(2.0)[0].shape == ()


def test_before_start_and_after_arrival() -> None:
    waits = Trajectory((Segment(1.0, 0.0, 0.0, 1.0, 2.0),))
    moves = Trajectory((Segment(1.0, 0.0, 1.0, -0.5, 2.0),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no inf * 0 anywhere
        # clamped (docs/model.md section 2): at rest at p = 0 before the start,
        # at rest at p = L after the arrival, whatever the speeds at the ends
        p, v, a = waits.at([-math.inf, 0.0, 3.0, 5.0, math.inf])
        assert list(p) == [0.0, 0.0, 2.0, 2.0, 2.0]
        assert list(v) == [0.0, 0.0, 2.0, 0.0, 0.0] and list(a) == [0.0, 0.0, 1.0, 0.0, 0.0]
        p, v, _ = moves.at([-math.inf, 0.0, 1.0, 3.0, math.inf])
        assert list(p) == [0.0, 0.0, 0.0, 1.0, 1.0]
        assert list(v) == [0.0, 0.0, 1.0, 0.0, 0.0]


def test_empty_trajectory_is_rejected() -> None:
    with pytest.raises(InvalidInput, match="at least one segment"):
        Trajectory(())


# --------------------------------------------------------------------------
# one-line reprs: a plan holds dozens of segments per robot


def _many_segments(n: int, t0: float = 0.0) -> Trajectory:
    segs, t, p = [], t0, 0.0
    for _ in range(n):
        segs.append(Segment(t, p, 1.0, 0.0, 0.5))
        t, p = t + 0.5, p + 0.5
    return Trajectory(tuple(segs))


def test_trajectory_repr_is_one_short_line() -> None:
    tr = _many_segments(200, t0=2.0)
    r = repr(tr)
    assert "\n" not in r and len(r) < 120 and "Segment" not in r
    assert r.startswith("Trajectory(") and f"segments={len(tr.segments)}" in r
    assert f"arrival_time={tr.arrival_time:.6g}" in r and f"path_length={tr.path_length:.6g}" in r


def test_plan_and_scenario_reprs_name_what_a_reader_looks_for() -> None:
    from pvtplan.model import Plan, Robot, Safety, Scenario

    trajs = {f"r{k}": _many_segments(50 + k) for k in range(8)}
    plan = Plan("fig1", "pcbs", "solved", trajs)
    r = repr(plan)
    assert "\n" not in r and len(r) < 120 and "Segment" not in r
    assert r == f"Plan(scenario='fig1', method='pcbs', status='solved', robots=8, makespan={plan.makespan:.6g})"
    failed = Plan("fig1", "prior", "infeasible", reason="robot 'r3': no collision-free motion reaches the goal " * 3)
    r = repr(failed)
    assert "status='infeasible'" in r and "robots=0" in r and "makespan" not in r
    assert "reason=\"robot 'r3': no collision-free" in r and r.endswith('...")') and len(r) < 160  # cut short

    robots = tuple(Robot(f"r{k}", ((0.0, k), (70.0, k))) for k in range(30))
    sc = Scenario(robots, safety=Safety(p_eps=0.05, cover="tight"), horizon=40.0, name="lanes")
    r = repr(sc)
    assert "\n" not in r and len(r) < 140 and "Robot(" not in r
    for part in ("name='lanes'", "robots=30", "obstacles=0", "p_eps=0.05", "cover='tight'", "horizon=40"):
        assert part in r
