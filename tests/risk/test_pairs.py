"""pvtplan.risk.pairs: pair peaks and conflicts against dense grids and each other."""

from __future__ import annotations

import numpy as np
import pytest
from risk_cases import dense_product, random_pair, random_traj, traj

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.risk.occupancy import Occupancy
from pvtplan.risk.pairs import _peak_of, _Product


def test_pair_peak_deterministic_is_exactly_one_or_zero() -> None:
    tr_i = traj(0.0, 1.0, [(0.0, 10.0)])  # in (4, 6) during (4, 6)
    tr_j = traj(0.0, 2.0, [(0.0, 10.0)])  # in (9, 11) during (4.5, 5.5)
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (9.0, 11.0))
    assert pk.p == 1.0 and 4.5 < pk.t < 5.5
    assert float(risk.zone_probability(tr_i, 0.0, (4.0, 6.0), pk.t)) == 1.0
    # Touching but not overlapping in time (open zones): exactly 0.
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), tr_j, 0.0, (12.0, 14.0))  # j in (6, 7)
    assert pk.p == 0.0
    # A noisy robot before its start is deterministic too.
    late = traj(10.0, 2.0, [(0.0, 5.0)])  # comes in at 2 m/s, p = 2 (t - 10) before t = 10
    pk = risk.pair_peak(tr_i, 0.0, (4.0, 6.0), late, 0.8, (-11.0, -9.0))  # late in zone during (4.5, 5.5)
    assert pk.p == 1.0


def test_pair_peak_against_dense_grid() -> None:
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(60):
        tr_i, tr_j = random_traj(rng), random_traj(rng)
        li, lj = float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 5.0))
        ai = float(rng.uniform(-1.0, tr_i.path_length + 1.0))
        aj = float(rng.uniform(-1.0, tr_j.path_length + 1.0))
        zi, zj = (ai, ai + li), (aj, aj + lj)
        si = float(rng.choice([0.0, rng.uniform(0.0, 0.9)]))
        sj = float(rng.uniform(0.0, 0.9))
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
        t_end = max(tr_i.arrival_time, tr_j.arrival_time)
        ts = np.concatenate((np.linspace(-5.0, t_end + 20.0, 40001), np.geomspace(t_end + 20.0, 1e6, 3000)))
        dense = risk.zone_probability(tr_i, si, zi, ts) * risk.zone_probability(tr_j, sj, zj, ts)
        tol = max(1e-12, 1e-5 * pk.p)
        assert float(dense.max()) <= pk.p + tol
        attained = float(risk.zone_probability(tr_i, si, zi, pk.t) * risk.zone_probability(tr_j, sj, zj, pk.t))
        assert attained == pk.p
        checked += pk.p > 1e-6
    assert checked >= 15  # the sweep did exercise real peaks


def test_pair_peak_stopped_robots_search_the_infinite_tail() -> None:
    # i stops just short of its zone; j stops in its zone. P_i rises as s
    # grows, so the peak is long after both arrivals.
    tr_i = traj(0.0, 1.0, [(-0.5, 2.0)])  # stops at p = 1
    tr_j = traj(0.0, 0.0, [(0.0, 1.0)])  # waits at 0 forever
    pk = risk.pair_peak(tr_i, 0.2, (3.0, 5.0), tr_j, 0.05, (-1.0, 1.0))
    ts = np.geomspace(1.0, 1e6, 200001)
    dense = risk.zone_probability(tr_i, 0.2, (3.0, 5.0), ts) * risk.zone_probability(tr_j, 0.05, (-1.0, 1.0), ts)
    assert pk.t > 50.0
    assert float(dense.max()) <= pk.p * (1 + 1e-5)
    assert pk.p >= float(dense.max()) * (1 - 1e-6)


def test_pair_conflict_agrees_with_pair_peak() -> None:
    rng = np.random.default_rng(11)
    found = none = near = 0
    for _ in range(120):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        pk = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
        tol = max(1e-12, 1e-5 * pk.p)
        levels = [float(10 ** rng.uniform(-6.0, -0.5))]
        if 1e-9 < pk.p < 0.999:
            # just below and just above the peak: the hard cases
            levels += [pk.p * (1.0 - 1e-3), pk.p * (1.0 + 1e-3), pk.p * 0.5, pk.p * 2.0]
            near += 1
        for level in levels:
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level)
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
                attained = float(risk.zone_probability(tr_i, si, zi, hit.t) * risk.zone_probability(tr_j, sj, zj, hit.t))
                assert attained == hit.p
    assert found >= 40 and none >= 40 and near >= 20


def test_pair_conflict_none_is_certified_by_brute_force() -> None:
    rng = np.random.default_rng(12)
    nones = 0
    for _ in range(60):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        dense = dense_product(tr_i, si, zi, tr_j, sj, zj)
        for level in (float(10 ** rng.uniform(-6.0, -0.5)), dense * (1.0 + 1e-4), dense * 1.5):
            if not 0.0 < level < 1.0:
                continue
            hit = risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, level)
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
def test_quadratic_upper_bounds_the_product_inside_intervals() -> None:
    rng = np.random.default_rng(16)
    for _ in range(80):
        tr_i, _, zi, tr_j, _, zj = random_pair(rng)
        si, sj = float(rng.uniform(0.05, 0.9)), float(rng.uniform(0.05, 0.9))
        ti, tj = Occupancy(tr_i, si, zi), Occupancy(tr_j, sj, zj)
        prod = _Product((ti, tj))
        t_lo = max(ti.t0, tj.t0) + 0.01
        edges = np.sort(rng.uniform(t_lo, t_lo + 15.0, 30))
        # keep intervals within one segment of each trajectory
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
        a = float(rng.uniform(0.0, 15.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        level = float(10 ** rng.uniform(-4, -1))
        lo, hi = risk.exceed_window(tr, sigma, zone, level)
        ts = np.linspace(tr.t_start - 2.0, tr.arrival_time + 40.0, 4001)
        p = risk.zone_probability(tr, sigma, zone, ts)
        if sigma == 0.0:
            # the pair-check tolerance: a noiseless robot is inside only 1e-6 m past the edge
            q = tr.position(ts)
            p = ((q > zone[0] + 1e-6) & (q < zone[1] - 1e-6)).astype(float)
        above = ts[p > level]
        checked += above.size
        assert np.all((above >= lo) & (above <= hi)), (sigma, zone, level, lo, hi, above.min(), above.max())
    assert checked > 1000
    with pytest.raises(InvalidInput, match="level"):
        risk.exceed_window(tr, 0.1, (1.0, 2.0), 1.5)



def test_without_the_second_order_bound_the_answers_agree() -> None:
    # The second-order bound assumes s = sigma sqrt(t - t0); turned off (as a
    # noise clock would need), the rectangle bounds alone give the same peaks.
    rng = np.random.default_rng(17)
    compared = 0
    for _ in range(40):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        on = risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
        ti = Occupancy(tr_i, si, zi, det_tol=risk.DET_TOL, second_order=False)
        tj = Occupancy(tr_j, sj, zj, det_tol=risk.DET_TOL, second_order=False)
        with np.errstate(all="ignore"):
            off = _peak_of((ti, tj), 1e-12, 1e-5)
            assert not _Product((ti, tj)).second_order
        assert off is not None
        tol = max(1e-12, 1e-5 * max(on.p, off.p))
        assert abs(on.p - off.p) <= tol * 1.0001
        compared += on.p > 1e-6
    assert compared >= 10
