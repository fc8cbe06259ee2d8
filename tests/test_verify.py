"""The independent plan checker (pvtplan.verify) on hand-built plans:
a sound plan passes, and every kind of fault is found and named."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from pvtplan.errors import InvalidInput
from pvtplan.model import ConflictZone, KnownObstacle, Limits, Plan, Robot, Safety, Scenario, Segment, Trajectory
from pvtplan.verify import KINDS, VerifyReport, analytic_pair_peak, crossing_times, gaussian_inside, verify_plan

L = 20.0
Zones = dict[tuple[str, str], list[ConflictZone]]


def robot(rid: str, sigma: float = 0.0, t0: float = 0.0, **kw: object) -> Robot:
    return Robot(rid, ((0.0, 0.0), (L, 0.0)), sigma=sigma, t_start=t0, **kw)  # type: ignore[arg-type]


def go(t0: float = 0.0, v: float = 2.0, a: float = 2.0, length: float = L) -> Trajectory:
    """From rest: accelerate at a up to v, then cruise to the end of the path."""
    t_acc = v / a
    p_acc = 0.5 * a * t_acc * t_acc
    return Trajectory((Segment(t0, 0.0, 0.0, a, t_acc), Segment(t0 + t_acc, p_acc, v, 0.0, (length - p_acc) / v)))


def solved(**trajs: Trajectory) -> Plan:
    return Plan("hand", "hand", "solved", dict(trajs))


def check(sc: Scenario, plan: Plan, zones: Zones | None = None, **kw: float) -> VerifyReport:
    return verify_plan(sc, plan, zones={} if zones is None else zones, **kw)


# go(0) is at p = 1 + 2 (t - 1) for t >= 1: at 9 m at t = 5, at 11 m at t = 6
ZONE = (9.0, 11.0)


def two_robots(sigma: float, lag: float, p_eps: float = 0.01) -> tuple[Scenario, Plan, Zones]:
    sc = Scenario((robot("a", sigma), robot("b", sigma, lag)), safety=Safety(p_eps=p_eps))
    return sc, solved(a=go(0.0), b=go(lag)), {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}


def test_sound_plan_passes() -> None:
    # b follows 8 s behind a; an obstacle on a's path well after it has passed
    sc = Scenario(
        (robot("a", 0.1), robot("b", 0.1, 8.0)),
        obstacles=(KnownObstacle("a", (4.0, 6.0), (12.0, 14.0)),),
        safety=Safety(p_eps=0.01),
        horizon=30.0,
    )
    plan = solved(a=go(0.0), b=go(8.0))
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}
    rep = check(sc, plan, zones)
    assert rep.ok, [v.message for v in rep.violations]
    assert rep.checked["robots"] == 2 and rep.checked["segments"] == 4
    assert rep.checked["obstacles"] == 1 and rep.checked["zones"] == 1
    assert rep.checked["instants"] > (plan.makespan or 0) / 0.005
    assert rep.pairs[0].peak < 1e-6 and rep.pairs[0].ok
    assert rep.to_dict()["ok"] is True


def test_noiseless_touching_within_round_off_passes() -> None:
    # b enters ZONE exactly as a leaves it (t = 6 s), up to 1e-12
    sc, plan, zones = two_robots(0.0, 1.0 - 1e-12)
    assert check(sc, plan, zones).ok


def test_discontinuity_is_found() -> None:
    bad = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.3, 2.0, 0.0, 9.35)))
    rep = check(Scenario((robot("h1"),)), solved(h1=bad))
    (v,) = rep.of_kind("discontinuity")
    assert v.robots == ("h1",)
    assert "robot 'h1': segments 0 and 1 do not join: position 1.0 m then 1.3 m" in v.message
    assert v.value == pytest.approx(0.3)
    gap_t = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.5, 1.0, 2.0, 0.0, 9.5)))
    assert "time" in check(Scenario((robot("h1"),)), solved(h1=gap_t)).of_kind("discontinuity")[0].message


def test_speed_above_v_max_is_found() -> None:
    lim = Limits(v_max=3.0, a_max=2.0)
    cruise = (L - 2.89 - 0.64) / 3.4  # up to 3.4 m/s, cruise, brake back to 3.0 at the goal
    fast = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.7), Segment(1.7, 2.89, 3.4, 0.0, cruise), Segment(1.7 + cruise, L - 0.64, 3.4, -2.0, 0.2))
    )
    rep = check(Scenario((robot("h2", limits=lim),)), solved(h2=fast))
    assert rep.kinds == {"speed"}
    (v,) = rep.violations
    assert v.message == "robot 'h2': speed 3.4 m/s above v_max 3.0 at t=1.70 s"
    assert v.value == pytest.approx(3.4) and v.limit == 3.0 and v.t == pytest.approx(1.7)


def test_speed_below_v_min_is_found() -> None:
    back = Trajectory((Segment(0.0, 0.0, 0.0, -1.0, 1.0), Segment(1.0, -0.5, -1.0, 2.0, 1.0)))
    rep = check(Scenario((robot("r"),)), solved(r=back))
    assert "below v_min 0.0" in rep.of_kind("speed")[0].message
    assert rep.of_kind("speed")[0].robots == ("r",)


def test_acceleration_bounds_are_found() -> None:
    rep = check(Scenario((robot("h3"),)), solved(h3=go(a=2.5)))
    (v,) = rep.of_kind("accel")
    assert v.message.startswith("robot 'h3': acceleration 2.5 m/s^2 above a_max 2.0 at t=0.00 s")
    braking = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 9.25), Segment(10.25, 19.5, 2.0, -4.0, 0.5))
    )
    rep = check(Scenario((robot("h3"),)), solved(h3=braking))
    assert "below a_min -3.0" in rep.of_kind("accel")[0].message
    assert rep.kinds == {"accel"}


def test_wrong_arrival_is_found() -> None:
    short = go(length=18.0)
    rep = check(Scenario((robot("g1"),)), solved(g1=short))
    (v,) = rep.of_kind("goal")
    assert "robot 'g1': ends at p=18.0 m, not at its path length 20.0 m" in v.message
    # the goal speed must lie in v_goal
    rep = check(Scenario((robot("g2", v_goal=(0.0, 0.5)),)), solved(g2=go()))
    assert "robot 'g2': arrival speed 2.0 m/s outside v_goal [0.0, 0.5]" in rep.of_kind("goal")[0].message


def test_start_and_horizon_are_checked() -> None:
    rep = check(Scenario((robot("s1", t0=1.0),), horizon=5.0), solved(s1=go(0.0)))
    assert rep.kinds == {"start", "horizon"}
    assert "robot 's1': starts at t=0.00 s, not at its t_start 1.00 s" in rep.of_kind("start")[0].message
    assert "robot 's1': arrives at t=10.50 s, after the horizon 5.0 s" == rep.of_kind("horizon")[0].message
    moving = robot("s2", v_start=(1.0, 1.0))
    rep = check(Scenario((moving,)), solved(s2=go()))
    assert "start speed 0.0 m/s outside v_start [1.0, 1.0]" in rep.of_kind("start")[0].message


def test_negative_duration_and_non_finite_segments_are_found() -> None:
    neg = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, -1.0)))
    assert "robot 'n': segment 1 has negative duration" in check(Scenario((robot("n"),)), solved(n=neg)).of_kind(
        "duration"
    )[0].message
    nan = Trajectory((Segment(0.0, 0.0, 0.0, math.nan, 1.0),))
    rep = check(Scenario((robot("n"),)), solved(n=nan))
    assert rep.kinds == {"non_finite"} and rep.violations[0].robots == ("n",)


def test_obstacle_hit_is_found() -> None:
    # a is between 9 and 11 m during 5-6 s; the obstacle holds 8-12 m during 4-7 s
    sc = Scenario((robot("o1"),), obstacles=(KnownObstacle("o1", (8.0, 12.0), (4.0, 7.0)),))
    rep = check(sc, solved(o1=go()))
    (v,) = rep.of_kind("obstacle")
    assert v.robots == ("o1",)
    assert "robot 'o1': enters known obstacle 0 (p 8.0-12.0 m, t 4.00-7.00 s)" in v.message
    assert rep.kinds == {"obstacle"}  # sigma = 0: the raw box is the whole story


def test_obstacle_probability_too_high_is_found() -> None:
    # passes 0.2 m above the box's upper-left corner: misses the raw box, not the drift
    t_lo = 5.0
    p_at = 9.0  # go() is at 9 m at t = 5
    sc = Scenario(
        (robot("o2", 0.3),),
        obstacles=(KnownObstacle("o2", (p_at - 3.0, p_at - 0.2), (t_lo, t_lo + 2.0)),),
        safety=Safety(p_eps=0.01),
    )
    rep = check(sc, solved(o2=go()))
    assert rep.kinds == {"obstacle_risk"}
    (v,) = rep.violations
    s = 0.3 * math.sqrt(t_lo)
    expect = norm.cdf(-0.2 / s) - norm.cdf(-3.0 / s)
    assert v.value is not None and v.value >= expect - 1e-9
    assert v.t == pytest.approx(t_lo, abs=1e-6)
    assert v.message.startswith("robot 'o2': probability ")
    assert "above p_eps 0.01" in v.message
    # far enough away it passes
    far = Scenario((robot("o2", 0.3),), obstacles=(KnownObstacle("o2", (0.0, 3.0), (t_lo, t_lo + 2.0)),))
    assert check(far, solved(o2=go())).ok


def test_noiseless_pair_overlap_is_a_conflict() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    assert v.kind == "pair_conflict" and v.robots == ("a", "b")
    assert v.message.startswith("robots 'a' and 'b' are both inside zone 0 of the pair")
    assert v.value == 1.0 and v.t is not None and 5.5 < v.t < 6.0


def test_noiseless_overlap_shorter_than_the_grid_is_a_conflict() -> None:
    sc, plan, zones = two_robots(0.0, 0.999)  # 1 ms of overlap, grid step 50 ms
    rep = check(sc, plan, zones, grid_dt=0.05)
    assert rep.kinds == {"pair_conflict"}


def test_noisy_pair_probability_above_p_eps_is_found() -> None:
    sc, plan, zones = two_robots(0.3, 1.5, p_eps=0.01)
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    assert v.kind == "pair_risk" and v.robots == ("a", "b")
    assert "robots 'a' and 'b': conflict probability" in v.message and "above p_eps 0.01" in v.message
    # brute force on a very fine grid, with scipy's normal, as a reference
    t = np.linspace(0.0, 12.5, 250001)
    pa = gauss_ref(go(0.0).position(t), 0.3 * np.sqrt(t))
    pb = gauss_ref(go(1.5).position(t), 0.3 * np.sqrt(np.maximum(t - 1.5, 0.0)))
    ref = float(np.max(pa * pb))
    assert v.value is not None and v.value == pytest.approx(ref, rel=1e-6)
    assert v.value > 0.01
    # with a lenient bound the same plan passes
    sc_ok = Scenario(sc.robots, safety=Safety(p_eps=ref * 1.01))
    assert check(sc_ok, plan, zones).ok


def gauss_ref(q: np.ndarray, s: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        p = norm.cdf((ZONE[1] - q) / s) - norm.cdf((ZONE[0] - q) / s)
    return np.asarray(np.where(s > 0, p, (q > ZONE[0]) & (q < ZONE[1])), dtype=float)


def test_status_missing_and_unknown_robots() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    rep = check(sc, Plan("hand", "hand", "infeasible", reason="no gap"), zones)
    assert rep.kinds == {"status"} and "'infeasible' (no gap)" in rep.violations[0].message
    rep = check(sc, solved(a=go(), c=go()), zones)
    assert rep.kinds == {"missing", "unknown_robot"}
    assert rep.of_kind("missing")[0].message == "robot 'b': the plan has no trajectory for it"
    assert rep.checked["zones"] == 0  # pairs are only checked on a complete plan


def test_bad_arguments_are_rejected() -> None:
    sc, plan, zones = two_robots(0.0, 0.5)
    with pytest.raises(InvalidInput, match="grid_dt"):
        verify_plan(sc, plan, zones=zones, grid_dt=0.0)
    with pytest.raises(InvalidInput, match="'q'"):
        verify_plan(sc, plan, zones={("a", "q"): [ConflictZone("a", "q", ZONE, ZONE)]})


def test_kinds_are_documented() -> None:
    assert {"discontinuity", "speed", "accel", "goal", "obstacle", "obstacle_risk", "pair_conflict", "pair_risk"} <= set(
        KINDS
    )


def test_helpers_against_references() -> None:
    q = np.array([-1.0, 9.5, 10.0, 30.0, 10.0])
    s = np.array([0.5, 0.5, 0.0, 2.0, 1e-3])
    got = gaussian_inside(q, s, *ZONE)
    ref = [
        norm.sf(9, -1, 0.5) - norm.sf(11, -1, 0.5),  # far tails: the side without cancellation
        norm.cdf(11, 9.5, 0.5) - norm.cdf(9, 9.5, 0.5),
        1.0,
        norm.cdf(11, 30, 2) - norm.cdf(9, 30, 2),
        1.0,
    ]
    assert ref[0] > 0 and ref[3] > 0
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=0)
    # crossing times of go(): 9 m at t = 5, and the start ramp p = t^2 at 0.25 m is t = 0.5
    np.testing.assert_allclose(crossing_times(go(), 9.0, 0.0, 20.0), [5.0])
    np.testing.assert_allclose(crossing_times(go(), 0.25, 0.0, 20.0), [0.5])
    peak, t_peak = analytic_pair_peak(go(0.0), 0.0, ZONE, go(0.5), 0.0, ZONE)
    assert peak == 1.0 and 5.5 < t_peak < 6.0


def go_stop(t0: float = 0.0) -> Trajectory:
    """From rest to 2 m/s, cruise, brake to rest exactly at the goal (arrives t0 + 11 s)."""
    return Trajectory(
        (Segment(t0, 0.0, 0.0, 2.0, 1.0), Segment(t0 + 1.0, 1.0, 2.0, 0.0, 9.0), Segment(t0 + 10.0, 19.0, 2.0, -2.0, 1.0))
    )


BEYOND = (L + 0.5, L + 2.0)  # just past both goals: reached only by drift


def parked_pair(sigma: float = 0.1) -> tuple[Scenario, Plan, Zones]:
    sc = Scenario(
        (robot("a", sigma, v_goal=(0.0, 0.0)), robot("b", sigma, v_goal=(0.0, 0.0))), safety=Safety(p_eps=0.01)
    )
    return sc, solved(a=go_stop(), b=go_stop()), {("a", "b"): [ConflictZone("a", "b", BEYOND, BEYOND)]}


def test_pair_conflict_after_the_last_arrival_is_found() -> None:
    # both robots rest at their goals while their drift keeps growing: the
    # conflict probability peaks long after the makespan (about t = 100 s)
    sc, plan, zones = parked_pair()
    rep = check(sc, plan, zones)
    (v,) = rep.violations
    assert v.kind == "pair_risk" and v.t is not None and v.t > 50.0
    s = np.linspace(0.01, 10.0, 200001)
    one = norm.cdf((BEYOND[1] - L) / s) - norm.cdf((BEYOND[0] - L) / s)
    assert v.value == pytest.approx(float(np.max(one * one)), rel=1e-6)


def test_pair_peak_agrees_with_risk_module() -> None:
    risk = pytest.importorskip("pvtplan.risk")
    if not hasattr(risk, "pair_peak"):
        pytest.skip("pvtplan.risk has no pair_peak yet")
    rng = np.random.default_rng(42)
    for _ in range(25):
        lag = float(rng.uniform(-3.0, 3.0))
        sa, sb = (float(x) for x in rng.uniform(0.0, 0.6, 2))
        za = (float(rng.uniform(2.0, 14.0)),)
        zb = (float(rng.uniform(2.0, 14.0)),)
        zone_a = (za[0], za[0] + float(rng.uniform(0.5, 4.0)))
        zone_b = (zb[0], zb[0] + float(rng.uniform(0.5, 4.0)))
        ta, tb = go(0.0), go(max(lag, 0.0))
        mine, _ = analytic_pair_peak(ta, sa, zone_a, tb, sb, zone_b)
        theirs = risk.pair_peak(ta, sa, zone_a, tb, sb, zone_b)
        assert mine == pytest.approx(float(theirs.p), rel=1e-4, abs=1e-12)
    ta, tb = go_stop(), go_stop()
    mine, _ = analytic_pair_peak(ta, 0.1, BEYOND, tb, 0.1, BEYOND)
    assert mine == pytest.approx(float(risk.pair_peak(ta, 0.1, BEYOND, tb, 0.1, BEYOND).p), rel=1e-4)


def random_motion(rng: np.random.Generator, lim: Limits) -> tuple[Trajectory, float]:
    """A random contiguous motion within ``lim`` from rest at p = 0; returns it and its length."""
    segs: list[Segment] = []
    t, p, v = 0.0, 0.0, 0.0
    for _ in range(int(rng.integers(1, 8))):
        a = float(rng.uniform(lim.a_min, lim.a_max))
        dt = float(rng.uniform(0.1, 3.0))
        # stop the piece where the speed would leave [v_min, v_max]
        if a > 0:
            dt = min(dt, (lim.v_max - v) / a)
        elif a < 0:
            dt = min(dt, (lim.v_min - v) / a)
        seg = Segment(t, p, v, a, max(dt, 0.0))
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, seg.v_end
    return Trajectory(tuple(segs)), p


def test_random_motions_within_limits_pass_and_a_moved_joint_fails() -> None:
    rng = np.random.default_rng(2024)
    lim = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
    for case in range(300):
        traj, length = random_motion(rng, lim)
        if length < 1e-3:
            continue
        r = Robot(f"r{case}", ((0.0, 0.0), (length, 0.0)), limits=lim)
        rep = check(Scenario((r,)), solved(**{r.id: traj}))
        assert rep.ok, (case, [v.message for v in rep.violations])
        if len(traj.segments) > 1:
            k = int(rng.integers(1, len(traj.segments)))
            segs = list(traj.segments)
            s = segs[k]
            segs[k] = Segment(s.t, s.p + 1e-3, s.v, s.a, s.dt)
            moved = check(Scenario((r,)), solved(**{r.id: Trajectory(tuple(segs))}))
            assert "discontinuity" in moved.kinds
            assert f"segments {k - 1} and {k} do not join" in moved.of_kind("discontinuity")[0].message


def test_report_repr_is_one_line_with_the_verdict_and_the_kinds() -> None:
    sc, plan, zones = two_robots(0.0, 0.0)  # both inside the zone at once, no noise
    bad = check(sc, plan, zones)
    r = repr(bad)
    assert "\n" not in r and len(r) < 160 and "Violation(" not in r and "PeakCheck(" not in r
    assert r.startswith("VerifyReport(ok=False, ")
    assert f"violations={len(bad.violations)}" in r and "kinds=['pair_conflict']" in r
    assert "robots=2" in r and "zones=1" in r
    sc, plan, zones = two_robots(0.0, 8.0)
    good = check(sc, plan, zones)
    assert good.ok and repr(good).startswith("VerifyReport(ok=True, violations=0, robots=2")
    assert "kinds" not in repr(good)
