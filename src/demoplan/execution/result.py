"""What executing a plan produced, step by step (plain values, no robot)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from demoplan.diagnosis import Diagnosis, Explanation
from demoplan.planning.base import Step
from demoplan.world.model import State


class Outcome(Enum):
    SUCCESS = "success"
    NO_PLAN = "no plan"
    STEP_FAILED = "step failed"
    GOAL_NOT_REACHED = "goal not reached"


@dataclass
class StepRecord:
    step: Step
    predicted: State
    observed: State
    seconds: float = 0.0
    simulated: float = 0.0
    #: Why the motion itself failed (grasp lost, collision, IK, perception), if it did.
    failure: str | None = None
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
    failure: str | None = None
    messages: list[str] = field(default_factory=list)
