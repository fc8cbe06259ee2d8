"""pvtplan.risk as its callers see it: the names they import and the input checks."""

from __future__ import annotations

import pytest
from risk_cases import traj

from pvtplan import risk
from pvtplan.errors import InvalidInput
from pvtplan.model import Box, Segment, Trajectory
from pvtplan.tolerances import DET_TOL

#: What the coordinator, the plots, the checks, the tests and the benchmarks
#: import from pvtplan.risk (every public name of the module it was).
NAMES = (
    "DET_TOL", "PAPER_SAMPLES", "Peak", "active_windows", "drift_std", "exact_forbidden", "exceed_window",
    "induced_region_cover", "obstacle_cover", "obstacle_forbidden", "pair_conflict", "pair_peak", "prob_inside",
    "region_half_width", "zone_probability", "Occupancy", "OccupancyCache", "PAPER", "RobotModel", "superlevel_hull",
)


def test_public_names_are_importable() -> None:
    for name in NAMES:
        assert hasattr(risk, name), name
        assert name in risk.__all__, name
    assert risk.DET_TOL == DET_TOL


def test_invalid_input_is_rejected() -> None:
    tr = traj(0.0, 1.0, [(0.0, 5.0)])
    with pytest.raises(InvalidInput, match="cover"):
        risk.induced_region_cover(tr, 0.1, (1.0, 2.0), (0.0, 1.0), 0.1, 0.0, 0.01, cover="loose")
    with pytest.raises(InvalidInput, match="p_eps"):
        risk.obstacle_cover(Box(0, 1, 0, 1), 0.1, 0.0, 1.5)
    with pytest.raises(InvalidInput, match="zone"):
        risk.pair_peak(tr, 0.1, (2.0, 1.0), tr, 0.1, (0.0, 1.0))
    backwards = Trajectory((Segment(0.0, 0.0, 1.0, -1.0, 3.0),))
    with pytest.raises(InvalidInput, match="non-decreasing"):
        risk.zone_probability(backwards, 0.1, (0.0, 1.0), 1.0)

