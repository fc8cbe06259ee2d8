"""The main job: plan the paper's 8-robot scenario both ways, check the plans,
draw them, run small sweeps, and write a report (``index.html``).

Nothing here prints; progress goes through a callback so the CLI can show it.
"""

from __future__ import annotations

import dataclasses
import html
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from .coordinate import plan
from .experiments import noise_sweep, run_sweep, threshold_sweep
from .io import atomic_write_bytes, atomic_write_text, load_scenario, save_figure, save_plan
from .model import Plan, Scenario
from .plot import animate_plan, plot_plan, plot_sweep
from .regions import plan_regions, plan_zones
from .simulate import simulate
from .verify import verify_plan

log = logging.getLogger(__name__)

Say = Callable[[str], None]

PLAN_COLUMNS = ["scenario", "method", "status", "makespan_s", "sum_of_arrivals_s", "compute_s", "nodes",
                "verify", "analytic_worst", "mc_worst_freq", "mc_worst_ci_hi", "whole_run_bound", "mc_fleet_p_any"]
SWEEP_COLUMNS = ["n", "robots", "sigma", "p_eps", "method", "status", "makespan", "compute_time_s",
                 "nodes", "analytic_worst", "mc_at_analytic_peak", "whole_run_bound", "mc_p_any", "mc_fleet_p_any"]
#: The whole-run budget of the demo's whole-run plan of fig1 (docs/model.md 7).
DEMO_P_FLEET = 0.01
FIGURES = [("fig1-prior.png", "fig1, prioritized: each robot's path-time plane"),
           ("fig1-pcbs.png", "fig1, P-CBS: each robot's path-time plane"),
           ("fig1-pcbs.gif", "fig1, P-CBS: the robots crossing (band: +-2 sigma)"),
           ("fig1-execute.png", "fig1, P-CBS plan run closed-loop 300 times, one robot stopped dead for 10 s at "
                                "a random time: the timetable alone collides, the order-preserving supervisor "
                                "does not (docs/execution.md)"),
           ("sweep-noise.png", "small noise sweep (paper Fig. 7 layout)"),
           ("sweep-threshold.png", "small threshold sweep (paper Fig. 8 layout)")]
#: What an example's path-time figure shows, where there is more to say than its name.
EXAMPLE_NOTES = {
    "convoy": "five robots following each other on one lane: in each plane the robots ahead induce headway "
              "bands along their motions (shaded: where both the zone product and the gap probability exceed "
              "p_eps), covered by staircases of boxes, a step per c/2 of the leader's travel",
    "merge_queue": "a merge with queueing: on the merged lane the order is fixed by the headway bands; "
                   "at the merge the ramp's robots wait their turn",
}


def find_examples(start: Path | None = None) -> Path:
    """``examples/`` under the working directory, else beside the source tree."""
    candidates = []
    if start is not None:
        candidates.append(start)
    candidates.append(Path.cwd() / "examples")
    candidates.append(Path(__file__).resolve().parents[2] / "examples")
    for c in candidates:
        if (c / "fig1.yaml").exists():
            return c
    raise FileNotFoundError("no examples/ folder with fig1.yaml found (looked in: "
                            + ", ".join(str(c) for c in candidates) + ")")


@dataclass
class DemoResult:
    out_dir: Path
    report: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    sweep_rows: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0


def run_demo(
    out_dir: str | Path = "pvtplan-demo",
    examples: str | Path | None = None,
    *,
    mc_samples: int = 4000,
    sweep_ns: Sequence[int] = (2, 4),
    sweep_sigmas: Sequence[float] = (0.1, 0.3, 0.5),
    sweep_p_eps: Sequence[float] = (1e-3, 1e-2, 1e-1),
    jobs: int = 2,
    say: Say | None = None,
) -> DemoResult:
    """Run the whole demo into ``out_dir``; returns where the report is."""
    t_begin = time.perf_counter()
    note: Say = say or (lambda _msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ex_dir = find_examples(Path(examples) if examples else None)
    result = DemoResult(out, out / "index.html")
    others = sorted(p for p in ex_dir.glob("*.yaml") if p.name != "fig1.yaml")

    result.rows += plan_main(load_scenario(ex_dir / "fig1.yaml"), out, mc_samples, note)
    execute_main(load_scenario(ex_dir / "fig1.yaml"), out, note)
    result.rows += plan_examples(others, out, note)
    result.sweep_rows += run_sweeps(out, sweep_ns, sweep_sigmas, sweep_p_eps, max(1000, mc_samples // 2), jobs,
                                    note)
    result.seconds = time.perf_counter() - t_begin
    atomic_write_text(result.report, report_page(result, others, mc_samples))
    return result


def _row(name: str, method: str, p: Plan) -> dict[str, Any]:
    return {"scenario": name, "method": method, "status": p.status, "makespan_s": p.makespan,
            "sum_of_arrivals_s": p.sum_of_arrival_times, "compute_s": p.compute_time_s,
            "nodes": p.stats.get("nodes_expanded", "-")}


def _verified(scenario: Scenario, p: Plan) -> str:
    rep = verify_plan(scenario, p)
    return "ok" if rep.ok else f"{len(rep.violations)} violations"


def _draw(scenario: Scenario, p: Plan, path: Path) -> None:
    """The plan's path-time planes with every region it avoided, exact and covered."""
    save_figure(plot_plan(scenario, p, plan_regions(scenario, p)).figure, path)


def plan_main(fig1: Scenario, out: Path, mc_samples: int, note: Say) -> list[dict[str, Any]]:
    """The paper's scenario by prioritized planning and P-CBS, and by P-CBS in
    whole-run mode (p_fleet DEMO_P_FLEET, docs/model.md 7): each plan saved,
    verified, simulated and drawn; the P-CBS plan animated. One row each."""
    rows = []
    plans: dict[str, Plan] = {}
    whole = dataclasses.replace(fig1, safety=dataclasses.replace(fig1.safety, mode="whole-run", p_fleet=DEMO_P_FLEET))
    for method, sc, key in (("prior", fig1, "prior"), ("pcbs", fig1, "pcbs"), ("pcbs", whole, "pcbs-whole-run")):
        note(f"fig1: planning {len(sc.robots)} robots with {method}"
             + (f" in whole-run mode, p_fleet {DEMO_P_FLEET:g}" if sc is whole else ""))
        p = plans[key] = plan(sc, method)
        save_plan(p, out / f"fig1-{key}.plan.json")
        row = _row("fig1", method if sc is not whole else f"pcbs whole-run {DEMO_P_FLEET:g}", p)
        if p.solved:
            row["verify"] = _verified(sc, p)
            note(f"fig1/{key}: Monte Carlo, {mc_samples} samples")
            mc = simulate(sc, p, samples=mc_samples, seed=0)
            atomic_write_text(out / f"fig1-{key}.mc.json", json.dumps(mc.to_dict(), indent=2))
            worst = max(mc.pairs, key=lambda r: r.peak_freq, default=None)
            row["mc_worst_freq"] = worst.peak_freq if worst else 0.0
            row["mc_worst_ci_hi"] = worst.ci_hi if worst else 0.0
            row["analytic_worst"] = max((r.analytic_peak for r in mc.pairs), default=0.0)
            row["whole_run_bound"] = mc.fleet_run_bound
            row["mc_fleet_p_any"] = mc.fleet_run_freq
            if key != "pcbs-whole-run":  # (its figure would repeat P-CBS's, with other boxes)
                note(f"fig1/{key}: path-time figure")
                _draw(sc, p, out / f"fig1-{key}.png")
        rows.append(row)
    if plans["pcbs"].solved:
        note("fig1/pcbs: animation")
        animation = animate_plan(fig1, plans["pcbs"], plan_zones(fig1, plans["pcbs"]))
        atomic_write_bytes(out / "fig1-pcbs.gif", animation.gif())
    return rows


def execute_main(fig1: Scenario, out: Path, note: Say, runs: int = 300) -> None:
    """The P-CBS plan of fig1 executed closed-loop under a 10 s stop, with and without the supervisor."""
    from .execute import execute_plan, parse_fault
    from .io import load_plan
    from .plot.execution import plot_execution

    p = load_plan(out / "fig1-pcbs.plan.json")
    if not p.solved:
        return
    note(f"fig1/pcbs: {runs} closed-loop runs, one robot stopped for 10 s, with and without the supervisor")
    reps = [execute_plan(fig1, p, runs=runs, faults=[parse_fault("stop:*:*:10")], supervisor=sup, seed=0,
                         label="supervisor" if sup else "timetable only") for sup in (False, True)]
    atomic_write_text(out / "fig1-execute.json", json.dumps([r.summary() for r in reps], indent=2))
    save_figure(plot_execution(reps), out / "fig1-execute.png")


def plan_examples(paths: Sequence[Path], out: Path, note: Say) -> list[dict[str, Any]]:
    """Every other example by P-CBS: saved, verified and drawn. One row each."""
    rows = []
    for path in paths:
        sc = load_scenario(path)
        note(f"{path.stem}: planning {len(sc.robots)} robot(s) with pcbs")
        p = plan(sc, "pcbs")
        save_plan(p, out / f"{path.stem}-pcbs.plan.json")
        row = _row(path.stem, "pcbs", p)
        if p.solved:
            row["verify"] = _verified(sc, p)
            _draw(sc, p, out / f"{path.stem}-pcbs.png")
        rows.append(row)
    return rows


def run_sweeps(
    out: Path, ns: Sequence[int], sigmas: Sequence[float], p_epss: Sequence[float], mc: int, jobs: int, note: Say,
) -> list[dict[str, Any]]:
    """Small noise and threshold sweeps (the paper's Fig. 7 and 8 on fewer
    points): their CSVs and figures; returns every row."""
    sweeps = [
        ("noise", "sigma", noise_sweep(ns=ns, sigmas=sigmas, mc=mc, time_limit=30.0),
         f"sigma in {list(sigmas)}", "makespan and compute time against sigma (p_eps = 0.01)"),
        ("threshold", "p_eps", threshold_sweep(ns=ns, p_epss=p_epss, mc=mc, time_limit=30.0),
         f"p_eps in {list(p_epss)}", "makespan and compute time against p_eps (sigma = 0.3)"),
    ]
    every: list[dict[str, Any]] = []
    for kind, swept, inst, what, title in sweeps:
        note(f"sweep {kind}: n in {list(ns)}, {what}, both methods, {jobs} jobs")

        def progress(done: int, total: int, row: dict[str, Any] | None, kind: str = kind) -> None:
            if row is not None:
                note(f"sweep {kind}: {done}/{total} instances")

        rows = run_sweep(inst, out / f"sweep-{kind}.csv", jobs=jobs, progress=progress)
        every.extend(rows)
        save_figure(plot_sweep(rows, swept, title=title).figure, out / f"sweep-{kind}.png")
    return every


def _fmt(x: Any, nd: int = 3) -> str:
    if isinstance(x, float):
        return f"{x:.{nd}g}" if abs(x) < 1e-2 and x != 0 else f"{x:.{nd}f}"
    return str(x)


def _table(rows: Sequence[dict[str, Any]], cols: Sequence[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c, '')))}</td>" for c in cols) + "</tr>"
        for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def report_page(result: DemoResult, others: Sequence[Path], mc_samples: int) -> str:
    """index.html: what was done, the plan and sweep tables, and every figure written."""
    out = result.out_dir
    imgs = []
    for name, cap in FIGURES:
        if (out / name).exists():
            imgs.append(f"<figure><img src='{name}' alt='{html.escape(cap)}'><figcaption>"
                        f"{html.escape(cap)}</figcaption></figure>")
    for path in others:
        name = f"{path.stem}-pcbs.png"
        if (out / name).exists():
            note = EXAMPLE_NOTES.get(path.stem)
            cap = f"{path.stem}, P-CBS" + (f": {note}" if note else "")
            imgs.append(f"<figure><img src='{name}' alt='{path.stem}'><figcaption>{html.escape(cap)}"
                        "</figcaption></figure>")
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>pvtplan demo</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:1em 0;font-size:90%}}td,th{{border:1px solid #ccc;padding:3px 7px;text-align:right}}
img{{max-width:100%;border:1px solid #eee}}figure{{margin:1.5em 0}}</style></head><body>
<h1>pvtplan demo</h1>
<p>The paper's 8-robot crossing (<code>examples/fig1.yaml</code>: sigma = 0.1, p_eps = 0.01) planned by
prioritized planning and P-CBS, each plan re-checked by <code>verify</code> (analytic pairwise bound) and by a
Monte Carlo run of {mc_samples} executions; then the other examples and a small sweep.
Made in {result.seconds:.0f} s.</p>
<h2>Plans</h2>{_table(result.rows, PLAN_COLUMNS)}
<p><i>analytic_worst</i>: the largest per-instant conflict probability of any pair, computed from the plan;
<i>mc_worst_freq</i> / <i>mc_worst_ci_hi</i>: the largest per-instant conflict frequency seen in the
simulation and the upper end of its 95% interval; <i>whole_run_bound</i>: the certified bound of the chance
that any pair conflicts at any time during the whole motion (docs/model.md 7), and <i>mc_fleet_p_any</i>: how
often that happened in the simulation (bridge-corrected: between its time steps too) &mdash; a different,
larger quantity than the per-instant bound. The <i>pcbs whole-run</i> row is P-CBS planned to keep that bound
below p_fleet = {DEMO_P_FLEET:g} instead (<code>safety: {{mode: whole-run, p_fleet: {DEMO_P_FLEET:g}}}</code>).</p>
<h2>Sweep</h2>{_table(result.sweep_rows, SWEEP_COLUMNS)}
<p><i>analytic_worst</i> must not exceed <i>p_eps</i>; <i>mc_at_analytic_peak</i> is the simulated
frequency at the instant of that peak (it should agree within sampling error); <i>whole_run_bound</i> and
<i>mc_fleet_p_any</i> are the whole-run probability that any pair conflicts, bounded and simulated, which the
per-instant bound does not limit.
Raw rows: <a href="sweep-noise.csv">sweep-noise.csv</a>, <a href="sweep-threshold.csv">sweep-threshold.csv</a>.
Full sweeps: <code>pvtplan bench noise</code> and <code>pvtplan bench threshold</code>.</p>
<h2>Figures</h2>{''.join(imgs)}
</body></html>
"""
