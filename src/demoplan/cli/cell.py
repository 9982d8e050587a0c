"""Commands on the simulated work cell: `cell`, `demonstrate`, `study`, `scenarios`."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from demoplan.cli.common import ExitCode, say, with_planner
from demoplan.errors import DemoplanError
from demoplan.files import check_writable
from demoplan.induction import POLICIES
from demoplan.planning import Planner
from demoplan.workbench.events import Event
from demoplan.workbench.narrative import Narrator


def printer(pddl: bool = True, saves: bool = True) -> Narrator:
    return Narrator(pddl=pddl, saves=saves)


def print_event(narrator: Narrator, event: Event) -> None:
    for line in narrator.lines(event):
        say(line)


def cmd_cell(args: argparse.Namespace) -> int:
    from demoplan.scene import load_scene

    scene = load_scene(args.scene)
    camera = args.camera or scene.perception_camera
    scene.camera(camera)  # refuse an unknown camera before building anything
    if args.render:
        check_writable(args.render, "image")
    say("building the work cell (MuJoCo physics, Baxter arm, camera) ...")
    from demoplan.execution.cell import label_zones
    from demoplan.perception import scene_objects
    from demoplan.robots.render import write_png
    from demoplan.robots.sim import open_cell
    from demoplan.scene.state import size_words
    from demoplan.world.cell import cell_vocabulary
    from demoplan.world.language import sentence

    with open_cell(scene) as cell:
        cell.park()
        say("reading the camera ...")
        percept = cell.camera_perceiver().percept()
        if args.render:
            write_png(Path(args.render), label_zones(cell.frame(camera), scene))
            say(f"rendered camera '{camera}' to {args.render}")
    objects, words = scene_objects(scene), size_words(scene.blocks)
    vocabulary = cell_vocabulary()
    facts = [a for a in sorted(percept.state) if a.predicate in ("at", "on", "empty", "held")]
    say(f"the camera sees: {'; '.join(sentence(a, objects, vocabulary, words) for a in facts)}")
    if percept.unseen:
        say(f"the camera cannot see: {', '.join(sorted(percept.unseen))}")
    undecided = [a for a in sorted(percept.unknown) if a.predicate in ("at", "on", "empty")]
    if undecided:
        say(
            "the camera cannot tell: "
            + "; ".join(sentence(a, objects, vocabulary, words) for a in undecided)
        )
    return ExitCode.OK


def cmd_demonstrate(args: argparse.Namespace) -> int:
    from demoplan.scene import load_scene

    scene = load_scene(args.scene)
    block = scene.block(args.block)
    scene.target(args.to)
    if scene.support_of(block).name == args.to or block.on == args.to:
        raise DemoplanError(f"{args.block} is already on {args.to}; pick another target")
    check_writable(args.output, "recording")
    say("building the work cell (MuJoCo physics, Baxter arm, camera) ...")
    from demoplan.demonstration import demonstrate_move, segment
    from demoplan.robots.sim import open_cell

    with open_cell(scene) as cell:
        say(f"a person teleoperates the arm: {args.block} onto {args.to} ...")
        recording = demonstrate_move(
            cell, cell.camera_perceiver(), scene, args.block, args.to, seed=args.seed
        )
    demo = segment(recording, source=args.output)
    recording.save(args.output)
    say(
        f"recorded {len(recording.t)} samples at {recording.rate:.0f} Hz over "
        f"{recording.t[-1] - recording.t[0]:.1f} s -> {args.output}"
    )
    say(f"segmented: {demo.label()}")
    return ExitCode.OK


def cmd_study(args: argparse.Namespace) -> int:
    from demoplan.scene import load_scene

    if args.task is not None:
        return _task_study(args)
    policy = args.policy or "changed"  # the paper's
    started = time.perf_counter()
    say(
        f"The paper's four scenarios in the simulated work cell, '{policy}' policy. "
        "Demonstrations are teleoperated by a scripted person; states come from the camera."
    )
    scene = load_scene(args.scene)
    report = Path(args.report)
    from demoplan.study.workcell import run_study

    narrator = printer(pddl=True, saves=False)  # the study's library is part of its report

    def run(planner: Planner) -> int:
        result = run_study(
            scene,
            planner,
            POLICIES[policy],
            report,
            on_event=lambda e: print_event(narrator, e),
            interference=not args.no_interference,
        )
        say("")
        say(f"Summary ({time.perf_counter() - started:.1f} s):")
        for r in result.records:
            say(f"  {r.number}. {r.title}: {r.outcome.value if r.outcome else 'not finished'}")
        say(f"Report: {report / 'report.md'} and {report / 'log.json'}")
        if not result.as_expected:
            say(
                "The scenarios did not end as the paper's protocol expects: "
                + "; ".join(result.expected)
            )
            return ExitCode.NO_RESULT
        return ExitCode.OK

    return with_planner(args.planner, run)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from demoplan.execution.symbolic import SymbolicWorld
    from demoplan.scene import load_scene
    from demoplan.study.paper import PaperStudy
    from demoplan.workbench import Workbench

    policy = POLICIES[args.policy]
    scene = load_scene(args.scene)
    narrator = printer(pddl=True)

    def run(planner: Planner) -> int:
        say(
            f"The paper's four scenarios, symbolic, with the '{args.policy}' policy. What each "
            "step does comes from a model of the cell (a block put on an occupied zone lands "
            "on the block there), not from physics; `demoplan study` runs them in the "
            "simulated work cell."
        )
        world = SymbolicWorld(scene)
        bench = Workbench(world, planner, policy=policy)
        bench.events.subscribe(lambda e: print_event(narrator, e))
        study = PaperStudy(bench, scene, policy)
        records = study.run()
        say("")
        say("Summary:")
        for r in records:
            say(f"  {r.number}. {r.title}: {r.outcome.value if r.outcome else 'not finished'}")
        return ExitCode.OK if study.as_expected else ExitCode.NO_RESULT

    return with_planner(args.planner, run)


def _task_study(args: argparse.Namespace) -> int:
    from demoplan.study.tasks import TASKS, TaskOutcome
    from demoplan.study.workcell import run_task_study

    if args.scene is not None:
        raise DemoplanError("a task brings its own cell: --task and --scene go without each other")
    if args.policy is not None or args.no_interference:
        raise DemoplanError(
            "--policy and --no-interference are the paper's study's: a task's person teaches "
            "conservatively and nobody interferes"
        )
    task = TASKS[args.task]
    started = time.perf_counter()
    say(f"Task '{task.name}': {task.title}. Goal: {task.goal}.")
    say(
        "A scripted person teaches every action it needs by teleoperation (conservative policy, "
        "every role generalised); states come from the camera."
    )
    report = Path(args.report)
    narrator = printer(pddl=True, saves=False)

    def run(planner: Planner) -> int:
        record = run_task_study(task, planner, report, on_event=lambda e: print_event(narrator, e))
        say("")
        say(
            f"Summary ({time.perf_counter() - started:.1f} s): "
            f"{record.outcome.value if record.outcome else 'not finished'}; "
            f"{record.demonstrations} demonstrations, {len(record.accepted)} suggestions accepted"
            + (f", {len(record.refused)} plan steps refused" if record.refused else "")
        )
        say(f"Report: {report / 'report.md'} and {report / 'log.json'}")
        return ExitCode.OK if record.outcome is TaskOutcome.REACHED else ExitCode.NO_RESULT

    return with_planner(args.planner, run)
