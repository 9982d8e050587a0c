"""The worlds plans are executed and actions are taught in: what the executor and the
workbench need from them.

Two worlds implement these: the simulated work cell (`execution.cell.CellWorld`: the arm, the
camera, a scripted person) and the symbolic world (`execution.symbolic.SymbolicWorld`: the
cell's true dynamics as a model, for fast protocol runs and tests)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from demoplan.execution.result import Performed
from demoplan.induction.demonstration import Demonstration
from demoplan.planning.base import Step
from demoplan.world.task import Task

if TYPE_CHECKING:
    import numpy as np

    from demoplan.scene.model import Scene
    from demoplan.skills.keyframes import MoveSkill
    from demoplan.world.percept import Percept

#: Receives a labelled picture of the scene (the cell's camera) at moments worth showing.
FrameListener = Callable[[str, "np.ndarray"], None]


class World(Protocol):
    """Where a plan is executed."""

    @property
    def time(self) -> float:
        """Simulated seconds so far (0 for a world without time)."""

    def observe(self) -> Percept:
        """Look at the scene now."""

    def perform(self, step: Step, task: Task) -> Performed:
        """Do one step of the plan (its preconditions were checked against what was seen)."""


@dataclass(frozen=True)
class Taught:
    """A demonstration as the world observed it, with its recorded motion (the `.npz` bytes)
    and the skill learned from it, when the world records motion."""

    demonstration: Demonstration
    recording: bytes | None = None
    skill: MoveSkill | None = None


class TeachingWorld(World, Protocol):
    """A world a person can also arrange, demonstrate in and reach into."""

    scene: Scene
    #: The taught motion of each action, by action name (the cell performs steps with them).
    skills: dict[str, MoveSkill]
    on_frame: FrameListener | None

    def arrange(self, scene: Scene) -> None:
        """Set the cell up as the scene says (the layout may change)."""

    def demonstrate(self, block: str, target: str, seed: int = 0) -> Taught:
        """A scripted person shows moving `block` onto `target` (a zone or a block)."""

    def place_by_hand(self, block: str, target: str) -> None:
        """A person puts a block on a zone or a block."""

    def close(self) -> None: ...


@runtime_checkable
class RecordingWorld(Protocol):
    """A world that records a person's teleoperation as a demonstration."""

    @property
    def recording(self) -> bool: ...

    def start_recording(self) -> None: ...

    def stop_recording(self) -> Taught: ...


@dataclass(frozen=True)
class Move:
    """What a step moves, and onto what (a zone, or a block when `onto_block`)."""

    block: str
    target: str
    onto_block: bool


def move_of(task: Task, step: Step) -> Move | None:
    """The move a step makes, read from its add effects: `at(b, z)` or `on(b, y)`."""
    ground = task.ground_action(*step)
    for atom in sorted(ground.add):
        if atom.predicate in ("at", "on") and len(atom.args) == 2:
            return Move(atom.args[0], atom.args[1], atom.predicate == "on")
    return None
