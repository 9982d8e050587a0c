"""The symbolic world: types, predicates, atoms, literals and states.

States are frozensets of ground atoms (closed-world: what is not in the set is false). Lifted atoms
use the same `Atom` type, with variables spelled `?name`, so grounding is a substitution.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from demoplan.errors import ModelError, UnknownNameError

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")
#: PDDL's root type. A user type of that name is renamed by some tools and refused by others.
ROOT_TYPE = "object"
#: The built-in equality predicate; it is never stored in a state.
EQUALITY = "="


def check_name(name: str, kind: str) -> str:
    if not _NAME.match(name):
        raise ModelError(
            f"{kind} name '{name}' is not a valid PDDL name: use a letter followed by letters, "
            "digits, '_' or '-'"
        )
    return name


def is_variable(term: str) -> bool:
    return term.startswith("?")


@dataclass(frozen=True, order=True, slots=True)
class Atom:
    """`predicate(args...)`; ground when no argument is a `?variable`."""

    predicate: str
    args: tuple[str, ...] = ()

    @property
    def is_ground(self) -> bool:
        return not any(is_variable(a) for a in self.args)

    def substitute(self, binding: Mapping[str, str]) -> Atom:
        return Atom(self.predicate, tuple(binding.get(a, a) for a in self.args))

    def __str__(self) -> str:
        return f"({' '.join((self.predicate, *self.args))})"


@dataclass(frozen=True, order=True, slots=True)
class Literal:
    """An atom or its negation. `(= ?a ?b)` literals are evaluated on the arguments, not the state."""

    atom: Atom
    positive: bool = True

    @property
    def is_equality(self) -> bool:
        return self.atom.predicate == EQUALITY

    def negate(self) -> Literal:
        return Literal(self.atom, not self.positive)

    def substitute(self, binding: Mapping[str, str]) -> Literal:
        return Literal(self.atom.substitute(binding), self.positive)

    def holds(self, state: State) -> bool:
        """Truth in a state; the literal must be ground."""
        if self.is_equality:
            left, right = self.atom.args
            return (left == right) == self.positive
        return (self.atom in state) == self.positive

    def __str__(self) -> str:
        return str(self.atom) if self.positive else f"(not {self.atom})"


State = frozenset[Atom]


def pos(predicate: str, *args: str) -> Literal:
    return Literal(Atom(predicate, tuple(args)), True)


def neg(predicate: str, *args: str) -> Literal:
    return Literal(Atom(predicate, tuple(args)), False)


def state(*atoms: Atom | tuple[str, ...]) -> State:
    """Build a state from atoms or `(predicate, arg, ...)` tuples."""
    return frozenset(a if isinstance(a, Atom) else Atom(a[0], tuple(a[1:])) for a in atoms)


@dataclass(frozen=True)
class Param:
    """A typed parameter of a predicate or operator; `name` is written without the `?`."""

    name: str
    type: str

    @property
    def variable(self) -> str:
        return f"?{self.name}"

    def __str__(self) -> str:
        return f"?{self.name} - {self.type}"


@dataclass(frozen=True)
class TypeDef:
    """A type, its parent, and how its objects are said in sentences.

    `phrase` names a known object (`{name}` is replaced), `lifted` names "any object of this type";
    e.g. block: "the {name} block" / "the block", zone: "zone {name}" / "zone {name}".
    """

    name: str
    parent: str = ROOT_TYPE
    phrase: str = "{name}"
    lifted: str = "{name}"

    def __post_init__(self) -> None:
        check_name(self.name, "type")
        if self.name == ROOT_TYPE:
            raise ModelError(
                f"a type may not be called '{ROOT_TYPE}': it is PDDL's root type; "
                "pick another name (e.g. 'item' or 'thing')"
            )


@dataclass(frozen=True)
class Predicate:
    """A predicate with typed parameters and a sentence template.

    The template names the parameters in braces: `at(?b - block, ?z - zone)` with
    "{b} is on {z}" reads "the red block is on zone A".
    """

    name: str
    params: tuple[Param, ...]
    template: str = ""
    #: The attribute (colour, shape, size) a one-place predicate is one value of — an object
    #: has one value of each attribute, so the predicates of a family exclude each other — or
    #: that a two-place predicate compares between two objects (`smaller`: size).
    family: str = ""

    def __post_init__(self) -> None:
        check_name(self.name, "predicate")
        if self.family and len(self.params) not in (1, 2):
            raise ModelError(
                f"predicate '{self.name}' is a value of '{self.family}' (one parameter) or "
                f"compares it between two objects (two), not {len(self.params)}"
            )
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ModelError(f"predicate '{self.name}' repeats a parameter name: {names}")
        if not self.template:
            args = " ".join(f"{{{n}}}" for n in names)
            object.__setattr__(self, "template", f"{self.name} holds of {args}".rstrip())
        for ref in re.findall(r"{(\w[\w\-]*)}", self.template):
            if ref not in names:
                raise ModelError(
                    f"template of '{self.name}' names '{{{ref}}}' but the parameters are {names}"
                )

    @property
    def arity(self) -> int:
        return len(self.params)

    def __str__(self) -> str:
        return f"({' '.join([self.name, *map(str, self.params)])})"


@dataclass(frozen=True)
class Vocabulary:
    """The types and predicates a world is described with."""

    types: Mapping[str, TypeDef] = field(default_factory=dict)
    predicates: Mapping[str, Predicate] = field(default_factory=dict)
    # Computed once from the (read-only) fields: each type's chain up to the root type, and per
    # predicate the types each argument accepts (the parameter's type and all its subtypes).
    _chains: Mapping[str, tuple[str, ...]] = field(init=False, repr=False, compare=False)
    _accepts: Mapping[str, tuple[frozenset[str], ...]] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "types", MappingProxyType(dict(self.types)))
        object.__setattr__(self, "predicates", MappingProxyType(dict(self.predicates)))
        for t in self.types.values():
            if t.parent != ROOT_TYPE and t.parent not in self.types:
                raise UnknownNameError("type", t.parent, self.types, f"the parent of '{t.name}'")
        for p in self.predicates.values():
            for param in p.params:
                self.check_type(param.type, f"predicate '{p.name}'")
        chains = {name: self._chain(name) for name in self.types}  # rejects cycles
        below: dict[str, set[str]] = {ROOT_TYPE: {ROOT_TYPE, *self.types}}
        for name, chain in chains.items():
            for ancestor in chain:
                below.setdefault(ancestor, set()).add(name)
        accepts = {
            p.name: tuple(frozenset(below[x.type]) for x in p.params)
            for p in self.predicates.values()
        }
        object.__setattr__(self, "_chains", MappingProxyType(chains))
        object.__setattr__(self, "_accepts", MappingProxyType(accepts))

    @classmethod
    def of(cls, types: Iterable[TypeDef], predicates: Iterable[Predicate]) -> Vocabulary:
        return cls({t.name: t for t in types}, {p.name: p for p in predicates})

    def check_type(self, name: str, where: str = "") -> None:
        if name != ROOT_TYPE and name not in self.types:
            raise UnknownNameError("type", name, self.types, where)

    def ancestors(self, name: str) -> tuple[str, ...]:
        """The type, its parent, ... up to the root type."""
        chain = self._chains.get(name)
        return chain if chain is not None else self._chain(name)

    def _chain(self, name: str) -> tuple[str, ...]:
        chain = [name]
        while chain[-1] != ROOT_TYPE:
            parent = self.types[chain[-1]].parent if chain[-1] in self.types else ROOT_TYPE
            if parent in chain:
                raise ModelError(f"type hierarchy has a cycle through '{parent}'")
            chain.append(parent)
        return tuple(chain)

    def is_subtype(self, sub: str, sup: str) -> bool:
        return sup in self.ancestors(sub)

    def accepted_types(self, predicate: str) -> tuple[frozenset[str], ...] | None:
        """The types each argument of the predicate accepts (its parameter's type and every
        subtype of it), or None for a predicate not in the vocabulary."""
        return self._accepts.get(predicate)

    def predicate(self, name: str) -> Predicate:
        try:
            return self.predicates[name]
        except KeyError:
            raise UnknownNameError("predicate", name, self.predicates) from None

    def with_predicates(self, *extra: Predicate) -> Vocabulary:
        """A vocabulary with predicates added (or replaced, by name)."""
        return Vocabulary(self.types, {**self.predicates, **{p.name: p for p in extra}})

    def with_types(self, *extra: TypeDef) -> Vocabulary:
        return Vocabulary({**self.types, **{t.name: t for t in extra}}, self.predicates)

    def check_atom(self, atom: Atom, objects: Mapping[str, str], where: str = "") -> None:
        """Check a ground or lifted atom's predicate, arity and argument types.

        `objects` maps every object and variable that may appear to its type.
        """
        accepts = self._accepts.get(atom.predicate)
        if accepts is not None and len(accepts) == len(atom.args):
            for arg, accepted in zip(atom.args, accepts, strict=False):  # lengths checked
                if objects.get(arg) not in accepted:
                    break  # the checks below say what is wrong
            else:
                return
        if atom.predicate == EQUALITY:
            if len(atom.args) != 2:
                raise ModelError(f"equality takes two arguments, got {atom}{_at(where)}")
            for arg in atom.args:
                if arg not in objects:
                    raise UnknownNameError("object", arg, objects, where)
            return
        predicate = self.predicates.get(atom.predicate)
        if predicate is None:
            raise UnknownNameError("predicate", atom.predicate, self.predicates, where)
        if len(atom.args) != predicate.arity:
            raise ModelError(
                f"{atom}: '{predicate.name}' takes {predicate.arity} argument(s) "
                f"{predicate}{_at(where)}"
            )
        for arg, param in zip(atom.args, predicate.params, strict=True):
            if arg not in objects:
                kind = "variable" if is_variable(arg) else "object"
                raise UnknownNameError(kind, arg, objects, where)
            if not self.is_subtype(objects[arg], param.type):
                raise ModelError(
                    f"{atom}: '{arg}' is a {objects[arg]}, but '{predicate.name}' expects a "
                    f"{param.type} there{_at(where)}"
                )

    def atoms_over(self, terms: Mapping[str, str]) -> Iterator[Atom]:
        """Every atom of the vocabulary whose arguments are drawn from `terms` (name → type)."""
        for predicate in self.predicates.values():
            choices = [
                [t for t, ty in terms.items() if self.is_subtype(ty, p.type)]
                for p in predicate.params
            ]
            yield from (Atom(predicate.name, args) for args in _product(choices))


def _product(choices: list[list[str]]) -> Iterator[tuple[str, ...]]:
    if not choices:
        yield ()
        return
    for first in choices[0]:
        for rest in _product(choices[1:]):
            yield (first, *rest)


def _at(where: str) -> str:
    return f" in {where}" if where else ""


def candidate_atoms(
    vocabulary: Vocabulary, terms: Mapping[str, str], equality: bool = True
) -> list[Atom]:
    """Every atom over the terms (variables and constants → type), and `=` between variables
    of compatible types."""
    atoms = sorted(vocabulary.atoms_over(terms))
    if equality:
        variables = sorted(t for t in terms if is_variable(t))
        for i, x in enumerate(variables):
            for y in variables[i + 1 :]:
                tx, ty = terms[x], terms[y]
                if vocabulary.is_subtype(tx, ty) or vocabulary.is_subtype(ty, tx):
                    atoms.append(Atom(EQUALITY, (x, y)))
    return atoms
