"""Handing a plan to a fleet controller: fixed-rate samples and the dependency graph.

:func:`export_samples` samples every robot's planned motion at a fixed rate
in world coordinates: time (s), robot, arc length ``s`` (m), position ``x``,
``y`` (m), heading (rad, the path's direction there: at a vertex, the
segment leaving it), speed ``v`` (m/s) and acceleration ``a`` (m/s^2). A
robot has rows only while it is on the floor (docs/model.md section 2): an
``absent`` robot from its start, a ``leave`` robot until its arrival.
:func:`write_samples` writes them as CSV or JSON lines (by the suffix);
:func:`write_deps` writes the dependency graph (``pvtplan.deps/1``), so that
the controller can run the timetable with the order-preserving rule of
docs/execution.md.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from ..model import Plan, Scenario
from .deps import DependencyGraph, Track, plan_tracks
from .footprints import Paths

__all__ = ["SAMPLE_COLUMNS", "Samples", "export_samples", "write_deps", "write_samples"]

SAMPLE_COLUMNS = ("t", "robot", "s", "x", "y", "heading", "v", "a")

#: Hz: the highest export rate (a 1 kHz table of a minute-long plan is already 60,000 rows a robot).
MAX_RATE = 1000.0


@dataclass(frozen=True)
class Samples:
    """Fixed-rate samples: ``times`` (n,), and per robot (n,) arrays ``s``,
    ``x``, ``y``, ``heading``, ``v``, ``a`` and ``exists`` (robots in
    scenario order, robot j in column j)."""

    ids: tuple[str, ...]
    rate: float
    times: NDArray[np.float64]
    s: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    heading: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    exists: NDArray[np.bool_]

    def rows(self) -> list[tuple[float, str, float, float, float, float, float, float]]:
        """(t, robot, s, x, y, heading, v, a), by time then robot, for robots on the floor."""
        out = []
        for k, t in enumerate(self.times):
            for j, rid in enumerate(self.ids):
                if self.exists[k, j]:
                    out.append((float(t), rid, float(self.s[k, j]), float(self.x[k, j]), float(self.y[k, j]),
                                float(self.heading[k, j]), float(self.v[k, j]), float(self.a[k, j])))
        return out


def export_samples(scenario: Scenario, plan: Plan | Mapping[str, Track], rate: float) -> Samples:
    """Every robot's planned motion at ``rate`` Hz, from the earliest start to the makespan."""
    rate = float(rate)
    if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE):
        raise InvalidInput(f"rate must be in (0, {MAX_RATE:g}] Hz, got {rate:g}")
    tracks = plan_tracks(scenario, plan) if isinstance(plan, Plan) else dict(plan)
    ordered = [tracks[rid] for rid in scenario.ids]
    t0 = min(tr.traj.t_start for tr in ordered)
    t1 = max(tr.traj.arrival_time for tr in ordered)
    n = int(math.ceil((t1 - t0) * rate - 1e-9)) + 1
    # k / rate, not a running sum: no drift over long plans
    times = t0 + np.arange(n) / rate
    K = len(ordered)
    s = np.empty((n, K))
    v = np.empty((n, K))
    a = np.empty((n, K))
    exists = np.empty((n, K), dtype=bool)
    for j, tr in enumerate(ordered):
        p, vv, aa = tr.traj.at(times)
        s[:, j] = tr.offset + p
        v[:, j], a[:, j] = vv, aa
        after = times > tr.traj.arrival_time
        before = times < tr.traj.t_start
        a[after | before, j] = 0.0
        exists[:, j] = (times >= tr.exists_from) & ((times <= tr.traj.arrival_time) | (tr.robot.at_goal == "stay"))
    pts, u = Paths.of(scenario.robots).poses(s)
    return Samples(scenario.ids, rate, times, s, pts[..., 0], pts[..., 1], np.arctan2(u[..., 1], u[..., 0]),
                   v, a, exists)


def _csv_text(samples: Samples) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SAMPLE_COLUMNS)
    for t, rid, s, x, y, h, v, a in samples.rows():
        w.writerow([f"{t:.6f}", rid, f"{s:.6f}", f"{x:.6f}", f"{y:.6f}", f"{h:.6f}", f"{v:.6f}", f"{a:.6f}"])
    return buf.getvalue()


def _jsonl_text(samples: Samples) -> str:
    lines = [json.dumps(dict(zip(SAMPLE_COLUMNS, (round(t, 9), rid, s, x, y, h, v, a))))
             for t, rid, s, x, y, h, v, a in samples.rows()]
    return "\n".join(lines) + "\n"


def write_samples(samples: Samples, path: str | os.PathLike[str]) -> int:
    """Write the samples as CSV (``.csv``) or JSON lines (``.jsonl``), atomically;
    returns the number of rows."""
    from ..io import atomic_write_text

    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        text = _csv_text(samples)
    elif suffix == ".jsonl":
        text = _jsonl_text(samples)
    else:
        raise InvalidInput(f"{os.fspath(path)}: export files end in .csv or .jsonl, got {suffix or 'no suffix'!r}")
    atomic_write_text(path, text)
    return text.count("\n") - (1 if suffix == ".csv" else 0)


def write_deps(graph: DependencyGraph, path: str | os.PathLike[str], **extra: Any) -> None:
    """Write the dependency graph as ``pvtplan.deps/1`` JSON, atomically (``extra``
    fields, e.g. the scenario's name, go at the top level)."""
    from ..io import atomic_write_text

    data = {**graph.to_dict(), **extra}
    atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")
