"""plan_motion on the named hard edge cases of tests/data/single_edge_cases.yaml.

Each case's hand-computed answer is checked exactly, and the returned
trajectory is checked by our own feasibility checker. The same cases are
checked against the MILP reference in tests/test_reference_milp.py.
"""

from __future__ import annotations

from typing import Any

import pytest

from pvtplan.errors import Infeasible
from pvtplan.single import plan_motion
from reference.cases import case_kwargs, load_edge_cases
from reference.feasibility import violations

CASES = load_edge_cases()


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_planner_on_edge_case(case: dict[str, Any]) -> None:
    args = (case["length"], case["limits"], case["boxes"])
    horizon = case["horizon"]
    if case["expected"] == "infeasible":
        with pytest.raises(Infeasible):
            plan_motion(*args, horizon=horizon, **case_kwargs(case))
        return
    traj = plan_motion(*args, horizon=horizon, **case_kwargs(case))
    bad = violations(traj, *args, tol=1e-7, **case_kwargs(case))
    assert not bad, "\n".join(bad)
    assert traj.arrival_time == pytest.approx(case["expected"], abs=1e-6)
