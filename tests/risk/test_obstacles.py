"""pvtplan.risk.obstacles: covers of known obstacles against brute force (paper eq. 4-8)."""

from __future__ import annotations

import numpy as np
from risk_cases import area, inside_any

from pvtplan import risk
from pvtplan.model import Box


def test_obstacle_sigma_zero_is_unchanged() -> None:
    box = Box(2.0, 5.0, 3.0, 4.0, kind="obstacle", source="x")
    for cover in ("paper", "safe", "tight"):
        assert risk.obstacle_cover(box, 0.0, 0.0, 0.01, cover=cover) == [box]
    # Entirely before the robot's start there is no drift either.
    assert risk.obstacle_cover(box, 0.7, 6.0, 0.01) == [box]


def test_obstacle_covers_contain_the_exact_region() -> None:
    rng = np.random.default_rng(3)
    for _ in range(40):
        t_lo = float(rng.uniform(-2.0, 20.0))
        box = Box(t_lo, t_lo + float(rng.uniform(0.2, 30.0)), 5.0, 5.0 + float(rng.uniform(0.2, 5.0)))
        sigma = float(rng.uniform(0.02, 1.0))
        t0 = float(rng.uniform(-5.0, 5.0))
        p_eps = float(10 ** rng.uniform(-4.0, -1.0))
        safe = risk.obstacle_cover(box, sigma, t0, p_eps, cover="safe")
        tight = risk.obstacle_cover(box, sigma, t0, p_eps, cover="tight", pieces=int(rng.integers(2, 10)))
        paper = risk.obstacle_cover(box, sigma, t0, p_eps, cover="paper")
        assert len(safe) == 1 and len(paper) == 1
        z = safe[0].p_hi - box.p_hi
        ts = np.linspace(box.t_lo, box.t_hi, 900)
        qs = np.linspace(box.p_lo - z - 3.0, box.p_hi + z + 3.0, 600)
        mask = risk.obstacle_forbidden(box, sigma, t0, p_eps, ts, qs)
        tt, qq = np.meshgrid(ts, qs, indexing="ij")
        for boxes in (safe, tight):
            assert np.all(inside_any(boxes, tt[mask], qq[mask]))
            for b in boxes:  # never smaller than the obstacle
                assert b.p_lo <= box.p_lo and b.p_hi >= box.p_hi
            assert min(b.t_lo for b in boxes) == box.t_lo and max(b.t_hi for b in boxes) == box.t_hi
        assert area(tight) <= area(safe) * (1 + 1e-9)
        # The certified maximum is not below the paper's sampled one.
        assert paper[0].p_hi <= safe[0].p_hi + 1e-9
        # Not loose either: within the stated tolerance of the widest exact half-width.
        fine = np.linspace(max(box.t_lo, t0), box.t_hi, 5001)
        h = risk.region_half_width(risk.drift_std(sigma, fine, t0), p_eps, box.p_hi - box.p_lo)
        z_true = max(float(h.max()) - 0.5 * (box.p_hi - box.p_lo), 0.0)
        assert z_true - 1e-9 <= z <= z_true + 1e-4 * float(h.max()) + 1e-6


def test_obstacle_extension_grows_then_shrinks() -> None:
    # A long window: z peaks inside it, so the certified max beats both ends.
    box = Box(0.0, 400.0, 0.0, 1.0)
    sigma, p_eps = 0.3, 0.01
    safe = risk.obstacle_cover(box, sigma, 0.0, p_eps)[0]
    ends = risk.region_half_width(risk.drift_std(sigma, [1e-9, 400.0], 0.0), p_eps, 1.0)
    assert safe.p_hi - 0.5 > float(np.max(ends)) - 0.5 + 1e-3

