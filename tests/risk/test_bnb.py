"""pvtplan.risk.bnb: the branch and bound on a function that is not a probability.

The search is generic: given features, values and a valid bound it must
find the maximum and the level set of any function. Here f is a sum of sines
with a Lipschitz bound, checked against dense sampling.
"""

from __future__ import annotations

import numpy as np

from pvtplan.risk._arrays import Array
from pvtplan.risk.bnb import _dense_partition, _level_set, _maximise, _merge

#: f(t) = sin t + 0.5 sin(3.1 t) has |f'| <= 1 + 1.55.
LIP = 2.55


def feat(t: Array) -> Array:
    return np.vstack((t, np.sin(t) + 0.5 * np.sin(3.1 * t)))


def value(x: Array) -> Array:
    return x[1]


def upper(x_lo: Array, x_hi: Array) -> Array:
    # the best a Lipschitz function can do between two known values
    out: Array = 0.5 * (x_lo[1] + x_hi[1]) + 0.5 * LIP * (x_hi[0] - x_lo[0])
    return out


def lower(x_lo: Array, x_hi: Array) -> Array:
    out: Array = 0.5 * (x_lo[1] + x_hi[1]) - 0.5 * LIP * (x_hi[0] - x_lo[0])
    return out


def test_maximise_finds_every_groups_maximum_within_its_tolerance() -> None:
    rng = np.random.default_rng(31)
    for _ in range(20):
        edges = np.sort(rng.uniform(0.0, 30.0, 7))
        lo, hi = edges[:-1], edges[1:]
        group = np.array([0, 0, 1, 1, 2, 2], dtype=np.int64)
        res = _maximise(feat, value, upper, lo, hi, group, 3, atol=1e-9, rtol=1e-9, t_ref=0.0)
        for g in range(3):
            ts = np.concatenate([np.linspace(lo[k], hi[k], 200001) for k in np.flatnonzero(group == g)])
            dense = float(value(feat(ts)).max())
            assert res.best[g] <= res.bound[g] <= res.best[g] + 1e-9 + 1e-9 * abs(res.best[g])
            assert dense <= res.bound[g] + 1e-12  # the certified bound holds
            assert float(value(feat(np.array([res.t[g]])))[0]) == res.best[g]  # attained where it says


def test_level_set_covers_the_dense_set_and_little_more() -> None:
    rng = np.random.default_rng(32)
    for _ in range(20):
        w_lo = float(rng.uniform(0.0, 5.0))
        w_hi = w_lo + float(rng.uniform(5.0, 25.0))
        level = float(rng.uniform(-1.2, 1.2))
        lo, hi = _dense_partition([], w_lo, w_hi, 32, 0.0)
        found = _level_set(feat, value, upper, lower, lo, hi, level, 0.0)
        ts = np.linspace(w_lo, w_hi, 400001)
        above = ts[value(feat(ts)) > level]
        inside = np.zeros(above.size, dtype=bool)
        for a, b in found:
            assert a < b
            inside |= (above >= a) & (above <= b)
        assert inside.all()
        for a, b in found:  # each end within 1e-9 of a crossing (or of the window)
            for e in (a, b):
                if w_lo < e < w_hi:
                    near = np.linspace(e - 1e-9, e + 1e-9, 3)
                    v = value(feat(near)) - level
                    assert v.min() <= 1e-12 and v.max() >= -1e-12


def test_merge_joins_overlapping_and_touching_intervals() -> None:
    got = _merge(np.array([5.0, 0.0, 1.0, 7.0, 2.0]), np.array([6.0, 1.0, 1.5, np.inf, 3.0]))
    assert got == [(0.0, 1.5), (2.0, 3.0), (5.0, 6.0), (7.0, np.inf)]
    assert _merge(np.array([]), np.array([])) == []
