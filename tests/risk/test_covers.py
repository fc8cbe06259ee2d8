"""pvtplan.risk.covers: the strategy registry and what each cover does to both kinds of region."""

from __future__ import annotations

import math

import numpy as np
from risk_cases import random_traj

from pvtplan import risk
from pvtplan.model import COVERS, Box
from pvtplan.risk.covers import COVER_STRATEGIES, CoverStrategy


def test_registry_holds_one_strategy_per_cover_of_the_model() -> None:
    assert tuple(COVER_STRATEGIES) == COVERS
    for name, strategy in COVER_STRATEGIES.items():
        assert isinstance(strategy, CoverStrategy) and strategy.name == name


def test_tight_is_inside_safe_and_safe_spans_the_windows() -> None:
    # Both kinds of region: tight boxes never reach beyond the safe ones, and
    # the safe boxes are the windows (induced) or the obstacle's window.
    rng = np.random.default_rng(41)
    for _ in range(20):
        tr = random_traj(rng)
        a = float(rng.uniform(0.0, tr.path_length))
        zi = (a, a + 2.0)
        sigma, p_eps = float(rng.uniform(0.05, 0.6)), 0.01
        safe = risk.induced_region_cover(tr, sigma, zi, (0.0, 2.0), 0.3, 0.0, p_eps, cover="safe")
        tight = risk.induced_region_cover(tr, sigma, zi, (0.0, 2.0), 0.3, 0.0, p_eps, cover="tight", pieces=4)
        assert [(b.t_lo, b.t_hi) for b in safe] == [w for w in risk.active_windows(tr, sigma, zi, p_eps)
                                                    if any(b.t_lo == w[0] for b in safe)]
        for b in tight:
            # within its safe box; each width is certified to within 1e-4 of its
            # own true maximum, so a part holding the peak may be that much wider
            home = [s for s in safe if s.t_lo <= b.t_lo and b.t_hi <= s.t_hi]
            assert len(home) == 1
            half, tight_half = 0.5 * (home[0].p_hi - home[0].p_lo), 0.5 * (b.p_hi - b.p_lo)
            assert tight_half <= half + max(1e-6, 1e-4 * half)
        box = Box(float(rng.uniform(0.0, 5.0)), float(rng.uniform(6.0, 30.0)), 3.0, 4.0)
        safe_o = risk.obstacle_cover(box, sigma, 1.0, p_eps, cover="safe")
        tight_o = risk.obstacle_cover(box, sigma, 1.0, p_eps, cover="tight", pieces=4)
        assert len(safe_o) == 1 and (safe_o[0].t_lo, safe_o[0].t_hi) == (box.t_lo, box.t_hi)
        z = safe_o[0].p_hi - box.p_hi
        assert all(b.p_hi - box.p_hi <= z + max(1e-6, 1e-4 * (z + 0.5)) for b in tight_o)
        assert min(b.t_lo for b in tight_o) == box.t_lo and max(b.t_hi for b in tight_o) == box.t_hi


def test_paper_obstacle_cover_of_an_unbounded_window_is_the_safe_one() -> None:
    box = Box(2.0, math.inf, 3.0, 4.0)
    assert risk.obstacle_cover(box, 0.3, 0.0, 0.01, cover="paper") == risk.obstacle_cover(box, 0.3, 0.0, 0.01)
