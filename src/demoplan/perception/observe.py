"""From where blocks are to the symbolic state: the part both perceivers share.

A perceiver reports each block it sees as an `Observation` (its centre and whether it rests);
`to_percept` turns those into atoms of the work-cell vocabulary: `at(b, z)` for a block resting
on a zone, `on(x, y)` for one resting on another block, `empty(z)`, `clear(b)`, `held(b)` for a
block in the air, and each block's colour.

A known block that is not seen is *unknown*, not absent: the facts about where it is, and the
facts it could falsify (a zone being empty, a block being clear), are reported as unknown.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from demoplan.scene.model import Scene
from demoplan.scene.state import scene_objects
from demoplan.world.model import Atom, State
from demoplan.world.percept import Percept

__all__ = [
    "Observation",
    "Percept",
    "Placement",
    "place",
    "scene_objects",
    "to_percept",
    "to_state",
]

BLOCK_SIZE = 0.045


@dataclass(frozen=True)
class Observation:
    name: str
    colour: str
    x: float
    y: float
    #: Heights above the table (m) of the highest and the lowest point seen of the block.
    top: float
    size: float = BLOCK_SIZE
    bottom: float | None = None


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
    levels = {obs.name: resting_level(obs, tolerance) for obs in observations}
    # A block seen only as a sliver between two others: one resting right on top of it means
    # it rests too, one level lower (a block in the gripper never has one on top of it).
    for obs in sorted(observations, key=lambda o: -o.top):
        if levels[obs.name] is None:
            levels[obs.name] = _under_a_resting_block(obs, observations, levels, tolerance)
    placements = []
    for obs in observations:
        level = levels[obs.name]
        below = None
        if level is not None and level > 1:
            under = [o for o in observations if levels[o.name] == level - 1 and _stacked(obs, o)]
            if under:
                below = min(under, key=lambda o: (o.x - obs.x) ** 2 + (o.y - obs.y) ** 2).name
            else:
                level = None
        placements.append(Placement(obs, level, below))
    return placements


def _under_a_resting_block(
    obs: Observation,
    observations: Sequence[Observation],
    levels: dict[str, int | None],
    tolerance: float,
) -> int | None:
    above = [
        level
        for o in observations
        if (level := levels[o.name]) is not None
        and level >= 2
        and o.top > obs.top
        and obs.top <= (level - 1 + tolerance) * obs.size
        and _stacked(o, obs)
    ]
    return min(above) - 1 if above else None


def _stacked(upper: Observation, lower: Observation) -> bool:
    # A block seen mostly from one side is located up to ~2 cm off; stacks are that close,
    # blocks on different zones are several block sizes apart.
    reach = upper.size
    return abs(upper.x - lower.x) < reach and abs(upper.y - lower.y) < reach


def resting_level(obs: Observation, tolerance: float = 0.3) -> int | None:
    """The level a block rests at, from its top — or, when the top is hidden behind a block
    resting on it, from its lowest visible point; `None` when it is at neither (in the air)."""
    ratio = obs.top / obs.size
    if round(ratio) >= 1 and abs(ratio - round(ratio)) <= tolerance:
        return round(ratio)
    if obs.bottom is not None:
        below = obs.bottom / obs.size
        if abs(below - round(below)) <= tolerance * 0.8 and obs.top > obs.bottom + obs.size / 4:
            return round(below) + 1
    return None


def to_percept(observations: Sequence[Observation], scene: Scene) -> Percept:
    """The percept of the blocks seen; blocks of the scene that were not seen are unknown."""
    seen = {o.name for o in observations}
    unseen = frozenset(b.name for b in scene.blocks if b.name not in seen)
    state = to_state(observations, scene)
    if not unseen:
        return Percept(state)
    unknown: set[Atom] = set()
    blocks = [b.name for b in scene.blocks]
    for name in unseen:
        unknown |= {Atom("at", (name, z.name)) for z in scene.zones}
        unknown |= {Atom("on", (name, other)) for other in blocks if other != name}
        unknown |= {Atom("on", (other, name)) for other in blocks if other != name}
        unknown |= {Atom("held", (name,)), Atom("clear", (name,))}
    # An unseen block may stand on any zone that looks free, or on any block that looks clear.
    unknown |= {a for a in state if a.predicate in ("empty", "clear")}
    colours = {Atom(b.colour, (b.name,)) for b in scene.blocks if b.name in unseen}
    return Percept((state - unknown) | colours, frozenset(unknown - colours), unseen)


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
