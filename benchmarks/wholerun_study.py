"""Whole-run mode (docs/model.md 7): validation and the price of a whole-run guarantee.

Run by hand:

  .venv/bin/python benchmarks/wholerun_study.py validate [--samples 50000] [--out results/wholerun]
  .venv/bin/python benchmarks/wholerun_study.py tradeoff [--n 4] [--sigma 0.5] [--samples 20000]
  .venv/bin/python benchmarks/wholerun_study.py figure [--out results/wholerun]
  .venv/bin/python benchmarks/wholerun_study.py summary [--out results/wholerun]

validate: every plan made in whole-run mode (p_fleet 0.01) on the paper's
grid (n = 2, 4, 6; sigma from --sigmas), the examples and random angled
crossings, by prior and pcbs, is simulated (--samples executions, the bridge
correction on, grid step --dt): the simulated fleet whole-run frequency
must stay below p_fleet at 95% confidence (the upper end of its Wilson
interval), and the certified bound is compared with it (their ratio, where
the frequency is measurable: at least 30 conflicts seen). One CSV row per
plan: results/wholerun/validate.csv.

tradeoff: on grid(n, sigma), the makespan in whole-run mode for p_fleet in
1e-3 .. 1e-1, and the makespan in per-instant mode for p_eps on a log grid,
each plan's whole-run frequency simulated; per-instant mode "tuned to the
same measured risk" is read off by interpolating its makespan at the
p_eps whose measured frequency equals each p_fleet (interpolated in log
frequency between the two levels that bracket it). CSV:
results/wholerun/tradeoff-n{n}-s{sigma}.csv; figure (figure command):
the same name .png, and the table as markdown, .md.

Rows are written as they finish (atomic rewrite of the whole file), so an
interrupted run keeps what it has.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from pvtplan.coordinate import plan
from pvtplan.io import atomic_write_text, load_scenario
from pvtplan.model import Safety, Scenario
from pvtplan.scenarios import grid, random_crossings
from pvtplan.simulate import simulate
from pvtplan.verify import verify_plan

P_FLEET = 0.01
VALIDATE_COLUMNS = ["case", "method", "robots", "sigma", "status", "makespan", "compute_s", "rounds",
                    "bound", "verify_bound", "mc_samples", "mc_freq", "mc_ci_lo", "mc_ci_hi", "mc_conflicts",
                    "below_p_fleet", "bound_over_mc", "verify_ok"]
TRADEOFF_COLUMNS = ["n", "sigma", "method", "mode", "level", "status", "makespan", "compute_s", "bound",
                    "mc_samples", "mc_freq", "mc_ci_lo", "mc_ci_hi"]


def _write(path: Path, columns: list[str], rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, restval="")
    w.writeheader()
    w.writerows(rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, buf.getvalue())


def whole_run(sc: Scenario, p_fleet: float = P_FLEET) -> Scenario:
    return dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, mode="whole-run", p_fleet=p_fleet))


def _cases(sigmas: list[float], ns: list[int], randoms: int, examples: bool = True) -> Iterable[tuple[str, Scenario]]:
    for n in ns:
        for s in sigmas:
            yield f"grid{n}-s{s:g}", grid(n, sigma=s, p_eps=0.01, zones="paper")
    folder = Path(__file__).resolve().parents[1] / "examples"
    for path in sorted(folder.glob("*.yaml")) if examples else []:
        yield path.stem, load_scenario(path)
    for k in range(randoms):
        yield f"random6-{k}", random_crossings(6, seed=100 + k, sigmas=(0.1, 0.3))


def validate(args: argparse.Namespace) -> int:
    out = Path(args.out) / "validate.csv"
    rows: list[dict[str, Any]] = []
    ns = [] if args.n == "none" else [int(x) for x in args.n.split(",")]
    sigmas = [float(x) for x in args.sigmas.split(",")]
    methods = args.methods.split(",")
    for case, sc in _cases(sigmas, ns, args.randoms, not args.no_examples):
        if args.only and args.only not in case:
            continue
        for method in methods:
            scw = whole_run(sc)
            t = time.perf_counter()
            pl = plan(scw, method, time_limit=args.time_limit)
            row: dict[str, Any] = {"case": case, "method": method, "robots": len(sc.robots),
                                   "sigma": max(r.sigma for r in sc.robots), "status": pl.status,
                                   "makespan": pl.makespan, "compute_s": round(time.perf_counter() - t, 3),
                                   "rounds": len(pl.stats.get("whole_run_rounds", [])),
                                   "bound": pl.stats.get("whole_run_fleet_bound")}
            if pl.solved:
                rep = verify_plan(scw, pl)
                row["verify_bound"] = rep.fleet_whole_run
                row["verify_ok"] = rep.ok
                mc = simulate(scw, pl, samples=args.samples, seed=args.seed, dt=args.dt)
                k = round(mc.fleet_run_freq * args.samples)
                lo, hi = mc.fleet_run_ci
                row.update(mc_samples=args.samples, mc_freq=mc.fleet_run_freq, mc_ci_lo=lo, mc_ci_hi=hi,
                           mc_conflicts=k, below_p_fleet=hi < P_FLEET)
                if k >= 30 and row["bound"]:
                    row["bound_over_mc"] = float(row["bound"]) / mc.fleet_run_freq
            rows.append(row)
            _write(out, VALIDATE_COLUMNS, rows)
            print(" ".join(f"{c}={row.get(c, '')}" for c in VALIDATE_COLUMNS), flush=True)
    return 0


def tradeoff(args: argparse.Namespace) -> int:
    out = Path(args.out) / f"tradeoff-n{args.n}-s{args.sigma:g}.csv"
    sc = grid(int(args.n), sigma=args.sigma, p_eps=0.01, zones="paper")
    rows: list[dict[str, Any]] = []
    levels_w = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1]
    levels_p = [1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2]
    for method in args.methods.split(","):
        for mode, levels in (("whole-run", levels_w), ("per-instant", levels_p)):
            for level in levels:
                s2 = whole_run(sc, level) if mode == "whole-run" else dataclasses.replace(
                    sc, safety=Safety(level, sc.safety.cover, sc.safety.zones))
                t = time.perf_counter()
                pl = plan(s2, method, time_limit=args.time_limit)
                row: dict[str, Any] = {"n": args.n, "sigma": args.sigma, "method": method, "mode": mode,
                                       "level": level, "status": pl.status, "makespan": pl.makespan,
                                       "compute_s": round(time.perf_counter() - t, 3)}
                if pl.solved:
                    mc = simulate(s2, pl, samples=args.samples, seed=args.seed, dt=args.dt)
                    lo, hi = mc.fleet_run_ci
                    row.update(bound=mc.fleet_run_bound, mc_samples=args.samples, mc_freq=mc.fleet_run_freq,
                               mc_ci_lo=lo, mc_ci_hi=hi)
                rows.append(row)
                _write(out, TRADEOFF_COLUMNS, rows)
                print(" ".join(f"{c}={row.get(c, '')}" for c in TRADEOFF_COLUMNS), flush=True)
    return 0


def matched(rows: list[dict[str, str]], method: str, p_fleet: float) -> float | None:
    """Per-instant mode tuned to a measured whole-run risk of p_fleet: the
    makespan interpolated (in log frequency) between the two per-instant
    levels whose measured whole-run frequencies bracket p_fleet, from the
    solved per-instant rows of ``method`` (None when none bracket it)."""
    got = matched_level(rows, method, p_fleet)
    return None if got is None else got[1]


def matched_level(rows: list[dict[str, str]], method: str, p_fleet: float) -> tuple[float, float] | None:
    """(p_eps, makespan) of :func:`matched`, p_eps interpolated alike (in log)."""
    pts = sorted((float(r["level"]), float(r["mc_freq"]), float(r["makespan"])) for r in rows
                 if r["method"] == method and r["mode"] == "per-instant" and r["status"] == "solved")
    for (l0, f0, m0), (l1, f1, m1) in zip(pts, pts[1:]):
        if f0 <= p_fleet <= f1 and f1 > f0:
            w = (math.log(max(p_fleet, 1e-300)) - math.log(max(f0, 1e-300))) / (
                math.log(max(f1, 1e-300)) - math.log(max(f0, 1e-300))) if f0 > 0 else (p_fleet / f1)
            w = min(max(w, 0.0), 1.0)
            return math.exp(math.log(l0) + w * (math.log(l1) - math.log(l0))), m0 + w * (m1 - m0)
    return None


def table(rows: list[dict[str, str]]) -> str:
    """The trade-off as a markdown table: per method and p_fleet, the
    whole-run plan (makespan, certified bound, simulated frequency with its
    95% interval) beside per-instant mode at the same measured risk (its
    p_eps and makespan) and the difference."""
    out = ["| method | p_fleet | whole-run makespan (s) | certified bound | simulated P(any conflict) [95% CI] "
           "| per-instant p_eps at that measured risk | its makespan (s) | whole-run minus per-instant (s) |",
           "|---|---|---|---|---|---|---|---|"]
    for method in ("prior", "pcbs"):
        w = sorted((r for r in rows if r["method"] == method and r["mode"] == "whole-run"),
                   key=lambda r: float(r["level"]))
        for r in w:
            level = float(r["level"])
            if r["status"] != "solved":
                out.append(f"| {method} | {level:g} | {r['status']} | | | | | |")
                continue
            mk = float(r["makespan"])
            sim = f"{float(r['mc_freq']):.4g} [{float(r['mc_ci_lo']):.3g}, {float(r['mc_ci_hi']):.3g}]"
            m = matched_level(rows, method, level)
            per = ("not bracketed", "", "") if m is None else (f"{m[0]:.2g}", f"{m[1]:.2f}", f"{mk - m[1]:+.2f}")
            out.append(f"| {method} | {level:g} | {mk:.2f} | {float(r['bound']):.3g} | {sim} | {per[0]} | {per[1]} "
                       f"| {per[2]} |")
    return "\n".join(out) + "\n"


def figure(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pvtplan.io import save_figure

    for path in sorted(Path(args.out).glob("tradeoff-*.csv")):
        rows = list(csv.DictReader(path.open()))
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for method, colour in (("prior", "tab:blue"), ("pcbs", "tab:red")):
            w = sorted((float(r["level"]), float(r["makespan"])) for r in rows
                       if r["method"] == method and r["mode"] == "whole-run" and r["status"] == "solved")
            if w:
                ax.plot([x for x, _ in w], [y for _, y in w], "o-", color=colour, label=f"{method}, whole-run mode")
                m = [(x, matched(rows, method, x)) for x, _ in w]
                m = [(x, y) for x, y in m if y is not None]
                if m:
                    ax.plot([x for x, _ in m], [y for _, y in m], "s--", color=colour, alpha=0.7,
                            label=f"{method}, per-instant at the same measured risk")
        ax.set_xscale("log")
        ax.set_xlabel("p_fleet: P(any conflict during the run)")
        ax.set_ylabel("makespan (s)")
        ax.set_title(path.stem)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        save_figure(fig, path.with_suffix(".png"))
        plt.close(fig)
        print(f"wrote {path.with_suffix('.png')}")
        text = table(rows)
        atomic_write_text(path.with_suffix(".md"), text)
        print(text, end="")
        print(f"wrote {path.with_suffix('.md')}")
    return 0


def summary(args: argparse.Namespace) -> int:
    """The validate.csv files under --out as one markdown table (a row per
    case and method) and a count per method, written to validate.md there.
    A (case, method) in several files is taken from the one in a subfolder
    (a later run of part of the cases) before the one in --out itself; the
    table names each row's file."""
    root = Path(args.out)
    paths = sorted(root.rglob("validate.csv"), key=lambda p: (p.parent == root, str(p)))
    chosen: dict[tuple[str, str], dict[str, str]] = {}
    for path in paths:
        for r in csv.DictReader(path.open()):
            chosen.setdefault((r["case"], r["method"]), {**r, "file": str(path.relative_to(root))})
    order = [(r["case"], r["method"]) for r in csv.DictReader((root / "validate.csv").open())] \
        if (root / "validate.csv").exists() else []
    keys = order + sorted(k for k in chosen if k not in set(order))
    rows = [chosen[k] for k in keys if k in chosen]
    out = ["| case | method | robots | status | makespan (s) | bound | verify's bound | simulated [95% CI] "
           "| conflicts | below p_fleet | bound / simulated | file |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] != "solved":
            out.append(f"| {r['case']} | {r['method']} | {r['robots']} | {r['status']} | | | | | | | | {r['file']} |")
            continue
        ratio = f"{float(r['bound_over_mc']):.2f}" if r["bound_over_mc"] else "not measurable"
        out.append(f"| {r['case']} | {r['method']} | {r['robots']} | solved | {float(r['makespan']):.2f} "
                   f"| {float(r['bound']):.3g} | {float(r['verify_bound']):.3g} | {float(r['mc_freq']):.3g} "
                   f"[{float(r['mc_ci_lo']):.3g}, {float(r['mc_ci_hi']):.3g}] | {r['mc_conflicts']} "
                   f"| {'yes' if r['below_p_fleet'] == 'True' else 'NO'} | {ratio} | {r['file']} |")
    out.append("")
    for method in sorted({r["method"] for r in rows}):
        rs = [r for r in rows if r["method"] == method]
        sol = [r for r in rs if r["status"] == "solved"]
        ratios = [float(r["bound_over_mc"]) for r in sol if r["bound_over_mc"]]
        span = f"{min(ratios):.2f}-{max(ratios):.2f}" if ratios else "-"
        out.append(f"- {method}: {len(rs)} cases, {len(sol)} solved, verify ok {sum(r['verify_ok'] == 'True' for r in sol)}, "
                   f"simulated below p_fleet at 95% {sum(r['below_p_fleet'] == 'True' for r in sol)}, measurable "
                   f"{len(ratios)} (bound / simulated {span}, above 3: {sum(x > 3 for x in ratios)})")
    text = "\n".join(out) + "\n"
    atomic_write_text(Path(args.out) / "validate.md", text)
    print(text, end="")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("validate", "tradeoff", "figure", "summary"))
    ap.add_argument("--out", default="results/wholerun")
    ap.add_argument("--samples", type=int, default=50000)
    ap.add_argument("--dt", type=float, default=0.05, help="simulation grid step, s (the bridge correction covers "
                                                            "what happens between steps)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", default="2,4,6", help="grid sizes (validate: 'none' for the examples and random only)")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--sigmas", default="0.1,0.3,0.5,0.7,0.9")
    ap.add_argument("--methods", default="prior,pcbs")
    ap.add_argument("--randoms", type=int, default=3)
    ap.add_argument("--only", default="", help="only cases whose name contains this")
    ap.add_argument("--no-examples", action="store_true", help="validate: leave out the examples")
    ap.add_argument("--time-limit", type=float, default=120.0)
    args = ap.parse_args()
    if args.what == "validate":
        return validate(args)
    if args.what == "tradeoff":
        return tradeoff(args)
    if args.what == "summary":
        return summary(args)
    return figure(args)


if __name__ == "__main__":
    sys.exit(main())
