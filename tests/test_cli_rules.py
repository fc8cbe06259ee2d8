"""Rules every command keeps, checked over every registered command, so that a
new command or option cannot forget them (issue 12, items 1, 13, 17)."""

from __future__ import annotations

import inspect
import math
import types
import warnings
from pathlib import Path
from typing import Annotated, Any, Callable, Iterator, Union, get_args, get_origin

import pytest
from typer.testing import CliRunner

from pvtplan.cli import app
from pvtplan.cli.base import P_EPS, SIGMA, Input, Output, OutputDir, Range

runner = CliRunner()


def commands() -> Iterator[tuple[str, Callable[..., Any]]]:
    """(``pvtplan ...`` name, callback) of every registered command."""

    def walk(typer_app: Any, prefix: str) -> Iterator[tuple[str, Callable[..., Any]]]:
        for info in typer_app.registered_commands:
            yield f"{prefix}{info.name or info.callback.__name__}".strip(), info.callback
        for group in typer_app.registered_groups:
            yield from walk(group.typer_instance, f"{prefix}{group.name} ")

    yield from walk(app, "")


def bare(annotation: Any) -> tuple[Any, tuple[Any, ...]]:
    """The annotation's type without None and its Annotated metadata."""
    meta: tuple[Any, ...] = ()
    if get_origin(annotation) is Annotated:
        annotation, *rest = get_args(annotation)
        meta = tuple(rest)
    if get_origin(annotation) in (Union, types.UnionType):
        annotation = next(a for a in get_args(annotation) if a is not type(None))
    return annotation, meta


ALL = list(commands())


def test_the_walk_finds_every_command() -> None:
    names = {name for name, _ in ALL}
    assert {"plan", "verify", "simulate", "plot", "animate", "demo", "scenario grid", "bench noise",
            "bench threshold"} <= names, names


@pytest.mark.parametrize("name, callback", ALL, ids=[n for n, _ in ALL])
def test_every_number_option_has_a_range(name: str, callback: Callable[..., Any]) -> None:
    for param, p in inspect.signature(callback, eval_str=True).parameters.items():
        kind, meta = bare(p.annotation)
        if kind in (int, float):
            assert any(isinstance(m, Range) for m in meta), f"pvtplan {name}: --{param} has no Range"


@pytest.mark.parametrize("name, callback", ALL, ids=[n for n, _ in ALL])
def test_every_path_says_whether_it_is_read_or_written(name: str, callback: Callable[..., Any]) -> None:
    for param, p in inspect.signature(callback, eval_str=True).parameters.items():
        kind, meta = bare(p.annotation)
        if kind is Path:
            assert any(isinstance(m, (Input, Output, OutputDir)) for m in meta), \
                f"pvtplan {name}: {param} is neither an Input nor an Output"


def test_cli_ranges_agree_with_the_scenario_loader() -> None:
    """What `scenario grid` and `bench` accept must load again: the same ranges as the file's."""
    from pvtplan.io.scenario import RANGES

    lo, hi, _ = RANGES["sigma"]
    assert (SIGMA.lo, SIGMA.hi, SIGMA.zero) == (lo, hi, True)
    lo, hi, _ = RANGES["p_eps"]
    assert (P_EPS.lo, P_EPS.hi) == (lo, hi)


def test_range() -> None:
    r = Range(0, 10, lo_open=True, unit="s")
    assert str(r) == "in (0, 10] s"
    assert [r.contains(x) for x in (0, 1e-300, 10, 10.5, math.nan, math.inf)] == [False, True, True, False, False,
                                                                                False]
    z = Range(1e-9, 100, zero=True)
    assert str(z) == "0 or in [1e-09, 100]"
    assert [z.contains(x) for x in (0.0, 1e-12, 1e-9, 100)] == [True, False, True, True]


@pytest.mark.parametrize("argv, flag", [
    (["bench", "threshold", "--p-eps-values", "1e-300"], "--p-eps-values"),
    (["animate", "{s}", "{p}", "--fps", "1e-300"], "--fps"),
    (["animate", "{s}", "{p}", "--max-frames", "99999999999"], "--max-frames"),
    (["animate", "{s}", "{p}", "--duration", "inf"], "--duration"),
    (["simulate", "{s}", "{p}", "--samples", "1000000000000"], "--samples"),
    (["simulate", "{s}", "{p}", "--seed", "-1"], "--seed"),
    (["simulate", "{s}", "{p}", "--chunk", "0"], "--chunk"),
    (["plan", "{s}", "--time-limit", "nan"], "--time-limit"),
    (["plan", "{s}", "--time-limit", "1e308"], "--time-limit"),
    (["plan", "{s}", "--node-limit", "0"], "--node-limit"),
    (["scenario", "grid", "--n", "100000", "-o", "g.yaml"], "--n"),
    (["bench", "noise", "--jobs", "100000"], "--jobs"),
    (["bench", "noise", "--n", "1,100000"], "--n"),
    (["bench", "noise", "--mc", "-1"], "--mc"),
])
def test_out_of_range_numbers_exit_2_naming_the_flag_and_range(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                 argv: list[str], flag: str) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.yaml").write_text("version: 1\nrobots:\n  - {id: r1, path: [[0, 0], [70, 0]]}\n")
    (tmp_path / "p.json").write_text("{}")  # never read: the range is checked first
    result = runner.invoke(app, [a.format(s="s.yaml", p="p.json") for a in argv] +
                           (["-o", "out"] if argv[0] == "bench" else []))
    assert result.exit_code == 2, result.output + result.stderr
    err = result.stderr.strip()
    assert err.startswith(f"pvtplan: error: {flag}") and " in [" in err or " in (" in err, err
    assert "\n" not in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json", "s.yaml"], "nothing written"


def test_python_warnings_become_one_plain_line_each(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np

    import pvtplan.coordinate

    real = pvtplan.coordinate.plan

    def noisy(*args: Any, **kwargs: Any) -> Any:
        with np.errstate(over="warn"):
            for _ in range(3):  # the same warning, three times, from one place and from another
                np.float64(1e308) * np.float64(10)
            np.exp(np.float64(1e5))
        warnings.warn("something odd\nsecond line", UserWarning, stacklevel=1)
        warnings.warn("for developers only", DeprecationWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(pvtplan.coordinate, "plan", noisy)
    (tmp_path / "s.yaml").write_text("version: 1\nrobots:\n  - {id: r1, path: [[0, 0], [70, 0]]}\n")
    result = runner.invoke(app, ["plan", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "p.json")])
    assert result.exit_code == 0, result.output + result.stderr
    assert result.stderr.splitlines() == [
        "pvtplan: warning: RuntimeWarning: overflow encountered in scalar multiply",
        "pvtplan: warning: RuntimeWarning: overflow encountered in exp",
        "pvtplan: warning: UserWarning: something odd",
    ]


def test_output_to_a_log_is_not_cut_at_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    from pvtplan.cli import base

    monkeypatch.delenv("COLUMNS", raising=False)
    out = base.console()
    assert out.width == base.LOG_WIDTH  # pytest's stdout is not a terminal
    monkeypatch.setenv("COLUMNS", "100")
    assert base.console().width == 100
