"""Commands for a person who teaches and commands the robot: `teach`, `actions`, `do`.

Each is a few workbench calls; the library is a folder (`--library`, default in the user's data
directory) that every command reads and changes, so a new process finds what the last one
taught.
"""

from __future__ import annotations

import argparse
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from demoplan.cli.cell import print_event, printer
from demoplan.cli.common import ExitCode, counted, err, say, with_planner
from demoplan.errors import DemoplanError
from demoplan.execution.result import Outcome
from demoplan.files import check_writable, write_atomically
from demoplan.induction import (
    POLICIES,
    AddEffect,
    AddPrecondition,
    RemoveEffect,
    RemovePrecondition,
    Rename,
)
from demoplan.induction.action import Generalise, Specialise
from demoplan.induction.evidence import Support
from demoplan.library import ActionLibrary, LibraryConflict, default_library
from demoplan.planning import Planner
from demoplan.workbench import ActionView, Fix, Workbench
from demoplan.world.cell import cell_vocabulary

#: `actions edit` options, in the order given, and the workbench operation each calls.
EDITS = {
    "add": "add_condition",
    "remove": "remove_condition",
    "add_effect": "add_effect",
    "remove_effect": "remove_effect",
    "generalise": "generalise",
    "specialise": "specialise",
    "rename": "rename",
}


def library_of(args: argparse.Namespace) -> ActionLibrary:
    folder = getattr(args, "library", None)
    return ActionLibrary(Path(folder) if folder else default_library(), cell_vocabulary())


def _bench(
    args: argparse.Namespace, planner: Planner, world: Any, library: ActionLibrary
) -> Workbench:
    bench = Workbench(world, planner, library, optimal=getattr(args, "optimal", False))
    for problem in bench.problems:
        err(f"warning: {problem} (this action is left out)")
    return bench


def _symbolic(args: argparse.Namespace) -> Any:
    """A world for commands that move nothing (reading and editing the library)."""
    from demoplan.execution.symbolic import SymbolicWorld
    from demoplan.scene import load_scene

    return SymbolicWorld(load_scene(getattr(args, "scene", None)))


def _reader(args: argparse.Namespace, library: ActionLibrary) -> Workbench:
    """A workbench for reading the library: its planner is never started (planners start on
    their first call, and these commands do not plan)."""
    from demoplan.planning import make_planner

    return Workbench(_symbolic(args), make_planner(), library)


# -- teach --------------------------------------------------------------------------------


def cmd_teach(args: argparse.Namespace) -> int:
    library = library_of(args)
    if args.recording is None and (args.block is None or args.to is None):
        raise DemoplanError(
            "say what to demonstrate: --block NAME --to ZONE_OR_BLOCK (or --recording FILE.npz)"
        )
    narrator = printer(pddl=False)

    def run(planner: Planner) -> int:
        if args.recording is not None:
            bench = _bench(args, planner, _symbolic(args), library)
            bench.events.subscribe(lambda e: print_event(narrator, e))
            view = bench.demonstrate_from_recording(
                args.name, args.recording, generalise=args.generalise, policy=_policy(args, bench)
            )
        else:
            from demoplan.execution.cell import CellWorld
            from demoplan.scene import load_scene

            scene = load_scene(args.scene)
            scene.block(args.block)
            scene.target(args.to)
            say("building the work cell (MuJoCo physics, Baxter arm, camera) ...")
            with CellWorld(scene) as world:
                bench = _bench(args, planner, world, library)
                bench.events.subscribe(lambda e: print_event(narrator, e))
                bench.load_scene(scene)
                view = bench.demonstrate(
                    args.name, args.block, args.to, seed=args.seed,
                    generalise=args.generalise, policy=_policy(args, bench),
                )  # fmt: skip
        bench.save(view.name)
        show(bench.view(view.name), proposals=Support.ALL)
        return ExitCode.OK

    return with_planner("fast-downward", run)


def _policy(args: argparse.Namespace, bench: Workbench) -> Any:
    if args.policy is None:
        return None
    existing = bench.find(args.name)
    policy = POLICIES[args.policy]
    if existing is not None and existing.action.policy is not policy:
        raise DemoplanError(
            f"{existing.name} was taught with the '{existing.action.policy.value}' policy; "
            "a new demonstration is learned the same way (leave --policy out)"
        )
    return policy


# -- actions ------------------------------------------------------------------------------


def cmd_actions(args: argparse.Namespace) -> int:
    library = library_of(args)
    contents = library.load()
    for problem in contents.problems:
        err(f"warning: {problem} (this action is left out)")
    if not contents.actions:
        say(f"no action taught yet in {library.folder}: teach one with `demoplan teach`")
        return ExitCode.OK
    bench = _reader(args, library)
    for name in sorted(bench.actions, key=str.lower):
        view = bench.view(name)
        params = ", ".join(f"{r.role} = {r.reads}" for r in view.roles)
        say(f"{view.name} ({params}; {counted(view.demonstrations, 'demonstration')})")
        say(f"  needs: {_quoted(view.needs)}")
        say(f"  does:  {_quoted(view.does)}")
    return ExitCode.OK


def cmd_actions_show(args: argparse.Namespace) -> int:
    library = library_of(args)
    library.get(args.name)  # a broken file is reported with its line, not left out
    bench = _reader(args, library)
    show(bench.view(args.name), proposals=None, notes=args.verbose)
    return ExitCode.OK


def cmd_actions_edit(args: argparse.Namespace) -> int:
    if not args.edits:
        raise DemoplanError(
            "say what to change: --add, --remove, --add-effect, --remove-effect, "
            "--generalise, --specialise or --rename (see --help)"
        )

    def run(planner: Planner) -> int:
        bench = Workbench(_symbolic(args), planner, library_of(args))
        with bench.editing(args.name) as name:
            for option, value in args.edits:
                name = getattr(bench, EDITS[option])(name, value).name
                say(bench.events.events[-1].text)
        show(bench.view(name), proposals=None, pddl=False)
        return ExitCode.OK

    return with_planner("fast-downward", run)


def cmd_actions_undo(args: argparse.Namespace) -> int:
    return _history(args, "undo")


def cmd_actions_redo(args: argparse.Namespace) -> int:
    return _history(args, "redo")


def cmd_actions_forget_refusals(args: argparse.Namespace) -> int:
    return _history(args, "forget_refusals")


def _history(args: argparse.Namespace, operation: str) -> int:
    def run(planner: Planner) -> int:
        bench = Workbench(_symbolic(args), planner, library_of(args))
        with bench.editing(args.name) as name:
            name = getattr(bench, operation)(name).name
            say(bench.events.events[-1].text)
        show(bench.view(name), proposals=None, pddl=False)
        return ExitCode.OK

    return with_planner("fast-downward", run)


def cmd_actions_export(args: argparse.Namespace) -> int:
    output = check_writable(args.output, "domain")
    library = library_of(args)
    bench = _reader(args, library)
    for problem in bench.problems:
        err(f"warning: {problem} (this action is left out)")
    if not bench.actions:
        err(f"no action taught yet in {library.folder}: nothing to export")
        return ExitCode.NO_RESULT
    write_atomically(output, bench.domain_pddl())
    say(f"exported {len(bench.actions)} action(s) ({', '.join(sorted(bench.actions))}) -> {output}")
    return ExitCode.OK


def cmd_actions_remove(args: argparse.Namespace) -> int:
    removed = library_of(args).remove(args.name)
    say(f"removed {removed.name}")
    return ExitCode.OK


def show(
    view: ActionView, proposals: Support | None, pddl: bool = True, notes: bool = False
) -> None:
    """An action for a person: roles, needs, does, history, proposals, PDDL. `proposals`
    limits the conditions offered to those with that support (None: every and some)."""
    state = "saved" if view.saved else "not saved"
    say(f"{view.name} ({counted(view.demonstrations, 'demonstration')}, {state})")
    for role in view.roles:
        if role.generalised:
            say(f"  role {role.role}: {role.reads} (demonstrated with {role.demonstrated})")
        else:
            say(f"  role {role.role}: {role.reads} (fixed)")
    say(f"  needs: {_quoted(view.needs)}")
    say(f"  does:  {_quoted(view.does)}")
    for i, change in enumerate(view.changes, 1):
        say(f"  change {i}: {change}")
    for skipped in view.skipped:
        say(f"  not applied: {skipped}")
    for note in view.notes if notes else ():
        say(f"  note: {note}")
    unused = [p for p in view.proposals if not p.used_as]
    wanted = (proposals,) if proposals is not None else (Support.ALL, Support.SOME)
    offered = [p for p in unused if p.support in wanted]
    if offered:
        say("  conditions you can add (held in every / some of its demonstrations and steps):")
        for p in offered:
            say(f"    {p.sentence:<44} {_support(p.support)}")
    if pddl:
        say("  PDDL:")
        for line in view.pddl.rstrip().splitlines():
            say(f"    {line}")


def _support(support: Support) -> str:
    return {Support.ALL: "every", Support.SOME: "some", Support.NONE: "none"}[support]


def _quoted(items: Sequence[str]) -> str:
    return "; ".join(f"'{i}'" for i in items) or "nothing"


# -- do -----------------------------------------------------------------------------------


def cmd_do(args: argparse.Namespace) -> int:
    from demoplan.execution.cell import CellWorld
    from demoplan.scene import load_scene

    library = library_of(args)
    scene = load_scene(args.scene)
    narrator = printer(pddl=False)

    def run(planner: Planner) -> int:
        say("building the work cell (MuJoCo physics, Baxter arm, camera) ...")
        with CellWorld(scene) as world:
            bench = _bench(args, planner, world, library)
            if not bench.actions:
                raise DemoplanError(
                    f"no action taught yet in {library.folder}: teach one with `demoplan teach`"
                )
            bench.events.subscribe(lambda e: print_event(narrator, e))
            bench.load_scene(scene)
            bench.set_goal(args.goal)
            result = bench.plan()
            if not result.solved:
                bench.why_no_plan()
                _print_fixes(bench, args)
                return ExitCode.NO_RESULT
            if args.refuse is not None:
                bench.refuse(args.refuse)
                bench.save()  # the refusal is kept with its action
                say("Nothing was executed.")
                _print_fixes(bench, args)
                return ExitCode.OK
            if args.dry_run:
                say("Dry run: nothing was executed.")
                return ExitCode.OK
            execution = bench.execute()
            _keep_evidence(bench)
        if execution.outcome is Outcome.SUCCESS:
            return ExitCode.OK
        _print_fixes(bench, args)
        if execution.failure is not None or execution.outcome is Outcome.CANNOT_SEE:
            return ExitCode.ROBOT
        return ExitCode.NO_RESULT

    return with_planner(args.planner, run)


def _keep_evidence(bench: Workbench) -> None:
    """Steps that did what the model predicted are evidence worth keeping with the action."""
    try:
        bench.save()
    except LibraryConflict as exc:
        err(f"warning: the steps just seen are not kept as evidence: {exc}")


def _print_fixes(bench: Workbench, args: argparse.Namespace) -> None:
    if not bench.fixes:
        return
    say("To apply a suggestion, run one of:")
    for fix in bench.fixes:
        say(f"  {edit_command(bench, fix, getattr(args, 'library', None))}")
        say(f"      ({fix.reason})")


def edit_command(bench: Workbench, fix: Fix, library: str | None) -> str:
    """The exact `demoplan actions edit` line that applies a fix."""
    change = fix.change
    words = ["demoplan", "actions", "edit", fix.action]
    if isinstance(change, Generalise | Specialise):
        words += [
            f"--{'generalise' if isinstance(change, Generalise) else 'specialise'}",
            change.role,
        ]
    elif isinstance(change, Rename):
        words += ["--rename", change.name]
    else:
        flag = {
            AddPrecondition: "--add",
            RemovePrecondition: "--remove",
            AddEffect: "--add-effect",
            RemoveEffect: "--remove-effect",
        }[type(change)]
        words += [flag, bench.sentence_of(fix.action, change.literal)]
    if library:
        words += ["--library", library]
    return " ".join(shlex.quote(w) for w in words)


def cmd_studio(args: argparse.Namespace) -> int:
    from demoplan.scene import load_scene
    from demoplan.studio.app import run_studio

    scene = load_scene(args.scene)
    folder = getattr(args, "library", None)
    run_studio(scene, Path(folder) if folder else default_library(), args.host, args.port, say)
    return ExitCode.OK
