"""Roadmaps: nodes joined by edges, their lanes, and routes turned into robot paths.

A :class:`Roadmap` is plain data: named nodes at points (m) and undirected
:class:`Edge` s between them, each with ``one_way`` (drive it from ``u`` to
``v`` only), ``lanes`` (1 or 2) and an optional ``speed`` limit (m/s).

Lanes (docs/model.md, section 1):

- a one-lane edge is ONE lane on the centre line, driven both ways unless it
  is one-way. Two robots meeting head-on on it share its whole stretch: the
  geometry makes that one conflict zone (head-on exclusion), so one of them
  must wait until the other has left the edge;
- a two-lane edge is two one-way lanes, each ``lane_offset`` to the right of
  the centre line in its direction of travel (right-hand traffic). The
  default offset, ``(width + CLEARANCE) / 2``, puts robots on opposite lanes
  ``width + CLEARANCE`` apart centre to centre: their swept areas keep
  ``CLEARANCE`` between them, so they never touch (tests check it with
  :mod:`pvtplan.geometry`).

Routes become polylines (:meth:`Roadmap.route_path`): each edge driven is its
lane's segment; at a node the incoming and outgoing lanes are joined where
their lines meet (one corner, the lanes extended or cut) when the heading
turns by at most 135 degrees, and otherwise (U-turns, a one-lane edge meeting
a two-lane edge straight on, or lanes too short to cut) by a straight
connector from the end of one lane to the start of the next. Collinear points
are removed. Every edge's ``speed`` becomes a :class:`~pvtplan.model.SpeedLimit`
over the stretch of the path that drives it (a connector takes the lower of
its two edges'); the turn speed at corners is the robot's business
(``Robot.effective_speed_limits``).

Shortest routes (:meth:`Roadmap.shortest_route`) minimise the length along the
centre lines; among equally short routes (within 1e-9 relative) the one with
the fewest heading changes wins, then the one whose node ids are smallest in
string order, step by step. Routing a grid or a lattice thus prefers straight
runs to staircases, and every tie has one answer.

networkx is imported only when a lane graph is first needed.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping, NamedTuple, Sequence

from .errors import InvalidInput
from .model import Point, SpeedLimit

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "CLEARANCE",
    "LANE_OFFSET",
    "Edge",
    "Node",
    "Roadmap",
    "RoutedPath",
    "lane_offset_for",
]

CLEARANCE = 0.5
"""Gap kept between robots that must never touch (opposite lanes, spots), m."""

_MAX_CORNER_DEG = 135.0  # sharper turns are joined by a connector: their corner would lie far off the node
_STRAIGHT = 1e-9  # |sin| of a heading change below which two directions count as one
_SAME_POINT = 1e-9  # m


def lane_offset_for(width: float, clearance: float = CLEARANCE) -> float:
    """The lane offset that keeps robots of ``width`` on opposite lanes ``clearance`` apart."""
    return (float(width) + float(clearance)) / 2.0


LANE_OFFSET = lane_offset_for(1.0)
"""Default lane offset, m: for the default 1 m wide robot, (1 + 0.5) / 2 = 0.75."""


class Node(NamedTuple):
    """A named point of a roadmap, m."""

    id: str
    x: float
    y: float


@dataclass(frozen=True)
class Edge:
    """An edge between nodes ``u`` and ``v``.

    one_way: drivable from u to v only (default: both ways).
    lanes: 1 (one lane on the centre line, both ways unless one-way) or 2
        (one lane per direction, each offset to its right; not one-way).
    speed: speed limit on it, m/s, > 0; None for none.
    """

    u: str
    v: str
    one_way: bool = False
    lanes: int = 1
    speed: float | None = None

    @property
    def name(self) -> str:
        return f"edge [{self.u}, {self.v}]"


class RoutedPath(NamedTuple):
    """A route on a roadmap as a robot's path.

    route: the node ids driven through, in order.
    path: the polyline (lane geometry, collinear points removed), m.
    speed_limits: the edges' speeds over the stretches that drive them.
    """

    route: tuple[str, ...]
    path: tuple[Point, ...]
    speed_limits: tuple[SpeedLimit, ...]


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


@dataclass(frozen=True)
class Roadmap:
    """Nodes, edges and the lane offset of two-lane edges (m, > 0).

    Build one with :meth:`from_mapping` (``{id: (x, y)}`` and ``[u, v]``
    pairs or :class:`Edge` s) or directly from tuples of :class:`Node` and
    :class:`Edge`. Bad input raises InvalidInput naming the node or edge.
    """

    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]
    lane_offset: float = LANE_OFFSET

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", tuple(Node(*n) for n in self.nodes))
        object.__setattr__(self, "edges", tuple(self.edges))
        self._check_nodes()
        self._check_edges()
        off = self.lane_offset
        if not (_is_number(off) and math.isfinite(off) and off > 0):
            raise InvalidInput(f"roadmap lane_offset must be > 0 m, got {off!r}")
        object.__setattr__(self, "lane_offset", float(off))

    def _check_nodes(self) -> None:
        if not self.nodes:
            raise InvalidInput("a roadmap needs at least one node")
        seen: set[str] = set()
        fixed: list[Node] = []
        for n in self.nodes:
            if not isinstance(n.id, str) or not n.id:
                raise InvalidInput(f"roadmap node ids must be non-empty strings, got {n.id!r}")
            if n.id in seen:
                raise InvalidInput(f"roadmap node {n.id!r} is defined twice")
            seen.add(n.id)
            if not (_is_number(n.x) and _is_number(n.y) and math.isfinite(n.x) and math.isfinite(n.y)):
                raise InvalidInput(f"roadmap node {n.id!r}: position must be finite numbers, got [{n.x!r}, {n.y!r}]")
            fixed.append(Node(n.id, float(n.x), float(n.y)))
        object.__setattr__(self, "nodes", tuple(fixed))

    def _check_edges(self) -> None:
        if not self.edges:
            raise InvalidInput("a roadmap needs at least one edge")
        pos = self._positions
        first: dict[frozenset[str], Edge] = {}
        fixed: list[Edge] = []
        for e in self.edges:
            if not isinstance(e, Edge):
                raise InvalidInput(f"roadmap edges must be Edge, got {type(e).__name__}")
            for end in (e.u, e.v):
                if end not in pos:
                    raise InvalidInput(f"roadmap {e.name}: unknown node {end!r}")
            if e.u == e.v:
                raise InvalidInput(f"roadmap {e.name}: self loop (an edge joins two different nodes)")
            (x0, y0), (x1, y1) = pos[e.u], pos[e.v]
            if math.hypot(x1 - x0, y1 - y0) <= _SAME_POINT:
                raise InvalidInput(f"roadmap {e.name}: zero-length edge (both nodes at [{x0:g}, {y0:g}])")
            key = frozenset((e.u, e.v))
            if key in first:
                raise InvalidInput(f"roadmap {e.name}: duplicate of {first[key].name}")
            first[key] = e
            if not isinstance(e.one_way, bool):
                raise InvalidInput(f"roadmap {e.name}: one_way must be true or false, got {e.one_way!r}")
            if isinstance(e.lanes, bool) or e.lanes not in (1, 2):
                raise InvalidInput(f"roadmap {e.name}: lanes must be 1 or 2, got {e.lanes!r}")
            if e.one_way and e.lanes == 2:
                raise InvalidInput(
                    f"roadmap {e.name}: a two-lane edge has one lane per direction, so it cannot be one-way"
                )
            speed = e.speed
            if speed is not None:
                if not (_is_number(speed) and math.isfinite(speed) and speed > 0):
                    raise InvalidInput(f"roadmap {e.name}: speed must be > 0 m/s, got {speed!r}")
                speed = float(speed)
            fixed.append(Edge(e.u, e.v, e.one_way, int(e.lanes), speed))
        object.__setattr__(self, "edges", tuple(fixed))

    @classmethod
    def from_mapping(
        cls,
        nodes: Mapping[str, Sequence[float]],
        edges: Iterable[Edge | Sequence[str]],
        lane_offset: float = LANE_OFFSET,
    ) -> Roadmap:
        """A roadmap from ``{id: (x, y)}`` and edges given as Edge or ``(u, v)``."""
        built_nodes: list[Node] = []
        for nid, xy in nodes.items():
            pt = list(xy)
            if len(pt) != 2:
                raise InvalidInput(f"roadmap node {nid!r}: position must be [x, y], got {list(xy)!r}")
            built_nodes.append(Node(nid, pt[0], pt[1]))
        built_edges: list[Edge] = []
        for e in edges:
            if isinstance(e, Edge):
                built_edges.append(e)
                continue
            ends = list(e)
            if len(ends) != 2:
                raise InvalidInput(f"roadmap edge {ends!r}: must be a pair of node ids")
            built_edges.append(Edge(ends[0], ends[1]))
        return cls(tuple(built_nodes), tuple(built_edges), lane_offset)

    # ------------------------------------------------------------------
    # lookups

    @property
    def _positions(self) -> dict[str, Point]:
        cached: dict[str, Point] | None = self.__dict__.get("_pos")
        if cached is None:
            cached = {n.id: (n.x, n.y) for n in self.nodes}
            object.__setattr__(self, "_pos", cached)
        return cached

    def position(self, node: str) -> Point:
        """Where ``node`` is, m."""
        try:
            return self._positions[node]
        except KeyError:
            raise InvalidInput(f"unknown roadmap node {node!r}") from None

    def has_node(self, node: str) -> bool:
        return node in self._positions

    def edge_length(self, e: Edge) -> float:
        (x0, y0), (x1, y1) = self._positions[e.u], self._positions[e.v]
        return math.hypot(x1 - x0, y1 - y0)

    @property
    def lane_graph(self) -> nx.DiGraph:
        """The lanes as a networkx DiGraph on the node ids: an arc (u, v) for
        every direction an edge may be driven, with ``edge`` (the Edge),
        ``length`` (centre line, m) and ``offset`` (to the right of the
        direction of travel, m: 0 on one-lane edges). Built once."""
        cached: nx.DiGraph | None = self.__dict__.get("_lanes")
        if cached is None:
            import networkx as nx

            g = nx.DiGraph()
            g.add_nodes_from(n.id for n in self.nodes)
            for e in self.edges:
                length = self.edge_length(e)
                offset = self.lane_offset if e.lanes == 2 else 0.0
                g.add_edge(e.u, e.v, edge=e, length=length, offset=offset)
                if not e.one_way:
                    g.add_edge(e.v, e.u, edge=e, length=length, offset=offset)
            g.graph["min_length"] = min(self.edge_length(e) for e in self.edges)
            cached = g
            object.__setattr__(self, "_lanes", cached)
        return cached

    # ------------------------------------------------------------------
    # routes

    def check_route(self, route: Sequence[str]) -> tuple[str, ...]:
        """``route`` as a tuple after checking it: at least 2 known nodes,
        consecutive ones joined by an edge drivable in that direction."""
        nodes = tuple(route)
        if len(nodes) < 2:
            raise InvalidInput(f"route needs at least 2 nodes, got {len(nodes)}")
        for k, nid in enumerate(nodes):
            if not self.has_node(nid):
                raise InvalidInput(f"route[{k}]: unknown node {nid!r}")
        g = self.lane_graph
        for k, (a, b) in enumerate(zip(nodes, nodes[1:])):
            if g.has_edge(a, b):
                continue
            if g.has_edge(b, a):
                e: Edge = g[b][a]["edge"]
                raise InvalidInput(f"route[{k}] -> route[{k + 1}]: {e.name} is one-way from {e.u!r} to {e.v!r}, "
                                   f"the route drives it from {a!r} to {b!r}")
            raise InvalidInput(f"route[{k}] -> route[{k + 1}]: no edge joins {a!r} and {b!r}")
        return nodes

    def shortest_route(
        self,
        start: str,
        goal: str,
        *,
        leave_to: str | None = None,
        arrive_from: str | None = None,
    ) -> tuple[str, ...]:
        """The shortest route from ``start`` to ``goal`` (ties as the module says).

        leave_to: the route's second node, when the first move is fixed (a
            robot standing on a lane that leaves towards it).
        arrive_from: the route's second-to-last node, when the last move is fixed.
        Raises InvalidInput when a node is unknown, start is goal, or no
        route exists (one-way edges, a disconnected roadmap).
        """
        for what, nid in (("start", start), ("goal", goal), ("leave_to", leave_to), ("arrive_from", arrive_from)):
            if nid is not None and not self.has_node(nid):
                raise InvalidInput(f"{what}: unknown roadmap node {nid!r}")
        if start == goal:
            raise InvalidInput(f"start and goal are the same node {start!r}")
        g = self.lane_graph
        head: list[str] = []
        tail: list[str] = []
        source, before = start, None
        target, after = goal, None
        if leave_to is not None:
            if not g.has_edge(start, leave_to):
                raise InvalidInput(f"no lane leads from {start!r} to {leave_to!r}")
            head, source, before = [start], leave_to, start
        if arrive_from is not None:
            if not g.has_edge(arrive_from, goal):
                raise InvalidInput(f"no lane leads from {arrive_from!r} to {goal!r}")
            tail, target, after = [goal], arrive_from, goal
        core = self._fewest_turns(source, target, before, after)
        if core is None:
            raise InvalidInput(f"no route from {start!r} to {goal!r} on the roadmap (check one-way edges)")
        return tuple(head + core + tail)

    def _turns(self, a: str | None, b: str, c: str | None) -> int:
        """1 when the centre line's heading changes at b between a -> b and b -> c."""
        if a is None or c is None:
            return 0
        pos = self._positions
        (ax, ay), (bx, by), (cx, cy) = pos[a], pos[b], pos[c]
        d0x, d0y, d1x, d1y = bx - ax, by - ay, cx - bx, cy - by
        n0, n1 = math.hypot(d0x, d0y), math.hypot(d1x, d1y)
        cross = (d0x * d1y - d0y * d1x) / (n0 * n1)
        dot = d0x * d1x + d0y * d1y
        return 0 if abs(cross) < _STRAIGHT and dot > 0 else 1

    def _dist_to(self, target: str, source: str) -> tuple[dict[str, float], float] | None:
        """Distances to ``target`` (on the reversed lanes) of every node that can
        lie on a shortest route from ``source``; None when there is none.

        A* towards ``source``: the straight-line distance to it never exceeds
        a route's length (edges are straight), so every node of a shortest
        route is settled, with its exact distance, before the search passes
        the route's length.
        """
        g = self.lane_graph
        pos = self._positions
        sx, sy = pos[source]

        def h(u: str) -> float:
            x, y = pos[u]
            return math.hypot(x - sx, y - sy)

        dist: dict[str, float] = {}
        heap: list[tuple[float, float, str]] = [(h(target), 0.0, target)]
        limit = math.inf
        tol = 0.0
        while heap:
            f, d, u = heapq.heappop(heap)
            if u in dist:
                continue
            if f > limit + tol:
                break
            dist[u] = d
            if u == source:
                limit = d
                tol = 1e-9 * max(1.0, d)
            for w, data in g.pred[u].items():
                if w not in dist:
                    dw = d + data["length"]
                    heapq.heappush(heap, (dw + h(w), dw, w))
        if source not in dist:
            return None
        return dist, tol

    def _fewest_turns(self, source: str, target: str, before: str | None, after: str | None) -> list[str] | None:
        if source == target:
            return [source]
        found = self._dist_to(target, source)
        if found is None:
            return None
        dist, tol = found
        g = self.lane_graph
        tol = min(tol, 0.5 * g.graph["min_length"])  # keeps the shortest-route arcs acyclic

        def successors(u: str) -> list[str]:
            du = dist[u]
            return [w for w, data in g.succ[u].items() if w in dist and data["length"] + dist[w] <= du + tol]

        # the nodes of shortest routes from source, and the arcs between them
        reach = {source}
        stack = [source]
        succ: dict[str, list[str]] = {}
        while stack:
            u = stack.pop()
            succ[u] = [] if u == target else successors(u)
            for w in succ[u]:
                if w not in reach:
                    reach.add(w)
                    stack.append(w)
        preds: dict[str, list[str | None]] = {u: [] for u in reach}
        preds[source].append(before)
        for u, ws in succ.items():
            for w in ws:
                preds[w].append(u)
        # fewest turns to go from each state (node, node it was entered from), nearest first
        togo: dict[tuple[str, str | None], int] = {}
        for u in sorted(reach, key=lambda n: dist[n]):
            for p in preds[u]:
                if u == target:
                    togo[(u, p)] = self._turns(p, u, after)
                else:
                    togo[(u, p)] = min(self._turns(p, u, w) + togo[(w, u)] for w in succ[u])
        route = [source]
        prev, cur = before, source
        while cur != target:
            nxt = min(succ[cur], key=lambda w: (self._turns(prev, cur, w) + togo[(w, cur)], w))
            route.append(nxt)
            prev, cur = cur, nxt
        return route

    def route_path(self, route: Sequence[str]) -> RoutedPath:
        """The polyline and speed limits of driving ``route`` (checked first)."""
        nodes = self.check_route(route)
        lanes = [_Lane.of(self, a, b) for a, b in zip(nodes, nodes[1:])]
        joints = [_joint(l0, l1) for l0, l1 in zip(lanes, lanes[1:])]
        # a lane cut away (or reversed) by the corners at its two ends is joined by connectors instead
        changed = True
        while changed:
            changed = False
            for k, lane in enumerate(lanes):
                lo = joints[k - 1].s if k > 0 else 0.0
                hi = lane.length + (joints[k].t if k < len(joints) else 0.0)
                if hi - lo <= _SAME_POINT:
                    for j in (k - 1, k):
                        if 0 <= j < len(joints) and joints[j].corner:
                            joints[j] = _CONNECTOR
                            changed = True
        points: list[Point] = [lanes[0].at(0.0)]
        speeds: list[float | None] = []  # speed of the piece ending at points[k + 1]
        for k, lane in enumerate(lanes):
            hi = lane.length + (joints[k].t if k < len(joints) else 0.0)
            points.append(lane.at(hi))
            speeds.append(lane.edge.speed)
            if k < len(joints) and not joints[k].corner:
                points.append(lanes[k + 1].at(0.0))
                v0, v1 = lane.edge.speed, lanes[k + 1].edge.speed
                speeds.append(v1 if v0 is None else v0 if v1 is None else min(v0, v1))
        path, limits = _simplify(points, speeds)
        return RoutedPath(nodes, path, limits)

    def lane_segments(self) -> list[tuple[Point, Point]]:
        """Every lane as a segment, m: one per one-lane edge (its centre line),
        two per two-lane edge (each offset to its right), for figures."""
        out: list[tuple[Point, Point]] = []
        for e in self.edges:
            for a, b in [(e.u, e.v), (e.v, e.u)] if e.lanes == 2 else [(e.u, e.v)]:
                lane = _Lane.of(self, a, b)
                out.append((lane.at(0.0), lane.at(lane.length)))
        return out

    def restricted_to(self, routes: Iterable[Sequence[str]]) -> Roadmap:
        """The roadmap of the edges (and their nodes) that ``routes`` drive."""
        used: set[frozenset[str]] = set()
        for route in routes:
            used.update(frozenset(p) for p in zip(route, route[1:]))
        edges = tuple(e for e in self.edges if frozenset((e.u, e.v)) in used)
        keep = {x for e in edges for x in (e.u, e.v)}
        return Roadmap(tuple(n for n in self.nodes if n.id in keep), edges, self.lane_offset)

    def to_dict(self) -> dict[str, Any]:
        """The ``roadmap`` mapping of a scenario file (docs/formats.md): nodes,
        edges as ``[u, v]`` or ``[u, v, {options}]``, the lanes most edges have
        (when 2) and the lane offset, always written."""
        lanes = 2 if 2 * sum(1 for e in self.edges if e.lanes == 2) > len(self.edges) else 1
        edges: list[list[Any]] = []
        for e in self.edges:
            options: dict[str, Any] = {}
            if e.one_way:
                options["one_way"] = True
            if e.lanes != lanes:
                options["lanes"] = e.lanes
            if e.speed is not None:
                options["speed"] = e.speed
            edges.append([e.u, e.v, options] if options else [e.u, e.v])
        out: dict[str, Any] = {"nodes": {n.id: [n.x, n.y] for n in self.nodes}, "edges": edges}
        if lanes != 1:
            out["lanes"] = lanes
        out["lane_offset"] = self.lane_offset
        return out

    def __repr__(self) -> str:
        return f"Roadmap(nodes={len(self.nodes)}, edges={len(self.edges)}, lane_offset={self.lane_offset:g})"


@dataclass(frozen=True)
class _Lane:
    """One edge driven in one direction: its lane's line from start to end."""

    edge: Edge
    start: Point
    direction: Point
    length: float

    @classmethod
    def of(cls, roadmap: Roadmap, a: str, b: str) -> _Lane:
        data = roadmap.lane_graph[a][b]
        (ax, ay), (bx, by) = roadmap.position(a), roadmap.position(b)
        length = float(data["length"])
        dx, dy = (bx - ax) / length, (by - ay) / length
        off = float(data["offset"])
        # right of the direction of travel is (dy, -dx)
        return cls(data["edge"], (ax + off * dy, ay - off * dx), (dx, dy), length)

    def at(self, s: float) -> Point:
        return (self.start[0] + s * self.direction[0], self.start[1] + s * self.direction[1])


class _Joint(NamedTuple):
    """How two lanes meet at a node: at a corner ``t`` past the first lane's end
    and ``s`` past the second's start (both may be negative), or by a connector
    (t = s = 0) from one lane's end to the next one's start."""

    corner: bool
    t: float
    s: float


_CONNECTOR = _Joint(False, 0.0, 0.0)


def _joint(l0: _Lane, l1: _Lane) -> _Joint:
    (d0x, d0y), (d1x, d1y) = l0.direction, l1.direction
    cross = d0x * d1y - d0y * d1x
    dot = d0x * d1x + d0y * d1y
    ax, ay = l0.at(l0.length)
    bx, by = l1.start
    if abs(cross) < _STRAIGHT and dot > 0:
        if math.hypot(bx - ax, by - ay) <= _SAME_POINT:
            return _Joint(True, 0.0, 0.0)
        return _CONNECTOR
    if math.degrees(math.atan2(abs(cross), dot)) > _MAX_CORNER_DEG:
        return _CONNECTOR
    # A + t d0 = B + s d1
    rx, ry = bx - ax, by - ay
    t = (rx * d1y - ry * d1x) / cross
    s = (rx * d0y - ry * d0x) / cross
    return _Joint(True, t, s)


def _simplify(points: Sequence[Point], speeds: Sequence[float | None]) -> tuple[tuple[Point, ...], tuple[SpeedLimit, ...]]:
    """Drop repeated points and interior points where the path runs straight on
    (arc lengths do not change), and turn per-piece speeds into limits."""
    pts: list[Point] = [points[0]]
    cum = [0.0]
    piece_speed: list[float | None] = []
    for pt, v in zip(points[1:], speeds):
        step = math.hypot(pt[0] - pts[-1][0], pt[1] - pts[-1][1])
        if step <= _SAME_POINT:
            continue
        pts.append(pt)
        cum.append(cum[-1] + step)
        piece_speed.append(v)
    limits: list[SpeedLimit] = []
    for k, v in enumerate(piece_speed):
        if v is None:
            continue
        lo, hi = cum[k], cum[k + 1]
        if limits and limits[-1].v_max == v and abs(limits[-1].p_hi - lo) <= _SAME_POINT:
            limits[-1] = SpeedLimit(limits[-1].p_lo, hi, v)
        else:
            limits.append(SpeedLimit(lo, hi, v))
    keep: list[Point] = [pts[0]]
    for k in range(1, len(pts) - 1):
        (x0, y0), (x1, y1), (x2, y2) = keep[-1], pts[k], pts[k + 1]
        d0x, d0y, d1x, d1y = x1 - x0, y1 - y0, x2 - x1, y2 - y1
        n0, n1 = math.hypot(d0x, d0y), math.hypot(d1x, d1y)
        if abs(d0x * d1y - d0y * d1x) <= _STRAIGHT * n0 * n1 and d0x * d1x + d0y * d1y > 0:
            continue
        keep.append(pts[k])
    keep.append(pts[-1])
    return tuple(keep), tuple(limits)
