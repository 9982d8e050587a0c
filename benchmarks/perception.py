"""Camera perception against the simulator's truth, under image conditions, with blocks close
together and with the arm in view; and the simulation's speed.

    .venv/bin/python benchmarks/perception.py [--scenes 500] [--close 200] [--arm 200]

* Nominal scenes: several random zone layouts (3–6 zones), and per layout scenes of 1–6 blocks of
  distinct colours on random zones, placed up to 2 cm off centre and turned up to ±45°, some
  stacked up to three high; the arm parked.
* Image conditions: every nominal frame is read again through a camera that corrupts it —
  RGB noise σ 10 and 25, depth noise σ 5 and 10 mm, brightness ×0.3, ×0.6 and ×1.4, hue ±10°.
  The perceiver gets the corrupted frame from `Camera.read()`, as from a worse camera.
* Blocks close together: layouts of small zones (5.5 cm) in rows along the camera's axis, across
  it and in grids, touching (neighbouring blocks 1 cm apart) or 1 cm apart (blocks 2 cm apart),
  with stacks up to three high.
* Arm in view: nominal scenes with the arm hovering over the table between the camera and a
  block (suction off), some frames taken while it moves.

The truth is computed here from the simulator's block poses (positions and orientations), the
zones and the table, by code that shares nothing with the perceiver. Every candidate ground atom
of the vocabulary over the scene's objects is graded: right (the percept says what the truth
says), wrong (it says the opposite) or unknown (the percept does not decide it; unknown is not
right). A false "empty" or a false "clear" is a wrong atom asserting `empty(z)` or `clear(b)`.

Results go to docs/benchmarks.md, between `<!-- perception:start -->` and `<!-- perception:end -->`.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from demoplan.perception import CameraPerceiver, Frame, Observation, Percept
from demoplan.robots import MotionFailed, UnreachableTarget
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import COLOURS, Block, Camera, Scene, Table, Zone, load_scene
from demoplan.scene.model import REACHABLE_X, REACHABLE_Y, Shape, reachable
from demoplan.world import cell_vocabulary
from demoplan.world.model import Atom
from report import cpu, write_section

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- perception:start -->", "<!-- perception:end -->"
#: How far (m) a block's bottom may be from its support's top and still rest on it.
RESTING = 0.008
#: Each shape's height over its footprint's width, as this benchmark builds them.
HEIGHT_RATIO = {"cube": 1.0, "slab": 0.3, "roof": 0.5, "disc": 0.35}
#: Footprint widths (m) of the shapes scenes: 1 cm apart, so "smaller" is never a close call.
WIDTHS = (0.04, 0.05, 0.06, 0.07)


# -- scenes -----------------------------------------------------------------------------------


def random_layout(rng: np.random.Generator, cameras: tuple[Camera, ...], table: Table) -> Scene:
    """3–6 zones at random reachable places, at least 14 cm apart (centre to centre)."""
    count = int(rng.integers(3, 7))
    zones: list[Zone] = []
    names = "ABCDEFGH"
    while len(zones) < count:
        x = rng.uniform(REACHABLE_X[0] + 0.03, REACHABLE_X[1] - 0.03)
        y = rng.uniform(REACHABLE_Y[0] + 0.05, REACHABLE_Y[1] - 0.05)
        if not reachable(x, y) or not table.contains(x, y, 0.05):
            continue
        if all(np.hypot(x - z.x, y - z.y) >= 0.14 for z in zones):
            zones.append(Zone(names[len(zones)], round(x, 3), round(y, 3)))
    return Scene(zones=tuple(zones), table=table, cameras=cameras)


def close_layout(
    rng: np.random.Generator, cameras: tuple[Camera, ...], table: Table, gap: float
) -> Scene:
    """Small zones side by side, `gap` apart: a row along the camera's axis (x), a row across
    it (y), or a grid of 2×2, 2×3 or 3×2."""
    size = 0.055
    pitch = size + gap
    shape = [(int(rng.integers(3, 6)), 1), (1, int(rng.integers(3, 6))), (2, 2), (2, 3), (3, 2)]
    rows, cols = shape[int(rng.integers(len(shape)))]
    while True:
        x0 = rng.uniform(REACHABLE_X[0], REACHABLE_X[1] - (rows - 1) * pitch)
        y0 = rng.uniform(REACHABLE_Y[0], REACHABLE_Y[1] - (cols - 1) * pitch)
        centres = [
            (round(x0 + i * pitch, 4), round(y0 + j * pitch, 4))
            for i in range(rows)
            for j in range(cols)
        ]
        if all(reachable(x, y) and table.contains(x, y, size / 2) for x, y in centres):
            break
    zones = tuple(Zone("ABCDEFGHIJ"[k], x, y, size) for k, (x, y) in enumerate(centres))
    return Scene(zones=zones, table=table, cameras=cameras)


def random_blocks(
    rng: np.random.Generator,
    layout: Scene,
    offset: float = 0.02,
    turn: float = 45.0,
    stacking: float = 0.35,
    fewest: int = 1,
) -> tuple[Block, ...]:
    """`fewest`–6 blocks of distinct colours on random zones, each up to `offset` off its zone's
    centre (8 mm, or `offset` if less, off the block below) and turned up to ±`turn` degrees;
    with probability `stacking` a block goes on top of another (stacks up to three)."""
    count = int(rng.integers(fewest, 7))
    colours = list(rng.permutation(list(COLOURS))[:count])
    blocks: list[Block] = []
    free_zones = [z.name for z in layout.zones]
    rng.shuffle(free_zones)
    heights: dict[str, int] = {}
    on_block = min(offset, 0.008)
    for colour in colours:
        tops = [
            b for b in blocks if not any(o.on == b.name for o in blocks) and heights[b.name] < 3
        ]
        yaw = float(rng.uniform(-turn, turn))
        if free_zones and (not tops or rng.random() > stacking):
            shift = (float(rng.uniform(-offset, offset)), float(rng.uniform(-offset, offset)))
            blocks.append(Block(str(colour), zone=free_zones.pop(), offset=shift, yaw=yaw))
            heights[f"{colour}_block"] = 1
        elif tops:
            below = tops[int(rng.integers(len(tops)))]
            shift = (
                float(rng.uniform(-on_block, on_block)),
                float(rng.uniform(-on_block, on_block)),
            )
            blocks.append(Block(str(colour), on=below.name, offset=shift, yaw=yaw))
            heights[f"{colour}_block"] = heights[below.name] + 1
    return tuple(blocks)


def hover_arm(
    cell: SimulatedCell, scene: Scene, rng: np.random.Generator, hide: bool = True
) -> bool:
    """Bring the cup over the table (suction off), above the tallest stack; sometimes the frame
    is taken mid-move. With `hide` the cup is put between the camera and one of the blocks, at a
    random height (the worst case); otherwise anywhere over the zones' region, 5–30 cm above the
    stacks (an arm at work in view). Returns whether the arm got there (False: the arm could not
    reach, and stays where it stopped)."""
    poses = cell.block_poses()
    table = scene.table.height
    tops = {b.name: poses[b.name][0][2] + b.size / 2 for b in scene.blocks}
    ceiling = max([table, *tops.values()])
    if not hide:
        xs, ys = [z.x for z in scene.zones], [z.y for z in scene.zones]
        target = np.array(
            [
                rng.uniform(min(xs) - 0.05, max(xs) + 0.05),
                rng.uniform(min(ys) - 0.05, max(ys) + 0.05),
                ceiling + rng.uniform(0.05, 0.30),
            ]
        )
        return _hover(cell, np.clip(target, cell.workspace.low, cell.workspace.high), rng)
    if scene.blocks:
        name = scene.blocks[int(rng.integers(len(scene.blocks)))].name
        x, y, top = poses[name][0][0], poses[name][0][1], tops[name]
    else:
        zone = scene.zones[int(rng.integers(len(scene.zones)))]
        x, y, top = zone.x, zone.y, table
    height = max(top + rng.uniform(0.03, 0.20), ceiling + 0.04)
    # The camera looks down at about 55°: a point 0.7 h towards it, h higher, is on the ray.
    forward = 0.7 * (height - top) + rng.uniform(-0.03, 0.04)
    target = np.array([x + forward, y + rng.uniform(-0.04, 0.04), height])
    return _hover(cell, np.clip(target, cell.workspace.low, cell.workspace.high), rng)


def _hover(cell: SimulatedCell, target: np.ndarray, rng: np.random.Generator) -> bool:
    try:
        cell.move_ee(target, 0.4)
        if rng.random() < 0.3:  # on its way elsewhere when the camera reads
            onward = target + [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.0]
            cell.set_ee_target(np.clip(onward, cell.workspace.low, cell.workspace.high))
            cell.advance(float(rng.uniform(0.05, 0.3)))
    except (UnreachableTarget, MotionFailed):
        return False
    return True


# -- the truth, from the simulator's poses ----------------------------------------------------


def random_shapes(rng: np.random.Generator, layout: Scene) -> tuple[Block, ...]:
    """2–6 blocks of distinct colours, each of a random shape and width, on random zones or on
    each other (stacks up to five; nothing on a roof), within 3 mm of centre and turned up to
    ±45°."""
    count = int(rng.integers(2, 7))
    colours = list(rng.permutation(list(COLOURS))[:count])
    blocks: list[Block] = []
    free_zones = [z.name for z in layout.zones]
    rng.shuffle(free_zones)
    heights: dict[str, int] = {}
    for colour in colours:
        shape = Shape(str(rng.choice([s.value for s in Shape])))
        width = float(rng.choice(WIDTHS))
        tops = [
            b for b in blocks
            if not any(o.on == b.name for o in blocks) and heights[b.name] < 5
            and b.shape is not Shape.ROOF
        ]  # fmt: skip
        shift = (float(rng.uniform(-0.003, 0.003)), float(rng.uniform(-0.003, 0.003)))
        yaw = float(rng.uniform(-45, 45))
        if free_zones and (not tops or rng.random() > 0.55):
            block = Block(str(colour), free_zones.pop(), None, width, shift, yaw, shape)
            heights[block.name] = 1
        elif tops:
            below = tops[int(rng.integers(len(tops)))]
            block = Block(str(colour), None, below.name, width, shift, yaw, shape)
            heights[block.name] = heights[below.name] + 1
        else:
            continue
        blocks.append(block)
    return tuple(blocks)


def height_of(block: Block) -> float:
    return block.size * HEIGHT_RATIO[block.shape.value]


def attributes(scene: Scene) -> set[Atom]:
    """What each block is, as it was put in the cell: its colour, its shape, and the blocks
    whose footprint is wider than its own."""
    atoms = {Atom(b.colour, (b.name,)) for b in scene.blocks}
    atoms |= {Atom(f"{b.shape.value}-shaped", (b.name,)) for b in scene.blocks}
    atoms |= {
        Atom("smaller", (a.name, b.name))
        for a in scene.blocks
        for b in scene.blocks
        if a.size < b.size - 0.005
    }
    return atoms


def true_state(scene: Scene, poses: dict[str, tuple[np.ndarray, np.ndarray]]) -> frozenset[Atom]:
    """The atoms that hold, from where the blocks are: a block rests on the table when its
    bottom is at the table's height, on another block when its bottom is at that block's top and
    their footprints overlap; a block resting on the table with its centre inside a zone's square
    is at that zone; a zone is empty when no block is at it; a resting block is clear when none
    rests on it; a block that rests on nothing is held."""
    table = scene.table.height
    size = {b.name: b.size for b in scene.blocks}
    height = {b.name: height_of(b) for b in scene.blocks}
    centre = {name: poses[name][0] for name in size}
    bottom = {name: centre[name][2] - height[name] / 2 for name in size}
    support: dict[str, str] = {}  # block -> "table" or the block under it
    for name in sorted(size, key=lambda n: bottom[n]):
        if abs(bottom[name] - table) < RESTING:
            support[name] = "table"
            continue
        under = [
            other
            for other in support
            if other != name
            and abs(bottom[name] - (centre[other][2] + height[other] / 2)) < RESTING
            and np.hypot(*(centre[name][:2] - centre[other][:2])) < (size[name] + size[other]) / 2
        ]
        if under:
            support[name] = min(under, key=lambda o: np.hypot(*(centre[name][:2] - centre[o][:2])))
    atoms = attributes(scene)
    occupied = set()
    for name in size:
        below = support.get(name)
        if below is None:
            atoms.add(Atom("held", (name,)))
            continue
        if name not in support.values():
            atoms.add(Atom("clear", (name,)))
        if below != "table":
            atoms.add(Atom("on", (name, below)))
            continue
        x, y = centre[name][:2]
        for zone in scene.zones:
            if abs(x - zone.x) <= zone.size / 2 and abs(y - zone.y) <= zone.size / 2:
                atoms.add(Atom("at", (name, zone.name)))
                occupied.add(zone.name)
    atoms |= {Atom("empty", (z.name,)) for z in scene.zones if z.name not in occupied}
    return frozenset(atoms)


def specified_state(scene: Scene) -> frozenset[Atom]:
    """The atoms of the scene as specified (where each block was put), to notice blocks the
    physics moved (a stack that slid, a block the arm pushed)."""
    atoms = attributes(scene)
    supports = {b.on for b in scene.blocks if b.on}
    for b in scene.blocks:
        atoms.add(Atom("on", (b.name, b.on)) if b.on else Atom("at", (b.name, str(b.zone))))
        if b.name not in supports:
            atoms.add(Atom("clear", (b.name,)))
    used = {b.zone for b in scene.blocks}
    return frozenset(atoms | {Atom("empty", (z.name,)) for z in scene.zones if z.name not in used})


def candidates(scene: Scene) -> list[Atom]:
    objects = {**{b.name: "block" for b in scene.blocks}, **{z.name: "zone" for z in scene.zones}}
    return list(cell_vocabulary().atoms_over(objects))


# -- image conditions -------------------------------------------------------------------------

Corrupt = Callable[[Frame, np.random.Generator], Frame]


def rgb_noise(sigma: float) -> Corrupt:
    def corrupt(frame: Frame, rng: np.random.Generator) -> Frame:
        noisy = frame.rgb + rng.normal(0.0, sigma, frame.rgb.shape)
        return replace(frame, rgb=np.clip(np.round(noisy), 0, 255).astype(np.uint8))

    return corrupt


def depth_noise(sigma: float) -> Corrupt:
    def corrupt(frame: Frame, rng: np.random.Generator) -> Frame:
        valid = np.isfinite(frame.depth) & (frame.depth > 0)
        noise = rng.normal(0.0, sigma, frame.depth.shape)
        depth = np.where(valid, frame.depth + noise, frame.depth).astype(np.float32)
        return replace(frame, depth=depth)

    return corrupt


def brightness(factor: float) -> Corrupt:
    def corrupt(frame: Frame, rng: np.random.Generator) -> Frame:
        scaled = np.clip(np.round(frame.rgb * factor), 0, 255).astype(np.uint8)
        return replace(frame, rgb=scaled)

    return corrupt


def hue_shift(degrees: float) -> Corrupt:
    def corrupt(frame: Frame, rng: np.random.Generator) -> Frame:
        hsv = cv2.cvtColor(frame.rgb.astype(np.float32) / 255, cv2.COLOR_RGB2HSV)
        hsv[..., 0] = (hsv[..., 0] + degrees) % 360  # float HSV: hue in degrees
        rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB) * 255
        return replace(frame, rgb=np.clip(np.round(rgb), 0, 255).astype(np.uint8))

    return corrupt


IMAGE_CONDITIONS: dict[str, Corrupt | None] = {
    "nominal": None,
    "RGB noise σ 10": rgb_noise(10),
    "RGB noise σ 25": rgb_noise(25),
    "depth noise σ 5 mm": depth_noise(0.005),
    "depth noise σ 10 mm": depth_noise(0.010),
    "brightness ×0.3": brightness(0.3),
    "brightness ×0.6": brightness(0.6),
    "brightness ×1.4": brightness(1.4),
    "hue +10°": hue_shift(10),
    "hue −10°": hue_shift(-10),
}
CLOSE = {"blocks 1 cm apart (zones touching)": 0.0005, "blocks 2 cm apart (zones 1 cm apart)": 0.01}
ARM = "arm in view"
SHAPES = "shapes and sizes, stacks up to 5 of mixed heights"
HIDING = "arm hiding a block (worst case, no accuracy target)"


class ReplayCamera:
    """A camera that gives one recorded frame, corrupted or not, to whoever reads it."""

    def __init__(
        self,
        name: str,
        frame: Frame,
        corrupt: Corrupt | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.name = name
        self.frame = frame
        self.corrupt = corrupt
        self.rng = rng or np.random.default_rng(0)

    def read(self) -> Frame:
        return self.frame if self.corrupt is None else self.corrupt(self.frame, self.rng)


# -- grading ----------------------------------------------------------------------------------


def grade_frame(cell: SimulatedCell, scene: Scene, rng: np.random.Generator, tally: Tally) -> None:
    """One frame of the cell as it is, read as it comes (no corruption), graded into `tally`
    against the simulator's poses."""
    frame = cell.frame(scene.perception_camera)
    truth = true_state(scene, cell.block_poses())
    percept, _ = perceive(scene, frame, None, rng)
    tally.moved += truth != specified_state(scene)
    tally.add(percept, truth, candidates(scene), scene)


@dataclass
class ShapeTally:
    """Per shape: the blocks put in the cell, how many the frame showed the shape of (right or
    wrong: a wrong one is refused by the perceiver), how many it did not, and the footprint
    widths measured less the true ones."""

    blocks: collections.Counter[str] = field(default_factory=collections.Counter)
    told: collections.Counter[str] = field(default_factory=collections.Counter)
    refused: collections.Counter[str] = field(default_factory=collections.Counter)
    width_errors: dict[str, list[float]] = field(default_factory=dict)

    def add(self, scene: Scene, seen: Iterable[Observation], refused: Iterable[str]) -> None:
        by_name = {o.name: o for o in seen}
        for block in scene.blocks:
            shape = block.shape.value
            self.blocks[shape] += 1
            if block.name in refused:
                self.refused[shape] += 1
                continue
            obs = by_name.get(block.name)
            if obs is not None and obs.shape is not None:
                self.told[shape] += obs.shape is block.shape
            if obs is not None and obs.width is not None:
                self.width_errors.setdefault(shape, []).append(obs.width - block.size)


@dataclass
class Tally:
    scenes: int = 0
    atoms: int = 0
    right: int = 0
    wrong: int = 0
    unknown: int = 0
    false_empty: int = 0
    false_clear: int = 0
    exact: int = 0
    unseen: int = 0
    #: Unknown atoms naming a block the perceiver did not see.
    about_unseen: int = 0
    blocks: int = 0
    moved: int = 0
    examples: list[str] = field(default_factory=list)

    def add(
        self, percept: Percept, truth: frozenset[Atom], atoms: Iterable[Atom], scene: Scene
    ) -> None:
        wrong: list[Atom] = []
        unknown = 0
        total = 0
        for atom in atoms:
            total += 1
            seen = percept.holds(atom)
            if seen is None:
                unknown += 1
            elif seen != (atom in truth):
                wrong.append(atom)
        self.scenes += 1
        self.atoms += total
        self.unknown += unknown
        self.wrong += len(wrong)
        self.right += total - unknown - len(wrong)
        self.false_empty += sum(a.predicate == "empty" and a not in truth for a in wrong)
        self.false_clear += sum(a.predicate == "clear" and a not in truth for a in wrong)
        self.exact += not wrong and not unknown
        self.unseen += len(percept.unseen)
        self.about_unseen += sum(
            any(arg in percept.unseen for arg in a.args) for a in percept.unknown
        )
        self.blocks += len(scene.blocks)
        if wrong and len(self.examples) < 4:
            said = ", ".join(f"{'' if a in percept.state else 'not '}{a}" for a in sorted(wrong))
            where = [(b.name, b.zone or b.on) for b in scene.blocks]
            self.examples.append(f"blocks {where}: said {said}")

    @property
    def accuracy(self) -> float:
        return self.right / self.atoms if self.atoms else 1.0


def perceive(
    scene: Scene, frame: Frame, corrupt: Corrupt | None, rng: np.random.Generator
) -> tuple[Percept, float]:
    """The camera perceiver's percept of a (corrupted) frame, and the seconds it took."""
    perceiver = CameraPerceiver(ReplayCamera(scene.perception_camera, frame, corrupt, rng), scene)
    started = time.perf_counter()
    _, percept = perceiver.look()
    return percept, time.perf_counter() - started


# -- the run ----------------------------------------------------------------------------------


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenes", type=int, default=500, help="nominal scenes (and per image condition)"
    )
    parser.add_argument("--layouts", type=int, default=5)
    parser.add_argument("--close", type=int, default=200, help="scenes per close-blocks condition")
    parser.add_argument("--arm", type=int, default=200, help="scenes with the arm in view")
    parser.add_argument(
        "--shapes", type=int, default=200, help="scenes of blocks of several shapes and sizes"
    )
    parser.add_argument("--moves", type=int, default=6, help="pick-and-place moves for the RTF")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    parser.add_argument(
        "--baseline",
        type=Path,
        help="an earlier output of this benchmark (another version of the code): its table of "
        "conditions is shown next to this run's",
    )
    parser.add_argument("--baseline-label", default="an earlier version", help="what it ran on")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    paper = load_scene()
    tallies: dict[str, Tally] = {}
    renders: list[float] = []
    processing: list[float] = []
    noise = {name: np.random.default_rng([args.seed, i]) for i, name in enumerate(IMAGE_CONDITIONS)}

    for layout in split(args.scenes, args.layouts):
        scene_layout = random_layout(rng, paper.cameras, paper.table)
        with SimulatedCell(scene_layout) as cell:
            for _ in range(layout):
                scene = scene_layout.with_blocks(*random_blocks(rng, scene_layout))
                cell.reset(scene)
                started = time.perf_counter()
                frame = cell.frame(scene.perception_camera)
                renders.append(time.perf_counter() - started)
                truth = true_state(scene, cell.block_poses())
                atoms = candidates(scene)
                for name, corrupt in IMAGE_CONDITIONS.items():
                    percept, took = perceive(scene, frame, corrupt, noise[name])
                    if corrupt is None:
                        processing.append(took)
                    tally = tallies.setdefault(name, Tally())
                    tally.moved += truth != specified_state(scene)
                    tally.add(percept, truth, atoms, scene)
        progress(tallies)

    for name, gap in CLOSE.items():
        for layout in split(args.close, max(1, args.close // 10)):
            scene_layout = close_layout(rng, paper.cameras, paper.table, gap)
            with SimulatedCell(scene_layout) as cell:
                for _ in range(layout):
                    blocks = random_blocks(rng, scene_layout, 0.0015, 3.0, 0.5, fewest=2)
                    scene = scene_layout.with_blocks(*blocks)
                    cell.reset(scene)
                    grade_frame(cell, scene, rng, tallies.setdefault(name, Tally()))
        progress(tallies)

    shapes = ShapeTally()
    for layout in split(args.shapes, max(1, args.shapes // 20)):
        scene_layout = random_layout(rng, paper.cameras, paper.table)
        for _ in range(layout):
            scene = scene_layout.with_blocks(*random_shapes(rng, scene_layout))
            # Blocks of other shapes are other bodies: each scene is a cell built for it.
            with SimulatedCell(scene) as cell:
                frame = cell.frame(scene.perception_camera)
                truth = true_state(scene, cell.block_poses())
                perceiver = CameraPerceiver(ReplayCamera(scene.perception_camera, frame), scene)
                seen, percept = perceiver.look()
                tally = tallies.setdefault(SHAPES, Tally())
                tally.moved += truth != specified_state(scene)
                tally.add(percept, truth, candidates(scene), scene)
                shapes.add(scene, seen, perceiver.refused)
        progress(tallies)

    stuck = 0
    for row, hide in ((ARM, False), (HIDING, True)):
        for layout in split(args.arm, max(1, args.arm // 20)):
            scene_layout = random_layout(rng, paper.cameras, paper.table)
            with SimulatedCell(scene_layout) as cell:
                for _ in range(layout):
                    scene = scene_layout.with_blocks(*random_blocks(rng, scene_layout))
                    cell.reset(scene)
                    stuck += not hover_arm(cell, scene, rng, hide=hide)
                    grade_frame(cell, scene, rng, tallies.setdefault(row, Tally()))
        progress(tallies)

    rtf, physics, ik = real_time_factor(paper, args.moves)
    section = report(args, tallies, renders, processing, stuck, (rtf, physics, ik), shapes)
    write_section(args.output, section, START, END)
    print(section)
    return 0


def split(total: int, parts: int) -> list[int]:
    sizes = [total // parts] * parts
    sizes[-1] += total - sum(sizes)
    return sizes


def progress(tallies: dict[str, Tally]) -> None:
    line = "; ".join(
        f"{name}: {t.scenes} scenes, {t.wrong} wrong, {t.unknown} unknown"
        for name, t in tallies.items()
    )
    print(line, flush=True)


def report(
    args: argparse.Namespace,
    tallies: dict[str, Tally],
    renders: list[float],
    processing: list[float],
    stuck: int,
    speed: tuple[float, float, float],
    shapes: ShapeTally,
) -> str:
    rtf, physics, ik = speed
    render_ms = statistics.median(renders) * 1000
    process_ms = statistics.median(processing) * 1000
    frame_ms = statistics.median(np.add(renders, processing)) * 1000
    nominal = tallies["nominal"]
    below = [
        f"{name} {t.accuracy * 100:.2f} %"
        for name, t in tallies.items()
        if name not in ("nominal", HIDING, SHAPES) and t.accuracy < 0.99
    ]
    shaped = tallies.get(SHAPES, Tally())
    false_facts = sum(t.false_empty + t.false_clear for t in tallies.values())
    wrong = sum(t.wrong for t in tallies.values())
    lines = [
        START,
        "## Perception and simulation",
        "",
        f"- Date (UTC): {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        f"- Command: `{' '.join([Path(sys.executable).name, *sys.argv])}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}",
        f"- Nominal scenes: {args.scenes} over {args.layouts} random zone layouts (3–6 zones of "
        f"10 cm), 1–6 blocks of distinct colours among {len(COLOURS)}, some stacked up to three "
        "high, each placed up to 2 cm off its zone's centre (8 mm off the block below) and turned "
        f"up to ±45°; the same frames read under each image condition; seed {args.seed}",
        f"- Close blocks: {args.close} scenes per row, layouts of 5.5 cm zones (rows of 3–5 along "
        "the camera's axis or across it, grids 2×2, 2×3, 3×2), 2–6 blocks within 1.5 mm of the "
        "zone centre and turned up to ±3°, half of them stacked",
        f"- Arm in view: {args.arm} nominal-style scenes with the cup anywhere over the zones' "
        "region, 5–30 cm above the tallest stack; and, as the worst case, "
        f"{args.arm} more with the cup put 3–20 cm above a block and towards the camera, so it "
        "hides that block as far as it can (a block hidden whole cannot be seen from one camera: "
        "it is unknown, and this row has no accuracy target); in both, 30 % of the frames taken "
        f"while the arm moves on; {stuck} hovers stopped short where the arm could not go",
        f"- Shapes and sizes: {args.shapes} scenes over random zone layouts, 2–6 blocks, each a "
        f"cube, slab, roof or disc {WIDTHS[0] * 100:.0f}–{WIDTHS[-1] * 100:.0f} cm wide (in "
        "1 cm steps), on zones or stacked up to five high on anything but a roof, within 3 mm "
        "of centre, turned up to ±45°; a cell built for each scene",
        "",
        "| condition | scenes | atoms | right | wrong | unknown (about blocks not seen) "
        "| false empty | false clear | scenes exact | blocks not seen |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, t in tallies.items():
        lines.append(
            f"| {name} | {t.scenes} | {t.atoms} | {t.accuracy * 100:.2f} % | {t.wrong} | "
            f"{t.unknown} ({t.about_unseen}) | {t.false_empty} | {t.false_clear} | "
            f"{t.exact}/{t.scenes} | "
            f"{t.unseen}/{t.blocks} |"
        )
    moved = {name: t.moved for name, t in tallies.items() if t.moved}
    lines += [
        "",
        "Shape and width read from the frame, per shape (a shape or width that is not the "
        "scene's makes the perceiver refuse the block: it is then not seen):",
        "",
        "| shape | blocks | shape told (right) | shape not told | refused | width error, median "
        "(mm) | width error, worst (mm) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for shape in HEIGHT_RATIO:
        errors = shapes.width_errors.get(shape, [])
        told = shapes.told[shape]
        total = shapes.blocks[shape]
        lines.append(
            f"| {shape} | {total} | {told} | {total - told - shapes.refused[shape]} | "
            f"{shapes.refused[shape]} | "
            f"{statistics.median(errors) * 1000 if errors else 0:+.1f} | "
            f"{max(errors, key=abs) * 1000 if errors else 0:+.1f} |"
        )
    lines += [
        "",
        "| measure | result | target |",
        "|---|---:|---:|",
        f"| ms per frame at 320×240: render RGB + depth (median) | {render_ms:.1f} | |",
        f"| ms per frame: image processing and percept (median) | {process_ms:.1f} | |",
        f"| ms per frame: render + processing (median) | {frame_ms:.1f} | ≤ 30 |",
        f"| real-time factor, IK + control + physics ({args.moves} pick-and-place moves) | "
        f"{rtf:.1f}× | ≥ 20× |",
        f"| of its wall time: physics / IK | {physics:.0%} / {ik:.0%} | |",
        "",
        "Verdicts: nominal predicates right "
        f"**{verdict(nominal.accuracy >= 0.999)}** ({nominal.accuracy * 100:.2f} % against "
        f"≥ 99.9 %), every condition ≥ 99 % **{verdict(not below)}** "
        f"({'below: ' + '; '.join(below) if below else 'all of them'}; but the arm hiding a "
        "block and the shapes, below), false empty or clear "
        f"facts **{verdict(false_facts == 0)}** ({false_facts} against 0; wrong atoms of any "
        f"kind, all conditions: {wrong}), frame time **{verdict(frame_ms <= 30)}**, real-time "
        f"factor **{verdict(rtf >= 20)}**. Shapes and sizes (no accuracy target: a block "
        "under a wider one, or between two, can be hidden whole from one camera, as the arm "
        "can hide one): wrong atoms "
        f"**{verdict(shaped.wrong == 0)}** ({shaped.wrong} against 0), right "
        f"{shaped.accuracy * 100:.2f} %, of the unknown atoms {shaped.about_unseen} of "
        f"{shaped.unknown} about blocks not seen.",
        "",
        "Method: each scene is set directly in the simulator (blocks placed on zones or on each "
        "other, then 0.2 s of physics to settle; arm parked, or moved into view with the `Robot` "
        "API), rendered once from the perception camera (MuJoCo offscreen, EGL on the CPU, "
        "shadows and multisampling off), and read by the camera perceiver through a `Camera` "
        "that replays the frame, corrupted for the image conditions (noise seeded per "
        "condition). The truth is computed in this benchmark from the simulator's block poses "
        "after the frame (see `true_state`), not by the perceiver's code; an unknown atom counts "
        "as not right. Rendering is timed around MuJoCo's RGB and depth passes; processing "
        "around everything the perceiver does with the frame up to its percept.",
    ]
    if moved:
        lines.append(
            "Scenes where the physics or the arm moved a block from where it was put (graded on "
            "where it is): " + ", ".join(f"{name} {count}" for name, count in moved.items()) + "."
        )
    if args.baseline is not None:
        lines += [
            "",
            f"The same benchmark on {args.baseline_label} ({_dated(args.baseline)}), before "
            "this perception:",
            "",
            *_condition_table(args.baseline),
        ]
    examples = [(name, e) for name, t in tallies.items() for e in t.examples]
    if examples:
        lines += ["", "Wrong atoms (first scenes per condition):", ""]
        lines += [f"- {name}: {e}" for name, e in examples]
    lines.append(END)
    return "\n".join(lines)


def _condition_table(path: Path) -> list[str]:
    """The table of conditions in an earlier output of this benchmark."""
    lines = path.read_text().split(START, 1)[-1].splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("| condition"))
    table = []
    for line in lines[first:]:
        if not line.startswith("|"):
            break
        table.append(line)
    return table


def _dated(path: Path) -> str:
    """The date line of an earlier output of this benchmark."""
    for line in path.read_text().split(START, 1)[-1].splitlines():
        if line.startswith("- Date (UTC): "):
            return line.removeprefix("- Date (UTC): ")
    return "date unknown"


def verdict(passed: bool) -> str:
    return "PASS" if passed else "FAIL"


def real_time_factor(scene: Scene, moves: int) -> tuple[float, float, float]:
    with SimulatedCell(scene) as cell:
        cell.timing.physics = cell.timing.ik = 0.0
        zones = [scene.zone("A"), scene.zone("D")]
        started_sim, started = cell.time, time.perf_counter()
        for i in range(moves):
            block = "red_block"
            target = zones[i % 2]
            top = cell.block_poses()[block][0] + [0, 0, 0.0225]
            cell.move_ee(top + [0, 0, 0.12], 0.3)
            cell.move_ee(top + [0, 0, 0.002], 0.08)
            cell.set_suction(True)
            cell.move_ee(top + [0, 0, 0.12], 0.15)
            offset = cell.block_poses()[block][0] - cell.ee_pose().position
            goal = np.array([target.x, target.y, scene.table.height + 0.0245]) - offset
            cell.move_ee(goal + [0, 0, 0.12], 0.3)
            cell.move_ee(goal, 0.08)
            cell.set_suction(False)
            cell.advance(0.2)
            cell.move_ee(goal + [0, 0, 0.12], 0.2)
        wall = time.perf_counter() - started
        simulated = cell.time - started_sim
        return simulated / wall, cell.timing.physics / wall, cell.timing.ik / wall


if __name__ == "__main__":
    sys.exit(main())
