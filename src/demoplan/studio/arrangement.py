"""The goal view's arrangement: which block a person has put on which zone or block.

Pure and small so the page's goal view and its tests share it: a drop returns a new arrangement,
and positions follow from it (stacks grow upwards from their zone).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from demoplan.scene.model import Scene
from demoplan.world.model import Atom


@dataclass(frozen=True)
class Arrangement:
    """Block → the zone or block it stands on; a block not in it is off the table (no goal)."""

    support: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    @staticmethod
    def from_state(state: Iterable[Atom], blocks: Iterable[str]) -> Arrangement:
        """The arrangement a state shows (its `at` and `on` facts), for the blocks named."""
        wanted = set(blocks)
        support = {
            a.args[0]: a.args[1]
            for a in state
            if a.predicate in ("at", "on") and len(a.args) == 2 and a.args[0] in wanted
        }
        return Arrangement(MappingProxyType(support))

    def top_of(self, zone: str, without: str | None = None) -> str:
        """What a block put on `zone` lands on: the zone, or the highest block of its stack
        (`without` and everything on it left out, as when that block is being moved)."""
        top = zone
        while True:
            above = [b for b, s in self.support.items() if s == top and b != without]
            if not above:
                return top
            top = above[0]

    def drop(self, block: str, zone: str | None) -> Arrangement:
        """`block` put on top of `zone`'s stack, or off the table (None). What stood on it
        comes down onto what it stood on, as when a block is pulled out of a stack."""
        support = dict(self.support)
        below = support.pop(block, None)
        for other, on in list(support.items()):
            if on == block:
                if below is None:
                    del support[other]
                else:
                    support[other] = below
        if zone is not None:
            support[block] = Arrangement(support).top_of(zone)
        return Arrangement(MappingProxyType(support))

    def heights(self, zones: Iterable[str]) -> dict[str, tuple[str, int]]:
        """Block → (its zone, its level in the stack: 0 on the zone)."""
        out: dict[str, tuple[str, int]] = {}
        for zone in zones:
            level, top = 0, zone
            while True:
                above = [b for b, s in self.support.items() if s == top]
                if not above:
                    break
                top = above[0]
                out[top] = (zone, level)
                level += 1
        return out

    def goal(self) -> dict[str, str]:
        """The workbench's goal arrangement (block → zone or block), stable in order."""
        return dict(sorted(self.support.items()))

    def sentences(self, scene: Scene) -> list[str]:
        zones = {z.name for z in scene.zones}

        def name(thing: str) -> str:
            return f"zone {thing}" if thing in zones else f"the {thing.replace('_', ' ')}"

        return [f"{name(b)} is on {name(s)}" for b, s in self.goal().items()]
