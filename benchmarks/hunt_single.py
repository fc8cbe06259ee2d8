"""Hunt for wrong answers of the single-robot planner on real fleets.

Run by hand from the repository root:

    .venv/bin/python benchmarks/hunt_single.py                       # 2-lane and 1-lane, seeds 0-3, pbs
    .venv/bin/python benchmarks/hunt_single.py --seeds 0-7 --lanes 2 --methods pbs,pcbs --time-limit 30
    .venv/bin/python benchmarks/hunt_single.py --park --methods auto --seeds 0-2   # robots that park
    .venv/bin/python benchmarks/hunt_single.py --whole-run --lanes 2 --seeds 0-1   # safety mode whole-run
    .venv/bin/python benchmarks/hunt_single.py --replay results/hunt_single   # re-plan the stored calls
    .venv/bin/python benchmarks/hunt_single.py --replay DIR --plain   # ... and each without its speed limits

Plans ``pvtplan.layouts.warehouse`` fleets with ``pvtplan.coordinate.plan``,
giving the search a planner that calls :func:`pvtplan.single.plan_motion`
and records every call that is a wrong answer of an exact planner:

- ``runtime``: it raised RuntimeError (its own consistency checks);
- ``nonfinite``: it returned a trajectory with a non-finite segment field;
- ``kinematics``: the trajectory fails ``pvtplan.verify``'s per-robot
  kinematics checks (continuity, bounds, speed limits, arrival).

Each such call is pickled (length, limits, boxes, v_start, v_goal, t_start,
horizon, at_goal, at_start, speed_limits) under ``--out`` with the error, and
the counts per fleet are printed. ``--replay DIR`` plans every pickled call
again and prints what it gives now (for the counts after a fix); with
``--plain`` also without its speed limits (the plain planner on the same boxes).
Each fleet's search runs until ``--time-limit`` (30 s): bound the hunt by
seeds x lanes x methods. The calls kept are those of the search as it went
with the planner at hand; after a fix, hunt again (the search takes other
paths) as well as replaying.

Found this way (December 2026; the regressions are tests/test_single_regressions.py):
a candidate of the lowest motion needing u^2 < 0, and the lowest curve's kink
with v0^2 and w^2 swapped, both in pvtplan.single.limited.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pickle
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pvtplan.coordinate import plan
from pvtplan.errors import Infeasible
from pvtplan.layouts import warehouse
from pvtplan.model import Box, Limits, Robot, SpeedLimit, Trajectory
from pvtplan.single import plan_motion
from pvtplan.verify.kinematics import check_robot


def _check(args: dict[str, Any], traj: Trajectory) -> str | None:
    """What is wrong with ``traj`` as plan_motion's answer to ``args`` (None: nothing)."""
    for g in traj.segments:
        if not all(math.isfinite(x) for x in (g.t, g.p, g.v, g.a, g.dt)):
            return "nonfinite"
    robot = _robot_of(args)
    problems = check_robot(robot, traj, None, 1e-6)
    return "kinematics: " + "; ".join(str(p) for p in problems[:3]) if problems else None


def _robot_of(args: dict[str, Any]) -> Robot:
    """A straight-path robot that check_robot reads like the planner's call."""
    lim: Limits = args["limits"]
    pieces = tuple(SpeedLimit(*z) for z in args.get("speed_limits", ()))
    vs = args.get("v_start", 0.0)
    vg = args.get("v_goal")
    return Robot("r", path=((0.0, 0.0), (float(args["length"]), 0.0)), limits=lim,
                 v_start=vs, v_goal=vg, t_start=args.get("t_start", 0.0),
                 at_goal=args.get("at_goal", "leave"), at_start=args.get("at_start", "absent"),
                 speed_limits=pieces, turn_speed=None)


@dataclass
class Recorder:
    """plan_motion with every wrong answer pickled into ``out``."""

    out: Path
    tag: str
    calls: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0

    def __call__(self, length: float, limits: Limits, obstacles: Any = (), v_start: Any = 0.0,
                 v_goal: Any = None, t_start: float = 0.0, horizon: float | None = None,
                 **kw: Any) -> Trajectory:
        args = {"length": length, "limits": limits, "boxes": tuple(obstacles), "v_start": v_start,
                "v_goal": v_goal, "t_start": t_start, "horizon": horizon, **kw}
        self.calls += 1
        t0 = time.perf_counter()
        try:
            traj = plan_motion(length, limits, args["boxes"], v_start, v_goal, t_start, horizon, **kw)
        except RuntimeError as exc:
            self._keep("runtime", args, repr(exc))
            raise
        finally:
            self.seconds += time.perf_counter() - t0
        bad = _check(args, traj)
        if bad is not None:
            self._keep(bad.split(":")[0], args, bad)
        return traj

    def _keep(self, kind: str, args: dict[str, Any], error: str) -> None:
        n = self.counts.get(kind, 0)
        self.counts[kind] = n + 1
        self.out.mkdir(parents=True, exist_ok=True)
        with open(self.out / f"{self.tag}-{kind}-{n:04d}.pkl", "wb") as f:
            pickle.dump({"args": args, "error": error}, f)


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def hunt(ns: argparse.Namespace) -> None:
    out = Path(ns.out)
    total: dict[str, int] = {}
    for lanes in [int(x) for x in ns.lanes.split(",")]:
        for method in ns.methods.split(","):
            for seed in _seeds(ns.seeds):
                sc = warehouse(aisles=10, cross=6, spacing=8, lanes=lanes, robots=ns.robots, seed=seed,
                               park=ns.park)
                if ns.whole_run:
                    sc = dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, mode="whole-run"))
                mode = ("park" if ns.park else "") + ("wholerun" if ns.whole_run else "")
                rec = Recorder(out, f"{lanes}lane{mode}-{method}-s{seed}")
                t0 = time.perf_counter()
                res = plan(sc, method, planner=rec, time_limit=ns.time_limit)
                el = time.perf_counter() - t0
                print(f"lanes={lanes}{' park' if ns.park else ''}{' whole-run' if ns.whole_run else ''} "
                      f"{method} seed={seed}: {res.status} in {el:.1f} s, "
                      f"{rec.calls} single calls ({rec.seconds:.1f} s), wrong: {rec.counts or 'none'}", flush=True)
                for k, v in rec.counts.items():
                    total[k] = total.get(k, 0) + v
    print(f"total wrong answers: {total or 'none'}")


def _replay_one(args: dict[str, Any], verbose: bool) -> str:
    """What plan_motion makes of the stored call ``args`` now: ok, infeasible or the failure's kind."""
    a = dict(args)
    try:
        traj = plan_motion(a.pop("length"), a.pop("limits"), a.pop("boxes"), a.pop("v_start"),
                           a.pop("v_goal"), a.pop("t_start"), a.pop("horizon"), **a)
    except Infeasible:
        return "infeasible"
    except RuntimeError:
        if verbose:
            traceback.print_exc()
        return "runtime"
    bad = _check(args, traj)
    return "ok" if bad is None else bad.split(":")[0]


def replay(ns: argparse.Namespace) -> None:
    files = sorted(Path(ns.replay).glob("*.pkl"))
    counts: dict[str, int] = {}
    plain: dict[str, int] = {}
    for path in files:
        with open(path, "rb") as f:
            rec = pickle.load(f)
        kind = _replay_one(rec["args"], ns.verbose)
        counts[kind] = counts.get(kind, 0) + 1
        if ns.plain:
            # the same boxes without the speed limits: the plain planner's code path
            other = _replay_one({**rec["args"], "speed_limits": ()}, ns.verbose)
            plain[other] = plain.get(other, 0) + 1
            kind += f", without speed limits {other}"
        if ns.verbose:
            print(f"{path.name}: {kind}")
    print(f"{len(files)} stored calls now: {counts}")
    if ns.plain:
        print(f"the same without speed limits: {plain}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-3")
    ap.add_argument("--lanes", default="2,1")
    ap.add_argument("--methods", default="pbs")
    ap.add_argument("--robots", type=int, default=100)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--park", action="store_true", help="robots present at their start and parked at their goal")
    ap.add_argument("--whole-run", action="store_true", help="safety mode whole-run (the default budget)")
    ap.add_argument("--out", default="results/hunt_single")
    ap.add_argument("--replay", default=None)
    ap.add_argument("--plain", action="store_true", help="--replay: also plan each call without its speed limits")
    ap.add_argument("--verbose", action="store_true")
    ns = ap.parse_args(argv)
    if ns.replay:
        replay(ns)
    else:
        hunt(ns)


if __name__ == "__main__":
    main(sys.argv[1:])
