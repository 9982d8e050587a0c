"""What the demonstrations say about each lifted literal over an operator's terms.

Both learning and diagnosis reason from the same table: for every candidate atom over the
operator's variables and constants, in how many demonstrations it held before, held after, was
added, was deleted. Keeping it in one place makes the learner and the diagnosis agree.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

from demoplan.induction.demonstration import Demonstration
from demoplan.world.model import EQUALITY, Atom, Literal, State, candidate_atoms

__all__ = [
    "AtomEvidence",
    "Support",
    "candidate_atoms",
    "evidence",
    "ground_holds",
    "literal_holds",
]


class Support(Enum):
    """In how many of the successful demonstrations a literal held."""

    ALL = "all"
    SOME = "some"
    NONE = "none"


@dataclass(frozen=True)
class AtomEvidence:
    atom: Atom
    demos: int
    held_before: int
    held_after: int
    added: int
    deleted: int

    def support(self, positive: bool) -> Support:
        held = self.held_before if positive else self.demos - self.held_before
        if held == self.demos:
            return Support.ALL
        return Support.SOME if held else Support.NONE

    @property
    def always_added(self) -> bool:
        """True after every demonstration and added by at least one: an add effect."""
        return self.demos > 0 and self.held_after == self.demos and self.added > 0

    @property
    def always_deleted(self) -> bool:
        return self.demos > 0 and self.held_after == 0 and self.deleted > 0


def ground_holds(atom: Atom, binding: Mapping[str, str], s: State) -> bool:
    ground = atom.substitute(binding)
    if atom.predicate == EQUALITY:
        return ground.args[0] == ground.args[1]
    return ground in s


def evidence(
    atoms: Sequence[Atom],
    demos: Sequence[Demonstration],
    bindings: Sequence[Mapping[str, str]],
) -> dict[Atom, AtomEvidence]:
    table: dict[Atom, AtomEvidence] = {}
    for atom in atoms:
        before = [ground_holds(atom, b, d.pre) for d, b in zip(demos, bindings, strict=True)]
        after = [ground_holds(atom, b, d.post) for d, b in zip(demos, bindings, strict=True)]
        table[atom] = AtomEvidence(
            atom=atom,
            demos=len(demos),
            held_before=sum(before),
            held_after=sum(after),
            added=sum(a and not b for a, b in zip(after, before, strict=True)),
            deleted=sum(b and not a for a, b in zip(after, before, strict=True)),
        )
    return table


def literal_holds(lit: Literal, binding: Mapping[str, str], s: State) -> bool:
    return ground_holds(lit.atom, binding, s) == lit.positive
