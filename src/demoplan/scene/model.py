"""A work-cell layout: table, zones, blocks and cameras, as plain values.

Lengths are metres in the robot's frame: x forward from the robot, y to its left, z up from the
floor. Zones are squares on the table top. Blocks (the objects the robot moves) have one colour
each and a shape: a cube, a slab (flat and thin), a roof (a triangular prism lying on one of its
sides, ridge up) or a disc (a short cylinder); `size` is the width of their footprint.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field, replace
from enum import Enum

from demoplan.errors import ModelError
from demoplan.world.model import check_name

#: Where in a scene file something is: keys and list indices, e.g. ("zones", 2, "x").
KeyPath = tuple[str | int, ...]


class SceneError(ModelError):
    """A scene the cell cannot be built or worked in; `where` is the key path at fault."""

    def __init__(self, message: str, where: KeyPath = ()) -> None:
        super().__init__(message)
        self.where = where


#: Block colours the cell knows, as linear RGB for rendering and hue (degrees) for perception.
COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.08, 0.08),
    "orange": (0.95, 0.45, 0.05),
    "yellow": (0.92, 0.85, 0.08),
    "green": (0.10, 0.70, 0.15),
    "blue": (0.10, 0.25, 0.90),
    "purple": (0.55, 0.12, 0.75),
}


@dataclass(frozen=True)
class Table:
    center: tuple[float, float] = (0.62, -0.40)
    half_size: tuple[float, float] = (0.30, 0.50)
    height: float = 0.75

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        cx, cy = self.center
        hx, hy = self.half_size
        return abs(x - cx) <= hx - margin and abs(y - cy) <= hy - margin


@dataclass(frozen=True)
class Zone:
    name: str
    x: float
    y: float
    size: float = 0.10

    def contains(self, x: float, y: float) -> bool:
        half = self.size / 2
        return abs(x - self.x) <= half and abs(y - self.y) <= half

    def overlaps(self, other: Zone) -> bool:
        reach = (self.size + other.size) / 2
        return abs(self.x - other.x) < reach and abs(self.y - other.y) < reach


class Shape(Enum):
    """What a block looks like; the value is its word in scene files and sentences."""

    CUBE = "cube"
    SLAB = "slab"
    ROOF = "roof"
    DISC = "disc"

    @property
    def height_ratio(self) -> float:
        """Height over footprint width."""
        return _HEIGHT_RATIO[self]

    @property
    def carries(self) -> bool:
        """Whether another block can stand on it: a roof's ridge holds nothing."""
        return self is not Shape.ROOF


_HEIGHT_RATIO = {Shape.CUBE: 1.0, Shape.SLAB: 0.3, Shape.ROOF: 0.5, Shape.DISC: 0.35}


def block_name(colour: str, shape: Shape = Shape.CUBE) -> str:
    """`red_block` for a cube (the cell's first and plainest object), `red_disc` for a disc."""
    return f"{colour}_block" if shape is Shape.CUBE else f"{colour}_{shape.value}"


def colour_of(name: str) -> str:
    """The colour in a block's name (`red` in `red_block` and in `red_disc`)."""
    return name.split("_", 1)[0]


@dataclass(frozen=True)
class Block:
    """An object of one colour; it starts on a zone, or on another block (`on`)."""

    colour: str
    zone: str | None = None
    on: str | None = None
    #: The width of its footprint (m): a cube's edge, a disc's diameter, a roof's base.
    size: float = 0.045
    #: Displacement from the centre of what it stands on (m), and rotation about z (degrees).
    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    shape: Shape = Shape.CUBE

    @property
    def name(self) -> str:
        return block_name(self.colour, self.shape)

    @property
    def height(self) -> float:
        return self.size * self.shape.height_ratio

    def set_on(self, support: str, zones: Collection[str]) -> Block:
        """The same block set down centred on `support`: a zone (one of `zones`) or a block."""
        on_zone = support in zones
        return replace(
            self,
            zone=support if on_zone else None,
            on=None if on_zone else support,
            offset=(0.0, 0.0),
        )

    def smaller_than(self, other: Block) -> bool:
        """Whether its footprint is narrower than the other's. Widths in a scene are equal or
        `SIZE_STEP` apart, so half of it tells them apart."""
        return self.size < other.size - SIZE_STEP / 2


@dataclass(frozen=True)
class Camera:
    """A fixed camera looking from `pos` at `target`, or the wrist camera (`wrist=True`)."""

    name: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fovy: float = 45.0
    width: int = 320
    height: int = 240
    wrist: bool = False


#: The bounding box of where zone centres may be (x, y ranges, robot frame)...
REACHABLE_X = (0.40, 0.72)
REACHABLE_Y = (-0.70, -0.10)
#: ...and the table heights (m) for which that region holds, with a centimetre's margin.
#: Measured in the cell in 1 cm steps: a block was picked from and placed on zones at six
#: corners of the region at every height from 0.69 to 0.77 m; at 0.68 m and below the far
#: corner (0.67, -0.70) is out of reach, at 0.78 m and above the elbow meets the torso at
#: (0.52, -0.12).
REACHABLE_TABLE_HEIGHT = (0.70, 0.76)


#: The least height (m) of a block: thinner, its side is a sliver in the camera's view.
MIN_HEIGHT = 0.012
#: Blocks of one scene are the same size or differ by this much at least (m): the camera tells
#: widths apart to a few millimetres, so "smaller" is never a close call.
SIZE_STEP = 0.01
#: The highest stack a scene may start with (and the perceiver looks for).
MAX_STACK = 5


def reachable(x: float, y: float) -> bool:
    """Whether a block on a zone centred here can be picked and placed top-down.

    Measured in the cell on a 5 cm grid (descent to a block's top from 20 cm above), with a
    margin: near the robot's body the elbow meets the torso, in the far corner the wrist runs
    out of range."""
    if not (REACHABLE_X[0] <= x <= REACHABLE_X[1] and REACHABLE_Y[0] <= y <= REACHABLE_Y[1]):
        return False
    if y > -0.20 and x < 0.52:  # the elbow would meet the torso
        return False
    if y > -0.45 and x < 0.45:
        return False
    return not (y < -0.62 and x > 0.67)  # the far corner


@dataclass(frozen=True)
class Scene:
    zones: tuple[Zone, ...]
    blocks: tuple[Block, ...] = ()
    table: Table = field(default_factory=Table)
    cameras: tuple[Camera, ...] = ()
    #: The camera the camera perceiver reads.
    perception_camera: str = "overhead"

    def __post_init__(self) -> None:
        validate(self)

    def zone(self, name: str) -> Zone:
        for z in self.zones:
            if z.name == name:
                return z
        raise ModelError(f"no zone '{name}'; zones: {', '.join(z.name for z in self.zones)}")

    def camera(self, name: str) -> Camera:
        for c in self.cameras:
            if c.name == name:
                return c
        raise ModelError(f"no camera '{name}'; cameras: {', '.join(c.name for c in self.cameras)}")

    def block(self, name: str) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise ModelError(f"no block '{name}'; blocks: {', '.join(b.name for b in self.blocks)}")

    def target(self, name: str) -> Zone | Block:
        """What a block can be put on: a zone, or a block, by name."""
        places: list[Zone | Block] = [*self.zones, *self.blocks]
        for place in places:
            if place.name == name:
                return place
        raise ModelError(
            f"nowhere called '{name}' to put a block on: zones "
            f"{', '.join(z.name for z in self.zones)}; blocks "
            f"{', '.join(b.name for b in self.blocks)}"
        )

    def with_blocks(self, *blocks: Block) -> Scene:
        """The same cell with other blocks on it (the layout and cameras stay)."""
        return replace(self, blocks=tuple(blocks))

    def support_of(self, block: Block) -> Zone:
        """The zone under a block, following a stack down."""
        seen = {block.name}
        while block.on is not None:
            block = self.block(block.on)
            if block.name in seen:
                raise ModelError(f"blocks are stacked in a cycle through {block.name}")
            seen.add(block.name)
        assert block.zone is not None
        return self.zone(block.zone)

    def level_of(self, block: Block) -> int:
        """1 for a block on a zone, 2 for one on top of it, ..."""
        level = 1
        while block.on is not None:
            block = self.block(block.on)
            level += 1
        return level


def validate(scene: Scene) -> None:
    """Refuse layouts the robot cannot work in, saying which element is wrong and why; the
    error's `where` is the key path of the element in a scene file."""
    table = scene.table
    _finite(("table", "center"), "table center", *table.center)
    _finite(("table", "half_size"), "table half_size", *table.half_size)
    _finite(("table", "height"), "table height", table.height)
    if min(table.half_size) <= 0.05 or max(table.half_size) > 2.0:
        raise SceneError(
            f"table half_size {table.half_size} is outside 0.05–2 m", ("table", "half_size")
        )
    low, high = REACHABLE_TABLE_HEIGHT
    if not low <= table.height <= high:
        raise SceneError(
            f"table height {table.height} m is out of the arm's reach: the table top must be "
            f"within {low:.2f}–{high:.2f} m",
            ("table", "height"),
        )
    names = [z.name for z in scene.zones]
    if not names:
        raise SceneError("a scene needs at least one zone", ("zones",))
    seen: dict[str, int] = {}
    for i, zone in enumerate(scene.zones):
        where: KeyPath = ("zones", i)
        _named(zone.name, "zone", (*where, "name"))
        if zone.name in seen:
            raise SceneError(
                f"zone names repeat: {zone.name} (zones {seen[zone.name] + 1} and {i + 1})",
                (*where, "name"),
            )
        seen[zone.name] = i
        _finite((*where, "x"), f"zone {zone.name} x", zone.x)
        _finite((*where, "y"), f"zone {zone.name} y", zone.y)
        _finite((*where, "size"), f"zone {zone.name} size", zone.size)
        if zone.size <= 0.05 or zone.size > 0.5:
            raise SceneError(
                f"zone {zone.name}: size {zone.size} m is outside 0.05–0.5 m (a block must fit)",
                (*where, "size"),
            )
        if not table.contains(zone.x, zone.y, zone.size / 2):
            raise SceneError(f"zone {zone.name} at ({zone.x}, {zone.y}) is not on the table", where)
        if not reachable(zone.x, zone.y):
            raise SceneError(
                f"zone {zone.name} at ({zone.x}, {zone.y}) is out of the arm's reach: zone "
                f"centres go within x {REACHABLE_X[0]}–{REACHABLE_X[1]}, y {REACHABLE_Y[0]} to "
                f"{REACHABLE_Y[1]}, and x ≥ 0.52 where y > -0.20 (the torso), x ≥ 0.45 where "
                "y > -0.45, x ≤ 0.67 where y < -0.62",
                where,
            )
    for i, a in enumerate(scene.zones):
        for j, b in enumerate(scene.zones[i + 1 :], i + 1):
            if a.overlaps(b):
                raise SceneError(f"zones {a.name} and {b.name} overlap", ("zones", j))
    colours: dict[str, int] = {}
    for i, block in enumerate(scene.blocks):
        where = ("blocks", i)
        if block.colour not in COLOURS:
            raise SceneError(
                f"unknown colour '{block.colour}'; known: {', '.join(sorted(COLOURS))}",
                (*where, "colour"),
            )
        if block.colour in colours:
            raise SceneError(
                f"each block needs its own colour; blocks {colours[block.colour] + 1} and "
                f"{i + 1} are both {block.colour}",
                (*where, "colour"),
            )
        colours[block.colour] = i
        if (block.zone is None) == (block.on is None):
            raise SceneError(f"{block.name} must be on exactly one zone or one block", where)
        if not isinstance(block.shape, Shape):
            raise SceneError(
                f"unknown shape '{block.shape}'; known: {', '.join(s.value for s in Shape)}",
                (*where, "shape"),
            )
        if block.zone is not None and block.zone not in names:
            raise SceneError(
                f"{block.name} is on zone '{block.zone}'; zones: {', '.join(names)}",
                (*where, "zone"),
            )
        _finite((*where, "size"), f"{block.name} size", block.size)
        if not 0.02 <= block.size <= 0.08:
            raise SceneError(
                f"{block.name}: size {block.size} m is outside 0.02–0.08 m", (*where, "size")
            )
        if block.height < MIN_HEIGHT:
            raise SceneError(
                f"{block.name}: a {block.shape.value} {block.size} m wide is "
                f"{block.height * 1000:.0f} mm high; the camera needs {MIN_HEIGHT * 1000:.0f} mm: "
                f"make it at least {MIN_HEIGHT / block.shape.height_ratio:.3f} m wide",
                (*where, "size"),
            )
        _finite((*where, "offset"), f"{block.name} offset", *block.offset)
        if max(abs(block.offset[0]), abs(block.offset[1])) > block.size / 2:
            raise SceneError(
                f"{block.name}: offset {block.offset} is more than half a block",
                (*where, "offset"),
            )
        _finite((*where, "yaw"), f"{block.name} yaw", block.yaw)
        if abs(block.yaw) > 360:
            raise SceneError(
                f"{block.name}: yaw {block.yaw}° is outside -360–360°", (*where, "yaw")
            )
    shapes = {b.name: b.shape for b in scene.blocks}
    supports: dict[str, int] = {}
    for i, block in enumerate(scene.blocks):
        if block.on is None:
            continue
        if block.on not in shapes:
            raise SceneError(
                f"{block.name} is on '{block.on}', which is not a block of the scene",
                ("blocks", i, "on"),
            )
        if not shapes[block.on].carries:
            raise SceneError(
                f"{block.name} cannot stand on {block.on}: nothing stays on a roof's ridge",
                ("blocks", i, "on"),
            )
        if block.on in supports:
            raise SceneError(
                f"two blocks are stacked on {block.on} (blocks {supports[block.on] + 1} and "
                f"{i + 1})",
                ("blocks", i, "on"),
            )
        supports[block.on] = i
    for zone_name in names:
        on_zone = [(i, b.name) for i, b in enumerate(scene.blocks) if b.zone == zone_name]
        if len(on_zone) > 1:
            raise SceneError(
                f"zone {zone_name} holds {len(on_zone)} blocks side by side: "
                f"{[n for _, n in on_zone]}",
                ("blocks", on_zone[1][0], "zone"),
            )
    for i, block in enumerate(scene.blocks):
        try:
            scene.support_of(block)  # rejects stacking cycles
        except ModelError as exc:
            raise SceneError(str(exc), ("blocks", i, "on")) from None
    for i, block in enumerate(scene.blocks):
        close = [
            b.name for b in scene.blocks[:i] if 0 < abs(b.size - block.size) < SIZE_STEP - 1e-9
        ]
        if close:
            raise SceneError(
                f"{block.name} is {block.size} m wide and {close[0]} "
                f"{scene.block(close[0]).size} m: sizes in a scene are the same or "
                f"{SIZE_STEP * 100:.0f} cm apart, so the camera can tell which is smaller",
                ("blocks", i, "size"),
            )
        if scene.level_of(block) > MAX_STACK:
            raise SceneError(
                f"{block.name} is {scene.level_of(block)} high in its stack: stacks go at most "
                f"{MAX_STACK} high",
                ("blocks", i, "on"),
            )
    cameras: dict[str, int] = {}
    for i, camera in enumerate(scene.cameras):
        where = ("cameras", i)
        _named(camera.name, "camera", (*where, "name"))
        if camera.name in cameras:
            raise SceneError(f"camera names repeat: {camera.name}", (*where, "name"))
        cameras[camera.name] = i
        _finite((*where, "pos"), f"camera {camera.name} pos", *camera.pos)
        _finite((*where, "target"), f"camera {camera.name} target", *camera.target)
        if max(abs(v) for v in (*camera.pos, *camera.target)) > 10.0:
            raise SceneError(
                f"camera {camera.name}: pos and target must be within 10 m of the robot",
                (*where, "pos"),
            )
        _finite((*where, "fovy"), f"camera {camera.name} fovy", camera.fovy)
        if not 1.0 <= camera.fovy <= 150.0:
            raise SceneError(
                f"camera {camera.name}: fovy {camera.fovy}° is outside 1–150°", (*where, "fovy")
            )
        if not (16 <= camera.width <= 1920 and 16 <= camera.height <= 1080):
            key = "width" if not 16 <= camera.width <= 1920 else "height"
            raise SceneError(
                f"camera {camera.name}: {camera.width}×{camera.height} pixels is outside "
                "16×16 to 1920×1080",
                (*where, key),
            )
        if not camera.wrist and camera.pos == camera.target:
            raise SceneError(
                f"camera {camera.name}: pos and target are the same point", (*where, "target")
            )
    if scene.perception_camera not in cameras:
        raise SceneError(
            f"the perception camera '{scene.perception_camera}' is not among the cameras "
            f"({', '.join(cameras) or 'none'}): add a [[cameras]] entry named so",
            ("perception", "camera"),
        )
    perceiving = scene.cameras[cameras[scene.perception_camera]]
    if perceiving.wrist:
        raise SceneError(
            "the perception camera must be a fixed camera, not the wrist camera",
            ("perception", "camera"),
        )


def _finite(where: KeyPath, what: str, *values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        shown = values[0] if len(values) == 1 else values
        raise SceneError(f"{what} must be a finite number, got {shown}", where)


def _named(name: str, kind: str, where: KeyPath) -> None:
    try:
        check_name(name, kind)
    except ModelError as exc:
        raise SceneError(str(exc), where) from None
