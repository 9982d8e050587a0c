"""Edits a user makes to a learned operator, and an undoable history of them.

Each edit is a value with `apply(operator) -> operator`; nothing is changed in place, so undo is
keeping the previous operator.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

from demoplan.errors import ModelError
from demoplan.world.model import Atom, Literal, Param, check_name, is_variable
from demoplan.world.task import Operator


class Edit(Protocol):
    def apply(self, op: Operator) -> Operator: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class AddPrecondition:
    literal: Literal

    def apply(self, op: Operator) -> Operator:
        _check_terms(op, self.literal.atom)
        return replace(op, preconditions=op.preconditions | {self.literal})

    def describe(self) -> str:
        return f"add precondition {self.literal}"


@dataclass(frozen=True)
class RemovePrecondition:
    literal: Literal

    def apply(self, op: Operator) -> Operator:
        if self.literal not in op.preconditions:
            raise ModelError(f"{op.name} has no precondition {self.literal}")
        return replace(op, preconditions=op.preconditions - {self.literal})

    def describe(self) -> str:
        return f"remove precondition {self.literal}"


@dataclass(frozen=True)
class AddEffect:
    """A positive literal is an add effect, a negative one a delete effect."""

    literal: Literal

    def apply(self, op: Operator) -> Operator:
        _check_terms(op, self.literal.atom)
        atom = self.literal.atom
        if self.literal.positive:
            return replace(op, add=op.add | {atom}, delete=op.delete - {atom})
        return replace(op, delete=op.delete | {atom}, add=op.add - {atom})

    def describe(self) -> str:
        return f"add effect {self.literal}"


@dataclass(frozen=True)
class RemoveEffect:
    literal: Literal

    def apply(self, op: Operator) -> Operator:
        effects = op.add if self.literal.positive else op.delete
        if self.literal.atom not in effects:
            raise ModelError(f"{op.name} has no effect {self.literal}")
        if self.literal.positive:
            return replace(op, add=op.add - {self.literal.atom})
        return replace(op, delete=op.delete - {self.literal.atom})

    def describe(self) -> str:
        return f"remove effect {self.literal}"


@dataclass(frozen=True)
class Lift:
    """Generalise a constant to a typed parameter everywhere in the operator."""

    constant: str
    param: str
    type: str

    def apply(self, op: Operator) -> Operator:
        check_name(self.param, "parameter")
        if self.constant not in op.constants():
            raise ModelError(
                f"{op.name} does not mention '{self.constant}'; its constants are "
                f"{', '.join(sorted(op.constants())) or 'none'}"
            )
        if any(p.name == self.param for p in op.params):
            raise ModelError(f"{op.name} already has a parameter ?{self.param}")
        return _substitute(
            op, {self.constant: f"?{self.param}"}, (*op.params, Param(self.param, self.type))
        )

    def describe(self) -> str:
        return f"generalise '{self.constant}' to ?{self.param} - {self.type}"


@dataclass(frozen=True)
class Unlift:
    """Fix a parameter to one object."""

    param: str
    constant: str

    def apply(self, op: Operator) -> Operator:
        if not any(p.name == self.param for p in op.params):
            raise ModelError(
                f"{op.name} has no parameter ?{self.param}; its parameters are "
                f"{', '.join(p.variable for p in op.params) or 'none'}"
            )
        params = tuple(p for p in op.params if p.name != self.param)
        return _substitute(op, {f"?{self.param}": self.constant}, params)

    def describe(self) -> str:
        return f"fix ?{self.param} to '{self.constant}'"


@dataclass(frozen=True)
class Rename:
    name: str

    def apply(self, op: Operator) -> Operator:
        return op.renamed(check_name(self.name, "action"))

    def describe(self) -> str:
        return f"rename to {self.name}"


def _check_terms(op: Operator, atom: Atom) -> None:
    variables = {p.variable for p in op.params}
    for arg in atom.args:
        if is_variable(arg) and arg not in variables:
            raise ModelError(
                f"{atom} uses {arg}, which is not a parameter of {op.name} "
                f"({', '.join(sorted(variables)) or 'none'})"
            )


def _substitute(op: Operator, mapping: dict[str, str], params: tuple[Param, ...]) -> Operator:
    return Operator(
        op.name,
        params,
        frozenset(lit.substitute(mapping) for lit in op.preconditions),
        frozenset(a.substitute(mapping) for a in op.add),
        frozenset(a.substitute(mapping) for a in op.delete),
    )


@dataclass(frozen=True)
class EditHistory:
    """The operator as first learned and each edit applied since; `undo` drops the last."""

    original: Operator
    edits: tuple[Edit, ...] = ()

    @property
    def current(self) -> Operator:
        op = self.original
        for edit in self.edits:
            op = edit.apply(op)
        return op

    def apply(self, edit: Edit) -> EditHistory:
        edit.apply(self.current)  # refuse an edit that does not apply, before recording it
        return replace(self, edits=(*self.edits, edit))

    def undo(self) -> EditHistory:
        if not self.edits:
            raise ModelError("nothing to undo: the operator is as it was learned")
        return replace(self, edits=self.edits[:-1])
