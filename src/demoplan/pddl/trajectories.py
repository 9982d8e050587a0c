"""Learning trajectories in the two formats the action-model-learning community uses.

* SAM tools: `X.trajectory` beside its problem `X.pddl`:
  `((:init ...) (operator: (name a b)) [(:transition_status failure)] (:state ...) ...)`.
* AMLGym: `(:trajectory (:state ...) (:action (name a b)) (:state ...) ...)` beside
  `N_<domain>_prob.pddl`.

Both become a list of `Demonstration`s, one per transition, each remembering `file:line`.
"""

from __future__ import annotations

import re
from pathlib import Path

from demoplan.errors import DemoplanError, InputError
from demoplan.induction.demonstration import Demonstration
from demoplan.pddl.reader import read_problem, read_text
from demoplan.pddl.sexpr import SExpr, SList, Symbol, parse_sexprs
from demoplan.world.model import Atom, State
from demoplan.world.task import Domain, Task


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
    text = read_text(path)
    problem_path = problem_path or companion_problem(path)
    problem = read_problem(problem_path, domain)
    try:
        task = Task(domain, problem)
    except DemoplanError as exc:
        raise InputError(problem_path, None, str(exc)) from None
    exprs = parse_sexprs(text, path)
    if len(exprs) != 1 or not isinstance(exprs[0], SList):
        line = exprs[1].line if len(exprs) > 1 else 1
        raise InputError(path, line, "expected one parenthesised trajectory and nothing after it")
    top = exprs[0]
    items = list(top.items[1:]) if top.head() == ":trajectory" else list(top.items)
    return _transitions(items, task, path)


def _transitions(items: list[SExpr], task: Task, path: Path) -> list[Demonstration]:
    demos: list[Demonstration] = []
    current: State | None = None
    # The action awaiting its next state: its call, whether it succeeded, whether that was said.
    pending: tuple[SList, bool, bool] | None = None
    for item in items:
        if not isinstance(item, SList):
            raise InputError(
                path, item.line, f"expected '(' starting a state or an action, got '{item}'"
            )
        head = item.head()
        if head in (":init", ":state"):
            s = _state(item, task, path)
            if pending is not None and current is not None:
                demos.append(_demonstration(pending[0], current, s, pending[1], task, path))
                pending = None
            current = s
        elif head in ("operator:", ":action", ":operator"):
            if pending is not None:
                raise InputError(
                    path, item.line, "two actions in a row: expected a (:state ...) between them"
                )
            if current is None:
                raise InputError(
                    path,
                    item.line,
                    "an action before the first state: expected (:init ...) or (:state ...) first",
                )
            if len(item.items) != 2 or not isinstance(item.items[1], SList):
                raise InputError(path, item.line, "expected (operator: (name arg ...))")
            pending = (item.items[1], True, False)
        elif head == ":transition_status":
            if pending is None:
                raise InputError(path, item.line, "a transition status with no action before it")
            if pending[2]:
                raise InputError(path, item.line, "a second transition status for the same action")
            pending = (pending[0], _status(item, path), True)
        else:
            raise InputError(
                path,
                item.line,
                f"unexpected '({head} ...)': expected (:init ...), (:state ...), "
                "(operator: ...), (:action ...) or (:transition_status ...)",
            )
    if pending is not None:
        raise InputError(path, pending[0].line, "the last action has no state after it")
    if not demos:
        raise InputError(path, 1, "no transitions: expected at least one state, action, state")
    return demos


def _status(item: SList, path: Path) -> bool:
    words = [x for x in _flatten(item.items[1:])]
    if words == ["success"]:
        return True
    if words == ["failure"]:
        return False
    raise InputError(
        path, item.line, "expected (:transition_status success) or (:transition_status failure)"
    )


def _flatten(items: tuple[SExpr, ...]) -> list[str]:
    out: list[str] = []
    for x in items:
        out.extend([x.text.lower()] if isinstance(x, Symbol) else _flatten(x.items))
    return out


def _state(item: SList, task: Task, path: Path) -> State:
    atoms = []
    for fact in item.items[1:]:
        if not isinstance(fact, SList) or not fact.items:
            raise InputError(
                path, fact.line, f"expected an atom like (predicate arg ...), got '{fact}'"
            )
        if fact.head() == "not":
            continue  # some exporters list false atoms; the state is closed-world anyway
        words = [x for x in fact.items if isinstance(x, Symbol)]
        if len(words) != len(fact.items):
            raise InputError(path, fact.line, "expected an atom of names, got a nested list")
        atom = _resolve(Atom(words[0].text, tuple(w.text for w in words[1:])), task)
        try:
            task.domain.vocabulary.check_atom(atom, task.objects)
        except DemoplanError as exc:
            raise InputError(path, fact.line, str(exc)) from None
        atoms.append(atom)
    return frozenset(atoms)


def _resolve(atom: Atom, task: Task) -> Atom:
    """Map names case-insensitively onto the domain's spelling (PDDL ignores case)."""
    predicates = {p.lower(): p for p in task.domain.vocabulary.predicates}
    objects = {o.lower(): o for o in task.objects}
    return Atom(
        predicates.get(atom.predicate.lower(), atom.predicate),
        tuple(objects.get(a.lower(), a) for a in atom.args),
    )


def _demonstration(
    call: SList, pre: State, post: State, succeeded: bool, task: Task, path: Path
) -> Demonstration:
    words = [x.text for x in call.items if isinstance(x, Symbol)]
    if not words or len(words) != len(call.items):
        raise InputError(path, call.line, "expected an action call (name arg ...)")
    try:
        op = task.domain.operator(words[0])
        objects = {o.lower(): o for o in task.objects}
        args = [objects.get(a.lower(), a) for a in words[1:]]
        task.ground_action(op.name, args)
    except DemoplanError as exc:
        raise InputError(path, call.line, str(exc)) from None
    return Demonstration(
        action=op.name,
        roles=tuple((p.name, a) for p, a in zip(op.params, args, strict=True)),
        objects=task.objects,
        pre=pre,
        post=post if succeeded else pre,
        succeeded=succeeded,
        source=f"{path}:{call.line}",
    )
