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
    #: The camera gave no usable image, twice in a row.
    CAMERA_FAILED = "camera failed"
    STOPPED = "stopped"


class StepFailure(Enum):
    """Why the robot could not do its part of a step (the model is not to blame)."""

    NO_SKILL = "no taught motion"
    GRASP = "grasp failed"
    GRASP_LOST = "grasp lost"
    COLLISION = "collision"
    UNREACHABLE = "unreachable"
    NOT_SEEN = "object not seen"


class Noticed(Enum):
    """What the monitor noticed during a run, each told apart from the others: only a wrong
    model is answered with suggested edits."""

    SCENE_CHANGED = "the scene changed"
    SIDE_EFFECT = "a change the model does not predict"
    UNKNOWN_OBJECT = "an object the scene does not list"
    CAMERA_GLITCH = "an unusable image, read again"
    CAMERA_FAILED = "the camera image is unusable"
    GRASP_FAILED = "the grasp failed"
    GRASP_LOST = "the grasp was lost"
    MOTION_FAILED = "the arm could not do it"
    CANNOT_SEE = "something the step needs is not seen"
    MODEL_WRONG = "the model is wrong"


@dataclass(frozen=True)
class Notice:
    kind: Noticed
    text: str
    #: How many steps had been performed when it was noticed.
    steps_done: int = 0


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
    notices: list[Notice] = field(default_factory=list)

    @property
    def messages(self) -> list[str]:
        return [n.text for n in self.notices]

    def noticed(self, kind: Noticed) -> bool:
        return any(n.kind is kind for n in self.notices)

    @property
    def failed_step(self) -> StepRecord | None:
        return self.steps[-1] if self.outcome is Outcome.STEP_FAILED and self.steps else None
