"""Operators, domains and problems as plain values, and the STRIPS semantics over states."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import InitVar, dataclass, field, replace
from types import MappingProxyType

from demoplan.errors import ModelError, UnknownNameError
from demoplan.world.model import (
    Atom,
    Literal,
    Param,
    State,
    Vocabulary,
    check_name,
    is_variable,
)


@dataclass(frozen=True)
class Operator:
    """A lifted action: typed parameters, preconditions (literals, incl. negative and `=`),
    add and delete effects. Terms that are not `?variables` are constants of the domain.

    `checked=True` says the caller has made the checks of the constructor already (the PDDL
    reader does, each error on its line), which are then skipped."""

    name: str
    params: tuple[Param, ...]
    preconditions: frozenset[Literal] = frozenset()
    add: frozenset[Atom] = frozenset()
    delete: frozenset[Atom] = frozenset()
    checked: InitVar[bool] = field(default=False, kw_only=True)

    def __post_init__(self, checked: bool) -> None:
        if checked:
            return
        check_name(self.name, "action")
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ModelError(f"action '{self.name}' repeats a parameter name: {names}")
        variables = {p.variable for p in self.params}
        for atom in self.atoms():
            for arg in atom.args:
                if is_variable(arg) and arg not in variables:
                    raise UnknownNameError(
                        "parameter", arg, sorted(variables), f"action '{self.name}'"
                    )

    def atoms(self) -> Iterator[Atom]:
        yield from (lit.atom for lit in self.preconditions)
        yield from self.add
        yield from self.delete

    def constants(self) -> frozenset[str]:
        return frozenset(a for atom in self.atoms() for a in atom.args if not is_variable(a))

    def param_types(self) -> dict[str, str]:
        return {p.variable: p.type for p in self.params}

    def effects(self) -> frozenset[Literal]:
        return frozenset(Literal(a, True) for a in self.add) | frozenset(
            Literal(a, False) for a in self.delete
        )

    def renamed(self, name: str) -> Operator:
        return replace(self, name=name)

    def ground(self, args: Sequence[str]) -> GroundAction:
        if len(args) != len(self.params):
            raise ModelError(
                f"action '{self.name}' takes {len(self.params)} argument(s) "
                f"({' '.join(map(str, self.params)) or 'none'}), got {len(args)}"
            )
        binding = {p.variable: a for p, a in zip(self.params, args, strict=True)}
        pre = [lit.substitute(binding) for lit in self.preconditions]
        return GroundAction(
            name=self.name,
            args=tuple(args),
            pos=frozenset(lit.atom for lit in pre if lit.positive and not lit.is_equality),
            neg=frozenset(lit.atom for lit in pre if not lit.positive and not lit.is_equality),
            static_ok=all(lit.holds(frozenset()) for lit in pre if lit.is_equality),
            add=frozenset(a.substitute(binding) for a in self.add),
            delete=frozenset(a.substitute(binding) for a in self.delete),
        )


@dataclass(frozen=True)
class GroundAction:
    name: str
    args: tuple[str, ...]
    pos: frozenset[Atom]
    neg: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    #: Whether the equality/inequality preconditions hold on these arguments.
    static_ok: bool = True

    def applicable(self, state: State) -> bool:
        return self.static_ok and self.pos <= state and not (self.neg & state)

    def apply(self, state: State) -> State:
        # Deletes first, then adds: an atom both deleted and added stays true (PDDL semantics).
        return (state - self.delete) | self.add

    def effects_hold(self, state: State) -> bool:
        """Whether a state shows this action's effects (its adds true, its deletes false)."""
        return self.add <= state and not ((self.delete - self.add) & state)

    def failed_preconditions(self, state: State) -> list[Literal]:
        failed = [Literal(a, True) for a in sorted(self.pos - state)]
        failed += [Literal(a, False) for a in sorted(self.neg & state)]
        return failed

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"


@dataclass(frozen=True)
class Domain:
    """A vocabulary, the domain's constants (name → type) and its operators. `checked=True`
    skips the constructor's checks, as for `Operator`."""

    name: str
    vocabulary: Vocabulary
    operators: tuple[Operator, ...] = ()
    constants: Mapping[str, str] = field(default_factory=dict)
    #: Requirements declared by a domain that was read; written domains derive their own.
    declared_requirements: frozenset[str] = frozenset()
    checked: InitVar[bool] = field(default=False, kw_only=True)

    def __post_init__(self, checked: bool) -> None:
        if checked:
            object.__setattr__(self, "constants", MappingProxyType(dict(self.constants)))
            return
        check_name(self.name, "domain")
        object.__setattr__(self, "constants", MappingProxyType(dict(self.constants)))
        names = [o.name for o in self.operators]
        if len(set(names)) != len(names):
            raise ModelError(f"domain '{self.name}' defines an action twice: {sorted(names)}")
        for constant, type_ in self.constants.items():
            self.vocabulary.check_type(type_, f"constant '{constant}'")
        for op in self.operators:
            terms = {**self.constants, **op.param_types()}
            for p in op.params:
                self.vocabulary.check_type(p.type, f"action '{op.name}'")
            for atom in op.atoms():
                self.vocabulary.check_atom(atom, terms, f"action '{op.name}'")

    def operator(self, name: str) -> Operator:
        for op in self.operators:
            if op.name.lower() == name.lower():
                return op
        raise UnknownNameError("action", name, [o.name for o in self.operators])

    def with_operator(self, op: Operator, constants: Mapping[str, str] | None = None) -> Domain:
        """The domain with `op` added, or replacing the operator of the same name."""
        ops = tuple(o for o in self.operators if o.name != op.name)
        index = next((i for i, o in enumerate(self.operators) if o.name == op.name), len(ops))
        merged = {**self.constants, **(constants or {})}
        return replace(self, operators=(*ops[:index], op, *ops[index:]), constants=merged)


@dataclass(frozen=True)
class Problem:
    """Objects (name → type), an initial state and a conjunctive goal."""

    name: str
    domain: str
    objects: Mapping[str, str]
    init: State
    goal: tuple[Literal, ...]

    def __post_init__(self) -> None:
        check_name(self.name, "problem")
        object.__setattr__(self, "objects", MappingProxyType(dict(self.objects)))
        object.__setattr__(self, "goal", tuple(self.goal))


@dataclass(frozen=True)
class Task:
    """A domain and a problem checked against each other, ready to ground and plan.
    `checked=True` says the problem was checked against this domain already (as
    `read_problem` does), and skips the checks."""

    domain: Domain
    problem: Problem
    checked: InitVar[bool] = field(default=False, kw_only=True)

    def __post_init__(self, checked: bool) -> None:
        if checked:
            return
        vocab = self.domain.vocabulary
        for name, type_ in self.problem.objects.items():
            check_name(name, "object")
            vocab.check_type(type_, f"object '{name}'")
            if name in self.domain.constants and self.domain.constants[name] != type_:
                raise ModelError(
                    f"object '{name}' is a {type_} in the problem but a "
                    f"{self.domain.constants[name]} constant in the domain"
                )
        objects = self.objects
        check_atom = vocab.check_atom
        for atom in self.problem.init:
            if any(arg[:1] == "?" for arg in atom.args):  # not atom.is_ground, inlined
                raise ModelError(f"initial state atom {atom} has a variable")
            check_atom(atom, objects, "the initial state")
        for lit in self.problem.goal:
            vocab.check_atom(lit.atom, objects, "the goal")

    @property
    def objects(self) -> dict[str, str]:
        return {**self.domain.constants, **self.problem.objects}

    def objects_of(self, type_: str) -> list[str]:
        vocab = self.domain.vocabulary
        return sorted(o for o, t in self.objects.items() if vocab.is_subtype(t, type_))

    def goal_reached(self, s: State) -> bool:
        return all(lit.holds(s) for lit in self.problem.goal)

    def ground_action(self, name: str, args: Sequence[str]) -> GroundAction:
        op = self.domain.operator(name)
        objects = self.objects
        for param, arg in zip(op.params, args, strict=False):
            if arg not in objects:
                raise UnknownNameError("object", arg, objects, f"({name} {' '.join(args)})")
            if not self.domain.vocabulary.is_subtype(objects[arg], param.type):
                raise ModelError(
                    f"({name} {' '.join(args)}): '{arg}' is a {objects[arg]}, "
                    f"but ?{param.name} must be a {param.type}"
                )
        return op.ground(args)

    def ground_actions(self, op: Operator | None = None) -> Iterator[GroundAction]:
        """All type-correct groundings whose equality preconditions hold."""
        for o in [op] if op else self.domain.operators:
            domains = [self.objects_of(p.type) for p in o.params]
            for args in itertools.product(*domains):
                ga = o.ground(args)
                if ga.static_ok:
                    yield ga


def simulate(task: Task, steps: Iterable[tuple[str, Sequence[str]]]) -> list[State]:
    """States visited by applying the steps from the initial state; raises on the first
    inapplicable step, saying which preconditions fail."""
    states = [task.problem.init]
    for i, (name, args) in enumerate(steps, 1):
        ga = task.ground_action(name, args)
        if not ga.applicable(states[-1]):
            failed = ", ".join(map(str, ga.failed_preconditions(states[-1]))) or "(= ...)"
            raise ModelError(f"step {i} {ga} is not applicable: {failed} does not hold")
        states.append(ga.apply(states[-1]))
    return states
