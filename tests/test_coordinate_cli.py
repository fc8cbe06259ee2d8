"""``pvtplan plan`` with the new methods: auto by default, progress on stderr
for runs longer than ~2 s (off with --quiet), what the summary says about
optimality."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from pvtplan.cli.plan import (OPTIMALITY_WORDS, PROGRESS_AFTER_S, STOPPED_WORDS, PlanMethod, ProgressLine,
                              progress_text)
from pvtplan.coordinate import COORDINATORS
from pvtplan.coordinate.search import Progress
from pvtplan.io import load_plan

PVTPLAN = Path(sys.executable).with_name("pvtplan")


def test_every_registered_method_is_a_choice_and_auto_is_first() -> None:
    from pvtplan.coordinate import METHODS

    assert [m.value for m in PlanMethod][0] == "auto"
    assert {m.value for m in PlanMethod} == set(METHODS) and set(METHODS) <= set(COORDINATORS)


def test_progress_text() -> None:
    p = Progress("pcbs", "search", 3.2, nodes=120, bound=27.25, best=(29.16, 518.77), conflicts=1)
    assert progress_text(p, 3.4) == ("planning: pcbs (search) 3 s, 120 nodes, bound 27.250 s, best makespan "
                                     "29.160 s (sum 518.8 s), 1 conflict left")
    q = Progress("lns", "improving", 9.0, nodes=40)
    assert progress_text(q, 12.0) == "planning: lns (improving) 12 s, 40 neighbourhoods"


def test_progress_waits_then_rate_limits_when_not_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.cli.plan as cli_plan

    clock = [100.0]
    monkeypatch.setattr(cli_plan.time, "perf_counter", lambda: clock[0])
    buf = io.StringIO()
    line = ProgressLine(100.0, Console(file=buf, force_terminal=False, width=200))
    p = Progress("pbs", "search", 0.0, nodes=5)
    line(p)
    clock[0] = 100.0 + PROGRESS_AFTER_S - 0.1
    line(p)
    assert buf.getvalue() == ""  # a short run says nothing
    clock[0] = 100.0 + PROGRESS_AFTER_S + 0.1
    line(p)
    clock[0] += 1.0
    line(p)  # within PLAIN_EVERY_S of the last line
    assert buf.getvalue().count("planning: pbs (search)") == 1
    clock[0] += cli_plan.PLAIN_EVERY_S
    line(p)
    assert buf.getvalue().count("planning: pbs (search)") == 2
    line.close()


def test_progress_on_a_terminal_is_one_live_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.cli.plan as cli_plan

    clock = [0.0]
    monkeypatch.setattr(cli_plan.time, "perf_counter", lambda: clock[0])
    buf = io.StringIO()
    line = ProgressLine(0.0, Console(file=buf, force_terminal=True, width=200))
    for k in range(5):
        clock[0] = PROGRESS_AFTER_S + k
        line(Progress("pcbs", "search", clock[0], nodes=10 * k))
    assert line.live is not None
    line.close()
    assert line.live is None and "planning: pcbs" in buf.getvalue()


@pytest.fixture(scope="module")
def grid10(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("grid")
    path = folder / "grid10.yaml"
    subprocess.run([PVTPLAN, "scenario", "grid", "--n", "10", "--sigma", "0.3", "-o", path], check=True,
                   capture_output=True)
    return path


@pytest.fixture(scope="module")
def warehouse40(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """40 warehouse robots: auto improves its first plan until the time limit (the 20-robot
    grid, which this test used, now ends in about 2 s, before progress shows)."""
    path = tmp_path_factory.mktemp("warehouse") / "w40.yaml"
    subprocess.run([PVTPLAN, "scenario", "warehouse", "--robots", "40", "--seed", "0", "-o", path], check=True,
                   capture_output=True)
    return path


def test_a_long_run_shows_progress_and_quiet_does_not(warehouse40: Path, tmp_path: Path) -> None:
    loud = subprocess.run([PVTPLAN, "plan", warehouse40, "-o", tmp_path / "a.json", "--time-limit", "4"],
                          capture_output=True, text=True, timeout=60)
    assert loud.returncode == 0, loud.stdout + loud.stderr
    assert "planning: " in loud.stderr and "Traceback" not in loud.stderr
    quiet = subprocess.run([PVTPLAN, "plan", warehouse40, "-o", tmp_path / "b.json", "--time-limit", "4", "--quiet"],
                           capture_output=True, text=True, timeout=60)
    assert quiet.returncode == 0 and "planning: " not in quiet.stderr
    plan = load_plan(tmp_path / "a.json")
    assert plan.method == "auto" and plan.status == "solved"  # a valid plan, the default method
    text = " ".join(loud.stdout.split())
    if plan.stats["optimal"]:
        assert f"optimality: {OPTIMALITY_WORDS[plan.stats['optimality']]}" in text
    else:
        assert f"optimality: not proven ({STOPPED_WORDS.get(plan.stats['stopped'], plan.stats['stopped'])})" in text


def test_a_short_run_prints_nothing_on_stderr(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("version: 1\nrobots:\n  - {id: r1, path: [[0, 0], [70, 0]]}\n")
    got = subprocess.run([PVTPLAN, "plan", path, "-o", tmp_path / "p.json"], capture_output=True, text=True,
                         timeout=60)
    assert got.returncode == 0 and got.stderr == ""
    assert "optimality: proven optimal (the cost of every robot planned alone" in " ".join(got.stdout.split())


def test_whole_run_mode_shows_progress_too(grid10: Path, tmp_path: Path) -> None:
    loud = subprocess.run([PVTPLAN, "plan", grid10, "-o", tmp_path / "w.json", "--time-limit", "5", "--mode",
                           "whole-run", "--p-fleet", "0.05"], capture_output=True, text=True, timeout=60)
    assert loud.returncode in (0, 1), loud.stdout + loud.stderr
    assert "planning: " in loud.stderr and "Traceback" not in loud.stderr
