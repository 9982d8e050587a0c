"""One exception family for the whole project.

Every error a user can cause derives from `DemoplanError`; its message says what went wrong and
what to do. The CLI turns these into one line and exit code 2. Anything else is a bug.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


class DemoplanError(Exception):
    """Base of every error caused by input, configuration or the environment."""


class InputError(DemoplanError):
    """A file the user gave is malformed: names the file, the line and what was expected."""

    def __init__(self, path: str | Path, line: int | None, message: str) -> None:
        self.path = str(path)
        self.line = line
        self.detail = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class UnknownNameError(DemoplanError):
    """A name (object, predicate, type, action, role) that is not defined where it was looked up."""

    def __init__(self, kind: str, name: str, known: Iterable[str], where: str = "") -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(sorted(set(known)))
        listing = ", ".join(self.known) if self.known else "none"
        place = f" in {where}" if where else ""
        super().__init__(f"unknown {kind} '{name}'{place}; known: {listing}")


class ModelError(DemoplanError):
    """A vocabulary, operator or task is inconsistent (wrong arity, type mismatch, ...)."""


class LearningError(DemoplanError):
    """Demonstrations that cannot be turned into an operator as asked."""


class RobotError(DemoplanError):
    """The robot (or its camera) could not do what was asked: not the input's fault, nor the
    model's. The command line exits with its own code for these."""


class PlanningError(DemoplanError):
    """The planner could not be run, or returned something that is not a valid plan."""


class PlannerTimeout(PlanningError):
    """The planner did not finish within the time it was given."""
