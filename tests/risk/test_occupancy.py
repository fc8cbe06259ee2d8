"""pvtplan.risk.occupancy: one robot's P(t), its windows and the cache."""

from __future__ import annotations

import numpy as np
import pytest
from risk_cases import random_pair, random_traj

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Trajectory
from pvtplan.risk import Occupancy, OccupancyCache
from pvtplan.risk.occupancy import occupancy_of


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # internals, called without risk's errstate
def test_proximity_windows_hold_every_time_above_the_level() -> None:
    rng = np.random.default_rng(13)
    for _ in range(200):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.uniform(0.02, 0.9))
        level = float(10 ** rng.uniform(-12.0, -0.3))
        term = Occupancy(tr, sigma, zone)
        lo, hi = term.proximity(level)
        t_end = tr.arrival_time
        ts = np.concatenate((np.linspace(term.t0, t_end + 30.0, 4001), np.geomspace(t_end + 30.0, 1e7, 400)))
        p = risk.zone_probability(tr, sigma, zone, ts)
        outside = (ts < lo) | (ts > hi)
        assert np.all(p[outside] <= level), (lo, hi)
        w_lo, w_hi = term.cover_window(level)
        pre = np.linspace(tr.t_start - 20.0, term.t0, 500)
        p_pre = risk.zone_probability(tr, sigma, zone, pre)
        assert np.all(p_pre[(pre < w_lo) | (pre > w_hi)] <= level)
        assert np.all(p[(ts < w_lo) | (ts > w_hi)] <= level)



def test_windows_are_above_the_level_inside_and_below_outside() -> None:
    rng = np.random.default_rng(17)
    checked = 0
    for _ in range(60):
        tr = random_traj(rng)
        a = float(rng.uniform(-1.0, tr.path_length + 1.0))
        zone = (a, a + float(rng.uniform(0.5, 5.0)))
        sigma = float(rng.choice([0.0, rng.uniform(0.02, 0.9)], p=[0.2, 0.8]))
        level = float(10 ** rng.uniform(-4.0, -0.5))
        occ = Occupancy(tr, sigma, zone)
        windows = occ.windows(level)
        assert windows == risk.active_windows(tr, sigma, zone, level)
        ts = np.concatenate((np.linspace(tr.t_start - 5.0, tr.arrival_time + 30.0, 20001),
                             np.geomspace(tr.arrival_time + 30.0, 1e6, 2000)))
        p = risk.zone_probability(tr, sigma, zone, ts)
        inside = np.zeros(ts.size, dtype=bool)
        for lo, hi in windows:
            assert lo < hi
            inside |= (ts > lo) & (ts < hi)
        # every time above the level is in a window; a window holds times above it
        assert not np.any((p > level) & ~inside)
        checked += int((p > level).sum())
        for lo, hi in windows:
            if np.isfinite(lo) and np.isfinite(hi):
                mid = np.linspace(lo, hi, 11)[1:-1]
                assert np.any(risk.zone_probability(tr, sigma, zone, mid) > level)
    assert checked > 10000


def test_pair_check_tolerance_narrows_only_noiseless_zones() -> None:
    tr = random_traj(np.random.default_rng(18))
    occ = Occupancy(tr, 0.0, (1.0, 2.0), det_tol=1e-6)
    assert (occ.a, occ.b) == (1.0 + 1e-6, 2.0 - 1e-6)
    occ = Occupancy(tr, 0.3, (1.0, 2.0), det_tol=1e-6)
    assert (occ.a, occ.b) == (1.0, 2.0)
    with pytest.raises(InvalidInput, match="robot i: sigma"):
        Occupancy(tr, -1.0, (1.0, 2.0), who="robot i: ")
    with pytest.raises(InvalidInput, match="zone"):
        Occupancy(tr, 0.3, (2.0, 2.0))


def test_cache_hands_back_the_same_occupancy_only_for_the_same_trajectory() -> None:
    rng = np.random.default_rng(18)
    tr = random_traj(rng)
    twin = Trajectory(tr.segments)  # equal, but another object
    cache = OccupancyCache(size=3)
    first = cache.get(tr, 0.3, (1.0, 2.0))
    assert cache.get(tr, 0.3, (1.0, 2.0)) is first
    assert occupancy_of(tr, 0.3, (1.0, 2.0), cache=cache) is first
    assert cache.get(twin, 0.3, (1.0, 2.0)) is not first
    assert cache.get(tr, 0.4, (1.0, 2.0)) is not first
    # with sigma 0 the pair-check tolerance makes another zone
    assert cache.get(tr, 0.0, (1.0, 2.0), det_tol=1e-6).a == 1.0 + 1e-6
    assert len(cache) == 3  # bounded: the least recently used went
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
        for _ in range(2):  # the second round is served from the cache
            assert risk.pair_peak(tr_i, si, zi, tr_j, sj, zj, cache=cache) == risk.pair_peak(tr_i, si, zi, tr_j, sj, zj)
            assert risk.pair_conflict(tr_i, si, zi, tr_j, sj, zj, 0.01, cache=cache) == risk.pair_conflict(
                tr_i, si, zi, tr_j, sj, zj, 0.01)
            assert risk.exceed_window(tr_i, si, zi, 0.01, cache=cache) == risk.exceed_window(tr_i, si, zi, 0.01)
            assert risk.induced_region_cover(tr_i, si, zi, zj, sj, 0.0, 0.01, cache=cache) == risk.induced_region_cover(
                tr_i, si, zi, zj, sj, 0.0, 0.01)
            assert risk.active_windows(tr_i, si, zi, 0.01, cache=cache) == risk.active_windows(tr_i, si, zi, 0.01)
