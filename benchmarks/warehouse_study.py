"""Why the warehouse quality targets of issue 9 are not met: three studies.

Run by hand from the repository root:

    .venv/bin/python benchmarks/warehouse_study.py late        # 100 robots: late departure on / off
    .venv/bin/python benchmarks/warehouse_study.py plateau     # 50 robots: auto for 90 s; LNS sizes 4/16/32 for 30 s
    .venv/bin/python benchmarks/warehouse_study.py orders      # 100 robots: four priority orders

- ``late``: prioritized planning (longest robot alone first) of the two-lane
  warehouse, with the station robots' late departure (pvtplan.single.late)
  and without it: cost, seconds waited at stations and standing on the
  floor in all, and the longest wait on the floor.
- ``plateau``: ``auto`` on 50 robots for ``--long`` seconds, the best sum of
  arrival times over the free sum as it went; then LNS with neighbourhoods of
  at most 4, 16 and 32 robots for ``--short`` seconds each.
- ``orders``: prioritized planning of 100 robots in four orders (longest
  alone first, shortest first, most neighbours first, random).
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import time
from typing import Any

from pvtplan.coordinate import auto as auto_module
from pvtplan.coordinate import plan
from pvtplan.coordinate.domain import RiskDomain
from pvtplan.coordinate.prioritized import prioritized
from pvtplan.coordinate.search import Progress, SearchOptions
from pvtplan.geometry import scenario_zones
from pvtplan.layouts import warehouse
from pvtplan.model import Trajectory
import pvtplan.single as single


def _floor_waits(traj: Trajectory) -> float:
    return sum(g.dt for g in traj.segments if g.a == 0.0 and abs(g.v) < 1e-9 and g.p > 0.0)


def _prior(domain: RiskDomain, order: tuple[str, ...]) -> dict[str, Trajectory]:
    got = prioritized(domain, SearchOptions(order=order))
    assert got.status == "solved", got.reason
    return got.trajectories


def _longest_first(domain: RiskDomain) -> tuple[str, ...]:
    alone = {rid: domain.plan_single(rid, ()).arrival_time for rid in domain.ids}
    return tuple(sorted(domain.ids, key=lambda rid: (-alone[rid], rid)))


def late(args: argparse.Namespace) -> None:
    sc = warehouse(robots=args.robots, seed=args.seed)
    zones = scenario_zones(sc)
    keep = single.depart_late
    for on in (True, False):
        single.depart_late = keep if on else (lambda traj, rows: traj)  # type: ignore[assignment]
        domain = RiskDomain(sc, zones)
        t0 = time.perf_counter()
        sol = _prior(domain, _longest_first(domain))
        makespan, total = domain.cost(sol)
        station = sum(sol[r.id].t_start - r.t_start for r in sc.robots)
        floor = {rid: _floor_waits(tr) for rid, tr in sol.items()}
        worst = max(floor, key=floor.__getitem__)
        print(f"late departure {'on ' if on else 'off'}: makespan {makespan:.2f} s, sum {total:.1f} s "
              f"({time.perf_counter() - t0:.1f} s); waited at stations {station:.1f} s, on the floor "
              f"{sum(floor.values()):.1f} s, longest on the floor {floor[worst]:.1f} s ({worst})", flush=True)
    single.depart_late = keep


def plateau(args: argparse.Namespace) -> None:
    sc = warehouse(robots=50, seed=args.seed)
    seen: list[tuple[float, tuple[float, float]]] = []

    def keep(p: Progress) -> None:
        if p.best is not None and (not seen or p.best != seen[-1][1]):
            seen.append((p.elapsed_s, p.best))

    got = plan(sc, "auto", time_limit=args.long, progress=keep)
    lb, free = got.stats["lower_bound_makespan"], got.stats["lower_bound_sum"]
    lns = got.stats["phases"]["lns"]
    print(f"auto, 50 robots, {args.long:g} s: makespan {got.makespan / lb:.3f} x lb, sum "
          f"{got.sum_of_arrival_times / free:.3f} x free; {lns['iterations']} neighbourhoods, "
          f"{lns['improvements']} improvements")
    step = max(1, len(seen) // 10)
    for elapsed, (ms, total) in seen[::step] + seen[-1:]:
        print(f"   {elapsed:6.1f} s  makespan {ms / lb:.3f}  sum {total / free:.3f}")
    improve = auto_module.improve
    for size in (4, 16, 32):
        def sized(*a: Any, size: int = size, **k: Any) -> Any:
            return improve(*a, **{**k, "size": size})
        auto_module.improve = sized  # type: ignore[assignment]
        got = plan(sc, "auto", time_limit=args.short)
        print(f"LNS neighbourhoods <= {size:2d}, {args.short:g} s: makespan {got.makespan / lb:.3f}, sum "
              f"{got.sum_of_arrival_times / free:.3f} ({got.stats['phases']['lns']['iterations']} neighbourhoods)",
              flush=True)
    auto_module.improve = improve


def orders(args: argparse.Namespace) -> None:
    sc = warehouse(robots=args.robots, seed=args.seed)
    zones = scenario_zones(sc)
    probe = RiskDomain(sc, zones)
    alone = {rid: probe.plan_single(rid, ()).arrival_time for rid in probe.ids}
    lb, free = max(alone.values()), sum(alone.values())
    ids = list(probe.ids)
    choices = {
        "longest alone first": sorted(ids, key=lambda r: (-alone[r], r)),
        "shortest alone first": sorted(ids, key=lambda r: (alone[r], r)),
        "most neighbours first": sorted(ids, key=lambda r: (-len(probe.neighbours[r]), r)),
        "random (seed 0)": random.Random(0).sample(ids, len(ids)),
    }
    for name, order in choices.items():
        domain = RiskDomain(sc, zones)
        t0 = time.perf_counter()
        makespan, total = domain.cost(_prior(domain, tuple(order)))
        print(f"{name:22s}: makespan {makespan / lb:.3f} x lb, sum {total / free:.3f} x free "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("late", "plateau", "orders"))
    ap.add_argument("--robots", type=int, default=100, help="fleet size (late, orders)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--long", type=float, default=90.0, help="auto's time limit in plateau, s")
    ap.add_argument("--short", type=float, default=30.0, help="each LNS size's time limit in plateau, s")
    args = ap.parse_args()
    print(f"# warehouse_study {args.study}  python {platform.python_version()}  {time.strftime('%Y-%m-%d %H:%M')}  "
          f"cpus {os.cpu_count()}  load {os.getloadavg()[0]:.1f}")
    {"late": late, "plateau": plateau, "orders": orders}[args.study](args)


if __name__ == "__main__":
    main()
