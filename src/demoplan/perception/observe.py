"""From blocks seen to the symbolic state, knowing what was not seen.

A perceiver reports each block it sees as an `Observation`: where its centre may be, the
highest and lowest points seen of it, and how high its top can be at most. `to_percept` turns
those into a `Percept` over the work-cell vocabulary — `at(b, z)` for a block resting on a
zone, `on(x, y)` for one resting on another block, `empty(z)`, `clear(b)`, `held(b)` for a
block in the air, and each block's colour — in which every atom is seen true, seen false or
unknown.

Nothing is concluded from not seeing something:
* a block that is not seen is unknown, not absent: the facts about it are unknown, and so are
  the facts it could falsify — a zone it could stand on is not reported empty, a block it could
  stand on is not reported clear — unless the frame shows free space where it would have to be
  (`space.no_block_rests`), or every block is accounted for elsewhere;
* a block seen in part gets only the facts its parts decide: a level when one level alone fits
  the points seen and the free space above them, a zone when every centre those points allow
  lies in that zone, a support when one block alone can be under it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from demoplan.perception.space import (
    SLICES,
    STEP,
    FreeSpace,
    NothingSeen,
    Standing,
    no_block_rests,
    possible_centres,
)
from demoplan.scene.model import Scene, Zone
from demoplan.scene.state import scene_objects
from demoplan.world.cell import COLOURS
from demoplan.world.model import Atom
from demoplan.world.percept import Percept

__all__ = ["Observation", "Percept", "levels", "scene_objects", "to_percept", "unreadable"]

BLOCK_SIZE = 0.045
#: A block rests at level k (1 = on the table) when its top is within this many block sizes
#: of k sizes above the table.
LEVEL_TOLERANCE = 0.3
#: Levels considered; above any stack the cell's arm can build.
MAX_LEVEL = 8

Area = tuple[float, float, float, float]  # x0, x1, y0, y1 (m, robot frame)


@dataclass(frozen=True)
class Observation:
    """A block seen. Heights are above the table top, in metres."""

    name: str
    colour: str
    #: Its centre: the middle of the rectangle x ± spread_x, y ± spread_y that surely holds it.
    x: float
    y: float
    #: The highest point seen of it (its top, when the top face is in view).
    top: float
    size: float = BLOCK_SIZE
    #: The lowest point seen of it.
    bottom: float | None = None
    #: The height from which the space right above it is seen free, up to a block higher:
    #: its top is lower than that, and nothing (no block, no suction cup) is on it.
    ceiling: float | None = None
    spread_x: float = 0.0
    spread_y: float = 0.0

    @property
    def highest(self) -> float:
        """The highest its top can be: a block size above its lowest point, below free space."""
        bounds = [] if self.ceiling is None else [self.ceiling]
        if self.bottom is not None:
            bounds.append(self.bottom + self.size)
        return min(bounds, default=math.inf)

    @property
    def area(self) -> Area:
        """Where its centre may be."""
        return (
            self.x - self.spread_x,
            self.x + self.spread_x,
            self.y - self.spread_y,
            self.y + self.spread_y,
        )

    @property
    def free_above(self) -> bool:
        """Whether the space over its top is seen free, so nothing stands or holds on it."""
        return self.ceiling is not None and self.ceiling <= self.top + self.size / 2


def levels(obs: Observation, tolerance: float = LEVEL_TOLERANCE) -> tuple[int, ...]:
    """The levels the block may rest at: those whose top height lies between the highest point
    seen of it and the highest its top can be. None fits: it is in the air."""
    slack = tolerance * obs.size
    return tuple(
        k for k in range(1, MAX_LEVEL + 1) if obs.top - slack <= k * obs.size <= obs.highest + slack
    )


def to_percept(
    observations: Sequence[Observation],
    scene: Scene,
    space: FreeSpace | None = None,
    strangers: frozenset[str] = frozenset(),
) -> Percept:
    """The percept of the blocks seen, with the free space of the frame they were seen in
    (none: nothing is known to be free, so only blocks accounted for decide empty and clear)
    and the zones something not of the scene was seen standing on (they are not empty)."""
    percept = _Judge(observations, scene, space or NothingSeen()).percept()
    strangers = strangers | _unknown_supports(observations, scene, percept)
    if not strangers:
        return percept
    occupied = {Atom("empty", (z,)) for z in strangers}  # "the table" is no zone: no atom
    return replace(
        percept,
        state=percept.state - occupied,
        unknown=percept.unknown - occupied,
        strangers=frozenset(strangers),
    )


def _unknown_supports(
    observations: Sequence[Observation], scene: Scene, percept: Percept
) -> frozenset[str]:
    """Zones where a block is seen resting, not in the air, on nothing of the scene: on no zone
    (it is too high) and on no block — something the scene does not list holds it up."""
    found = set()
    for obs in observations:
        name = obs.name
        if percept.holds(Atom("held", (name,))) is not False:
            continue
        places = [Atom("at", (name, z.name)) for z in scene.zones]
        places += [Atom("on", (name, b.name)) for b in scene.blocks if b.name != name]
        if all(percept.holds(a) is False for a in places):
            zone = next((z.name for z in scene.zones if z.contains(obs.x, obs.y)), None)
            if zone is not None:
                found.add(zone)
    return frozenset(found)


def unreadable(scene: Scene, fault: str) -> Percept:
    """The percept of a frame that could not be read: everything unknown but what the scene
    itself says (each block's colour)."""
    return replace(to_percept([], scene), fault=fault)


@dataclass
class _Where:
    """What is known of where one block is."""

    #: Levels it may rest at; empty: it rests nowhere (in the air).
    levels: tuple[int, ...]
    #: Whether it is in the air; None when not known.
    held: bool | None
    #: Where its centre may be; None when anywhere.
    area: Area | None
    #: The block it rests on, when known.
    below: str | None = None
    seen: bool = True

    @property
    def level(self) -> int | None:
        return self.levels[0] if len(self.levels) == 1 and self.held is False else None


@dataclass
class _Judge:
    observations: Sequence[Observation]
    scene: Scene
    space: FreeSpace
    where: dict[str, _Where] = field(default_factory=dict)
    value: dict[Atom, bool | None] = field(default_factory=dict)

    def percept(self) -> Percept:
        names = [b.name for b in self.scene.blocks]
        self.size = self.scene.blocks[0].size if self.scene.blocks else BLOCK_SIZE
        self.table = self.scene.table.height
        self.narrowed: set[str] = set()
        self._locate(names)
        self._decide(names)
        unseen = frozenset(n for n in names if not self.where[n].seen)
        state = frozenset(a for a, v in self.value.items() if v is True)
        unknown = frozenset(a for a, v in self.value.items() if v is None)
        return Percept(state, unknown, unseen)

    def _locate(self, names: list[str]) -> None:
        """Where each block of the scene may be: from its observation, or anywhere."""
        for obs in self.observations:
            if obs.name in names:  # a name the scene does not have is no block of it
                self.where[obs.name] = self._from_observation(obs)
        for name in names:
            if name not in self.where:
                self.where[name] = _Where(tuple(range(1, MAX_LEVEL + 1)), None, None, seen=False)
        self._find_supports()
        for name in names:
            if self._zone_undecided(name):
                self._narrow(name)

    def _decide(self, names: list[str]) -> None:
        """Every atom over the scene's objects: true, false or unknown."""
        for block in self.scene.blocks:
            for colour in COLOURS:
                self.value[Atom(colour, (block.name,))] = colour == block.colour
            self.value[Atom("held", (block.name,))] = self.where[block.name].held
            for zone in self.scene.zones:
                self.value[Atom("at", (block.name, zone.name))] = self._at(block.name, zone)
            for other in names:
                self.value[Atom("on", (block.name, other))] = self._on(block.name, other)
        for zone in self.scene.zones:
            self._look_at_zone(zone)
        for name in names:
            self._look_on_top(name)
        # A zone is empty when no block is at it, a block clear when none is on it: decided
        # only when every one of those atoms is.
        for zone in self.scene.zones:
            self.value[Atom("empty", (zone.name,))] = _none_of(
                self.value[Atom("at", (b, zone.name))] for b in names
            )
        for name in names:
            self.value[Atom("clear", (name,))] = self._clear(name)

    # -- where each block is -----------------------------------------------------------------

    def _from_observation(self, obs: Observation) -> _Where:
        options = levels(obs)
        if not options:
            return _Where((), True, obs.area)
        if len(options) > 1:
            return _Where(options, None, obs.area)
        if options == (1,):
            return _Where(options, False, obs.area)
        # At a resting height above the table: on a block, or held right there. Free space
        # seen over its top (no suction cup) says it is not held; so will a block found under it.
        return _Where(options, False if obs.free_above else None, obs.area)

    def _find_supports(self) -> None:
        """Which block each block above the table rests on.

        A block resting above the table rests on a block of the scene (the scene lists every
        block), one level lower, with its centre over that block's top face. A block seen at
        the level below with its centre within half a block of the upper centre is under it
        (no other block fits there). Otherwise, when a single block of the scene can be under
        it, that one is: at once if it is seen at the level below (the upper one touches it),
        and if it is not seen, only when the upper block is known not to be held (it could be
        in the air above nothing)."""
        puzzling: set[str] = set()
        changed = True
        while changed:
            changed = False
            for name, where in self.where.items():
                level = where.levels[0] if len(where.levels) == 1 else None
                if level is None or level < 2 or where.below is not None or where.held is True:
                    continue
                if name in puzzling:
                    continue
                if any(w.below == name for w in self.where.values()):
                    where.held = False  # a block stands on it: no suction cup is on its top
                under = self._sure_support(name, level)
                if under is None:
                    # Narrower areas may show which block is under it.
                    for other in [name, *self._supports(name, level)]:
                        self._narrow(other)
                    under = self._sure_support(name, level) or self._only_support(name, level)
                if under is not None:
                    below = self.where[under]
                    if below.seen and below.levels == (level - 1,):
                        where.below, where.held = under, False
                        if where.area is not None and below.area is not None:
                            # Its centre is over the lower block's top face.
                            near = _grow(where.area, self.size / math.sqrt(2))
                            below.area = _intersect(below.area, near)
                        changed = True
                    elif where.held is False:
                        self._put_under(under, name, level - 1)
                        changed = True
                elif not self._supports(name, level):
                    if where.held is None:
                        # At a resting height with nothing that could be under it: in the air.
                        self.where[name] = _Where((), True, where.area)
                    else:
                        # Not held, yet on nothing: the observations contradict each other.
                        where.held = None
                        puzzling.add(name)
                    changed = True

    def _sure_support(self, name: str, level: int) -> str | None:
        upper = self.where[name]
        if upper.area is None:
            return None
        for other, w in self.where.items():
            below = other != name and w.levels == (level - 1,) and w.held is not True
            if below and w.area and _farthest(upper.area, w.area) < self.size / 2:
                return other
        return None

    def _only_support(self, name: str, level: int) -> str | None:
        candidates = self._supports(name, level)
        return candidates[0] if len(candidates) == 1 else None

    def _supports(self, name: str, level: int) -> list[str]:
        """The blocks that may be right under `name`, resting at `level` - 1."""
        upper = self.where[name]
        result = []
        for other, w in self.where.items():
            if other == name or (level - 1) not in w.levels or w.held is True:
                continue
            if upper.area and w.area and not _overlap(upper.area, w.area, self.size):
                continue
            result.append(other)
        return result

    def _put_under(self, lower: str, upper: str, level: int) -> None:
        where = self.where[lower]
        above = self.where[upper]
        area = where.area
        if above.area is not None:
            # The upper block's centre of mass is over the lower one's top face.
            reach = self.size / math.sqrt(2)
            near = _grow(above.area, reach)
            area = near if area is None else _intersect(area, near)
        self.where[lower] = _Where((level,), False, area, where.below, where.seen)
        above.below = lower

    def _narrow(self, name: str) -> None:
        """Where a block at a known level can have its centre, less the centres that would put
        it where the frame shows free space at that level, or into a block known to stand
        beside it. Done once per block, and only where it decides something (it costs a look
        at a few thousand points)."""
        where = self.where[name]
        level = where.level
        if level is None or where.area is None or name in self.narrowed:
            return
        self.narrowed.add(name)
        standing = [
            Standing(w.area, self.size)
            for other, w in self.where.items()
            if other != name and w.level == level and w.area is not None
        ]
        heights = self.table + (level - 1 + np.array(SLICES)) * self.size
        centres = possible_centres(self.space, where.area, heights, self.size, standing)
        if len(centres):
            margin = STEP / math.sqrt(2)
            (x0, y0), (x1, y1) = centres.min(axis=0) - margin, centres.max(axis=0) + margin
            where.area = _intersect(where.area, (float(x0), float(x1), float(y0), float(y1)))

    def _zone_undecided(self, name: str) -> bool:
        where = self.where[name]
        if where.level != 1 or where.area is None:
            return False
        return any(_within(where.area, zone) is None for zone in self.scene.zones)

    # -- atoms ---------------------------------------------------------------------------------

    def _at(self, name: str, zone: Zone) -> bool | None:
        where = self.where[name]
        if 1 not in where.levels:
            return False
        if where.area is None:
            return None
        inside = _within(where.area, zone)
        if inside is False:
            return False
        if inside is True and where.level == 1:
            return True
        return None

    def _on(self, name: str, other: str) -> bool | None:
        if name == other:
            return False
        upper, lower = self.where[name], self.where[other]
        if upper.below is not None:
            return upper.below == other
        # It rests on no block: it is in the air, or on the table.
        if upper.held is True or all(k < 2 for k in upper.levels):
            return False
        # `other` cannot carry it: in the air (a suction cup on its top), at no level right
        # under one it may rest at, or too far away.
        if lower.held is True or not any(k - 1 in lower.levels for k in upper.levels):
            return False
        if upper.area and lower.area and not _overlap(upper.area, lower.area, self.size):
            return False
        return None

    def _look_at_zone(self, zone: Zone) -> None:
        """Decide the undecided `at(b, zone)` from the free space over the zone: when no block
        can rest there apart from those known to stand beside it, none of them is there."""
        undecided = [a for a in self._atoms("at", zone.name, 1) if self.value[a] is None]
        if not undecided:
            return
        doubtful = {a.args[0] for a in undecided}
        standing = [
            Standing(w.area, self.size)
            for name, w in self.where.items()
            if w.level == 1 and w.area is not None and name not in doubtful
        ]
        half = zone.size / 2
        area = (zone.x - half, zone.x + half, zone.y - half, zone.y + half)
        if no_block_rests(self.space, area, self.table, self.size, standing):
            for atom in undecided:
                self.value[atom] = False

    def _look_on_top(self, name: str) -> None:
        """Decide the undecided `on(x, name)` from the free space over its top."""
        where = self.where[name]
        undecided = [a for a in self._atoms("on", name, 1) if self.value[a] is None]
        if not undecided or where.level is None or where.area is None:
            return
        doubtful = {a.args[0] for a in undecided}
        standing = [
            Standing(w.area, self.size)
            for other, w in self.where.items()
            if w.level == where.level + 1 and w.area is not None and other not in doubtful
        ]
        # A block on it has its centre over its top face: within half a diagonal of its centre.
        area = _grow(where.area, self.size / math.sqrt(2))
        base = self.table + where.level * self.size
        if no_block_rests(self.space, area, base, self.size, standing):
            for atom in undecided:
                self.value[atom] = False

    def _atoms(self, predicate: str, argument: str, position: int) -> list[Atom]:
        if predicate == "at":
            return [Atom("at", (b.name, argument)) for b in self.scene.blocks]
        return [Atom("on", (b.name, argument)) for b in self.scene.blocks]

    def _clear(self, name: str) -> bool | None:
        held = self.where[name].held
        on_it = [self.value[a] for a in self._atoms("on", name, 1)]
        if held is True or any(v is True for v in on_it):
            return False
        if held is False and all(v is False for v in on_it):
            return True
        return None


def _none_of(values: Iterable[bool | None]) -> bool | None:
    """That none holds: True when all are false, False when one is true, else unknown."""
    values = list(values)
    if any(v is True for v in values):
        return False
    return True if all(v is False for v in values) else None


def _within(area: Area, zone: Zone) -> bool | None:
    """Whether every centre in the area is in the zone (True), none is (False), or some."""
    x0, x1, y0, y1 = area
    half = zone.size / 2
    lo_x, hi_x, lo_y, hi_y = zone.x - half, zone.x + half, zone.y - half, zone.y + half
    if x0 >= lo_x and x1 <= hi_x and y0 >= lo_y and y1 <= hi_y:
        return True
    if x1 < lo_x or x0 > hi_x or y1 < lo_y or y0 > hi_y:
        return False
    return None


def _overlap(a: Area, b: Area, size: float) -> bool:
    """Whether a block with its centre in area `a` can rest on one with its centre in `b`: the
    upper centre over the lower top face, within half a diagonal of the lower centre."""
    reach = size / math.sqrt(2)
    return (
        a[0] - reach < b[1] and b[0] - reach < a[1] and a[2] - reach < b[3] and b[2] - reach < a[3]
    )


def _grow(area: Area, margin: float) -> Area:
    return (area[0] - margin, area[1] + margin, area[2] - margin, area[3] + margin)


def _intersect(a: Area, b: Area) -> Area:
    """Where the centre is, given two areas it is in. Disjoint areas mean the observations
    contradict each other: then it is somewhere in either, and nothing tighter is claimed."""
    x0, x1 = max(a[0], b[0]), min(a[1], b[1])
    y0, y1 = max(a[2], b[2]), min(a[3], b[3])
    if x0 > x1 or y0 > y1:
        return (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))
    return (x0, x1, y0, y1)


def _farthest(a: Area, b: Area) -> float:
    """The largest distance between a point of one area and a point of the other."""
    dx = max(abs(a[1] - b[0]), abs(b[1] - a[0]))
    dy = max(abs(a[3] - b[2]), abs(b[3] - a[2]))
    return math.hypot(dx, dy)
