"""Executing plans on a real floor (docs/execution.md; the rule and its proof
are docs/model.md, section 8).

A plan is a timetable; on a floor it drifts. This package keeps its *orders*:

- :func:`dependency_graph` reads from a plan who passes every zone first
  (:mod:`.deps`);
- :func:`execute_plan` runs the plan closed-loop, many runs at once, under
  the noise model and injected faults (:mod:`.faults`), with or without the
  order-preserving supervisor, and reports collisions, deadlocks, makespans,
  waiting and stops (:mod:`.closedloop`, :mod:`.results`);
- :func:`replan` plans again from measured states, keeping the orders that
  are still feasible (:mod:`.replan`);
- :func:`export_samples` and :meth:`DependencyGraph.to_dict` hand a plan to a
  fleet controller (:mod:`.export`).
"""

from __future__ import annotations

from .closedloop import DEFAULT_DT, execute_plan, planned_stops
from .deps import (BASE_MARGIN, Dependency, DependencyGraph, Track, default_margin, dependency_graph, explicit_graph,
                   plan_tracks)
from .export import SAMPLE_COLUMNS, export_samples, write_deps, write_samples
from .faults import Fault, RandomStops, Slowdown, Stop, parse_fault, parse_faults
from .replan import Replan, closed_loop_replanner, load_states, replan
from .results import Collision, ExecutionReport, Trace

__all__ = [
    "DEFAULT_DT",
    "BASE_MARGIN",
    "SAMPLE_COLUMNS",
    "Collision",
    "Dependency",
    "DependencyGraph",
    "ExecutionReport",
    "Fault",
    "RandomStops",
    "Replan",
    "Slowdown",
    "Stop",
    "Trace",
    "Track",
    "closed_loop_replanner",
    "default_margin",
    "dependency_graph",
    "execute_plan",
    "explicit_graph",
    "export_samples",
    "load_states",
    "parse_fault",
    "parse_faults",
    "plan_tracks",
    "planned_stops",
    "replan",
    "write_deps",
    "write_samples",
]
