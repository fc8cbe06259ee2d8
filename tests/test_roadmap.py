"""Roadmaps: validation, lanes, routing, and routes turned into paths (pvtplan.roadmap)."""

from __future__ import annotations

import math
import random

import networkx as nx
import pytest

from pvtplan import geometry
from pvtplan.errors import InvalidInput
from pvtplan.model import Robot, SpeedLimit
from pvtplan.roadmap import CLEARANCE, LANE_OFFSET, Edge, Roadmap, lane_offset_for


def square(**edge: object) -> Roadmap:
    """a (0,0) - b (10,0) - c (10,10) - d (0,10) - a, every edge with the same options."""
    nodes = {"a": (0, 0), "b": (10, 0), "c": (10, 10), "d": (0, 10)}
    pairs = [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a")]
    return Roadmap.from_mapping(nodes, [Edge(u, v, **edge) for u, v in pairs])  # type: ignore[arg-type]


def same_points(path: tuple[tuple[float, float], ...], expected: list[tuple[float, float]]) -> bool:
    return len(path) == len(expected) and all(math.dist(p, q) < 1e-9 for p, q in zip(path, expected))


# --------------------------------------------------------------------------
# validation


@pytest.mark.parametrize(
    ("nodes", "edges", "message"),
    [
        ({"a": (0, 0)}, [("a", "x")], "edge [a, x]: unknown node 'x'"),
        ({"a": (0, 0), "b": (0, 0)}, [("a", "b")], "edge [a, b]: zero-length edge"),
        ({"a": (0, 0), "b": (1, 0)}, [("a", "b"), ("a", "b")], "edge [a, b]: duplicate of edge [a, b]"),
        ({"a": (0, 0), "b": (1, 0)}, [("a", "b"), Edge("b", "a", one_way=True)], "edge [b, a]: duplicate of edge [a, b]"),
        ({"a": (0, 0)}, [("a", "a")], "edge [a, a]: self loop"),
        ({"a": (0, 0), "b": (1, 0)}, [Edge("a", "b", lanes=3)], "edge [a, b]: lanes must be 1 or 2, got 3"),
        ({"a": (0, 0), "b": (1, 0)}, [Edge("a", "b", speed=0.0)], "edge [a, b]: speed must be > 0 m/s, got 0.0"),
        ({"a": (0, 0), "b": (1, 0)}, [Edge("a", "b", speed=-1)], "edge [a, b]: speed must be > 0 m/s"),
        ({"a": (0, 0), "b": (1, 0)}, [Edge("a", "b", one_way=True, lanes=2)], "edge [a, b]: a two-lane edge"),
        ({"a": (0, math.nan), "b": (1, 0)}, [("a", "b")], "node 'a': position must be finite"),
        ({"a": (0, 0), "b": (1, 0)}, [], "at least one edge"),
    ],
)
def test_bad_roadmaps_name_the_node_or_edge(nodes: dict[str, tuple[float, float]], edges: list[object],
                                             message: str) -> None:
    with pytest.raises(InvalidInput, match=None) as info:
        Roadmap.from_mapping(nodes, edges)  # type: ignore[arg-type]
    assert message in str(info.value)


def test_lane_offset_must_be_positive() -> None:
    with pytest.raises(InvalidInput, match="lane_offset must be > 0"):
        Roadmap.from_mapping({"a": (0, 0), "b": (1, 0)}, [("a", "b")], lane_offset=0.0)


def test_default_lane_offset_is_width_plus_clearance_halved() -> None:
    assert LANE_OFFSET == pytest.approx((1.0 + CLEARANCE) / 2)
    assert lane_offset_for(2.0, 1.0) == pytest.approx(1.5)


def test_lane_graph_directions() -> None:
    rm = Roadmap.from_mapping(
        {"a": (0, 0), "b": (5, 0), "c": (5, 5)},
        [Edge("a", "b", one_way=True), Edge("b", "c", lanes=2)],
    )
    g = rm.lane_graph
    assert set(g.edges) == {("a", "b"), ("b", "c"), ("c", "b")}
    assert g["a"]["b"]["offset"] == 0.0 and g["b"]["c"]["offset"] == LANE_OFFSET
    assert g["a"]["b"]["length"] == pytest.approx(5.0)


# --------------------------------------------------------------------------
# routes


def test_route_against_a_one_way_edge_names_it() -> None:
    rm = square(one_way=True)
    assert rm.check_route(["a", "b", "c"]) == ("a", "b", "c")
    with pytest.raises(InvalidInput, match=r"edge \[a, b\] is one-way from 'a' to 'b', the route drives it from 'b' to 'a'"):
        rm.check_route(["b", "a"])
    with pytest.raises(InvalidInput, match="no edge joins 'a' and 'c'"):
        rm.check_route(["a", "c"])
    with pytest.raises(InvalidInput, match=r"route\[1\]: unknown node 'zz'"):
        rm.check_route(["a", "zz"])


def test_shortest_route_respects_one_way() -> None:
    rm = square(one_way=True)  # a -> b -> c -> d -> a only
    assert rm.shortest_route("b", "a") == ("b", "c", "d", "a")
    assert rm.shortest_route("a", "b") == ("a", "b")
    two_way = square()
    assert two_way.shortest_route("b", "a") == ("b", "a")


def test_no_route_and_bad_nodes() -> None:
    rm = Roadmap.from_mapping({"a": (0, 0), "b": (1, 0), "c": (5, 5), "d": (6, 5)},
                              [Edge("a", "b", one_way=True), ("c", "d")])
    with pytest.raises(InvalidInput, match="no route from 'b' to 'a'"):
        rm.shortest_route("b", "a")
    with pytest.raises(InvalidInput, match="no route from 'a' to 'c'"):
        rm.shortest_route("a", "c")
    with pytest.raises(InvalidInput, match="unknown roadmap node 'q'"):
        rm.shortest_route("a", "q")
    with pytest.raises(InvalidInput, match="same node"):
        rm.shortest_route("a", "a")


def test_ties_prefer_fewest_turns_then_smallest_ids() -> None:
    # a 3 x 3 lattice: from one corner to the opposite one every monotone route
    # is 4 edges long; the two L-shaped ones turn once, the staircases 2 or 3 times
    nodes = {f"n{i}{j}": (10.0 * i, 10.0 * j) for i in range(3) for j in range(3)}
    edges = [(f"n{i}{j}", f"n{i + 1}{j}") for i in range(2) for j in range(3)]
    edges += [(f"n{i}{j}", f"n{i}{j + 1}") for i in range(3) for j in range(2)]
    rm = Roadmap.from_mapping(nodes, edges)
    route = rm.shortest_route("n00", "n22")
    # both L routes turn once; n01 < n10, so up the first column, then across
    assert route == ("n00", "n01", "n02", "n12", "n22")
    path = rm.route_path(route).path
    assert path == ((0.0, 0.0), (0.0, 20.0), (20.0, 20.0))
    # edge order in the file does not change the answer
    shuffled = Roadmap.from_mapping(nodes, list(reversed(edges)))
    assert shuffled.shortest_route("n00", "n22") == route
    # from the centre to a corner both routes turn once: smallest ids step by step
    assert rm.shortest_route("n11", "n00") == ("n11", "n01", "n00")


def test_fixed_first_and_last_moves() -> None:
    rm = square()
    assert rm.shortest_route("a", "c", leave_to="d") == ("a", "d", "c")
    assert rm.shortest_route("a", "c", arrive_from="b") == ("a", "b", "c")
    # leaving away from the goal, the shortest way back may pass the start again
    line = Roadmap.from_mapping({"w": (0, 0), "m": (5, 0), "e": (10, 0)}, [("w", "m"), ("m", "e")])
    assert line.shortest_route("m", "w", leave_to="e") == ("m", "e", "m", "w")
    with pytest.raises(InvalidInput, match="no lane leads from 'a' to 'c'"):
        rm.shortest_route("a", "b", leave_to="c")


def random_roadmap(rng: random.Random, n: int) -> Roadmap:
    nodes = {f"v{k}": (rng.uniform(0, 50), rng.uniform(0, 50)) for k in range(n)}
    ids = list(nodes)
    pairs: set[frozenset[str]] = set()
    edges: list[Edge] = []
    for _ in range(3 * n):
        u, v = rng.sample(ids, 2)
        if frozenset((u, v)) in pairs:
            continue
        pairs.add(frozenset((u, v)))
        edges.append(Edge(u, v, one_way=rng.random() < 0.3, lanes=1))
    return Roadmap.from_mapping(nodes, edges)


def test_shortest_routes_match_networkx_on_random_roadmaps() -> None:
    """Our routing (early-stopped Dijkstra, tie-breaks) against networkx's
    dijkstra on the same lanes: same length, a valid route, or both find none."""
    rng = random.Random(7)
    checked = 0
    for _ in range(40):
        rm = random_roadmap(rng, rng.randint(4, 14))
        g = nx.DiGraph()
        for e in rm.edges:
            g.add_edge(e.u, e.v, w=rm.edge_length(e))
            if not e.one_way:
                g.add_edge(e.v, e.u, w=rm.edge_length(e))
        ids = [n.id for n in rm.nodes]
        for _ in range(6):
            s, t = rng.sample(ids, 2)
            try:
                expected = nx.dijkstra_path_length(g, s, t, weight="w")
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                with pytest.raises(InvalidInput, match="no route"):
                    rm.shortest_route(s, t)
                continue
            route = rm.shortest_route(s, t)
            assert rm.check_route(route) == route
            assert route[0] == s and route[-1] == t
            length = sum(g[a][b]["w"] for a, b in zip(route, route[1:]))
            assert length == pytest.approx(expected, rel=1e-9)
            checked += 1
    assert checked > 100


# --------------------------------------------------------------------------
# paths from routes


def test_collinear_nodes_are_removed() -> None:
    rm = Roadmap.from_mapping({"a": (0, 0), "m": (4, 0), "b": (8, 0), "c": (8, 3)},
                              [("a", "m"), ("m", "b"), ("b", "c")])
    rp = rm.route_path(["a", "m", "b", "c"])
    assert rp.route == ("a", "m", "b", "c")
    assert rp.path == ((0.0, 0.0), (8.0, 0.0), (8.0, 3.0))
    assert rp.speed_limits == ()
    # a U-turn on a one-lane edge is no straight run: the turning point stays
    back = rm.route_path(["a", "m", "a"])
    assert back.path == ((0.0, 0.0), (4.0, 0.0), (0.0, 0.0))


def test_two_lane_corners() -> None:
    rm = square(lanes=2)
    o = LANE_OFFSET
    # a -> b -> c: east then north (a left turn): the east lane runs at y = -o, the
    # north lane at x = 10 + o; they meet at (10 + o, -o)
    left = rm.route_path(["a", "b", "c"]).path
    assert same_points(left, [(0.0, -o), (10.0 + o, -o), (10.0 + o, 10.0)])
    # c -> b -> a: south then west (a right turn): lanes at x = 10 - o and y = o
    right = rm.route_path(["c", "b", "a"]).path
    assert same_points(right, [(10.0 - o, 10.0), (10.0 - o, o), (0.0, o)])
    # a U-turn crosses from one lane to the other with a connector
    uturn = rm.route_path(["a", "b", "a"]).path
    assert same_points(uturn, [(0.0, -o), (10.0, -o), (10.0, o), (0.0, o)])
    # a one-lane edge meeting a two-lane edge straight on: a short connector
    mixed = Roadmap.from_mapping({"a": (0, 0), "b": (5, 0), "c": (10, 0)}, [("a", "b"), Edge("b", "c", lanes=2)])
    assert same_points(mixed.route_path(["a", "b", "c"]).path, [(0.0, 0.0), (5.0, 0.0), (5.0, -o), (10.0, -o)])


def test_short_lanes_fall_back_to_connectors() -> None:
    # a 0.5 m edge between two right turns: the corners would cut it away, and more
    rm = Roadmap.from_mapping({"a": (0, 0), "b": (10, 0), "c": (10, -0.5), "d": (0, -0.5)},
                              [Edge("a", "b", lanes=2), Edge("b", "c", lanes=2), Edge("c", "d", lanes=2)])
    o = LANE_OFFSET
    path = rm.route_path(["a", "b", "c", "d"]).path
    # every lane driven forwards: east lane to b, the south lane from its start, the west lane from its start
    assert same_points(path, [(0.0, -o), (10.0, -o), (10.0 - o, 0.0), (10.0 - o, -0.5), (10.0, o - 0.5),
                              (0.0, o - 0.5)])
    Robot("r", path)  # a valid path
    # left turns only extend the lanes: corners stay
    rm = Roadmap.from_mapping({"a": (0, 0), "b": (10, 0), "c": (10, 0.5), "d": (0, 0.5)},
                              [Edge("a", "b", lanes=2), Edge("b", "c", lanes=2), Edge("c", "d", lanes=2)])
    assert same_points(rm.route_path(["a", "b", "c", "d"]).path,
                       [(0.0, -o), (10.0 + o, -o), (10.0 + o, 0.5 + o), (0.0, 0.5 + o)])


def test_speed_limits_follow_the_edges() -> None:
    rm = Roadmap.from_mapping(
        {"a": (0, 0), "b": (10, 0), "c": (20, 0), "d": (20, 10)},
        [Edge("a", "b"), Edge("b", "c", speed=1.5), Edge("c", "d", speed=1.5)],
    )
    rp = rm.route_path(["a", "b", "c", "d"])
    assert rp.path == ((0.0, 0.0), (20.0, 0.0), (20.0, 10.0))
    assert rp.speed_limits == (SpeedLimit(10.0, 30.0, 1.5),)
    robot = Robot("r", rp.path, speed_limits=rp.speed_limits)
    # the corner at p = 20 also gets the turn speed (1 m/s) over one footprint length
    assert robot.effective_speed_limits == (
        SpeedLimit(10.0, 19.0, 1.5), SpeedLimit(19.0, 21.0, 1.0), SpeedLimit(21.0, 30.0, 1.5))


def test_connector_takes_the_lower_speed() -> None:
    o = LANE_OFFSET
    rm = Roadmap.from_mapping({"a": (0, 0), "b": (5, 0), "c": (10, 0)},
                              [Edge("a", "b", speed=2.0), Edge("b", "c", lanes=2, speed=1.0)])
    rp = rm.route_path(["a", "b", "c"])
    assert rp.speed_limits == (SpeedLimit(0.0, 5.0, 2.0), SpeedLimit(5.0, 10.0 + o, 1.0))


# --------------------------------------------------------------------------
# lanes and the geometry


def test_opposite_lanes_never_touch_one_lane_conflicts_head_on() -> None:
    two = Roadmap.from_mapping({"a": (0, 0), "b": (30, 0)}, [Edge("a", "b", lanes=2)])
    east = Robot("east", two.route_path(["a", "b"]).path)
    west = Robot("west", two.route_path(["b", "a"]).path)
    assert geometry.conflict_zones(east, west) == []
    gap = geometry.swept_area(east).distance(geometry.swept_area(west))
    assert gap == pytest.approx(CLEARANCE)
    # a wider robot on the default offset would touch: the offset is sized by width
    wide = Robot("wide", two.route_path(["b", "a"]).path, width=1.0 + 2 * CLEARANCE + 0.2)
    assert geometry.conflict_zones(east, wide) != []

    one = Roadmap.from_mapping({"a": (0, 0), "b": (30, 0)}, [Edge("a", "b")])
    east1 = Robot("east", one.route_path(["a", "b"]).path)
    west1 = Robot("west", one.route_path(["b", "a"]).path)
    zones = geometry.conflict_zones(east1, west1)
    assert len(zones) == 1  # head-on: the whole edge is one zone
    lo, hi = zones[0].zone_a
    assert lo <= 0.0 and hi >= 30.0


def test_two_lane_routes_through_a_node_keep_clear_of_the_opposite_lane() -> None:
    # a straight two-lane road through a node where a side road joins: robots
    # driving it in opposite directions stay clear along it, turns included
    rm = Roadmap.from_mapping({"w": (0, 0), "m": (20, 0), "e": (40, 0), "n": (20, 20)},
                              [Edge("w", "m", lanes=2), Edge("m", "e", lanes=2), Edge("m", "n", lanes=2)])
    east = Robot("east", rm.route_path(["w", "m", "e"]).path)
    west = Robot("west", rm.route_path(["e", "m", "w"]).path)
    assert geometry.conflict_zones(east, west) == []
    # a robot turning left from the west arm into the north arm crosses the west-bound lane
    left = Robot("left", rm.route_path(["w", "m", "n"]).path)
    assert geometry.conflict_zones(left, west) != []
    assert geometry.conflict_zones(left, east) != []  # it shares the east-bound lane up to the node


def test_restricted_to_keeps_the_driven_edges() -> None:
    rm = square(lanes=2)
    sub = rm.restricted_to([("a", "b", "c")])
    assert {(e.u, e.v) for e in sub.edges} == {("a", "b"), ("b", "c")}
    assert {n.id for n in sub.nodes} == {"a", "b", "c"}
    assert sub.lane_offset == rm.lane_offset and all(e.lanes == 2 for e in sub.edges)


# --------------------------------------------------------------------------
# scenario files: roadmap, route, start/goal


def roadmap_file(**robot: object) -> dict[str, object]:
    return {
        "version": 1,
        "roadmap": {
            # a numeric id is a string as a key; in edges and routes a bare number means its text
            "nodes": {"a": [0, 0], "b": [20, 0], "c": [20, 15], "1": [0, 15]},
            "edges": [["a", "b"], ["b", "c", {"lanes": 2, "speed": 1.5}], ["c", 1, {"one_way": True}], [1, "a"]],
        },
        "robots": [robot],
    }


def test_routes_and_start_goal_become_paths() -> None:
    from pvtplan.io import scenario_from_dict

    data = roadmap_file(id="r1", route=["a", "b", "c"])
    data["robots"] = [{"id": "r1", "route": ["a", "b", "c"]}, {"id": "r2", "start": "c", "goal": "a"},
                      {"id": "r3", "path": [[-5, 7], [25, 7]]}]
    sc = scenario_from_dict(data)
    o = LANE_OFFSET
    r1, r2, r3 = sc.robots
    assert same_points(r1.path, [(0, 0), (20 + o, 0), (20 + o, 15)])
    assert r1.speed_limits == (SpeedLimit(20 + o, 35 + o, 1.5),)
    # c -> 1 -> a and c -> b -> a are both 35 m with one turn: '1' < 'b'
    assert same_points(r2.path, [(20, 15), (0, 15), (0, 0)])
    assert r3.path == ((-5.0, 7.0), (25.0, 7.0))
    assert sc.roadmap is not None and len(sc.roadmap.edges) == 4
    assert sc.roadmap.position("1") == (0.0, 15.0)


def test_lane_offset_defaults_to_the_widest_routed_robot() -> None:
    from pvtplan.io import scenario_from_dict

    data = roadmap_file(id="r1", route=["b", "c"], width=1.5)
    sc = scenario_from_dict(data)
    assert sc.roadmap is not None and sc.roadmap.lane_offset == pytest.approx((1.5 + CLEARANCE) / 2)
    data["roadmap"]["lane_offset"] = 2.0  # type: ignore[index]
    sc = scenario_from_dict(data)
    assert sc.roadmap is not None and sc.roadmap.lane_offset == 2.0
    assert same_points(sc.robots[0].path, [(22.0, 0.0), (22.0, 15.0)])


def test_roadmap_round_trips_through_the_file_mapping() -> None:
    from pvtplan.io import scenario_from_dict, scenario_to_dict

    data = roadmap_file(id="r1", start="a", goal="c")
    sc = scenario_from_dict(data)
    out = scenario_to_dict(sc)
    # routed robots are written as their computed paths, with the roadmap beside them
    assert "route" not in out["robots"][0] and "start" not in out["robots"][0]
    assert out["robots"][0]["path"] == [list(p) for p in sc.robots[0].path]
    again = scenario_from_dict(out)
    assert again.roadmap == sc.roadmap
    assert again.robots[0].path == sc.robots[0].path


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ({"id": "r1"}, "robot 'r1': missing required field 'path' (or 'route', or 'start' and 'goal'"),
        ({"id": "r1", "route": ["a", "b"], "path": [[0, 0], [1, 0]]}, "robot 'r1': give one of path, route, or start and goal; got path and route"),
        ({"id": "r1", "route": ["a", "b"], "start": "a"}, "robot 'r1': give one of path, route"),
        ({"id": "r1", "start": "a"}, "robot 'r1': start needs goal"),
        ({"id": "r1", "goal": "a"}, "robot 'r1': goal needs start"),
        ({"id": "r1", "route": ["a", "c"]}, "robot 'r1': route[0] -> route[1]: no edge joins 'a' and 'c'"),
        ({"id": "r1", "route": ["a", 1, "c"]}, "robot 'r1': route[1] -> route[2]: edge [c, 1] is one-way"),
        ({"id": "r1", "route": ["a", "zz"]}, "robot 'r1': route[1]: unknown node 'zz'"),
        ({"id": "r1", "route": ["a"]}, "robot 'r1': route needs at least 2 nodes"),
        ({"id": "r1", "start": "a", "goal": "q"}, "robot 'r1': goal: unknown roadmap node 'q'"),
        ({"id": "r1", "start": "a", "goal": "a"}, "robot 'r1': start and goal are the same node 'a'"),
        ({"id": "r1", "route": ["b", "c"], "v_min": 1.5, "v_start": 2.0, "at_goal": "leave", "turn_speed": None}, "robot 'r1': its route drives an edge with speed 1.5"),
    ],
)
def test_bad_robots_on_a_roadmap_name_the_robot(robot: dict[str, object], message: str) -> None:
    from pvtplan.errors import InvalidScenario
    from pvtplan.io import scenario_from_dict

    with pytest.raises(InvalidScenario) as info:
        scenario_from_dict(roadmap_file(**robot), source="x.yaml")
    assert str(info.value).startswith("x.yaml: ")
    assert message in str(info.value)


def test_unreachable_goal_names_the_robot() -> None:
    from pvtplan.errors import InvalidScenario
    from pvtplan.io import scenario_from_dict

    data = roadmap_file(id="r1", start="a", goal="b")
    data["roadmap"] = {"nodes": {"a": [0, 0], "b": [10, 0], "c": [0, 10]},
                       "edges": [["b", "a", {"one_way": True}], ["a", "c"]]}
    with pytest.raises(InvalidScenario, match="x.yaml: robot 'r1': no route from 'a' to 'b'"):
        scenario_from_dict(data, source="x.yaml")


@pytest.mark.parametrize(
    ("roadmap", "message"),
    [
        ({"nodes": {"a": [0, 0]}, "edges": [["a", "b"]]}, "roadmap edge [a, b]: unknown node 'b'"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "b", {"lanes": 3}]]}, "roadmap edge [a, b]: lanes must be 1 or 2"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "b", {"speed": 0}]]}, "roadmap edge [a, b]: speed must be > 0"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "b"], ["b", "a"]]}, "roadmap edge [b, a]: duplicate of edge [a, b]"),
        ({"nodes": {"a": [0, 0], "b": [0, 0]}, "edges": [["a", "b"]]}, "roadmap edge [a, b]: zero-length edge"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "a"]]}, "roadmap edge [a, a]: self loop"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "b", {"wide": True}]]}, "unknown field 'wide'"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a"]]}, "roadmap.edges[0]"),
        ({"nodes": {"a": [0, "x"]}, "edges": [["a", "a"]]}, "roadmap.nodes"),
        ({"nodes": {"a": [0, 0], "b": [1, 0]}, "edges": [["a", "b"]], "lanes": 3}, "roadmap lanes must be 1 or 2"),
    ],
)
def test_bad_roadmap_blocks_name_the_edge(roadmap: dict[str, object], message: str) -> None:
    from pvtplan.errors import InvalidScenario
    from pvtplan.io import scenario_from_dict

    data = {"version": 1, "roadmap": roadmap, "robots": [{"id": "r", "path": [[0, 0], [1, 0]]}]}
    with pytest.raises(InvalidScenario) as info:
        scenario_from_dict(data, source="x.yaml")
    assert message in str(info.value)


def test_route_without_a_roadmap() -> None:
    from pvtplan.errors import InvalidScenario
    from pvtplan.io import scenario_from_dict

    with pytest.raises(InvalidScenario, match="robot 'r': route needs a roadmap"):
        scenario_from_dict({"version": 1, "robots": [{"id": "r", "route": ["a", "b"]}]})
