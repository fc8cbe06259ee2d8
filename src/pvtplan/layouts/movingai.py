"""MovingAI MAPF benchmark maps and scenarios as pvtplan scenarios.

Formats (the benchmark's public plain-text formats):

- ``.map``: ``type octile``, ``height H``, ``width W``, ``map``, then H rows
  of W characters; ``.``, ``G`` (ground) and ``S`` (swamp) are passable,
  ``@``, ``O`` (out of bounds), ``T`` (trees) and ``W`` (water) are not.
  Row 0 is the top of the map; a cell is (x, y) = (column, row).
- ``.scen``: ``version 1``, then one agent per line, tab separated: bucket,
  map file, map width, map height, start x, start y, goal x, goal y, optimal
  length (in cells, diagonal moves sqrt 2).

The roadmap has a node ``c{x}_{y}`` at the centre of every free cell, at
(x * cell, (H - 1 - y) * cell) metres (north up), joined to its 8 neighbours
without corner cutting: a diagonal move needs both cells beside it free. That
is the move set the benchmark's optimal lengths assume, so every route's
length can be checked against the file (a mismatch, e.g. a scenario of
another map, is logged).

Routes. Each agent takes a shortest route (lengths compared exactly, as
counts of straight and diagonal moves), and on an octile grid there are
usually many. Among them it takes, in this order of importance, the one that
passes the fewest cells where another agent of the scenario starts or parks
(a robot standing there, before it departs or after it arrives, is in the
way of every robot that passes), then the fewest cells next to another
agent's goal (a robot parked there carries its drift for ever: on the
distance clock sigma sqrt(L), enough to reach back into the cell it came
from), then the fewest heading changes, then the smallest node ids step by
step. Straight runs become single segments. When no shortest route avoids a
spot (a door of a room map that is somebody's goal) the route passes it, and
the plan must order the two robots there; routes never get longer.

Cell size: 2.5 m by default. A robot's footprint (2 m x 1 m) turning at a
cell centre stays within hypot(1, 0.5) = 1.12 m of it, so robots standing in
neighbouring cells (any heading) keep 2.5 - 2 x 1.12 = 0.26 m apart, and
robots on neighbouring parallel rows keep 2.5 - 1 = 1.5 m apart: only robots
whose routes share or cross cells can conflict (tests check it with
pvtplan.geometry). Drift is another matter: a parked robot's drift can carry
it back towards the cell it arrived from (hence the second criterion of the
routes); a larger cell would not remove the conflicts that matter on room
maps, the routes that must pass a door somebody stands in.

Presence is MAPF's: agents stand at their start and stay at their goal
(``present``, ``stay``). MAPF agents may step aside; ours keep to their fixed
paths, so an agent that no plan could separate from one taken before it
(:mod:`.blocking`: e.g. its whole path lies in another's way) is skipped
and the file's next agent taken, with a warning naming the lines; the others
are then routed again without it. Noise: the model's default clock (``distance``),
sigma 0.1 sqrt(m); p_eps 0.01. The scenario keeps the roadmap of the edges
its routes drive.

Malformed files raise InvalidInput naming the file and the line.
"""

from __future__ import annotations

import heapq
import logging
import math
import os
from pathlib import Path
from typing import Mapping, NamedTuple

from ..errors import InvalidInput
from ..model import Cover, Limits, Robot, Safety, Scenario, ZoneModel
from ..roadmap import Edge, Node, Roadmap
from .blocking import blocked_pairs

__all__ = ["CELL", "GridMap", "ScenAgent", "grid_roadmap", "movingai", "movingai_scenario", "parse_map", "parse_scen"]

logger = logging.getLogger(__name__)

CELL = 2.5
"""Default cell size, m (see the module)."""

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")
_MAX_BYTES = 64 * 1024 * 1024

Cell = tuple[int, int]
Steps = tuple[int, int]
"""A route's length as (straight moves, diagonal moves): exact, so equal lengths compare equal."""

_SQRT2 = math.sqrt(2.0)
_DIRECTIONS = tuple((dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dx, dy) != (0, 0))


class GridMap(NamedTuple):
    """A parsed ``.map``: ``rows[y][x]`` is the character of cell (x, y)."""

    width: int
    height: int
    rows: tuple[str, ...]
    source: str

    def passable(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height and self.rows[y][x] in PASSABLE


class ScenAgent(NamedTuple):
    """One agent of a ``.scen`` file; ``line`` is its line number (1-based)."""

    line: int
    bucket: int
    map: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float


def _lines(text: str) -> list[str]:
    return [line.rstrip("\r\n") for line in text.split("\n")]


def _header_value(source: str, number: int, line: str, key: str) -> int:
    parts = line.split()
    if len(parts) != 2 or parts[0].lower() != key:
        raise InvalidInput(f"{source}:{number}: expected '{key} N', got {line.strip()!r}")
    try:
        value = int(parts[1])
    except ValueError:
        raise InvalidInput(f"{source}:{number}: {key} must be an integer, got {parts[1]!r}") from None
    if value < 1:
        raise InvalidInput(f"{source}:{number}: {key} must be >= 1, got {value}")
    return value


def parse_map(text: str, source: str = "<map>") -> GridMap:
    """Parse a MovingAI ``.map`` file's text; InvalidInput names ``source`` and the line."""
    lines = _lines(text)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines or lines[0].split() != ["type", "octile"]:
        got = lines[0].strip() if lines else ""
        raise InvalidInput(f"{source}:1: expected 'type octile', got {got!r}")
    sizes: dict[str, int] = {}
    number = 1
    for key in ("height", "width"):
        number += 1
        if number > len(lines):
            raise InvalidInput(f"{source}:{number}: expected 'height N' and 'width N', the file ends")
        word = lines[number - 1].split()[0].lower() if lines[number - 1].split() else ""
        name = word if word in ("height", "width") and word not in sizes else key
        sizes[name] = _header_value(source, number, lines[number - 1], name)
    number += 1
    if number > len(lines) or lines[number - 1].strip().lower() != "map":
        got = lines[number - 1].strip() if number <= len(lines) else ""
        raise InvalidInput(f"{source}:{number}: expected 'map', got {got!r}")
    height, width = sizes["height"], sizes["width"]
    body = lines[number:]
    if len(body) < height:
        raise InvalidInput(f"{source}:{number + len(body) + 1}: expected {height} map rows, the file has {len(body)}")
    if len(body) > height:
        raise InvalidInput(f"{source}:{number + height + 1}: more than the {height} map rows of the header")
    known = PASSABLE | BLOCKED
    for k, row in enumerate(body):
        at = number + k + 1
        if len(row) != width:
            raise InvalidInput(f"{source}:{at}: map row {k} has {len(row)} cells, the header says width {width}")
        bad = next((c for c in row if c not in known), None)
        if bad is not None:
            raise InvalidInput(f"{source}:{at}: map row {k}: unknown cell {bad!r} (column {row.index(bad)}); "
                               "passable: . G S, blocked: @ O T W")
    return GridMap(width, height, tuple(body), source)


def parse_scen(text: str, source: str = "<scen>") -> list[ScenAgent]:
    """Parse a MovingAI ``.scen`` file's text; InvalidInput names ``source`` and the line."""
    lines = _lines(text)
    head = lines[0].split() if lines else []
    if len(head) != 2 or head[0].lower() != "version" or head[1] not in ("1", "1.0"):
        raise InvalidInput(f"{source}:1: expected 'version 1', got {lines[0].strip() if lines else ''!r}")
    agents: list[ScenAgent] = []
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split("\t") if "\t" in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 9:
            raise InvalidInput(f"{source}:{k}: expected 9 fields (bucket, map, width, height, start x, start y, "
                               f"goal x, goal y, optimal length), got {len(fields)}")
        try:
            bucket, width, height, sx, sy, gx, gy = (int(fields[i]) for i in (0, 2, 3, 4, 5, 6, 7))
        except ValueError:
            raise InvalidInput(f"{source}:{k}: bucket, width, height and the coordinates must be integers") from None
        try:
            optimal = float(fields[8])
        except ValueError:
            raise InvalidInput(f"{source}:{k}: optimal length must be a number, got {fields[8]!r}") from None
        if not (math.isfinite(optimal) and optimal >= 0):
            raise InvalidInput(f"{source}:{k}: optimal length must be >= 0, got {fields[8]!r}")
        agents.append(ScenAgent(k, bucket, fields[1], width, height, (sx, sy), (gx, gy), optimal))
    if not agents:
        raise InvalidInput(f"{source}: no agents after the version line")
    return agents


def _read(path: str | os.PathLike[str]) -> str:
    p = Path(path)
    with p.open("rb") as fh:
        data = fh.read(_MAX_BYTES + 1)
    if len(data) > _MAX_BYTES:
        raise InvalidInput(f"{p}: larger than {_MAX_BYTES // (1024 * 1024)} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"{p}: not a text file ({exc.reason} at byte {exc.start})") from None


def _node(x: int, y: int) -> str:
    return f"c{x}_{y}"


def grid_roadmap(grid: GridMap, cell: float = CELL) -> Roadmap:
    """The free cells' roadmap: 8-connected without corner cutting (see the module)."""
    if not (math.isfinite(cell) and cell > 0):
        raise InvalidInput(f"cell must be > 0 m, got {cell!r}")
    nodes: list[Node] = []
    edges: list[Edge] = []
    free = grid.passable
    for y in range(grid.height):
        for x in range(grid.width):
            if not free(x, y):
                continue
            nodes.append(Node(_node(x, y), x * cell, (grid.height - 1 - y) * cell))
            for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
                if not free(x + dx, y + dy):
                    continue
                if dx and dy and not (free(x + dx, y) and free(x, y + dy)):
                    continue  # no corner cutting
                edges.append(Edge(_node(x, y), _node(x + dx, y + dy)))
    if not edges:
        raise InvalidInput(f"{grid.source}: no two neighbouring free cells: nothing to drive on")
    return Roadmap(tuple(nodes), tuple(edges))


def movingai_scenario(
    grid: GridMap,
    agents: list[ScenAgent],
    count: int,
    *,
    cell: float = CELL,
    scen_source: str = "<scen>",
    sigma: float = 0.1,
    p_eps: float = 0.01,
    length: float = 2.0,
    width: float = 1.0,
    limits: Limits | None = None,
    cover: Cover = "safe",
    zones: ZoneModel = "geometric",
    name: str | None = None,
    skip_blocking: bool = True,
) -> Scenario:
    """The first ``count`` agents of ``agents`` on ``grid`` as a scenario (see the module).

    skip_blocking: skip an agent that no plan could separate from one taken
        before it (:mod:`.blocking`; MAPF agents may step aside, ours keep to
        their paths) and take the next one of the file; False takes the first
        ``count`` as they are.
    InvalidInput names the scen file and line of an agent out of the map, on
    a blocked cell, sharing a start or goal with an earlier agent, or without
    a route; and ``agents`` when count is out of range or too few agents can
    be planned together.
    """
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= len(agents):
        raise InvalidInput(f"agents must be an integer in [1, {len(agents)}] ({scen_source} has {len(agents)}), "
                           f"got {count!r}")
    roadmap = grid_roadmap(grid, cell)
    lim = limits if limits is not None else Limits()
    digits = len(str(len(agents)))
    skipped: dict[int, str] = {}  # index in agents -> why
    while True:
        taken = _take(grid, agents, count, skipped, scen_source)
        if len(taken) < count:
            raise InvalidInput(f"agents: only {len(taken)} of the {len(agents)} agents of {scen_source} can be "
                               f"planned together on their fixed paths, {count} asked; skipped "
                               f"{', '.join(skipped[k] for k in sorted(skipped))}")
        routes = _routes(grid, roadmap, [agents[k] for k in taken], scen_source, cell)
        fleet = [Robot(f"a{k + 1:0{digits}d}", roadmap.route_path(route).path, length=length, width=width,
                       limits=lim, sigma=sigma, at_start="present", at_goal="stay")
                 for k, route in zip(taken, routes)]
        if not skip_blocking:
            break
        # an agent that no plan can separate from one before it goes; the
        # others are routed again without it (its cells no longer count against them)
        dropped = _blocked(fleet, zones, p_eps)
        if not dropped:
            break
        for at, why in dropped.items():
            skipped[taken[at]] = f"line {agents[taken[at]].line} ({why})"
    if skipped:
        logger.warning("%s: skipped %d agent(s) that no plan could separate from the ones before: %s",
                       scen_source, len(skipped), "; ".join(skipped[k] for k in sorted(skipped)))
    label = name if name is not None else f"{Path(grid.source).stem}-n{count}"
    return Scenario(tuple(fleet), safety=Safety(p_eps=p_eps, cover=cover, zones=zones), name=label,
                    roadmap=roadmap.restricted_to(routes))


def _blocked(fleet: list[Robot], zones: ZoneModel, p_eps: float) -> dict[int, str]:
    """The robots of ``fleet`` that no plan could separate from one kept before
    them (in order: a robot dropped does not count against later ones), with why."""
    dropped: dict[int, str] = {}
    for k in range(1, len(fleet)):
        kept = [j for j in range(k) if j not in dropped]
        hopeless = blocked_pairs([fleet[j] for j in kept] + [fleet[k]], [len(kept)], zones, p_eps)
        if hopeless:
            dropped[k] = hopeless[0].why
    return dropped


def _take(grid: GridMap, agents: list[ScenAgent], count: int, skipped: Mapping[int, str],
          scen_source: str) -> list[int]:
    """The first ``count`` agents not ``skipped`` (their indices), each checked
    against the map and the ones before it (InvalidInput naming its line)."""
    starts: dict[Cell, int] = {}
    goals: dict[Cell, int] = {}
    taken: list[int] = []
    for k, a in enumerate(agents):
        if len(taken) == count:
            break
        if k in skipped:
            continue
        _check_agent(grid, a, scen_source, starts, goals)
        starts[a.start], goals[a.goal] = a.line, a.line
        taken.append(k)
    return taken


def _check_agent(grid: GridMap, a: ScenAgent, scen_source: str, starts: Mapping[Cell, int],
                 goals: Mapping[Cell, int]) -> None:
    where = f"{scen_source}:{a.line}"
    if (a.width, a.height) != (grid.width, grid.height):
        raise InvalidInput(f"{where}: the agent's map is {a.width} x {a.height}, {grid.source} is "
                           f"{grid.width} x {grid.height}")
    for what, (x, y), seen in (("start", a.start, starts), ("goal", a.goal, goals)):
        if not (0 <= x < grid.width and 0 <= y < grid.height):
            raise InvalidInput(f"{where}: {what} ({x}, {y}) is outside the {grid.width} x {grid.height} map")
        if not grid.passable(x, y):
            raise InvalidInput(f"{where}: {what} ({x}, {y}) is a blocked cell ({grid.rows[y][x]!r})")
        if (x, y) in seen:
            raise InvalidInput(f"{where}: {what} ({x}, {y}) is also the {what} of the agent on line {seen[(x, y)]}")
    if a.start == a.goal:
        raise InvalidInput(f"{where}: start and goal are the same cell {a.start}")


def _routes(grid: GridMap, roadmap: Roadmap, agents: list[ScenAgent], scen_source: str,
            cell: float) -> list[tuple[str, ...]]:
    """Each agent's shortest route, of least :data:`Cost` against the other
    agents' starts and goals (InvalidInput naming the line of an agent without one)."""
    standing: dict[Cell, int] = {}
    beside: dict[Cell, int] = {}
    for a in agents:
        for c in (a.start, a.goal):
            standing[c] = standing.get(c, 0) + 1
        for n, _ in _moves(grid, a.goal):
            beside[n] = beside.get(n, 0) + 1
    out: list[tuple[str, ...]] = []
    for a in agents:
        found = _shortest_routes(grid, a.start, a.goal)
        if found is None:
            raise InvalidInput(f"{scen_source}:{a.line}: no route from {a.start} to {a.goal} on {grid.source}")
        # the agent's own start and goal do not count against it
        mine_standing = {**standing, a.start: standing[a.start] - 1, a.goal: standing[a.goal] - 1}
        mine_beside = dict(beside)
        for n, _ in _moves(grid, a.goal):
            mine_beside[n] -= 1
        route = tuple(_node(*c) for c in _best_route(found, mine_standing, mine_beside))
        length = sum(math.dist(roadmap.position(u), roadmap.position(v)) for u, v in zip(route, route[1:])) / cell
        if a.optimal > 0 and abs(length - a.optimal) > 1e-6 * max(1.0, a.optimal):
            logger.warning("%s:%d: route is %.6f cells long, the file's optimal length is %.6f (another map?)",
                           scen_source, a.line, length, a.optimal)
        out.append(route)
    return out


Cost = tuple[int, int, int]
"""What a route costs among equally short ones: (cells where another agent
stands or parks, cells beside another agent's goal, heading changes)."""


def _add(a: Cost, b: Cost) -> Cost:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _value(steps: Steps) -> float:
    return steps[0] + steps[1] * _SQRT2


def _moves(grid: GridMap, cell: Cell) -> list[tuple[Cell, Steps]]:
    """The neighbours of ``cell`` a route may move to (no corner cutting), with the move's steps."""
    x, y = cell
    out: list[tuple[Cell, Steps]] = []
    for dx, dy in _DIRECTIONS:
        if not grid.passable(x + dx, y + dy):
            continue
        if dx and dy:
            if grid.passable(x + dx, y) and grid.passable(x, y + dy):
                out.append(((x + dx, y + dy), (0, 1)))
        else:
            out.append(((x + dx, y + dy), (1, 0)))
    return out


def _octile(a: Cell, b: Cell) -> float:
    dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
    return abs(dx - dy) + min(dx, dy) * _SQRT2


def _distances_to(grid: GridMap, goal: Cell, start: Cell) -> dict[Cell, Steps] | None:
    """Exact distances to ``goal`` of every cell that can lie on a shortest
    route from ``start`` (None when there is no route).

    A* from the goal towards the start with the octile distance, which never
    exceeds a route's length: every cell of a shortest route is settled
    before the search passes the route's length. Lengths are kept as step
    counts, so two routes are equally short exactly when their counts agree
    (a + b sqrt 2 = a' + b' sqrt 2 only when a = a', b = b')."""
    best: dict[Cell, Steps] = {goal: (0, 0)}
    done: dict[Cell, Steps] = {}
    heap: list[tuple[float, Cell]] = [(_octile(goal, start), goal)]
    limit = math.inf
    while heap:
        f, cell = heapq.heappop(heap)
        if cell in done:
            continue
        if f > limit + 1e-9 * max(1.0, limit):
            break
        steps = best[cell]
        done[cell] = steps
        if cell == start:
            limit = _value(steps)
        for nxt, (da, db) in _moves(grid, cell):
            if nxt in done:
                continue
            cand = (steps[0] + da, steps[1] + db)
            old = best.get(nxt)
            if old is None or _value(cand) < _value(old) - 1e-9:
                best[nxt] = cand
                heapq.heappush(heap, (_value(cand) + _octile(nxt, start), nxt))
    return done if start in done else None


class _Routes(NamedTuple):
    """Every shortest route from ``start`` to ``goal``: each cell's next cells on one, and its distance to the goal."""

    start: Cell
    goal: Cell
    succ: dict[Cell, list[Cell]]
    dist: dict[Cell, Steps]


def _shortest_routes(grid: GridMap, start: Cell, goal: Cell) -> _Routes | None:
    """The shortest routes from ``start`` to ``goal`` (None when there is none)."""
    dist = _distances_to(grid, goal, start)
    if dist is None:
        return None
    succ: dict[Cell, list[Cell]] = {}
    stack = [start]
    while stack:
        cell = stack.pop()
        if cell in succ:
            continue
        a, b = dist[cell]
        succ[cell] = [] if cell == goal else [
            nxt for nxt, (da, db) in _moves(grid, cell) if dist.get(nxt) == (a - da, b - db)]
        stack.extend(n for n in succ[cell] if n not in succ)
    return _Routes(start, goal, succ, dist)


def _heading(a: Cell, b: Cell) -> Steps:
    return (b[0] - a[0], b[1] - a[1])


def _best_route(routes: _Routes, standing: Mapping[Cell, int], beside: Mapping[Cell, int]) -> list[Cell]:
    """The shortest route of least :data:`Cost` (``standing``: how many agents
    in whose way a robot on the cell would be; ``beside``: how many park next
    to it), then of smallest node ids step by step."""
    goal, succ = routes.goal, routes.succ

    def step_cost(cell: Cell, heading: Steps | None, nxt: Cell) -> Cost:
        turn = 0 if heading is None or heading == _heading(cell, nxt) else 1
        if nxt == goal:
            return (0, 0, turn)
        return (standing.get(nxt, 0), beside.get(nxt, 0), turn)

    # least cost to go from each (cell, heading it was entered with), the goal first
    togo: dict[tuple[Cell, Steps | None], Cost] = {}
    headings: list[Steps | None] = [None, *_DIRECTIONS]
    for cell in sorted(succ, key=lambda c: _value(routes.dist[c])):
        for heading in headings:
            togo[(cell, heading)] = (0, 0, 0) if cell == goal else min(
                _add(step_cost(cell, heading, n), togo[(n, _heading(cell, n))]) for n in succ[cell])
    route = [routes.start]
    before: Steps | None = None
    while route[-1] != goal:
        cell = route[-1]
        nxt = min(succ[cell], key=lambda n: (_add(step_cost(cell, before, n), togo[(n, _heading(cell, n))]),
                                             _node(*n)))
        before = _heading(cell, nxt)
        route.append(nxt)
    return route


def movingai(
    map_path: str | os.PathLike[str],
    scen_path: str | os.PathLike[str],
    agents: int,
    *,
    cell: float = CELL,
    sigma: float = 0.1,
    p_eps: float = 0.01,
    name: str | None = None,
    skip_blocking: bool = True,
) -> Scenario:
    """Read a ``.map`` and a ``.scen`` file and build the scenario of their
    first ``agents`` agents (see :func:`movingai_scenario`). FileNotFoundError
    when a file is missing; InvalidInput naming the file and line otherwise."""
    grid = parse_map(_read(map_path), str(map_path))
    entries = parse_scen(_read(scen_path), str(scen_path))
    return movingai_scenario(grid, entries, agents, cell=cell, scen_source=str(scen_path), sigma=sigma,
                             p_eps=p_eps, name=name, skip_blocking=skip_blocking)
