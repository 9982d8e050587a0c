"""Learning trajectories in the two formats the action-model-learning community uses.

* SAM tools: `X.trajectory` beside its problem `X.pddl`:
  `((:init ...) (operator: (name a b)) [(:transition_status failure)] (:state ...) ...)`.
* AMLGym: `(:trajectory (:state ...) (:action (name a b)) (:state ...) ...)` beside
  `N_<domain>_prob.pddl`.

Both become a list of `Demonstration`s, one per transition, each remembering `file:line`.
The file is read as a stream of its top-level items, each state turned into atoms as soon as it
closes (atoms are checked once and shared between states), so reading is linear in the file and
holds only the states, not the text's parse tree.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from demoplan.errors import DemoplanError, InputError
from demoplan.induction.demonstration import Demonstration
from demoplan.pddl.reader import AtomReader, MiB, read_problem, read_text
from demoplan.pddl.sexpr import SExpr, SList, no_gc, show, stream_items
from demoplan.world.model import Atom, State
from demoplan.world.task import Domain, Operator, Task

#: The largest trajectory file read. Thousands of transitions of a large IPC problem fit.
MAX_TRAJECTORY_BYTES = 256 * MiB

_ACTION_HEADS = ("operator:", ":action", ":operator")


def companion_problem(path: Path) -> Path:
    """The problem file a trajectory refers to, by the formats' naming conventions."""
    candidates = [path.with_suffix(".pddl")]
    match = re.match(r"^(\d+_.+?)_(?:traj|trajectory)\w*$", path.stem)
    if match:
        candidates.insert(0, path.with_name(f"{match.group(1)}_prob.pddl"))
    for candidate in candidates:
        if candidate.exists() and candidate != path:
            return candidate
    tried = " or ".join(str(c) for c in candidates)
    raise InputError(path, None, f"no problem file beside it: expected {tried}")


def read_trajectory(
    path: str | Path, domain: Domain, problem_path: Path | None = None
) -> list[Demonstration]:
    path = Path(path)
    problem_path = problem_path or companion_problem(path)
    problem = read_problem(problem_path, domain)
    task = Task(domain, problem, checked=True)  # read_problem checked it all, on its lines
    text = read_text(path, MAX_TRAJECTORY_BYTES, "trajectory")
    with no_gc():
        return _Transitions(task, path).read(text)


@dataclass
class _Pending:
    """An action awaiting the state after it."""

    operator: Operator
    args: tuple[str, ...]
    line: int
    succeeded: bool = True
    status_line: int | None = None


class _Transitions:
    def __init__(self, task: Task, path: Path) -> None:
        self.task = task
        self.path = path
        self.objects = task.objects
        self.atoms = AtomReader(path, task.domain.vocabulary, self.objects)
        self.operators = {op.name.lower(): op for op in task.domain.operators}

    def fail(self, line: int, message: str) -> InputError:
        return InputError(self.path, line, message)

    def read(self, text: str) -> list[Demonstration]:
        demos: list[Demonstration] = []
        current: State | None = None
        pending: _Pending | None = None
        first = True
        for item, line in stream_items(text, self.path):
            if first:
                first = False
                if isinstance(item, str) and item.lower() == ":trajectory":
                    continue
            if not isinstance(item, SList):
                raise self.fail(line, f"expected '(' starting a state or an action, got '{item}'")
            head = item.head()
            if head in (":init", ":state"):
                after = self.state(item)
                if pending is not None and current is not None:
                    demos.append(self.demonstration(pending, current, after))
                    pending = None
                current = after
            elif head in _ACTION_HEADS:
                if pending is not None:
                    raise self.fail(
                        line, "two actions in a row: expected a (:state ...) between them"
                    )
                if current is None:
                    raise self.fail(
                        line,
                        "an action before the first state: expected (:init ...) or (:state ...) "
                        "first",
                    )
                pending = self.call(item)
            elif head == ":transition_status":
                if pending is None:
                    raise self.fail(line, "a transition status with no action before it")
                if pending.status_line is not None:
                    raise self.fail(
                        line,
                        "a second transition status for the same action (the first is on line "
                        f"{pending.status_line})",
                    )
                pending.succeeded = self.status(item)
                pending.status_line = line
            else:
                shown = f"({head} ...)" if head else show(item, 30)
                raise self.fail(
                    line,
                    f"unexpected '{shown}': expected (:init ...), (:state ...), "
                    "(operator: ...), (:action ...) or (:transition_status ...)",
                )
        if pending is not None:
            raise self.fail(pending.line, "the last action has no state after it")
        if not demos:
            raise self.fail(1, "no transitions: expected at least one state, action, state")
        return demos

    def status(self, item: SList) -> bool:
        words = _words(item.items[1:])
        if words == ["success"]:
            return True
        if words == ["failure"]:
            return False
        raise self.fail(
            item.line,
            "expected (:transition_status success) or (:transition_status failure), "
            f"got '{show(item)}'",
        )

    def state(self, item: SList) -> State:
        atoms: list[Atom] = []
        reader = self.atoms
        for fact, line in zip(item.items[1:], item.lines[1:], strict=True):
            if not isinstance(fact, SList) or not fact.items:
                raise self.fail(
                    line, f"expected an atom like (predicate arg ...), got '{show(fact)}'"
                )
            if fact.head() == "not":
                continue  # some exporters list false atoms; the state is closed-world anyway
            atoms.append(reader.atom(fact, line, "the state"))
        return frozenset(atoms)

    def call(self, item: SList) -> _Pending:
        if len(item.items) != 2 or not isinstance(item.items[1], SList):
            raise self.fail(item.line, f"expected ({item.head()} (name arg ...))")
        call = item.items[1]
        line = item.lines[1]
        words = call.items
        if not words or not all(isinstance(w, str) for w in words):
            raise self.fail(line, "expected an action call (name arg ...) of names")
        name = str(words[0])
        op = self.operators.get(name.lower())
        if op is None:
            known = ", ".join(sorted(o.name for o in self.task.domain.operators)) or "none"
            raise self.fail(line, f"unknown action '{name}'; known: {known}")
        if len(words) - 1 != len(op.params):
            raise self.fail(
                line,
                f"action '{op.name}' takes {len(op.params)} argument(s) "
                f"({' '.join(map(str, op.params)) or 'none'}), got {len(words) - 1}",
            )
        args = tuple(self.atoms.object(str(w), line, f"({name} ...)")[0] for w in words[1:])
        try:
            self.task.ground_action(op.name, args)
        except DemoplanError as exc:
            raise self.fail(line, str(exc)) from None
        return _Pending(op, args, line)

    def demonstration(self, pending: _Pending, pre: State, post: State) -> Demonstration:
        op = pending.operator
        return Demonstration(
            action=op.name,
            roles=tuple((p.name, a) for p, a in zip(op.params, pending.args, strict=True)),
            objects=self.objects,
            pre=pre,
            post=post if pending.succeeded else pre,
            succeeded=pending.succeeded,
            source=f"{self.path}:{pending.line}",
        )


def _words(items: list[SExpr]) -> list[str]:
    """The symbols of nested lists in reading order, lower-cased (iteratively: any depth)."""
    out: list[str] = []
    stack = list(reversed(items))
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item.lower())
        else:
            stack.extend(reversed(item.items))
    return out
