"""The paper's grid experiment as one table: both coordinators, both zone models.

Run by hand:  .venv/bin/python benchmarks/bench_grid.py [--ns 2,4,6,8,10] [--time-limit 60]

For comparison (issue 3): the paper's published implementation, on a machine
like ours at sigma = 0.1, p_eps = 0.01 with its zones, took 0.17 s (prior) and
0.27 s (pcbs) for 12 robots with makespans 27.3 s and 26.5 s, and did not
finish 20 robots in 120 s.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

from pvtplan.coordinate import plan
from pvtplan.scenarios import grid

PAPER_12 = {"prior": (0.17, 27.3), "pcbs": (0.27, 26.5)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ns", default="2,4,6,8,10")
    ap.add_argument("--sigmas", default="0.1,0.5")
    ap.add_argument("--zones", default="paper,geometric")
    ap.add_argument("--cover", default="safe")
    ap.add_argument("--p-eps", type=float, default=0.01)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=1, help="runs per instance; the fastest is shown")
    args = ap.parse_args()
    ns = [int(x) for x in args.ns.split(",")]
    sigmas = [float(x) for x in args.sigmas.split(",")]
    zones = args.zones.split(",")
    print(f"# bench_grid  python {platform.python_version()}  {time.strftime('%Y-%m-%d')}  "
          f"p_eps={args.p_eps} cover={args.cover} time_limit={args.time_limit}s")
    # first calls pay for imports and caches; keep them out of the table
    for method in ("prior", "pcbs"):
        plan(grid(2, sigma=0.1, zones="paper"), method)
    print(f"{'robots':>6} {'sigma':>5} {'zones':>9} {'method':>6} {'time_s':>8} {'makespan':>9} "
          f"{'sum_arr':>9} {'nodes':>6} {'status':>10}")
    for n in ns:
        for sigma in sigmas:
            for z in zones:
                sc = grid(n, sigma=sigma, p_eps=args.p_eps, zones=z, cover=args.cover)
                for method in ("prior", "pcbs"):
                    best = None
                    for _ in range(args.repeat):
                        p = plan(sc, method, time_limit=args.time_limit)
                        if best is None or p.compute_time_s < best.compute_time_s:
                            best = p
                    assert best is not None
                    mk = f"{best.makespan:9.3f}" if best.makespan is not None else f"{'-':>9}"
                    soa = (f"{best.sum_of_arrival_times:9.2f}" if best.sum_of_arrival_times is not None
                           else f"{'-':>9}")
                    nodes = best.stats.get("nodes_expanded", "-")
                    print(f"{2 * n:>6} {sigma:>5} {z:>9} {method:>6} {best.compute_time_s:8.3f} {mk} "
                          f"{soa} {nodes!s:>6} {best.status:>10}", flush=True)
                    if 2 * n == 12 and sigma == 0.1 and z == "paper" and best.makespan is not None:
                        t_ref, mk_ref = PAPER_12[method]
                        print(f"{'':>6} paper's code, same setting: {t_ref:.2f} s, makespan {mk_ref} s  "
                              f"-> time ratio {best.compute_time_s / t_ref:.2f}, "
                              f"makespan diff {best.makespan - mk_ref:+.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
