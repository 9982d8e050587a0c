"""Camera perception knows what it did not see: real MuJoCo frames, and the symbolic step alone.

Every test with a frame checks the same invariant first: an atom the percept decides agrees
with the simulator's truth (unknown is allowed, wrong is not).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import cv2
import numpy as np
import pytest

from demoplan.perception import (
    CameraPerceiver,
    Frame,
    Observation,
    Percept,
    PosePerceiver,
    scene_objects,
    to_percept,
)
from demoplan.perception.space import FrameSpace, NothingSeen
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, Zone
from demoplan.world import cell_vocabulary
from demoplan.world.model import Atom

pytestmark = pytest.mark.slow


class FixedCamera:
    """A camera that always gives the same frame."""

    def __init__(self, frame: Frame) -> None:
        self.name = "fixed"
        self.frame = frame

    def read(self) -> Frame:
        return self.frame


def perceive(scene: Scene, frame: Frame) -> Percept:
    return CameraPerceiver(FixedCamera(frame), scene).percept()


def wrong_atoms(percept: Percept, truth: frozenset[Atom], scene: Scene) -> list[str]:
    """The atoms the percept decides against the truth."""
    atoms = cell_vocabulary().atoms_over(scene_objects(scene))
    return [
        str(a) for a in atoms if percept.holds(a) is not None and percept.holds(a) != (a in truth)
    ]


def facts(percept: Percept) -> set[str]:
    return {str(a) for a in percept.state}


def unknown(percept: Percept) -> set[str]:
    return {str(a) for a in percept.unknown}


def brighter(frame: Frame, factor: float) -> Frame:
    return replace(frame, rgb=np.clip(np.round(frame.rgb * factor), 0, 255).astype(np.uint8))


def hue_turned(frame: Frame, degrees: float) -> Frame:
    hsv = cv2.cvtColor(frame.rgb.astype(np.float32) / 255, cv2.COLOR_RGB2HSV)
    hsv[..., 0] = (hsv[..., 0] + degrees) % 360
    rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB) * 255
    return replace(frame, rgb=np.clip(np.round(rgb), 0, 255).astype(np.uint8))


# -- the nominal cell ---------------------------------------------------------------------------


def test_nominal_camera_percept_is_complete_and_equals_the_truth(
    cell: SimulatedCell, scene: Scene
) -> None:
    stacked = scene.with_blocks(
        Block("green", zone="A", offset=(0.015, -0.01), yaw=30),
        Block("red", on="green_block", yaw=-20),
        Block("yellow", on="red_block"),
        Block("orange", zone="D", yaw=45),
        Block("blue", zone="M", offset=(-0.02, 0.02)),
    )
    cell.reset(stacked)
    percept = cell.camera_perceiver().percept()
    assert percept.complete and not percept.unseen
    assert percept.state == PosePerceiver(cell).percept().state


# -- the arm in view ----------------------------------------------------------------------------


@pytest.fixture
def arm_over_blue(cell: SimulatedCell, scene: Scene) -> Iterator[SimulatedCell]:
    """The paper's cell with the hand hovering between the camera and the blue block on M."""
    cell.reset(scene)
    blue = cell.block_poses()["blue_block"][0]
    cell.move_ee(blue + [0.08, 0.0, 0.0225 + 0.06], 0.4)
    yield cell
    cell.park()


def test_a_block_the_arm_hides_is_unknown_and_so_is_its_zone(
    arm_over_blue: SimulatedCell, scene: Scene
) -> None:
    cell = arm_over_blue
    percept = cell.camera_perceiver().percept()
    assert percept.unseen == {"blue_block"}
    # M is neither empty nor known to be occupied: the blue block may or may not be there.
    assert percept.holds(Atom("empty", ("M",))) is None
    assert {"(at blue_block M)", "(held blue_block)", "(clear blue_block)"} <= unknown(percept)
    # What the camera does see is still decided: red on D, A seen empty, blue not on A.
    assert {"(at red_block D)", "(clear red_block)", "(empty A)", "(blue blue_block)"} <= facts(
        percept
    )
    assert percept.holds(Atom("at", ("blue_block", "A"))) is False
    assert wrong_atoms(percept, PosePerceiver(cell).percept().state, scene) == []


# -- image conditions ---------------------------------------------------------------------------

#: Orange on D; yellow under a stack on A, so that only a sliver of it shows: the bright orange
#: top face read as yellow used to win over the real yellow block.
ORANGE_AND_HIDDEN_YELLOW = (
    Block("yellow", zone="A", offset=(0.012, -0.016)),
    Block("blue", on="yellow_block", offset=(0.005, 0.0), yaw=7),
    Block("green", on="blue_block", offset=(0.007, 0.005), yaw=44),
    Block("orange", zone="D", offset=(0.012, 0.004), yaw=-2),
)


@pytest.mark.parametrize(
    "condition",
    [lambda f: brighter(f, 1.4), lambda f: hue_turned(f, 10)],
    ids=["brightness x1.4", "hue +10"],
)
def test_a_bright_orange_block_is_no_yellow_phantom(
    cell: SimulatedCell, scene: Scene, condition: object
) -> None:
    layout = scene.with_blocks(*ORANGE_AND_HIDDEN_YELLOW)
    cell.reset(layout)
    frame = condition(cell.frame(layout.perception_camera))  # type: ignore[operator]
    percept = perceive(layout, frame)
    truth = PosePerceiver(cell).percept().state
    assert wrong_atoms(percept, truth, layout) == []
    assert "(at orange_block D)" in facts(percept)
    assert percept.holds(Atom("at", ("yellow_block", "D"))) is False
    # With no yellow block in the scene, nothing is reported at all for the yellow pixels.
    alone = scene.with_blocks(Block("orange", zone="D"))
    cell.reset(alone)
    alone_percept = perceive(alone, condition(cell.frame(alone.perception_camera)))  # type: ignore[operator]
    assert alone_percept.state == PosePerceiver(cell).percept().state
    assert {a.args[0] for a in alone_percept.state} <= {"orange_block", "A", "D", "M"}


def test_a_block_of_a_colour_the_scene_lacks_is_no_block_of_the_scene(
    cell: SimulatedCell, scene: Scene
) -> None:
    shown = scene.with_blocks(Block("red", zone="D"), Block("yellow", zone="A"))
    cell.reset(shown)
    # The scene the perceiver is told about has the red block only.
    told = scene.with_blocks(Block("red", zone="D"))
    percept = perceive(told, cell.frame(told.perception_camera))
    assert {a for atom in percept.state | percept.unknown for a in atom.args} <= {
        "red_block",
        "A",
        "D",
        "M",
    }
    assert percept.complete and "(at red_block D)" in facts(percept)


@pytest.mark.parametrize(
    "blank",
    [
        lambda f: replace(f, rgb=np.zeros_like(f.rgb), depth=np.zeros_like(f.depth)),
        lambda f: replace(f, rgb=np.zeros_like(f.rgb)),  # the colour stream dead, depth alive
        lambda f: replace(f, rgb=np.full_like(f.rgb, 255), depth=np.full_like(f.depth, np.inf)),
    ],
    ids=["black, no depth", "black, depth", "white, nothing hit"],
)
def test_a_blank_frame_tells_nothing_but_what_each_block_is(
    cell: SimulatedCell, scene: Scene, blank: object
) -> None:
    cell.reset(scene)
    percept = perceive(scene, blank(cell.frame(scene.perception_camera)))  # type: ignore[operator]
    assert percept.unseen == {"red_block", "blue_block"}
    assert facts(percept) == {
        "(red red_block)",
        "(blue blue_block)",
        "(cube-shaped red_block)",
        "(cube-shaped blue_block)",
    }
    decided = {
        a
        for a in cell_vocabulary().atoms_over(scene_objects(scene))
        if percept.holds(a) is not None
    }
    # Only what holds whatever the frame: what each block is (its colour, its shape, which
    # blocks it is smaller than), and no block on itself.
    colours = {"red", "blue", "green", "yellow", "orange", "purple"}
    shapes = {f"{s}-shaped" for s in ("cube", "slab", "roof", "disc")}
    static = {a for a in decided if a.predicate in colours | shapes | {"smaller"}}
    assert decided - static == {Atom("on", (b, b)) for b in ("red_block", "blue_block")}


# -- blocks close together ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def row() -> Iterator[SimulatedCell]:
    """Four 5.5 cm zones touching, in a row along the camera's axis (A farthest): neighbouring
    blocks stand 1 cm apart."""
    from demoplan.scene import load_scene

    paper = load_scene()
    zones = tuple(Zone(n, round(0.45 + 0.0551 * i, 4), -0.35, 0.055) for i, n in enumerate("ABCD"))
    with SimulatedCell(Scene(zones=zones, table=paper.table, cameras=paper.cameras)) as cell:
        yield cell


def test_stacks_one_centimetre_apart_in_a_row_give_no_false_fact(row: SimulatedCell) -> None:
    layout = row.scene.with_blocks(
        Block("red", zone="C"),
        Block("green", on="red_block"),
        Block("blue", zone="D"),
        Block("yellow", on="blue_block"),
    )
    row.reset(layout)
    percept = row.camera_perceiver().percept()
    truth = PosePerceiver(row).percept().state
    assert wrong_atoms(percept, truth, layout) == []
    # The red block is behind the stack in front and under the green one: not seen, but the
    # green block rests on it, and nothing else could be under the green block.
    assert percept.unseen == {"red_block"}
    assert {"(on green_block red_block)", "(on yellow_block blue_block)"} <= facts(percept)
    assert percept.holds(Atom("clear", ("red_block",))) is False
    assert percept.holds(Atom("held", ("red_block",))) is False
    # Where exactly it stands (C, or over the line into B) the frame does not show: unknown,
    # and so is whether B is empty; A, far behind, is seen empty.
    assert percept.holds(Atom("empty", ("B",))) is None
    assert percept.holds(Atom("empty", ("A",))) is True
    assert percept.holds(Atom("at", ("blue_block", "D"))) is True


# -- the symbolic step, without a frame -----------------------------------------------------------


def test_without_a_frame_a_missing_block_leaves_every_zone_it_could_be_on_unknown(
    scene: Scene,
) -> None:
    two = scene.with_blocks(Block("red", zone="D"), Block("blue", zone="M"))
    red = Observation("red_block", "red", 0.62, -0.15, 0.045, bottom=0.0)
    percept = to_percept([red], two, NothingSeen())
    assert percept.unseen == {"blue_block"}
    assert "(at red_block D)" in facts(percept)
    # A and M look free, but nothing says the blue block is not there.
    assert {"(empty A)", "(empty M)", "(at blue_block A)", "(at blue_block M)"} <= unknown(percept)
    # D holds the red block, so it is not empty whatever the blue one does.
    assert percept.holds(Atom("empty", ("D",))) is False
    # The red block could carry the blue one: not known to be clear.
    assert percept.holds(Atom("clear", ("red_block",))) is None
    # With both seen, every atom is decided.
    blue = Observation("blue_block", "blue", 0.47, -0.35, 0.045, bottom=0.0)
    assert to_percept([red, blue], two).complete


def test_a_block_resting_above_the_table_on_an_unseen_block_is_on_it(scene: Scene) -> None:
    stack = scene.with_blocks(Block("blue", zone="A"), Block("red", on="blue_block"))
    # Only the red block is seen, at the second level, with free space right over it.
    red = Observation("red_block", "red", 0.62, -0.55, 0.09, bottom=0.05, ceiling=0.1)
    percept = to_percept([red], stack, NothingSeen())
    assert percept.unseen == {"blue_block"}
    assert {"(on red_block blue_block)", "(clear red_block)"} <= facts(percept)
    assert percept.holds(Atom("held", ("blue_block",))) is False
    assert percept.holds(Atom("clear", ("blue_block",))) is False
    # Blue's centre is within reach of red's, all inside zone A (10 cm).
    assert "(at blue_block A)" in facts(percept)
    # Without the free space over it the red block could be in the cup: nothing is deduced.
    lifted = replace(red, ceiling=None)
    doubtful = to_percept([lifted], stack, NothingSeen())
    assert doubtful.holds(Atom("on", ("red_block", "blue_block"))) is None
    assert doubtful.holds(Atom("held", ("red_block",))) is None


def test_free_space_of_a_frame_rules_out_blocks_where_rays_passed(
    cell: SimulatedCell, scene: Scene
) -> None:
    cell.reset(scene.with_blocks(Block("red", zone="D")))
    space = FrameSpace(cell.frame(scene.perception_camera))
    table = scene.table.height
    zone = scene.zone("A")
    # Over empty zone A, 2 cm above the table: free. Inside the red block on D: not free.
    red = cell.block_poses()["red_block"][0]
    assert space.free(np.array([[zone.x, zone.y, table + 0.02]]))[0]
    assert not space.free(np.array([red]))[0]
    # Below the table top nothing is free: no ray went there.
    assert not space.free(np.array([[zone.x, zone.y, table - 0.01]]))[0]
