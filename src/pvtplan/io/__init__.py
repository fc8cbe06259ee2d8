"""Scenario and plan files: validation at the boundary, atomic writes.

Scenario files (version 1) are YAML or JSON with the same fields; plan files
are JSON with ``"format": "pvtplan.plan/1"``. Every problem with a file is
reported as ONE :class:`InvalidScenario` / :class:`InvalidPlan` whose message
names the file, the robot (id, or index when the id is unusable) and the
field, e.g. ``"examples/x.yaml: robot 'h3': a_min must be < 0, got 0.5"``.

Every file this package writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: a reader never sees a half-written file, and a
failed write leaves the previous file untouched.

Layout: :mod:`.files` (atomic writes, reading, YAML/JSON, figures),
:mod:`.schema` (the pydantic boundary schema and its one-line messages),
:mod:`.scenario` and :mod:`.plan` (each file kind's reader and writer).
"""

from __future__ import annotations

from ..scenarios import SCENARIO_VERSION, scenario_to_dict
from .files import FIGURE_FORMATS, atomic_write_bytes, atomic_write_text, figure_format, save_figure
from .plan import PLAN_FORMAT, check_plan_against, load_plan, plan_from_dict, plan_to_dict, save_plan
from .scenario import load_scenario, save_scenario, scenario_from_dict

__all__ = [
    "FIGURE_FORMATS",
    "PLAN_FORMAT",
    "SCENARIO_VERSION",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_plan_against",
    "figure_format",
    "load_plan",
    "load_scenario",
    "plan_from_dict",
    "plan_to_dict",
    "save_figure",
    "save_plan",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]
