"""Plan execution in the work cell, and the wall time of `demoplan study`.

    .venv/bin/python benchmarks/execution.py [--episodes 200] [--studies 3]

* One scripted demonstration (red block D → A in the paper's cell) teaches moveObject: the
  operator is learned from it (every change counted: the paper's final model) and so is the
  motion (keyframes).
* Randomised episodes: a zone layout of 3–6 zones, 1–4 blocks of distinct colours on random
  zones, a random goal placing each block on another random zone (distinct zones, so it is
  reachable). The initial state comes from the camera; the plan is validated and executed by the
  monitoring executor; success means the goal holds in the simulator's true state at the end (judged from the
  block poses by this script, not by the perceiver).
  Every failure is classified: grasp lost, collision, unreachable (IK), perception error, or a
  planning failure.
* The real-time factor of the simulation while executing, and the wall time of the whole
  `demoplan study` command (median of several runs).

Results go to docs/benchmarks.md, between `<!-- execution:start -->` and `<!-- execution:end -->`.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from demoplan.execution.cell import CellWorld
from demoplan.execution.executor import Executor
from demoplan.execution.result import Execution, Noticed, Outcome
from demoplan.induction import Demonstration, Policy, learn_operator
from demoplan.perception import scene_objects
from demoplan.planning import Planner, make_planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import COLOURS, Block, Scene, load_scene
from demoplan.skills import MoveSkill
from demoplan.world import Atom, Domain, Literal, Problem, Task, cell_vocabulary, pos

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from fault_injection import FaultyCamera, Intruder, Snatcher, SuctionCut, at_rest
from perception import random_layout
from report import cpu, write_section

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- execution:start -->", "<!-- execution:end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--per-layout", type=int, default=10)
    parser.add_argument("--studies", type=int, default=3, help="runs of `demoplan study` timed")
    parser.add_argument("--faults", type=int, default=140, help="episodes with a fault injected")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    paper = load_scene()
    vocabulary = cell_vocabulary()
    planner = make_planner()
    try:
        with CellWorld(paper) as world:
            world.arrange(paper)
            taught = world.demonstrate("red_block", "A")
        demo, skill = taught.demonstration, taught.skill
        assert skill is not None
        anonymous = Demonstration(demo.action, demo.roles, demo.objects, demo.pre, demo.post)
        operator = learn_operator([anonymous], vocabulary, policy=Policy.CHANGED).operator
        domain = Domain("cell", vocabulary, (operator,))

        results: collections.Counter[str] = collections.Counter()
        failures: list[str] = []
        steps = replans = 0
        simulated = wall = 0.0
        done = 0
        while done < args.episodes:
            layout = random_layout(rng, paper.cameras, paper.table)
            with CellWorld(layout) as world:
                world.skills = {"moveObject": skill}
                executor = Executor(world, planner, {"moveObject": [demo]}, say=lambda _: None)
                for _ in range(min(args.per_layout, args.episodes - done)):
                    scene, goal = random_episode(rng, layout)
                    world.arrange(scene)
                    init = world.observe()
                    problem = Problem("episode", "cell", scene_objects(scene), init.state, goal)
                    task = Task(domain, problem)
                    started, sim0 = time.perf_counter(), world.time
                    if placements(init.state) != true_placements(world.cell, scene):
                        verdict = "perception error"
                    else:
                        result = executor.run(task)
                        steps += len(result.steps)
                        replans += result.replans
                        verdict = classify(result, goal, world.cell, scene)
                    wall += time.perf_counter() - started
                    simulated += world.time - sim0
                    results[verdict] += 1
                    done += 1
                    if verdict != "success" and len(failures) < 10:
                        failures.append(
                            f"episode {done}: {verdict}: blocks "
                            f"{[(b.name, b.zone) for b in scene.blocks]}, goal "
                            f"{' '.join(str(g) for g in goal)}"
                        )
            print(f"{done} episodes: {dict(results)}", flush=True)
    finally:
        planner.close()

    fault_tally = run_fault_episodes(args.faults, rng, skill, demo, domain)
    study_times = time_study(args.studies)
    success = results["success"] / max(1, done)
    lines = [
        START,
        "## Plan execution in the work cell",
        "",
        f"- Date (UTC): {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        f"- Command: `{' '.join([Path(sys.executable).name, *sys.argv])}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}",
        f"- Episodes: {done} over {-(-done // args.per_layout)} random layouts (3–6 zones), 1–4 "
        f"blocks of distinct colours among {len(COLOURS)}, random goals; seed {args.seed}; "
        "moveObject learned from one scripted demonstration (operator and motion)",
        "",
        "| measure | result | target |",
        "|---|---:|---:|",
        f"| plan-execution success rate | {success * 100:.1f} % ({results['success']}/{done}) | "
        "≥ 99.5 % |",
        f"| steps executed / replans | {steps} / {replans} | |",
        f"| real-time factor while executing (incl. planning and perception) | "
        f"{simulated / wall:.1f}× | ≥ 20× |",
        f"| `demoplan study` wall time, median of {len(study_times)} | "
        f"{statistics.median(study_times):.1f} s | ≤ 60 s |",
        "",
        "Outcomes: " + ", ".join(f"{k}: {v}" for k, v in sorted(results.items())),
        "",
        f"Verdicts: success rate **{'PASS' if success >= 0.995 else 'FAIL'}**, real-time factor "
        f"**{'PASS' if simulated / wall >= 20 else 'FAIL'}**, study time "
        f"**{'PASS' if statistics.median(study_times) <= 60 else 'FAIL'}**.",
        "",
        "Method: each episode resets the cell to its scene, perceives it with the camera (an "
        "initial state that differs from the simulator's truth counts as a perception error), "
        "plans with Fast Downward, validates the plan and executes it with the monitoring "
        "executor (camera before and after every step, replanning on change). Success is judged "
        "on the simulator's true block poses, by this script's own test (resting on the table, "
        "inside the zone), not by the perceiver's code. The study time is `demoplan study` run as a command, "
        "from start to exit, including building the cell.",
    ]
    if failures:
        lines += ["", "Failed episodes (first ones):", "", *[f"- {f}" for f in failures]]
    lines += ["", *fault_lines(fault_tally, args)]
    lines.append(END)
    write_section(args.output, "\n".join(lines), START, END)
    print("\n".join(lines))
    return 0


def random_episode(rng: np.random.Generator, layout: Scene) -> tuple[Scene, tuple[Literal, ...]]:
    zones = [z.name for z in layout.zones]
    count = int(rng.integers(1, min(4, len(zones) - 1) + 1))
    colours = [str(c) for c in rng.permutation(list(COLOURS))[:count]]
    start = [str(z) for z in rng.permutation(zones)[:count]]
    goal = [str(z) for z in rng.permutation(zones)[:count]]
    blocks = [
        Block(
            c,
            zone=z,
            offset=(float(rng.uniform(-0.01, 0.01)), float(rng.uniform(-0.01, 0.01))),
            yaw=float(rng.uniform(-30, 30)),
        )
        for c, z in zip(colours, start, strict=True)
    ]
    atoms = tuple(pos("at", f"{c}_block", z) for c, z in zip(colours, goal, strict=True))
    return layout.with_blocks(*blocks), atoms


def true_placements(cell: SimulatedCell, scene: Scene) -> set[tuple[str, str]]:
    """(block, zone) for each block resting on the table inside a zone, from the simulator's
    poses alone: the truth the episodes are judged by, not computed by the perceiver."""
    found = set()
    for name, (position, _) in cell.block_poses().items():
        size = scene.block(name).size
        resting = abs(position[2] - (scene.table.height + size / 2)) < size / 4
        for zone in scene.zones:
            inside = max(abs(position[0] - zone.x), abs(position[1] - zone.y)) <= zone.size / 2
            if resting and inside:
                found.add((name, zone.name))
    return found


def placements(state: frozenset[Atom]) -> set[tuple[str, str]]:
    return {(a.args[0], a.args[1]) for a in state if a.predicate == "at"}


def classify(
    result: Execution, goal: tuple[Literal, ...], cell: SimulatedCell, scene: Scene
) -> str:
    truth = true_placements(cell, scene)
    if all((g.atom.args[0], g.atom.args[1]) in truth for g in goal):
        return "success"
    if result.outcome is Outcome.NO_PLAN:
        return "no plan"
    if result.failure is not None:
        return result.failure.value
    if placements(result.final_state) != truth:
        return "perception error"
    return result.outcome.value


# -- fault episodes ---------------------------------------------------------------------------

#: Each injected fault, and what the monitor must say it was.
FAULTS: dict[str, Noticed] = {
    "one black frame after a step": Noticed.CAMERA_GLITCH,
    "one half-grey frame before a step": Noticed.CAMERA_GLITCH,
    "the camera goes black for good": Noticed.CAMERA_FAILED,
    "the vacuum lets go while carrying": Noticed.GRASP_LOST,
    "a person takes the block away before the grasp": Noticed.SCENE_CHANGED,
    "a person puts an unknown object on a zone": Noticed.UNKNOWN_OBJECT,
    "a person moves a block between steps": Noticed.SCENE_CHANGED,
}


@dataclass
class FaultTally:
    episodes: int = 0
    triggered: int = 0
    detected: int = 0
    classified: int = 0
    at_rest: int = 0
    escaped: int = 0
    blamed_model: int = 0
    misread: list[str] = field(default_factory=list)


def run_fault_episodes(
    count: int,
    rng: np.random.Generator,
    skill: MoveSkill,
    demo: Demonstration,
    domain: Domain,
) -> dict[str, FaultTally]:
    """Random episodes (as above), each with one fault of `FAULTS` injected during the run."""
    tallies = {name: FaultTally() for name in FAULTS}
    planner = make_planner()
    names = list(FAULTS)
    try:
        done = 0
        while done < count:
            layout = random_layout(rng, load_scene().cameras, load_scene().table)
            with CellWorld(layout) as world:
                camera = world.camera
                for _ in range(min(10, count - done)):
                    kind = names[done % len(names)]
                    done += 1
                    world.camera = camera
                    scene, goal = random_episode(rng, layout)
                    world.arrange(scene)
                    world.skills = {"moveObject": skill}
                    init = world.observe()
                    task = Task(
                        domain, Problem("fault", "cell", scene_objects(scene), init.state, goal)
                    )
                    tally = tallies[kind]
                    tally.episodes += 1
                    try:
                        result, triggered = _with_fault(
                            kind, world, scene, task, planner, demo, rng
                        )
                    except Exception as exc:  # what a user would see as a crash
                        tally.escaped += 1
                        tally.misread.append(f"{kind}: {type(exc).__name__}: {exc}")
                        continue
                    finally:
                        for listener in list(world.cell._listeners):
                            world.cell.remove_listener(listener)
                    if not triggered:
                        continue
                    tally.triggered += 1
                    kinds = [n.kind for n in result.notices]
                    tally.detected += bool(kinds)
                    right = FAULTS[kind] in kinds and Noticed.MODEL_WRONG not in kinds
                    tally.classified += right
                    tally.blamed_model += Noticed.MODEL_WRONG in kinds
                    tally.at_rest += at_rest(world.cell)
                    if not right and len(tally.misread) < 3:
                        tally.misread.append(f"{kind}: noticed {[k.value for k in kinds]}")
            print(f"{done} fault episodes", flush=True)
    finally:
        planner.close()
    return tallies


def _with_fault(
    kind: str,
    world: CellWorld,
    scene: Scene,
    task: Task,
    planner: Planner,
    demo: Demonstration,
    rng: np.random.Generator,
) -> tuple[Execution, bool]:
    """Run the episode with the fault; whether the fault really happened (a run of no step, or
    a vacuum that never held anything, cannot lose it)."""
    cell = world.cell
    executor = Executor(world, planner, {"moveObject": [demo]}, say=lambda _: None)
    between = None
    trigger: Callable[[], bool] = lambda: True  # noqa: E731
    if kind == "one black frame after a step":
        world.camera = FaultyCamera(world.camera, {2: "black"})
    elif kind == "one half-grey frame before a step":
        world.camera = FaultyCamera(world.camera, {1: "half grey"})
    elif kind == "the camera goes black for good":
        world.camera = FaultyCamera(world.camera, {n: "black" for n in range(2, 100)})
    elif kind == "the vacuum lets go while carrying":
        cut = SuctionCut(cell, after=int(rng.integers(20, 60)))
        cell.add_listener(cut)
        trigger = lambda: cut.done  # noqa: E731
    elif kind == "a person takes the block away before the grasp":
        moved = task.problem.goal[0].atom.args[0]
        spare = _free_spot(scene, task)
        snatch = Snatcher(cell, moved, spare)
        cell.add_listener(snatch)
        trigger = lambda: snatch.done  # noqa: E731
    elif kind == "a person puts an unknown object on a zone":
        free = [z.name for z in scene.zones if z.name not in _used_zones(task)]
        zone = free[int(rng.integers(len(free)))] if free else scene.zones[0].name
        intruder = Intruder(cell, scene, zone)
        cell.add_listener(intruder)
        trigger = lambda: intruder.done  # noqa: E731
    elif kind == "a person moves a block between steps":
        state = {"done": False}

        def between(index: int) -> None:
            if index == 1 and not state["done"]:
                state["done"] = True
                block = task.problem.goal[0].atom.args[0]
                cell.put_block(block, *_free_spot(scene, task))

        trigger = lambda: state["done"]  # noqa: E731
    result = executor.run(task, between_steps=between)
    return result, bool(result.steps) and trigger()


def _used_zones(task: Task) -> set[str]:
    zones = {a.args[1] for a in task.problem.init if a.predicate == "at"}
    return zones | {g.atom.args[1] for g in task.problem.goal}


def _free_spot(scene: Scene, task: Task) -> tuple[float, float]:
    """The centre of a zone no block stands on or is headed for, else the table's far end."""
    free = [z for z in scene.zones if z.name not in _used_zones(task)]
    if free:
        return free[0].x, free[0].y
    return scene.table.center[0] - scene.table.half_size[0] + 0.05, scene.table.center[1]


def fault_lines(tallies: dict[str, FaultTally], args: argparse.Namespace) -> list[str]:
    triggered = sum(t.triggered for t in tallies.values())
    detected = sum(t.detected for t in tallies.values())
    classified = sum(t.classified for t in tallies.values())
    rest = sum(t.at_rest for t in tallies.values())
    escaped = sum(t.escaped for t in tallies.values())
    lines = [
        f"### Faults injected during execution ({args.faults} episodes)",
        "",
        "| fault | episodes | happened | detected | classified right | model blamed | arm at "
        "rest after | exceptions |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, t in tallies.items():
        lines.append(
            f"| {name} (→ {FAULTS[name].value}) | {t.episodes} | {t.triggered} | {t.detected} | "
            f"{t.classified} | {t.blamed_model} | {t.at_rest} | {t.escaped} |"
        )
    share = classified / max(1, triggered)
    lines += [
        "",
        f"Verdicts: detected {detected}/{triggered} **"
        f"{'PASS' if detected == triggered else 'FAIL'}** (target 100 %), classified right "
        f"{share * 100:.1f} % **{'PASS' if share >= 0.95 else 'FAIL'}** (target ≥ 95 %), arm "
        f"parked with suction off after {rest}/{triggered} **"
        f"{'PASS' if rest == triggered else 'FAIL'}**, exceptions {escaped} **"
        f"{'PASS' if escaped == 0 else 'FAIL'}**.",
        "",
        "Method: each fault episode is a random episode as above with one fault injected while "
        "the monitoring executor runs it: camera frames spoilt by a camera wrapper (black, or the "
        "left half flat grey), the vacuum switched off after a random number of control steps "
        "of carrying, the block to move put on a free zone by a person's hand as the cup comes "
        "down on it, an object the scene does not list set down on a zone while a block is "
        "carried, a block moved by a person after the first step. An episode counts when the "
        "fault happened (the run reached it); it is detected when the monitor noticed anything, "
        "classified right when it noticed what the fault was and did not blame the model.",
    ]
    misread = [m for t in tallies.values() for m in t.misread]
    if misread:
        lines += ["", "Misread or escaped (first ones):", "", *[f"- {m}" for m in misread[:10]]]
    return lines


def time_study(runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter()
            subprocess.run(
                [str(Path(sys.executable).with_name("demoplan")), "study", "--report", f"{tmp}/r"],
                check=True,
                capture_output=True,
            )
            times.append(time.perf_counter() - started)
    return times


if __name__ == "__main__":
    sys.exit(main())
