"""Tasks beyond one action, in the work cell: teach each task's actions once, then reach its goal
from randomised layouts.

    .venv/bin/python benchmarks/tasks.py [--layouts 50] [--seed 0] [--task NAME ...]

* Teaching: the task's scripted person (demoplan.study.tasks) gives its demonstrations in the
  task's own cell, teleoperated, and asks for the goal there, accepting suggestions if needed;
  demonstrations and accepted suggestions are counted (goal: ≤ 2 demonstrations and ≤ 1
  accepted suggestion per action).
* Layouts: the task's zones (same names) at random reachable places at least 14 cm apart; the
  blocks placed at random, on zones or on each other (stacks up to 3), for the tower and the
  sorting; for the swap the red and the blue block on two random zones, the goal swapping them;
  for the Tower of Hanoi and the house, the blocks on random zones stacked as the task's rule
  allows (a disc only on a larger one; nothing on the roof), the goal the task's own.
  Each layout is perceived with the camera, planned with every taught action, and executed with
  monitoring (replanning on change).
* A layout succeeds when the goal holds in the simulator and no step executed put a block where
  the task's rule forbids (a step `stack OBJ FROM TO`, in the roles the scripted person taught,
  puts OBJ on TO).
* Judged by this script: each block's support (a zone or a block) from the simulator's poses,
  the goal checked on those; the optimal plan length by a breadth-first search over supports
  (any clear block onto an empty zone or a clear block, within the task's rule), not by the
  planner graded.

Results go to docs/benchmarks.md, between `<!-- tasks:start -->` and `<!-- tasks:end -->`.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from demoplan.execution.cell import CellWorld
from demoplan.execution.result import Outcome
from demoplan.library import ActionLibrary
from demoplan.planning import Planner, make_planner, plan
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Scene, Zone
from demoplan.scene.model import REACHABLE_X, REACHABLE_Y, reachable
from demoplan.study.tasks import TASKS, CellTask, TaskRecord, TaskStudy, arranged
from demoplan.workbench import Workbench
from demoplan.world import cell_vocabulary

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import cpu, write_section

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- tasks:start -->", "<!-- tasks:end -->"
Supports = dict[str, str]  # block → the zone or block it stands on

#: Each task's goal as supports, written here (not parsed by the code graded).
GOALS: dict[str, Supports] = {
    "tower": {
        "red_block": "blue_block",
        "blue_block": "green_block",
        "green_block": "yellow_block",
    },
    "sort": {"red_block": "A", "blue_block": "B", "green_block": "D", "yellow_block": "M"},
    "hanoi": {"blue_disc": "M", "green_disc": "blue_disc", "red_disc": "green_disc"},
    "house": {"yellow_slab": "A", "red_block": "yellow_slab", "blue_roof": "red_block"},
}
#: What may stand on what, as this script knows the tasks: a disc only on a larger disc (the
#: Tower of Hanoi's rule), nothing on a roof (the physics: it slides off the ridge).
RULES = {
    "hanoi": lambda block, under: under.shape.value != "roof" and block.size < under.size,
    "house": lambda block, under: under.shape.value != "roof",
}


@dataclass
class TaskFigures:
    record: TaskRecord
    teach_wall: float
    outcomes: collections.Counter[str] = field(default_factory=collections.Counter)
    #: (plan executed, fewest steps with the taught actions, fewest with any move)
    lengths: list[tuple[int, int, int]] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)
    first_failures: list[str] = field(default_factory=list)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layouts", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--task", action="append", choices=sorted(TASKS), default=[])
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    figures: dict[str, TaskFigures] = {}
    planner = make_planner()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name in args.task or sorted(TASKS):
                figures[name] = run_task(TASKS[name], planner, Path(tmp) / name, rng, args.layouts)
    finally:
        planner.close()
    section = markdown(args, figures)
    write_section(args.output, section, START, END)
    print(section)
    return 0 if all(passed(f) for f in figures.values()) else 1


def run_task(
    task: CellTask, planner: Planner, folder: Path, rng: np.random.Generator, layouts: int
) -> TaskFigures:
    started = time.perf_counter()
    library = ActionLibrary(folder, cell_vocabulary())
    with CellWorld(task.scene) as world:
        record = TaskStudy(Workbench(world, planner, library), task).run()
    out = TaskFigures(record, time.perf_counter() - started)
    print(
        f"{task.name}: taught with {record.demonstrations} demonstrations and "
        f"{len(record.accepted)} accepted suggestions: {record.outcome}",
        flush=True,
    )
    for i in range(layouts):
        scene, goal = random_layout(task, rng)
        began = time.perf_counter()
        verdict, (executed, shortest) = episode(task, scene, goal, planner, folder)
        out.walls.append(time.perf_counter() - began)
        out.outcomes[verdict] += 1
        if verdict == "success":
            out.lengths.append((executed, shortest, optimal_length(task, scene, goal)))
        elif len(out.first_failures) < 5:
            out.first_failures.append(f"{verdict}: {describe(scene)}")
        print(f"{task.name} layout {i + 1}/{layouts}: {verdict}", flush=True)
    return out


def episode(
    task: CellTask, scene: Scene, goal: Supports, planner: Planner, folder: Path
) -> tuple[str, tuple[int, int]]:
    """Perceive, plan with every taught action, execute; the verdict from the simulator."""
    with CellWorld(scene) as world:
        bench = Workbench(world, planner, ActionLibrary(folder, cell_vocabulary()))
        percept = bench.load_scene(scene)
        if supports_of(world.cell, scene) != start_of(scene):
            return "the cell did not settle as laid out", (0, 0)
        if not percept.complete:
            return "perception: not every block seen", (0, 0)
        bench.set_goal(goal_sentences(goal))
        task_now = bench.task()
        # The fewest steps the taught actions allow, by Fast Downward's optimal search, beside
        # the plan executed (the first good plan found, as the workbench plans by default).
        shortest = plan(task_now, planner, optimal=True)
        result = bench.plan()
        if not result.solved or result.plan is None:
            return "no plan", (0, 0)
        assert shortest.plan is not None
        execution = bench.execute()
        truth = supports_of(world.cell, scene)
        if task.name in RULES:
            blocks = {b.name: b for b in scene.blocks}
            for record in execution.steps:
                args = record.step[1]
                obj, onto = args[0], args[-1]  # the roles obj, from, to, in that order
                if onto in blocks and not RULES[task.name](blocks[obj], blocks[onto]):
                    return f"rule broken: {obj} put on {onto}", (0, 0)
        if all(truth.get(b) == under for b, under in goal.items()):
            return "success", (len(result.plan.steps), len(shortest.plan.steps))
        if execution.failure is not None:
            return execution.failure.value, (0, 0)
        if execution.outcome is Outcome.SUCCESS:
            return "perception error (believed reached)", (0, 0)
        return execution.outcome.value, (0, 0)


def goal_sentences(goal: Supports) -> str:
    def place(name: str) -> str:
        return f"the {name.replace('_', ' ')}" if "_" in name else f"zone {name}"

    return " and ".join(f"{place(b)} is on {place(u)}" for b, u in goal.items())


# -- layouts ------------------------------------------------------------------------------------


def random_layout(task: CellTask, rng: np.random.Generator) -> tuple[Scene, Supports]:
    names = [z.name for z in task.scene.zones]
    zones: list[Zone] = []
    while len(zones) < len(names):
        x = float(rng.uniform(REACHABLE_X[0] + 0.03, REACHABLE_X[1] - 0.03))
        y = float(rng.uniform(REACHABLE_Y[0] + 0.05, REACHABLE_Y[1] - 0.05))
        if not reachable(x, y) or not task.scene.table.contains(x, y, 0.05):
            continue
        if all(np.hypot(x - z.x, y - z.y) >= 0.14 for z in zones):
            zones.append(Zone(names[len(zones)], round(x, 3), round(y, 3)))
    layout = replace(task.scene, zones=tuple(zones), blocks=())
    blocks = [b.name for b in task.scene.blocks]
    if task.name == "swap":
        red, blue = (names[int(i)] for i in rng.choice(len(names), 2, replace=False))
        scene = arranged(
            replace(layout, blocks=task.scene.blocks), {"red_block": red, "blue_block": blue}
        )
        return scene, {"red_block": blue, "blue_block": red}
    if task.name in RULES:
        return ruled_layout(task, layout, rng), GOALS[task.name]
    arrangement: Supports = {}
    heights = {z: 0 for z in names}
    tops: dict[str, str] = {}  # zone → the block on top of its stack
    for block in rng.permutation(blocks):
        choices = [z for z in names if heights[z] < 3]
        zone = choices[int(rng.integers(len(choices)))]
        arrangement[str(block)] = tops.get(zone, zone)
        tops[zone], heights[zone] = str(block), heights[zone] + 1
    return arranged(replace(layout, blocks=task.scene.blocks), arrangement), GOALS[task.name]


def ruled_layout(task: CellTask, layout: Scene, rng: np.random.Generator) -> Scene:
    """The task's blocks on random zones, stacked in an order its rule allows: each zone's
    blocks go largest first (for the discs), a roof last."""
    names = [z.name for z in layout.zones]
    blocks = {b.name: b for b in task.scene.blocks}
    allowed = RULES[task.name]
    while True:
        piles: dict[str, list[str]] = {z: [] for z in names}
        for name in blocks:
            piles[names[int(rng.integers(len(names)))]].append(name)
        arrangement: Supports = {}
        for zone, pile in piles.items():
            pile.sort(key=lambda n: (blocks[n].shape.value == "roof", -blocks[n].size, n))
            for below, above in zip([zone, *pile], pile, strict=False):
                arrangement[above] = below
        if all(
            under not in blocks or allowed(blocks[b], blocks[under])
            for b, under in arrangement.items()
        ):
            return arranged(replace(layout, blocks=task.scene.blocks), arrangement)


def start_of(scene: Scene) -> Supports:
    return {b.name: (b.zone or b.on or "") for b in scene.blocks}


def describe(scene: Scene) -> str:
    return ", ".join(f"{b} on {u}" for b, u in sorted(start_of(scene).items()))


# -- truth ----------------------------------------------------------------------------------------


def supports_of(cell: SimulatedCell, scene: Scene) -> Supports:
    """What each block stands on, from the simulator's poses alone."""
    poses = {name: position for name, (position, _) in cell.block_poses().items()}
    # Each block's height and width, from the shape's proportions as this script knows them.
    ratio = {"cube": 1.0, "slab": 0.3, "roof": 0.5, "disc": 0.35}
    height = {b.name: b.size * ratio[b.shape.value] for b in scene.blocks}
    width = {b.name: b.size for b in scene.blocks}
    out: Supports = {}
    for name, p in poses.items():
        h = height[name]
        if abs(p[2] - (scene.table.height + h / 2)) < h / 4:
            zone = next(
                (z.name for z in scene.zones
                 if max(abs(p[0] - z.x), abs(p[1] - z.y)) <= z.size / 2),
                None,
            )  # fmt: skip
            if zone is not None:
                out[name] = zone
            continue
        for other, q in poses.items():
            if other == name:
                continue
            level = abs(p[2] - q[2] - (h + height[other]) / 2) < min(h, height[other]) / 4
            if level and max(abs(p[0] - q[0]), abs(p[1] - q[1])) < width[other] / 2:
                out[name] = other
    return out


def optimal_length(task: CellTask, scene: Scene, goal: Supports) -> int:
    """Fewest moves from the scene's start to the goal, by breadth-first search (within the
    task's rule, where it has one)."""
    zones = [z.name for z in scene.zones]
    blocks = {b.name: b for b in scene.blocks}
    rule = RULES.get(task.name)
    start = tuple(sorted(start_of(scene).items()))
    seen = {start}
    frontier = collections.deque([(start, 0)])
    while frontier:
        state, depth = frontier.popleft()
        supports = dict(state)
        if all(supports.get(b) == u for b, u in goal.items()):
            return depth
        for moved in successors(supports, zones):
            block, under = next((b, u) for b, u in moved.items() if supports[b] != u)
            if rule is not None and under in blocks and not rule(blocks[block], blocks[under]):
                continue
            key = tuple(sorted(moved.items()))
            if key not in seen:
                seen.add(key)
                frontier.append((key, depth + 1))
    return -1


def successors(supports: Mapping[str, str], zones: list[str]) -> Iterator[Supports]:
    under = set(supports.values())
    clear = [b for b in supports if b not in under]
    empty = [z for z in zones if z not in under]
    for block in clear:
        for target in [*empty, *clear]:
            if target != block and target != supports[block]:
                yield {**supports, block: target}


# -- the table ------------------------------------------------------------------------------------


def passed(f: TaskFigures) -> bool:
    total = sum(f.outcomes.values())
    actions = max(1, len({lesson.action for lesson in f.record.task.lessons}))
    return (
        f.outcomes["success"] >= 0.99 * total
        and f.record.demonstrations <= 2 * actions
        and len(f.record.accepted) <= actions
    )


def markdown(args: argparse.Namespace, figures: dict[str, TaskFigures]) -> str:
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        START,
        "## Tasks beyond one action",
        "",
        f"- Date (UTC): {now}",
        f"- Command: `python benchmarks/tasks.py --layouts {args.layouts} --seed {args.seed}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}",
        "",
        "| task | actions taught | demonstrations | suggestions accepted | plan steps refused | "
        "teaching wall s | "
        "layouts | success | executed plan = fewest steps the actions allow | executed / fewest "
        "(mean) | fewest with the actions / fewest with any move (mean) | wall s per layout "
        "(median) | verdict |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name, f in figures.items():
        total = sum(f.outcomes.values())
        actions = sorted({lesson.action for lesson in f.record.task.lessons})
        shortest = sum(1 for p, o, _ in f.lengths if p == o)
        ratio = statistics.mean(p / o for p, o, _ in f.lengths if o > 0) if f.lengths else 0.0
        reach = statistics.mean(o / b for _, o, b in f.lengths if b > 0) if f.lengths else 0.0
        lines.append(
            f"| {name}: {f.record.task.title} | {', '.join(actions)} | "
            f"{f.record.demonstrations} | {len(f.record.accepted)} | {len(f.record.refused)} | "
            f"{f.teach_wall:.1f} | {total} | "
            f"{f.outcomes['success'] / max(1, total):.0%} ({f.outcomes['success']}/{total}) | "
            f"{shortest}/{len(f.lengths)} | {ratio:.2f} | {reach:.2f} | "
            f"{statistics.median(f.walls) if f.walls else 0:.1f} | "
            f"**{'PASS' if passed(f) else 'FAIL'}** |"
        )
    lines += ["", "Outcomes per task:", ""]
    for name, f in figures.items():
        said = ", ".join(f"{k}: {v}" for k, v in f.outcomes.most_common())
        lines.append(
            f"- {name}: {said}; taught: {f.record.outcome.value if f.record.outcome else '—'}"
        )
        lines += [f"  - {x}" for x in f.first_failures]
    lines += [
        "",
        "Targets: success ≥ 99 % of the layouts, ≤ 2 demonstrations and ≤ 1 accepted suggestion "
        "per action. Method: each task's actions are taught once by its scripted person "
        "(teleoperated in the cell, conservative policy, every role generalised, colour "
        "generalised by two demonstrations of different colours), saved to a library, and every "
        "layout is then a new cell with a new workbench on that library: the camera's state, "
        "Fast Downward with every taught action (LAMA's first plan, the workbench's default), "
        "the monitoring executor. The fewest steps the taught actions allow come from Fast "
        "Downward's optimal search on the same task (`demoplan do --optimal` plans so); the "
        "fewest with any move (a clear block onto an empty zone or a clear block; for Hanoi "
        "only a smaller disc on a larger one, for the house nothing on the roof) from this "
        "script's breadth-first search, which the taught actions may not all allow: `stack` "
        "starts from a zone and `unstack` ends on one, so no action moves a block from one "
        "block to another. The house's suggestion is the one its first run needs: the first "
        "plan puts a block on the roof, it slides off, and the person accepts 'the block ?to "
        "is not a roof'. The Tower of Hanoi's is the one its first plan needs: the lessons show "
        "discs of several sizes, so the learner takes the size not to matter, the first plan "
        "puts the green disc on the red one, the person refuses that step (it breaks a rule "
        "the physics does not enforce), and accepts 'the disc ?obj is smaller than the disc "
        "?to'. A layout counts as a success only if no step executed broke the task's rule. "
        "The verdict is this script's own (supports from the simulator's "
        "poses, heights from the shapes' proportions as this script knows them), not the "
        "perceiver's.",
        END,
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
