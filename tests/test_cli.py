"""The command line: exit codes, one-line errors, files written."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.io import load_plan, load_scenario, save_plan
from pvtplan.model import Plan, Segment, Trajectory
from test_io import BAD_CASES, bad_scenario

runner = CliRunner()
PVTPLAN = Path(sys.executable).with_name("pvtplan")

# the robot leaves at its goal (at_goal: leave), so it may arrive at full speed
ONE_ROBOT = "version: 1\nname: lane\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n    at_goal: leave\n"
LANE_ARRIVAL = 1.5 + 67.75 / 3.0  # 1.5 s at a_max 2 to reach v_max 3 (2.25 m), then cruise: 24.0833 s


def invoke(*args: str | Path) -> Any:
    return runner.invoke(app, [str(a) for a in args])


def lane_plan() -> Plan:
    traj = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.5), Segment(1.5, 2.25, 3.0, 0.0, 67.75 / 3.0)))
    return Plan("lane", "pcbs", "solved", {"r1": traj})


@pytest.fixture
def lane_file(tmp_path: Path) -> Path:
    path = tmp_path / "lane.yaml"
    path.write_text(ONE_ROBOT)
    return path


def flat(text: str) -> str:
    """Rich help/table text on one line: box borders dropped, whitespace collapsed."""
    for ch in "│╭╮╰╯─┃━":
        text = text.replace(ch, " ")
    return " ".join(text.split())


def assert_one_line_error(result: Any, *parts: str, code: int = 2) -> None:
    assert result.exit_code == code, (result.exit_code, result.output, result.stderr)
    err = result.stderr.strip()
    assert err.startswith("pvtplan: error: "), err
    assert "\n" not in err and "Traceback" not in err
    for part in parts:
        assert part in err, f"{part!r} not in {err!r}"


# ---------------------------------------------------------------- bad input -> exit 2


@pytest.mark.parametrize("case, mutate, expected", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_scenario_exit_2(tmp_path: Path, case: str, mutate: Callable[[dict[str, Any]], None], expected: tuple[str, ...]) -> None:
    path = bad_scenario(tmp_path, mutate)
    assert_one_line_error(invoke("plan", path, "-o", tmp_path / "out.json"), str(path), *expected)
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("command", ["verify", "plot", "simulate"])
def test_bad_scenario_exit_2_in_every_command(tmp_path: Path, command: str) -> None:
    path = bad_scenario(tmp_path, BAD_CASES[0][1])
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    assert_one_line_error(invoke(command, path, plan), str(path), "unknown field 'colour'")


def test_missing_file_exit_2(tmp_path: Path) -> None:
    assert_one_line_error(invoke("plan", tmp_path / "nope.yaml"), "nope.yaml", "no such file")


def test_bad_plan_file_exit_2(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"format": "something/2"}))
    assert_one_line_error(invoke("plot", lane_file, plan), str(plan), "format must be 'pvtplan.plan/1'")


PLAN_COMMANDS = ["verify", "simulate", "plot", "animate"]


@pytest.mark.parametrize("command", PLAN_COMMANDS)
def test_plan_of_another_scenario_exit_2(tmp_path: Path, lane_file: Path, command: str) -> None:
    plan = tmp_path / "p.json"
    other = Plan("x", "pcbs", "solved", {"zz": lane_plan().trajectories["r1"]})
    save_plan(other, plan)
    result = invoke(command, lane_file, plan, "-o", tmp_path / "out.png") if command == "plot" else invoke(command, lane_file, plan)
    assert_one_line_error(result, "robot 'zz' is not in scenario 'lane'",
                          "the plan was made for scenario 'x', the scenario file is 'lane'")
    assert "violation" not in result.output
    assert not (tmp_path / "out.png").exists() and not (tmp_path / "p.gif").exists()


@pytest.mark.parametrize("command", PLAN_COMMANDS)
def test_solved_plan_missing_a_robot_exit_2(tmp_path: Path, command: str) -> None:
    two = tmp_path / "two.yaml"
    two.write_text(ONE_ROBOT + "  - id: r2\n    path: [[0, 5], [70, 5]]\n")
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)  # scenario 'lane', like two.yaml: no name in the message
    result = invoke(command, two, plan)
    assert_one_line_error(result, "solved plan has no trajectory for robot 'r2'")
    assert "made for scenario" not in result.stderr


def test_renamed_scenario_is_only_noted(tmp_path: Path, lane_file: Path) -> None:
    renamed = tmp_path / "renamed.yaml"
    renamed.write_text(ONE_ROBOT.replace("name: lane", "name: lane2"))
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    result = invoke("plot", renamed, plan, "-o", tmp_path / "f.png")
    assert result.exit_code == 0, result.output + result.stderr
    assert "note:" in result.stderr and "'lane'" in result.stderr and "'lane2'" in result.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["plan", "{lane}", "--method", "astar"],
        ["plan", "{lane}", "--cover", "loose"],
        ["plan", "{lane}", "--time-limit", "soon"],
        ["plan"],
        ["frobnicate"],
        ["scenario", "grid", "-o", "x.yaml"],
    ],
    ids=["method", "cover", "time-limit", "no-scenario", "unknown-command", "grid-without-n"],
)
def test_usage_errors_exit_2(lane_file: Path, args: list[str]) -> None:
    result = invoke(*[a.format(lane=lane_file) for a in args])
    assert result.exit_code == 2, result.output


def test_plot_unknown_robot_exit_2(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    assert_one_line_error(invoke("plot", lane_file, plan, "--robot", "zz", "-o", tmp_path / "f.png"), "'zz'")


def test_console_script(tmp_path: Path) -> None:
    if not PVTPLAN.exists():
        pytest.skip("console script not installed")
    ok = subprocess.run([PVTPLAN, "--help"], capture_output=True, text=True)
    assert ok.returncode == 0 and "plan" in ok.stdout
    path = bad_scenario(tmp_path, BAD_CASES[0][1])
    bad = subprocess.run([PVTPLAN, "plan", path], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip() == f"pvtplan: error: {path}: unknown field 'colour'"


def test_version() -> None:
    from pvtplan import __version__

    result = invoke("--version")
    assert result.exit_code == 0, result.output + result.stderr
    assert result.output.strip() == f"pvtplan {__version__}"


def test_python_dash_m(tmp_path: Path) -> None:
    from pvtplan import __version__

    version = subprocess.run([sys.executable, "-m", "pvtplan", "--version"], capture_output=True, text=True)
    assert version.returncode == 0, version.stderr
    assert version.stdout.strip() == f"pvtplan {__version__}"
    usage = subprocess.run([sys.executable, "-m", "pvtplan", "--help"], capture_output=True, text=True)
    assert usage.returncode == 0 and "pvtplan" in usage.stdout and "plan" in usage.stdout
    path = bad_scenario(tmp_path, BAD_CASES[0][1])
    bad = subprocess.run([sys.executable, "-m", "pvtplan", "plan", str(path)], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip() == f"pvtplan: error: {path}: unknown field 'colour'"


def test_plan_help_describes_methods() -> None:
    result = invoke("plan", "--help")
    assert result.exit_code == 0
    for word in ("independent", "prior", "pcbs", "prioritized", "conflict-based"):
        assert word in result.output


# ---------------------------------------------------------------- formatting


def test_number_formatting() -> None:
    from pvtplan.cli import render

    assert render.interval((1.5, 1.5)) == "1.500"
    assert render.interval((0.0, 0.75)) == "[0.000, 0.750]"
    assert render.interval(None) == "free"
    assert render.closed_range(-10, 80) == "[-10.000, 80.000]"
    assert render.plural(1, "region") == "1 region" and render.plural(2, "region") == "2 regions"
    assert render.plural(1, "node") == "1 node" and render.plural(0, "node") == "0 nodes"
    assert render.plural(2, "local process", "local processes") == "2 local processes"
    assert render.g(-1.0) == "-1" and render.g(0.05) == "0.05"
    assert render.num(None) == "-" and render.num("0.012345") == "0.0123" and render.num("n/a") == "n/a"
    assert render.probability("") == "-" and render.probability(0.0125) == "0.0125"


def test_plan_table_start_speed() -> None:
    from rich.console import Console

    from pvtplan.cli import render
    from pvtplan.model import Robot, Scenario

    sc = Scenario(robots=(Robot("r1", ((0.0, 0.0), (70.0, 0.0)), v_start=(1.5, 1.5)),
                          Robot("r2", ((0.0, 5.0), (70.0, 5.0)), v_start=(0.0, 0.75))), name="lane")
    console = Console(width=120, record=True)
    console.print(render.plan_table(sc, Plan("lane", "pcbs", "infeasible")))
    text = console.export_text()
    assert "start speed (m/s)" in text
    assert "1.500" in text and "(1.5, 1.5)" not in text
    assert "[0.000, 0.750]" in text


def summary(plan: Plan) -> str:
    from rich.console import Console

    from pvtplan.cli import render

    console = Console(width=1000, record=True)
    console.print(render.plan_summary(plan))
    return console.export_text()


@pytest.mark.parametrize("status", ["infeasible", "limit"])
def test_summary_without_makespan(status: str) -> None:
    text = summary(Plan("lane", "pcbs", status, reason="horizon too short"))
    assert f"no makespan ({status}: horizon too short)" in text
    assert "makespan -" not in text and "sum of arrivals" not in text
    assert "reason:" not in text  # said once, in the parentheses
    assert "no makespan (infeasible)" in summary(Plan("lane", "pcbs", "infeasible"))


def test_summary_solved_and_nodes() -> None:
    plan = lane_plan()
    plan.stats["nodes_expanded"] = 1
    text = summary(plan)
    assert "makespan 24.083 s" in text and "no makespan" not in text
    assert "1 node expanded" in text
    plan.stats["nodes_expanded"] = 4
    assert "4 nodes expanded" in summary(plan)


@pytest.mark.parametrize("remaining, words", [(1, "1 pair of robots exceeds"), (3, "3 pairs of robots exceed")])
def test_summary_independent_not_coordinated(remaining: int, words: str) -> None:
    plan = Plan("lane", "independent", "solved", lane_plan().trajectories,
                stats={"conflicts_remaining": remaining}, settings={"p_eps": 0.01})
    text = summary(plan)
    assert "warning: the plan is not coordinated" in text
    assert f"{words} p_eps = 0.01" in text
    assert "pair(s)" not in text
    assert "not coordinated" not in summary(Plan("lane", "independent", "solved", lane_plan().trajectories,
                                                 stats={"conflicts_remaining": 0}))


# ---------------------------------------------------------------- plot (no planner needed)


def test_plot_writes_png(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "lane.plan.json"
    save_plan(lane_plan(), plan)
    result = invoke("plot", lane_file, plan, "-o", tmp_path / "fig.png", "--speed", tmp_path / "v.png")
    assert result.exit_code == 0, result.output + result.stderr
    for name in ("fig.png", "v.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    default = invoke("plot", lane_file, plan)
    assert default.exit_code == 0
    assert (tmp_path / "lane.plan.png").stat().st_size > 1000


@pytest.mark.parametrize("suffix, magic", [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_plot_writes_the_suffixs_format(tmp_path: Path, lane_file: Path, suffix: str, magic: bytes) -> None:
    plan = tmp_path / "lane.plan.json"
    save_plan(lane_plan(), plan)
    result = invoke("plot", lane_file, plan, "-o", tmp_path / f"fig{suffix}", "--speed", tmp_path / f"v{suffix}")
    assert result.exit_code == 0, result.output + result.stderr
    assert (tmp_path / f"fig{suffix}").read_bytes().startswith(magic)
    assert (tmp_path / f"v{suffix}").read_bytes().startswith(magic)


@pytest.mark.parametrize("option", ["-o", "--speed"])
def test_plot_other_suffix_exit_2(tmp_path: Path, lane_file: Path, option: str) -> None:
    plan = tmp_path / "lane.plan.json"
    save_plan(lane_plan(), plan)
    result = invoke("plot", lane_file, plan, option, tmp_path / "fig.jpg")
    assert_one_line_error(result, "fig.jpg", "must end in .png, .pdf or .svg, got suffix '.jpg'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lane.plan.json", "lane.yaml"], "nothing written"


# ---------------------------------------------------------------- scenario grid


def test_scenario_grid_help() -> None:
    result = invoke("scenario", "grid", "--help")
    assert result.exit_code == 0, result.output
    text = flat(result.output)
    for default in ("[default: 0.0]", "[default: 0.01]", "[default: geometric]", "[default: safe]",
                    "lane k at 70 k / (n + 1) m"):
        assert default in text, default
    assert "paper's set-up" in text
    assert "The paper's experiments used --zones paper" in text
    assert "examples/fig1.yaml is --n 4 --sigma 0.1 --zones paper" in text


def test_scenario_grid_defaults_match_library() -> None:
    import inspect

    from pvtplan.cli import scenario as cli
    from pvtplan.scenarios import grid

    params = inspect.signature(grid).parameters
    assert params["sigma"].default == cli.GRID_SIGMA
    assert params["p_eps"].default == cli.GRID_P_EPS
    assert params["zones"].default == cli.GRID_ZONES.value
    assert params["cover"].default == cli.GRID_COVER.value
    assert params["side"].default == cli.GRID_SIDE
    assert params["spacing"].default is None


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--n", "4", "--sigma", "-1"], "--sigma must be 0 or in [1e-09, 100] m/√s, got -1"),
        (["--n", "4", "--sigma", "nan"], "--sigma must be 0 or in [1e-09, 100] m/√s, got nan"),
        (["--n", "4", "--p-eps", "0"], "--p-eps must be in [1e-12, 0.99], got 0"),
        (["--n", "4", "--p-eps", "1"], "--p-eps must be in [1e-12, 0.99], got 1"),
        (["--n", "4", "--p-eps", "-0.5"], "--p-eps must be in [1e-12, 0.99], got -0.5"),
        (["--n", "0"], "--n must be in [1, 100], got 0"),
        (["--n", "4", "--spacing", "0"], "--spacing must be in (0, 10000] m, got 0"),
        (["--n", "4", "--spacing", "1.2"],
         "grid: spacing 1.2 m is closer than the robots need (width 1 m + 0.5 m clearance): the smallest spacing is 1.5 m"),
        (["--n", "60"], "grid: 60 lanes across 70 m are 1.15 m apart, closer than the robots need"),
    ],
    ids=["sigma", "sigma-nan", "p-eps-0", "p-eps-1", "p-eps-neg", "n0", "spacing-0", "spacing-narrow", "lanes-too-close"],
)
def test_scenario_grid_bad_options_exit_2(tmp_path: Path, args: list[str], expected: str) -> None:
    out = tmp_path / "grid.yaml"
    result = invoke("scenario", "grid", *args, "-o", out)
    assert_one_line_error(result, expected)
    assert "robot 'h1'" not in result.stderr
    assert not out.exists()


def test_scenario_grid_spacing_inside(tmp_path: Path) -> None:
    out = tmp_path / "grid.yaml"
    result = invoke("scenario", "grid", "--n", "4", "--spacing", "23", "-o", out)
    assert result.exit_code == 0, result.output + result.stderr
    sc = load_scenario(out)
    ys = sorted(r.path[0][1] for r in sc.robots if r.id.startswith("h"))
    assert ys == pytest.approx([23.0, 46.0, 69.0, 92.0])  # the square grows to 23 * 5 = 115 m
    assert all(r.path_length == pytest.approx(115.0) for r in sc.robots)
    one = invoke("scenario", "grid", "--n", "1", "--spacing", "500", "-o", tmp_path / "one.yaml")
    assert one.exit_code == 0 and "(2 robots)" in flat(one.output)


def test_scenario_grid(tmp_path: Path) -> None:
    out = tmp_path / "grid.yaml"
    result = invoke("scenario", "grid", "--n", "2", "-o", out, "--sigma", "0.3", "--p-eps", "0.05", "--cover", "tight")
    assert result.exit_code == 0, result.output + result.stderr
    sc = load_scenario(out)
    assert len(sc.robots) == 4
    assert all(r.sigma == 0.3 for r in sc.robots)
    assert sc.safety.p_eps == 0.05 and sc.safety.cover == "tight"
    assert yaml.safe_load(out.read_text())["version"] == 1


# ---------------------------------------------------------------- planning (needs the planner)


def test_plan_one_robot(tmp_path: Path, lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke("plan", lane_file)
    assert result.exit_code == 0, result.output + result.stderr
    plan = load_plan(tmp_path / "lane.plan.json")
    assert plan.status == "solved"
    assert plan.trajectories["r1"].arrival_time == pytest.approx(LANE_ARRIVAL, abs=1e-6)
    assert plan.trajectories["r1"].path_length == pytest.approx(70.0, abs=1e-6)
    assert plan.makespan == pytest.approx(24.0833, abs=1e-4)
    assert "24.083" in result.output and "solved" in result.output


@pytest.mark.parametrize("method", ["independent", "prior", "pcbs"])
def test_plan_methods_agree_on_one_robot(tmp_path: Path, lane_file: Path, method: str) -> None:
    out = tmp_path / f"{method}.json"
    result = invoke("plan", lane_file, "--method", method, "-o", out, "--time-limit", "10")
    assert result.exit_code == 0, result.output + result.stderr
    plan = load_plan(out)
    assert plan.method == method
    assert plan.makespan == pytest.approx(LANE_ARRIVAL, abs=1e-6)


def test_plan_order_is_checked(tmp_path: Path, lane_file: Path) -> None:
    result = invoke("plan", lane_file, "--method", "prior", "--order", "r1,zz", "-o", tmp_path / "p.json")
    assert_one_line_error(result, "zz")


def test_plan_infeasible_exit_1(tmp_path: Path) -> None:
    path = tmp_path / "late.yaml"
    path.write_text(ONE_ROBOT + "horizon: 10\n")  # 70 m need 24.08 s
    out = tmp_path / "late.plan.json"
    result = invoke("plan", path, "-o", out)
    assert result.exit_code == 1, result.output + result.stderr
    assert load_plan(out).status == "infeasible"
    text = flat(result.output)
    assert "no makespan (infeasible: " in text and "makespan - s" not in text


CROSS = (
    "version: 1\nname: cross\ndefaults: {sigma: 0.1}\nrobots:\n"
    "  - {id: a, path: [[0, 0], [40, 0]]}\n  - {id: b, path: [[20, -20], [20, 20]]}\n"
)


def test_plan_independent_warns_not_coordinated(tmp_path: Path) -> None:
    path = tmp_path / "cross.yaml"
    path.write_text(CROSS)  # both reach the crossing at the same time when alone
    out = tmp_path / "p.json"
    result = invoke("plan", path, "--method", "independent", "-o", out)
    assert result.exit_code == 0, result.output + result.stderr  # independent is documented not to resolve
    assert load_plan(out).stats["conflicts_remaining"] == 1
    assert "warning: the plan is not coordinated: 1 pair of robots exceeds p_eps = 0.01" in flat(result.output)
    coordinated = invoke("plan", path, "-o", tmp_path / "q.json")
    assert coordinated.exit_code == 0 and "not coordinated" not in coordinated.output


def test_verify(tmp_path: Path, lane_file: Path) -> None:
    out = tmp_path / "p.json"
    assert invoke("plan", lane_file, "-o", out).exit_code == 0
    good = invoke("verify", lane_file, out)
    assert good.exit_code == 0, good.output + good.stderr
    data = json.loads(out.read_text())
    data["robots"][0]["segments"][0]["a"] = 5.0  # beyond a_max and no longer contiguous
    out.write_text(json.dumps(data))
    bad = invoke("verify", lane_file, out)
    assert bad.exit_code == 1, bad.output + bad.stderr
    assert "violation" in bad.output and "violation(s)" not in bad.output


def test_simulate(tmp_path: Path) -> None:
    path = tmp_path / "cross.yaml"
    path.write_text(CROSS)
    out = tmp_path / "p.json"
    assert invoke("plan", path, "-o", out).exit_code == 0
    result = invoke("simulate", path, out, "--samples", "400", "--seed", "3", "--chunk", "200")
    assert result.exit_code in (0, 1), result.output + result.stderr
    assert "peak freq" in result.output


def test_demo_calls_run_demo(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.demo as demo

    calls: list[dict[str, Any]] = []

    def fake_run_demo(**kwargs: Any) -> Any:
        calls.append(kwargs)
        kwargs["say"]("fig1: planning 8 robots with pcbs")
        out = Path(kwargs["out_dir"])
        return demo.DemoResult(out, out / "index.html", rows=[
            {"scenario": "fig1", "method": "pcbs", "status": "solved", "makespan_s": 25.788, "compute_s": 0.2,
             "verify": "ok", "analytic_worst": 0.00987, "mc_worst_freq": 0.0125},
        ])

    monkeypatch.setattr(demo, "run_demo", fake_run_demo)
    monkeypatch.chdir(tmp_path)
    result = invoke("demo")
    assert result.exit_code == 0, result.output + result.stderr
    assert [c["out_dir"] for c in calls] == ["pvtplan-demo"]
    assert "fig1: planning 8 robots with pcbs" in result.output
    assert "25.788" in result.output and "0.00987" in result.output and "0.0125" in result.output
    text = flat(result.output)
    assert "MC worst p" not in text and "…" not in result.output  # the table fits 80 columns
    row = next(line for line in result.output.splitlines() if "25.788" in line)
    assert row.index("0.00987") < row.index("0.0125")  # analytic first, then MC
    lines = result.output.splitlines()
    top = next(i for i, line in enumerate(lines) if "analytic" in line)
    assert lines[top].split()[-3:] == ["analytic", "MC", "max"], lines[top]  # header: two lines a column
    assert lines[top + 1].split()[-3:] == ["worst", "p", "freq"], lines[top + 1]
    assert "biased upwards" in text
    assert "report: pvtplan-demo/index.html" in result.output


def test_demo_without_examples_exit_2(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.demo as demo

    def missing(**kwargs: Any) -> Any:
        raise FileNotFoundError("no examples/ folder with fig1.yaml found")

    monkeypatch.setattr(demo, "run_demo", missing)
    assert_one_line_error(invoke("demo"), "no examples/ folder")


# ---------------------------------------------------------------- animate


def test_animate_writes_gif(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    result = invoke("animate", lane_file, plan, "--fps", "2", "--max-frames", "7")
    assert result.exit_code == 0, result.output + result.stderr
    target = tmp_path / "p.gif"
    assert "wrote" in result.output
    assert "(7 frames, plays 3.5 s at 2 fps; rendered in " in flat(result.output)
    from PIL import Image

    with Image.open(target) as im:
        assert im.format == "GIF" and im.n_frames == 7


def test_animate_still_at_an_instant(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    result = invoke("animate", lane_file, plan, "--at", "2.5")
    assert result.exit_code == 0, result.output + result.stderr
    assert "(the plan at t = 2.5 s)" in flat(result.output)
    from PIL import Image

    with Image.open(tmp_path / "p.png") as im:
        assert im.format == "PNG" and im.size == (630, 630)
    assert_one_line_error(invoke("animate", lane_file, plan, "--at", "2", "-o", tmp_path / "a.gif"),
                          "must end in .png, .pdf or .svg")
    assert_one_line_error(invoke("animate", lane_file, plan, "--at", "nan"), "--at")


def test_animate_mp4_without_ffmpeg_exit_2(tmp_path: Path, lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert_one_line_error(invoke("animate", lane_file, plan, "-o", tmp_path / "a.mp4"),
                          "mp4 needs ffmpeg on PATH; write a .gif instead")
    assert_one_line_error(invoke("animate", lane_file, plan, "-o", tmp_path / "a.avi"), ".gif or .mp4")


@pytest.mark.parametrize("status", ["infeasible", "limit"])
@pytest.mark.parametrize("command, verb", [("simulate", "simulate"), ("animate", "animate")])
def test_run_plan_without_trajectories_exit_1(tmp_path: Path, lane_file: Path, command: str, verb: str,
                                              status: str) -> None:
    plan = tmp_path / "p.json"
    save_plan(Plan("lane", "pcbs", status, reason="test"), plan)
    result = invoke(command, lane_file, plan)
    assert_one_line_error(result, f"nothing to {verb}: plan status is {status} (test)", code=1)
    assert result.stderr.strip() == f"pvtplan: error: nothing to {verb}: plan status is {status} (test)"
    assert not (tmp_path / "p.gif").exists()


@pytest.mark.parametrize("status", ["infeasible", "limit"])
def test_plot_plan_without_trajectories_draws_and_exit_1(tmp_path: Path, lane_file: Path, status: str) -> None:
    plan = tmp_path / "p.json"
    save_plan(Plan("lane", "pcbs", status, reason="test"), plan)
    result = invoke("plot", lane_file, plan, "-o", tmp_path / "f.png")
    assert result.exit_code == 1, result.output + result.stderr
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = flat(result.output)
    assert "the plan has no trajectories" in text and f"plan status is {status} (test)" in text


@pytest.mark.parametrize("status", ["infeasible", "limit"])
def test_verify_plan_without_trajectories_exit_1(tmp_path: Path, lane_file: Path, status: str) -> None:
    plan = tmp_path / "p.json"
    save_plan(Plan("lane", "pcbs", status, reason="test"), plan)
    result = invoke("verify", lane_file, plan)
    assert result.exit_code == 1, result.output + result.stderr
    text = flat(result.output)
    assert f"plan status is {status} (test)" in text and "no trajectories to check" in text
    assert "ok" not in text.split()


# ---------------------------------------------------------------- bench


@pytest.mark.parametrize(
    "args, expected",
    [
        (["noise", "--methods", "prior,astar"], "method must be 'prior' or 'pcbs', got 'astar'"),
        (["noise", "--sigmas", "0.1,-1"], "--sigmas values must be 0 or in [1e-09, 100] m/√s, got -1"),
        (["noise", "--n", "0"], "--n values must be in [1, 100], got 0"),
        (["noise", "--n", "2,x"], "--n: 'x' is not an integer"),
        (["noise", "--n", "2,,4"], "--n: an empty value in '2,,4'"),
        (["noise", "--sigmas", "0.1,lots"], "--sigmas: 'lots' is not a number"),
        (["noise", "--p-eps", "1.5"], "--p-eps must be in [1e-12, 0.99], got 1.5"),
        (["noise", "--time-limit", "0"], "--time-limit must be in (0, 1e+06] s, got 0"),
        (["noise", "--jobs", "0"], "--jobs must be in [1, 256], got 0"),
        (["noise", "--mc", "-5"], "--mc must be in [0, 1e+08], got -5"),
        (["threshold", "--p-eps-values", "0.01,1"], "--p-eps-values values must be in [1e-12, 0.99], got 1"),
        (["threshold", "--p-eps-values", "1e-300"], "--p-eps-values values must be in [1e-12, 0.99], got 1e-300"),
        (["threshold", "--sigma", "-1"], "--sigma must be 0 or in [1e-09, 100] m/√s, got -1"),
        (["noise", "--executor", "dask"], "--executor dask needs --scheduler ADDRESS"),
    ],
    ids=["method", "sigma", "n0", "n-word", "n-empty", "sigma-word", "p-eps", "time-limit", "jobs", "mc",
         "p-eps-values", "p-eps-values-tiny", "threshold-sigma", "dask-without-scheduler"],
)
def test_bench_bad_arguments_exit_2(tmp_path: Path, args: list[str], expected: str) -> None:
    out = tmp_path / "bench"
    assert_one_line_error(invoke("bench", *args, "-o", out), expected)
    assert not (out / "noise.csv").exists() and not (out / "threshold.csv").exists()


@pytest.mark.parametrize("args", [["noise", "--zones", "round"], ["threshold", "--executor", "spark"], ["speed"],
                                  ["threshold", "--sigmas", "0.1"], ["noise", "--p-eps-values", "0.1"]])
def test_bench_usage_errors_exit_2(tmp_path: Path, args: list[str]) -> None:
    assert invoke("bench", *args, "-o", tmp_path).exit_code == 2


def options_of(help_text: str) -> list[str]:
    """The options a --help lists, in order (rows that begin with one; wrapped help text is indented)."""
    rows = [line.split()[1] for line in help_text.splitlines() if line.startswith("│ --")]
    return [row for row in rows if row != "--help"]


def test_bench_commands_share_their_options() -> None:
    noise, threshold = options_of(invoke("bench", "noise", "--help").output), options_of(
        invoke("bench", "threshold", "--help").output)
    shared = ["--n", "--methods", "--zones", "--cover", "--time-limit", "--jobs", "--mc", "--resume",
              "--executor", "--scheduler", "--out"]
    assert noise == shared + ["--sigmas", "--p-eps"]
    assert threshold == shared + ["--p-eps-values", "--sigma"]
    text = flat(invoke("bench", "noise", "--help").output)
    for default in ("[default: 2,4,6]", "[default: prior,pcbs]", "[default: paper]", "[default: safe]",
                    "[default: 60.0]", "[default: process]", "[default: pvtplan-bench]", "[default: 0.01]"):
        assert default in text, default


def test_version_imports_no_library() -> None:
    """--version answers before any planner, model checker, plotting or file format is loaded."""
    code = ("import sys\nsys.argv = ['pvtplan', '--version']\nfrom pvtplan.cli import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "heavy = ('scipy', 'shapely', 'matplotlib', 'pydantic', 'yaml', 'rich', 'pvtplan.io', "
            "'pvtplan.coordinate', 'pvtplan.risk', 'pvtplan.plot')\n"
            "print(sorted(m for m in sys.modules if m.startswith(heavy)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines() == ["pvtplan 0.1.0", "[]"]


@pytest.mark.parametrize("kind, swept", [("noise", ["--sigmas", "0.2"]), ("threshold", ["--p-eps-values", "0.05"])])
def test_bench_tiny(tmp_path: Path, kind: str, swept: list[str]) -> None:
    out = tmp_path / "bench"
    result = invoke("bench", kind, "--n", "2", *swept, "--methods", "pcbs", "--jobs", "1", "-o", out)
    assert result.exit_code == 0, result.output + result.stderr
    rows = list(csv.DictReader((out / f"{kind}.csv").open()))
    assert [(r["n"], r["method"], r["status"]) for r in rows] == [("2", "pcbs", "solved")]
    assert (out / f"{kind}.png").read_bytes()[:4] == b"\x89PNG"
    assert f"wrote {out / f'{kind}.csv'}" in result.output and f"wrote {out / f'{kind}.png'}" in result.output
    assert f"{float(rows[0]['makespan']):.2f}" in result.output  # the summary table

    again = invoke("bench", kind, "--n", "2", *swept, "--methods", "pcbs", "--jobs", "1", "--resume", "-o", out)
    assert again.exit_code == 0, again.output + again.stderr
    assert list(csv.DictReader((out / f"{kind}.csv").open())) == rows, "resume kept the row, ran nothing"


# ---------------------------------------------------------------- exit 3


def test_broken_installation_exit_3(tmp_path: Path, lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    monkeypatch.setitem(sys.modules, "pvtplan.verify", None)  # the module cannot be imported
    result = invoke("verify", lane_file, plan)
    assert result.exit_code == 3
    assert "pvtplan: error: internal error: ModuleNotFoundError:" in result.stderr
    assert "pvtplan.verify" in result.stderr


def test_internal_error_exit_3(lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.io

    def boom(path: Any) -> Any:
        raise RuntimeError("bug")

    monkeypatch.setattr(pvtplan.io, "load_scenario", boom)
    result = invoke("plan", lane_file)
    assert result.exit_code == 3
    assert "internal error: RuntimeError: bug" in result.stderr
    assert "Traceback" in result.stderr, "a bug shows where it happened"


def test_library_warnings_become_one_plain_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import logging

    from pvtplan import cli

    def fake_app(**_: object) -> None:
        logging.getLogger("pvtplan.risk").warning("search stopped at %d levels", 60)

    root = logging.getLogger("pvtplan")
    before = list(root.handlers)
    monkeypatch.setattr(cli, "app", fake_app)
    try:
        cli.main()
    finally:
        for h in root.handlers[len(before):]:
            root.removeHandler(h)
        root.propagate = True
    err = capsys.readouterr().err
    assert err == "pvtplan: warning: search stopped at 60 levels\n"


# ---------------------------------------------------------------- per-instant is not whole-run


def test_verify_and_simulate_say_when_per_instant_does_not_bound_the_run(tmp_path: Path) -> None:
    """The 4 x 4 grid at sigma 0.5 holds every pair below p_eps = 0.01 at every
    instant, yet a conflict at some time of the run is far likelier than 0.01:
    both commands say ok and say what ok does not cover; at sigma 0 they do not."""
    for sigma, noted in (("0.5", True), ("0", False)):
        scenario, plan = tmp_path / f"g{sigma}.yaml", tmp_path / f"g{sigma}.plan.json"
        assert invoke("scenario", "grid", "--n", "4", "--sigma", sigma, "-o", scenario).exit_code == 0
        assert invoke("plan", scenario, "-m", "pcbs", "-q", "-o", plan).exit_code == 0
        verified = invoke("verify", scenario, plan)
        assert verified.exit_code == 0, verified.output
        assert ("bounds each pair at each instant, not the run" in flat(verified.output)) is noted
        simulated = invoke("simulate", scenario, plan, "--samples", "4000")
        assert simulated.exit_code == 0, simulated.output
        assert "ok: every pair's per-instant frequency is within p_eps 0.01" in flat(simulated.output)
        assert ("per-instant mode does not bound the run" in flat(simulated.output)) is noted
