"""A work-cell layout: table, zones, blocks and cameras, as plain values.

Lengths are metres in the robot's frame: x forward from the robot, y to its left, z up from the
floor. Zones are squares on the table top; blocks are cubes of one colour each.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from demoplan.errors import ModelError
from demoplan.world.model import check_name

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


@dataclass(frozen=True)
class Block:
    """A cube; it starts on a zone, or on another block (`on`)."""

    colour: str
    zone: str | None = None
    on: str | None = None
    size: float = 0.045
    #: Displacement from the centre of what it stands on (m), and rotation about z (degrees).
    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0

    @property
    def name(self) -> str:
        return f"{self.colour}_block"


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
    """Refuse layouts the robot cannot work in, saying which element is wrong and why."""
    names = [z.name for z in scene.zones]
    if not names:
        raise ModelError("a scene needs at least one zone")
    if len(set(names)) != len(names):
        raise ModelError(f"zone names repeat: {sorted(names)}")
    for zone in scene.zones:
        check_name(zone.name, "zone")
        if zone.size <= 0.05:
            raise ModelError(f"zone {zone.name}: size {zone.size} m is too small for a block")
        if not scene.table.contains(zone.x, zone.y, zone.size / 2):
            raise ModelError(f"zone {zone.name} at ({zone.x}, {zone.y}) is not on the table")
        if not reachable(zone.x, zone.y):
            raise ModelError(
                f"zone {zone.name} at ({zone.x}, {zone.y}) is out of the arm's reach: zone "
                f"centres go within x {REACHABLE_X[0]}–{REACHABLE_X[1]}, y {REACHABLE_Y[0]} to "
                f"{REACHABLE_Y[1]}, and x ≥ 0.52 where y > -0.20 (the torso), x ≥ 0.45 where "
                "y > -0.45, x ≤ 0.67 where y < -0.62"
            )
    for i, a in enumerate(scene.zones):
        for b in scene.zones[i + 1 :]:
            if a.overlaps(b):
                raise ModelError(f"zones {a.name} and {b.name} overlap")
    colours = [b.colour for b in scene.blocks]
    for block in scene.blocks:
        if block.colour not in COLOURS:
            raise ModelError(
                f"unknown colour '{block.colour}'; known: {', '.join(sorted(COLOURS))}"
            )
        if (block.zone is None) == (block.on is None):
            raise ModelError(f"{block.name} must be on exactly one zone or one block")
        if block.zone is not None and block.zone not in names:
            raise ModelError(f"{block.name} is on zone '{block.zone}'; zones: {', '.join(names)}")
        if block.on is not None and block.on not in {f"{c}_block" for c in colours}:
            raise ModelError(f"{block.name} is on '{block.on}', which is not a block of the scene")
        if not 0.02 <= block.size <= 0.08:
            raise ModelError(f"{block.name}: size {block.size} m is outside 0.02–0.08 m")
        if max(abs(block.offset[0]), abs(block.offset[1])) > block.size / 2:
            raise ModelError(f"{block.name}: offset {block.offset} is more than half a block")
    if len(set(colours)) != len(colours):
        raise ModelError(f"each block needs its own colour; got {sorted(colours)}")
    supports = [b.on for b in scene.blocks if b.on is not None]
    if len(set(supports)) != len(supports):
        raise ModelError("two blocks are stacked on the same block")
    for zone_name in names:
        on_zone = [b.name for b in scene.blocks if b.zone == zone_name]
        if len(on_zone) > 1:
            raise ModelError(
                f"zone {zone_name} holds {len(on_zone)} blocks side by side: {on_zone}"
            )
    for block in scene.blocks:
        scene.support_of(block)  # rejects stacking cycles
    sizes = {b.size for b in scene.blocks}
    if len(sizes) > 1:
        raise ModelError(f"all blocks of a scene must have one size; got {sorted(sizes)}")
    if scene.table.height <= 0.1 or min(scene.table.half_size) <= 0.05:
        raise ModelError("the table needs a height above 0.1 m and half-sizes above 0.05 m")
    cameras = [c.name for c in scene.cameras]
    if len(set(cameras)) != len(cameras):
        raise ModelError(f"camera names repeat: {sorted(cameras)}")
    for camera in scene.cameras:
        check_name(camera.name, "camera")
        if not 1.0 <= camera.fovy <= 150.0:
            raise ModelError(f"camera {camera.name}: fovy {camera.fovy}° is outside 1–150°")
        if not (16 <= camera.width <= 1920 and 16 <= camera.height <= 1080):
            raise ModelError(
                f"camera {camera.name}: {camera.width}×{camera.height} pixels is outside "
                "16×16 to 1920×1080"
            )
        if not camera.wrist and camera.pos == camera.target:
            raise ModelError(f"camera {camera.name}: pos and target are the same point")
    if scene.perception_camera not in cameras:
        raise ModelError(
            f"the perception camera '{scene.perception_camera}' is not among the cameras "
            f"({', '.join(cameras) or 'none'}): add a [[cameras]] entry named so"
        )
    perceiving = next(c for c in scene.cameras if c.name == scene.perception_camera)
    if perceiving.wrist:
        raise ModelError("the perception camera must be a fixed camera, not the wrist camera")
