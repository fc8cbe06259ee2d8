"""Multi-robot coordination: P-CBS and prioritized planning."""

from __future__ import annotations

import itertools
import math
import re
import time
from typing import Any

import numpy as np
import pytest

from pvtplan import Box, Limits, Robot, Safety, Scenario
from pvtplan.coordinate import plan
from pvtplan.coordinate.prioritized import default_order
from pvtplan.errors import InvalidInput
from pvtplan.scenarios import PAPER_MODEL, grid, random_crossings
from pvtplan.single import plan_motion

LIM = Limits(0.0, 3.0, -3.0, 2.0)


def _cross(v_h: float = 0.0, v_v: float = 0.0, sigma: float = 0.0, p_eps: float = 0.01) -> Scenario:
    """Two robots crossing at (35, 35), the paper's robots (absent before their
    start, gone at their goal), so that the references below are plain
    single-robot plans."""
    return Scenario(
        robots=(
            Robot("h", ((0.0, 35.0), (70.0, 35.0)), limits=LIM, v_start=(v_h, v_h), sigma=sigma, **PAPER_MODEL),
            Robot("v", ((35.0, 70.0), (35.0, 0.0)), limits=LIM, v_start=(v_v, v_v), sigma=sigma, **PAPER_MODEL),
        ),
        safety=Safety(p_eps=p_eps, cover="safe", zones="geometric"),
        name="cross",
    )


def _first_time_at(traj, p: float) -> float:
    """Earliest t with traj position >= p, by bisection on the monotone position."""
    lo, hi = traj.t_start, traj.arrival_time
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(traj.position(mid)) >= p:
            hi = mid
        else:
            lo = mid
    return hi


def _yield_order_reference(first: str, second: str, scenario: Scenario) -> tuple[float, float]:
    """sigma = 0 by hand: ``first`` drives freely; ``second`` avoids the zone
    (35 -+ 1.5 on its path) while ``first`` is inside its own zone."""
    r1, r2 = scenario.robot(first), scenario.robot(second)
    t1 = plan_motion(r1.path_length, r1.limits, v_start=r1.v_start)
    enter, leave = _first_time_at(t1, 33.5), _first_time_at(t1, 36.5)
    t2 = plan_motion(r2.path_length, r2.limits, [Box(enter, leave, 33.5, 36.5)], v_start=r2.v_start)
    arr = (t1.arrival_time, t2.arrival_time)
    return max(arr), sum(arr)


@pytest.mark.parametrize("v_h,v_v", [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (3.0, 1.5)])
def test_two_robots_pcbs_is_better_of_the_two_yield_orders(v_h: float, v_v: float) -> None:
    sc = _cross(v_h, v_v)
    best = min(_yield_order_reference("h", "v", sc), _yield_order_reference("v", "h", sc))
    got = plan(sc, "pcbs")
    assert got.status == "solved"
    assert got.makespan == pytest.approx(best[0], abs=1e-6)
    assert got.sum_of_arrival_times == pytest.approx(best[1], abs=1e-6)
    assert got.stats["conflicts_remaining"] == 0


def test_two_robots_prior_matches_its_order() -> None:
    sc = _cross(0.0, 0.0)
    # equal start-goal distances: ties broken by id, so h first
    assert default_order(sc) == ("h", "v")
    got = plan(sc, "prior")
    ref = _yield_order_reference("h", "v", sc)
    assert got.makespan == pytest.approx(ref[0], abs=1e-6)
    got_v = plan(sc, "prior", order=["v", "h"])
    assert got_v.makespan == pytest.approx(_yield_order_reference("v", "h", sc)[0], abs=1e-6)


def test_independent_counts_conflicts_without_resolving() -> None:
    got = plan(_cross(), "independent")
    assert got.status == "solved"
    assert got.stats["conflicts_remaining"] == 1
    assert got.makespan == pytest.approx(1.5 + 67.75 / 3.0)


@pytest.mark.parametrize("n,sigma", [(2, 0.1), (3, 0.3), (4, 0.1)])
def test_pcbs_no_worse_than_prior_on_paper_grids(n: int, sigma: float) -> None:
    sc = grid(n, sigma=sigma, p_eps=0.01, zones="paper")
    pr = plan(sc, "prior")
    cb = plan(sc, "pcbs")
    assert pr.status == "solved" and cb.status == "solved"
    assert cb.makespan <= pr.makespan + 1e-6
    for p in (pr, cb):
        assert p.stats["conflicts_remaining"] == 0


@pytest.mark.parametrize("cover", ["safe", "tight"])
@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_plans_pass_verify_and_monte_carlo(method: str, cover: str) -> None:
    from pvtplan.simulate import simulate
    from pvtplan.verify import verify_plan

    sc = grid(3, sigma=0.3, p_eps=0.01, zones="geometric", cover=cover)
    got = plan(sc, method)
    assert got.status == "solved"
    rep = verify_plan(sc, got)
    assert rep.ok, [str(v) for v in rep.violations]
    mc = simulate(sc, got, samples=4000, seed=1)
    assert not mc.violation
    for row in mc.pairs:
        # the analytic peak never exceeds the bound, and the simulated
        # frequency at its peak agrees with the analytic value
        assert row.analytic_peak <= 0.01 * (1 + 1e-5)
        assert row.ci_lo <= max(row.analytic_peak, 0.01) + 1e-12


def test_tight_cover_no_longer_than_safe() -> None:
    safe = plan(grid(3, sigma=0.5, zones="geometric", cover="safe"), "prior")
    tight = plan(grid(3, sigma=0.5, zones="geometric", cover="tight"), "prior")
    assert tight.makespan <= safe.makespan + 1e-6


def test_deterministic() -> None:
    sc = grid(3, sigma=0.2)
    a, b = plan(sc, "pcbs"), plan(sc, "pcbs")
    assert a.status == b.status == "solved"
    for rid in sc.ids:
        assert a.trajectories[rid].segments == b.trajectories[rid].segments
    assert a.stats["nodes_expanded"] == b.stats["nodes_expanded"]


def test_node_limit_ends_the_search_quickly() -> None:
    sc = grid(6, sigma=0.3)
    t0 = time.perf_counter()
    got = plan(sc, "pcbs", node_limit=1)
    assert got.status == "limit" and got.stats["failed_phase"] == "nodes"
    assert got.reason.startswith("node limit of 1 reached") and got.stats["nodes_expanded"] == 1
    assert time.perf_counter() - t0 < 30


def test_time_limit_cuts_a_search_that_needs_longer() -> None:
    """The status is limit, not solved: the limit is a quarter of the time
    the whole search takes (on grid(6, 0.3) P-CBS expands about 90 nodes, the
    first few, whose low-level calls are not yet served from its memo, the
    slowest: a twentieth of the time was not always one node)."""
    sc = grid(6, sigma=0.3)
    full = plan(sc, "pcbs", time_limit=None)
    assert full.status == "solved"
    need = full.stats["nodes_expanded"]
    assert need >= 40
    cut = plan(sc, "pcbs", time_limit=full.compute_time_s / 4)
    assert cut.status == "limit" and cut.stats["failed_phase"] == "time" and cut.trajectories == {}
    k = cut.stats["nodes_expanded"]
    assert 1 <= k < need
    m = re.fullmatch(r"time limit reached after (\d+) nodes \(best open makespan (\d+\.\d{3}) s\)", cut.reason)
    assert m is not None and int(m[1]) == k
    # the search is deterministic: stopped after k nodes by the node limit
    # instead, it has the same open list and made the same low-level calls
    same = plan(sc, "pcbs", node_limit=k)
    assert same.status == "limit"
    assert same.reason == f"node limit of {k} reached (best open makespan {m[2]} s)"
    assert same.stats["low_level_calls"] == cut.stats["low_level_calls"]


def test_infeasible_is_a_status() -> None:
    sc = Scenario(
        robots=(Robot("a", ((0.0, 0.0), (10.0, 0.0)), limits=LIM, **PAPER_MODEL),),
        obstacles=(),
        horizon=1.0,
        name="short",
    )
    got = plan(sc, "pcbs")
    assert got.status == "infeasible" and got.reason
    assert got.trajectories == {}


def test_bad_arguments() -> None:
    sc = _cross()
    with pytest.raises(InvalidInput, match="method"):
        plan(sc, "astar")
    with pytest.raises(InvalidInput, match="unknown robot"):
        plan(sc, "prior", order=["h", "zz"])
    with pytest.raises(InvalidInput, match="leaves out"):
        plan(sc, "prior", order=["h"])
    with pytest.raises(InvalidInput, match="time_limit"):
        plan(sc, "pcbs", time_limit=0)


def test_pcbs_against_every_priority_order_on_random_scenarios() -> None:
    """P-CBS is never worse than the best priority order by more than its
    stale-constraint effect allows; here we check it solves everything the
    orders solve and count how often it is worse (reported, see benchmarks)."""
    rng = np.random.default_rng(7)
    worse = 0
    cases = 0
    for _ in range(12):
        sc = random_crossings(int(rng.integers(3, 5)), rng)
        best = math.inf
        for order in itertools.permutations(sc.ids):
            p = plan(sc, "prior", order=list(order))
            if p.solved:
                best = min(best, p.makespan)
        cb = plan(sc, "pcbs", time_limit=20)
        if math.isfinite(best):
            cases += 1
            assert cb.status in ("solved", "limit")
            if cb.solved:
                assert cb.stats["conflicts_remaining"] == 0
                if cb.makespan > best + 1e-6:
                    worse += 1
    assert cases >= 8
    # stale constraints can make P-CBS lose to the best order; it must stay rare
    assert worse <= cases // 3


@pytest.mark.parametrize("n,sigma", [(3, 0.3), (4, 0.3), (5, 0.2)])
def test_bypass_keeps_the_makespan_with_fewer_nodes(n: int, sigma: float) -> None:
    from pvtplan.coordinate.cbs import pcbs
    from pvtplan.coordinate.domain import RiskDomain
    from pvtplan.coordinate.search import SearchOptions
    from pvtplan.geometry import scenario_zones

    sc = grid(n, sigma=sigma, zones="paper")
    zones = scenario_zones(sc)
    got = {}
    for bypass in (True, False):
        domain = RiskDomain(sc, zones)
        got[bypass] = pcbs(domain, SearchOptions(), bypass=bypass)
        assert got[bypass].status == "solved"
        assert domain.conflicts(got[bypass].trajectories) == []
    mk = {b: max(t.arrival_time for t in r.trajectories.values()) for b, r in got.items()}
    assert mk[True] == pytest.approx(mk[False], abs=1e-9)
    st = {b: r.stats for b, r in got.items()}
    assert st[True].bypasses > 0 and st[False].bypasses == 0
    assert st[True].nodes_expanded < st[False].nodes_expanded


def test_another_single_robot_planner() -> None:
    """planner= replaces plan_motion in the default domain: every low-level
    call goes through it, and the same planner gives the same plan."""
    calls: list[int] = []

    def counting(length, limits, obstacles=(), v_start=0.0, v_goal=None, t_start=0.0, horizon=None):  # type: ignore[no-untyped-def]
        boxes = list(obstacles)
        calls.append(len(boxes))
        return plan_motion(length, limits, boxes, v_start=v_start, v_goal=v_goal, t_start=t_start, horizon=horizon)

    sc = grid(3, sigma=0.3)
    ref = plan(sc, "pcbs")
    got = plan(sc, "pcbs", planner=counting)
    assert got.status == "solved" and len(calls) == got.stats["low_level_calls"] > len(sc.robots)
    assert got.makespan == ref.makespan and got.stats["nodes_expanded"] == ref.stats["nodes_expanded"]

    def never(*args, **kwargs):  # type: ignore[no-untyped-def]
        from pvtplan.errors import Infeasible

        raise Infeasible("this planner never finds a motion")

    for method in ("independent", "prior", "pcbs"):
        bad = plan(sc, method, planner=never)
        assert bad.status == "infeasible" and bad.stats["failed_phase"] == "root"
        assert "this planner never finds a motion" in bad.reason


def test_a_motion_whose_segments_do_not_join_never_reaches_a_plan(caplog: pytest.LogCaptureFixture) -> None:
    """A planner bug seen once (time running back 0.26 s between two segments)
    is caught where the domain receives the motion: the search treats it as no
    motion, says so, and every plan it calls solved passes verify."""
    from pvtplan.model import Segment, Trajectory

    def broken_when_constrained(length, limits, obstacles=(), **kwargs):  # type: ignore[no-untyped-def]
        traj = plan_motion(length, limits, list(obstacles), **kwargs)
        if not obstacles or len(traj.segments) < 2:
            return traj
        last = traj.segments[-1]
        moved = Segment(last.t - 0.26, last.p, last.v, last.a, last.dt)
        return Trajectory((*traj.segments[:-1], moved))

    guarded(broken_when_constrained, "do not join", caplog)


def guarded(planner: Any, warning: str, caplog: pytest.LogCaptureFixture) -> None:
    """Every method with a faulty ``planner`` on a small grid: what it calls
    solved passes verify, and the domain's guard said ``warning``."""
    from pvtplan.verify import verify_plan

    sc = grid(3, sigma=0.3)
    for method in ("prior", "pcbs", "pbs", "auto"):
        caplog.clear()
        got = plan(sc, method, planner=planner, time_limit=20)
        assert got.status != "solved" or verify_plan(sc, got).ok, method
        assert any(warning in r.getMessage() for r in caplog.records), method


def test_a_motion_that_runs_backwards_never_reaches_a_plan(caplog: pytest.LogCaptureFixture) -> None:
    """A planner rounding fault (a wait at -2.4e-8 m/s after a 1e-13 m braking
    phase, tests/data/backward_wait.json) is caught where the domain receives
    the motion: the search treats it as no motion instead of the risk model
    refusing the whole run as bad input, and says so."""
    from pvtplan.model import Segment, Trajectory

    def backwards_when_constrained(length, limits, obstacles=(), **kwargs):  # type: ignore[no-untyped-def]
        traj = plan_motion(length, limits, list(obstacles), **kwargs)
        if not obstacles:
            return traj
        first = traj.segments[0]
        wait = Segment(first.t, 0.0, -2.4e-8, 0.0, 1e-3)  # still joins its neighbour within tolerance
        return Trajectory((wait, *(g._replace(t=g.t + 1e-3) for g in traj.segments)))

    guarded(backwards_when_constrained, "runs backwards", caplog)


def test_another_conflict_model() -> None:
    """domain= replaces the scenario's RiskDomain, here by one built with the
    paper's zones: the plan is the one of the scenario that asks for them."""
    from pvtplan.coordinate.domain import RiskDomain
    from pvtplan.geometry import scenario_zones

    geometric = grid(3, sigma=0.3, zones="geometric")
    paper = grid(3, sigma=0.3, zones="paper")
    want = plan(paper, "pcbs")
    got = plan(geometric, "pcbs", domain=RiskDomain(paper, scenario_zones(paper)))
    assert want.status == got.status == "solved"
    assert got.makespan == pytest.approx(want.makespan, abs=1e-12)
    assert got.makespan != pytest.approx(plan(geometric, "pcbs").makespan, abs=1e-6)
    assert "zones" not in got.stats  # the caller's domain: plan() built no zones
    with pytest.raises(InvalidInput, match="not both"):
        plan(geometric, domain=RiskDomain(paper, scenario_zones(paper)), planner=plan_motion)
    with pytest.raises(InvalidInput, match="do not apply"):
        plan(geometric, domain=RiskDomain(paper, scenario_zones(paper)), cover="tight")
    with pytest.raises(InvalidInput, match="differ"):
        plan(_cross(), domain=RiskDomain(paper, scenario_zones(paper)))


def test_a_new_method_is_one_registration() -> None:
    from pvtplan.coordinate import registry
    from pvtplan.coordinate.prioritized import prioritized
    from pvtplan.coordinate.search import SearchOptions

    def reversed_priorities(domain, options):  # type: ignore[no-untyped-def]
        return prioritized(domain, SearchOptions(options.deadline, order=tuple(reversed(domain.ids))))

    registry.register("reversed", reversed_priorities)
    try:
        sc = _cross()
        got = plan(sc, "reversed")
        assert got.method == "reversed" and got.status == "solved"
        assert got.makespan == pytest.approx(_yield_order_reference("v", "h", sc)[0], abs=1e-6)
        assert "order" not in got.settings and "node_limit" not in got.settings
        with pytest.raises(InvalidInput, match=r"order \(--order\) applies to method 'prior' only \(--method prior\)"):
            plan(sc, "reversed", order=["h", "v"])
    finally:
        del registry.COORDINATORS["reversed"]
    with pytest.raises(InvalidInput, match="method must be one of"):
        plan(_cross(), "reversed")


def test_settings_and_phases_recorded() -> None:
    sc = _cross()
    pr = plan(sc, "prior")
    assert pr.settings["order"] == ["h", "v"] and "node_limit" not in pr.settings
    assert "failed_phase" not in pr.stats
    cb = plan(sc, "pcbs", node_limit=7)
    assert cb.settings["node_limit"] == 7 and "order" not in cb.settings
    with pytest.raises(InvalidInput, match=r"order \(--order\) applies"):
        plan(sc, "pcbs", order=["h", "v"])


# --------------------------------------------------------------------------
# The real-floor model (docs/model.md): presence, parking, noise clocks


def _model_prob(robot: Robot, traj, zone: tuple[float, float], ts: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """P(t) of docs/model.md sections 2-3, written out here (not pvtplan.risk)."""
    from scipy.special import ndtr

    q = traj.position(ts)
    if robot.noise == "time":
        tau = np.clip(ts, traj.t_start, traj.arrival_time) - traj.t_start
    else:
        tau = np.maximum(q, 0.0)
    s = robot.sigma * np.sqrt(tau)
    with np.errstate(all="ignore"):
        p = np.where(s > 0.0, ndtr((zone[1] - q) / s) - ndtr((zone[0] - q) / s),
                     ((zone[0] + 1e-6 < q) & (q < zone[1] - 1e-6)).astype(float))
    exists = np.ones(ts.shape, dtype=bool)
    if robot.at_start == "absent":
        exists &= ts >= traj.t_start
    if robot.at_goal == "leave":
        exists &= ts <= traj.arrival_time
    return np.where(exists, p, 0.0)


def _dense_worst(sc: Scenario, result) -> float:  # type: ignore[no-untyped-def]
    """The largest pair probability of a plan on a dense grid (and far out)."""
    from pvtplan.geometry import scenario_zones

    trs = result.trajectories
    t_hi = max(tr.arrival_time for tr in trs.values())
    ts = np.concatenate((np.linspace(-20.0, t_hi + 30.0, 200001), [1e3, 3e3, 1e4, 1e6]))
    worst = 0.0
    for (a, b), zones in scenario_zones(sc).items():
        for z in zones:
            prod = (_model_prob(sc.robot(a), trs[a], z.zone_a, ts) * _model_prob(sc.robot(b), trs[b], z.zone_b, ts))
            worst = max(worst, float(prod.max()))
    return worst


def _parking() -> Scenario:
    """The issue's example: a parks at (30, 0), the crossing b drives through from t = 20 s."""
    return Scenario(
        robots=(Robot("a", ((0.0, 0.0), (30.0, 0.0)), limits=LIM, sigma=0.3, v_goal=(0.0, 0.0)),
                Robot("b", ((30.0, -30.0), (30.0, 30.0)), limits=LIM, sigma=0.3, t_start=20.0)),
        safety=Safety(p_eps=0.01, cover="safe", zones="geometric"),
        name="parking",
    )


@pytest.mark.parametrize("method,order", [("prior", ["b", "a"]), ("pcbs", None)])
def test_a_robot_parking_at_a_crossing_waits_for_the_one_that_crosses(method: str, order: list[str] | None) -> None:
    from pvtplan.verify import verify_plan

    sc = _parking()
    got = plan(sc, method, order=order)
    assert got.status == "solved" and got.stats["conflicts_remaining"] == 0
    assert _dense_worst(sc, got) <= 0.01 * (1 + 1e-6)
    assert verify_plan(sc, got).ok
    a, b = got.trajectories["a"], got.trajectories["b"]
    # b drives as it would alone (20 s + 21.25 s for 60 m from rest to rest);
    # a, which alone would park at 11.25 s, holds back until b has passed
    b_alone = plan_motion(60.0, LIM, v_goal=0.0, t_start=20.0)
    assert b.arrival_time == pytest.approx(b_alone.arrival_time, abs=1e-9) == pytest.approx(41.25)
    assert got.makespan == pytest.approx(41.25, abs=1e-9)
    assert a.arrival_time > 11.25 + 20.0 and a.v_arrival == 0.0
    past = _first_time_at(b, 31.5)  # b leaves its zone (28.5, 31.5) around the crossing
    assert a.arrival_time > past - 1.0
    # in the other order, a parks first and b can never pass
    other = plan(sc, "prior", order=["a", "b"])
    assert other.status == "infeasible" and "'b'" in other.reason


def test_parked_robots_do_not_conflict_thousands_of_seconds_later() -> None:
    # Both park 4 m past the crossing on their own paths, on the time clock.
    # With a drift that kept growing (the old model), both probabilities of
    # being back at the crossing would peak around t = 3000 s above p_eps;
    # parked drifts are frozen, so nothing happens then.
    sc = Scenario(
        robots=(Robot("a", ((0.0, 0.0), (35.5, 0.0)), limits=LIM, sigma=0.1, noise="time"),
                Robot("b", ((30.0, -30.0), (30.0, 5.5)), limits=LIM, sigma=0.1, noise="time", t_start=3.0)),
        safety=Safety(p_eps=0.01, cover="safe", zones="geometric"),
        name="parked",
    )
    got = plan(sc, "pcbs")
    assert got.status == "solved" and got.stats["conflicts_remaining"] == 0
    assert _dense_worst(sc, got) <= 0.01 * (1 + 1e-6)
    # the old model's growing drift would conflict late: the test can tell
    from pvtplan.geometry import scenario_zones
    from scipy.special import ndtr

    zone = scenario_zones(sc)[("a", "b")][0]
    late = []
    for rid, zn in (("a", zone.zone_a), ("b", zone.zone_b)):
        tr = got.trajectories[rid]
        s = 0.1 * math.sqrt(3000.0 - tr.t_start)
        late.append(float(ndtr((zn[1] - tr.path_length) / s) - ndtr((zn[0] - tr.path_length) / s)))
    assert late[0] * late[1] > 0.01
    assert got.stats.get("warnings") is None


def test_the_final_check_refuses_a_plan_left_above_p_eps() -> None:
    # a planner that ignores every box: prioritized planning "solves" the
    # crossing, the final check finds the pair above p_eps and refuses it
    def blind(length, limits, obstacles=(), v_start=0.0, v_goal=None, t_start=0.0, horizon=None):  # type: ignore[no-untyped-def]
        return plan_motion(length, limits, (), v_start=v_start, v_goal=v_goal, t_start=t_start, horizon=horizon)

    sc = _cross(sigma=0.2)
    for cover in ("safe", "tight"):
        got = plan(sc, "prior", planner=blind, cover=cover)
        assert got.status == "infeasible" and got.trajectories == {}
        assert got.stats["failed_phase"] == "check" and got.stats["conflicts_remaining"] == 1
        assert "'h' and 'v'" in got.reason and "peak" in got.reason and "[33.5, 36.5] m" in got.reason
    # the paper's cover is not always a cover: the plan stands, its conflict in stats
    paper = plan(sc, "prior", planner=blind, cover="paper")
    assert paper.status == "solved" and paper.stats["conflicts_remaining"] == 1
    # a method that does not resolve conflicts is not refused either
    assert plan(sc, "independent", cover="safe").status == "solved"


def test_a_robot_that_waits_a_thousand_times_its_free_time_is_warned_about() -> None:
    from pvtplan.model import KnownObstacle

    robot = Robot("a", ((0.0, 0.0), (10.0, 0.0)), limits=LIM, **PAPER_MODEL)  # alone: 10 m in about 5.8 s
    shut = KnownObstacle("a", p=(4.0, 6.0), t=(0.0, 20000.0))
    got = plan(Scenario(robots=(robot,), obstacles=(shut,), name="shut"), "prior")
    assert got.status == "solved" and got.makespan > 20000.0
    assert len(got.stats["warnings"]) == 1 and "'a'" in got.stats["warnings"][0]
    assert "times its obstacle-free" in got.stats["warnings"][0]
    short = KnownObstacle("a", p=(4.0, 6.0), t=(0.0, 100.0))
    assert "warnings" not in plan(Scenario(robots=(robot,), obstacles=(short,), name="x"), "prior").stats


def test_the_domain_reads_boxes_with_each_robots_presence() -> None:
    from pvtplan.coordinate.domain import RiskDomain, enters
    from pvtplan.geometry import scenario_zones

    tr = plan_motion(30.0, LIM, v_goal=0.0, t_start=10.0)  # from t = 10 to 10 + 11.25
    after = [Box(30.0, 40.0, 29.0, 31.0)]  # over the goal after the arrival
    before = [Box(0.0, 5.0, -1.0, 1.0)]  # over the start before the start
    assert enters(tr, after, at_goal="stay") and not enters(tr, after, at_goal="leave")
    assert enters(tr, before, at_start="present") and not enters(tr, before, at_start="absent")
    assert not enters(tr, [Box(30.0, 40.0, 10.0, 20.0)], at_goal="stay")  # behind it: passed before
    # the domain hands each robot's presence to the planner and to cuts()
    sc = Scenario(robots=(Robot("a", ((0.0, 0.0), (30.0, 0.0)), limits=LIM, t_start=10.0),
                          Robot("b", ((0.0, 5.0), (30.0, 5.0)), limits=LIM, at_goal="leave", at_start="absent")),
                  name="presence")
    dom = RiskDomain(sc, scenario_zones(sc))
    a = dom.plan_single("a", ())
    assert a.v_arrival == 0.0 and dom.cuts("a", after, a) and dom.cuts("a", before, a)
    b = dom.plan_single("b", ())
    assert not dom.cuts("b", [Box(100.0, 200.0, 29.0, 31.0)], b) and not dom.cuts("b", [Box(-9.0, -1.0, -1.0, 1.0)], b)
    from pvtplan.errors import Infeasible

    with pytest.raises(Infeasible):
        dom.plan_single("a", before)  # it stands inside the box before it starts
    assert dom.plan_single("a", after).arrival_time >= 40.0  # it may park once the box has gone


def test_a_robot_standing_at_its_start_blocks_the_lane_until_it_leaves() -> None:
    # b stands at (20, -1), on a's lane (footprints 2 m x 1 m overlap), until
    # it starts north at t = 20 s; a, which alone passes x = 20 at about 8 s,
    # must wait for it to leave. Absent until then, b would not be in the way.
    from pvtplan.verify import verify_plan

    a = Robot("a", ((0.0, 0.0), (40.0, 0.0)), limits=LIM, sigma=0.2)
    b = Robot("b", ((20.0, -1.0), (20.0, 30.0)), limits=LIM, sigma=0.2, t_start=20.0)
    sc = Scenario(robots=(a, b), safety=Safety(p_eps=0.01, cover="safe", zones="geometric"), name="standing")
    got = plan(sc, "pcbs")
    assert got.status == "solved" and got.stats["conflicts_remaining"] == 0
    assert _dense_worst(sc, got) <= 0.01 * (1 + 1e-6) and verify_plan(sc, got).ok
    assert _first_time_at(got.trajectories["a"], 21.0) > 20.0
    import dataclasses

    away = dataclasses.replace(sc, robots=(a, dataclasses.replace(b, at_start="absent")))
    free = plan(away, "pcbs")
    assert free.status == "solved" and _first_time_at(free.trajectories["a"], 21.0) < 12.0
