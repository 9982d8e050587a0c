"""From where blocks are to the symbolic state: the part both perceivers share.

A perceiver reports each block it sees as an `Observation` (its centre and whether it rests);
`to_state` turns those into atoms of the work-cell vocabulary: `at(b, z)` for a block resting on
a zone, `on(x, y)` for one resting on another block, `empty(z)`, `clear(b)`, `held(b)` for a
block in the air, and each block's colour.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from demoplan.scene.model import Scene
from demoplan.world.model import Atom, State

BLOCK_SIZE = 0.045


@dataclass(frozen=True)
class Observation:
    name: str
    colour: str
    x: float
    y: float
    #: Height of the block's top face above the table (m).
    top: float
    size: float = BLOCK_SIZE


@dataclass(frozen=True)
class Placement:
    """Where an observed block rests: a level (1 = on the table) or `None` when in the air."""

    observation: Observation
    level: int | None
    below: str | None


def place(observations: Sequence[Observation], tolerance: float = 0.3) -> list[Placement]:
    """Assign each block a resting level from its height, and the block it rests on.

    A block rests at level k when its top is within `tolerance` block sizes of k sizes and, for
    k > 1, a block at level k - 1 lies under its centre. Anything else is in the air (held)."""
    by_level: dict[int, list[Observation]] = {}
    levels: dict[str, int | None] = {}
    for obs in sorted(observations, key=lambda o: o.top):
        ratio = obs.top / obs.size
        nearest = round(ratio)
        resting = nearest >= 1 and abs(ratio - nearest) <= tolerance
        levels[obs.name] = nearest if resting else None
        if resting:
            by_level.setdefault(nearest, []).append(obs)
    placements = []
    for obs in observations:
        level: int | None = levels[obs.name]
        below = None
        if level is not None and level > 1:
            under = [
                o
                for o in by_level.get(level - 1, [])
                if abs(o.x - obs.x) < obs.size * 0.75 and abs(o.y - obs.y) < obs.size * 0.75
            ]
            if under:
                below = min(under, key=lambda o: (o.x - obs.x) ** 2 + (o.y - obs.y) ** 2).name
            else:
                level = None
        placements.append(Placement(obs, level, below))
    return placements


def to_state(observations: Sequence[Observation], scene: Scene) -> State:
    placements = place(observations)
    atoms: set[Atom] = set()
    occupied: set[str] = set()
    supporting = {p.below for p in placements if p.below is not None}
    for p in placements:
        obs = p.observation
        atoms.add(Atom(obs.colour, (obs.name,)))
        if p.level is None:
            atoms.add(Atom("held", (obs.name,)))
            continue
        if obs.name not in supporting:
            atoms.add(Atom("clear", (obs.name,)))
        if p.below is not None:
            atoms.add(Atom("on", (obs.name, p.below)))
            continue
        zone = next((z for z in scene.zones if z.contains(obs.x, obs.y)), None)
        if zone is not None:
            atoms.add(Atom("at", (obs.name, zone.name)))
            occupied.add(zone.name)
    atoms |= {Atom("empty", (z.name,)) for z in scene.zones if z.name not in occupied}
    return frozenset(atoms)


def scene_objects(scene: Scene) -> dict[str, str]:
    """The symbolic objects of a scene: its blocks and zones, with their types."""
    return {**{b.name: "block" for b in scene.blocks}, **{z.name: "zone" for z in scene.zones}}
