"""The named hard edge cases of tests/data/single_edge_cases.yaml.

Each case's hand-computed answer is checked against plan_motion (with our own
feasibility checker on its trajectory) and against the MILP reference, which
must never beat the hand answer (it is an upper bound) nor miss it by much.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from pvtplan.errors import Infeasible
from pvtplan.model import Box, Limits
from pvtplan.single import plan_motion
from reference.feasibility import violations
from reference.milp import milp_min_arrival

DATA = Path(__file__).parent / "data" / "single_edge_cases.yaml"
DT = 0.1


def _load() -> list[dict[str, Any]]:
    doc = yaml.safe_load(DATA.read_text())
    known = {"name", "length", "limits", "v_start", "v_goal", "t_start", "boxes", "expected"}
    cases = []
    for raw in doc["cases"]:
        unknown = set(raw) - known
        assert not unknown, f"case {raw.get('name')!r}: unknown keys {sorted(unknown)}"
        case = {**doc["defaults"], **raw}
        case["limits"] = Limits(**case["limits"])
        case["boxes"] = tuple(Box(*b) for b in case["boxes"])
        if isinstance(case["v_start"], list):
            case["v_start"] = tuple(case["v_start"])
        if case["v_goal"] is not None:
            case["v_goal"] = tuple(case["v_goal"])
        cases.append(case)
    names = [c["name"] for c in cases]
    assert len(names) == len(set(names)), "duplicate case names"
    return cases


CASES = _load()


def _kw(case: dict[str, Any]) -> dict[str, Any]:
    return {"v_start": case["v_start"], "v_goal": case["v_goal"], "t_start": case["t_start"]}


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_planner_on_edge_case(case: dict[str, Any]) -> None:
    args = (case["length"], case["limits"], case["boxes"])
    if case["expected"] == "infeasible":
        with pytest.raises(Infeasible):
            plan_motion(*args, **_kw(case))
        return
    traj = plan_motion(*args, **_kw(case))
    bad = violations(traj, *args, tol=1e-7, **_kw(case))
    assert not bad, "\n".join(bad)
    assert traj.arrival_time == pytest.approx(case["expected"], abs=1e-6)


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_milp_agrees_with_hand_answer(case: dict[str, Any]) -> None:
    args = (case["length"], case["limits"], case["boxes"])
    ref = milp_min_arrival(*args, dt=DT, refine=True, **_kw(case))
    if case["expected"] == "infeasible":
        assert not ref.found, f"MILP finds a motion arriving at {ref.arrival_time}"
        return
    assert ref.found and ref.arrival_time is not None, ref.status
    assert not violations(ref.trajectory(), *args, tol=1e-5, **_kw(case))
    # An upper bound within a grid step per box (plus the arrival's own step).
    assert case["expected"] - 1e-6 <= ref.arrival_time <= case["expected"] + DT * (len(case["boxes"]) + 1)
