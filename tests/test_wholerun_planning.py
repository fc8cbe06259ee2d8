"""Whole-run planning mode (docs/model.md 7.5, issue 10 items 3-4): scenario
and CLI input, every method honours the mode, and a plan made in whole-run
mode is one that verify accepts, with verify's own whole-run bound at most
p_fleet (one model everywhere), and that simulation (bridge-corrected) keeps
below p_fleet."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import pytest

from pvtplan.coordinate import plan
from pvtplan.coordinate import wholerun as cw
from pvtplan.io import load_plan, load_scenario, save_scenario
from pvtplan.model import Scenario
from pvtplan.scenarios import grid
from pvtplan.simulate import simulate
from pvtplan.verify import verify_plan
from test_cli import assert_one_line_error, invoke
from test_io import bad_scenario


def whole_run(sc: Scenario, p_fleet: float) -> Scenario:
    return dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, mode="whole-run", p_fleet=p_fleet))


def _safety(**safety: Any) -> Any:
    def mutate(d: dict[str, Any]) -> None:
        d["safety"] = dict(safety)

    return mutate


# --------------------------------------------------------------------------- bad input: exit 2 naming the field

BAD_SAFETY = [
    ("p_fleet-zero", {"mode": "whole-run", "p_fleet": 0}, ("safety.p_fleet",)),
    ("p_fleet-one", {"mode": "whole-run", "p_fleet": 1}, ("safety.p_fleet",)),
    ("p_fleet-above", {"mode": "whole-run", "p_fleet": 1.5}, ("safety.p_fleet", "1.5")),
    ("p_fleet-negative", {"mode": "whole-run", "p_fleet": -0.01}, ("safety.p_fleet",)),
    ("p_fleet-text", {"mode": "whole-run", "p_fleet": "low"}, ("safety.p_fleet", "'low'")),
    ("mode-unknown", {"mode": "whole_run"}, ("safety.mode", "'whole_run'")),
    ("mode-unknown-2", {"mode": "per-run", "p_fleet": 0.01}, ("safety.mode", "'per-run'")),
    ("p_fleet-per-instant", {"mode": "per-instant", "p_fleet": 0.01}, ("safety.p_fleet", "per-instant")),
    ("p_fleet-default-mode", {"p_fleet": 0.01}, ("safety.p_fleet", "per-instant")),
]


@pytest.mark.parametrize("case,safety,expected", BAD_SAFETY, ids=[c[0] for c in BAD_SAFETY])
def test_bad_safety_in_the_file_exits_2_naming_the_field(tmp_path: Path, case: str, safety: dict[str, Any],
                                                         expected: tuple[str, ...]) -> None:
    path = bad_scenario(tmp_path, _safety(**safety))
    out = tmp_path / "out.json"
    assert_one_line_error(invoke("plan", path, "-o", out), str(path), *expected)
    assert not out.exists()


BAD_OPTIONS = [
    ("p-fleet-zero", ("--mode", "whole-run", "--p-fleet", "0"), "--p-fleet"),
    ("p-fleet-one", ("--mode", "whole-run", "--p-fleet", "1"), "--p-fleet"),
    ("p-fleet-above", ("--mode", "whole-run", "--p-fleet", "1.5"), "--p-fleet"),
    ("p-fleet-per-instant", ("--p-fleet", "0.01"), "--p-fleet"),
    ("p-fleet-explicit-per-instant", ("--mode", "per-instant", "--p-fleet", "0.01"), "--p-fleet"),
]


@pytest.mark.parametrize("case,args,field", BAD_OPTIONS, ids=[c[0] for c in BAD_OPTIONS])
def test_bad_options_exit_2_naming_the_option(tmp_path: Path, case: str, args: tuple[str, ...], field: str) -> None:
    path = bad_scenario(tmp_path, lambda d: None, "good.yaml")
    out = tmp_path / "out.json"
    assert_one_line_error(invoke("plan", path, "-o", out, *args), field)
    assert not out.exists()


def test_unknown_mode_option_exits_2_naming_it(tmp_path: Path) -> None:
    path = bad_scenario(tmp_path, lambda d: None, "good.yaml")
    result = invoke("plan", path, "-o", tmp_path / "out.json", "--mode", "bogus")
    assert result.exit_code == 2
    assert "--mode" in result.output + result.stderr and "bogus" in result.output + result.stderr
    assert not (tmp_path / "out.json").exists()


def test_the_mode_survives_a_round_trip(tmp_path: Path) -> None:
    sc = whole_run(grid(1, sigma=0.3, zones="paper"), 0.02)
    save_scenario(sc, tmp_path / "s.yaml")
    back = load_scenario(tmp_path / "s.yaml")
    assert back.safety.whole_run and back.safety.p_fleet == 0.02 and back.safety.split == sc.safety.split


# --------------------------------------------------------------------------- plans verify accepts

# p_fleet 0.3 is above p_eps (0.01): the pairs are held to their shares of p_fleet, not to p_eps
# (a plan with a per-instant peak above p_eps is still a whole-run plan, and verify must accept it)
PLANS = [(m, n, s, pf) for m in ("prior", "pcbs") for (n, s, pf) in ((2, 0.3, 0.01), (2, 0.8, 0.01), (2, 0.5, 0.3))]


@pytest.mark.parametrize("method,n,sigma,p_fleet", PLANS)
def test_a_whole_run_plan_is_verified_within_p_fleet(method: str, n: int, sigma: float, p_fleet: float) -> None:
    sc = whole_run(grid(n, sigma=sigma, p_eps=0.01, zones="paper"), p_fleet)
    pl = plan(sc, method, time_limit=60)
    assert pl.solved, pl.reason
    assert pl.settings["mode"] == "whole-run" and pl.settings["p_fleet"] == p_fleet
    rep = verify_plan(sc, pl)
    assert rep.ok, [v.message for v in rep.violations]
    assert rep.fleet_whole_run is not None and rep.fleet_whole_run <= p_fleet * (1 + 1e-6)
    assert rep.p_fleet == p_fleet
    # the planner's own certified bound and the independent one it was checked against
    assert pl.stats["whole_run_fleet_bound"] <= p_fleet
    assert pl.stats["whole_run_verified_bound"] == pytest.approx(rep.fleet_whole_run, rel=1e-9)
    # the mode binds: the budget is used, not left at the even split's worst case
    assert rep.fleet_whole_run > 0.2 * p_fleet
    if p_fleet > sc.safety.p_eps:  # the per-instant peaks are reported, above p_eps, and are no violation
        assert any(not c.ok for c in rep.pairs)


@pytest.mark.parametrize("method", ["pbs", "lns", "auto"])
def test_other_methods_plan_against_the_budget_too(method: str) -> None:
    # grid(2) at sigma 0.5: the per-instant plan (p_eps 0.01) is above a whole-run budget of 5e-4
    base = grid(2, sigma=0.5, p_eps=0.01, zones="paper")
    p_fleet = 5e-4
    per_instant = plan(base, method, time_limit=2)
    assert per_instant.solved
    assert verify_plan(whole_run(base, p_fleet), per_instant).fleet_whole_run > 2 * p_fleet
    sc = whole_run(base, p_fleet)
    pl = plan(sc, method, time_limit=2)
    assert pl.solved, pl.reason
    rep = verify_plan(sc, pl)
    assert rep.ok and rep.fleet_whole_run is not None and rep.fleet_whole_run <= p_fleet * (1 + 1e-6)
    assert pl.makespan is not None and per_instant.makespan is not None and pl.makespan > per_instant.makespan


def test_a_plan_verify_would_refuse_is_not_returned_as_solved(monkeypatch: pytest.MonkeyPatch) -> None:
    # the planner's certificates say yes, the independent evaluation says no: not solved
    monkeypatch.setattr(cw, "verified_fleet_bound", lambda scenario, zones, trajectories: 1.0)
    sc = whole_run(grid(1, sigma=0.3, p_eps=0.01, zones="paper"), 0.01)
    pl = plan(sc, "prior")
    assert not pl.solved and pl.status == "infeasible" and not pl.trajectories
    assert "verify" in (pl.reason or "") and pl.stats["failed_phase"] == "check"


def test_the_verified_bound_is_verify_s() -> None:
    sc = whole_run(grid(2, sigma=0.6, p_eps=0.01, zones="paper"), 0.05)
    per_instant = plan(dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, mode="per-instant",
                                                                          p_fleet=None)), "prior")
    from pvtplan.geometry import scenario_zones

    got = cw.verified_fleet_bound(sc, scenario_zones(sc), per_instant.trajectories)
    assert got == pytest.approx(verify_plan(sc, per_instant).fleet_whole_run, rel=1e-12)


def test_a_whole_run_plan_simulates_below_p_fleet() -> None:
    # bridge-corrected simulation: conflicts between the grid's instants count
    sc = whole_run(grid(2, sigma=0.5, p_eps=0.01, zones="paper"), 0.3)
    pl = plan(sc, "pcbs")
    mc = simulate(sc, pl, samples=10000, seed=1)
    assert any(p.exceeds for p in mc.pairs)  # a per-instant frequency above p_eps: not what this plan bounds
    assert not mc.run_exceeds and not mc.violation
    assert mc.fleet_run_ci[1] <= 0.3
    # the bound is an upper bound and not a loose one
    assert mc.fleet_run_ci[0] <= mc.fleet_run_bound <= 3.0 * mc.fleet_run_ci[1]


# --------------------------------------------------------------------------- the command line


def _bound_of(text: str) -> float:
    m = re.search(r"fleet whole-run bound: P\(any conflict in the run\) <= ([0-9.eE+-]+)", " ".join(text.split()))
    assert m, text
    return float(m.group(1))


@pytest.mark.parametrize("method", ["prior", "pcbs"])
def test_cli_plan_whole_run_then_verify(tmp_path: Path, method: str) -> None:
    path = tmp_path / "grid.yaml"
    save_scenario(grid(2, sigma=0.5, p_eps=0.01, zones="paper"), path)
    out = tmp_path / "grid.plan.json"
    res = invoke("plan", path, "-o", out, "-m", method, "--mode", "whole-run", "--p-fleet", "0.01", "-q")
    assert res.exit_code == 0, res.output + res.stderr
    assert "whole-run bound" in res.output and "p_fleet 0.01" in res.output
    pl = load_plan(out)
    assert pl.settings["mode"] == "whole-run" and pl.settings["p_fleet"] == 0.01
    # the file is per-instant: verify holds the plan to the budget it was made for
    res = invoke("verify", path, out)
    assert res.exit_code == 0, res.output
    assert _bound_of(res.output) <= 0.01
    # and a budget it was not made for is refused
    tight = tmp_path / "tight.yaml"
    save_scenario(whole_run(grid(2, sigma=0.5, p_eps=0.01, zones="paper"), _bound_of(res.output) / 3), tight)
    res = invoke("verify", tight, out)
    assert res.exit_code == 1 and "above p_fleet" in " ".join(res.output.split())


def test_cli_plan_reads_the_mode_from_the_file(tmp_path: Path) -> None:
    path = tmp_path / "grid.yaml"
    save_scenario(whole_run(grid(2, sigma=0.3, p_eps=0.01, zones="paper"), 0.005), path)
    out = tmp_path / "p.json"
    res = invoke("plan", path, "-o", out, "-m", "pcbs", "-q")
    assert res.exit_code == 0, res.output + res.stderr
    res = invoke("verify", path, out)
    assert res.exit_code == 0, res.output
    assert _bound_of(res.output) <= 0.005


def test_cli_a_budget_above_p_eps_is_verified_and_simulated(tmp_path: Path) -> None:
    # p_fleet 0.3 > p_eps 0.01: per-instant peaks above p_eps are reported, and neither verify
    # nor simulate holds the plan to p_eps (it was made for p_fleet)
    path = tmp_path / "grid.yaml"
    save_scenario(grid(2, sigma=0.5, p_eps=0.01, zones="paper"), path)
    out = tmp_path / "p.json"
    res = invoke("plan", path, "-o", out, "-m", "pcbs", "--mode", "whole-run", "--p-fleet", "0.3", "-q")
    assert res.exit_code == 0, res.output + res.stderr
    res = invoke("verify", path, out)
    assert res.exit_code == 0, res.output
    assert 0.01 < _bound_of(res.output) <= 0.3
    res = invoke("simulate", path, out, "--samples", "5000")
    assert res.exit_code == 0, res.output
    assert "p_fleet 0.3" in " ".join(res.output.split())
