"""The `demoplan` command.

Exit codes: 0 success, 1 no plan / nothing learned, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from demoplan.errors import DemoplanError
from demoplan.files import write_atomically
from demoplan.induction import POLICIES, LearnedDomain, Policy, learn_domain
from demoplan.planning import DEFAULT_PLANNER, PLANNERS, Outcome, Planner, make_planner, plan
from demoplan.world.cell import cell_vocabulary

EXIT_OK, EXIT_NO_RESULT, EXIT_BAD_INPUT = 0, 1, 2


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number of seconds") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(
            f"a timeout must be a positive number of seconds, not {text}"
        )
    return value


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, like every other bad-input error (argparse's default adds a usage block).
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def _err(message: str) -> None:
    print(message, file=sys.stderr)


def cmd_learn(args: argparse.Namespace) -> int:
    from demoplan.pddl import domain_to_pddl, read_domain
    from demoplan.pddl.trajectories import read_trajectory

    skeleton = read_domain(args.skeleton, cell_vocabulary())
    demos = [d for path in args.trajectories for d in read_trajectory(path, skeleton)]
    learned = learn_domain(skeleton, demos, POLICIES[args.policy])
    failures = sum(not d.succeeded for d in demos)
    print(
        f"read {len(demos)} transition(s) ({failures} failed) from "
        f"{len(args.trajectories)} trajectory file(s)"
    )
    for note in learned.notes if args.verbose else ():
        print(f"  note: {note}")
    if not learned.domain.operators:
        _err(f"nothing learned: {_not_learned(learned)}")
        return EXIT_NO_RESULT
    write_atomically(Path(args.output), domain_to_pddl(learned.domain))
    names = ", ".join(op.name for op in learned.domain.operators)
    print(f"learned {len(learned.domain.operators)} action(s) ({names}) -> {args.output}")
    if learned.unlearned:
        print(f"not learned: {_not_learned(learned)}")
    return EXIT_OK


def _not_learned(learned: LearnedDomain) -> str:
    """Each action left out, and why: "moveObject: no demonstration shows it succeeding"."""
    return "; ".join(f"{name}: {learned.reasons.get(name, '?')}" for name in learned.unlearned)


def _with_planner(name: str, run: Callable[[Planner], int]) -> int:
    planner = make_planner(name)
    try:
        return run(planner)
    finally:
        planner.close()


def cmd_plan(args: argparse.Namespace) -> int:
    from demoplan.diagnosis import explain
    from demoplan.pddl import read_task

    task = read_task(args.domain, args.problem, cell_vocabulary())

    def run(planner: Planner) -> int:
        result = plan(task, planner, optimal=args.optimal, timeout=_remaining(args))
        if args.verbose and result.log:
            _err(result.log.rstrip())
        if result.outcome is Outcome.TIMEOUT:
            _err(f"no plan within {args.timeout:g} s ({result.planner}); try a larger --timeout")
            return EXIT_NO_RESULT
        if not result.solved:
            _err(f"no plan ({result.outcome.value}, {result.planner}, {result.seconds:.2f} s)")
            for line in explain(task).lines():
                _err(f"  {line}")
            return EXIT_NO_RESULT
        assert result.plan is not None
        sys.stdout.write(result.plan.ipc())
        kind = "optimal" if args.optimal else "satisficing"
        print(
            f"; validated: {len(result.plan)} step(s) reach the goal "
            f"({result.planner}, {kind}, {result.seconds:.3f} s)"
        )
        return EXIT_OK

    return _with_planner(args.planner, run)


def cmd_explain(args: argparse.Namespace) -> int:
    from demoplan.diagnosis import explain
    from demoplan.pddl import read_task

    task = read_task(args.domain, args.problem, cell_vocabulary())

    def run(planner: Planner) -> int:
        result = plan(task, planner, timeout=_remaining(args))
        if result.solved:
            assert result.plan is not None
            print(f"There is a plan of {len(result.plan)} step(s); nothing to explain.")
            return EXIT_OK
        explanation = explain(task)
        if result.outcome is Outcome.TIMEOUT and explanation.interference:
            print(
                f"Every goal fact is reachable, but the planner found no plan within "
                f"{args.timeout:g} s; try a larger --timeout."
            )
            return EXIT_NO_RESULT
        for line in explanation.lines():
            print(line)
        return EXIT_NO_RESULT

    return _with_planner(args.planner, run)


def cmd_scenarios(args: argparse.Namespace) -> int:
    from demoplan.study.paper import PaperStudy

    def run(planner: Planner) -> int:
        print(
            f"The paper's four scenarios, symbolic, with the '{args.policy}' policy. The scenes "
            "and the outcome of a step are the protocol's recorded observations; "
            "`demoplan study` observes them in the physics work cell."
        )
        records = PaperStudy(planner, POLICIES[args.policy]).run()
        print("")
        print("Summary:")
        for r in records:
            print(f"  {r.number}. {r.title}: {r.outcome}")
        return EXIT_OK

    return _with_planner(args.planner, run)


def cmd_cell(args: argparse.Namespace) -> int:
    from demoplan.perception import scene_objects
    from demoplan.robots.render import write_png
    from demoplan.robots.sim import open_cell
    from demoplan.scene import load_scene
    from demoplan.world.language import sentence

    scene = load_scene(args.scene)
    camera = args.camera or scene.perception_camera
    scene.camera(camera)  # refuse an unknown camera before building anything
    with open_cell(scene) as cell:
        cell.park()
        state = cell.camera_perceiver().percept().state
        if args.render:
            write_png(Path(args.render), cell.image(camera))
            print(f"rendered camera '{camera}' to {args.render}")
    objects = scene_objects(scene)
    vocabulary = cell_vocabulary()
    facts = [a for a in sorted(state) if a.predicate in ("at", "on", "empty", "held")]
    print(f"the camera sees: {'; '.join(sentence(a, objects, vocabulary) for a in facts)}")
    return EXIT_OK


def cmd_demonstrate(args: argparse.Namespace) -> int:
    from demoplan.demonstration import demonstrate_move, segment
    from demoplan.robots.sim import open_cell
    from demoplan.scene import load_scene

    scene = load_scene(args.scene)
    block = scene.block(args.block)
    scene.zone(args.to)
    if scene.support_of(block).name == args.to:
        raise DemoplanError(f"{args.block} is already on zone {args.to}; pick another zone")
    if Path(args.output).is_dir():
        raise DemoplanError(f"{args.output} is a folder; give a file name for the recording")
    with open_cell(scene) as cell:
        recording = demonstrate_move(
            cell, cell.camera_perceiver(), scene, args.block, args.to, seed=args.seed
        )
    demo = segment(recording, source=args.output)
    recording.save(args.output)
    print(
        f"recorded {len(recording.t)} samples at {recording.rate:.0f} Hz over "
        f"{recording.t[-1] - recording.t[0]:.1f} s -> {args.output}"
    )
    print(f"segmented: {demo.label()}")
    return EXIT_OK


def cmd_study(args: argparse.Namespace) -> int:
    from demoplan.scene import load_scene
    from demoplan.study.workcell import run_study

    scene = load_scene(args.scene)
    report = Path(args.report)

    def run(planner: Planner) -> int:
        started = time.perf_counter()
        print(
            f"The paper's four scenarios in the simulated work cell, '{args.policy}' policy. "
            "Demonstrations are teleoperated by a scripted person; states come from the camera."
        )
        records = run_study(
            scene, planner, POLICIES[args.policy], report, interference=not args.no_interference
        )
        print("")
        print(f"Summary ({time.perf_counter() - started:.1f} s):")
        for r in records:
            print(f"  {r.number}. {r.title}: {r.outcome}")
        print(f"Report: {report / 'report.md'} and {report / 'log.json'}")
        return EXIT_OK

    return _with_planner(args.planner, run)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="demoplan", description=__doc__)
    parser.add_argument("--verbose", action="store_true", help="show planner logs and notes")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    planners = f"{', '.join(PLANNERS)} or any unified-planning engine (e.g. pyperplan)"

    learn = sub.add_parser("learn", help="learn a domain from trajectory files")
    learn.add_argument("skeleton", help="domain with types, predicates and parameter-only actions")
    learn.add_argument("trajectories", nargs="+", help="SAM .trajectory or AMLGym trajectory files")
    learn.add_argument("-o", "--output", required=True, help="where to write the learned domain")
    learn.add_argument("--policy", choices=sorted(POLICIES), default=Policy.CONSERVATIVE.value)
    learn.set_defaults(run=cmd_learn)

    for name, run, text in (
        ("plan", cmd_plan, "plan, validate and print the plan in IPC format"),
        ("explain", cmd_explain, "say why a problem has no plan"),
    ):
        command = sub.add_parser(name, help=text)
        command.add_argument("domain")
        command.add_argument("problem")
        command.add_argument("--planner", default=DEFAULT_PLANNER, help=planners)
        command.add_argument("--timeout", type=_seconds, default=60.0, help="seconds (default 60)")
        if name == "plan":
            command.add_argument("--optimal", action="store_true", help="shortest plan")
        command.set_defaults(run=run)

    cell = sub.add_parser(
        "cell", help="build the simulated work cell, perceive it, render a camera"
    )
    cell.add_argument("--scene", help="scene file (TOML); default: the paper's cell")
    cell.add_argument("--render", metavar="OUT.png", help="write the camera image here")
    cell.add_argument("--camera", help="camera name (default: the perception camera)")
    cell.set_defaults(run=cmd_cell)

    demonstrate = sub.add_parser(
        "demonstrate", help="record a scripted teleoperated demonstration of moving a block"
    )
    demonstrate.add_argument("--scene", help="scene file (TOML); default: the paper's cell")
    demonstrate.add_argument("--block", default="red_block", help="e.g. red_block")
    demonstrate.add_argument("--to", default="A", help="target zone")
    demonstrate.add_argument("--seed", type=int, default=0, help="the teacher's randomness")
    demonstrate.add_argument("-o", "--output", required=True, help="recording file (.npz)")
    demonstrate.set_defaults(run=cmd_demonstrate)

    study = sub.add_parser("study", help="the paper's four scenarios, end to end in the work cell")
    study.add_argument("--policy", choices=sorted(POLICIES), default=Policy.CHANGED.value)
    study.add_argument("--scene", help="scene file (TOML) with zones A, D, M; default: the paper's")
    study.add_argument(
        "--report", default="study-report", help="report folder (default: study-report)"
    )
    study.add_argument("--planner", default=DEFAULT_PLANNER, help=planners)
    study.add_argument(
        "--no-interference", action="store_true", help="no person moving a block during the swap"
    )
    study.set_defaults(run=cmd_study)

    scenarios = sub.add_parser("scenarios", help="the paper's four scenarios as a narrative")
    scenarios.add_argument("--policy", choices=sorted(POLICIES), default=Policy.CHANGED.value)
    scenarios.add_argument("--planner", default=DEFAULT_PLANNER, help=planners)
    scenarios.set_defaults(run=cmd_scenarios)
    return parser


class _OutOfTime(BaseException):
    """The command's --timeout passed (a BaseException, like Ctrl-C: nothing may swallow it)."""


def _within_timeout(args: argparse.Namespace) -> int:
    """Run the command. With --timeout, the time covers reading and planning together: reading
    is stopped when it is up, and the planner gets what is left (`_remaining`)."""
    seconds = getattr(args, "timeout", None)
    if seconds is None or threading.current_thread() is not threading.main_thread():
        return int(args.run(args))

    def expire(signum: int, frame: object) -> None:
        raise _OutOfTime

    args.started = time.monotonic()
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return int(args.run(args))
    except _OutOfTime:
        _err(
            f"no result within {seconds:g} s: reading the input took longer; try a larger --timeout"
        )
        return EXIT_NO_RESULT
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _remaining(args: argparse.Namespace) -> float:
    """The planner's share of --timeout: what reading left. The planner bounds its own call
    from here on (and reports a timeout as such), so the reading alarm is stopped."""
    started: float | None = getattr(args, "started", None)
    if started is None:
        return float(args.timeout)
    signal.setitimer(signal.ITIMER_REAL, 0)
    return max(float(args.timeout) - (time.monotonic() - started), 0.001)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = _within_timeout(args)
    except DemoplanError as exc:
        print(f"demoplan: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("demoplan: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
