"""The symbolic world model: vocabulary, atoms, states, operators, domains and problems."""

from demoplan.world.cell import cell_vocabulary
from demoplan.world.model import (
    Atom,
    Literal,
    Param,
    Predicate,
    State,
    TypeDef,
    Vocabulary,
    neg,
    pos,
    state,
)
from demoplan.world.task import Domain, GroundAction, Operator, Problem, Task, simulate

__all__ = [
    "Atom",
    "Domain",
    "GroundAction",
    "Literal",
    "Operator",
    "Param",
    "Predicate",
    "Problem",
    "State",
    "Task",
    "TypeDef",
    "Vocabulary",
    "cell_vocabulary",
    "neg",
    "pos",
    "simulate",
    "state",
]
