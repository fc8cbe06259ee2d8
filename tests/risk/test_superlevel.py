"""pvtplan.risk.superlevel: {q : P(q) > r} for a drift that depends on the position alone."""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr

from pvtplan import risk


def _dense(sigma: float, zone: tuple[float, float], qs: np.ndarray) -> np.ndarray:
    s = sigma * np.sqrt(np.maximum(qs, 0.0))
    with np.errstate(all="ignore"):
        p = ndtr((zone[1] - qs) / s) - ndtr((zone[0] - qs) / s)
    return np.where(s > 0.0, p, ((zone[0] < qs) & (qs < zone[1])).astype(float))


def test_hull_holds_every_position_above_the_level_and_no_more() -> None:
    rng = np.random.default_rng(61)
    found = 0
    for _ in range(160):
        a = float(rng.uniform(-3.0, 60.0))
        zone = (a, a + float(rng.uniform(0.1, 6.0)))
        sigma = float(10 ** rng.uniform(-2.0, 0.3))
        r = float(10 ** rng.uniform(-6.0, -0.01))
        with np.errstate(all="ignore"):
            hull = risk.superlevel_hull(sigma, zone, r)
        top = zone[1] + 80.0 if hull is None else max(zone[1] + 80.0, hull[1] + 5.0)
        qs = np.concatenate((np.linspace(min(zone[0], 0.0) - 30.0, top, 200001), [0.0]))
        above = qs[_dense(sigma, zone, qs) > r * (1 + 1e-9)]
        if hull is None:
            assert above.size == 0
            continue
        found += 1
        lo, hi = hull
        assert above.size == 0 or (lo <= above.min() and hi >= above.max())
        if above.size:
            step = (qs[-2] - qs[0]) / 200000
            # ends within a grid step of the set (on their outer side)
            assert lo >= above.min() - step - 1e-9 * (1 + abs(lo))
            assert hi <= above.max() + step + 1e-9 * (1 + abs(hi))
    assert found >= 100


def test_special_levels_and_noiseless() -> None:
    assert risk.superlevel_hull(0.3, (1.0, 2.0), 1.0) is None
    assert risk.superlevel_hull(0.0, (1.0, 2.0), 0.5) == (1.0, 2.0)
    assert risk.superlevel_hull(0.3, (1.0, 2.0), 0.0) == (-math.inf, math.inf)
    # behind the start the robot has no drift: exactly the part of the zone there
    with np.errstate(all="ignore"):
        lo, hi = risk.superlevel_hull(0.3, (-2.0, 1.0), 0.5)  # type: ignore[misc]
    assert lo == -2.0 and hi > 0.0
