"""How results look in a terminal: numbers, plurals, and the rich tables of
the plan, simulate, bench and demo commands."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

from rich import box
from rich.markup import escape
from rich.table import Table

if TYPE_CHECKING:
    from ..model import Plan, Scenario
    from ..simulate import SimulationReport


def fmt(x: float | None, digits: int = 3) -> str:
    """A number with ``digits`` decimals; None (no value) as ``-``."""
    return "-" if x is None else f"{x:.{digits}f}"


def g(x: float) -> str:
    """A number as the user typed it: -1 not -1.0, 0.05 not 0.050."""
    return f"{x:g}"


def closed_range(lo: float, hi: float, digits: int = 3) -> str:
    """A closed range, ``[a, b]`` with 3 decimals."""
    return f"[{lo:.{digits}f}, {hi:.{digits}f}]"


def interval(iv: tuple[float, float] | None, digits: int = 3) -> str:
    """A speed interval: a scalar one (v, v) as ``v``, else ``[a, b]``; None (free) as ``free``."""
    if iv is None:
        return "free"
    lo, hi = iv
    return fmt(lo, digits) if lo == hi else closed_range(lo, hi, digits)


def plural(count: int, noun: str, plural_form: str | None = None) -> str:
    """``1 region``, ``2 regions``; ``plural_form`` for irregular nouns."""
    return f"{count} {noun if count == 1 else (plural_form or noun + 's')}"


def num(x: Any, spec: str = ".3g") -> str:
    """A value from a result or a CSV cell in format ``spec``; None as ``-``, text as it is."""
    if x is None:
        return "-"
    try:
        return format(float(x), spec)
    except (TypeError, ValueError):
        return str(x)


def probability(x: Any) -> str:
    """A probability to 3 significant digits (0.0125, not 0.013)."""
    if x is None or x == "":
        return "-"
    return num(x, ".3g")


def cell(x: Any) -> str:
    if x is None or x == "":
        return "-"
    if isinstance(x, float):
        return f"{x:.3g}" if x != 0 and abs(x) < 1e-2 else f"{x:.3f}"
    return str(x)


# --------------------------------------------------------------------------
# plan


def plan_table(scenario: Scenario, plan: Plan) -> Table:
    table = Table(title=escape(f"{plan.scenario} — {plan.method}"), title_justify="left")
    table.add_column("robot")
    table.add_column("start (s)", justify="right")
    table.add_column("start speed (m/s)", justify="right")
    table.add_column("arrival (s)", justify="right")
    table.add_column("path length (m)", justify="right")
    for robot in scenario.robots:
        tr = plan.trajectories.get(robot.id)
        table.add_row(
            escape(robot.id),
            # a station robot's start is its departure, which the plan chose
            fmt(tr.t_start if tr is not None else robot.t_start),
            interval(robot.v_start),
            fmt(tr.arrival_time if tr is not None else None),
            fmt(robot.path_length),
        )
    return table


def plan_summary(plan: Plan) -> str:
    status = {"solved": "[green]solved[/]", "infeasible": "[red]infeasible[/]", "limit": "[yellow]limit[/]"}
    shown = status.get(plan.status, escape(plan.status))
    nodes = plan.stats.get("nodes_expanded")
    search = f"   {plural(nodes, 'node')} expanded" if isinstance(nodes, int) and plan.method == "pcbs" else ""
    compute = f"compute {plan.compute_time_s:.3f} s{search}"
    if plan.makespan is None:
        why = f": {escape(plan.reason)}" if plan.reason else ""
        line = f"status {shown}   {compute}\nno makespan ({escape(plan.status)}{why})"
    else:
        line = (f"status {shown}   makespan {fmt(plan.makespan)} s   "
                f"sum of arrivals {fmt(plan.sum_of_arrival_times)} s   {compute}")
        if plan.reason:
            line += f"\nreason: {escape(plan.reason)}"
    remaining = plan.stats.get("conflicts_remaining")
    if isinstance(remaining, int) and not isinstance(remaining, bool) and remaining > 0:
        p_eps = plan.settings.get("p_eps")
        bound = f"p_eps = {g(float(p_eps))}" if isinstance(p_eps, (int, float)) else "p_eps"
        pairs, one = plural(remaining, "pair"), remaining == 1
        if plan.method == "independent":
            line += (f"\n[yellow]warning: the plan is not coordinated: {pairs} of robots "
                     f"{'exceeds' if one else 'exceed'} {bound}[/] "
                     "(method independent does not resolve robot-robot conflicts; use --method pcbs or prior)")
        else:
            line += f"\n[yellow]warning: {pairs} of robots {'remains' if one else 'remain'} above {bound}[/]"
    return line


# --------------------------------------------------------------------------
# simulate


def simulation_table(report: SimulationReport) -> Table:
    """Per pair: the largest per-instant conflict frequency, its 95% interval,
    the analytic peak, the bound, and the whole-run probability observed at
    the grid's instants; red where the pair exceeds its bound."""
    table = Table(title="Monte Carlo conflict frequencies", title_justify="left")
    for col in ("a", "b", "peak freq", "95% CI", "analytic peak", "p_eps", "P(any conflict)"):
        table.add_column(col, justify="left" if col in ("a", "b") else "right")
    for row in report.pairs:
        table.add_row(
            escape(row.a),
            escape(row.b),
            num(row.peak_freq),
            f"[{num(row.ci_lo)}, {num(row.ci_hi)}]",
            num(row.analytic_peak),
            num(row.p_eps),
            num(row.p_any),
            style="red" if row.exceeds else None,
        )
    return table


def whole_run_table(report: SimulationReport, most: int = 10) -> Table:
    """The pairs with the largest simulated whole-run frequency (a conflict at
    some time during the run, between the grid's instants too), its 95%
    interval, and verify's whole-run bound (docs/model.md 7)."""
    rows = sorted(report.pairs, key=lambda r: (-r.run_freq, -r.run_bound))
    more = f" (the {most} largest of {len(rows)})" if len(rows) > most else ""
    table = Table(title=f"whole-run conflict frequencies{more}", title_justify="left")
    for col in ("a", "b", "whole-run freq", "95% CI", "whole-run bound"):
        table.add_column(col, justify="left" if col in ("a", "b") else "right")
    for row in rows[:most]:
        table.add_row(escape(row.a), escape(row.b), num(row.run_freq),
                      f"[{num(row.run_ci[0])}, {num(row.run_ci[1])}]", num(row.run_bound))
    return table


# --------------------------------------------------------------------------
# bench


def bench_table(swept: str, rows: Sequence[dict[str, Any]]) -> Table:
    """Makespan per (method, n) and swept value: the numbers behind panel (a)."""

    def number(x: Any) -> float:
        try:
            return float(x)
        except (TypeError, ValueError):
            return math.nan

    values = sorted({str(r.get(swept)) for r in rows}, key=number)
    series = sorted({(str(r.get("method")), str(r.get("n"))) for r in rows}, key=lambda k: (number(k[1]), k[0]))
    table = Table()
    table.add_column("method")
    table.add_column("n", justify="right")
    for v in values:
        table.add_column(escape(v), justify="right")
    cells = {(str(r.get("method")), str(r.get("n")), str(r.get(swept))): r for r in rows}
    style = {"infeasible": "[red]infeasible[/]", "limit": "[yellow]limit[/]"}
    for method, n in series:
        line = []
        for v in values:
            row = cells.get((method, n, v))
            if row is None:
                line.append("")
            elif row.get("status") == "solved":
                line.append(num(row.get("makespan"), ".2f"))
            else:
                line.append(style.get(str(row.get("status")), escape(str(row.get("status")))))
        table.add_row(escape(method), escape(n), *line)
    return table


# --------------------------------------------------------------------------
# demo

DEMO_COLUMNS = {
    "scenario": "scenario", "method": "method", "status": "status", "makespan_s": "makespan\n(s)",
    "compute_s": "compute\n(s)", "verify": "verify", "analytic_worst": "analytic\nworst p",
    "mc_worst_freq": "MC max\nfreq",
}
_PROBABILITY_COLUMNS = ("analytic_worst", "mc_worst_freq")


def rows_table(title: str, rows: Sequence[dict[str, Any]]) -> Table:
    """The demo's rows, in the columns that fit a terminal (all of them when none is known)."""
    present: list[str] = []
    for row in rows:
        present += [c for c in row if c not in present]
    columns = [c for c in DEMO_COLUMNS if c in present] or present
    table = Table(title=escape(title), title_justify="left", box=box.SIMPLE_HEAD, show_edge=False,
                  padding=0)
    for col in columns:
        label = DEMO_COLUMNS.get(col, col)
        if col in ("scenario", "method", "status"):
            table.add_column(escape(label), no_wrap=True)
        elif col == "verify":  # the free text wraps first, the numbers never do
            table.add_column(escape(label), min_width=len(label))
        else:
            table.add_column(escape(label), justify="right", no_wrap=True,
                             min_width=max(len(part) for part in label.split("\n")))
    for row in rows:
        table.add_row(*(escape(probability(row.get(c)) if c in _PROBABILITY_COLUMNS else cell(row.get(c)))
                        for c in columns))
    return table
