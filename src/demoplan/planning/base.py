"""What every planner returns, and the interface a planner implements."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Protocol, Self


class Outcome(Enum):
    SOLVED = "solved"
    #: The planner proved, or its complete search concluded, that no plan exists.
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"


Step = tuple[str, tuple[str, ...]]


@dataclass(frozen=True)
class Plan:
    steps: tuple[Step, ...]

    def __len__(self) -> int:
        return len(self.steps)

    def ipc(self) -> str:
        """One `(action arg ...)` per line, as IPC plan files have them."""
        return "".join(f"({' '.join((name, *args))})\n" for name, args in self.steps)


@dataclass(frozen=True)
class RawPlan:
    """A planner's answer before validation; names may be in the planner's case."""

    outcome: Outcome
    steps: tuple[Step, ...] = ()
    log: str = ""


@dataclass(frozen=True)
class PlanResult:
    outcome: Outcome
    plan: Plan | None
    planner: str
    seconds: float
    #: Whether the plan was replayed step by step on the model and reached the goal.
    validated: bool
    optimal: bool
    log: str = ""

    @property
    def solved(self) -> bool:
        return self.outcome is Outcome.SOLVED and self.plan is not None


class Planner(Protocol):
    """Solves a PDDL task given as text. Implementations may keep a process warm between calls;
    `close` (or leaving a `with` block) ends it, and so does collecting the planner or exiting.
    No process a planner starts outlives the one that made the planner, nor its timeout."""

    name: str

    def solve(
        self, domain_pddl: str, problem_pddl: str, *, optimal: bool, timeout: float | None
    ) -> RawPlan: ...

    def close(self) -> None: ...

    def __enter__(self) -> Self: ...

    def __exit__(self, *exc_info: object) -> None: ...
