"""The single-robot planner with and without nested-entry pruning
(pvtplan.single.planner.PRUNE_NESTED), on a warehouse fleet's real constraints.

Run by hand from the repository root:

    .venv/bin/python benchmarks/bench_prune.py                   # 100 robots, seed 0, 2 rounds
    .venv/bin/python benchmarks/bench_prune.py --robots 200 --rounds 1

Plans the two-lane warehouse fleet by prioritized planning (longest robot
alone first), then re-plans every robot against the boxes of all the others'
motions (what an LNS repair asks), once with pruning off and once on, in
alternation in this process. Prints the planner's time each way, their ratio,
and how many arrivals differ (must be 0: the pruning keeps the earliest
arrival) and how many entries were pruned. (The pruning is off by default:
see the comment on PRUNE_NESTED.)
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import pvtplan.single.planner as planner
from pvtplan.coordinate.domain import RiskDomain
from pvtplan.coordinate.prioritized import prioritized
from pvtplan.coordinate.search import SearchOptions
from pvtplan.geometry import scenario_zones
from pvtplan.layouts import warehouse


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    print(f"# bench_prune  python {platform.python_version()}  {time.strftime('%Y-%m-%d %H:%M')}  "
          f"cpus {os.cpu_count()}  load {os.getloadavg()[0]:.1f}")
    sc = warehouse(robots=args.robots, seed=args.seed)
    domain = RiskDomain(sc, scenario_zones(sc))
    alone = {rid: domain.plan_single(rid, ()).arrival_time for rid in domain.ids}
    order = tuple(sorted(domain.ids, key=lambda rid: (-alone[rid], rid)))
    got = prioritized(domain, SearchOptions(order=order))
    assert got.status == "solved", got.reason
    cases = [(rid, [b for o in domain.neighbours[rid] for b in domain.constraint(rid, o, got.trajectories[o])])
             for rid in domain.ids]
    print(f"warehouse {args.robots} robots, seed {args.seed}: {sum(len(c) for _, c in cases)} boxes over "
          f"{len(cases)} re-plans")
    dropped = [0]
    widest = planner.Planner._widest

    def counting(self: planner.Planner, items: list[planner.Entry]) -> list[planner.Entry]:
        kept = widest(self, items)
        dropped[0] += len(items) - len(kept)
        return kept

    planner.Planner._widest = counting  # type: ignore[method-assign]
    default = planner.PRUNE_NESTED
    for k in range(args.rounds):
        times: dict[bool, float] = {False: 0.0, True: 0.0}
        arrivals: dict[bool, list[float]] = {False: [], True: []}
        dropped[0] = 0
        for rid, constraints in cases:
            for prune in (False, True):
                planner.PRUNE_NESTED = prune
                t0 = time.perf_counter()
                traj = domain.plan_single(rid, constraints)
                times[prune] += time.perf_counter() - t0
                arrivals[prune].append(traj.arrival_time)
        differ = sum(abs(a - b) > 1e-9 for a, b in zip(arrivals[False], arrivals[True]))
        print(f"round {k + 1}: without pruning {times[False]:.2f} s, with {times[True]:.2f} s, ratio "
              f"{times[True] / times[False]:.2f}; arrivals that differ: {differ}; entries pruned: {dropped[0]}")
    planner.PRUNE_NESTED = default


if __name__ == "__main__":
    main()
