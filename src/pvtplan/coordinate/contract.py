"""The Domain contract: everything a coordinator may ask about the robots.

The coordinators (:mod:`.cbs`, :mod:`.prioritized`, :mod:`.independent`) are
generic, in the manner of libMultiRobotPlanning's ``Environment`` (Hönig et
al., https://github.com/whoenig/libMultiRobotPlanning): they never look inside
a constraint, a trajectory or a conflict, and they know nothing of Gaussians,
boxes or paths. :class:`Domain` lists what they call; :class:`Conflict` is what
they are told about a conflict. :class:`pvtplan.coordinate.domain.RiskDomain`
is pvtplan's implementation; ``tests/test_toy_domain.py`` has a grid world.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable, Mapping, Protocol, Sequence, TypeVar

#: A constraint: anything hashable (a path-time box, a (cell, time) pair, ...).
C = TypeVar("C", bound=Hashable)
#: A trajectory: any value the domain plans and checks (never mutated).
T = TypeVar("T")


@dataclass(frozen=True)
class Conflict:
    """Robots ``a`` and ``b`` are in conflict at time ``t``.

    ``peak`` measures how bad it is (for pvtplan the largest per-instant
    conflict probability; 1.0 for a collision). ``where`` is opaque to the
    search: the domain that found the conflict knows its type (a
    :class:`pvtplan.ConflictZone`, a grid cell, ...).
    """

    a: str
    b: str
    t: float
    peak: float
    where: object = None


@dataclass
class Counters:
    """Work done by a domain, reported in plan stats (the domain counts, the search reads)."""

    low_level_calls: int = 0
    low_level_time_s: float = 0.0
    conflict_checks: int = 0
    conflict_time_s: float = 0.0
    constraint_time_s: float = 0.0


class Domain(Protocol[C, T]):
    """What a coordinator needs to know about the robots.

    Generic in the constraint type ``C`` and the trajectory type ``T``.

    Members:

    ``ids``
        Robot ids, in the domain's order (ties in conflicts and default
        priorities follow it).
    ``pairs``
        The pairs ``(a, b)`` (a before b in ``ids``) that can ever conflict;
        any other pair never does, whatever their trajectories.
    ``counters``
        A :class:`Counters` the domain updates as it works; the coordinators
        only read it (into the result's stats).
    ``plan_single(rid, constraints) -> T``
        The best trajectory of robot ``rid`` obeying ``constraints`` (and
        whatever the domain knows of its own: known obstacles, bounds,
        horizon). Raises :class:`pvtplan.Infeasible` (with a reason) when
        none exists; raises nothing else for valid ids.
    ``conflicts(solution) -> list[Conflict]``
        Every conflict between robots of ``solution`` (a mapping that may hold
        only some of the robots; pairs with a missing robot are skipped),
        earliest first, ties in the order of ``pairs``. Empty means the
        solution is acceptable.
    ``conflicts_of(rid, solution) -> list[Conflict]``
        The conflicts of ``conflicts(solution)`` that involve ``rid``, in the
        same order, found by looking at ``rid``'s pairs only: the searches
        re-check only the robots they re-planned and keep the rest
        (:func:`~.search.merge_conflicts`). A domain without it still works:
        :func:`~.search.conflicts_of` then filters ``conflicts``.
    ``constraint(rid, other, other_traj) -> tuple[C, ...]``
        What ``other`` moving along ``other_traj`` forbids to ``rid``: the
        constraints that, added to ``rid``'s, make ``rid``'s re-planned
        trajectory free of conflict with ``other_traj``. Empty when the two
        never interact.
    ``cuts(rid, constraints, traj) -> bool``
        Whether ``traj`` (a trajectory of ``rid``) violates any of
        ``constraints``, i.e. whether re-planning ``rid`` with them could
        change it.
    ``cost(solution) -> tuple[float, float]``
        The cost of a complete solution, compared lexicographically: the
        first term is the one the search bounds (makespan for pvtplan), the
        second a tie-break (sum of arrival times).
    ``any_order`` (optional, default False)
        True when prioritized planning succeeds in every order for robots
        that can each be planned alone (pvtplan: robots that wait at stations
        and leave at their goals, without a horizon): ``auto`` then takes it
        for a large fleet's first plan.

    What the search assumes of a domain:

    - determinism: ``plan_single`` is a function of ``(rid, set of
      constraints)``: the same inputs give a trajectory of the same cost,
      whatever the order of the constraints or the calls made before; results
      are reproducible run to run;
    - monotonicity: more constraints never make ``plan_single`` cheaper, and
      never make an infeasible robot feasible (best-first search relies on it
      to stop at the first conflict-free node);
    - consistency of ``cuts`` with ``plan_single``: the trajectory returned
      for ``constraints`` is not cut by them; and if ``cuts(rid, new, traj)``
      is False, ``traj`` is still a best trajectory under the old constraints
      plus ``new`` (so a child that adds only ``new`` is not generated);
    - ``constraint(rid, other, ...)`` forbids at least the conflicts that
      ``conflicts`` reports between the two (for a conservative model it may
      forbid more); when it cannot (pvtplan's ``paper`` cover is not a true
      cover) the conflict is left unresolved and reported as residual;
    - constraints are hashable values and trajectories immutable: the search
      shares both between its nodes and uses constraints as set members.

    What the search promises the domain: along one branch the constraints of a
    robot only grow (a child passes its parent's tuple with new ones
    appended), and it never mutates what it was given, so a domain may cache
    by identity.
    """

    @property
    def ids(self) -> tuple[str, ...]: ...

    @property
    def pairs(self) -> tuple[tuple[str, str], ...]: ...

    @property
    def counters(self) -> Counters: ...

    def plan_single(self, rid: str, constraints: Sequence[C]) -> T: ...

    def conflicts(self, solution: Mapping[str, T]) -> list[Conflict]: ...

    # conflicts_of(rid, solution) is optional (see above): not a member, so a
    # domain without it is still a Domain; search.conflicts_of finds it

    def constraint(self, rid: str, other: str, other_traj: T) -> tuple[C, ...]: ...

    def cuts(self, rid: str, constraints: Sequence[C], traj: T) -> bool: ...

    def cost(self, solution: Mapping[str, T]) -> tuple[float, float]: ...
