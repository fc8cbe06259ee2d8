"""How often is P-CBS worse than the best priority order? (issue 3)

On seeded random scenarios of 3-4 robots with dense crossings, run prioritized
planning under every permutation of the robots, keep the best makespan, and
compare P-CBS with it. P-CBS builds each child's constraint from the other
robot's trajectory at that node; when that trajectory changes later the
constraint goes stale, so P-CBS is not guaranteed to find the best order.

Run:  .venv/bin/python benchmarks/pcbs_vs_orders.py [--cases 100] [--seed 0]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys

import numpy as np

from pvtplan.coordinate import plan
from pvtplan.scenarios import random_crossings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    counts = {"cases": 0, "pcbs_better": 0, "equal": 0, "pcbs_worse": 0, "pcbs_unsolved": 0,
              "no_order_solves": 0, "pcbs_solves_where_no_order_does": 0}
    gaps: list[float] = []
    for k in range(args.cases):
        sc = random_crossings(int(rng.integers(3, 5)), rng)
        best = math.inf
        for order in itertools.permutations(sc.ids):
            p = plan(sc, "prior", order=list(order))
            if p.solved and p.makespan is not None:
                best = min(best, p.makespan)
        cb = plan(sc, "pcbs", time_limit=args.time_limit)
        if not math.isfinite(best):
            counts["no_order_solves"] += 1
            if cb.solved:
                counts["pcbs_solves_where_no_order_does"] += 1
            continue
        counts["cases"] += 1
        if not cb.solved or cb.makespan is None:
            counts["pcbs_unsolved"] += 1
            continue
        d = cb.makespan - best
        if d > 1e-6:
            counts["pcbs_worse"] += 1
            gaps.append(d)
        elif d < -1e-6:
            counts["pcbs_better"] += 1
        else:
            counts["equal"] += 1
    print(f"# pcbs vs best of all priority orders, {args.cases} random scenarios (seed {args.seed})")
    for key, val in counts.items():
        print(f"  {key:34s} {val}")
    if gaps:
        print(f"  worse by: median {np.median(gaps):.3f} s, max {max(gaps):.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
