"""Monte Carlo execution (pvtplan.simulate) on hand-built plans whose
per-instant conflict probability is known in closed form, and against
verify's analytic peaks on the model of docs/model.md (presence, parking,
noise clocks, headway bands).

The older tests here were written for the paper's model and keep it
explicitly (``PAPER``): robots default to present / stay / the distance clock
since docs/model.md, which the tests further down exercise."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from typing import Any

import numpy as np
import pytest
from scipy.special import ndtr

from pvtplan.errors import InvalidInput, InvalidPlan
from pvtplan.model import Band, ConflictZone, Plan, Robot, Safety, Scenario, Segment, Trajectory
from pvtplan.simulate import BLOCK, SimulationReport, simulate, wilson

V = 2.0
L = 20.0


PAPER: dict[str, Any] = {"at_start": "absent", "at_goal": "leave", "noise": "time", "turn_speed": None}


def robot(rid: str, sigma: float, t0: float = 0.0, **kw: Any) -> Robot:
    """A robot cruising the straight 20 m path, in the paper's model unless ``kw`` says otherwise."""
    return Robot(rid, ((0.0, 0.0), (L, 0.0)), sigma=sigma, t_start=t0, **{"v_start": (V, V), **PAPER, **kw})


def cruise(t0: float) -> Trajectory:
    """Constant speed V along [0, L] from t0."""
    return Trajectory((Segment(t0, 0.0, V, 0.0, L / V),))


ZONE = (9.0, 11.0)  # centre reached 5 s after the start


def crossing(sigma_a: float, sigma_b: float, lag: float, p_eps: float = 0.01) -> tuple[Scenario, Plan, dict[tuple[str, str], list[ConflictZone]]]:
    """Robot b starts ``lag`` s after a; both cross ZONE at speed V."""
    sc = Scenario((robot("a", sigma_a), robot("b", sigma_b, lag)), safety=Safety(p_eps=p_eps))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(lag)})
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)]}
    return sc, plan, zones


def closed_form(t: np.ndarray, sigma: float, t0: float) -> np.ndarray:
    """P(robot cruising from t0 is inside ZONE at t), written out independently."""
    q = V * (t - t0)
    s = sigma * np.sqrt(np.maximum(t - t0, 0.0))
    if sigma == 0:
        return ((q > ZONE[0]) & (q < ZONE[1])).astype(float)
    with np.errstate(divide="ignore"):  # s = 0 before the start: q < 0 gives 1 - 1
        return np.asarray(ndtr((ZONE[1] - q) / s) - ndtr((ZONE[0] - q) / s))


@pytest.mark.parametrize("sigma_a, sigma_b, lag", [(0.3, 0.3, 1.0), (0.0, 0.4, 0.3), (0.5, 0.2, 1.5)])
def test_frequency_matches_analytic_probability(sigma_a: float, sigma_b: float, lag: float) -> None:
    sc, plan, zones = crossing(sigma_a, sigma_b, lag)
    rep = simulate(sc, plan, samples=20000, seed=7, zones=zones)
    row = rep.pairs[0]
    zs = row.zones[0]

    # the analytic peak is the maximum of the closed form
    t = np.linspace(0.0, L / V + lag, 200001)
    curve = closed_form(t, sigma_a, 0.0) * closed_form(t, sigma_b, lag)
    assert row.analytic_peak == pytest.approx(float(curve.max()), rel=1e-6, abs=1e-9)
    at_peak = float(closed_form(np.array([row.analytic_t_peak]), sigma_a, 0.0)[0]) * float(
        closed_form(np.array([row.analytic_t_peak]), sigma_b, lag)[0]
    )
    assert at_peak == pytest.approx(row.analytic_peak, rel=1e-9)

    # the analytic peak instant is on the grid, and the frequency there matches it
    assert row.analytic_t_peak in set(rep.times.tolist())
    lo, hi = zs.ci_at_analytic_peak
    assert lo <= row.analytic_peak <= hi
    assert abs(zs.freq_at_analytic_peak - row.analytic_peak) < 0.02

    # the whole curve: about 95 % of the pointwise intervals hold the closed form
    live = closed_form(rep.times, sigma_a, 0.0) * closed_form(rep.times, sigma_b, lag)
    keep = live > 0.02
    k = zs.counts[keep]
    c_lo, c_hi = wilson(k, rep.samples)
    covered = np.mean((c_lo <= live[keep]) & (live[keep] <= c_hi))
    assert keep.sum() > 50
    assert covered > 0.85

    # the peak frequency is at least the frequency at the analytic instant
    assert row.peak_freq >= zs.freq_at_analytic_peak
    assert row.ci_lo <= row.peak_freq <= row.ci_hi


def test_noiseless_simultaneous_crossing_always_conflicts() -> None:
    sc, plan, zones = crossing(0.0, 0.0, 0.0)
    rep = simulate(sc, plan, samples=1000, seed=0, zones=zones)
    row = rep.pairs[0]
    assert row.peak_freq == 1.0
    assert row.p_any == 1.0
    assert rep.fleet_p_any == 1.0
    assert row.analytic_peak == 1.0
    assert row.exceeds and rep.violation
    assert 4.5 < row.t_peak < 5.5


def test_noiseless_overlap_shorter_than_the_grid_step_is_seen() -> None:
    # b enters ZONE 0.995 s after a: they share it for 5 ms, a tenth of dt
    sc, plan, zones = crossing(0.0, 0.0, 0.995)
    rep = simulate(sc, plan, samples=200, seed=0, dt=0.05, zones=zones)
    assert rep.pairs[0].peak_freq == 1.0
    assert rep.violation
    # touching (b enters exactly as a leaves) is not a conflict
    sc, plan, zones = crossing(0.0, 0.0, 1.0)
    rep = simulate(sc, plan, samples=200, seed=0, dt=0.05, zones=zones)
    assert rep.pairs[0].peak_freq == 0.0
    assert not rep.violation


def test_far_apart_never_conflicts() -> None:
    sc, plan, zones = crossing(0.1, 0.1, 6.0)  # b reaches the zone 6 s after a left it
    rep = simulate(sc, plan, samples=5000, seed=3, zones=zones)
    row = rep.pairs[0]
    assert row.peak_freq == 0.0 and row.p_any == 0.0 and rep.fleet_p_any == 0.0
    assert row.ci_lo == 0.0 and 0.0 < row.ci_hi < 1e-3
    assert row.analytic_peak < 1e-12
    assert not rep.violation


def test_peak_well_above_p_eps_is_a_violation_and_at_p_eps_is_not() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0, p_eps=0.05)  # peak about 0.25
    assert simulate(sc, plan, samples=5000, seed=1, zones=zones).violation
    # a lag that puts the analytic peak at p_eps = 0.01 (found by bisection below)
    lo_lag, hi_lag = 1.0, 6.0
    for _ in range(60):
        mid = 0.5 * (lo_lag + hi_lag)
        t = np.linspace(0, 15, 30001)
        peak = float(np.max(closed_form(t, 0.3, 0.0) * closed_form(t, 0.3, mid)))
        lo_lag, hi_lag = (mid, hi_lag) if peak > 0.01 else (lo_lag, mid)
    sc, plan, zones = crossing(0.3, 0.3, hi_lag, p_eps=0.01)
    # seed 16 is one of the ~5 % of runs (2 of seeds 0-39 on the event-based
    # grid; seed 11 was one on the old regular grid) in which the largest of
    # ~300 per-instant frequencies has its pointwise lower bound above p_eps by
    # chance; the family-wise bound does not call that a violation (none of
    # seeds 0-39 does)
    rep = simulate(sc, plan, samples=10000, seed=16, zones=zones)
    row = rep.pairs[0]
    assert row.analytic_peak == pytest.approx(0.01, rel=1e-3)
    assert row.ci_lo > 0.01 > row.ci_lo_family
    assert not row.exceeds and not rep.violation


def test_same_seed_same_report_different_seed_different_numbers() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    r1 = simulate(sc, plan, samples=3000, seed=11, zones=zones)
    r2 = simulate(sc, plan, samples=3000, seed=11, zones=zones)
    r3 = simulate(sc, plan, samples=3000, seed=12, zones=zones)
    assert r1.to_dict(curves=True) == r2.to_dict(curves=True)
    assert r1 == r2
    assert not np.array_equal(r1.pairs[0].zones[0].counts, r3.pairs[0].zones[0].counts)
    assert r1.pairs[0].p_any != r3.pairs[0].p_any or r1.pairs[0].peak_freq != r3.pairs[0].peak_freq
    g1 = simulate(sc, plan, samples=1000, seed=np.random.default_rng(5), zones=zones)
    g2 = simulate(sc, plan, samples=1000, seed=np.random.default_rng(5), zones=zones)
    assert g1.to_dict(curves=True) == g2.to_dict(curves=True)


@pytest.mark.parametrize("samples", [5000, 5050, 37])
def test_results_do_not_depend_on_chunk_size(samples: int) -> None:
    sc, plan, zones = crossing(0.3, 0.4, 1.0)
    small = simulate(sc, plan, samples=samples, seed=4, chunk=500, zones=zones)
    large = simulate(sc, plan, samples=samples, seed=4, chunk=5000, zones=zones)
    odd = simulate(sc, plan, samples=samples, seed=4, chunk=1, zones=zones)
    assert small.to_dict(curves=True) == large.to_dict(curves=True) == odd.to_dict(curves=True)


def test_progress_is_reported_after_each_chunk() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    calls: list[tuple[int, int]] = []
    simulate(sc, plan, samples=1050, seed=0, chunk=2 * BLOCK, zones=zones, progress=lambda d, n: calls.append((d, n)))
    assert calls == [(200, 1050), (400, 1050), (600, 1050), (800, 1050), (1000, 1050), (1050, 1050)]


def test_fleet_probability_bounds_and_json() -> None:
    ra, rb, rc = robot("a", 0.3), robot("b", 0.3, 1.0), robot("c", 0.2, 0.5)
    sc = Scenario((ra, rb, rc))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(1.0), "c": cruise(0.5)})
    zones = {
        ("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)],
        ("a", "c"): [ConflictZone("a", "c", ZONE, ZONE), ConflictZone("a", "c", (15.0, 17.0), (3.0, 5.0))],
        ("b", "c"): [],
    }
    rep = simulate(sc, plan, samples=4000, seed=9, zones=zones)
    assert [(p.a, p.b) for p in rep.pairs] == [("a", "b"), ("a", "c")]
    ac = rep.pair("c", "a")
    assert len(ac.zones) == 2
    assert ac.peak_freq == max(z.peak_freq for z in ac.zones)
    assert ac.p_any >= max(z.p_any for z in ac.zones)
    assert ac.p_any <= sum(z.p_any for z in ac.zones) + 1e-12
    pairs_any = [p.p_any for p in rep.pairs]
    assert max(pairs_any) <= rep.fleet_p_any <= sum(pairs_any) + 1e-12
    lo, hi = rep.fleet_p_any_ci
    assert lo <= rep.fleet_p_any <= hi
    text = json.dumps(rep.to_dict())
    back = json.loads(text)
    assert back["pairs"][1]["a"] == "a" and back["samples"] == 4000
    assert isinstance(rep, SimulationReport)


def test_any_conflict_probability_matches_independent_estimate() -> None:
    # b without noise sits inside its zone for 1 s; p_any is then P(a enters
    # ZONE during that second), estimated here by a direct fine-step simulation
    sc, plan, zones = crossing(0.6, 0.0, 1.5)
    rep = simulate(sc, plan, samples=20000, seed=5, dt=0.005, zones=zones)
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 20.0, 0.005)
    n = 4000
    w = np.cumsum(rng.standard_normal((n, t.size - 1)) * math.sqrt(0.005), axis=1)
    x = V * t[1:] + 0.6 * w
    b_in = (V * (t[1:] - 1.5) > ZONE[0]) & (V * (t[1:] - 1.5) < ZONE[1])
    hit = ((x > ZONE[0]) & (x < ZONE[1]) & b_in).any(axis=1).mean()
    assert rep.pairs[0].p_any == pytest.approx(hit, abs=4 * math.sqrt(hit * (1 - hit) / n) + 0.005)


def test_bad_arguments_are_rejected() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    with pytest.raises(InvalidInput, match="samples"):
        simulate(sc, plan, samples=0, zones=zones)
    with pytest.raises(InvalidInput, match="seed"):
        simulate(sc, plan, seed="x", zones=zones)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="dt"):
        simulate(sc, plan, dt=-1.0, zones=zones)
    partial = Plan("hand", "hand", "solved", {"a": cruise(0.0)})
    with pytest.raises(InvalidPlan, match="'b'"):
        simulate(sc, partial, zones=zones)
    with pytest.raises(InvalidPlan, match="infeasible"):
        simulate(sc, Plan("hand", "hand", "infeasible", reason="blocked"), zones=zones)
    bad_zone = {("a", "z"): [ConflictZone("a", "z", ZONE, ZONE)]}
    with pytest.raises(InvalidInput, match="'z'"):
        simulate(sc, plan, zones=bad_zone)


def test_parked_robots_keep_the_drift_they_arrived_with() -> None:
    # both brake to rest at their goals (arrival t = 10.5 s) and stay; the zones
    # lie just past the goals. Under the paper's old reading the drift kept
    # growing and the peak came near t = 100 s; in docs/model.md a parked robot
    # keeps the drift it arrived with, so the curve is constant from 10.5 s on
    # and one instant stands for all of it
    beyond = (L + 0.5, L + 2.0)
    stop = Trajectory((Segment(0.0, 0.0, V, 0.0, 9.5), Segment(9.5, 19.0, V, -2.0, 1.0)))
    park = {"at_goal": "stay"}
    sc = Scenario((robot("a", 0.3, **park), robot("b", 0.3, **park)))
    plan = Plan("hand", "hand", "solved", {"a": stop, "b": stop})
    zones = {("a", "b"): [ConflictZone("a", "b", beyond, beyond)]}
    rep = simulate(sc, plan, samples=20000, seed=8, zones=zones)
    row = rep.pairs[0]
    s = 0.3 * math.sqrt(10.5)
    one = float(ndtr((beyond[1] - L) / s) - ndtr((beyond[0] - L) / s))
    assert row.analytic_t_peak >= 10.5 - 1e-9
    assert row.analytic_peak == pytest.approx(one * one, rel=1e-9)
    lo, hi = wilson(int(round(row.zones[0].freq_at_analytic_peak * rep.samples)), rep.samples, 0.999)
    assert lo <= row.analytic_peak <= hi
    # after the arrival every tested instant sees the same executed positions
    after = rep.times > 10.5
    counts = row.zones[0].counts[after]
    assert counts.size >= 1 and np.all(counts == counts[0])
    assert row.exceeds  # the peak, about 0.08, is far above p_eps = 0.01


def _digest(a: np.ndarray, dtype: str) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=dtype).tobytes()).hexdigest()[:16]


def test_report_is_bit_for_bit_the_one_recorded() -> None:
    # First recorded at commit f2b9c6a, before simulate() was split into named
    # steps (three robots, one noiseless, four zones, one out of reach, several
    # chunks). The draws follow the documented stream rule, so any change here
    # changes what a seed means: it must be deliberate. Re-recorded once, on
    # purpose, for docs/model.md: the grid became event-based (instants only
    # where a zone can be reached, a few more near the ends of each elementary
    # interval: 575 -> 585 instants, 363 -> 587 tested cells) and increments
    # follow the noise clock, so the same seed draws other paths. The grid
    # holds verify's analytic peak instants, so a change in that search moves
    # them (and the times digest) by round-off without changing any count.
    sc = Scenario((robot("a", 0.3), robot("b", 0.25, 1.0), robot("c", 0.0, 0.5)))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(1.0), "c": cruise(0.5)})
    zones = {
        ("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)],
        ("a", "c"): [ConflictZone("a", "c", ZONE, ZONE), ConflictZone("a", "c", (15.0, 17.0), (3.0, 5.0))],
        ("b", "c"): [ConflictZone("b", "c", (4.0, 6.0), (9.5, 10.5))],
    }
    n = 1500
    rep = simulate(sc, plan, samples=n, seed=2024, chunk=300, zones=zones)
    assert (rep.times.size, _digest(rep.times, "<f8")) == (585, "51520c62fef75982")
    assert (round(rep.fleet_p_any * n), rep.tests) == (1403, 587)
    got = [
        (p.a, p.b, round(p.p_any * n), [(round(z.peak_freq * n), round(z.p_any * n), _digest(z.counts, "<i8")) for z in p.zones])
        for p in rep.pairs
    ]
    assert got == [
        ("a", "b", 765, [(404, 765, "d6eb6c1ebed26854")]),
        ("a", "c", 1403, [(1297, 1403, "2a14d9ab9f759852"), (0, 0, "8e2bd3192e1592ce")]),
        ("b", "c", 0, [(0, 0, "8e2bd3192e1592ce")]),
    ]


def test_report_repr_is_one_line_without_the_curves() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    rep = simulate(sc, plan, samples=500, seed=1, zones=zones)
    r = repr(rep)
    assert "\n" not in r and len(r) < 160 and "ZoneStats(" not in r and "array" not in r
    assert r.startswith(f"SimulationReport(samples=500, pairs=1, violation={rep.violation}, ")
    assert f"fleet_p_any={rep.fleet_p_any:.4g}" in r and f"peak_freq={rep.pairs[0].peak_freq:.4g}" in r


# --------------------------------------------------------------------------- the model, against verify's analytic peaks


def in_wilson(row_zone: Any, samples: int, value: float) -> bool:
    """``value`` lies in the 99.9 % Wilson interval of the frequency at the analytic peak."""
    k = int(round(row_zone.freq_at_analytic_peak * samples))
    lo, hi = wilson(k, samples, 0.999)
    return bool(lo <= value <= hi)


def test_a_present_robot_standing_in_a_zone_before_its_start() -> None:
    # b (no noise) stands at its start, inside its zone [-1, 1.5], until it
    # starts at 20 s; a crosses its own zone at 4.5-5.5 s with noise: the pair's
    # probability is a's chance of being in its zone, 1 - 2 Phi(-1 / s) at the centre
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, (-1.0, 1.5))]}
    present = Scenario((robot("a", 0.3), robot("b", 0.0, 20.0, at_start="present")))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(20.0)})
    rep = simulate(present, plan, samples=4000, seed=3, zones=zones)
    row = rep.pairs[0]
    t = np.linspace(0.0, 10.0, 200001)
    assert row.analytic_peak == pytest.approx(float(closed_form(t, 0.3, 0.0).max()), rel=1e-8)
    assert in_wilson(row.zones[0], rep.samples, row.analytic_peak)
    # the same robot absent before its start cannot conflict
    absent = Scenario((robot("a", 0.3), robot("b", 0.0, 20.0)))
    rep = simulate(absent, plan, samples=4000, seed=3, zones=zones)
    assert rep.pairs[0].peak_freq == 0.0 and rep.pairs[0].analytic_peak == 0.0 and rep.tests == 1


def test_a_robot_parked_in_a_zone() -> None:
    # a brakes to rest at its goal (20 m) at 10.5 s and stays, inside its zone
    # [19, 21], with the drift it arrived with (distance clock: sigma sqrt(20 m));
    # b crosses its zone at 24.5-25.5 s without noise
    stop = Trajectory((Segment(0.0, 0.0, V, 0.0, 9.5), Segment(9.5, 19.0, V, -2.0, 1.0)))
    zones = {("a", "b"): [ConflictZone("a", "b", (19.0, 21.0), ZONE)]}
    sc = Scenario((robot("a", 0.3, at_goal="stay", noise="distance"), robot("b", 0.0, 20.0)))
    plan = Plan("hand", "hand", "solved", {"a": stop, "b": cruise(20.0)})
    rep = simulate(sc, plan, samples=4000, seed=4, zones=zones)
    row = rep.pairs[0]
    s = 0.3 * math.sqrt(L)
    assert row.analytic_peak == pytest.approx(1.0 - 2.0 * float(ndtr(-1.0 / s)), rel=1e-9)
    assert 24.5 <= row.analytic_t_peak <= 25.5
    assert in_wilson(row.zones[0], rep.samples, row.analytic_peak)
    # b inside (24.5, 25.5) while a is parked: a's frozen position decides for the whole second
    cnt = row.zones[0].counts[(rep.times > 24.5 + 1e-3) & (rep.times < 25.5 - 1e-3)]
    assert cnt.size > 10 and np.all(cnt == cnt[0])


def waiting_pair(noise: str, wait: float = 42.0) -> tuple[Scenario, Plan, dict[tuple[str, str], list[ConflictZone]]]:
    """a drives to 8 m (1 m short of its zone 9-11 m), waits, then drives on;
    b, without noise, stands at its start inside its zone until it starts at
    45 s and has left it at 46 s (the plan of tests/test_verify.py)."""
    end = 5.0 + wait
    a = Trajectory(
        (Segment(0.0, 0.0, 0.0, 2.0, 1.0), Segment(1.0, 1.0, 2.0, 0.0, 3.0), Segment(4.0, 7.0, 2.0, -2.0, 1.0),
         Segment(5.0, 8.0, 0.0, 0.0, wait), Segment(end, 8.0, 0.0, 2.0, 1.0), Segment(end + 1.0, 9.0, 2.0, 0.0, 5.5))
    )
    b = Trajectory((Segment(end - 2.0, 0.0, 0.0, 2.0, 1.0), Segment(end - 1.0, 1.0, 2.0, 0.0, 9.5)))
    sc = Scenario((robot("a", 0.3, noise=noise, v_start=0.0),
                   robot("b", 0.0, end - 2.0, at_start="present", v_start=0.0)))
    plan = Plan("hand", "hand", "solved", {"a": a, "b": b})
    return sc, plan, {("a", "b"): [ConflictZone("a", "b", ZONE, (-1.0, 1.0))]}


def test_a_distance_clock_robot_waiting_next_to_a_zone_keeps_its_drift() -> None:
    sc, plan, zones = waiting_pair("distance")
    rep = simulate(sc, plan, samples=4000, seed=5, zones=zones)
    row = rep.pairs[0]
    s = 0.3 * math.sqrt(8.0)
    assert row.analytic_peak == pytest.approx(float(ndtr(3.0 / s) - ndtr(1.0 / s)), rel=1e-9)
    assert in_wilson(row.zones[0], rep.samples, row.analytic_peak)
    # its drift does not grow while it waits: the same samples are inside all along
    waiting = (rep.times > 5.0 + 1e-6) & (rep.times < 46.0 - 1e-6)
    cnt = row.zones[0].counts[waiting]
    assert cnt.size >= 1 and np.all(cnt == cnt[0])
    # with the time clock it does grow, and the frequencies follow the closed form
    sc, plan, zones = waiting_pair("time")
    rep = simulate(sc, plan, samples=4000, seed=5, zones=zones)
    row = rep.pairs[0]
    assert in_wilson(row.zones[0], rep.samples, row.analytic_peak)
    live = (rep.times > 6.0) & (rep.times < 45.0)
    t = rep.times[live]
    st = 0.3 * np.sqrt(t)
    ref = ndtr(3.0 / st) - ndtr(1.0 / st)
    c_lo, c_hi = wilson(row.zones[0].counts[live], rep.samples, 0.999)
    assert t.size > 5 and np.mean((c_lo <= ref) & (ref <= c_hi)) > 0.95
    assert len(set(row.zones[0].counts[live].tolist())) > 1


def test_a_leaving_robot_cannot_conflict_after_its_arrival() -> None:
    # a arrives at its goal (20 m, inside its zone [19, 21]) at 10 s; b stands
    # in its zone until 30 s. Leaving, a exists up to its arrival instant only;
    # staying, it stands there with its drift for as long as b does
    zones = {("a", "b"): [ConflictZone("a", "b", (19.0, 21.0), (-1.0, 1.0))]}
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(30.0)})
    b = robot("b", 0.0, 30.0, at_start="present")
    leave = simulate(Scenario((robot("a", 0.3), b)), plan, samples=2000, seed=6, zones=zones)
    z = leave.pairs[0].zones[0]
    assert np.all(z.counts[leave.times > 10.0] == 0)
    assert z.counts[leave.times <= 10.0].max() > 0  # on its way in it does conflict
    t = np.linspace(9.0, 10.0, 100001)
    st = 0.3 * np.sqrt(t)
    ref = float(np.max(ndtr((21.0 - V * t) / st) - ndtr((19.0 - V * t) / st)))
    assert leave.pairs[0].analytic_peak == pytest.approx(ref, rel=1e-8)
    assert in_wilson(z, leave.samples, leave.pairs[0].analytic_peak)
    # staying is an arrival at speed: a plan 'stay' robots cannot have, but the
    # sampler only reads positions; with it, conflicts go on after the arrival
    stay = simulate(Scenario((robot("a", 0.3, at_goal="stay"), b)), plan, samples=2000, seed=6, zones=zones)
    assert stay.pairs[0].zones[0].counts[stay.times > 10.0].max() > 0


def test_headway_band_counts_only_close_gaps() -> None:
    # b drives 3 m behind a on the same lane: both are in the long zone at once,
    # but the band (offset 0, half 2 m) admits a conflict only at gaps below 2 m
    long_zone = ConflictZone("a", "b", (2.0, 18.0), (2.0, 18.0))
    banded = dataclasses.replace(long_zone, band=Band(0.0, 2.0))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(1.5)})
    quiet = Scenario((robot("a", 0.0), robot("b", 0.0, 1.5)))
    assert simulate(quiet, plan, samples=200, seed=0, zones={("a", "b"): [long_zone]}).pairs[0].peak_freq == 1.0
    assert simulate(quiet, plan, samples=200, seed=0, zones={("a", "b"): [banded]}).pairs[0].peak_freq == 0.0
    # with noise the frequency estimates P(both in, |gap| < 2), which the
    # analytic min(P_a P_b, P(|gap| < 2)) bounds from above
    noisy = Scenario((robot("a", 0.4), robot("b", 0.4, 1.5)))
    rep = simulate(noisy, plan, samples=4000, seed=2, zones={("a", "b"): [banded]})
    row = rep.pairs[0]
    lo, _ = wilson(int(round(row.peak_freq * rep.samples)), rep.samples, 0.999)
    assert 0.0 < row.peak_freq and lo <= row.analytic_peak
    # and the gap alone, far from the zone ends, is a plain Gaussian: at t = 8 s
    # both are inside (2, 18) with certainty and the gap is N(-3, 0.4^2 (8 + 6.5))
    k = int(np.argmin(np.abs(rep.times - 8.0)))
    t8 = float(rep.times[k])
    sd = 0.4 * math.sqrt(t8 + (t8 - 1.5))
    ref = float(ndtr((2.0 + 3.0) / sd) - ndtr((-2.0 + 3.0) / sd))
    c_lo, c_hi = wilson(int(row.zones[0].counts[k]), rep.samples, 0.999)
    assert abs(t8 - 8.0) < 0.05 and c_lo <= ref <= c_hi


# --------------------------------------------------------------------------- plans that once crashed or took minutes


def test_the_grid_does_not_grow_with_idle_time() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    base = simulate(sc, plan, samples=200, seed=0, zones=zones)
    # the same crossing a day later
    late = 86400.0
    sc_late = Scenario((robot("a", 0.3, late), robot("b", 0.3, late + 1.0)))
    plan_late = Plan("hand", "hand", "solved", {"a": cruise(late), "b": cruise(late + 1.0)})
    far = simulate(sc_late, plan_late, samples=200, seed=0, zones=zones)
    assert abs(far.times.size - base.times.size) <= 2 and far.tests == base.tests
    # a robot waiting a million seconds next to its zone: bounded columns
    t0 = time.perf_counter()
    sc, plan, zones = waiting_pair("time", wait=1e6)
    rep = simulate(sc, plan, samples=500, seed=0, zones=zones)
    assert rep.times.size < 5000 and time.perf_counter() - t0 < 30.0
    assert rep.pairs[0].analytic_peak == pytest.approx(
        float(ndtr(3.0 * math.sqrt(math.log(3.0)) / 2.0) - ndtr(math.sqrt(math.log(3.0)) / 2.0)), rel=1e-9
    )


def test_round_off_arrival_speed_does_not_crash() -> None:
    # the last segment brakes to -4.4e-16 m/s: the old grid ran out to 1e16 s
    dt = 1.0 + 2.2e-16
    stop = Trajectory((Segment(0.0, 0.0, V, 0.0, 9.5), Segment(9.5, 19.0, V, -2.0, dt)))
    assert stop.v_arrival < 0
    sc = Scenario((robot("a", 0.2, at_goal="stay"), robot("b", 0.2, 5.0)))
    plan = Plan("hand", "hand", "solved", {"a": stop, "b": cruise(5.0)})
    zones = {("a", "b"): [ConflictZone("a", "b", ZONE, (15.0, 17.0))]}
    rep = simulate(sc, plan, samples=300, seed=0, zones=zones)
    assert rep.times.size < 5000 and rep.pairs[0].analytic_peak < 1e-6
