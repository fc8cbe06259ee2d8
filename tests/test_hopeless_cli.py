"""Failures that say why, at the command line (issue 9, item 4): ``pvtplan
plan`` exits 1 naming a pair that no plan can serve and its stretch, before
any search; ``--method prior`` names the robots whose regions block the robot
it could not plan."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from pvtplan.geometry import scenario_zones
from pvtplan.io import load_plan, load_scenario

PVTPLAN = Path(sys.executable).with_name("pvtplan")

# a drives east from x = 0, b west from x = 10 on the same line: each starts
# inside the stretch they share head-on; c crosses both at x = 5 and is no part of it
FACING = """\
version: 1
name: facing
defaults: {sigma: 0.1, at_start: absent, at_goal: leave}
safety: {p_eps: 0.01}
robots:
  - {id: a, path: [[0, 0], [20, 0]]}
  - {id: b, path: [[10, 0], [-10, 0]]}
  - {id: c, path: [[5, -10], [5, 10]]}
"""



# MovingAI-like agents (present at the start, parked for ever, distance
# clock) that park just past the stretch they share: whoever parks first,
# the other cannot drive past it
PARK_PAST = """\
version: 1
name: park-past
defaults: {sigma: 0.1, at_start: present, at_goal: stay, noise: distance}
safety: {p_eps: 0.01}
robots:
  - {id: a, path: [[52.5, 55], [55, 52.5], [55, 47.5], [50, 42.5], [50, 35]]}
  - {id: b, path: [[65, 45], [52.5, 45], [50, 42.5], [50, 37.5], [47.5, 37.5]]}
"""


def _later(t_start: float) -> str:
    """FACING with b appearing at ``t_start``: not hopeless before the search (a may be gone by then)."""
    return FACING.replace("[[10, 0], [-10, 0]]}", f"[[10, 0], [-10, 0]], t_start: {t_start}}}")


# L appears at t = 0 inside its crossing with H, which comes at 3 m/s: with H
# first, L cannot get out of the way; M crosses L far up and never blocks it
BLOCKED = """\
version: 1
name: blocked
defaults: {at_start: absent, at_goal: leave}
safety: {p_eps: 0.01}
robots:
  - {id: H, path: [[-5, 0], [30, 0]], v_start: 3.0}
  - {id: M, path: [[-5, 20], [30, 20]]}
  - {id: L, path: [[0, -1], [0, 30]]}
"""


def _plan(tmp_path: Path, text: str, *args: str) -> tuple[subprocess.CompletedProcess[str], Path]:
    scenario, out = tmp_path / "s.yaml", tmp_path / "p.json"
    scenario.write_text(text)
    got = subprocess.run([PVTPLAN, "plan", scenario, "-o", out, "--quiet", *args], capture_output=True, text=True,
                         timeout=120)
    return got, out


@pytest.mark.parametrize("method", ["auto", "pbs", "pcbs", "prior", "lns"])
def test_plan_names_the_pair_and_the_stretch_and_exits_1(tmp_path: Path, method: str) -> None:
    got, out = _plan(tmp_path, FACING, "--method", method)
    assert got.returncode == 1, got.stdout + got.stderr
    text = " ".join(got.stdout.split())
    assert "robots 'a' and 'b' cannot be served" in text and "whatever the plan" in text
    assert "'c'" not in text  # c is no part of it
    # the stretch: both intervals of their zone, as the scenario's zones give them
    sc = load_scenario(tmp_path / "s.yaml")
    (zone,) = scenario_zones(sc)[("a", "b")]
    assert f"[{zone.zone_a[0]:.6g}, {zone.zone_a[1]:.6g}] m on the path of 'a'" in text
    assert f"[{zone.zone_b[0]:.6g}, {zone.zone_b[1]:.6g}] m on that of 'b'" in text
    assert "Traceback" not in got.stderr
    plan = load_plan(out)
    assert plan.status == "infeasible" and plan.stats["failed_phase"] == "root"
    assert "low_level_calls" not in plan.stats  # refused before any search


def test_plan_names_a_pair_that_cannot_pass_each_other_parked(tmp_path: Path) -> None:
    got, out = _plan(tmp_path, PARK_PAST)
    assert got.returncode == 1, got.stdout + got.stderr
    text = " ".join(got.stdout.split())
    assert "robots 'a' and 'b' cannot be served: both park at their goals for ever and neither can pass" in text
    assert "whatever the plan" in text and "m on the path of 'a'" in text
    plan = load_plan(out)
    assert plan.stats["failed_phase"] == "root" and "low_level_calls" not in plan.stats


def test_a_pair_that_can_take_turns_is_not_refused(tmp_path: Path) -> None:
    got, out = _plan(tmp_path, _later(30.0), "--method", "pbs")
    assert got.returncode == 0, got.stdout + got.stderr
    assert "cannot be served" not in got.stdout
    assert load_plan(out).status == "solved"


def test_a_pair_found_stuck_by_the_search_is_named_with_its_zone(tmp_path: Path) -> None:
    # b appears after 5 s: too early for a to clear the stretch, which only the search finds
    got, out = _plan(tmp_path, _later(5.0), "--method", "pbs")
    assert got.returncode == 1, got.stdout + got.stderr
    text = " ".join(got.stdout.split())
    assert "robots 'a' and 'b' cannot be served together by any priority between them" in text
    assert "m on the path of 'a'" in text and "not a proof" in text
    # and why, for each order, from the single-robot planner
    assert "('b' after 'a': " in text and "; 'a' after 'b': " in text
    plan = load_plan(out)
    assert plan.stats["failed_phase"] == "search" and plan.stats["hopeless_pair"] == ["a", "b"]


def test_prior_names_the_robot_that_blocks_the_failed_one(tmp_path: Path) -> None:
    got, out = _plan(tmp_path, BLOCKED, "--method", "prior", "--order", "M,H,L")
    assert got.returncode == 1, got.stdout + got.stderr
    text = " ".join(got.stdout.split())
    assert "has no motion that avoids the regions of robot 'H':" in text
    assert "'M'" not in text.split("has no motion", 1)[1].split(";")[0]  # M does not block L
    plan = load_plan(out)
    assert plan.stats["failed_robot"] == "L" and plan.stats["blocking"] == ["H"]
    # another order serves everyone: the message was about the order, not the fleet
    again, _ = _plan(tmp_path, BLOCKED, "--method", "prior", "--order", "L,M,H")
    assert again.returncode == 0, again.stdout + again.stderr
