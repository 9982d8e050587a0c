"""What one look at the cell tells, as a symbolic value: known facts and unknown ones."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from demoplan.world.model import Atom, State


@dataclass(frozen=True)
class Percept:
    """What one look at the cell tells: the atoms seen true, the atoms it cannot decide, and the
    scene's blocks it did not see. Every other atom over the scene's objects was seen false."""

    state: State
    unknown: frozenset[Atom] = frozenset()
    unseen: frozenset[str] = frozenset()
    #: Why the image could not be read at all (a camera fault), or "" when it could.
    fault: str = ""
    #: Zones on which something stands that is none of the scene's objects (seen not empty).
    strangers: frozenset[str] = frozenset()

    @property
    def complete(self) -> bool:
        return not self.unknown

    def holds(self, atom: Atom) -> bool | None:
        """True or False when observed, None when unknown."""
        if atom in self.unknown:
            return None
        return atom in self.state

    def known(self, atoms: Iterable[Atom]) -> frozenset[Atom]:
        """Those of `atoms` whose truth was observed."""
        return frozenset(a for a in atoms if a not in self.unknown)
