"""What :func:`pvtplan.simulate.simulate` reports: per zone, pair and fleet
frequencies with their Wilson intervals."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

from ..model import ConflictZone, Interval

FloatArray = NDArray[np.float64]

#: Confidence of every interval in the report.
CONFIDENCE = 0.95


def wilson(k: int | NDArray[np.int64], n: int, confidence: float = CONFIDENCE) -> tuple[Any, Any]:
    """Wilson score interval of a binomial proportion k/n (vectorised over k)."""
    z = float(ndtri(0.5 + 0.5 * confidence))
    kk = np.asarray(k, dtype=float)
    p = kk / n
    z2n = z * z / n
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * np.sqrt(p * (1.0 - p) / n + 0.25 * z2n / n) / (1.0 + z2n)
    lo = np.where(kk <= 0, 0.0, np.clip(centre - half, 0.0, 1.0))
    hi = np.where(kk >= n, 1.0, np.clip(centre + half, 0.0, 1.0))
    if np.ndim(lo) == 0:
        return float(lo), float(hi)
    return lo, hi


@dataclass(frozen=True)
class ZoneStats:
    """Monte Carlo statistics of one conflict zone.

    index: the zone's position in its pair's list.
    peak_freq: largest per-instant conflict frequency over the grid, at t_peak
        (the analytic peak instant when no conflict was seen).
    ci_lo, ci_hi: pointwise 95 % Wilson interval at t_peak.
    ci_lo_family: Wilson lower bound at t_peak at the Bonferroni level of the report.
    analytic_peak, analytic_t_peak: largest analytic P_a(t) P_b(t) and its instant.
    freq_at_analytic_peak, ci_at_analytic_peak: frequency at analytic_t_peak and its interval.
    p_any, p_any_ci: fraction of samples in conflict at some grid instant, and its interval.
    counts: per grid instant, the number of samples in conflict (not in to_dict
        unless asked).
    run_freq, run_ci: fraction of samples in conflict at some time during the
        run, instants and the time between them (the bridge correction), and
        its 95 % interval: the simulated whole-run frequency.
    run_bound: the zone's whole-run bound, by pvtplan.verify (docs/model.md 7).
    """

    a: str
    b: str
    index: int
    zone: ConflictZone
    peak_freq: float
    ci_lo: float
    ci_hi: float
    ci_lo_family: float
    t_peak: float
    analytic_peak: float
    analytic_t_peak: float
    freq_at_analytic_peak: float
    ci_at_analytic_peak: Interval
    p_any: float
    p_any_ci: Interval
    counts: NDArray[np.int64] = field(repr=False, compare=False)
    run_freq: float = 0.0
    run_ci: Interval = (0.0, 0.0)
    run_bound: float = 0.0

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "index": self.index,
            "zone_a": list(self.zone.zone_a),
            "zone_b": list(self.zone.zone_b),
            "peak_freq": self.peak_freq,
            "ci_lo": self.ci_lo,
            "ci_hi": self.ci_hi,
            "ci_lo_family": self.ci_lo_family,
            "t_peak": self.t_peak,
            "analytic_peak": self.analytic_peak,
            "analytic_t_peak": self.analytic_t_peak,
            "freq_at_analytic_peak": self.freq_at_analytic_peak,
            "ci_at_analytic_peak": list(self.ci_at_analytic_peak),
            "p_any": self.p_any,
            "p_any_ci": list(self.p_any_ci),
            "run_freq": self.run_freq,
            "run_ci": list(self.run_ci),
            "run_bound": self.run_bound,
        }
        if curves:
            out["counts"] = self.counts.tolist()
        return out


@dataclass(frozen=True)
class PairStats:
    """Monte Carlo statistics of one pair: the maximum over its zones.

    peak_freq, ci_lo, ci_hi, ci_lo_family, t_peak: those of the zone with the
        largest per-instant frequency.
    analytic_peak, analytic_t_peak: the largest analytic peak over the zones.
    p_eps: the bound the plan was meant to keep.
    p_any, p_any_ci: fraction of samples with a conflict at some zone and instant.
    exceeds: ci_lo_family > p_eps (this pair makes the report a violation).
    zones: per-zone statistics.
    run_freq, run_ci: fraction of samples with a conflict at some zone at some
        time during the run (bridge-corrected), and its 95 % interval.
    run_bound: the pair's whole-run bound, by pvtplan.verify (the sum over its zones).
    """

    a: str
    b: str
    peak_freq: float
    ci_lo: float
    ci_hi: float
    ci_lo_family: float
    t_peak: float
    analytic_peak: float
    analytic_t_peak: float
    p_eps: float
    p_any: float
    p_any_ci: Interval
    exceeds: bool
    zones: tuple[ZoneStats, ...]
    run_freq: float = 0.0
    run_ci: Interval = (0.0, 0.0)
    run_bound: float = 0.0

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "peak_freq": self.peak_freq,
            "ci_lo": self.ci_lo,
            "ci_hi": self.ci_hi,
            "ci_lo_family": self.ci_lo_family,
            "t_peak": self.t_peak,
            "analytic_peak": self.analytic_peak,
            "analytic_t_peak": self.analytic_t_peak,
            "p_eps": self.p_eps,
            "p_any": self.p_any,
            "p_any_ci": list(self.p_any_ci),
            "exceeds": self.exceeds,
            "run_freq": self.run_freq,
            "run_ci": list(self.run_ci),
            "run_bound": self.run_bound,
            "zones": [z.to_dict(curves) for z in self.zones],
        }


@dataclass(frozen=True)
class SimulationReport:
    """What :func:`simulate` found.

    pairs: one row per pair that has at least one zone, in the zones' order.
    fleet_p_any, fleet_p_any_ci: fraction of samples in which some pair
        conflicts at some grid instant, and its 95 % interval.
    violation: in per-instant mode, some pair's per-instant frequency exceeds
        p_eps with 95 % family-wise confidence (see the module docstring); in
        whole-run mode always False (the pairs are held to p_fleet: run_exceeds).
    samples, dt: sample count and regular grid step, s.
    window: (first, last) instant tested at some zone, s (the plan's span when none is).
    tests: m, the number of (zone, instant) cells tested (Bonferroni divisor).
    p_eps: the scenario's bound.
    times: the grid instants (not in to_dict unless asked).
    fleet_run_freq, fleet_run_ci: fraction of samples in which some pair
        conflicts at some time during the run (bridge-corrected: between the
        instants too), and its 95 % interval: the simulated whole-run frequency.
    fleet_run_bound: the fleet's whole-run bound (the sum over pairs, capped
        at 1), by pvtplan.verify; p_fleet: the scenario's budget in whole-run
        mode (None otherwise).
    """

    pairs: tuple[PairStats, ...]
    fleet_p_any: float
    fleet_p_any_ci: Interval
    violation: bool
    samples: int
    dt: float
    window: Interval
    tests: int
    p_eps: float
    confidence: float = CONFIDENCE
    analytic_source: str = "pvtplan.verify.analytic_pair_peak (event-based bounded search)"
    times: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    fleet_run_freq: float = 0.0
    fleet_run_ci: Interval = (0.0, 0.0)
    fleet_run_bound: float = 0.0
    p_fleet: float | None = None

    @property
    def run_exceeds(self) -> bool:
        """In whole-run mode: the simulated whole-run frequency is above
        p_fleet with 95 % confidence (its interval's lower end above it)."""
        return self.p_fleet is not None and self.fleet_run_ci[0] > self.p_fleet

    def __repr__(self) -> str:
        peak = f", peak_freq={max(p.peak_freq for p in self.pairs):.4g}" if self.pairs else ""
        return (
            f"SimulationReport(samples={self.samples}, pairs={len(self.pairs)}, violation={self.violation}, "
            f"fleet_p_any={self.fleet_p_any:.4g}{peak}, p_eps={self.p_eps:g})"
        )

    def pair(self, a: str, b: str) -> PairStats:
        for row in self.pairs:
            if {row.a, row.b} == {a, b}:
                return row
        raise KeyError((a, b))

    def to_dict(self, curves: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "samples": self.samples,
            "dt": self.dt,
            "window": list(self.window),
            "grid_size": int(self.times.size),
            "tests": self.tests,
            "confidence": self.confidence,
            "p_eps": self.p_eps,
            "analytic_source": self.analytic_source,
            "violation": self.violation,
            "fleet_p_any": self.fleet_p_any,
            "fleet_p_any_ci": list(self.fleet_p_any_ci),
            "fleet_run_freq": self.fleet_run_freq,
            "fleet_run_ci": list(self.fleet_run_ci),
            "fleet_run_bound": self.fleet_run_bound,
            "p_fleet": self.p_fleet,
            "pairs": [p.to_dict(curves) for p in self.pairs],
        }
        if curves:
            out["times"] = self.times.tolist()
        return out
