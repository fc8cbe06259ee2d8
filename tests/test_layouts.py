"""Layouts: the warehouse generator and MovingAI files (pvtplan.layouts), and their CLI commands."""

from __future__ import annotations

import heapq
import itertools
import math
import random
from pathlib import Path

import networkx as nx
import pytest
from shapely.geometry import LineString
from shapely.geometry import Point as ShapelyPoint
from typer.testing import CliRunner

from pvtplan import geometry
from pvtplan.cli import app
from pvtplan.errors import InvalidInput
from pvtplan.io import load_scenario, save_scenario
from pvtplan.layouts import (grid_roadmap, movingai, movingai_scenario, parse_map, parse_scen, warehouse,
                             warehouse_roadmap, warehouse_spots)
from pvtplan.layouts.warehouse import min_spacing
from pvtplan.model import Robot, Scenario
from pvtplan.roadmap import CLEARANCE, LANE_OFFSET, Roadmap

runner = CliRunner()


def centre_graph(roadmap: Roadmap) -> nx.DiGraph:
    """The roadmap's drivable directions with centre-line lengths, built here from the edges."""
    g = nx.DiGraph()
    for e in roadmap.edges:
        w = roadmap.edge_length(e)
        g.add_edge(e.u, e.v, w=w)
        if not e.one_way:
            g.add_edge(e.v, e.u, w=w)
    return g


def node_at(roadmap: Roadmap, point: tuple[float, float], within: float) -> str:
    near = [n.id for n in roadmap.nodes if math.dist((n.x, n.y), point) <= within + 1e-9]
    assert len(near) == 1, (point, near)
    return near[0]


# --------------------------------------------------------------------------
# warehouse


@pytest.mark.parametrize("lanes", [1, 2])
def test_warehouse_roadmap_shape(lanes: int) -> None:
    R, C, S = 4, 3, 8.0
    rm = warehouse_roadmap(R, C, S, lanes)
    # intersections, aisle midpoints and cross-aisle midpoints; each aisle segment is two half edges
    assert len(rm.nodes) == R * C + R * (C - 1) + C * (R - 1)
    assert len(rm.edges) == 2 * (R * (C - 1) + C * (R - 1))
    assert all(e.lanes == lanes and not e.one_way for e in rm.edges)
    assert all(rm.edge_length(e) == pytest.approx(S / 2) for e in rm.edges)
    xs = sorted({n.x for n in rm.nodes})
    ys = sorted({n.y for n in rm.nodes})
    assert xs[0] == 0 and xs[-1] == (C - 1) * S and ys[-1] == (R - 1) * S
    assert rm.lane_offset == pytest.approx(LANE_OFFSET)


def test_reference_layout_spots() -> None:
    # 10 x 6, 8 m: 60 intersections, 10 * 5 + 6 * 9 = 104 midpoints; two lanes: a spot per lane at a midpoint
    assert len(warehouse_spots(warehouse_roadmap(10, 6, 8.0, 1))) == 60 + 104
    assert len(warehouse_spots(warehouse_roadmap(10, 6, 8.0, 2))) == 60 + 2 * 104


@pytest.mark.parametrize(("lanes", "spacing"), [(1, 8.0), (2, 8.0), (1, 4.0), (2, 4.0), (1, 2.0), (2, 3.5)])
def test_spots_keep_a_clearance(lanes: int, spacing: float) -> None:
    spots = warehouse_spots(warehouse_roadmap(4, 4, spacing, lanes))
    assert spots
    for a, b in itertools.combinations(spots, 2):
        assert a.shape.distance(b.shape) >= CLEARANCE - 1e-9, (a.node, b.node)
    if lanes == 1:
        # on one lane the rule is the centre distance: >= footprint length + clearance
        rm = warehouse_roadmap(4, 4, spacing, lanes)
        pts = [rm.position(s.node) for s in spots]
        for p, q in itertools.combinations(pts, 2):
            if p[0] == q[0] or p[1] == q[1]:
                assert math.dist(p, q) >= 2.0 + CLEARANCE - 1e-9


def footprints_apart(robots: tuple[Robot, ...], at_goal: bool) -> float:
    shapes = [geometry.footprint(r, r.path_length if at_goal else 0.0) for r in robots]
    return min(a.distance(b) for a, b in itertools.combinations(shapes, 2))


@pytest.mark.parametrize("lanes", [1, 2])
def test_warehouse_robots_start_and_end_apart_and_are_routed(lanes: int) -> None:
    sc = warehouse(4, 3, 8.0, lanes, robots=12, seed=3)
    rm = sc.roadmap
    assert rm is not None and len(sc.robots) == 12
    # the footprints where they start (and where they end) keep the clearance
    assert footprints_apart(sc.robots, at_goal=False) >= CLEARANCE - 1e-9
    assert footprints_apart(sc.robots, at_goal=True) >= CLEARANCE - 1e-9
    g = centre_graph(rm)
    off = rm.lane_offset if lanes == 2 else 0.0
    for r in sc.robots:
        start = node_at(rm, r.path[0], off)
        goal = node_at(rm, r.path[-1], off)
        assert start != goal
        if lanes == 1:
            # on centre lines the path is a shortest route (its length, by networkx here)
            assert r.path_length == pytest.approx(nx.dijkstra_path_length(g, start, goal, weight="w"))
        else:
            # right-hand traffic: the robot starts off its node to the right of its first heading
            (x0, y0), (x1, y1) = r.path[0], r.path[1]
            d = math.hypot(x1 - x0, y1 - y0)
            right = ((y1 - y0) / d, -(x1 - x0) / d)
            nx_, ny_ = rm.position(start)
            side = (x0 - nx_) * right[0] + (y0 - ny_) * right[1]
            assert side == pytest.approx(off)


def _turns_back(robot: Robot) -> bool:
    """Whether the path reverses within a few metres (a U-turn into the other lane at a node)."""
    pts = robot.path
    for (ax, ay), (bx, by), (cx, cy), (dx, dy) in zip(pts, pts[1:], pts[2:], pts[3:]):
        u, w = (bx - ax, by - ay), (dx - cx, dy - cy)
        nu, nw = math.hypot(*u), math.hypot(*w)
        if math.hypot(cx - bx, cy - by) < 2.0 and (u[0] * w[0] + u[1] * w[1]) < -0.99 * nu * nw:
            return True
    return False


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_warehouse_routes_do_not_turn_back(seed: int) -> None:
    """A robot drawn on the lane away from its route was sent to the next node
    and back along the other lane (23 of 100 robots on seed 0), sharing its
    whole aisle with that lane's robots: it is drawn again instead."""
    sc = warehouse(robots=100, seed=seed)
    assert not [r.id for r in sc.robots if _turns_back(r)]


def test_warehouse_is_reproducible_by_seed() -> None:
    a = warehouse(4, 3, 8.0, 2, robots=8, seed=11)
    b = warehouse(4, 3, 8.0, 2, robots=8, seed=11)
    c = warehouse(4, 3, 8.0, 2, robots=8, seed=12)
    assert a == b
    assert [r.path for r in a.robots] != [r.path for r in c.robots]


def test_warehouse_presence_noise_and_parking() -> None:
    sc = warehouse(4, 3, 8.0, 2, robots=5, seed=0)
    for r in sc.robots:
        assert (r.at_start, r.at_goal, r.noise, r.sigma) == ("station", "leave", "distance", 0.1)
    assert sc.safety.p_eps == 0.01
    parked = warehouse(4, 3, 8.0, 2, robots=5, seed=0, park=True)
    assert all((r.at_start, r.at_goal) == ("present", "stay") for r in parked.robots)
    assert [r.path for r in parked.robots] == [r.path for r in sc.robots]


def test_warehouse_refusals_name_the_parameter() -> None:
    spots = len(warehouse_spots(warehouse_roadmap(2, 2, 8.0, 1)))
    with pytest.raises(InvalidInput, match=f"robots: {spots + 1} robots need {spots + 1} start spots"):
        warehouse(2, 2, 8.0, 1, robots=spots + 1)
    assert min_spacing(2) == pytest.approx(2 * (1.0 + CLEARANCE))
    with pytest.raises(InvalidInput, match="spacing 2.9 m is too small for two lanes"):
        warehouse(3, 3, 2.9, 2, robots=2)
    warehouse(3, 3, 2.9, 1, robots=2)  # one lane fits
    with pytest.raises(InvalidInput, match="aisles must be an integer >= 2"):
        warehouse(1, 3)
    with pytest.raises(InvalidInput, match="lanes must be 1 or 2"):
        warehouse(3, 3, 8.0, 3)


def test_warehouse_opposite_lanes_do_not_touch() -> None:
    rm = warehouse_roadmap(3, 4, 8.0, 2)
    aisle = ["r1c0", "r1c0e", "r1c1", "r1c1e", "r1c2", "r1c2e", "r1c3"]
    east = Robot("east", rm.route_path(aisle).path)
    west = Robot("west", rm.route_path(aisle[::-1]).path)
    assert geometry.conflict_zones(east, west) == []
    one = warehouse_roadmap(3, 4, 8.0, 1)
    east1 = Robot("east", one.route_path(aisle).path)
    west1 = Robot("west", one.route_path(aisle[::-1]).path)
    assert len(geometry.conflict_zones(east1, west1)) == 1  # one lane: head-on over the whole aisle


def test_warehouse_file_round_trip(tmp_path: Path) -> None:
    sc = warehouse(4, 3, 8.0, 2, robots=8, seed=0)
    target = tmp_path / "w.yaml"
    save_scenario(sc, target)
    back = load_scenario(target)
    assert back.roadmap == sc.roadmap
    assert [r.path for r in back.robots] == [r.path for r in sc.robots]


def test_cli_warehouse(tmp_path: Path) -> None:
    import inspect

    from pvtplan.cli import layouts as cli_layouts

    # the CLI's defaults are the library's, and the reference layout
    assert (cli_layouts.AISLES, cli_layouts.CROSS, cli_layouts.SPACING, cli_layouts.LANES) == (10, 6, 8.0, 2)
    params = inspect.signature(warehouse).parameters
    for name, value in [("aisles", cli_layouts.AISLES), ("cross", cli_layouts.CROSS), ("spacing", cli_layouts.SPACING),
                        ("lanes", cli_layouts.LANES), ("robots", cli_layouts.ROBOTS), ("sigma", cli_layouts.SIGMA),
                        ("p_eps", cli_layouts.P_EPS)]:
        assert params[name].default == value, name
    assert inspect.signature(movingai).parameters["cell"].default == cli_layouts.CELL
    out = tmp_path / "w.yaml"
    result = runner.invoke(app, ["scenario", "warehouse", "--robots", "30", "--seed", "4", "-o", str(out)])
    assert result.exit_code == 0, result.output
    sc = load_scenario(out)
    assert len(sc.robots) == 30 and sc.roadmap is not None
    assert sc.robots[0].path == warehouse(robots=30, seed=4).robots[0].path
    for args, flag in [
        (["--aisles", "1"], "--aisles"),
        (["--lanes", "3"], "--lanes"),
        (["--spacing", "2", "--lanes", "2"], "--spacing 2 is too small for --lanes 2"),
        (["--robots", "0"], "--robots"),
        (["--robots", "300"], "--robots: 300 robots need 300 start spots"),
        (["--sigma", "-1"], "--sigma"),
        (["--p-eps", "1"], "--p-eps"),
        (["--seed", "-2"], "--seed"),
    ]:
        result = runner.invoke(app, ["scenario", "warehouse", *args, "-o", str(tmp_path / "bad.yaml")])
        assert result.exit_code == 2, (args, result.output)
        assert flag in result.output, (args, result.output)
        assert not (tmp_path / "bad.yaml").exists()


# --------------------------------------------------------------------------
# MovingAI

ROOM = """type octile
height 5
width 7
map
.......
.@@@.@.
...@...
.T.@.G.
.......
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def octile_length(rows: list[str], start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Shortest 8-connected path length without corner cutting, in cells: the
    benchmark's own rule, written here independently of pvtplan."""
    h, w = len(rows), len(rows[0])

    def free(x: int, y: int) -> bool:
        return 0 <= x < w and 0 <= y < h and rows[y][x] in ".GS"

    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (x, y) = heapq.heappop(heap)
        if (x, y) == goal:
            return d
        if d > dist[(x, y)]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if (dx, dy) == (0, 0) or not free(x + dx, y + dy):
                    continue
                if dx and dy and not (free(x + dx, y) and free(x, y + dy)):
                    continue
                nd = d + (math.sqrt(2) if dx and dy else 1.0)
                if nd < dist.get((x + dx, y + dy), math.inf):
                    dist[(x + dx, y + dy)] = nd
                    heapq.heappush(heap, (nd, (x + dx, y + dy)))
    return math.inf


def scen_text(rows: list[str], pairs: list[tuple[tuple[int, int], tuple[int, int]]]) -> str:
    lines = ["version 1"]
    for (sx, sy), (gx, gy) in pairs:
        opt = octile_length(rows, (sx, sy), (gx, gy))
        lines.append(f"0\troom.map\t{len(rows[0])}\t{len(rows)}\t{sx}\t{sy}\t{gx}\t{gy}\t{opt:.8f}")
    return "\n".join(lines) + "\n"


def test_parse_map_and_roadmap() -> None:
    grid = parse_map(ROOM, "room.map")
    assert (grid.width, grid.height) == (7, 5)
    assert grid.passable(0, 0) and not grid.passable(1, 1) and not grid.passable(1, 3) and grid.passable(5, 3)
    rm = grid_roadmap(grid, cell=2.5)
    free = sum(row.count(".") + row.count("G") for row in grid.rows)
    assert len(rm.nodes) == free
    # north up: row 0 is the top, y = (H - 1 - row) * cell
    assert rm.position("c0_0") == (0.0, 10.0) and rm.position("c6_4") == (15.0, 0.0)
    ids = {frozenset((e.u, e.v)) for e in rm.edges}
    assert frozenset(("c0_0", "c1_0")) in ids
    assert frozenset(("c0_1", "c1_2")) not in ids  # beside it (1, 1) is blocked: no corner cutting
    assert frozenset(("c0_2", "c0_3")) in ids and not rm.has_node("c1_3")  # (1, 3) is a tree
    assert frozenset(("c4_2", "c5_3")) in ids  # both cells beside it are free


def test_routes_match_the_benchmark_lengths() -> None:
    rows = ROOM.splitlines()[4:]
    pairs = [((0, 0), (6, 4)), ((0, 4), (6, 0)), ((2, 2), (4, 2)), ((0, 2), (6, 2)), ((4, 1), (2, 4))]
    grid = parse_map(ROOM, "room.map")
    agents = parse_scen(scen_text(rows, pairs), "room.scen")
    assert [a.line for a in agents] == [2, 3, 4, 5, 6]
    sc = movingai_scenario(grid, agents, len(agents), cell=2.5, skip_blocking=False)
    for robot, agent in zip(sc.robots, agents):
        # path length in cells equals the independent octile reference (and so the file's optimal length)
        assert robot.path_length / 2.5 == pytest.approx(agent.optimal, abs=1e-7)
        assert robot.path[0] == (agent.start[0] * 2.5, (4 - agent.start[1]) * 2.5)
        assert (robot.at_start, robot.at_goal) == ("present", "stay")
        # straight runs are single segments: no three consecutive collinear points
        for p, q, r in zip(robot.path, robot.path[1:], robot.path[2:]):
            cross = (q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])
            assert abs(cross) > 1e-9
    # the scenario keeps the edges its routes drive: each lies on some robot's path
    assert sc.roadmap is not None and len(sc.roadmap.edges) < len(grid_roadmap(grid).edges)
    lines = [LineString(r.path) for r in sc.robots]
    for e in sc.roadmap.edges:
        (ux, uy), (vx, vy) = sc.roadmap.position(e.u), sc.roadmap.position(e.v)
        mid = ShapelyPoint((ux + vx) / 2, (uy + vy) / 2)
        assert min(line.distance(mid) for line in lines) < 1e-9, e


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("type tiles\nheight 1\nwidth 1\nmap\n.\n", 1, "expected 'type octile'"),
        ("type octile\nheight x\nwidth 1\nmap\n.\n", 2, "height must be an integer"),
        ("type octile\nheight 1\nwide 1\nmap\n.\n", 3, "expected 'width N'"),
        ("type octile\nheight 1\nwidth 1\ngrid\n.\n", 4, "expected 'map'"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", 6, "map row 1 has 2 cells, the header says width 3"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n", 6, "unknown cell 'x'"),
        ("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", 7, "expected 3 map rows, the file has 2"),
        ("type octile\nheight 1\nwidth 3\nmap\n...\n...\n", 6, "more than the 1 map rows"),
        ("type octile\nheight 0\nwidth 3\nmap\n", 2, "height must be >= 1"),
    ],
)
def test_malformed_maps_name_the_line(text: str, line: int, message: str) -> None:
    with pytest.raises(InvalidInput) as info:
        parse_map(text, "bad.map")
    assert str(info.value).startswith(f"bad.map:{line}: ")
    assert message in str(info.value)


def test_width_and_height_in_either_order() -> None:
    grid = parse_map("type octile\nwidth 3\nheight 1\nmap\n.@.\n", "x.map")
    assert (grid.width, grid.height) == (3, 1)


@pytest.mark.parametrize(
    ("scen", "line", "message"),
    [
        ("version 2\n", 1, "expected 'version 1'"),
        ("version 1\n0\troom.map\t7\t5\t0\t0\n", 2, "expected 9 fields"),
        ("version 1\n0\troom.map\t7\t5\t0\tzero\t6\t4\t1\n", 2, "must be integers"),
        ("version 1\n0\troom.map\t7\t5\t0\t0\t6\t4\tfar\n", 2, "optimal length must be a number"),
    ],
)
def test_malformed_scens_name_the_line(scen: str, line: int, message: str) -> None:
    with pytest.raises(InvalidInput) as info:
        parse_scen(scen, "bad.scen")
    assert str(info.value).startswith(f"bad.scen:{line}: ")
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t7\t5\t1\t1\t6\t0\t1\n", "start (1, 1) is a blocked cell ('@')"),
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t7\t5\t0\t4\t1\t3\t1\n", "goal (1, 3) is a blocked cell ('T')"),
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t7\t5\t0\t9\t6\t0\t1\n", "start (0, 9) is outside the 7 x 5 map"),
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t7\t5\t0\t0\t6\t0\t1\n", "start (0, 0) is also the start of the agent on line 2"),
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t8\t5\t2\t0\t6\t0\t1\n", "the agent's map is 8 x 5"),
        ("0\troom.map\t7\t5\t0\t0\t6\t4\t1\n0\troom.map\t7\t5\t2\t0\t2\t0\t1\n", "start and goal are the same cell"),
    ],
)
def test_bad_agents_name_the_scen_line(rows: str, message: str) -> None:
    grid = parse_map(ROOM, "room.map")
    agents = parse_scen("version 1\n" + rows, "room.scen")
    with pytest.raises(InvalidInput) as info:
        movingai_scenario(grid, agents, 2, scen_source="room.scen")
    assert str(info.value).startswith("room.scen:3: ")
    assert message in str(info.value)


def test_agent_without_a_route() -> None:
    walled = "type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n"
    grid = parse_map(walled, "walled.map")
    agents = parse_scen("version 1\n0\tw.map\t5\t3\t0\t0\t1\t2\t2.4\n0\tw.map\t5\t3\t0\t1\t4\t1\t4\n", "w.scen")
    with pytest.raises(InvalidInput, match=r"^w\.scen:3: no route from \(0, 1\) to \(4, 1\)"):
        movingai_scenario(grid, agents, 2, scen_source="w.scen")
    assert len(movingai_scenario(grid, agents, 1).robots) == 1
    with pytest.raises(InvalidInput, match=r"agents must be an integer in \[1, 2\]"):
        movingai_scenario(grid, agents, 3)


TWO_CORRIDORS = "type octile\nheight 3\nwidth 7\nmap\n.......\n@@@@@@.\n.......\n"
TWO_CORRIDORS_SCEN = ("version 1\n"
                      "0\tt\t7\t3\t0\t0\t5\t0\t5\n"    # drives the top corridor
                      "0\tt\t7\t3\t2\t0\t3\t0\t1\n"    # stands in its way from start to goal (MAPF would let it step aside)
                      "0\tt\t7\t3\t0\t2\t5\t2\t5\n")   # the bottom corridor, 5 m away


def test_agents_that_block_others_for_ever_are_skipped(caplog: pytest.LogCaptureFixture) -> None:
    grid = parse_map(TWO_CORRIDORS, "two.map")
    agents = parse_scen(TWO_CORRIDORS_SCEN, "two.scen")
    with caplog.at_level("WARNING", logger="pvtplan.layouts.movingai"):
        sc = movingai_scenario(grid, agents, 2, scen_source="two.scen")
    assert [r.id for r in sc.robots] == ["a1", "a3"]
    assert "line 3" in caplog.text and "stands in a1's way" in caplog.text
    kept = movingai_scenario(grid, agents, 2, skip_blocking=False)
    assert [r.id for r in kept.robots] == ["a1", "a2"]
    with pytest.raises(InvalidInput, match=r"agents: only 2 of the 3 agents of two\.scen can be planned together.*line 3"):
        movingai_scenario(grid, agents, 3, scen_source="two.scen")


def test_blocked_pairs_against_the_model() -> None:
    """The hopeless pairs, each checked by hand."""
    from pvtplan.layouts.blocking import blocked_pairs

    lane = ((0.0, 0.0), (20.0, 0.0))
    east = Robot("east", lane, at_start="absent", at_goal="leave")
    west = Robot("west", ((10.0, 0.0), (-10.0, 0.0)), at_start="absent", at_goal="leave")
    # head-on on one lane, both starting on the shared stretch: no plan can part them
    assert [b.drop for b in blocked_pairs([east, west], [0, 1])] == [1]
    # following on the lane 10 m apart: the headway band keeps them apart at the start
    ahead = Robot("ahead", ((10.0, 0.0), (30.0, 0.0)), at_start="absent", at_goal="leave")
    assert blocked_pairs([east, ahead], [0, 1]) == []
    # a robot standing on the lane from start to goal blocks one that drives through
    stander = Robot("stander", ((8.0, 0.0), (12.0, 0.0)))
    found = blocked_pairs([east, stander], [1])
    assert [(b.drop, b.other) for b in found] == [(1, 0)] and "stands in east's way" in found[0].why
    # ... but not one that leaves before (absent at its start, or leaving at its goal)
    assert blocked_pairs([east, Robot("s", ((8.0, 0.0), (12.0, 0.0)), at_goal="leave")], [1]) == []
    # two robots parked at one spot for ever
    a = Robot("a", ((0.0, 0.0), (10.0, 0.0)), at_start="absent")
    b = Robot("b", ((10.0, 10.0), (10.0, 0.5)), at_start="absent")
    assert [x.why for x in blocked_pairs([a, b], [0, 1])] == ["a and b both park in one conflict zone"]
    # parked just past each other's zones: apart without noise, not with the drift they park with
    a = Robot("a", ((0.0, 0.0), (6.6, 0.0)), at_start="absent")
    b = Robot("b", ((5.0, 10.0), (5.0, -2.0)), at_start="absent")
    (z,) = geometry.conflict_zones(a, b)
    assert z.zone_a == pytest.approx((3.5, 6.5)) and z.zone_b == pytest.approx((8.5, 11.5))
    assert blocked_pairs([a, b], [0, 1]) == []
    noisy = [Robot(r.id, r.path, at_start="absent", sigma=0.1) for r in (a, b)]
    # P_a = Phi(-0.1 / (0.1 sqrt 6.6)) = 0.35, P_b = Phi(-0.5 / (0.1 sqrt 12)) = 0.074: 0.026 > 0.01
    assert [x.why for x in blocked_pairs(noisy, [0, 1])] == ["a and b both park in one conflict zone"]
    # at 0.05 both parked is fine (0.026), but whichever passes second finds the
    # other parked in its way: a at 0.35, b at 0.074 (the planner's own rule)
    assert [x.why for x in blocked_pairs(noisy, [0, 1], p_eps=0.05)] == [
        "a and b: neither can pass the other once parked"]
    assert blocked_pairs(noisy, [0, 1], p_eps=0.1) == []


def _cells_of(robot: Robot, height: int, cell: float = 2.5) -> list[tuple[int, int]]:
    """The cells whose centres lie on ``robot``'s path, in the order it drives them."""
    line = LineString(robot.path)
    found = []
    for x in range(int(max(p[0] for p in robot.path) / cell) + 1):
        for y in range(height):
            centre = ShapelyPoint(x * cell, (height - 1 - y) * cell)
            if line.distance(centre) < 1e-9:
                found.append((line.project(centre), (x, y)))
    return [c for _, c in sorted(found)]


def _blocked_copy(rows: list[str], cells: set[tuple[int, int]]) -> list[str]:
    return ["".join("@" if (x, y) in cells else ch for x, ch in enumerate(row)) for y, row in enumerate(rows)]


def test_routes_keep_off_other_agents_spots_and_stay_shortest() -> None:
    """Seeded sweep: every route is as short as the independent octile
    reference, and passes no other agent's start or goal whenever a route of
    that length avoids them all (the reference with those cells walled off is
    no longer)."""
    rng = random.Random(7)
    checked = avoidable = 0
    for _ in range(40):
        w, h = rng.randint(5, 9), rng.randint(4, 7)
        rows = ["".join("@" if rng.random() < 0.15 else "." for _ in range(w)) for _ in range(h)]
        free = [(x, y) for y in range(h) for x in range(w) if rows[y][x] == "."]
        if len(free) < 8:
            continue
        n = rng.randint(2, 4)
        starts, goals = rng.sample(free, n), rng.sample(free, n)
        pairs = [(a, b) for a, b in zip(starts, goals) if a != b and octile_length(rows, a, b) < math.inf]
        if not pairs:
            continue
        text = f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n"
        grid = parse_map(text, "r.map")
        agents = parse_scen(scen_text(rows, pairs), "r.scen")
        sc = movingai_scenario(grid, agents, len(agents), skip_blocking=False)
        for k, (robot, agent) in enumerate(zip(sc.robots, agents)):
            assert robot.path_length / 2.5 == pytest.approx(agent.optimal, abs=1e-7)
            spots = {c for j, other in enumerate(agents) if j != k for c in (other.start, other.goal)}
            spots -= {agent.start, agent.goal}
            passed = set(_cells_of(robot, h)[1:-1])
            if octile_length(_blocked_copy(rows, spots), agent.start, agent.goal) == pytest.approx(agent.optimal):
                avoidable += 1
                assert not passed & spots, (rows, pairs, k)
            checked += 1
    assert checked > 60 and avoidable > 30


def test_route_steps_around_another_goal_when_as_short() -> None:
    """In an open room the fewest-turn route from (0, 0) to (4, 2) runs east
    first, through (1, 0) and (2, 0); an agent standing at (1, 0) and parking
    at (2, 0) would be in its way for ever (the old routing skipped it). The
    route that runs diagonal first is as short: taking it, both agents are
    kept and plan, and the plan verifies."""
    from pvtplan.coordinate import plan
    from pvtplan.layouts.blocking import blocked_pairs
    from pvtplan.verify import verify_plan

    text = "type octile\nheight 3\nwidth 5\nmap\n.....\n.....\n.....\n"
    rows = text.splitlines()[4:]
    grid = parse_map(text, "open.map")
    agents = parse_scen(scen_text(rows, [((0, 0), (4, 2)), ((1, 0), (2, 0))]), "open.scen")
    # the old routing: the roadmap's fewest-turn shortest route, as the layout took it before
    rm = grid_roadmap(grid)
    old = rm.shortest_route("c0_0", "c4_2")
    assert old == ("c0_0", "c1_0", "c2_0", "c3_1", "c4_2")
    first = Robot("a1", rm.route_path(old).path, at_start="present", at_goal="stay")
    second = Robot("a2", rm.route_path(rm.shortest_route("c1_0", "c2_0")).path, at_start="present", at_goal="stay")
    assert [b.why for b in blocked_pairs([first, second], [1])] == ["a2 stands in a1's way from its start to its goal"]

    sc = movingai_scenario(grid, agents, 2, scen_source="open.scen")
    a1, a2 = sc.robots
    assert _cells_of(a1, 3) == [(0, 0), (1, 1), (2, 2), (3, 2), (4, 2)]
    assert a1.path_length == pytest.approx(first.path_length)  # as short as the old route
    assert len(a1.path) == 3  # one turn: diagonal, then east
    result = plan(sc, "auto", time_limit=20.0)
    assert result.status == "solved", result.reason
    assert verify_plan(sc, result).ok


def test_cell_size_and_the_geometry() -> None:
    """At the default 2.5 m, robots in neighbouring rows or cells never touch;
    rows closer than the 1 m robot width do, as the geometry says."""
    open_map = "type octile\nheight 3\nwidth 6\nmap\n......\n......\n......\n"
    grid = parse_map(open_map, "open.map")
    # two agents driving along neighbouring rows, opposite ways
    scen = "version 1\n0\to\t6\t3\t0\t0\t5\t0\t5\n0\to\t6\t3\t5\t1\t0\t1\t5\n"
    agents = parse_scen(scen, "o.scen")
    wide = movingai_scenario(grid, agents, 2, cell=2.5)
    a, b = wide.robots
    assert geometry.conflict_zones(a, b) == []
    assert geometry.swept_area(a).distance(geometry.swept_area(b)) == pytest.approx(2.5 - 1.0)
    touching = movingai_scenario(grid, agents, 2, cell=1.0, skip_blocking=False)  # side by side, touching
    assert geometry.conflict_zones(*touching.robots) == []
    narrow = movingai_scenario(grid, agents, 2, cell=0.9, skip_blocking=False)
    assert geometry.conflict_zones(*narrow.robots) != []
    # parked in neighbouring cells, any heading: within hypot(1, 0.5) of their centres, 2 x 1.118 < 2.5
    r = math.hypot(1.0, 0.5)
    assert 2 * r < 2.5


def test_cli_movingai(tmp_path: Path) -> None:
    rows = ROOM.splitlines()[4:]
    mp = write(tmp_path, "room.map", ROOM)
    sp = write(tmp_path, "room.scen", scen_text(rows, [((0, 0), (6, 4)), ((0, 4), (6, 0)), ((6, 2), (2, 0)),
                                                      ((4, 2), (0, 2))]))
    out = tmp_path / "room.yaml"
    result = runner.invoke(app, ["scenario", "movingai", str(mp), str(sp), "--agents", "3", "-o", str(out)])
    assert result.exit_code == 0, result.output
    sc = load_scenario(out)
    assert len(sc.robots) == 3 and sc.roadmap is not None
    assert sc.robots[0].path == movingai(mp, sp, 3).robots[0].path

    two_map = write(tmp_path, "two.map", TWO_CORRIDORS)
    two_scen = write(tmp_path, "two.scen", TWO_CORRIDORS_SCEN)
    bad_map = write(tmp_path, "bad.map", "type octile\nheight 2\nwidth 3\nmap\n...\n.?.\n")
    bad_scen = write(tmp_path, "bad.scen", "version 1\n0\troom.map\t7\t5\t1\t1\t6\t0\t1\n")
    cases = [
        ([str(bad_map), str(sp), "--agents", "1"], f"{bad_map}:6: map row 1: unknown cell '?'"),
        ([str(mp), str(bad_scen), "--agents", "1"], f"{bad_scen}:2: start (1, 1) is a blocked cell"),
        ([str(mp), str(sp), "--agents", "5"], "--agents must be an integer in [1, 4]"),
        # on the two corridors the 2nd agent stands in the 1st's way from its start to its goal
        ([str(two_map), str(two_scen), "--agents", "3"], "--agents: only 2 of the 3 agents"),
        ([str(mp), str(sp), "--agents", "1", "--cell", "0"], "--cell"),
        ([str(tmp_path / "none.map"), str(sp), "--agents", "1"], "none.map"),
    ]
    for args, message in cases:
        result = runner.invoke(app, ["scenario", "movingai", *args, "-o", str(tmp_path / "bad.yaml")])
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)
        assert not (tmp_path / "bad.yaml").exists()
    result = runner.invoke(app, ["scenario", "movingai", str(mp), str(sp), "--agents", "1", "-o", str(mp)])
    assert result.exit_code == 2 and mp.read_text() == ROOM
    result = runner.invoke(app, ["scenario", "movingai", str(mp), str(sp), "--agents", "4", "--no-skip", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert len(load_scenario(out).robots) == 4


def test_scenario_keeps_its_roadmap_type() -> None:
    sc = warehouse(2, 2, 8.0, 1, robots=2, seed=0)
    assert isinstance(sc, Scenario) and isinstance(sc.roadmap, Roadmap)


# --------------------------------------------------------------------------
# examples

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_warehouse_example_is_the_generator_output() -> None:
    sc = load_scenario(EXAMPLES / "warehouse_small.yaml")
    made = warehouse(4, 3, 8.0, 2, robots=8, seed=0)
    assert sc.name == made.name
    assert [r.path for r in sc.robots] == [r.path for r in made.robots]
    assert [(r.at_start, r.at_goal) for r in sc.robots] == [(r.at_start, r.at_goal) for r in made.robots]
    assert {r.at_start for r in sc.robots} == {"station"}
    assert sc.roadmap == made.roadmap


def test_roadmap_example_routes() -> None:
    sc = load_scenario(EXAMPLES / "roadmap.yaml")
    rm = sc.roadmap
    assert rm is not None and len(rm.edges) == 7
    paths = {r.id: r.path for r in sc.robots}
    o = rm.lane_offset
    assert paths["r1"] == ((0.0, -o), (40.0, -o))  # straight through the centre on the east-bound lane
    assert paths["r3"] == ((0.0, 20.0), (40.0, 20.0), (40.0, 0.0))  # round the one-way ring: one turn
    # north -> west cannot take the one-way ring: down the spur at 1.5 m/s, then west
    r4 = sc.robot("r4")
    assert r4.path == ((20.0 - o, 20.0), (20.0 - o, o), (0.0, o))
    assert [(sl.p_lo, sl.p_hi, sl.v_max) for sl in r4.speed_limits] == [(0.0, 20.0 - o, 1.5)]


@pytest.mark.parametrize("name", ["warehouse_small.yaml", "roadmap.yaml"])
def test_planning_the_examples_ends_with_a_status(name: str, tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    result = runner.invoke(app, ["plan", str(EXAMPLES / name), "-o", str(out), "--time-limit", "60"])
    assert result.exit_code in (0, 1), result.output
    assert out.exists()


@pytest.mark.parametrize(("lanes", "park"), [(1, False), (1, True), (2, False)])
def test_no_two_robots_stand_in_one_zone(lanes: int, park: bool) -> None:
    """The generator draws again any robot that would stand in one conflict zone
    with another at the start (robots on the floor: parked ones) or, parked,
    at the goal: checked here with the
    geometry over a crowded layout and several seeds."""
    for seed in range(3):
        sc = warehouse(4, 4, 8.0, lanes, robots=20, seed=seed, park=park)
        zones = geometry.scenario_zones(sc)
        for (a, b), pair in zones.items():
            ra, rb = sc.robot(a), sc.robot(b)
            for z in pair:
                # robots at stations wait off the aisle: two may start by one zone
                both_on_floor = "station" not in (ra.at_start, rb.at_start)
                assert not (both_on_floor and z.zone_a[0] + 1e-6 < 0 < z.zone_a[1] - 1e-6
                            and z.zone_b[0] + 1e-6 < 0 < z.zone_b[1] - 1e-6), (seed, a, b)
                if park:
                    la, lb = ra.path_length, rb.path_length
                    assert not (z.zone_a[0] + 1e-6 < la < z.zone_a[1] - 1e-6
                                and z.zone_b[0] + 1e-6 < lb < z.zone_b[1] - 1e-6), (seed, a, b)


def test_lane_segments() -> None:
    rm = warehouse_roadmap(2, 2, 8.0, 2)
    segments = rm.lane_segments()
    assert len(segments) == 2 * len(rm.edges)
    # each two-lane edge: two segments, one each side of the centre line, lane_offset away
    (p, q), (r, s) = segments[0], segments[1]
    e = rm.edges[0]
    u, v = rm.position(e.u), rm.position(e.v)
    for a, b in ((p, q), (r, s)):
        assert LineString([a, b]).distance(ShapelyPoint(u)) == pytest.approx(rm.lane_offset)
    assert math.dist(p, s) == pytest.approx(2 * rm.lane_offset) and math.dist(q, r) == pytest.approx(2 * rm.lane_offset)
    assert math.dist(u, v) == pytest.approx(math.dist(p, q))
    one = warehouse_roadmap(2, 2, 8.0, 1)
    assert one.lane_segments() == [(one.position(e.u), one.position(e.v)) for e in one.edges]


def test_animation_draws_the_roadmap() -> None:
    from matplotlib.collections import LineCollection

    from pvtplan.model import Plan
    from pvtplan.plot.animation import animate_plan
    from pvtplan.single import plan_motion

    sc = warehouse(3, 3, 8.0, 2, robots=3, seed=0)
    trajectories = {r.id: plan_motion(r.path_length, r.limits, []) for r in sc.robots}
    plan = Plan(sc.name, "independent", "solved", trajectories)
    anim = animate_plan(sc, plan, {}, max_frames=2)
    assert sc.roadmap is not None
    wanted = len(sc.roadmap.lane_segments())
    lanes = [c for c in anim.figure.axes[0].collections
             if isinstance(c, LineCollection) and len(c.get_segments()) == wanted]
    assert lanes and lanes[0].get_zorder() < 1  # under the paths
