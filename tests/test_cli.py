"""The command line: exit codes, one-line errors, files written."""

from __future__ import annotations

import csv
import importlib.util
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

ONE_ROBOT = "version: 1\nname: lane\nrobots:\n  - id: r1\n    path: [[0, 0], [70, 0]]\n"
LANE_ARRIVAL = 1.5 + 67.75 / 3.0  # 1.5 s at a_max 2 to reach v_max 3 (2.25 m), then cruise: 24.0833 s


def have(*modules: str) -> bool:
    return all(importlib.util.find_spec(f"pvtplan.{m}") is not None for m in modules)


needs_planner = pytest.mark.skipif(
    not have("single", "risk", "geometry"), reason="single.py / risk.py / geometry.py not written yet"
)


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


def assert_one_line_error(result: Any, *parts: str) -> None:
    assert result.exit_code == 2, (result.exit_code, result.output, result.stderr)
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


def test_plan_of_another_scenario_exit_2(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    other = Plan("x", "pcbs", "solved", {"zz": lane_plan().trajectories["r1"]})
    save_plan(other, plan)
    assert_one_line_error(invoke("plot", lane_file, plan), "robot 'zz' is not in scenario 'lane'")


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


def test_plan_help_describes_methods() -> None:
    result = invoke("plan", "--help")
    assert result.exit_code == 0
    for word in ("independent", "prior", "pcbs", "prioritized", "conflict-based"):
        assert word in result.output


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


# ---------------------------------------------------------------- scenario grid


@pytest.mark.skipif(not have("scenarios"), reason="scenarios.py not written yet")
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


@needs_planner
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


@needs_planner
@pytest.mark.parametrize("method", ["independent", "prior", "pcbs"])
def test_plan_methods_agree_on_one_robot(tmp_path: Path, lane_file: Path, method: str) -> None:
    out = tmp_path / f"{method}.json"
    result = invoke("plan", lane_file, "--method", method, "-o", out, "--time-limit", "10")
    assert result.exit_code == 0, result.output + result.stderr
    plan = load_plan(out)
    assert plan.method == method
    assert plan.makespan == pytest.approx(LANE_ARRIVAL, abs=1e-6)


@needs_planner
def test_plan_order_is_checked(tmp_path: Path, lane_file: Path) -> None:
    result = invoke("plan", lane_file, "--method", "prior", "--order", "r1,zz", "-o", tmp_path / "p.json")
    assert_one_line_error(result, "zz")


@needs_planner
def test_plan_infeasible_exit_1(tmp_path: Path) -> None:
    path = tmp_path / "late.yaml"
    path.write_text(ONE_ROBOT + "horizon: 10\n")  # 70 m need 24.08 s
    out = tmp_path / "late.plan.json"
    result = invoke("plan", path, "-o", out)
    assert result.exit_code == 1, result.output + result.stderr
    assert load_plan(out).status == "infeasible"


@needs_planner
@pytest.mark.skipif(not have("verify"), reason="verify.py not written yet")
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
    assert "violation" in bad.output


@needs_planner
@pytest.mark.skipif(not have("simulate"), reason="simulate.py not written yet")
def test_simulate(tmp_path: Path) -> None:
    path = tmp_path / "cross.yaml"
    path.write_text(
        "version: 1\nname: cross\ndefaults: {sigma: 0.1}\nrobots:\n"
        "  - {id: a, path: [[0, 0], [40, 0]]}\n  - {id: b, path: [[20, -20], [20, 20]]}\n"
    )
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
             "verify": "ok", "mc_worst_freq": 0.00125},
        ])

    monkeypatch.setattr(demo, "run_demo", fake_run_demo)
    monkeypatch.chdir(tmp_path)
    result = invoke("demo")
    assert result.exit_code == 0, result.output + result.stderr
    assert [c["out_dir"] for c in calls] == ["pvtplan-demo"]
    assert "fig1: planning 8 robots with pcbs" in result.output
    assert "25.788" in result.output and "0.00125" in result.output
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
    assert "wrote" in result.output and "7 frames" in result.output
    from PIL import Image

    with Image.open(target) as im:
        assert im.format == "GIF" and im.n_frames == 7


def test_animate_mp4_without_ffmpeg_exit_2(tmp_path: Path, lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert_one_line_error(invoke("animate", lane_file, plan, "-o", tmp_path / "a.mp4"),
                          "mp4 needs ffmpeg on PATH; write a .gif instead")
    assert_one_line_error(invoke("animate", lane_file, plan, "-o", tmp_path / "a.avi"), ".gif or .mp4")


def test_animate_unsolved_plan_exit_1(tmp_path: Path, lane_file: Path) -> None:
    plan = tmp_path / "p.json"
    save_plan(Plan("lane", "pcbs", "infeasible", reason="test"), plan)
    result = invoke("animate", lane_file, plan)
    assert result.exit_code == 1
    assert "no trajectories to animate" in result.stderr


# ---------------------------------------------------------------- bench


@pytest.mark.parametrize(
    "args, expected",
    [
        (["noise", "--methods", "prior,astar"], "method must be 'prior' or 'pcbs', got 'astar'"),
        (["noise", "--sigmas", "0.1,-1"], "sigma must be >= 0, got -1"),
        (["noise", "--n", "0"], "n must be >= 1, got 0"),
        (["noise", "--n", "2,x"], "--n: 'x' is not an integer"),
        (["noise", "--sigmas", "0.1,lots"], "--sigmas: 'lots' is not a number"),
        (["noise", "--p-eps", "1.5"], "--p-eps must be in (0, 1), got 1.5"),
        (["noise", "--time-limit", "0"], "--time-limit must be > 0"),
        (["noise", "--jobs", "0"], "--jobs must be >= 1"),
        (["noise", "--mc", "-5"], "--mc must be >= 0"),
        (["threshold", "--p-eps-values", "0.01,1"], "p_eps must be in (0, 1), got 1"),
        (["threshold", "--sigma", "-1"], "sigma must be >= 0, got -1"),
        (["noise", "--executor", "dask"], "--executor dask needs --scheduler ADDRESS"),
    ],
    ids=["method", "sigma", "n0", "n-word", "sigma-word", "p-eps", "time-limit", "jobs", "mc",
         "p-eps-values", "threshold-sigma", "dask-without-scheduler"],
)
def test_bench_bad_arguments_exit_2(tmp_path: Path, args: list[str], expected: str) -> None:
    out = tmp_path / "bench"
    assert_one_line_error(invoke("bench", *args, "-o", out), expected)
    assert not (out / "noise.csv").exists() and not (out / "threshold.csv").exists()


@pytest.mark.parametrize("args", [["noise", "--zones", "round"], ["threshold", "--executor", "spark"], ["speed"]])
def test_bench_usage_errors_exit_2(tmp_path: Path, args: list[str]) -> None:
    assert invoke("bench", *args, "-o", tmp_path).exit_code == 2


@needs_planner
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


def test_missing_module_exit_3(tmp_path: Path, lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    plan = tmp_path / "p.json"
    save_plan(lane_plan(), plan)
    monkeypatch.setitem(sys.modules, "pvtplan.verify", None)  # import now fails as if not written
    result = invoke("verify", lane_file, plan)
    assert result.exit_code == 3
    assert "pvtplan.verify is not available" in result.stderr
    assert "Traceback" not in result.stderr


def test_internal_error_exit_3(lane_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pvtplan.cli as cli

    def boom(path: Any) -> Any:
        raise RuntimeError("bug")

    monkeypatch.setattr(cli, "load_scenario", boom)
    result = invoke("plan", lane_file)
    assert result.exit_code == 3
    assert "internal error: RuntimeError: bug" in result.stderr
