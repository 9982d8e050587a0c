"""Why an executed step did not do what the model predicted, and what to change.

The demonstrations are the evidence. A literal that held before every successful demonstration
but not before this step is a likely missing precondition ("zone A was empty every time you
showed me, but not here"). A change every demonstration showed but the model lacks is a missing
effect. A predicted change that did not happen is a wrong effect — unless the demonstrations all
showed it, in which case the context, not the effect, is to blame. Each suggestion carries the
edit that applies it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

from demoplan.induction.demonstration import Demonstration
from demoplan.induction.edits import (
    AddEffect,
    AddPrecondition,
    Edit,
    RemoveEffect,
    RemovePrecondition,
)
from demoplan.induction.evidence import AtomEvidence, candidate_atoms, evidence
from demoplan.world.language import NO_WORDS, Words, literal_sentence, negate, sentence
from demoplan.world.model import EQUALITY, Atom, Literal, State, Vocabulary, is_variable
from demoplan.world.task import Operator


class SuggestionKind(Enum):
    MISSING_PRECONDITION = "missing precondition"
    MISSING_EFFECT = "missing effect"
    WRONG_EFFECT = "wrong effect"
    OVER_SPECIFIC = "over-specific precondition"


@dataclass(frozen=True)
class Suggestion:
    kind: SuggestionKind
    edit: Edit
    #: The literal as the user reads it, e.g. "zone A is empty".
    sentence: str
    reason: str
    score: float

    def line(self) -> str:
        return f"{self.kind.value}: '{self.sentence}' — {self.reason}"


@dataclass(frozen=True)
class Diagnosis:
    step: str
    #: The step's own effects did not all happen: it failed. Otherwise only facts the model
    #: does not speak about changed (side effects it has not learned).
    failed: bool
    #: Predicted facts that were not observed, and observed changes nobody predicted, as sentences.
    expected_not_observed: tuple[str, ...]
    unexpected: tuple[str, ...]
    suggestions: tuple[Suggestion, ...]
    #: The person refused the step ("not allowed"): nothing was observed, the model allowed
    #: something the person does not.
    refused: bool = False

    @property
    def mismatch(self) -> bool:
        return bool(self.expected_not_observed or self.unexpected)

    def lines(self) -> list[str]:
        if self.refused:
            out = [f"{self.step} is not allowed, you said; the model allows it."]
            if not self.suggestions:
                out.append(
                    "  No condition that held every time the action was shown or done fails "
                    "here, so none can be proposed: add the condition that forbids this step "
                    "to the action yourself."
                )
        elif self.failed:
            out = [f"{self.step} failed:"]
            out += [f"  expected {s}, but it is not so" for s in self.expected_not_observed]
            out += [f"  unexpected: {s}" for s in self.unexpected]
        else:
            changes = [negate(s) for s in self.expected_not_observed] + list(self.unexpected)
            out = [f"{self.step} worked; it also changed what the model does not predict:"]
            out += [f"  {s}" for s in changes]
        if self.suggestions:
            out.append("Suggested changes, most likely first:")
            out += [f"  {i}. {s.line()}" for i, s in enumerate(self.suggestions, 1)]
        return out


def diagnose(
    op: Operator,
    args: Sequence[str],
    pre: State,
    predicted: State,
    observed: State,
    demos: Sequence[Demonstration],
    vocabulary: Vocabulary,
    objects: Mapping[str, str],
    negative: bool = True,
    words: Words = NO_WORDS,
) -> Diagnosis:
    """Compare a step's predicted and observed outcome against the action's demonstrations.

    `objects` maps every object of the scene (and the operator's constants) to its type;
    `words` describe some of them in the sentences ("small")."""
    binding = {p.variable: a for p, a in zip(op.params, args, strict=True)}
    terms, table = _evidence_table(op, demos, vocabulary, objects)
    step = f"({' '.join((op.name, *args))})"
    missed = sorted(predicted - observed)
    surprising = sorted(observed - predicted)
    blame = _blame(pre, predicted, observed)

    suggestions: list[Suggestion] = []
    suggestions += _missing_preconditions(
        op, table, binding, pre, terms, vocabulary, blame, negative
    )
    suggestions += _missing_effects(op, table, binding, pre, observed, terms, vocabulary)
    suggestions += _wrong_effects(op, table, binding, observed, terms, vocabulary)
    suggestions += over_specific_preconditions(op, table, terms, vocabulary)
    ground = op.ground(list(args))
    failed = not ground.effects_hold(observed)
    if not failed:
        # The step did what it should; only what it also changed is news to the model.
        suggestions = [s for s in suggestions if s.kind is SuggestionKind.MISSING_EFFECT]
    suggestions.sort(key=lambda s: (-s.score, s.kind.value, s.sentence))
    return Diagnosis(
        step=step,
        failed=failed,
        expected_not_observed=tuple(sentence(a, objects, vocabulary, words) for a in missed),
        unexpected=tuple(sentence(a, objects, vocabulary, words) for a in surprising),
        suggestions=tuple(suggestions),
    )


def diagnose_refusal(
    op: Operator,
    args: Sequence[str],
    pre: State,
    demos: Sequence[Demonstration],
    vocabulary: Vocabulary,
    objects: Mapping[str, str],
    negative: bool = True,
) -> Diagnosis:
    """A step the person refused ("not allowed") in the state `pre` it would start from: the
    conditions that held every time the action was shown or done, but not here, each a
    suggestion. Nothing was observed, so every object of the step is equally to blame."""
    binding = {p.variable: a for p, a in zip(op.params, args, strict=True)}
    terms, table = _evidence_table(op, demos, vocabulary, objects)
    blame = dict.fromkeys(args, 1.0)
    suggestions = _missing_preconditions(
        op, table, binding, pre, terms, vocabulary, blame, negative
    )
    suggestions.sort(key=lambda s: (-s.score, s.kind.value, s.sentence))
    return Diagnosis(
        step=f"({' '.join((op.name, *args))})",
        failed=False,
        expected_not_observed=(),
        unexpected=(),
        suggestions=tuple(suggestions),
        refused=True,
    )


def _evidence_table(
    op: Operator,
    demos: Sequence[Demonstration],
    vocabulary: Vocabulary,
    objects: Mapping[str, str],
) -> tuple[dict[str, str], dict[Atom, AtomEvidence]]:
    """The operator's terms (its constants and parameters, with their types) and what the
    successful demonstrations and steps say of every literal over them."""
    terms = {c: objects[c] for c in op.constants() if c in objects}
    terms.update(op.param_types())
    successes = [d for d in demos if d.succeeded]
    table = evidence(
        candidate_atoms(vocabulary, terms), successes, [d.binding(op) for d in successes]
    )
    return terms, table


#: Attributes that change what the physics does with an object (what can stand on it): of
#: two conditions that explain a failure equally, one on these comes first. A colour never
#: made a block slide off.
PHYSICAL_FAMILIES = frozenset({"shape", "size"})


def _blame(pre: State, predicted: State, observed: State) -> dict[str, float]:
    """How much each object is to blame for the step's outcome: the share of the changes the
    model predicted about it that did not happen (1 when there were none, but it changed
    unexpectedly). When a block set down on a roof slides off, the block's own predicted
    changes (it left its zone) happened, the roof's (something on it) did not: a missing
    condition is likelier to be about the roof."""
    predicted_changes = (predicted - pre) | (pre - predicted)
    unexpected = (observed - predicted) | (predicted - observed)
    counts: dict[str, list[int]] = {}
    for atom in predicted_changes:
        for arg in set(atom.args):
            tally = counts.setdefault(arg, [0, 0])
            tally[0] += 1
            tally[1] += (atom in observed) != (atom in predicted)
    blame = {arg: failed / total for arg, (total, failed) in counts.items()}
    for atom in unexpected - predicted_changes:
        for arg in atom.args:
            blame.setdefault(arg, 1.0)
    return blame


def _missing_preconditions(
    op: Operator,
    table: Mapping[Atom, AtomEvidence],
    binding: Mapping[str, str],
    pre: State,
    terms: Mapping[str, str],
    vocabulary: Vocabulary,
    blame: Mapping[str, float],
    negative: bool,
) -> list[Suggestion]:
    out = []
    for atom, ev in table.items():
        if ev.demos == 0:
            continue
        for positive in (True, False) if negative or atom.predicate == EQUALITY else (True,):
            lit = Literal(atom, positive)
            always = ev.held_before == ev.demos if positive else ev.held_before == 0
            if not always or lit in op.preconditions:
                continue
            if lit.substitute(binding).holds(pre):
                continue
            ground = atom.substitute(binding)
            relevance = sum(blame.get(a, 0.0) for a in ground.args) / max(1, len(ground.args))
            predicate = vocabulary.predicates.get(atom.predicate)
            if predicate is not None and predicate.family in PHYSICAL_FAMILIES:
                relevance += 0.05
            out.append(
                Suggestion(
                    SuggestionKind.MISSING_PRECONDITION,
                    AddPrecondition(lit),
                    literal_sentence(lit, terms, vocabulary),
                    f"it held every time the action was shown or done ({ev.demos}), but not "
                    "before this step",
                    2.0 + relevance + (0.1 if positive else 0.0),
                )
            )
    return out


def _missing_effects(
    op: Operator,
    table: Mapping[Atom, AtomEvidence],
    binding: Mapping[str, str],
    pre: State,
    observed: State,
    terms: Mapping[str, str],
    vocabulary: Vocabulary,
) -> list[Suggestion]:
    out = []
    for atom, ev in table.items():
        ground = atom.substitute(binding)
        if atom.predicate == EQUALITY:
            continue
        if ev.always_added and atom not in op.add:
            seen_now = ground in observed and ground not in pre
            lit = Literal(atom, True)
        elif ev.always_deleted and atom not in op.delete:
            seen_now = ground in pre and ground not in observed
            lit = Literal(atom, False)
        else:
            continue
        now = ", and here too" if seen_now else ""
        out.append(
            Suggestion(
                SuggestionKind.MISSING_EFFECT,
                AddEffect(lit),
                literal_sentence(lit, terms, vocabulary),
                f"it changed every time the action was shown or done ({ev.demos}){now}, but "
                "the model does not predict it",
                1.5 + (0.3 if seen_now else 0.0),
            )
        )
    return out


def _wrong_effects(
    op: Operator,
    table: Mapping[Atom, AtomEvidence],
    binding: Mapping[str, str],
    observed: State,
    terms: Mapping[str, str],
    vocabulary: Vocabulary,
) -> list[Suggestion]:
    out = []
    for lit in sorted(op.effects()):
        ground = lit.substitute(binding)
        if ground.holds(observed):
            continue
        ev = table.get(lit.atom)
        shown = ev is not None and (ev.always_added if lit.positive else ev.always_deleted)
        reason = (
            "did not happen here, though it happened in every demonstration: a missing "
            "precondition is the likelier cause"
            if shown
            else "did not happen here, and the demonstrations do not all show it"
        )
        out.append(
            Suggestion(
                SuggestionKind.WRONG_EFFECT,
                RemoveEffect(lit),
                literal_sentence(lit, terms, vocabulary),
                reason,
                0.5 if shown else 1.8,
            )
        )
    return out


def over_specific_preconditions(
    op: Operator,
    table: Mapping[Atom, AtomEvidence],
    terms: Mapping[str, str],
    vocabulary: Vocabulary,
) -> list[Suggestion]:
    """Preconditions about one property of a single object (its colour, say) that every
    demonstration happened to share; they keep the action from applying to other objects."""
    out = []
    for lit in sorted(op.preconditions):
        atom = lit.atom
        if lit.is_equality or len(atom.args) != 1 or not lit.positive:
            continue
        ev = table.get(atom)
        if ev is None or ev.added or ev.deleted:
            continue
        fixed = "" if is_variable(atom.args[0]) else " of a fixed object"
        out.append(
            Suggestion(
                SuggestionKind.OVER_SPECIFIC,
                RemovePrecondition(lit),
                literal_sentence(lit, terms, vocabulary),
                f"true in every demonstration{fixed} but never changed by the action: it may be "
                "incidental and stops the action applying to other objects",
                0.3,
            )
        )
    return out
