"""The cost of following (issue 8, item 2): convoys on one lane, with headway
bands against the exclusion model of before (a shared stretch as one zone).

Run by hand:  .venv/bin/python benchmarks/bench_following.py [--ns 2,5,10,20] [--time-limit 120]

A convoy of n robots standing in line 3 m apart (1 m between 2 m x 1 m
footprints; present before they start), each driving 60 m of one lane
(v in [0, 2] m/s, a in [-1.5, 1] m/s^2, sigma 0.1 m^(1/2) on the distance
clock, p_eps 0.01) and leaving the floor at its end. Following: headway
bands, with the safe cover (a staircase step per c/2 of the leader's
travel) and the tight one (c/4). Exclusion: the same zones without bands,
so each robot waits until the one ahead has left its zone (the whole lane).

For each: planning time, makespan, the extra time per follower over one
robot alone, and the boxes the last robot in line avoids given the others'
plans (from prior's plan).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

from pvtplan.coordinate import RiskDomain, plan
from pvtplan.geometry import scenario_zones
from pvtplan.model import Limits, Plan, Robot, Safety, Scenario
from pvtplan.single import plan_motion

LIMITS = Limits(v_min=0.0, v_max=2.0, a_min=-1.5, a_max=1.0)
LANE = 60.0


def convoy(n: int, cover: str = "safe", step: float = 3.0) -> Scenario:
    robots = []
    for k in range(n):
        x0 = step * (n - 1 - k)
        robots.append(Robot(f"c{k + 1:02d}", ((x0, 0.0), (x0 + LANE, 0.0)), limits=LIMITS, sigma=0.1,
                            at_start="present", at_goal="leave", noise="distance"))
    return Scenario(tuple(robots), safety=Safety(p_eps=0.01, cover=cover), name=f"convoy-{n}")  # type: ignore[arg-type]


def run(sc: Scenario, method: str, bands: bool, time_limit: float) -> Plan:
    zones = scenario_zones(sc)
    if not bands:
        zones = {k: [dataclasses.replace(z, band=None) for z in v] for k, v in zones.items()}
    order = sc.ids if method == "prior" else None  # the lane's order: the leader first
    return plan(sc, method, domain=RiskDomain(sc, zones), time_limit=time_limit, order=order)


def boxes_of_last(sc: Scenario, bands: bool, p: Plan) -> int | str:
    """Boxes the last robot in line avoids, given the others' plans."""
    if not p.solved:
        return "-"
    zones = scenario_zones(sc)
    if not bands:
        zones = {k: [dataclasses.replace(z, band=None) for z in v] for k, v in zones.items()}
    dom = RiskDomain(sc, zones)
    last = sc.ids[-1]
    return sum(len(dom.constraint(last, o, p.trajectories[o])) for o in sc.ids[:-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ns", default="2,5,10,20")
    ap.add_argument("--methods", default="prior,pcbs")
    ap.add_argument("--time-limit", type=float, default=120.0)
    args = ap.parse_args()
    ns = [int(x) for x in args.ns.split(",")]
    free = plan_motion(LANE, LIMITS).arrival_time
    print(f"# bench_following  python {platform.python_version()}  {time.strftime('%Y-%m-%d')}  "
          f"lane {LANE} m, one robot alone {free:.2f} s, time_limit={args.time_limit}s")
    run(convoy(2), "prior", True, args.time_limit)  # imports and caches out of the table
    print(f"{'robots':>6} {'model':>9} {'cover':>5} {'method':>6} {'time_s':>8} {'makespan':>9} "
          f"{'per_robot':>9} {'boxes':>6} {'status':>10}")
    for n in ns:
        for bands, cover in ((True, "safe"), (True, "tight"), (False, "safe")):
            sc = convoy(n, cover)
            for method in args.methods.split(","):
                p = run(sc, method, bands, args.time_limit)
                mk = p.makespan
                mk_s = f"{mk:9.2f}" if mk is not None else f"{'-':>9}"
                per = f"{(mk - free) / max(n - 1, 1):9.2f}" if mk is not None else f"{'-':>9}"
                boxes = boxes_of_last(sc, bands, p) if method == "prior" else "-"
                model = "following" if bands else "exclusion"
                print(f"{n:>6} {model:>9} {cover:>5} {method:>6} {p.compute_time_s:8.2f} {mk_s} {per} "
                      f"{boxes!s:>6} {p.status:>10}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
