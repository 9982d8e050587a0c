"""The symbolic world: the work cell's true dynamics as a model, without physics or camera.

What a step really does is decided here, not by the learned action: the robot picks the block
up from the top of its stack and sets it down on whatever stands on the target — a block put on
an occupied zone lands on the block already there, as it does in the physics, and one put on a
roof does not stay there. The state is seen
completely. `demoplan scenarios` runs the paper's protocol in this world; its outcomes come from
this model, which its output says.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from demoplan.errors import ModelError
from demoplan.execution.result import Performed, StepFailure
from demoplan.execution.world import FrameListener, Taught, move_of
from demoplan.induction.demonstration import Demonstration
from demoplan.planning.base import Step
from demoplan.scene.model import Block, Scene
from demoplan.scene.state import scene_objects, scene_state
from demoplan.world.percept import Percept
from demoplan.world.task import Task

if TYPE_CHECKING:
    from demoplan.skills.keyframes import MoveSkill


class SymbolicWorld:
    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.skills: dict[str, MoveSkill] = {}
        self.on_frame: FrameListener | None = None

    @property
    def time(self) -> float:
        return 0.0

    def arrange(self, scene: Scene) -> None:
        self.scene = scene

    def observe(self) -> Percept:
        return Percept(scene_state(self.scene))

    def perform(self, step: Step, task: Task) -> Performed:
        move = move_of(task, step)
        if move is None:
            return Performed(
                StepFailure.NO_SKILL, f"({step[0]}) does not say where it puts a block"
            )
        return self._move(move.block, move.target)

    def demonstrate(self, block: str, target: str, seed: int = 0) -> Taught:
        before = self.scene
        source = _support(before.block(block))
        done = self._move(block, target)
        if done.failure is not None:
            raise ModelError(f"cannot demonstrate that: {done.detail}")
        landed = _support(self.scene.block(block))
        return Taught(
            Demonstration(
                "moveObject",
                (("obj", block), ("from", source), ("to", landed)),
                scene_objects(before),
                scene_state(before),
                scene_state(self.scene),
                manipulated="obj",
                source="a demonstration in the symbolic world",
            )
        )

    def place_by_hand(self, block: str, target: str) -> None:
        done = self._move(block, target)
        if done.failure is not None:
            raise ModelError(done.detail)

    def close(self) -> None:
        pass

    def _move(self, name: str, target: str) -> Performed:
        scene = self.scene
        block = scene.block(name)
        if any(b.on == name for b in scene.blocks):
            above = next(b.name for b in scene.blocks if b.on == name)
            return Performed(StepFailure.GRASP, f"{above} stands on {name}")
        others = [b for b in scene.blocks if b.name != name]
        rest = scene.with_blocks(*others)
        zones = {z.name for z in scene.zones}
        if target in zones:
            top = _top_of(rest, [b for b in others if b.zone == target])
        else:
            rest.block(target)  # refuses an unknown block
            top = _top_of(rest, [rest.block(target)])
        if top is not None and not rest.block(top).shape.carries:
            # Nothing stays on a roof's ridge: in the cell it slides off beside the roof. A
            # scene has no place for a block beside another on a zone, so here it is back where
            # it was picked up from; either way, it is not on the roof.
            return Performed()
        moved = block.set_on(target if top is None else top, zones)
        self.scene = scene.with_blocks(*others, moved)
        return Performed()


def _support(block: Block) -> str:
    support = block.on if block.on is not None else block.zone
    assert support is not None
    return support


def _top_of(scene: Scene, base: list[Block]) -> str | None:
    """The topmost block of the stack standing on `base` (none when `base` is empty)."""
    if not base:
        return None
    top = base[0]
    while True:
        above = next((b for b in scene.blocks if b.on == top.name), None)
        if above is None:
            return top.name
        top = above
