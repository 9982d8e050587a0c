"""The `demoplan` command.

Exit codes: 0 success; 1 no plan, nothing learned, or a goal or scenario not reached as expected;
2 bad input (one line on stderr naming the file and line); 3 the robot or its camera could not
do its part; 130 interrupted.
"""

from __future__ import annotations

# First: a Ctrl-C during the imports below ends the command with one line and exit code 130.
from demoplan.cli import starting

# isort: split
import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from demoplan.cli.common import POLICY_HELP, ExitCode, Parser, run_within_timeout, seconds
from demoplan.errors import DemoplanError, RobotError

POLICY_NAMES = ("changed", "conservative")
#: The tasks of `study --task` (demoplan.study.tasks.TASKS), named here to keep `--help` fast.
TASK_NAMES = ("hanoi", "house", "sort", "swap", "tower")
PLANNER_HELP = (
    "fast-downward (default), fast-downward-inprocess, fast-downward-driver, or any "
    "unified-planning engine (e.g. pyperplan)"
)


class _InOrder(argparse.Action):
    """Collects several options into one list of (option, value), in the order given."""

    def __call__(
        self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
        option_string: str | None = None,
    ) -> None:  # fmt: skip
        edits = list(getattr(namespace, "edits", None) or [])
        edits.append((self.dest, values))
        namespace.edits = edits


def _command(module: str, name: str) -> Any:
    """A command run by name, so that parsing imports nothing a command does not need (a
    one-shot `plan` must not pay for the robot's or the library's imports)."""

    def run(args: argparse.Namespace) -> int:
        loaded = importlib.import_module(f"demoplan.cli.{module}")
        result: int = getattr(loaded, name)(args)
        return result

    return run


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="demoplan", description=__doc__)
    parser.add_argument("--verbose", action="store_true", help="show planner logs and notes")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    def library(command: argparse.ArgumentParser) -> None:
        command.add_argument(
            "--library",
            metavar="DIR",
            default=argparse.SUPPRESS,  # given before or after a sub-command, it is kept
            help="the action library (default: $DEMOPLAN_LIBRARY, else "
            "~/.local/share/demoplan/library)",
        )

    def scene(command: argparse.ArgumentParser, text: str = "") -> None:
        command.add_argument(
            "--scene", metavar="FILE.toml", help=text or "scene file; default: the paper's cell"
        )

    # -- a person's commands ---------------------------------------------------------------
    teach = sub.add_parser(
        "teach", help="teach an action by demonstration (or add a demonstration to one)"
    )
    teach.add_argument("name", help="the action's name, e.g. moveObject")
    teach.add_argument("--block", help="the block to move, e.g. red_block")
    teach.add_argument("--to", help="the zone or block to put it on, e.g. A or blue_block")
    teach.add_argument("--recording", metavar="FILE.npz", help="teach from a saved recording")
    teach.add_argument(
        "--generalise", action="append", default=[], metavar="ROLE",
        help="let a role be any object of its type from the start (obj, from, to)",
    )  # fmt: skip
    teach.add_argument(
        "--policy", choices=sorted(POLICY_NAMES), default=None,
        help=POLICY_HELP + "; default for a new action: changed",
    )  # fmt: skip
    teach.add_argument("--seed", type=int, default=0, help="the scripted person's randomness")
    scene(teach)
    library(teach)
    teach.set_defaults(run=_command("person", "cmd_teach"))

    actions = sub.add_parser("actions", help="list, show, edit, undo, export the taught actions")
    library(actions)
    actions.set_defaults(run=_command("person", "cmd_actions"))
    what = actions.add_subparsers(dest="what", parser_class=Parser)
    show = what.add_parser("show", help="an action's sentences, conditions to add, and PDDL")
    show.add_argument("name")
    edit = what.add_parser("edit", help="change an action; options apply in the order given")
    edit.add_argument("name")
    for option, text in (
        ("--add", "add a condition, e.g. 'zone ?to is empty'"),
        ("--remove", "remove a condition"),
        ("--add-effect", "add an effect, e.g. 'zone ?from is empty'"),
        ("--remove-effect", "remove an effect"),
        ("--generalise", "let a role be any object of its type (obj, from, to)"),
        ("--specialise", "fix a role to the object it was in the demonstrations"),
        ("--rename", "give the action another name"),
    ):
        edit.add_argument(option, action=_InOrder, metavar="TEXT", help=text)
    undo = what.add_parser("undo", help="undo an action's last change")
    undo.add_argument("name")
    redo = what.add_parser("redo", help="redo the change last undone")
    redo.add_argument("name")
    forget = what.add_parser(
        "forget-refusals", help="forget the steps of an action refused with `do --refuse`"
    )
    forget.add_argument("name")
    export = what.add_parser("export", help="write every action as one PDDL domain")
    export.add_argument("-o", "--output", required=True, metavar="DOMAIN.pddl")
    remove = what.add_parser("remove", help="delete an action from the library")
    remove.add_argument("name")
    for command, run in (
        (show, _command("person", "cmd_actions_show")),
        (edit, _command("person", "cmd_actions_edit")),
        (undo, _command("person", "cmd_actions_undo")),
        (forget, _command("person", "cmd_actions_forget_refusals")),
        (redo, _command("person", "cmd_actions_redo")),
        (export, _command("person", "cmd_actions_export")),
        (remove, _command("person", "cmd_actions_remove")),
    ):
        library(command)
        command.set_defaults(run=run)

    do = sub.add_parser(
        "do", help="reach a goal in the cell with the saved actions: perceive, plan, execute"
    )
    do.add_argument(
        "goal", help="e.g. 'the red block is on zone A and the blue block is on zone D'"
    )
    only_plan = do.add_mutually_exclusive_group()
    only_plan.add_argument("--dry-run", action="store_true", help="plan and show the plan only")
    only_plan.add_argument(
        "--refuse", type=int, metavar="STEP",
        help="plan, and say step STEP of the plan is not allowed: nothing is executed; the "
        "refusal is kept with its action, and the conditions that would forbid the step are "
        "printed as `actions edit` commands",
    )  # fmt: skip
    do.add_argument(
        "--optimal", action="store_true",
        help="plans of the fewest steps (an optimal search: slower on big cells); default: the "
        "first good plan found",
    )  # fmt: skip
    do.add_argument("--planner", default="fast-downward", help=PLANNER_HELP)
    scene(do)
    library(do)
    do.set_defaults(run=_command("person", "cmd_do"))

    studio = sub.add_parser("studio", help="the web app: teach, correct and run the robot")
    scene(studio)
    library(studio)
    studio.add_argument(
        "--host", default="127.0.0.1",
        help="address to listen on (default 127.0.0.1; any other asks for a printed token)",
    )  # fmt: skip
    studio.add_argument("--port", type=int, default=8765, help="port (default 8765)")
    studio.set_defaults(run=_command("person", "cmd_studio"))

    # -- the paper ---------------------------------------------------------------------------
    study = sub.add_parser("study", help="the paper's four scenarios, end to end in the work cell")
    study.add_argument(
        "--policy", choices=sorted(POLICY_NAMES),
        help=POLICY_HELP + " (default: changed, as in the paper; a --task teaches conservatively)",
    )  # fmt: skip
    scene(study, "scene file with zones A, D, M; default: the paper's cell")
    study.add_argument(
        "--report", default="study-report", help="report folder (default: study-report)"
    )
    study.add_argument("--planner", default="fast-downward", help=PLANNER_HELP)
    study.add_argument(
        "--no-interference", action="store_true", help="no person moving a block during the swap"
    )
    study.add_argument(
        "--task", choices=TASK_NAMES,
        help="instead of the paper, a task whose actions are taught first and then composed: "
        "tower (red on blue on green on yellow), sort (each block onto its zone), swap (the "
        "paper's swap, taught conservatively), hanoi (three discs, never one on a smaller "
        "one), house (a slab, a cube on it, a roof on the cube; nothing stays on a roof)",
    )  # fmt: skip
    study.set_defaults(run=_command("cell", "cmd_study"))

    scenarios = sub.add_parser(
        "scenarios", help="the paper's four scenarios with a model of the cell (no physics)"
    )
    scenarios.add_argument(
        "--policy", choices=sorted(POLICY_NAMES), default="changed",
        help=POLICY_HELP + " (default: changed, as in the paper)",
    )  # fmt: skip
    scene(scenarios, "scene file with zones A, D, M; default: the paper's cell")
    scenarios.add_argument("--planner", default="fast-downward", help=PLANNER_HELP)
    scenarios.set_defaults(run=_command("cell", "cmd_scenarios"))

    # -- the work cell ----------------------------------------------------------------------
    cell_command = sub.add_parser(
        "cell", help="build the simulated work cell, perceive it, render a camera"
    )
    scene(cell_command)
    cell_command.add_argument("--render", metavar="OUT.png", help="write the camera image here")
    cell_command.add_argument("--camera", help="camera name (default: the perception camera)")
    cell_command.set_defaults(run=_command("cell", "cmd_cell"))

    demonstrate = sub.add_parser(
        "demonstrate", help="record a scripted teleoperated demonstration of moving a block"
    )
    scene(demonstrate)
    demonstrate.add_argument("--block", required=True, help="the block to move, e.g. red_block")
    demonstrate.add_argument(
        "--to", required=True, help="the zone or block to put it on, e.g. A or blue_block"
    )
    demonstrate.add_argument("--seed", type=int, default=0, help="the teacher's randomness")
    demonstrate.add_argument("-o", "--output", required=True, help="recording file (.npz)")
    demonstrate.set_defaults(run=_command("cell", "cmd_demonstrate"))

    # -- files, for planning experts ------------------------------------------------------------
    learn = sub.add_parser("learn", help="learn a domain from trajectory files or recordings")
    learn.add_argument("skeleton", help="domain with types, predicates and parameter-only actions")
    learn.add_argument(
        "trajectories", nargs="+", help="SAM .trajectory, AMLGym trajectory or .npz recording files"
    )
    learn.add_argument("-o", "--output", required=True, help="where to write the learned domain")
    learn.add_argument(
        "--policy", choices=sorted(POLICY_NAMES), default="conservative",
        help=POLICY_HELP + " (default: conservative, safe for trajectories)",
    )  # fmt: skip
    learn.add_argument(
        "--timeout",
        type=seconds,
        default=600.0,
        help="seconds for reading and learning (default 600)",
    )
    learn.set_defaults(run=_command("files", "cmd_learn"), timed="reading and learning")

    for name, run, text in (
        ("plan", _command("files", "cmd_plan"), "plan, validate and print the plan in IPC format"),
        ("explain", _command("files", "cmd_explain"), "say why a problem has no plan"),
    ):
        command = sub.add_parser(name, help=text)
        command.add_argument("domain")
        command.add_argument("problem")
        command.add_argument("--planner", default="fast-downward", help=PLANNER_HELP)
        command.add_argument("--timeout", type=seconds, default=60.0, help="seconds (default 60)")
        if name == "plan":
            command.add_argument("--optimal", action="store_true", help="shortest plan")
        command.set_defaults(run=run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        code = run_within_timeout(args)
    except RobotError as exc:
        print(f"demoplan: the robot could not do it: {exc}", file=sys.stderr)
        return ExitCode.ROBOT
    except DemoplanError as exc:
        print(f"demoplan: error: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    except KeyboardInterrupt:
        print("demoplan: interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`| head`): stop quietly, as other command-line tools do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return ExitCode.OUTPUT_CLOSED
    return code


# Last: from here on, Ctrl-C is a KeyboardInterrupt, which `main` catches.
starting.release()
