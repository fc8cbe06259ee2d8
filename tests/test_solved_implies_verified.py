"""Property: a plan that ``plan`` calls solved (under a certified cover)
passes :func:`pvtplan.verify.verify_plan` (docs/model.md section 4: "With
``safe`` or ``tight``, ``solved`` means ``verify`` accepts the plan").

Random 2-4 robot fleets on crossing lanes, drawn by hypothesis (derandomized,
so a run is reproducible): late starters, robots present or absent before
their start, staying at or leaving their goal, either noise clock, some with
a speed limit on part of their path, with known
obstacles beyond the goal (closed until further notice or not), just before
the goal while the robot would park there, and over the goal for a while (a
robot that stays must wait for it). The default run is small; the marked-slow
one draws ten times as many fleets. The fleets with speed limits (and turn
speeds) run in their own tests.

verify shares no code with the planner, so a failure here is a disagreement
between the two readings of the model: the message names the scenario and
every violation.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pvtplan.coordinate import plan
from pvtplan.model import KnownObstacle, Robot, Safety, Scenario, SpeedLimit
from pvtplan.verify import verify_plan

SIDE = 30.0  # the square's side, m
LANES = (10.0, 20.0)  # the lanes' offsets, m: each horizontal lane crosses each vertical one


@st.composite
def fleets(draw: st.DrawFn, with_speed_limits: bool = False) -> Scenario:
    """A fleet on a 30 x 30 m square: robots 0 and 2 on the horizontal lanes,
    1 and 3 on the vertical ones, each driven either way, starting at the
    square's edge or next to a crossing (where a robot that is present stands
    in the others' way) and ending at the far edge or next to a crossing
    (where a robot that stays parks in the others' way)."""
    n = draw(st.integers(2, 4), label="robots")
    robots: list[Robot] = []
    obstacles: list[KnownObstacle] = []
    for k in range(n):
        lane = LANES[k // 2]
        s0 = draw(st.one_of(st.just(0.0), st.floats(8.0, 12.0)), label="start")
        s1 = draw(st.one_of(st.just(SIDE), st.floats(18.0, 22.0)), label="goal")
        ends = ((s0, lane), (s1, lane)) if k % 2 == 0 else ((lane, s0), (lane, s1))
        if draw(st.booleans()):
            ends = (ends[1], ends[0])
        t_start = draw(st.one_of(st.just(0.0), st.floats(0.0, 4.0), st.floats(15.0, 40.0)), label="t_start")
        fields: dict[str, Any] = {
            "sigma": draw(st.one_of(st.just(0.0), st.floats(0.02, 0.3)), label="sigma"),
            "t_start": t_start,
            "at_start": draw(st.sampled_from(["present", "absent", "station"])),
            "at_goal": draw(st.sampled_from(["stay", "leave"])),
            "noise": draw(st.sampled_from(["time", "distance"])),
            "turn_speed": None,
            "speed_limits": draw(_speed_limits(abs(s1 - s0))) if with_speed_limits else (),
        }
        rid = f"r{k}"
        robots.append(Robot(rid, ends, **fields))
        obstacles += draw(_obstacles(rid, s1 - s0, t_start))
    p_eps = draw(st.sampled_from([0.01, 0.05, 0.1]), label="p_eps")
    cover = draw(st.sampled_from(["safe", "tight"]), label="cover")
    return Scenario(tuple(robots), tuple(obstacles), Safety(p_eps=p_eps, cover=cover), name="property")


@st.composite
def _speed_limits(draw: st.DrawFn, length: float) -> tuple[SpeedLimit, ...]:
    """None, or one slow stretch somewhere on the path."""
    if not draw(st.booleans(), label="speed limit"):
        return ()
    lo = draw(st.floats(0.0, length - 2.0))
    hi = min(length, lo + draw(st.floats(1.0, 6.0)))
    return (SpeedLimit(lo, hi, draw(st.floats(0.5, 2.5), label="v_max")),)


@st.composite
def _obstacles(draw: st.DrawFn, rid: str, length: float, t_start: float) -> list[KnownObstacle]:
    out: list[KnownObstacle] = []
    for _ in range(draw(st.integers(0, 2), label="obstacles")):
        kind = draw(st.sampled_from(["beyond", "before_goal", "over_goal"]), label="kind")
        t0 = t_start + draw(st.floats(0.0, 25.0), label="t0")
        if kind == "beyond":  # past the goal: reached only by drift, also while parked
            lo = length + draw(st.floats(0.3, 2.0))
            t1 = draw(st.one_of(st.just(math.inf), st.floats(t0 + 1.0, t0 + 60.0)), label="t1")
            out.append(KnownObstacle(rid, (lo, lo + 3.0), (t0, t1)))
        elif kind == "before_goal":  # the robot parks just past it while it is there
            hi = length - draw(st.floats(0.3, 2.0))
            t1 = draw(st.one_of(st.just(math.inf), st.floats(t0 + 1.0, t0 + 60.0)), label="t1")
            out.append(KnownObstacle(rid, (hi - 2.0, hi), (t0, t1)))
        else:  # over the goal for a while: a robot that stays must arrive after it
            out.append(KnownObstacle(rid, (length - 1.0, length + 1.0), (t0, t0 + draw(st.floats(1.0, 15.0)))))
    return out


def _check(scenario: Scenario, method: str) -> None:
    result = plan(scenario, method=method, time_limit=10.0, node_limit=300)
    if not result.solved:
        return
    report = verify_plan(scenario, result)
    assert report.ok, (
        f"{method} solved {scenario!r} but verify found: "
        + "; ".join(v.message for v in report.violations)
        + f"\nrobots: {[(r.id, r.path, r.sigma, r.t_start, r.at_start, r.at_goal, r.noise) for r in scenario.robots]}"
        + f"\nobstacles: {[(o.robot, o.p, o.t) for o in scenario.obstacles]}"
    )


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=fleets(), method=st.sampled_from(["pcbs", "prior"]))
def test_solved_implies_verified(scenario: Scenario, method: str) -> None:
    _check(scenario, method)


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=fleets(with_speed_limits=True), method=st.sampled_from(["pcbs", "prior"]))
def test_solved_implies_verified_with_speed_limits(scenario: Scenario, method: str) -> None:
    _check(scenario, method)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=fleets(), method=st.sampled_from(["pcbs", "prior"]))
def test_solved_implies_verified_many(scenario: Scenario, method: str) -> None:
    _check(scenario, method)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=fleets(with_speed_limits=True), method=st.sampled_from(["pcbs", "prior"]))
def test_solved_implies_verified_many_with_speed_limits(scenario: Scenario, method: str) -> None:
    _check(scenario, method)
