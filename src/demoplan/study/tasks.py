"""Tasks beyond one action: a scripted person teaches several actions by demonstration, then
asks for a goal the planner reaches by composing all of them.

A task is a scene, the demonstrations the person gives (each a teleoperated move in the cell,
from an arrangement of the blocks), and a goal in sentences. The person teaches with the
`conservative` policy, every role generalised; when a run fails, or a plan breaks a rule of
the task they know (the Tower of Hanoi's: never a disc on a smaller one) and they refuse that
step, they accept the first suggestion (at most `MAX_FIXES` times). What the robot does comes
from the world: in the cell, the camera and the physics.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

from demoplan.errors import LearningError, ModelError
from demoplan.execution.result import Outcome
from demoplan.induction import Policy
from demoplan.planning.base import Step
from demoplan.scene import Block, Scene, Zone, load_scene
from demoplan.scene.model import Shape, colour_of
from demoplan.workbench import EventKind, Workbench
from demoplan.world.task import Task

#: Suggestions the scripted person accepts before giving up on a task.
MAX_FIXES = 2
ROLES = ("obj", "from", "to")


@dataclass(frozen=True)
class Lesson:
    """One demonstration: with the blocks arranged so (block → zone or block it stands on),
    the person moves `block` onto `target` to teach `action`."""

    action: str
    block: str
    target: str
    arrangement: Mapping[str, str]
    seed: int = 0


@dataclass(frozen=True)
class CellTask:
    name: str
    title: str
    #: The cell the person teaches in, with the blocks where the task starts.
    scene: Scene
    lessons: tuple[Lesson, ...]
    goal: str
    #: What the person allows to stand on what, when they know a rule the physics does not
    #: enforce (block, the block under it): a plan step breaking it is refused.
    allows: Callable[[Block, Block], bool] | None = None


class TaskOutcome(Enum):
    REACHED = "goal reached (as perceived)"
    NO_PLAN = "no plan, and no suggestion left to try"
    NOT_REACHED = "goal not reached"


@dataclass
class TaskRecord:
    task: CellTask
    outcome: TaskOutcome | None = None
    demonstrations: int = 0
    #: The suggestions accepted, as the person read them.
    accepted: list[str] = field(default_factory=list)
    #: Plan steps the person refused, as they read them.
    refused: list[str] = field(default_factory=list)
    plan: list[str] = field(default_factory=list)
    detail: str = ""


def arranged(scene: Scene, arrangement: Mapping[str, str]) -> Scene:
    """The scene's blocks placed as `arrangement` says (block → the zone or block under it),
    the blocks it does not name left out; blocks are placed in an order that puts every block
    after the one it stands on."""
    zones = {z.name for z in scene.zones}
    known = {b.name: b for b in scene.blocks}
    for name, under in arrangement.items():
        if under not in zones and under not in arrangement:
            raise ModelError(f"cannot put {name} on {under}: it is no zone and no block placed")
    placed: list[Block] = []
    pending = dict(arrangement)
    while pending:
        done = {b.name for b in placed}
        ready = [b for b, under in pending.items() if under in zones or under in done]
        if not ready:
            raise ModelError(f"the arrangement {dict(arrangement)} stacks blocks in a loop")
        for name in sorted(ready):
            under = pending.pop(name)
            placed.append((known.get(name) or Block(colour_of(name))).set_on(under, zones))
    return replace(scene, blocks=tuple(placed))


class TaskStudy:
    """A scripted person doing one task on a workbench."""

    def __init__(self, bench: Workbench, task: CellTask) -> None:
        self.bench = bench
        self.task = task

    def teach(self, record: TaskRecord) -> None:
        bench = self.bench
        for lesson in self.task.lessons:
            bench.load_scene(arranged(self.task.scene, lesson.arrangement))
            existing = bench.find(lesson.action)
            view = bench.demonstrate(
                lesson.action, lesson.block, lesson.target, seed=lesson.seed,
                generalise=() if existing else ROLES,
                policy=None if existing else Policy.CONSERVATIVE,
            )  # fmt: skip
            record.demonstrations += 1
            demo = bench.action(view.name).action.demonstrations[-1]
            if demo.role_map["obj"] != lesson.block or demo.role_map["to"] != lesson.target:
                raise LearningError(
                    f"the demonstration was read as {demo.label()}, not as putting "
                    f"{lesson.block} on {lesson.target}"
                )
            if bench.library is not None:
                bench.save(view.name)

    def ask(self, record: TaskRecord) -> TaskRecord:
        """Set the cell out as the task starts, ask for the goal, and run the plan; accept a
        suggestion and try again when it is refused or fails."""
        bench = self.bench
        for _ in range(MAX_FIXES + 1):
            bench.load_scene(self.task.scene)
            bench.set_goal(self.task.goal)
            result = bench.plan()
            if not result.solved:
                bench.why_no_plan()
                if not self._accept_one(record):
                    record.outcome = TaskOutcome.NO_PLAN
                    return record
                continue
            assert result.plan is not None and bench.last_task is not None
            record.plan = [bench.step_sentence(bench.last_task, s) for s in result.plan.steps]
            broken = self._breaking_rule(bench.last_task, result.plan.steps)
            if broken is not None:
                bench.refuse(broken)
                record.refused.append(record.plan[broken - 1])
                if not self._accept_one(record):
                    record.detail = f"step {broken} breaks the task's rule, and no fix is left"
                    break
                continue
            execution = bench.execute()
            if execution.outcome is Outcome.SUCCESS:
                record.outcome = TaskOutcome.REACHED
                return record
            record.detail = execution.outcome.value
            if not self._accept_one(record):
                break
        record.outcome = TaskOutcome.NOT_REACHED
        return record

    def run(self) -> TaskRecord:
        record = TaskRecord(self.task)
        self.bench.emit(EventKind.SECTION, f"Task: {self.task.title}", number=1)
        self.teach(record)
        return self.ask(record)

    def _breaking_rule(self, task: Task, steps: Sequence[Step]) -> int | None:
        """The first step (from 1) that puts a block where the person's rule forbids."""
        if self.task.allows is None:
            return None
        blocks = {b.name: b for b in self.task.scene.blocks}
        for index, step in enumerate(steps, 1):
            for atom in task.ground_action(*step).add:
                if atom.predicate != "on":
                    continue
                block, under = blocks.get(atom.args[0]), blocks.get(atom.args[1])
                if block is not None and under is not None and not self.task.allows(block, under):
                    return index
        return None

    def _accept_one(self, record: TaskRecord) -> bool:
        fixes = self.bench.fixes
        if not fixes or len(record.accepted) >= MAX_FIXES:
            return False
        record.accepted.append(fixes[0].text)
        self.bench.accept(fixes[0])  # saved, when there is a library
        return True


# -- the tasks --------------------------------------------------------------------------------

RED, BLUE, GREEN, YELLOW = "red_block", "blue_block", "green_block", "yellow_block"


def _four_zones() -> Scene:
    """The paper's cell with a fourth zone B beside A (zones A, B, D, M)."""
    paper = load_scene()
    return replace(paper, zones=(*paper.zones, Zone("B", 0.62, -0.35)))


#: The discs of the Tower of Hanoi, largest first, and the house's parts.
BIG, MIDDLE, SMALL = "blue_disc", "green_disc", "red_disc"
SLAB, CUBE, ROOF = "yellow_slab", "red_block", "blue_roof"


def _hanoi() -> CellTask:
    """Three discs on zone A, largest at the bottom, to move to zone M; zone D is free.

    The lessons put a disc of another size each time, so the learner takes the size not to
    matter, and nothing in them says a disc may not go on a smaller one: the person refuses
    the first plan's step that does it, and accepts the condition proposed."""
    paper = load_scene()
    discs = {
        BIG: Block("blue", "A", size=0.07, shape=Shape.DISC),
        MIDDLE: Block("green", "D", size=0.055, shape=Shape.DISC),
        SMALL: Block("red", "M", size=0.04, shape=Shape.DISC),
    }
    cell = replace(paper, blocks=tuple(discs.values()))
    # Each lesson puts a smaller disc on a larger one, or on a zone, as the rule says.
    lessons = (
        Lesson("stack", SMALL, MIDDLE, {MIDDLE: "A", SMALL: "D"}),
        Lesson("stack", MIDDLE, BIG, {BIG: "A", MIDDLE: "M"}, seed=1),
        Lesson("unstack", SMALL, "M", {MIDDLE: "A", SMALL: MIDDLE}, seed=2),
        Lesson("unstack", MIDDLE, "D", {BIG: "A", MIDDLE: BIG}, seed=3),
        Lesson("moveObject", BIG, "D", {BIG: "A"}),
        Lesson("moveObject", SMALL, "A", {SMALL: "M"}, seed=1),
    )
    return CellTask(
        "hanoi",
        "the Tower of Hanoi: three discs from zone A to zone M, never a disc on a smaller one",
        arranged(cell, {BIG: "A", MIDDLE: BIG, SMALL: MIDDLE}),
        lessons,
        "the blue disc is on zone M and the green disc is on the blue disc and the red disc is "
        "on the green disc",
        allows=lambda block, under: block.smaller_than(under),
    )


def _house() -> CellTask:
    """A slab, a cube and a roof, one on each zone; the house is the slab on zone A, the cube
    on the slab and the roof on the cube. No zone is free at the start."""
    paper = load_scene()
    parts = {
        SLAB: Block("yellow", "A", size=0.075, shape=Shape.SLAB),
        CUBE: Block("red", "D", size=0.045),
        ROOF: Block("blue", "M", size=0.055, shape=Shape.ROOF),
    }
    cell = replace(paper, blocks=tuple(parts.values()))
    # The lessons put a part on another part of another shape each time, so no shape is kept
    # as a condition; none of them puts anything on the roof, but nothing says it cannot be.
    lessons = (
        Lesson("stack", CUBE, SLAB, {SLAB: "A", CUBE: "D"}),
        Lesson("stack", ROOF, CUBE, {CUBE: "A", ROOF: "M"}, seed=1),
        Lesson("unstack", CUBE, "M", {SLAB: "A", CUBE: SLAB}, seed=2),
        Lesson("unstack", ROOF, "D", {CUBE: "A", ROOF: CUBE}, seed=3),
        Lesson("moveObject", SLAB, "D", {SLAB: "A"}),
        Lesson("moveObject", ROOF, "A", {ROOF: "M"}, seed=1),
    )
    return CellTask(
        "house",
        "the house: the slab on zone A, the cube on the slab, the roof on the cube",
        arranged(cell, {CUBE: "A", ROOF: "M", SLAB: "D"}),
        lessons,
        "the yellow slab is on zone A and the red block is on the yellow slab and the blue roof "
        "is on the red block",
    )


def _tasks() -> dict[str, CellTask]:
    four = _four_zones()
    stack = (
        Lesson("stack", RED, BLUE, {RED: "D", BLUE: "A"}),
        Lesson("stack", BLUE, GREEN, {BLUE: "D", GREEN: "A"}, seed=1),
    )
    unstack = (
        Lesson("unstack", RED, "M", {BLUE: "A", RED: BLUE}, seed=2),
        Lesson("unstack", GREEN, "D", {YELLOW: "A", GREEN: YELLOW}, seed=3),
    )
    move = (
        Lesson("moveObject", RED, "A", {RED: "D"}),
        Lesson("moveObject", BLUE, "D", {BLUE: "M"}, seed=1),
    )
    return {
        "tower": CellTask(
            "tower",
            "a tower of four blocks, red on blue on green on yellow",
            arranged(four, {RED: "D", BLUE: "A", GREEN: "M", YELLOW: "B"}),
            stack + unstack,
            "the red block is on the blue block and the blue block is on the green block and "
            "the green block is on the yellow block",
        ),
        "sort": CellTask(
            "sort",
            "sorting four blocks onto their zones: red to A, blue to B, green to D, yellow to M",
            arranged(
                replace(four, zones=(*four.zones, Zone("E", 0.50, -0.55))),
                {RED: "M", BLUE: RED, GREEN: "A", YELLOW: "B"},
            ),
            move + unstack,
            "the red block is on zone A and the blue block is on zone B and the green block is "
            "on zone D and the yellow block is on zone M",
        ),
        "swap": CellTask(
            "swap",
            "the paper's swap: blue on A, red on D, a free zone M; swap the two blocks",
            arranged(load_scene(), {BLUE: "A", RED: "D"}),
            move,
            "the red block is on zone A and the blue block is on zone D",
        ),
        "hanoi": _hanoi(),
        "house": _house(),
    }


TASKS = _tasks()
