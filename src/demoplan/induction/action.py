"""An action as a person teaches it: demonstrations, the roles generalised, and their changes.

The operator is derived, never stored: it is learned from the demonstrations with the roles
generalised so far, then the person's changes are applied in order. Changes are kept in *role
form* — a condition about "zone A" where A played the role `to` is kept as one about `?to` — so
they survive a later generalisation and a new demonstration (which relearns the operator).
Undo and redo move changes between two stacks; nothing is changed in place.

The robot's own steps that did what the model predicted are kept as `executions`: evidence, like
the demonstrations, for proposals and diagnoses ("the block was blue when it worked"), but never
learned from — only the person's demonstrations teach. Steps the person refused ("not allowed")
are kept as `refusals`: failed transitions, which the model is checked against (a note says when
it still allows one) but which change it only through a condition the person accepts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from demoplan.errors import LearningError, ModelError
from demoplan.induction.demonstration import Demonstration
from demoplan.induction.edits import (
    AddEffect,
    AddPrecondition,
    RemoveEffect,
    RemovePrecondition,
    Rename,
)
from demoplan.induction.learn import Policy, learn_operator
from demoplan.induction.proposals import Proposal, proposals
from demoplan.world.language import literal_sentence, phrase
from demoplan.world.model import ROOT_TYPE, Literal, State, Vocabulary, check_name
from demoplan.world.serialize import literal_from_json, literal_to_json
from demoplan.world.task import Operator


@dataclass(frozen=True)
class Generalise:
    """Let a role be any object of its type ("this red block" → "any block")."""

    role: str

    def describe(self) -> str:
        return f"generalise ?{self.role}"


@dataclass(frozen=True)
class Specialise:
    """Fix a role to the object it was in every demonstration ("any block" → "this red block")."""

    role: str

    def describe(self) -> str:
        return f"fix ?{self.role} to the demonstrated object"


LiteralChange = AddPrecondition | RemovePrecondition | AddEffect | RemoveEffect
Change = LiteralChange | Generalise | Specialise | Rename


@dataclass(frozen=True)
class ActionModel:
    """The operator an action stands for now, the constants it mentions, and what the learner
    and the replayed changes had to say."""

    operator: Operator
    constants: Mapping[str, str]
    #: What the learner noticed (facts it left out, and why), for experts.
    notes: tuple[str, ...] = ()
    #: The person's changes that no longer apply (after a new demonstration, say).
    skipped: tuple[str, ...] = ()


@dataclass(frozen=True)
class TaughtAction:
    name: str
    demonstrations: tuple[Demonstration, ...]
    policy: Policy = Policy.CHANGED
    #: Roles generalised when the action was taught; `Generalise`/`Specialise` change this.
    generalised: frozenset[str] = frozenset()
    changes: tuple[Change, ...] = ()
    #: Undone changes, the most recently undone last.
    undone: tuple[Change, ...] = ()
    executions: tuple[Demonstration, ...] = ()
    refusals: tuple[Demonstration, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name, "action")
        if not self.demonstrations:
            raise LearningError(f"action '{self.name}' needs at least one demonstration")
        unknown = set(self.generalised) - set(self.roles)
        if unknown:
            raise LearningError(
                f"cannot generalise {sorted(unknown)}: the roles of '{self.name}' are "
                f"{', '.join(self.roles)}"
            )

    # -- what it is now ---------------------------------------------------------------------

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(r for r, _ in self.demonstrations[0].roles)

    @property
    def lifted(self) -> frozenset[str]:
        roles = set(self.generalised)
        for change in self.changes:
            if isinstance(change, Generalise):
                roles.add(change.role)
            elif isinstance(change, Specialise):
                roles.discard(change.role)
        return frozenset(roles)

    @property
    def current_name(self) -> str:
        names = [c.name for c in self.changes if isinstance(c, Rename)]
        return names[-1] if names else self.name

    @property
    def evidence(self) -> tuple[Demonstration, ...]:
        return self.demonstrations + self.executions

    def fixed_objects(self) -> dict[str, str]:
        """Each role not generalised, and the object it is in every demonstration."""
        fixed = {}
        for role in self.roles:
            if role in self.lifted:
                continue
            objects = {d.role_map[role] for d in self.demonstrations}
            if len(objects) == 1:
                fixed[role] = objects.pop()
        return fixed

    def model(self, vocabulary: Vocabulary) -> ActionModel:
        learned = learn_operator(
            self.demonstrations,
            vocabulary,
            policy=self.policy,
            lift=self.lifted,
            name=self.name,
        )
        op = learned.operator
        skipped: list[str] = []
        to_terms = {f"?{r}": obj for r, obj in self.fixed_objects().items()}
        for change in self.changes:
            if isinstance(change, LiteralChange):
                edit = replace(change, literal=change.literal.substitute(to_terms))
                try:
                    op = edit.apply(op)
                except ModelError as exc:
                    skipped.append(f"'{change.describe()}' no longer applies: {exc}")
        op = op.renamed(self.current_name)
        objects = {o: t for d in self.demonstrations for o, t in d.objects.items()}
        constants = {c: objects.get(c, learned.constants.get(c, "")) for c in op.constants()}
        notes = list(learned.notes)
        for refused in self.refusals:
            binding = refused.binding(op)  # refuses roles that are not the action's
            args = [binding[p.variable] for p in op.params]
            if op.ground(args).applicable(refused.pre):
                notes.append(
                    f"({op.name} {' '.join(args)}) was refused by the person, but the action "
                    "still allows it"
                )
        return ActionModel(op, constants, tuple(notes), tuple(skipped))

    def operator(self, vocabulary: Vocabulary) -> Operator:
        return self.model(vocabulary).operator

    def proposals(self, vocabulary: Vocabulary) -> list[Proposal]:
        """Every condition over the action's terms, with whether it held in all, some or none
        of the demonstrations and of the robot's own successful steps."""
        model = self.model(vocabulary)
        return proposals(model.operator, self.evidence, vocabulary, model.constants)

    def terms(self, vocabulary: Vocabulary) -> dict[str, str]:
        """The objects and variables the action's sentences speak of, with their types."""
        model = self.model(vocabulary)
        return {**model.constants, **model.operator.param_types()}

    # -- changing it ----------------------------------------------------------------------

    def change(self, change: Change, vocabulary: Vocabulary) -> TaughtAction:
        """The action with one more change; refused when it does not apply or changes nothing."""
        self._check_role(change)
        if isinstance(change, LiteralChange):
            change = replace(change, literal=self.role_form(change.literal))
        before = self.model(vocabulary).operator
        changed = replace(self, changes=(*self.changes, change), undone=())
        after = changed.model(vocabulary)  # raises when the change cannot be learned
        if len(after.skipped) > len(self.model(vocabulary).skipped):
            raise ModelError(f"the change {after.skipped[-1]}")
        if after.operator == before:
            raise ModelError(f"{before.name} is like that already: nothing to change")
        return changed

    def undo(self) -> tuple[TaughtAction, Change]:
        if not self.changes:
            raise ModelError(f"nothing to undo: {self.current_name} is as it was taught")
        last = self.changes[-1]
        return replace(self, changes=self.changes[:-1], undone=(*self.undone, last)), last

    def redo(self) -> tuple[TaughtAction, Change]:
        if not self.undone:
            raise ModelError(f"nothing to redo for {self.current_name}")
        again = self.undone[-1]
        return replace(self, changes=(*self.changes, again), undone=self.undone[:-1]), again

    def with_demonstration(
        self, demo: Demonstration, vocabulary: Vocabulary | None = None
    ) -> TaughtAction:
        """Another demonstration of the same action: the operator is relearned from all of them
        and the person's changes are applied again. A role may show an object of another kind
        than before (a roof where a cube was) when both are kinds of one type of the
        `vocabulary` (blocks): the role becomes that type."""
        if [r for r, _ in demo.roles] != list(self.roles):
            raise LearningError(
                f"this demonstration has the roles {[r for r, _ in demo.roles]}, but "
                f"{self.current_name} has {list(self.roles)}: teach it as an action of its own"
            )
        for role in self.roles:
            before = {d.objects[d.role_map[role]] for d in self.demonstrations}
            now = demo.objects[demo.role_map[role]]
            if now not in before and not _kin(vocabulary, now, before):
                raise LearningError(
                    f"in this demonstration ?{role} is a {now}, in the earlier ones a "
                    f"{', '.join(sorted(before))}: teach it as an action of its own"
                )
        return replace(self, demonstrations=(*self.demonstrations, demo))

    def with_execution(self, step: Demonstration) -> TaughtAction:
        return replace(self, executions=(*self.executions, step))

    def with_refusal(self, step: Demonstration) -> TaughtAction:
        return replace(self, refusals=(*self.refusals, step))

    def without_refusals(self) -> TaughtAction:
        return replace(self, refusals=())

    def execution(
        self,
        args: Sequence[str],
        vocabulary: Vocabulary,
        pre: State,
        post: State,
        objects: Mapping[str, str],
    ) -> Demonstration:
        """A step the robot performed, as evidence in the roles of the demonstrations."""
        return self._transition(args, vocabulary, pre, post, objects, "performed by the robot")

    def refusal(
        self, args: Sequence[str], vocabulary: Vocabulary, pre: State, objects: Mapping[str, str]
    ) -> Demonstration:
        """A step the person refused, from the state it would have started in: a failed
        transition (nothing happened)."""
        return self._transition(
            args, vocabulary, pre, pre, objects, "refused by the person", succeeded=False
        )

    def _transition(
        self,
        args: Sequence[str],
        vocabulary: Vocabulary,
        pre: State,
        post: State,
        objects: Mapping[str, str],
        how: str,
        succeeded: bool = True,
    ) -> Demonstration:
        op = self.operator(vocabulary)
        bound = {p.name: a for p, a in zip(op.params, args, strict=True)}
        fixed = self.fixed_objects()
        roles = tuple((r, bound.get(r, fixed.get(r, ""))) for r in self.roles)
        return Demonstration(
            self.name,
            roles,
            objects,
            pre,
            post,
            succeeded=succeeded,
            manipulated=self.demonstrations[0].manipulated,
            source=how,  # the label names the step: "(stack a M b) (refused by the person)"
        )

    def role_form(self, lit: Literal) -> Literal:
        """A literal over the operator's terms with fixed roles' objects as `?role`."""
        to_roles = {obj: f"?{r}" for r, obj in self.fixed_objects().items()}
        return lit.substitute(to_roles)

    def _check_role(self, change: Change) -> None:
        if isinstance(change, Generalise | Specialise):
            if change.role not in self.roles:
                raise ModelError(
                    f"{self.current_name} has no role '{change.role}'; its roles are "
                    f"{', '.join(self.roles)}"
                )
            if isinstance(change, Generalise) and change.role in self.lifted:
                raise ModelError(f"?{change.role} is already any {self._type(change.role)}")
            if isinstance(change, Specialise) and change.role not in self.lifted:
                raise ModelError(f"?{change.role} is already fixed")
        if isinstance(change, Rename):
            check_name(change.name, "action")

    def _type(self, role: str) -> str:
        demo = self.demonstrations[0]
        return demo.objects[demo.role_map[role]]

    def describe(self, change: Change, vocabulary: Vocabulary) -> str:
        """A change in the person's words."""
        if isinstance(change, Rename):
            return f"rename the action to {change.name}"
        if isinstance(change, Generalise | Specialise):
            fixed = self.demonstrations[0].role_map[change.role]
            terms = {fixed: self._type(change.role)}
            named = phrase(fixed, terms, vocabulary)
            if isinstance(change, Generalise):
                return f"let {named} (role {change.role}) be any {self._type(change.role)}"
            return f"fix role {change.role} to {named}"
        terms = self.terms(vocabulary)
        text = literal_sentence(change.literal.substitute(self._to_terms()), terms, vocabulary)
        what = {
            AddPrecondition: "add the condition",
            RemovePrecondition: "remove the condition",
            AddEffect: "add the effect",
            RemoveEffect: "remove the effect",
        }[type(change)]
        return f"{what} '{text}'"

    def _to_terms(self) -> dict[str, str]:
        return {f"?{r}": obj for r, obj in self.fixed_objects().items()}


# -- JSON ---------------------------------------------------------------------------------

_LITERAL_KINDS: dict[str, type[LiteralChange]] = {
    "add_precondition": AddPrecondition,
    "remove_precondition": RemovePrecondition,
    "add_effect": AddEffect,
    "remove_effect": RemoveEffect,
}


def change_to_json(change: Change) -> dict[str, Any]:
    if isinstance(change, Generalise):
        return {"kind": "generalise", "role": change.role}
    if isinstance(change, Specialise):
        return {"kind": "specialise", "role": change.role}
    if isinstance(change, Rename):
        return {"kind": "rename", "name": change.name}
    kind = next(k for k, t in _LITERAL_KINDS.items() if isinstance(change, t))
    return {"kind": kind, "literal": literal_to_json(change.literal)}


def change_from_json(data: Mapping[str, Any]) -> Change:
    kind = data.get("kind")
    if kind == "generalise":
        return Generalise(str(data["role"]))
    if kind == "specialise":
        return Specialise(str(data["role"]))
    if kind == "rename":
        return Rename(str(data["name"]))
    if kind in _LITERAL_KINDS:
        return _LITERAL_KINDS[kind](literal_from_json(data["literal"]))
    known = ", ".join(["generalise", "specialise", "rename", *_LITERAL_KINDS])
    raise ModelError(f"unknown change kind {kind!r}; known: {known}")


def _kin(vocabulary: Vocabulary | None, kind: str, others: set[str]) -> bool:
    """Whether the types share an ancestor below PDDL's root type."""
    if vocabulary is None:
        return False
    shared = set(vocabulary.ancestors(kind))
    for other in others:
        shared &= set(vocabulary.ancestors(other))
    return bool(shared - {ROOT_TYPE})
