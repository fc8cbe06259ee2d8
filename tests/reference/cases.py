"""Loader of the named edge cases in tests/data/single_edge_cases.yaml."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pvtplan.model import Box, Limits

EDGE_CASES = Path(__file__).resolve().parent.parent / "data" / "single_edge_cases.yaml"
_KEYS = {
    "name", "length", "limits", "v_start", "v_goal", "t_start", "horizon", "boxes", "expected",
    "at_goal", "at_start", "speed_limits",
}
_OPTIONAL = {"at_goal": "leave", "at_start": "absent", "speed_limits": []}


def load_edge_cases(path: Path = EDGE_CASES) -> list[dict[str, Any]]:
    """Cases with defaults filled in, limits as Limits and boxes as Box tuples."""
    doc = yaml.safe_load(path.read_text())
    cases = []
    for k, raw in enumerate(doc["cases"]):
        unknown = set(raw) - _KEYS
        if unknown:
            raise ValueError(f"{path.name}: cases[{k}] ({raw.get('name')!r}): unknown keys {sorted(unknown)}")
        case = {**_OPTIONAL, **doc["defaults"], **raw}
        case["limits"] = Limits(**case["limits"])
        case["boxes"] = tuple(Box(*b) for b in case["boxes"])
        if isinstance(case["v_start"], list):
            case["v_start"] = tuple(case["v_start"])
        if case["v_goal"] is not None:
            case["v_goal"] = tuple(case["v_goal"])
        case["speed_limits"] = tuple(tuple(float(x) for x in z) for z in case["speed_limits"])
        if case["expected"] != "infeasible" and not isinstance(case["expected"], (int, float)):
            raise ValueError(f"{path.name}: case {case['name']!r}: expected must be a time or 'infeasible'")
        cases.append(case)
    names = [c["name"] for c in cases]
    if len(names) != len(set(names)):
        raise ValueError(f"{path.name}: duplicate case names")
    return cases


def case_kwargs(case: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments shared by plan_motion, milp_min_arrival and violations."""
    return {
        "v_start": case["v_start"], "v_goal": case["v_goal"], "t_start": case["t_start"],
        "at_goal": case["at_goal"], "at_start": case["at_start"], "speed_limits": case["speed_limits"],
    }
