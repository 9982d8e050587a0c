"""From blocks seen to the symbolic state, knowing what was not seen.

A perceiver reports each block it sees as an `Observation`: where its centre may be, the
highest and lowest points seen of it, and how high its top can be at most. `to_percept` turns
those into a `Percept` over the work-cell vocabulary — `at(b, z)` for a block resting on a
zone, `on(x, y)` for one resting on another block, `empty(z)`, `clear(b)`, `held(b)` for a
block in the air, and what each block is (its colour, its shape, which blocks it is smaller
than: the scene's record of it, which the camera checks) — in which every atom is seen true,
seen false or unknown.

Blocks have heights of their own: a block rests on the table, or on a block whose top is at its
bottom; the heights its bottom may rest at are the sums of the heights of the blocks that could
be under it.

Nothing is concluded from not seeing something:
* a block that is not seen is unknown, not absent: the facts about it are unknown, and so are
  the facts it could falsify — a zone it could stand on is not reported empty, a block it could
  stand on is not reported clear — unless the frame shows free space where it would have to be
  (`space.no_block_rests`), or every block is accounted for elsewhere;
* a block seen in part gets only the facts its parts decide: a height when one alone fits the
  points seen and the free space above them, a zone when every centre those points allow lies
  in that zone, a support when one block alone can be under it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from itertools import combinations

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
from demoplan.scene.model import MAX_STACK, Block, Scene, Shape, Zone
from demoplan.scene.state import attribute_atoms, scene_objects
from demoplan.world.model import Atom
from demoplan.world.percept import Percept

__all__ = ["Observation", "Percept", "bases", "scene_objects", "to_percept", "unreadable"]

BLOCK_SIZE = 0.045
#: A block rests on a base (0 = the table) when its top is within this many heights (its own,
#: or the scene's lowest block's, whichever is more) of the base plus its own height.
LEVEL_TOLERANCE = 0.3
#: Free space seen from this share of the scene's lowest block's height over a block's top
#: up says nothing stands on it (that block would fill it) and no suction cup holds it (the cup
#: is longer).
FREE_ABOVE = 0.75
#: The least slack (m) on a height, whatever the blocks' heights: a top measured further off in
#: a noisy frame would put a resting block in the air.
LEAST_SLACK = 0.008
#: Stacks considered: up to this many blocks under a block (above any stack the arm builds).
MAX_BELOW = MAX_STACK + 2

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
    #: The height from which the space right above it is seen free, up to the scene's lowest
    #: block higher: its top is lower than that, and nothing (no block, no suction cup) is on it.
    ceiling: float | None = None
    spread_x: float = 0.0
    spread_y: float = 0.0
    #: Its height (the scene's record of it; a cube's is its size).
    height: float = math.nan
    #: What the frame shows of it, when it shows enough: its shape, and its footprint's width.
    shape: Shape | None = None
    width: float | None = None

    def __post_init__(self) -> None:
        if math.isnan(self.height):
            object.__setattr__(self, "height", self.size)

    @property
    def highest(self) -> float:
        """The highest its top can be: its height above its lowest point, below free space."""
        bounds = [] if self.ceiling is None else [self.ceiling]
        if self.bottom is not None:
            bounds.append(self.bottom + self.height)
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

    def free_above(self, least: float) -> bool:
        """Whether the space over its top is seen free, so nothing (no block of the scene, whose
        lowest is `least` high, and no suction cup) stands or holds on it."""
        return self.ceiling is not None and self.ceiling <= self.top + FREE_ABOVE * least


#: Heights are compared in micrometres, as whole numbers: a base is the sum of the heights
#: under a block, and the same sum must compare equal however it was added up.
Micrometres = int


def micrometres(metres: float) -> Micrometres:
    return round(metres * 1e6)


def stack_heights(scene: Scene, name: str) -> tuple[Micrometres, ...]:
    """The heights at which a block's bottom may rest: the table (0), or the top of a stack of
    other blocks of the scene, at most `MAX_BELOW` of them. A roof is among them: nothing stays
    on its ridge in a scene the cell sets out, but a block can lean on one, and what the frame
    does not show is not ruled out."""
    others = [micrometres(b.height) for b in scene.blocks if b.name != name]
    sums = {
        sum(below)
        for count in range(min(len(others), MAX_BELOW) + 1)
        for below in combinations(others, count)
    }
    return tuple(sorted(sums))


def bases(
    obs: Observation, scene: Scene, tolerance: float = LEVEL_TOLERANCE
) -> tuple[Micrometres, ...]:
    """The heights its bottom may rest at: those that put its top between the highest point
    seen of it and the highest its top can be. None fits: it is in the air."""
    slack = max(tolerance * _least_height(scene), tolerance * obs.height, LEAST_SLACK)
    return tuple(
        base
        for base in stack_heights(scene, obs.name)
        if obs.top - slack <= base / 1e6 + obs.height <= obs.highest + slack
    )


def _least_height(scene: Scene) -> float:
    return min((b.height for b in scene.blocks), default=BLOCK_SIZE)


def solid_width(block: Block) -> float:
    """The width of the upright cylinder about its centre the block surely fills at every
    height free space is looked for (`space.SLICES` of its height): its footprint, but for a
    roof, whose sides slope in towards the ridge."""
    if block.shape is Shape.ROOF:
        return block.size * (1 - max(SLICES))
    return block.size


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
    itself says (what each block is: its colour, shape and `smaller`)."""
    return replace(to_percept([], scene), fault=fault)


@dataclass
class _Where:
    """What is known of where one block is."""

    #: Heights (µm above the table) its bottom may rest at; empty: it rests nowhere (in the air).
    bases: tuple[Micrometres, ...]
    #: Whether it is in the air; None when not known.
    held: bool | None
    #: Where its centre may be; None when anywhere.
    area: Area | None
    #: The block it rests on, when known.
    below: str | None = None
    seen: bool = True
    #: The space over its top is seen free (no suction cup on it).
    free_above: bool = False

    @property
    def base(self) -> Micrometres | None:
        """The height its bottom rests at, when that is known and it is not held."""
        return self.bases[0] if len(self.bases) == 1 and self.held is False else None

    @property
    def on_table(self) -> bool:
        return self.base == 0


@dataclass
class _Judge:
    observations: Sequence[Observation]
    scene: Scene
    space: FreeSpace
    where: dict[str, _Where] = field(default_factory=dict)
    value: dict[Atom, bool | None] = field(default_factory=dict)

    def percept(self) -> Percept:
        names = [b.name for b in self.scene.blocks]
        self.blocks = {b.name: b for b in self.scene.blocks}
        self.height = {b.name: micrometres(b.height) for b in self.scene.blocks}
        self.least = _least_height(self.scene)
        self.table = self.scene.table.height
        self.narrowed: set[str] = set()
        self._locate(names)
        self._decide(names)
        unseen = frozenset(n for n in names if not self.where[n].seen)
        state = frozenset(a for a, v in self.value.items() if v is True)
        unknown = frozenset(a for a, v in self.value.items() if v is None)
        return Percept(state, unknown, unseen)

    def _size(self, name: str) -> float:
        return self.blocks[name].size

    def _solid(self, name: str) -> float:
        return solid_width(self.blocks[name])

    def _top(self, name: str, base: Micrometres) -> Micrometres:
        return base + self.height[name]

    def _locate(self, names: list[str]) -> None:
        """Where each block of the scene may be: from its observation, or anywhere."""
        for obs in self.observations:
            if obs.name in names:  # a name the scene does not have is no block of it
                self.where[obs.name] = self._from_observation(obs)
        for name in names:
            if name not in self.where:
                self.where[name] = _Where(stack_heights(self.scene, name), None, None, seen=False)
        self._find_supports()
        for name in names:
            if self._zone_undecided(name):
                self._narrow(name)

    def _decide(self, names: list[str]) -> None:
        """Every atom over the scene's objects: true, false or unknown."""
        for block in self.scene.blocks:
            self.value.update(attribute_atoms(block, self.scene))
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
        options = bases(obs, self.scene)
        free = obs.free_above(self.least)
        if not options:
            return _Where((), True, obs.area)
        return _Where(options, _held(options, free), obs.area, free_above=free)

    def _rule_out_bases(self) -> bool:
        """Drop the heights a block may rest at that no block can hold it at: none of them has
        its top there with the block's centre over it. Returns whether any was dropped."""
        dropped = False
        for name, where in self.where.items():
            if len(where.bases) < 2 or where.area is None:
                continue
            kept = tuple(b for b in where.bases if b == 0 or self._supports(name, b))
            if kept and kept != where.bases:
                where.bases, dropped = kept, True
                # At a height it was dropped from it would be held in the air: on the table it
                # is only when no suction cup can be on it (free space over its top). Above
                # it, it rests on a block or is held there, as for any block seen at one height.
                where.held = (
                    _held(kept, where.free_above)
                    if kept != (0,)
                    else (False if where.free_above else None)
                )
        return dropped

    def _find_supports(self) -> None:
        """Which block each block above the table rests on.

        A block resting above the table rests on a block of the scene (the scene lists every
        block) whose top is at its bottom, with its centre over that block's top face. A block
        seen with its top there and its centre within half a footprint of the upper centre is
        under it (no other block fits there). Otherwise, when a single block of the scene can
        be under it, that one is: at once if it is seen with its top right there (the upper one
        touches it), and if it is not seen, only when the upper block is known not to be held
        (it could be in the air above nothing)."""
        puzzling: set[str] = set()
        changed = True
        while changed:
            changed = self._rule_out_bases()
            for name, where in self.where.items():
                base = where.bases[0] if len(where.bases) == 1 else None
                if not base or where.below is not None or where.held is True:
                    continue
                if name in puzzling:
                    continue
                if any(w.below == name for w in self.where.values()):
                    where.held = False  # a block stands on it: no suction cup is on its top
                under = self._sure_support(name, base)
                if under is None:
                    # Narrower areas may show which block is under it.
                    for other in [name, *self._supports(name, base)]:
                        self._narrow(other)
                    under = self._sure_support(name, base) or self._only_support(name, base)
                if under is not None:
                    below = self.where[under]
                    if below.seen and below.bases == (base - self.height[under],):
                        where.below, where.held = under, False
                        if where.area is not None and below.area is not None:
                            # Its centre is over the lower block's top face.
                            near = _grow(where.area, self._size(under) / math.sqrt(2))
                            below.area = _intersect(below.area, near)
                        changed = True
                    elif where.held is False:
                        self._put_under(under, name, base - self.height[under])
                        changed = True
                elif not self._supports(name, base):
                    if where.held is None:
                        # At a resting height with nothing that could be under it: in the air.
                        self.where[name] = _Where((), True, where.area)
                    else:
                        # Not held, yet on nothing: the observations contradict each other.
                        where.held = None
                        puzzling.add(name)
                    changed = True
        # A block with another standing on it has no suction cup on its top: it is not held.
        carrying = {w.below for w in self.where.values() if w.below is not None}
        for name in carrying:
            if self.where[name].held is None and self.where[name].bases:
                self.where[name].held = False

    def _sure_support(self, name: str, base: Micrometres) -> str | None:
        upper = self.where[name]
        if upper.area is None:
            return None
        for other, w in self.where.items():
            if other == name or w.held is True:
                continue
            close = min(self._size(name), self._size(other)) / 2
            level = w.bases == (base - self.height[other],)
            if level and w.area and _farthest(upper.area, w.area) < close:
                return other
        return None

    def _only_support(self, name: str, base: Micrometres) -> str | None:
        candidates = self._supports(name, base)
        return candidates[0] if len(candidates) == 1 else None

    def _supports(self, name: str, base: Micrometres) -> list[str]:
        """The blocks that may be right under `name`, with their top at `base`."""
        upper = self.where[name]
        result = []
        for other, w in self.where.items():
            if other == name or w.held is True:
                continue
            if base - self.height[other] not in w.bases:
                continue
            if upper.area and w.area and not _overlap(upper.area, w.area, self._size(other)):
                continue
            result.append(other)
        return result

    def _put_under(self, lower: str, upper: str, base: Micrometres) -> None:
        where = self.where[lower]
        above = self.where[upper]
        area = where.area
        if above.area is not None:
            # The upper block's centre of mass is over the lower one's top face.
            near = _grow(above.area, self._size(lower) / math.sqrt(2))
            area = near if area is None else _intersect(area, near)
        self.where[lower] = _Where((base,), False, area, where.below, where.seen)
        above.below = lower

    def _standing(self, base: Micrometres, exclude: Iterable[str], width: float) -> list[Standing]:
        """The blocks known to rest at `base`, but those excluded, as obstacles to a block
        whose solid part is `width` wide."""
        left_out = set(exclude)
        return [
            Standing(w.area, (self._solid(other) + width) / 2)
            for other, w in self.where.items()
            if other not in left_out and w.base == base and w.area is not None
        ]

    def _narrow(self, name: str) -> None:
        """Where a block resting at a known height can have its centre, less the centres that
        would put it where the frame shows free space at that height, or into a block known to
        stand beside it. Done once per block, and only where it decides something (it costs a
        look at a few thousand points)."""
        where = self.where[name]
        base = where.base
        if base is None or where.area is None or name in self.narrowed:
            return
        self.narrowed.add(name)
        width = self._solid(name)
        standing = self._standing(base, [name], width)
        height = self.blocks[name].height
        heights = self.table + base / 1e6 + np.array(SLICES) * height
        centres = possible_centres(self.space, where.area, heights, width, standing)
        if len(centres):
            margin = STEP / math.sqrt(2)
            (x0, y0), (x1, y1) = centres.min(axis=0) - margin, centres.max(axis=0) + margin
            where.area = _intersect(where.area, (float(x0), float(x1), float(y0), float(y1)))

    def _zone_undecided(self, name: str) -> bool:
        where = self.where[name]
        if not where.on_table or where.area is None:
            return False
        return any(_within(where.area, zone) is None for zone in self.scene.zones)

    # -- atoms ---------------------------------------------------------------------------------

    def _at(self, name: str, zone: Zone) -> bool | None:
        where = self.where[name]
        if 0 not in where.bases:
            return False
        if where.area is None:
            return None
        inside = _within(where.area, zone)
        if inside is False:
            return False
        if inside is True and where.on_table:
            return True
        return None

    def _on(self, name: str, other: str) -> bool | None:
        if name == other:
            return False
        upper, lower = self.where[name], self.where[other]
        if upper.below is not None:
            return upper.below == other
        # It rests on no block: it is in the air, or on the table.
        if upper.held is True or all(b == 0 for b in upper.bases):
            return False
        # `other` cannot carry it: in the air (a suction cup on its top), with its top at no
        # height this one may rest at, or too far away.
        below = self.height[other]
        if lower.held is True or not any(b - below in lower.bases for b in upper.bases):
            return False
        if upper.area and lower.area and not _overlap(upper.area, lower.area, self._size(other)):
            return False
        return None

    def _doubtful(self, atoms: list[Atom]) -> tuple[set[str], float, float]:
        """The blocks the undecided atoms are about, and the smallest solid width and height
        among them: free space is looked for where even the smallest of them would be."""
        names = {a.args[0] for a in atoms}
        width = min(self._solid(n) for n in names)
        height = min(self.blocks[n].height for n in names)
        return names, width, height

    def _look_at_zone(self, zone: Zone) -> None:
        """Decide the undecided `at(b, zone)` from the free space over the zone: when no block
        can rest there apart from those known to stand beside it, none of them is there."""
        undecided = [a for a in self._atoms("at", zone.name) if self.value[a] is None]
        if not undecided:
            return
        doubtful, width, height = self._doubtful(undecided)
        standing = self._standing(0, doubtful, width)
        half = zone.size / 2
        area = (zone.x - half, zone.x + half, zone.y - half, zone.y + half)
        if no_block_rests(self.space, area, self.table, width, height, standing):
            for atom in undecided:
                self.value[atom] = False

    def _look_on_top(self, name: str) -> None:
        """Decide the undecided `on(x, name)` from the free space over its top."""
        where = self.where[name]
        undecided = [a for a in self._atoms("on", name) if self.value[a] is None]
        if not undecided or where.base is None or where.area is None:
            return
        doubtful, width, height = self._doubtful(undecided)
        top = self._top(name, where.base)
        standing = self._standing(top, doubtful, width)
        # A block on it has its centre over its top face: within half a diagonal of its centre.
        area = _grow(where.area, self._size(name) / math.sqrt(2))
        if no_block_rests(self.space, area, self.table + top / 1e6, width, height, standing):
            for atom in undecided:
                self.value[atom] = False

    def _atoms(self, predicate: str, argument: str) -> list[Atom]:
        return [Atom(predicate, (b.name, argument)) for b in self.scene.blocks]

    def _clear(self, name: str) -> bool | None:
        held = self.where[name].held
        on_it = [self.value[a] for a in self._atoms("on", name)]
        if held is True or any(v is True for v in on_it):
            return False
        if held is False and all(v is False for v in on_it):
            return True
        return None


def _held(bases: tuple[Micrometres, ...], free_above: bool) -> bool | None:
    """Whether a block seen is in the air, from the heights it may rest at: not when on the
    table; above it, on a block or held right there, unless free space is seen over its top
    (no suction cup; so will a block found under it)."""
    if len(bases) > 1:
        return None
    if bases == (0,):
        return False
    return False if free_above else None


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
    """Whether a block with its centre in area `a` can rest on one of footprint `size` with its
    centre in `b`: the upper centre over the lower top face, within half a diagonal of the
    lower centre."""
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
