"""Commands on files for planning experts: `learn`, `plan`, `explain`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from demoplan.cli.common import (
    ExitCode,
    OutOfTime,
    err,
    remaining,
    rest_of_timeout,
    stop_timeout,
    with_planner,
)
from demoplan.planning import Outcome, Planner, plan
from demoplan.world.cell import cell_vocabulary
from demoplan.world.task import Domain

if TYPE_CHECKING:  # imported where used: a one-shot `plan` does not pay for learning
    from demoplan.induction import Demonstration, LearnedDomain


def read_demonstrations(path: str | Path, skeleton: Domain) -> list[Demonstration]:
    """A trajectory file's transitions, or a recorded demonstration (`.npz` from `demonstrate`
    or `teach`): a recording is a demonstration wherever one is accepted."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        from demoplan.demonstration import segment
        from demoplan.demonstration.recording import Recording

        return [segment(Recording.load(path), source=str(path))]
    from demoplan.pddl.trajectories import read_trajectory

    return read_trajectory(path, skeleton)


def cmd_learn(args: argparse.Namespace) -> int:
    from demoplan.files import write_atomically
    from demoplan.induction import POLICIES, learn_domain
    from demoplan.pddl import domain_to_pddl, read_domain

    skeleton = read_domain(args.skeleton, cell_vocabulary())
    demos = [d for path in args.trajectories for d in read_demonstrations(path, skeleton)]
    learned = learn_domain(skeleton, demos, POLICIES[args.policy])
    stop_timeout(args)  # the result is there: writing it is not cut
    failures = sum(not d.succeeded for d in demos)
    print(
        f"read {len(demos)} transition(s) ({failures} failed) from {len(args.trajectories)} file(s)"
    )
    for note in learned.notes if args.verbose else ():
        print(f"  note: {note}")
    if not learned.domain.operators:
        err(f"nothing learned: {_not_learned(learned)}")
        return ExitCode.NO_RESULT
    write_atomically(Path(args.output), domain_to_pddl(learned.domain))
    names = ", ".join(op.name for op in learned.domain.operators)
    print(f"learned {len(learned.domain.operators)} action(s) ({names}) -> {args.output}")
    if learned.unlearned:
        print(f"not learned: {_not_learned(learned)}")
    return ExitCode.OK


def _not_learned(learned: LearnedDomain) -> str:
    """Each action left out, and why: "moveObject: no demonstration shows it succeeding"."""
    return "; ".join(f"{name}: {learned.reasons.get(name, '?')}" for name in learned.unlearned)


def cmd_plan(args: argparse.Namespace) -> int:
    from demoplan.pddl import read_task

    task = read_task(args.domain, args.problem, cell_vocabulary())

    def run(planner: Planner) -> int:
        result = plan(task, planner, optimal=args.optimal, timeout=remaining(args))
        if args.verbose and result.log:
            err(result.log.rstrip())
        if result.outcome is Outcome.TIMEOUT:
            err(f"no plan within {args.timeout:g} s ({result.planner}); try a larger --timeout")
            return ExitCode.NO_RESULT
        if not result.solved:
            err(f"no plan ({result.outcome.value}, {result.planner}, {result.seconds:.2f} s)")
            from demoplan.diagnosis import explain

            try:
                with rest_of_timeout(args):
                    lines = explain(task).lines()
            except OutOfTime:
                err(f"  no time left within {args.timeout:g} s to say why; try a larger --timeout")
                return ExitCode.NO_RESULT
            for line in lines:
                err(f"  {line}")
            return ExitCode.NO_RESULT
        assert result.plan is not None
        sys.stdout.write(result.plan.ipc())
        kind = "optimal" if args.optimal else "satisficing"
        print(
            f"; validated against the model: {len(result.plan)} step(s) reach the goal "
            f"({result.planner}, {kind}, {result.seconds:.3f} s)"
        )
        return ExitCode.OK

    return with_planner(args.planner, run)


def cmd_explain(args: argparse.Namespace) -> int:
    from demoplan.diagnosis import explain
    from demoplan.pddl import read_task

    task = read_task(args.domain, args.problem, cell_vocabulary())

    def run(planner: Planner) -> int:
        result = plan(task, planner, timeout=remaining(args))
        if result.solved:
            assert result.plan is not None
            print(f"There is a plan of {len(result.plan)} step(s); nothing to explain.")
            return ExitCode.OK
        try:
            with rest_of_timeout(args):
                explanation = explain(task)
                lines = explanation.lines()
        except OutOfTime:
            if result.outcome is Outcome.TIMEOUT:
                print(
                    f"The planner found no plan within {args.timeout:g} s; try a larger "
                    "--timeout (no time was left to explain why)."
                )
            else:
                print(
                    f"There is no plan ({result.outcome.value}), but no time was left within "
                    f"{args.timeout:g} s to explain why; try a larger --timeout."
                )
            return ExitCode.NO_RESULT
        if result.outcome is Outcome.TIMEOUT and explanation.interference:
            print(
                f"Every goal fact is reachable, but the planner found no plan within "
                f"{args.timeout:g} s; try a larger --timeout."
            )
            return ExitCode.NO_RESULT
        for line in lines:
            print(line)
        return ExitCode.NO_RESULT

    return with_planner(args.planner, run)
