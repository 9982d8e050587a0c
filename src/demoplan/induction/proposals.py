"""The vocabulary a user can pick conditions from, with what the demonstrations say of each.

The paper's users could not phrase "zone A is empty" themselves but recognised it when shown;
this lists every literal over an operator's terms, as a sentence, with whether it held in all,
some or none of the demonstrations and whether the model already uses it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from demoplan.induction.demonstration import Demonstration
from demoplan.induction.evidence import Support, candidate_atoms, evidence
from demoplan.world.language import literal_sentence
from demoplan.world.model import Literal, Vocabulary
from demoplan.world.task import Operator


@dataclass(frozen=True)
class Proposal:
    literal: Literal
    sentence: str
    support: Support
    #: "precondition", "effect", or "" when the model does not use it.
    used_as: str

    def line(self) -> str:
        mark = f"[{self.used_as}]" if self.used_as else ""
        return f"{self.sentence:<45} held in {self.support.value:<4} demonstrations {mark}".rstrip()


def proposals(
    op: Operator,
    demos: Sequence[Demonstration],
    vocabulary: Vocabulary,
    constants: Mapping[str, str],
    negative: bool = True,
) -> list[Proposal]:
    """Every candidate literal (positive, and negative when allowed) over the operator's terms,
    those that held in every demonstration first."""
    successes = [d for d in demos if d.succeeded]
    terms = {**{c: t for c, t in constants.items() if c in op.constants()}, **op.param_types()}
    atoms = candidate_atoms(vocabulary, terms)
    table = evidence(atoms, successes, [d.binding(op) for d in successes])
    effects = op.effects()
    result = []
    for atom, ev in table.items():
        if len(set(atom.args)) < len(atom.args):
            continue  # "the block is on the block": nothing a person would ask for
        for positive in (True, False) if negative else (True,):
            lit = Literal(atom, positive)
            used = "precondition" if lit in op.preconditions else ""
            used = "effect" if lit in effects else used
            result.append(
                Proposal(lit, literal_sentence(lit, terms, vocabulary), ev.support(positive), used)
            )
    order = {Support.ALL: 0, Support.SOME: 1, Support.NONE: 2}
    return sorted(result, key=lambda p: (order[p.support], p.used_as == "", p.literal))
