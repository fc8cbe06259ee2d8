"""Search that scales (issue 9): fleets on roads, and the paper's grid, against the issue's targets.

Run by hand from the repository root:

    .venv/bin/python benchmarks/bench_roads.py                 # every section
    .venv/bin/python benchmarks/bench_roads.py --only grid,version
    .venv/bin/python benchmarks/bench_roads.py --only warehouse --robots 50,100 --methods auto,pbs

Sections (targets from the issue):

- ``warehouse``: the two-lane warehouse (10 x 6 aisles, 8 m), 50 / 100 / 200
  robots with time limits 10 / 30 / 120 s: solved within the limit, makespan
  within 10% of the free-motion lower bound (the longest robot alone), sum of
  arrival times within 10% of the free sum, every plan ``verify``-ok, peak
  memory <= 2 GB;
- ``one-lane``: the one-lane warehouse with 50 robots: solved, or every pair
  that cannot be served named;
- ``movingai``: a room map (the layout of MovingAI's room-32-32-4: 3 x 3
  rooms, one-cell walls, one door between neighbouring rooms, drawn from the
  seed; or ``--map`` / ``--scen`` files) with 50 agents in <= 60 s;
- ``grid``: the paper's grid with 70 m lanes, 20 robots at sigma 0.3 by pcbs
  in <= 2 s; 12 robots (sigma 0.1, paper zones) by pcbs in <= 1/5 of the
  paper's code (0.27 s on a machine like ours, benchmarks/README.md);
- ``version``: ``pvtplan --version`` in < 0.3 s (median of 10 runs).

Every planning row runs in its own process, so that its peak memory
(``ru_maxrss``) is its own; the time is ``Plan.compute_time_s`` (zones and
search; generating the scenario and verifying the plan are not counted).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

PAPER_PCBS_12 = 0.27  # s, the paper's published code, 12 robots, sigma 0.1, paper zones (issue 3)
WAREHOUSE_LIMITS = {50: 10.0, 100: 30.0, 200: 120.0}


# ---------------------------------------------------------------------------
# A room map in MovingAI's format

def room_map(size: int = 32, room: int = 3, seed: int = 0) -> str:
    """A MovingAI ``.map`` text: ``room`` x ``room`` rooms split by one-cell
    walls, one door (a random cell of the wall) between each pair of
    neighbouring rooms."""
    rng = random.Random(seed)
    step = room + 1
    cells = [["." for _ in range(size)] for _ in range(size)]
    for i in range(size):
        for j in range(size):
            if (i % step == room and i < size - 1) or (j % step == room and j < size - 1):
                cells[i][j] = "@"
    rooms = range(0, size, step)
    for r0 in rooms:
        for c0 in rooms:
            wall_c = c0 + room
            if wall_c < size - 1:  # door east
                cells[r0 + rng.randrange(min(room, size - r0))][wall_c] = "."
            wall_r = r0 + room
            if wall_r < size - 1:  # door south
                cells[wall_r][c0 + rng.randrange(min(room, size - c0))] = "."
    body = "\n".join("".join(row) for row in cells)
    return f"type octile\nheight {size}\nwidth {size}\nmap\n{body}\n"


def room_scen(map_text: str, agents: int, seed: int = 0, name: str = "room.map") -> str:
    """A MovingAI ``.scen`` text: ``agents`` start/goal pairs on distinct free cells."""
    rows = map_text.split("map\n", 1)[1].split()
    free = [(x, y) for y, row in enumerate(rows) for x, ch in enumerate(row) if ch == "."]
    rng = random.Random(seed)
    starts = rng.sample(free, agents)
    goals = rng.sample(free, agents)
    lines = ["version 1"]
    for (sx, sy), (gx, gy) in zip(starts, goals):
        lines.append(f"0\t{name}\t{len(rows[0])}\t{len(rows)}\t{sx}\t{sy}\t{gx}\t{gy}\t0")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------
# One row, in a child process

def _scenario(spec: dict[str, Any]) -> Any:
    kind = spec["kind"]
    if kind == "warehouse":
        from pvtplan.layouts import warehouse

        return warehouse(robots=spec["robots"], lanes=spec["lanes"], seed=spec.get("seed", 0))
    if kind == "grid":
        from pvtplan.scenarios import grid

        return grid(spec["n"], sigma=spec["sigma"], zones=spec.get("zones", "geometric"))
    if kind == "movingai":
        if spec.get("pairwise"):
            return _movingai(spec["map"], spec["scen"], spec["robots"])
        from pvtplan.layouts import movingai

        return movingai(spec["map"], spec["scen"], spec["robots"])
    raise ValueError(kind)


def _movingai(map_path: str, scen_path: str, count: int) -> Any:
    """The first ``count`` agents of the file that layouts.movingai keeps and
    that have, pairwise, an order (see pbs: each of two agents planned alone,
    the other can avoid it one way round); the others are skipped and counted.

    This is a second, stricter filter than the layout's own (which skips only
    agents that no plan could separate from an earlier one): the fleet it
    gives is easier than the file's first agents, and the section reports it
    apart, as such, never as the target's row."""
    import dataclasses

    from pvtplan.coordinate import RiskDomain
    from pvtplan.errors import Infeasible
    from pvtplan.geometry import conflict_zones, scenario_zones
    from pvtplan.layouts import movingai

    pool = movingai(map_path, scen_path, 2 * count)
    kept: list[Any] = []
    skipped = 0
    for robot in pool.robots:
        if len(kept) == count:
            break
        ok = True
        for other in kept:
            if not conflict_zones(other, robot, pool.safety.zones):
                continue
            pair = dataclasses.replace(pool, robots=(other, robot))
            domain = RiskDomain(pair, scenario_zones(pair))
            orders = 0
            for hi, lo in ((other.id, robot.id), (robot.id, other.id)):
                try:
                    domain.plan_single(lo, domain.constraint(lo, hi, domain.plan_single(hi, ())))
                    orders += 1
                except Infeasible:
                    pass
            if orders == 0:
                ok = False
                break
        if ok:
            kept.append(robot)
        else:
            skipped += 1
    print(f"movingai: kept {len(kept)} agents, skipped {skipped} without an order against an earlier one",
          file=sys.stderr)
    return dataclasses.replace(pool, robots=tuple(kept), name=f"{pool.name}-pairwise-ordered-n{len(kept)}")


def run_row(spec: dict[str, Any]) -> dict[str, Any]:
    from pvtplan.coordinate import plan
    from pvtplan.coordinate.domain import free_duration
    from pvtplan.coordinate.hopeless import unservable
    from pvtplan.geometry import scenario_zones
    from pvtplan.verify import verify_plan

    t0 = time.perf_counter()
    sc = _scenario(spec)
    t_gen = time.perf_counter() - t0
    free = [free_duration(r) for r in sc.robots]
    lb = max(f for f in free if f is not None)
    free_sum = sum(f for f in free if f is not None)
    load0 = os.getloadavg()[0]
    cpu0 = time.process_time()
    p = plan(sc, spec["method"], time_limit=spec["limit"])
    cpu = time.process_time() - cpu0
    row: dict[str, Any] = {
        "cpu_s": cpu, "load": [load0, os.getloadavg()[0]], "ids": [r.id for r in sc.robots],
        "robots": len(sc.robots), "method": spec["method"], "limit": spec["limit"], "status": p.status,
        "time_s": p.compute_time_s, "gen_s": t_gen, "makespan": p.makespan, "lb": lb,
        "sum": p.sum_of_arrival_times, "free_sum": free_sum, "reason": p.reason,
        "nodes": p.stats.get("nodes_expanded"), "optimality": p.stats.get("optimality"),
        "stopped": p.stats.get("stopped"), "first": p.stats.get("first_makespan"),
        "first_s": p.stats.get("time_first_s"), "first_method": p.stats.get("first_method"),
        "time_conflicts_s": p.stats.get("time_conflicts_s"), "time_low_level_s": p.stats.get("time_low_level_s"),
        "time_constraints_s": p.stats.get("time_constraints_s"),
    }
    if p.trajectories:
        t1 = time.perf_counter()
        row["verify"] = verify_plan(sc, p).ok
        row["verify_s"] = time.perf_counter() - t1
    if spec.get("hopeless"):
        row["unservable"] = [u.message() for u in unservable(sc, scenario_zones(sc))]
    row["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def _child(spec: dict[str, Any]) -> dict[str, Any]:
    out = subprocess.run([sys.executable, __file__, "--row", json.dumps(spec)], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"}
    row: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return row


# ---------------------------------------------------------------------------
# Printing

def _f(x: Any, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def _ratio(a: Any, b: Any) -> str:
    return "-" if a is None or not b else f"{a / b:.3f}"


HEAD = (f"{'robots':>6} {'method':>6} {'limit':>6} {'status':>10} {'time_s':>7} {'cpu_s':>6} {'load':>9} "
        f"{'makespan':>9} {'lb':>7} "
        f"{'ms/lb':>6} {'sum':>8} {'free_sum':>8} {'sum/fr':>6} {'verify':>6} {'rss_mb':>7}  notes")


def _line(row: dict[str, Any]) -> str:
    if "error" in row:
        return f"  error: {row['error']}"
    notes = []
    if row.get("optimality"):
        notes.append(f"{row['optimality']}" + (f", stopped: {row['stopped']}" if row.get("stopped") else ""))
    if row.get("nodes") is not None:
        notes.append(f"{row['nodes']} nodes")
    if row.get("first_s") is not None and row.get("first") is not None:
        notes.append(f"first plan ({row.get('first_method')}) after {row['first_s']:.2f} s, makespan "
                     f"{row['first']:.2f}")
    if row["status"] != "solved" and row.get("reason"):
        notes.append(row["reason"][:160])
    load = f"{row['load'][0]:.1f}-{row['load'][1]:.1f}"
    return (f"{row['robots']:>6} {row['method']:>6} {row['limit']:>6.0f} {row['status']:>10} {row['time_s']:>7.2f} "
            f"{row['cpu_s']:>6.2f} {load:>9} {_f(row['makespan']):>9} {row['lb']:>7.2f} {_ratio(row['makespan'], row['lb']):>6} "
            f"{_f(row['sum'], '.1f'):>8} {row['free_sum']:>8.1f} {_ratio(row['sum'], row['free_sum']):>6} "
            f"{str(row.get('verify', '-')):>6} {row['rss_mb']:>7.0f}  {'; '.join(notes)}")


def _targets(row: dict[str, Any], limit: float) -> str:
    if "error" in row or row["status"] != "solved":
        return "NO (not solved)"
    ok = (row["time_s"] <= limit + 1e-9 and row["makespan"] <= 1.1 * row["lb"] and row["sum"] <= 1.1 * row["free_sum"]
          and row.get("verify") is True and row["rss_mb"] <= 2048)
    return "yes" if ok else "NO"


# ---------------------------------------------------------------------------
# Sections

def section_warehouse(args: argparse.Namespace) -> None:
    print("## two-lane warehouse 10 x 6, 8 m (targets: solved in the limit, makespan <= 1.1 lb, "
          "sum <= 1.1 free sum, verify ok, <= 2 GB)")
    print(HEAD)
    for n in args.robots:
        limit = WAREHOUSE_LIMITS.get(n, 120.0)
        for method in args.methods:
            row = _child({"kind": "warehouse", "robots": n, "lanes": 2, "seed": args.seed, "method": method,
                          "limit": limit})
            print(_line(row), flush=True)
            print(f"{'':>6} targets met: {_targets(row, limit)}   (generating the scenario: "
                  f"{_f(row.get('gen_s'))} s, verifying: {_f(row.get('verify_s'))} s)", flush=True)


def section_one_lane(args: argparse.Namespace) -> None:
    print("## one-lane warehouse 10 x 6, 8 m, 50 robots (target: solved, or every unservable pair named)")
    print(HEAD)
    for method in args.methods:
        row = _child({"kind": "warehouse", "robots": 50, "lanes": 1, "seed": args.seed, "method": method,
                      "limit": 60.0, "hopeless": True})
        print(_line(row), flush=True)
        for text in row.get("unservable", []):
            print(f"{'':>6} {text}")
        if "unservable" in row and not row["unservable"]:
            print(f"{'':>6} no pair is unservable before the search")


def section_movingai(args: argparse.Namespace) -> None:
    print("## MovingAI room map, 50 agents (target: solved in <= 60 s)")
    with tempfile.TemporaryDirectory() as tmp:
        map_path, scen_path = args.map, args.scen
        if map_path is None or scen_path is None:
            text = room_map(seed=args.seed)
            map_path = os.path.join(tmp, "room-32-32-4-like.map")
            scen_path = os.path.join(tmp, "room-32-32-4-like.scen")
            with open(map_path, "w", encoding="utf-8") as fh:
                fh.write(text)
            with open(scen_path, "w", encoding="utf-8") as fh:
                fh.write(room_scen(text, 400, seed=args.seed, name=os.path.basename(map_path)))
            print(f"# map: generated (32 x 32, 3 x 3 rooms, seed {args.seed}), not MovingAI's room-32-32-4 "
                  "(no internet here); its .scen: 400 random start/goal pairs")
        print(HEAD)
        for pairwise in (False, True):
            if pairwise:
                print("# the same file, agents ALSO filtered by the benchmark: kept only if each pair with an "
                      "earlier kept agent has an order (an easier fleet; NOT the target's row)")
            else:
                print("# the file's agents as `pvtplan scenario movingai` takes them (it skips an agent that no "
                      "plan could separate from an earlier one, layouts.blocking)")
            for method in args.methods:
                row = _child({"kind": "movingai", "map": map_path, "scen": scen_path, "robots": 50,
                              "method": method, "limit": 60.0, "pairwise": pairwise})
                print(_line(row), flush=True)
                if "ids" in row:
                    read = max(int(rid[1:]) for rid in row["ids"])
                    print(f"{'':>6} agents: {len(row['ids'])} kept of the file's first {read}, "
                          f"{read - len(row['ids'])} skipped")


def section_grid(args: argparse.Namespace) -> None:
    print("## paper grid, 70 m lanes (targets: 20 robots sigma 0.3 pcbs <= 2 s; "
          f"12 robots sigma 0.1 paper zones pcbs <= {PAPER_PCBS_12 / 5:.3f} s = 1/5 of the paper's code)")
    print(HEAD)
    for n, sigma, zones in ((10, 0.3, "geometric"), (10, 0.3, "paper"), (6, 0.1, "paper")):
        for method in ("pcbs", "pbs", "auto"):
            rows = [_child({"kind": "grid", "n": n, "sigma": sigma, "zones": zones, "method": method,
                            "limit": 60.0}) for _ in range(args.repeat)]
            good = [r for r in rows if "error" not in r]
            row = min(good, key=lambda r: r["time_s"]) if good else rows[0]
            print(_line(row) + f"  [sigma {sigma}, {zones} zones, best of {args.repeat}]", flush=True)
            if n == 6 and method == "pcbs" and "error" not in row:
                print(f"{'':>6} paper's code {PAPER_PCBS_12} s (not re-run) -> ratio {row['time_s'] / PAPER_PCBS_12:.2f} "
                      f"wall, {row['cpu_s'] / PAPER_PCBS_12:.2f} CPU (target <= 0.20)")


def section_version(args: argparse.Namespace) -> None:
    exe = os.path.join(os.path.dirname(sys.executable), "pvtplan")
    times = []
    for _ in range(10):
        t0 = time.perf_counter()
        subprocess.run([exe, "--version"], capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    print(f"## pvtplan --version, 10 runs: median {statistics.median(times):.3f} s, min {min(times):.3f} s, "
          f"max {max(times):.3f} s (target < 0.3 s)")


SECTIONS = {"warehouse": section_warehouse, "one-lane": section_one_lane, "movingai": section_movingai,
            "grid": section_grid, "version": section_version}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"sections, of {','.join(SECTIONS)}")
    ap.add_argument("--robots", default="50,100,200", help="warehouse fleet sizes")
    ap.add_argument("--methods", default="auto", help="methods for the warehouse and movingai sections")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1, help="runs per grid row (the fastest is shown)")
    ap.add_argument("--map", default=None, help="a MovingAI .map file (default: a generated room map)")
    ap.add_argument("--scen", default=None, help="its .scen file")
    ap.add_argument("--row", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.row is not None:
        print(json.dumps(run_row(json.loads(args.row))))
        return 0
    args.robots = [int(x) for x in args.robots.split(",")]
    args.methods = args.methods.split(",")
    print(f"# bench_roads  python {platform.python_version()}  {time.strftime('%Y-%m-%d %H:%M')}  "
          f"cpus {os.cpu_count()}  load {os.getloadavg()[0]:.1f}")
    for name in args.only.split(","):
        SECTIONS[name](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
