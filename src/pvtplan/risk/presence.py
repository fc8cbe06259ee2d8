"""What the risk model needs of a robot besides its plan and its sigma.

docs/model.md, sections 2 and 3: a robot exists before its start only if
``present`` (standing at p = 0, at rest, without drift) and after its arrival
only if it stays (``stay``: standing at p = L with the drift it had on arriving);
its drift is sigma * W(tau(t)) on its noise clock tau, the elapsed time
(``time``, frozen once it arrives) or the planned distance travelled
(``distance``). :class:`RobotModel` carries the three choices;
:data:`PAPER` is the paper's robot (absent, leave, time), the default of
every risk function, so that callers that pass only sigma get the paper's
experiments.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InvalidInput
from ..model import AT_GOAL, AT_START, NOISE_CLOCKS, AtGoal, AtStart, NoiseClock, Robot

__all__ = ["PAPER", "RobotModel"]


@dataclass(frozen=True)
class RobotModel:
    """Presence and noise clock of one robot (docs/model.md, sections 2-3).

    noise: ``time`` (tau = elapsed time since t_start, frozen at the arrival;
        sigma in m/sqrt(s)) or ``distance`` (tau = planned distance travelled,
        p(t); sigma in sqrt(m)).
    at_start: ``present`` (stands at p = 0 with no drift before t_start) or
        ``absent`` (does not exist before t_start).
    at_goal: ``stay`` (stands at p = L forever after arriving, its drift
        frozen) or ``leave`` (does not exist after arriving).
    """

    noise: NoiseClock
    at_start: AtStart
    at_goal: AtGoal

    def __post_init__(self) -> None:
        for name, allowed in (("noise", NOISE_CLOCKS), ("at_start", AT_START), ("at_goal", AT_GOAL)):
            if getattr(self, name) not in allowed:
                raise InvalidInput(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    @classmethod
    def of(cls, robot: Robot) -> RobotModel:
        """The model of a scenario's robot (its at_start, at_goal and noise fields)."""
        return cls(robot.noise, robot.at_start, robot.at_goal)

    @property
    def present(self) -> bool:
        return self.at_start == "present"

    @property
    def stays(self) -> bool:
        return self.at_goal == "stay"


#: The paper's robot: it appears at its start, drives off at its goal, and its
#: drift grows with the elapsed time (what ``pvtplan scenario grid`` writes).
PAPER = RobotModel(noise="time", at_start="absent", at_goal="leave")
