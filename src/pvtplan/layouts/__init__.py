"""Layouts: scenarios of fleets on roadmaps (a warehouse lattice, MovingAI benchmark maps).

:func:`warehouse` builds aisles and cross aisles on a lattice with robots
between random spots; :func:`movingai` reads the MovingAI MAPF benchmark's
``.map`` and ``.scen`` files. Both route every robot on a
:class:`~pvtplan.roadmap.Roadmap` and keep it on the scenario.
"""

from __future__ import annotations

from .movingai import GridMap, ScenAgent, grid_roadmap, movingai, movingai_scenario, parse_map, parse_scen
from .warehouse import Spot, warehouse, warehouse_roadmap, warehouse_spots

__all__ = [
    "GridMap",
    "ScenAgent",
    "Spot",
    "grid_roadmap",
    "movingai",
    "movingai_scenario",
    "parse_map",
    "parse_scen",
    "warehouse",
    "warehouse_roadmap",
    "warehouse_spots",
]
