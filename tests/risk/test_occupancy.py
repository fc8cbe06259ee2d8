"""pvtplan.risk.occupancy: one robot's P(t), its windows, maxima and the cache,
on every presence and noise clock (docs/model.md, sections 2-3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from risk_cases import MODELS, random_model, random_pair, random_traj, ref_grid, ref_prob, traj

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Trajectory
from pvtplan.risk import PAPER, Occupancy, OccupancyCache, RobotModel
from pvtplan.risk.occupancy import occupancy_of


def test_probability_follows_the_model_definition() -> None:
    # risk's P(t) against the independent reference, on every model
    rng = np.random.default_rng(21)
    for _ in range(30):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.2, 0.8]))
        ts = ref_grid(tr)
        for model in MODELS:
            got = risk.zone_probability(tr, sigma, zone, ts, model=model)
            want = ref_prob(tr, sigma, zone, ts, model)
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-14)


def test_constant_before_the_start_and_after_the_arrival() -> None:
    # p = t - 10 from t = 10 to 20 (speed 1), zone (-1, 1) holds the start, (9, 11) the goal
    tr = traj(10.0, 1.0, [(0.0, 10.0)])
    sigma = 0.3
    for noise in ("time", "distance"):
        present = RobotModel(noise, "present", "stay")
        before = np.array([-1e6, 0.0, 9.999])
        # standing at its start without drift: exactly inside a zone around 0
        assert np.all(risk.zone_probability(tr, sigma, (-1.0, 1.0), before, model=present) == 1.0)
        assert np.all(risk.zone_probability(tr, sigma, (0.5, 1.0), before, model=present) == 0.0)
        absent = RobotModel(noise, "absent", "stay")
        assert np.all(risk.zone_probability(tr, sigma, (-1.0, 1.0), before, model=absent) == 0.0)
        # parked at L = 10 with the drift it had on arriving, forever
        s_end = sigma * math.sqrt(10.0)  # 10 s elapsed, 10 m driven: both clocks read 10
        after = np.array([20.0, 21.0, 1e3, 1e9, math.inf])
        p = risk.zone_probability(tr, sigma, (9.0, 11.0), after, model=present)
        want = float(risk.prob_inside(10.0, s_end, 9.0, 11.0))
        np.testing.assert_allclose(p, want, rtol=1e-12)
        gone = risk.zone_probability(tr, sigma, (9.0, 11.0), after[1:], model=RobotModel(noise, "present", "leave"))
        assert np.all(gone == 0.0)
    # while it waits the distance clock stands still, the time clock runs
    wait = traj(0.0, 0.0, [(1.0, 2.0), (-1.0, 2.0), (0.0, 50.0), (1.0, 1.0)])  # at p = 4 for t in [4, 54]
    t_w = np.array([4.0, 30.0, 54.0])
    s_dist = Occupancy(wait, 0.3, (0.0, 1.0), model=RobotModel("distance", "absent", "leave")).std(t_w)
    s_time = Occupancy(wait, 0.3, (0.0, 1.0), model=RobotModel("time", "absent", "leave")).std(t_w)
    np.testing.assert_allclose(s_dist, 0.3 * 2.0 * np.ones(3), rtol=1e-12)
    np.testing.assert_allclose(s_time, 0.3 * np.sqrt(t_w), rtol=1e-12)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_proximity_windows_hold_every_time_above_the_level() -> None:
    rng = np.random.default_rng(13)
    for _ in range(200):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.uniform(0.02, 0.9))
        level = float(10 ** rng.uniform(-12.0, -0.3))
        model = random_model(rng)
        term = Occupancy(tr, sigma, zone, model=model)
        ts = ref_grid(tr)
        p = ref_prob(tr, sigma, zone, ts, model)
        lo, hi = term.proximity(level)
        dyn = (ts >= tr.t_start) & (ts <= tr.arrival_time)
        assert np.all(p[dyn & ((ts < lo) | (ts > hi))] <= level), (lo, hi)
        assert tr.t_start <= lo and hi <= tr.arrival_time or lo > hi
        w_lo, w_hi = term.cover_window(level)
        assert np.all(p[(ts < w_lo) | (ts > w_hi)] <= level), (model, w_lo, w_hi)


def test_windows_are_above_the_level_inside_and_below_outside() -> None:
    rng = np.random.default_rng(17)
    checked = 0
    infinite = 0
    for _ in range(80):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.2, 0.8]))
        level = float(10 ** rng.uniform(-4.0, -0.5))
        model = random_model(rng)
        occ = Occupancy(tr, sigma, zone, model=model)
        windows = occ.windows(level)
        assert windows == risk.active_windows(tr, sigma, zone, level, model=model)
        ts = ref_grid(tr)
        p = ref_prob(tr, sigma, zone, ts, model)
        inside = np.zeros(ts.size, dtype=bool)
        for lo, hi in windows:
            assert lo < hi
            inside |= (ts > lo) & (ts < hi)
            infinite += not (math.isfinite(lo) and math.isfinite(hi))
        # every time above the level is in a window (or at the closed end of
        # an existence: the instant of the start or of the arrival)
        edge = np.isin(ts, [tr.t_start, tr.arrival_time])
        assert not np.any((p > level) & ~inside & ~edge)
        checked += int((p > level).sum())
        for lo, hi in windows:
            mid = np.linspace(max(lo, ts[0]), min(hi, ts[-1]), 11)[1:-1]
            assert np.any(ref_prob(tr, sigma, zone, mid, model) > level)
    assert checked > 10000 and infinite >= 5


def test_max_bound_is_certified_and_tight() -> None:
    rng = np.random.default_rng(23)
    for _ in range(60):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.1, 0.9]))
        model = random_model(rng)
        occ = Occupancy(tr, sigma, zone, model=model)
        cuts = np.sort(rng.uniform(tr.t_start - 3.0, tr.arrival_time + 3.0, 3))
        parts = [(-math.inf, float(cuts[0])), (float(cuts[0]), float(cuts[1])), (float(cuts[1]), float(cuts[2])),
                 (float(cuts[2]), math.inf), (float(cuts[1]), float(cuts[1]) + 1e-3)]
        with np.errstate(all="ignore"):
            bounds = occ.max_bound(parts)
        ts = ref_grid(tr)
        p = ref_prob(tr, sigma, zone, ts, model)
        for (lo, hi), bound in zip(parts, bounds):
            fine = np.linspace(max(lo, ts[0]), min(hi, ts[-1]), 20001)
            sel = np.concatenate((p[(ts > lo) & (ts < hi)], ref_prob(tr, sigma, zone, fine, model)))
            dense = float(sel.max())
            assert dense <= bound * (1 + 1e-12) + 1e-15, (lo, hi)
            if sigma > 0.0:
                assert bound <= dense * (1 + 1e-4) + 1e-9, (lo, hi, bound, dense)


def test_pair_check_tolerance_narrows_only_noiseless_zones() -> None:
    tr = random_traj(np.random.default_rng(18))
    occ = Occupancy(tr, 0.0, (1.0, 2.0), det_tol=1e-6)
    assert (occ.a, occ.b) == (1.0 + 1e-6, 2.0 - 1e-6)
    occ = Occupancy(tr, 0.3, (1.0, 2.0), det_tol=1e-6)
    assert (occ.a, occ.b) == (1.0, 2.0)
    # a noisy robot standing at its start has no drift: the tolerance applies to it there
    present = RobotModel("time", "present", "leave")
    assert Occupancy(tr, 0.3, (-1.0, 1e-7), model=present).pre == 1.0
    assert Occupancy(tr, 0.3, (-1.0, 1e-7), model=present, det_tol=1e-6).pre == 0.0
    with pytest.raises(InvalidInput, match="robot i: sigma"):
        Occupancy(tr, -1.0, (1.0, 2.0), who="robot i: ")
    with pytest.raises(InvalidInput, match="zone"):
        Occupancy(tr, 0.3, (2.0, 2.0))
    with pytest.raises(InvalidInput, match="noise"):
        RobotModel("odometry", "present", "stay")  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="model"):
        Occupancy(tr, 0.3, (1.0, 2.0), model="time")  # type: ignore[arg-type]


def test_cache_hands_back_the_same_occupancy_only_for_the_same_trajectory() -> None:
    rng = np.random.default_rng(18)
    tr = random_traj(rng)
    twin = Trajectory(tr.segments)  # equal, but another object
    cache = OccupancyCache(size=4)
    first = cache.get(tr, 0.3, (1.0, 2.0))
    assert cache.get(tr, 0.3, (1.0, 2.0)) is first
    assert occupancy_of(tr, 0.3, (1.0, 2.0), cache=cache) is first
    assert cache.get(twin, 0.3, (1.0, 2.0)) is not first
    assert cache.get(tr, 0.4, (1.0, 2.0)) is not first
    other = RobotModel("distance", "present", "stay")
    assert cache.get(tr, 0.3, (1.0, 2.0), model=other).model == other
    # with sigma 0 the pair-check tolerance makes another zone
    assert cache.get(tr, 0.0, (1.0, 2.0), det_tol=1e-6).a == 1.0 + 1e-6
    assert len(cache) == 4  # bounded: the least recently used went
    assert occupancy_of(tr, 0.3, (1.0, 2.0)) is not first  # no cache: always fresh
    cache.clear()
    assert len(cache) == 0 and cache.get(tr, 0.3, (1.0, 2.0)) is not first
    with pytest.raises(InvalidInput, match="sigma"):
        cache.get(tr, -1.0, (1.0, 2.0))


def test_cached_and_fresh_answers_are_identical() -> None:
    rng = np.random.default_rng(19)
    cache = OccupancyCache()
    for _ in range(30):
        tr_i, si, zi, tr_j, sj, zj = random_pair(rng)
        mi, mj = random_model(rng), random_model(rng)
        kw = dict(model_i=mi, model_j=mj)
        for _ in range(2):  # the second round is served from the cache
            assert risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, cache=cache, **kw) == risk.pair_peak(
                tr_i, si, zi, tr_j, sj, zj, **kw)
            assert risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, 0.01, cache=cache, **kw) == risk.pair_conflict(
                tr_i, si, zi, tr_j, sj, zj, 0.01, **kw)
            assert risk.exceed_window(tr_i, si, zi, 0.01, model=mi, cache=cache) == risk.exceed_window(
                tr_i, si, zi, 0.01, model=mi)
            cover = dict(model_i=mi, model_j=mj, length_j=tr_j.path_length + 1.0)
            assert risk.induced_region_cover(tr_i, si, zi, zj, sj, 0.0, 0.01, cache=cache,
                                             **cover) == risk.induced_region_cover(tr_i, si, zi, zj, sj, 0.0, 0.01,
                                                                                   **cover)
            assert risk.active_windows(tr_i, si, zi, 0.01, model=mi, cache=cache) == risk.active_windows(
                tr_i, si, zi, 0.01, model=mi)
    assert PAPER == RobotModel("time", "absent", "leave")
