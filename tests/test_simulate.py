"""Monte Carlo execution (pvtplan.simulate) on hand-built plans whose
per-instant conflict probability is known in closed form."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
from scipy.special import ndtr

from pvtplan.errors import InvalidInput, InvalidPlan
from pvtplan.model import ConflictZone, Plan, Robot, Safety, Scenario, Segment, Trajectory
from pvtplan.simulate import BLOCK, SimulationReport, simulate, wilson

V = 2.0
L = 20.0


def robot(rid: str, sigma: float, t0: float = 0.0) -> Robot:
    return Robot(rid, ((0.0, 0.0), (L, 0.0)), v_start=(V, V), sigma=sigma, t_start=t0)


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
    # seed 11 is one of the ~7 % of runs in which the largest of ~300 per-instant
    # frequencies has its pointwise lower bound above p_eps by chance; the
    # family-wise bound does not call that a violation
    rep = simulate(sc, plan, samples=10000, seed=11, zones=zones)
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


def test_analytic_peak_after_the_last_arrival_is_sampled() -> None:
    # both rest at their goals (arrival t = 11 s) while their drift grows; the
    # zones lie just past the goals, so the conflict probability peaks near t = 100 s
    beyond = (L + 0.5, L + 2.0)
    stop = Trajectory((Segment(0.0, 0.0, V, 0.0, 9.5), Segment(9.5, 19.0, V, -2.0, 1.0)))
    sc = Scenario(
        (Robot("a", ((0, 0), (L, 0)), v_start=(V, V), sigma=0.1), Robot("b", ((0, 0), (L, 0)), v_start=(V, V), sigma=0.1))
    )
    plan = Plan("hand", "hand", "solved", {"a": stop, "b": stop})
    zones = {("a", "b"): [ConflictZone("a", "b", beyond, beyond)]}
    rep = simulate(sc, plan, samples=20000, seed=8, zones=zones)
    row = rep.pairs[0]
    s = 0.1 * np.sqrt(row.analytic_t_peak)
    one = float(ndtr((beyond[1] - L) / s) - ndtr((beyond[0] - L) / s))
    assert row.analytic_t_peak > 50.0 > rep.window[1]
    assert row.analytic_peak == pytest.approx(one * one, rel=1e-9)
    lo, hi = row.zones[0].ci_at_analytic_peak
    assert lo <= row.analytic_peak <= hi
    assert row.exceeds  # the peak, about 0.08, is far above p_eps = 0.01


def _digest(a: np.ndarray, dtype: str) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=dtype).tobytes()).hexdigest()[:16]


def test_report_is_bit_for_bit_the_one_recorded_before_the_refactor() -> None:
    # Recorded with simulate.py as it was at commit f2b9c6a, before simulate()
    # was split into named steps (three robots, one noiseless, four zones, one
    # out of reach, several chunks). The draws follow the documented stream
    # rule, so any change here changes what a seed means: it must be deliberate.
    sc = Scenario((robot("a", 0.3), robot("b", 0.25, 1.0), robot("c", 0.0, 0.5)))
    plan = Plan("hand", "hand", "solved", {"a": cruise(0.0), "b": cruise(1.0), "c": cruise(0.5)})
    zones = {
        ("a", "b"): [ConflictZone("a", "b", ZONE, ZONE)],
        ("a", "c"): [ConflictZone("a", "c", ZONE, ZONE), ConflictZone("a", "c", (15.0, 17.0), (3.0, 5.0))],
        ("b", "c"): [ConflictZone("b", "c", (4.0, 6.0), (9.5, 10.5))],
    }
    n = 1500
    rep = simulate(sc, plan, samples=n, seed=2024, chunk=300, zones=zones)
    assert (rep.times.size, _digest(rep.times, "<f8")) == (575, "2d649469d5e341f4")
    assert (round(rep.fleet_p_any * n), rep.tests) == (1405, 363)
    got = [
        (p.a, p.b, round(p.p_any * n), [(round(z.peak_freq * n), round(z.p_any * n), _digest(z.counts, "<i8")) for z in p.zones])
        for p in rep.pairs
    ]
    assert got == [
        ("a", "b", 714, [(343, 714, "6f958a8869e833c3")]),
        ("a", "c", 1405, [(1315, 1405, "fe0ac07eb6037599"), (0, 0, "efdadc212be2db63")]),
        ("b", "c", 0, [(0, 0, "efdadc212be2db63")]),
    ]


def test_report_repr_is_one_line_without_the_curves() -> None:
    sc, plan, zones = crossing(0.3, 0.3, 1.0)
    rep = simulate(sc, plan, samples=500, seed=1, zones=zones)
    r = repr(rep)
    assert "\n" not in r and len(r) < 160 and "ZoneStats(" not in r and "array" not in r
    assert r.startswith(f"SimulationReport(samples=500, pairs=1, violation={rep.violation}, ")
    assert f"fleet_p_any={rep.fleet_p_any:.4g}" in r and f"peak_freq={rep.pairs[0].peak_freq:.4g}" in r
