"""pvtplan.risk.pairs: pair peaks and conflicts against dense grids and each
other, on every presence and noise clock (the dense grids use the reference
probabilities of risk_cases, not risk)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from risk_cases import MODELS, dense_product, random_model, random_pair, random_traj, ref_grid, ref_prob, traj

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Segment, Trajectory
from pvtplan.risk import RobotModel
from pvtplan.risk.occupancy import Occupancy
from pvtplan.risk.pairs import _peak_of, _Product

PRESENT_STAY = {n: RobotModel(n, "present", "stay") for n in ("time", "distance")}  # type: ignore[arg-type]


def test_pair_peak_deterministic_is_exactly_one_or_zero() -> None:
    tr_i = traj(0.0, 1.0, [(0.0, 10.0)])  # in (4, 6) during (4, 6)
    tr_j = traj(0.0, 2.0, [(0.0, 10.0)])  # in (9, 11) during (4.5, 5.5)
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (9.0, 11.0))
    assert pk.p == 1.0 and 4.5 < pk.t < 5.5
    assert float(risk.zone_probability(tr_i, 0.0, (4.0, 6.0), pk.t)) == 1.0
    # Touching but not overlapping in time (open zones): exactly 0.
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (12.0, 14.0))  # j in (6, 7)
    assert pk.p == 0.0
    # A noisy robot standing at its start before it starts is deterministic too.
    late = traj(10.0, 2.0, [(0.0, 5.0)])
    for noise in ("time", "distance"):
        model = RobotModel(noise, "present", "leave")  # type: ignore[arg-type]
        pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), late, 0.8, (-1.0, 1.0), model_j=model)
        assert pk.p == 1.0 and 4.0 < pk.t < 6.0
        # absent before its start, it cannot conflict then
        assert risk.pair_peak(tr_i, 0.0, (4.0, 6.0), late, 0.8, (-1.0, 1.0)).p == 0.0


def test_pair_peak_against_dense_grid() -> None:
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(80):
        tr_i, tr_j = random_traj(rng), random_traj(rng)
        li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
        zi, zj = (ai, ai + li), (aj, aj + lj)
        si = float(rng.choice([0.0, rng.uniform(0.0, 0.9)]))
        sj = float(rng.uniform(0.0, 0.9))
        mi, mj = random_model(rng), random_model(rng)
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, model_i=mi, model_j=mj)
        dense = dense_product(tr_i, si, zi, tr_j, sj, zj, mi, mj)
        assert dense <= pk.p + max(1e-12, 1e-5 * pk.p), (mi, mj)
        attained = float(risk.zone_probability(tr_i, si, zi, pk.t, model=mi)
                         * risk.zone_probability(tr_j, sj, zj, pk.t, model=mj))
        # attained where it says (a noiseless factor is the supremum at its zone's edge)
        assert attained == pk.p or (si == 0.0 and attained <= pk.p)
        checked += pk.p > 1e-6
    assert checked >= 20  # the sweep did exercise real peaks


@st.composite
def _trajectories(draw: st.DrawFn) -> Trajectory:
    """A start time, a start speed and 1-5 pieces of constant acceleration
    (a stop is clipped at rest; waits included)."""
    t, p = draw(st.floats(-5.0, 5.0)), 0.0
    v = draw(st.floats(0.0, 3.0))
    segs = []
    for _ in range(draw(st.integers(1, 5))):
        a = draw(st.sampled_from([0.0, draw(st.floats(-3.0, 2.0))]))
        dt = draw(st.floats(0.05, 6.0))
        if a < 0.0 and v + a * dt < 0.0:
            if v == 0.0:
                a = 0.0
            else:
                dt = -v / a
        seg = Segment(t, p, v, a, dt)
        segs.append(seg)
        t, p, v = seg.t_end, seg.p_end, max(seg.v_end, 0.0)
    return Trajectory(tuple(segs))


@settings(max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_trajectories(), _trajectories(), st.floats(0.0, 1.0), st.floats(0.01, 1.0), st.floats(-0.2, 1.1),
       st.floats(-0.2, 1.1), st.sampled_from(MODELS), st.sampled_from(MODELS))
def test_pair_peak_of_random_trajectories_is_the_dense_maximum(tr_i: Trajectory, tr_j: Trajectory, si: float,
                                                               sj: float, ui: float, uj: float, mi: RobotModel,
                                                               mj: RobotModel) -> None:
    # zones placed along each path (from before its start to past its goal)
    zi = (ui * tr_i.path_length - 1.0, ui * tr_i.path_length + 1.0)
    zj = (uj * tr_j.path_length - 1.5, uj * tr_j.path_length + 1.5)
    pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, model_i=mi, model_j=mj)
    dense = dense_product(tr_i, si, zi, tr_j, sj, zj, mi, mj)
    assert dense <= pk.p + max(1e-12, 1e-5 * pk.p)
    # and the peak is a value the pair has at its time, or right beside it: a
    # supremum the pair approaches without reaching (a robot with sigma ~ 0 at
    # its zone's edge is inside with probability 1/2 there, 1 just after)
    ts = pk.t + np.array([-1e-9, 0.0, 1e-9])
    at = float(np.max(ref_prob(tr_i, si, zi, ts, mi, risk.DET_TOL) * ref_prob(tr_j, sj, zj, ts, mj, risk.DET_TOL)))
    assert pk.p <= at * (1 + 1e-6) + 1e-12 or si == 0.0


def test_parked_robots_peak_right_after_both_arrive_and_stay_constant() -> None:
    # i parks at p = 10 in its zone (9, 12) at t = 10; j parks at p = 5 next
    # to its zone (5.5, 8) at t = 5. Once both have arrived the product is a
    # constant (frozen drifts): no late peak, no conflict at t = thousands of s.
    tr_i = traj(0.0, 1.0, [(0.0, 10.0)])
    tr_j = traj(0.0, 1.0, [(0.0, 5.0)])
    zi, zj = (9.0, 12.0), (5.5, 8.0)
    for noise in ("time", "distance"):
        model = PRESENT_STAY[noise]
        pk = risk.pair_peak(tr_i, 0.3, zi, tr_j, 0.3, zj, model_i=model, model_j=model)
        late = np.array([10.5, 1e3, 1e5, math.inf])
        vals = (risk.zone_probability(tr_i, 0.3, zi, late, model=model)
                * risk.zone_probability(tr_j, 0.3, zj, late, model=model))
        assert np.all(vals == vals[0]) and vals[0] > 0.0
        assert pk.p >= vals[0] and pk.t <= 11.0
        dense = dense_product(tr_i, 0.3, zi, tr_j, 0.3, zj, model, model)
        assert dense <= pk.p * (1 + 1e-5)
        level = 0.5 * float(vals[0])
        hit = risk.pair_conflict(tr_i, 0.3, zi, tr_j, 0.3, zj, level, model_i=model, model_j=model)
        assert hit is not None and hit.p > level and hit.t <= 11.0
        assert risk.pair_conflict(tr_i, 0.3, zi, tr_j, 0.3, zj, min(0.99, 1.5 * pk.p), model_i=model,
                                  model_j=model) is None
    # the paper's robots are gone once they arrive: nothing after t = 5
    assert risk.pair_peak(tr_i, 0.3, zi, tr_j, 0.3, zj).t <= 5.0


def test_single_instant_of_common_existence() -> None:
    # i leaves at t = 5 at p = 5 in its zone; j appears at t = 5 at p = 0 in
    # its zone: they exist together only at t = 5, and there they conflict.
    tr_i = traj(0.0, 1.0, [(0.0, 5.0)])
    tr_j = traj(5.0, 1.0, [(0.0, 5.0)])
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (-1.0, 1.0))
    assert pk.p == 1.0 and pk.t == 5.0
    pk = risk.pair_peak(tr_i, 0.2, (4.0, 6.0), tr_j, 0.2, (-1.0, 1.0))
    assert pk.t == 5.0
    assert pk.p == pytest.approx(float(risk.prob_inside(5.0, 0.2 * math.sqrt(5.0), 4.0, 6.0)), rel=1e-12)


def test_pair_conflict_agrees_with_pair_peak() -> None:
    rng = np.random.default_rng(11)
    found = none = near = 0
    for _ in range(120):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        mi, mj = random_model(rng), random_model(rng)
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, model_i=mi, model_j=mj)
        tol = max(1e-12, 1e-5 * pk.p)
        levels = [float(10 ** rng.uniform(-6.0, -0.5))]
        if 1e-9 < pk.p < 0.999:
            # just below and just above the peak: the hard cases
            levels += [pk.p * (1.0 - 1e-3), pk.p * (1.0 + 1e-3), pk.p * 0.5, pk.p * 2.0]
            near += 1
        for level in levels:
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level, model_i=mi, model_j=mj)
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
                attained = float(risk.zone_probability(tr_i, si, zi, hit.t, model=mi)
                                 * risk.zone_probability(tr_j, sj, zj, hit.t, model=mj))
                assert attained == hit.p or (min(si, sj) == 0.0 and attained <= hit.p)
    assert found >= 40 and none >= 40 and near >= 20


def test_pair_conflict_none_is_certified_by_brute_force() -> None:
    rng = np.random.default_rng(12)
    nones = 0
    for _ in range(60):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        mi, mj = random_model(rng), random_model(rng)
        dense = dense_product(tr_i, si, zi, tr_j, sj, zj, mi, mj)
        for level in (float(10 ** rng.uniform(-6.0, -0.5)), dense * (1.0 + 1e-4), dense * 1.5):
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level, model_i=mi, model_j=mj)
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
@pytest.mark.parametrize("noise", ["time", "distance"])
def test_quadratic_upper_bounds_the_product_inside_intervals(noise: str) -> None:
    rng = np.random.default_rng(16)
    checked = 0
    for _ in range(80):
        tr_i, _, zi, tr_j, _, zj = random_pair(rng)
        si, sj = float(rng.uniform(0.05, 0.9)), float(rng.uniform(0.05, 0.9))
        mi = RobotModel(noise, "present", "stay")  # type: ignore[arg-type]
        mj = random_model(rng)
        ti, tj = Occupancy(tr_i, si, zi, model=mi), Occupancy(tr_j, sj, zj, model=mj)
        prod = _Product((ti, tj))
        t_lo = max(ti.t0, tj.t0) + 0.01
        edges = np.sort(rng.uniform(t_lo, t_lo + 15.0, 30))
        # keep intervals within one segment of each trajectory (also past the arrivals)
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
                checked += 1
    assert checked > 100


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
        a = float(rng.uniform(-1.0, 15.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        level = float(10 ** rng.uniform(-4, -1))
        model = random_model(rng)
        lo, hi = risk.exceed_window(tr, sigma, zone, level, model=model)
        ts = ref_grid(tr)
        # with the pair-check tolerance: without drift inside only 1e-6 m past the edge
        p = ref_prob(tr, sigma, zone, ts, model, det_tol=risk.DET_TOL)
        above = ts[p > level]
        checked += above.size
        assert np.all((above >= lo) & (above <= hi)), (sigma, zone, level, lo, hi, above.min(), above.max())
    assert checked > 1000
    with pytest.raises(InvalidInput, match="level"):
        risk.exceed_window(tr, 0.1, (1.0, 2.0), 1.5)


def test_without_the_second_order_bound_the_answers_agree() -> None:
    # Turned off, the rectangle bounds alone give the same peaks.
    rng = np.random.default_rng(17)
    compared = 0
    for _ in range(40):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        mi, mj = random_model(rng), random_model(rng)
        on = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, model_i=mi, model_j=mj)
        ti = Occupancy(tr_i, si, zi, model=mi, det_tol=risk.DET_TOL, second_order=False)
        tj = Occupancy(tr_j, sj, zj, model=mj, det_tol=risk.DET_TOL, second_order=False)
        with np.errstate(all="ignore"):
            off = _peak_of(_Product((ti, tj)), 1e-12, 1e-5)
            assert not _Product((ti, tj)).second_order
        assert off is not None
        tol = max(1e-12, 1e-5 * max(on.p, off.p))
        assert abs(on.p - off.p) <= tol * 1.0001
        compared += on.p > 1e-6
    assert compared >= 10


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_the_running_clock_shortcut_is_the_general_bound() -> None:
    # the paper's robots keep the elapsed-time clock running wherever they are
    # searched: the shortcut must give the general formula's bound
    rng = np.random.default_rng(24)
    compared = 0
    for _ in range(40):
        tr_i, _, zi, tr_j, _, zj = random_pair(rng)
        ti, tj = Occupancy(tr_i, 0.3, zi), Occupancy(tr_j, 0.4, zj)
        prod = _Product((ti, tj))
        lo, hi = prod.support()
        if not (prod.running and lo < hi):
            continue
        edges = np.sort(rng.uniform(lo, hi, 12))
        x_lo, x_hi = prod.feat(edges[:-1]), prod.feat(edges[1:])
        fast = prod.refine(x_lo, x_hi)
        prod.running = False
        slow = prod.refine(x_lo, x_hi)
        both = np.isfinite(fast) & np.isfinite(slow)
        np.testing.assert_allclose(fast[both], slow[both], rtol=1e-9)
        assert np.array_equal(np.isfinite(fast), np.isfinite(slow))
        compared += int(both.sum())
    assert compared > 50
