"""Closed-loop execution and replanning speed (issue 11), and the docs figure.

Run by hand:  .venv/bin/python benchmarks/bench_execute.py [--runs 1000] [--repeat 3] [--replans 20]
                  [--figure docs/img/execution-delays.png] [--figure-runs 1000] [--replan-runs 200]

Setting: the paper's 12-robot grid, grid(6, sigma=0.1, zones='paper'),
planned by P-CBS. (1) ``--runs`` closed-loop runs with the supervisor on and
off, under one robot stopped dead for 10 s at a random time and random stops
(0.02 per second per robot, 2-5 s each); the wall time of each call is the
fastest of ``--repeat`` (the machine is shared), target 30 s for 1,000 runs.
(2) ``--replans`` replans of the 12 robots from states measured at random
times, one random robot stopped 3-8 m behind its timetable; median and
largest wall time, target 0.2 s. (3) With ``--figure``: the makespan
distributions of the 8-robot fig1 crossing under a 10 s stop, without the
supervisor, with it, and with it and replanning every 5 s (the figure of
docs/execution.md).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from pvtplan.coordinate import plan
from pvtplan.execute import closed_loop_replanner, execute_plan, parse_fault, replan
from pvtplan.io import save_figure
from pvtplan.model import Plan, Scenario
from pvtplan.plot.execution import plot_makespans
from pvtplan.scenarios import grid


def closed_loop(sc: Scenario, pl: Plan, runs: int, repeat: int) -> None:
    faults = [parse_fault("stop:*:*:10"), parse_fault("random:0.02:2-5")]
    for sup in (True, False):
        times = []
        rep = None
        for k in range(repeat):
            t0 = time.perf_counter()
            rep = execute_plan(sc, pl, runs=runs, faults=faults, supervisor=sup, seed=k)
            times.append(time.perf_counter() - t0)
        assert rep is not None
        s = rep.summary()
        print(f"  supervisor {'on ' if sup else 'off'}: {runs} runs in {min(times):6.2f} s (fastest of {repeat}; "
              f"all {', '.join(f'{t:.2f}' for t in times)})  collisions {rep.n_collisions:4d} runs  "
              f"deadlocks {rep.n_deadlocks}  makespan median {s['makespan_median_s']:.2f} s, "
              f"p95 {s['makespan_p95_s']:.2f} s (plan {pl.makespan:.2f} s)  waiting {s['waiting_total_mean_s']:.1f} s/run")


def replans(sc: Scenario, pl: Plan, count: int) -> None:
    rng = np.random.default_rng(0)
    times, kept, redecided, solved = [], [], [], 0
    for _ in range(count):
        t = float(rng.uniform(2.0, 0.6 * (pl.makespan or 20.0)))
        states = {}
        for rid, tr in pl.trajectories.items():
            p, v, _a = tr.at(t)
            states[rid] = (float(p), float(v))
        late = str(rng.choice(list(states)))
        states[late] = (max(states[late][0] - float(rng.uniform(3.0, 8.0)), 0.0), 0.0)
        t0 = time.perf_counter()
        rp = replan(sc, pl, states, t)
        times.append(time.perf_counter() - t0)
        solved += rp.plan.solved
        kept.append(len(rp.kept))
        redecided.append(len(rp.redecided))
    print(f"  {count} replans of {len(sc.robots)} robots: median {statistics.median(times) * 1000:.0f} ms, "
          f"largest {max(times) * 1000:.0f} ms (target 200 ms); solved {solved}/{count}; orders kept "
          f"{statistics.mean(kept):.1f}, re-decided {statistics.mean(redecided):.1f} on average")


def figure(path: Path, runs: int, replan_runs: int) -> None:
    sc = grid(4, sigma=0.1, zones="paper", name="fig1")
    pl = plan(sc, "pcbs")
    faults = [parse_fault("stop:*:*:10")]
    reports = []
    for label, sup in (("no supervisor (timetable only)", False), ("supervisor", True)):
        t0 = time.perf_counter()
        reports.append(execute_plan(sc, pl, runs=runs, faults=faults, supervisor=sup, seed=1, label=label))
        print(f"  {label}: {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    reports.append(execute_plan(sc, pl, runs=replan_runs, faults=faults, seed=1, label="supervisor + replanning every 5 s",
                                replanner=closed_loop_replanner(sc), replan_every=5.0))
    print(f"  replanning every 5 s: {time.perf_counter() - t0:.1f} s, {reports[-1].replans} replans")
    for rep in reports:
        s = rep.summary()
        print(f"    {rep.label:34s} runs {rep.runs:5d}  collisions {rep.n_collisions:4d}  deadlocks {rep.n_deadlocks}  "
              f"median {s['makespan_median_s']:.2f} s  p95 {s['makespan_p95_s']:.2f} s  "
              f"waiting {s['waiting_total_mean_s']:.1f} s/run")
    save_figure(plot_makespans(reports), path)
    print(f"  wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--replans", type=int, default=20)
    ap.add_argument("--figure", type=Path, default=None)
    ap.add_argument("--figure-runs", type=int, default=1000)
    ap.add_argument("--replan-runs", type=int, default=200)
    args = ap.parse_args()
    print(f"bench_execute  numpy {np.__version__}  python {platform.python_version()}")
    sc = grid(6, sigma=0.1, zones="paper")
    pl = plan(sc, "pcbs")
    print(f"grid(6, sigma=0.1, zones='paper'), P-CBS: {pl.status}, makespan {pl.makespan:.2f} s")
    print("closed loop (stop:*:*:10, random:0.02:2-5):")
    closed_loop(sc, pl, args.runs, args.repeat)
    print("replanning:")
    replans(sc, pl, args.replans)
    if args.figure is not None:
        print("figure (fig1, stop:*:*:10):")
        figure(args.figure, args.figure_runs, args.replan_runs)


if __name__ == "__main__":
    main()
