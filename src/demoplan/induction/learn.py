"""Operator induction: demonstrations → a lifted STRIPS operator.

Two policies:

* `changed` — the naive model users see first. Preconditions are the facts the demonstration
  used up (true before, false after); effects are the facts that changed. When the demonstration
  says which object was manipulated, only facts about that object count, so "the red block is on
  zone D" is a precondition and "zone D is now empty" is left out — exactly the model whose gaps
  the paper's scenarios uncover.
* `conservative` — safe, in the manner of SAM learning. Every literal over the operator's terms
  that held before every demonstration is a precondition (positive, negative, and inequality of
  parameters when allowed); effects are the changes. A plan made with it never asks for a step in
  a situation unlike every demonstration, so it cannot "teleport" a block or stack onto one.

Several demonstrations refine by intersection: a precondition survives only if it held in all of
them. Failed transitions are negative evidence: the learned operator must not apply where the
action failed.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from demoplan.errors import LearningError
from demoplan.induction.demonstration import Demonstration
from demoplan.induction.evidence import (
    AtomEvidence,
    candidate_atoms,
    evidence,
    literal_holds,
)
from demoplan.world.model import EQUALITY, Atom, Literal, Param, Vocabulary, is_variable
from demoplan.world.task import Domain, Operator


class Policy(Enum):
    CHANGED = "changed"
    CONSERVATIVE = "conservative"


POLICIES = {p.value: p for p in Policy}


@dataclass(frozen=True)
class Learned:
    """A learned operator, the constants it mentions (name → type), and what the learner
    noticed but could not express or chose to leave out."""

    operator: Operator
    constants: Mapping[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "constants", MappingProxyType(dict(self.constants)))


def learn_operator(
    demos: Sequence[Demonstration],
    vocabulary: Vocabulary,
    *,
    policy: Policy = Policy.CONSERVATIVE,
    lift: Collection[str] | None = None,
    name: str | None = None,
    params: Sequence[Param] | None = None,
    constants: Mapping[str, str] | None = None,
    negative_preconditions: bool = True,
    equality: bool = True,
) -> Learned:
    """Induce one operator from demonstrations of the same action.

    `lift` names the roles generalised to parameters (default: all); the others stay constants
    ("the red block", "zone D"). `params` fixes parameter types (e.g. from a domain skeleton);
    otherwise they are the objects' types. `constants` are domain constants that literals may
    mention besides the parameters.
    """
    successes = [d for d in demos if d.succeeded]
    failures = [d for d in demos if not d.succeeded]
    if not successes:
        action = demos[0].action if demos else name or "?"
        raise LearningError(
            f"no successful demonstration of '{action}': show the action succeeding at least once"
        )
    action = name or successes[0].action
    role_names = [r for r, _ in successes[0].roles]
    for d in demos:
        if [r for r, _ in d.roles] != role_names:
            raise LearningError(
                f"demonstrations of '{action}' disagree on the roles: {role_names} in "
                f"{successes[0].label()} but {[r for r, _ in d.roles]} in {d.label()}"
            )
    lifted = set(role_names if lift is None else lift)
    unknown = lifted - set(role_names)
    if unknown:
        raise LearningError(
            f"cannot lift {sorted(unknown)}: the roles of '{action}' are {role_names}"
        )

    kept = _kept_constants(successes, [r for r in role_names if r not in lifted], action)
    op_params = _parameters(successes, [r for r in role_names if r in lifted], vocabulary, params)
    terms: dict[str, str] = {**(constants or {}), **kept}
    terms.update({p.variable: p.type for p in op_params})
    skeleton = Operator(action, tuple(op_params))
    bindings = [d.binding(skeleton) for d in successes]

    atoms = candidate_atoms(vocabulary, terms, equality=equality)
    table = evidence(atoms, successes, bindings)
    focus = _focus(successes, lifted, kept) if policy is Policy.CHANGED else None
    notes: list[str] = []

    preconditions = _preconditions(table, policy, focus, negative_preconditions)
    if policy is Policy.CONSERVATIVE:
        notes += _generalise_attributes(preconditions, successes, bindings, op_params, vocabulary)
    rivals = _rivals(atoms, bindings)
    candidates = {a for a, e in table.items() if e.always_added and _about(a, focus)}
    add = _unambiguous(candidates, _added(successes, bindings), rivals, preconditions)
    delete = _deletes(table, add, successes, bindings, focus)
    # Where the demonstrations cannot tell two deletes apart, both are kept: a model that
    # forgets a delete believes a fact that is gone, which is what safety forbids.
    delete = _unambiguous(
        delete, _removed(successes, bindings), rivals, preconditions, keep_undecided=True
    )
    operator = Operator(action, tuple(op_params), frozenset(preconditions), add, delete)

    notes += _unexplained_changes(operator, successes, bindings, focus)
    if failures:
        operator, failure_notes = _use_failures(operator, table, failures, negative_preconditions)
        notes += failure_notes
    used = operator.constants()
    return Learned(operator, {c: t for c, t in terms.items() if c in used}, tuple(notes))


def _kept_constants(
    demos: Sequence[Demonstration], kept_roles: Sequence[str], action: str
) -> dict[str, str]:
    kept: dict[str, str] = {}
    for role in kept_roles:
        objects = {d.role_map[role] for d in demos}
        if len(objects) > 1:
            raise LearningError(
                f"role '{role}' of '{action}' is {sorted(objects)} in different demonstrations; "
                f"lift it to a parameter to learn from all of them"
            )
        obj = objects.pop()
        kept[obj] = demos[0].objects[obj]
    return kept


def _parameters(
    demos: Sequence[Demonstration],
    lifted_roles: Sequence[str],
    vocabulary: Vocabulary,
    given: Sequence[Param] | None,
) -> list[Param]:
    if given is not None:
        by_name = {p.name: p for p in given}
        return [by_name[r] for r in lifted_roles if r in by_name]
    params = []
    for role in lifted_roles:
        types = [d.objects[d.role_map[role]] for d in demos]
        params.append(Param(role, _common_type(types, vocabulary)))
    return params


def _common_type(types: Sequence[str], vocabulary: Vocabulary) -> str:
    common = vocabulary.ancestors(types[0])
    for t in types[1:]:
        ancestors = set(vocabulary.ancestors(t))
        common = tuple(a for a in common if a in ancestors)
    return common[0]


def _focus(demos: Sequence[Demonstration], lifted: set[str], kept: Mapping[str, str]) -> str | None:
    """The term standing for the manipulated object, when every demonstration names it."""
    roles = {d.manipulated for d in demos}
    if len(roles) != 1 or None in roles:
        return None
    role = roles.pop()
    assert role is not None
    return f"?{role}" if role in lifted else demos[0].role_map[role]


def _about(atom: Atom, focus: str | None) -> bool:
    return focus is None or focus in atom.args


def _preconditions(
    table: Mapping[Atom, AtomEvidence],
    policy: Policy,
    focus: str | None,
    negative: bool,
) -> set[Literal]:
    pre: set[Literal] = set()
    for atom, ev in table.items():
        if policy is Policy.CHANGED:
            # The facts the action used up: true before and gone after, every time.
            if atom.predicate != EQUALITY and ev.deleted == ev.demos and _about(atom, focus):
                pre.add(Literal(atom, True))
            continue
        if ev.held_before == ev.demos:
            pre.add(Literal(atom, True))
        elif ev.held_before == 0 and (negative or atom.predicate == EQUALITY):
            pre.add(Literal(atom, False))
    return pre


def _generalise_attributes(
    preconditions: set[Literal],
    demos: Sequence[Demonstration],
    bindings: Sequence[Mapping[str, str]],
    params: Sequence[Param],
    vocabulary: Vocabulary,
) -> list[str]:
    """Drop, in place, the conditions on an attribute (colour, shape, size) of a parameter
    that the demonstrations showed with two values or more.

    An object has one value per attribute, so a red and a blue demonstration leave "not green,
    not yellow …" as conditions held in every demonstration: one demonstration per colour
    would be needed. Two values shown say the attribute does not matter to the action; every
    other condition stays as safe as before.

    A size is never seen alone, only compared (`smaller`). A parameter was shown in two sizes
    when it was two objects one of which a demonstration saw smaller than the other; then its
    comparisons with every other term are dropped too: "the disc is smaller than the disc
    below" held in every lesson, but so would any rule the lessons happened to follow. It is a
    guess, which a refused or failed step corrects (the diagnosis proposes the comparison
    back)."""
    values: dict[str, list[str]] = {}
    comparisons: dict[str, list[str]] = {}
    for predicate in vocabulary.predicates.values():
        if predicate.family:
            kind = values if predicate.arity == 1 else comparisons
            kind.setdefault(predicate.family, []).append(predicate.name)
    notes = []
    for param in params:
        var = param.variable
        shown_objects = sorted({binding[var] for binding in bindings})
        for family in sorted(values.keys() | comparisons.keys()):
            shown = sorted(
                {
                    value
                    for demo, binding in zip(demos, bindings, strict=True)
                    for value in values.get(family, ())
                    if Atom(value, (binding[var],)) in demo.pre
                }
            )
            compared = comparisons.get(family, ())
            differ = _told_apart(shown_objects, compared, demos)
            if len(shown) < 2 and differ is None:
                continue
            names = set(values.get(family, ())) | set(compared)
            # A comparison of a term with itself ("not smaller than itself") says nothing.
            dropped = {
                lit
                for lit in preconditions
                if lit.atom.predicate in names
                and var in lit.atom.args
                and len(set(lit.atom.args)) == len(lit.atom.args)
            }
            preconditions -= dropped
            what = " and ".join(shown) if len(shown) >= 2 else differ
            note = f"the {family} of {var} does not matter: the demonstrations showed {what}"
            compared_away = sorted(str(lit) for lit in dropped if lit.atom.predicate in compared)
            if compared_away:
                # Comparisons may be the rule itself: say which, for a person to add back.
                note += f"; dropped: {', '.join(compared_away)}"
            notes.append(note)
    return notes


def _told_apart(
    objects: Sequence[str], comparisons: Collection[str], demos: Sequence[Demonstration]
) -> str | None:
    """How the demonstrations tell two of the objects apart by a comparison (one smaller than
    the other), or None."""
    for demo in demos:
        for atom in sorted(demo.pre):
            if (
                atom.predicate in comparisons
                and atom.args[0] != atom.args[1]
                and set(atom.args) <= set(objects)
            ):
                a, b = atom.args
                return f"{a} and {b}, told apart by {atom}"
    return None


def _deletes(
    table: Mapping[Atom, AtomEvidence],
    add: frozenset[Atom],
    demos: Sequence[Demonstration],
    bindings: Sequence[Mapping[str, str]],
    focus: str | None,
) -> frozenset[Atom]:
    """Atoms deleted by at least one demonstration and false after every other one — unless an
    add effect grounds to the same atom there (PDDL applies adds last, so the add wins). With
    repeated arguments, `(move room1 room1)` deletes and re-adds `(at-robby room1)`."""
    deletes = set()
    for atom, ev in table.items():
        if atom.predicate == EQUALITY or not ev.deleted or not _about(atom, focus):
            continue
        consistent = True
        for demo, binding in zip(demos, bindings, strict=True):
            ground = atom.substitute(binding)
            re_added = any(a.substitute(binding) == ground for a in add)
            consistent = consistent and (ground not in demo.post or re_added)
        if consistent:
            deletes.add(atom)
    return frozenset(deletes)


#: For each demonstration, the other candidate atoms that ground to the same fact as an atom.
Rivals = list[dict[Atom, frozenset[Atom]]]
Changed = Callable[[int, Atom], bool]


def _rivals(atoms: Sequence[Atom], bindings: Sequence[Mapping[str, str]]) -> Rivals:
    """Where a demonstration binds one object to two parameters, atoms over those parameters
    ground to the same fact: a change of that fact is evidence for each of them alike."""
    out: Rivals = []
    for binding in bindings:
        by_fact: dict[Atom, list[Atom]] = {}
        for atom in atoms:
            if atom.predicate != EQUALITY:
                by_fact.setdefault(atom.substitute(binding), []).append(atom)
        out.append(
            {
                a: frozenset(group) - {a}
                for group in by_fact.values()
                if len(group) > 1
                for a in group
            }
        )
    return out


def _added(demos: Sequence[Demonstration], bindings: Sequence[Mapping[str, str]]) -> Changed:
    def added(k: int, atom: Atom) -> bool:
        fact = atom.substitute(bindings[k])
        return fact in demos[k].post and fact not in demos[k].pre

    return added


def _removed(demos: Sequence[Demonstration], bindings: Sequence[Mapping[str, str]]) -> Changed:
    def removed(k: int, atom: Atom) -> bool:
        fact = atom.substitute(bindings[k])
        return fact in demos[k].pre and fact not in demos[k].post

    return removed


def _unambiguous(
    effects: Collection[Atom],
    changed: Changed,
    rivals: Rivals,
    preconditions: Collection[Literal],
    keep_undecided: bool = False,
) -> frozenset[Atom]:
    """The effects that the demonstrations attribute to them, not to a rival lifting.

    An effect seen changing where no other candidate grounds to the same fact is kept. One seen
    changing only where a rival candidate shares its fact is dropped when a rival is seen
    changing on its own (that lifting explains it: an effect that never happens would be learned
    otherwise). When no lifting is told apart anywhere, an add effect is kept only if the
    preconditions make it ground like every rival (`?x = ?y`), so the model never applies where
    they differ; with `keep_undecided` (deletes) it is kept. Rivals the demonstrations already
    rule out (not candidates) explain nothing."""
    demos = range(len(rivals))
    candidates = set(effects)
    clean = {a for a in candidates if any(changed(k, a) and a not in rivals[k] for k in demos)}
    kept = set(clean)
    for atom in candidates - clean:
        # Rivals that other demonstrations rule out as effects explain nothing.
        others = {
            r for k in demos if changed(k, atom) for r in rivals[k].get(atom, ()) if r in candidates
        }
        if others & clean:
            continue
        if keep_undecided or all(_forced_equal(atom, o, preconditions) for o in others):
            kept.add(atom)
    return frozenset(kept)


def _forced_equal(a: Atom, b: Atom, preconditions: Collection[Literal]) -> bool:
    """Whether the preconditions make two atoms of the same predicate ground alike."""
    for x, y in zip(a.args, b.args, strict=True):
        if x == y:
            continue
        if not (is_variable(x) and is_variable(y)):
            return False
        if Literal(Atom(EQUALITY, tuple(sorted((x, y)))), True) not in preconditions:
            return False
    return True


def _unexplained_changes(
    op: Operator,
    demos: Sequence[Demonstration],
    bindings: Sequence[Mapping[str, str]],
    focus: str | None,
) -> list[str]:
    notes = []
    for demo, binding in zip(demos, bindings, strict=True):
        ground = op.ground([binding[p.variable] for p in op.params])
        for atom in sorted(demo.added - ground.add):
            notes.append(_change_note(demo, atom, "became true", focus, binding))
        for atom in sorted(demo.deleted - ground.delete):
            notes.append(_change_note(demo, atom, "stopped being true", focus, binding))
    return sorted(set(notes))


def _change_note(
    demo: Demonstration, atom: Atom, what: str, focus: str | None, binding: Mapping[str, str]
) -> str:
    named = set(binding.values())
    outsiders = [a for a in atom.args if a not in named and not is_variable(a)]
    if focus is not None:
        return f"{atom} {what} in {demo.label()}; left out: it is not about the manipulated object"
    if outsiders:
        return (
            f"{atom} {what} in {demo.label()}, but {', '.join(outsiders)} is not an argument "
            "of the action, so no effect can express it"
        )
    return f"{atom} {what} in {demo.label()} but not in every demonstration, so it is no effect"


def _use_failures(
    op: Operator,
    table: Mapping[Atom, AtomEvidence],
    failures: Sequence[Demonstration],
    negative: bool,
) -> tuple[Operator, list[str]]:
    """Make the operator inapplicable where the action was seen to fail.

    A literal that held before every success and was false before the failure explains it;
    the highest-ranked such literal is added. With the conservative policy every such literal is
    already a precondition, so a failure the model still allows cannot be explained by the
    vocabulary at all, and is reported.
    """
    notes = []
    pre = set(op.preconditions)
    for demo in failures:
        binding = demo.binding(op)
        current = Operator(op.name, op.params, frozenset(pre), op.add, op.delete)
        ground = current.ground([binding[p.variable] for p in op.params])
        if not ground.applicable(demo.pre):
            continue
        explaining = [
            lit
            for lit in _always_held(table, negative)
            if lit not in pre and not literal_holds(lit, binding, demo.pre)
        ]
        if not explaining:
            notes.append(
                f"{demo.label()} failed although every learned precondition held; no literal of "
                "the vocabulary tells it apart from the successes"
            )
            continue
        pre.add(explaining[0])
        notes.append(f"{demo.label()} failed: added precondition {explaining[0]}")
    return Operator(op.name, op.params, frozenset(pre), op.add, op.delete), notes


def _always_held(table: Mapping[Atom, AtomEvidence], negative: bool) -> list[Literal]:
    """Literals true before every success, most specific (more variables) and positive first."""
    held = [Literal(a, True) for a, e in table.items() if e.held_before == e.demos]
    if negative:
        held += [Literal(a, False) for a, e in table.items() if e.held_before == 0]
    return sorted(held, key=lambda lit: (-_variables(lit.atom), not lit.positive, lit))


def _variables(atom: Atom) -> int:
    return sum(is_variable(a) for a in set(atom.args))


@dataclass(frozen=True)
class LearnedDomain:
    domain: Domain
    notes: tuple[str, ...]
    #: Skeleton actions left out of the domain: no demonstration showed them succeeding, or
    #: the effects learned were empty (nothing changed), which would be an action doing nothing.
    unlearned: tuple[str, ...]
    #: Why each action of `unlearned` was left out, in a sentence.
    reasons: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "reasons", MappingProxyType(dict(self.reasons)))


def learn_domain(
    skeleton: Domain, demos: Sequence[Demonstration], policy: Policy = Policy.CONSERVATIVE
) -> LearnedDomain:
    """Learn every action of a skeleton (types, predicates, parameter-only actions) from
    demonstrations, honouring the skeleton's requirements: without `:negative-preconditions`
    only positive preconditions are learned, without `:equality` no inequalities."""
    reqs = skeleton.declared_requirements
    operators: list[Operator] = []
    notes: list[str] = []
    unlearned: list[str] = []
    reasons: dict[str, str] = {}
    for op in skeleton.operators:
        mine = [d for d in demos if d.action.lower() == op.name.lower()]
        if not any(d.succeeded for d in mine):
            unlearned.append(op.name)
            reasons[op.name] = "no demonstration shows it succeeding"
            continue
        learned = learn_operator(
            mine,
            skeleton.vocabulary,
            policy=policy,
            name=op.name,
            params=op.params,
            constants=skeleton.constants,
            negative_preconditions="negative-preconditions" in reqs,
            equality="equality" in reqs,
        )
        notes.extend(learned.notes)
        if not (learned.operator.add or learned.operator.delete):
            unchanged = [d for d in mine if d.succeeded and d.pre == d.post]
            unlearned.append(op.name)
            reasons[op.name] = (
                f"its effects came out empty: nothing changed in {len(unchanged)} of its "
                f"{sum(d.succeeded for d in mine)} successful demonstration(s)"
                + (f" (first: {unchanged[0].label()})" if unchanged else "")
            )
            continue
        operators.append(learned.operator)
    domain = Domain(skeleton.name, skeleton.vocabulary, tuple(operators), skeleton.constants)
    return LearnedDomain(domain, tuple(notes), tuple(unlearned), reasons)
