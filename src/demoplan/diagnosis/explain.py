"""Why there is no plan, in the user's words.

Relaxed reachability (ignoring what actions undo) finds the goal facts no sequence of taught
actions can ever make true. For each, the actions that could make it true are examined: which
of their preconditions can never hold, on which objects — "moveObject needs 'the block is red';
the blue block is not red" — or why no action can make it true at all ("moveObject only ever
moves the red block"). Each reason comes with the edit that would lift it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from demoplan.induction.edits import Edit, Lift, RemovePrecondition
from demoplan.world.language import (
    NO_WORDS,
    Words,
    literal_sentence,
    phrase,
    quote_list,
    sentence,
)
from demoplan.world.model import Atom, Literal, is_variable
from demoplan.world.task import Operator, Task


@dataclass(frozen=True)
class Reachability:
    """Atoms that can become true, and atoms that can become false, ignoring interference."""

    true: frozenset[Atom]
    false: frozenset[Atom]
    init: frozenset[Atom]

    def possible(self, lit: Literal) -> bool:
        if lit.is_equality:
            return lit.holds(frozenset())
        if lit.positive:
            return lit.atom in self.true
        return lit.atom not in self.init or lit.atom in self.false


def relaxed_reachability(task: Task) -> Reachability:
    init = task.problem.init
    true: set[Atom] = set(init)
    false: set[Atom] = set()
    pending = list(task.ground_actions())
    changed = True
    while changed:
        changed = False
        reach = Reachability(frozenset(true), frozenset(false), init)
        remaining = []
        for ga in pending:
            if ga.pos <= reach.true and all(a not in init or a in reach.false for a in ga.neg):
                if not (ga.add <= true and ga.delete <= false):
                    changed = True
                true |= ga.add
                false |= ga.delete
            else:
                remaining.append(ga)
        pending = remaining
    return Reachability(frozenset(true), frozenset(false), init)


@dataclass(frozen=True)
class Reason:
    sentence: str
    suggestion: Edit | None = None
    #: The action the suggestion changes.
    action: str = ""


@dataclass(frozen=True)
class GoalProblem:
    goal: Literal
    goal_sentence: str
    reasons: tuple[Reason, ...]


@dataclass(frozen=True)
class Explanation:
    unreachable: tuple[GoalProblem, ...]
    #: Set when every goal fact is reachable on its own but the planner found no plan.
    interference: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)

    def lines(self) -> list[str]:
        if self.interference:
            return [
                "Every goal fact can be reached on its own, but not all of them together: the "
                "taught actions undo each other. Check the effects, or add an action."
            ]
        out = []
        for problem in self.unreachable:
            out.append(f"'{problem.goal_sentence}' can never be made true:")
            out.extend(f"  - {r.sentence}" for r in problem.reasons)
        return out

    def suggestions(self) -> list[Edit]:
        return [edit for _, edit, _ in self.fixes()]

    def fixes(self) -> list[tuple[str, Edit, str]]:
        """Each suggested edit once: the action it changes, the edit, and the reason."""
        seen: list[tuple[str, Edit, str]] = []
        for problem in self.unreachable:
            for reason in problem.reasons:
                if reason.suggestion is None:
                    continue
                if all(edit != reason.suggestion for _, edit, _ in seen):
                    seen.append((reason.action, reason.suggestion, reason.sentence))
        return seen


def explain(
    task: Task,
    roles: Mapping[str, str] | None = None,
    max_reasons: int = 4,
    words: Words = NO_WORDS,
) -> Explanation:
    """Explain a task that has no plan (or none the planner found).

    `roles` maps a constant an operator is fixed to onto the role it played in the
    demonstrations, so a suggested generalisation names the parameter after it; `words`
    describe some objects in the sentences ("small")."""
    reach = relaxed_reachability(task)
    problems = []
    for goal in task.problem.goal:
        if reach.possible(goal):
            continue
        problems.append(
            GoalProblem(
                goal,
                literal_sentence(goal, task.objects, task.domain.vocabulary, words),
                tuple(_reasons(task, goal, reach, roles or {}, words)[:max_reasons]),
            )
        )
    return Explanation(tuple(problems), interference=not problems)


def _reasons(
    task: Task, goal: Literal, reach: Reachability, roles: Mapping[str, str], words: Words
) -> list[Reason]:
    vocab = task.domain.vocabulary
    objects = task.objects
    reasons: list[Reason] = []
    effect_kind = "add" if goal.positive else "delete"
    makers = [
        op
        for op in task.domain.operators
        if any(a.predicate == goal.atom.predicate for a in getattr(op, effect_kind))
    ]
    if not makers:
        what = "true" if goal.positive else "false"
        return [Reason(f"no taught action makes anything '{goal.atom.predicate}' {what}")]
    for op in makers:
        bindings = _bindings_achieving(op, goal.atom, effect_kind, task)
        if not bindings:
            reasons.append(_constant_mismatch(op, goal.atom, effect_kind, task, roles, words))
            continue
        failed = _failed_preconditions(op, bindings, reach)
        if not failed:
            continue
        for lifted, examples in failed.items():
            terms = {**objects, **op.param_types()}
            need = literal_sentence(lifted, terms, vocab, words)
            facts = [literal_sentence(g.negate(), objects, vocab, words) for g in examples[:2]]
            suggestion: Edit | None = RemovePrecondition(lifted)
            reasons.append(
                Reason(f"{op.name} needs '{need}'; {' and '.join(facts)}", suggestion, op.name)
            )
    return reasons or [Reason("the actions that could make it true never become applicable")]


def _bindings_achieving(
    op: Operator, goal: Atom, effect_kind: str, task: Task
) -> list[dict[str, str]]:
    """Groundings of `op` (as variable → object) whose effects include the goal atom."""
    vocab = task.domain.vocabulary
    objects = task.objects
    result = []
    for effect in getattr(op, effect_kind):
        if effect.predicate != goal.predicate:
            continue
        binding: dict[str, str] = {}
        matches = True
        for term, value in zip(effect.args, goal.args, strict=True):
            if not is_variable(term):
                matches = matches and term == value
            elif value in objects and vocab.is_subtype(objects[value], op.param_types()[term]):
                matches = matches and binding.setdefault(term, value) == value
            else:
                matches = False
        if not matches:
            continue
        for full in _complete(op, binding, task):
            result.append(full)
    return result


def _complete(op: Operator, partial: dict[str, str], task: Task) -> list[dict[str, str]]:
    bindings = [dict(partial)]
    for p in op.params:
        if p.variable in partial:
            continue
        bindings = [{**b, p.variable: o} for b in bindings for o in task.objects_of(p.type)]
    return bindings


def _failed_preconditions(
    op: Operator, bindings: Sequence[dict[str, str]], reach: Reachability
) -> dict[Literal, list[Literal]]:
    """Lifted preconditions that fail in every achieving grounding, with ground examples.

    Only preconditions that block *all* groundings explain the goal's unreachability; when
    different groundings fail on different preconditions, each is reported."""
    per_binding = []
    for binding in bindings:
        failed = {
            lit: lit.substitute(binding)
            for lit in op.preconditions
            if not reach.possible(lit.substitute(binding))
        }
        per_binding.append(failed)
    if any(not f for f in per_binding):
        return {}
    common = set(per_binding[0]).intersection(*per_binding[1:]) if per_binding else set()
    chosen = common or {next(iter(sorted(f))) for f in per_binding}
    result: dict[Literal, list[Literal]] = {}
    for lifted in sorted(chosen):
        examples = sorted({f[lifted] for f in per_binding if lifted in f})
        result[lifted] = examples
    return result


def _constant_mismatch(
    op: Operator,
    goal: Atom,
    effect_kind: str,
    task: Task,
    roles: Mapping[str, str],
    words: Words,
) -> Reason:
    vocab = task.domain.vocabulary
    objects = task.objects
    terms = {**objects, **op.param_types()}
    made = sorted(a for a in getattr(op, effect_kind) if a.predicate == goal.predicate)
    sentences = [sentence(a, terms, vocab, words) for a in made]
    clashing = sorted(
        {
            t
            for a in made
            for t, v in zip(a.args, goal.args, strict=True)
            if t != v and not is_variable(t)
        }
    )
    verb = "makes" if effect_kind == "add" else "ends"
    text = f"{op.name} only ever {verb} {quote_list(sentences)} true"
    if effect_kind == "delete":
        text = f"{op.name} only ever ends {quote_list(sentences)}"
    if not clashing:
        return Reason(text + "; the goal's objects are of the wrong type for it", action=op.name)
    constant = clashing[0]
    type_ = objects.get(constant, "object")
    name = roles.get(constant) or _param_name(op, type_)
    return Reason(
        f"{text}: it was taught with {phrase(constant, objects, vocab, words)} and is fixed to "
        "it; "
        f"generalise it to any {type_}",
        Lift(constant, name, type_),
        op.name,
    )


def _param_name(op: Operator, type_: str) -> str:
    taken = {p.name for p in op.params}
    name, i = type_, 2
    while name in taken:
        name, i = f"{type_}{i}", i + 1
    return name
