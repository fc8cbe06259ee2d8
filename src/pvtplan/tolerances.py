"""Numerical tolerances shared by the planner, the risk model and the checks.

One place for every "how close counts as touching" number, so that the
planner, :mod:`pvtplan.risk`, :mod:`pvtplan.verify` and :mod:`pvtplan.simulate`
agree on where a robot is. Units are in each name's comment.
"""

from __future__ import annotations

#: m. A robot without noise counts as inside a zone (lo, hi) only when
#: lo + DET_TOL < p < hi - DET_TOL. Planners pass box corners exactly, and
#: round-off of 1e-15 m must not turn a touch into a conflict. Pair checks in
#: risk, verify and simulate all use it; covers keep the exact zone.
DET_TOL = 1e-6

#: Relative. A probability counts as above its bound p only when it exceeds
#: p * (1 + REL_TOL): covers are closed at their boundary, where the pair
#: probability equals the bound exactly.
REL_TOL = 1e-6

#: m and m/s. The single-robot planner allows a trajectory to touch a box up
#: to this (positions) and compares speeds with it.
POS_TOL = 1e-9

#: s. The single-robot planner drops phases shorter than this.
TIME_TOL = 1e-12

#: m. A constraint box "cuts" a trajectory (it would change if re-planned
#: with the box) only when the trajectory enters the box's interior by more
#: than this: the planner's own touching tolerance plus round-off of the
#: box's corners.
CUT_TOL = 1e-7

#: s. Two makespans (or arrival times) closer than this are equal.
COST_TOL = 1e-9
