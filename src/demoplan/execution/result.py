"""What executing a plan produced, step by step (plain values, no robot)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from demoplan.diagnosis import Diagnosis, Explanation
from demoplan.planning.base import Step
from demoplan.world.model import Atom, State


class Outcome(Enum):
    SUCCESS = "success"
    NO_PLAN = "no plan"
    #: A step did not do what the model predicted, and the robot did its part: the model is
    #: wrong (the diagnosis says how) — or, with `failure` set, the robot's motion failed.
    STEP_FAILED = "step failed"
    GOAL_NOT_REACHED = "goal not reached"
    #: The camera could not see what the next step depends on; the robot did not act on it.
    CANNOT_SEE = "cannot see"
    STOPPED = "stopped"


class StepFailure(Enum):
    """Why the robot could not do its part of a step (the model is not to blame)."""

    NO_SKILL = "no taught motion"
    GRASP = "grasp failed"
    COLLISION = "collision"
    UNREACHABLE = "unreachable"
    NOT_SEEN = "object not seen"


@dataclass(frozen=True)
class Performed:
    """What a world says about performing one step."""

    failure: StepFailure | None = None
    detail: str = ""


@dataclass
class StepRecord:
    step: Step
    #: The state perceived just before the step, what the model predicted after it, and what
    #: was perceived after it (known atoms; `unknown` lists those the camera could not decide).
    before: State
    predicted: State
    observed: State
    unknown: frozenset[Atom] = frozenset()
    seconds: float = 0.0
    simulated: float = 0.0
    failure: StepFailure | None = None
    note: str = ""

    @property
    def text(self) -> str:
        name, args = self.step
        return f"({' '.join((name, *args))})"


@dataclass
class Execution:
    outcome: Outcome
    steps: list[StepRecord] = field(default_factory=list)
    plans: list[list[Step]] = field(default_factory=list)
    replans: int = 0
    diagnosis: Diagnosis | None = None
    explanation: Explanation | None = None
    final_state: State = frozenset()
    failure: StepFailure | None = None
    #: Objects the camera could not see when the run stopped for that reason.
    unseen: tuple[str, ...] = ()
    messages: list[str] = field(default_factory=list)

    @property
    def failed_step(self) -> StepRecord | None:
        return self.steps[-1] if self.outcome is Outcome.STEP_FAILED and self.steps else None
