"""Blocks of several shapes and sizes: scene files, the cell's bodies, what the camera reads of
them, and how the learner and the diagnosis treat shapes."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from demoplan.demonstration.recording import Recording
from demoplan.diagnosis import diagnose
from demoplan.errors import InputError, LearningError, ModelError
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.induction import Demonstration, Policy
from demoplan.induction.action import TaughtAction
from demoplan.perception import Observation, to_percept
from demoplan.perception.perceivers import CameraPerceiver, PosePerceiver
from demoplan.planning import Planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, load_scene
from demoplan.scene.load import parse_scene
from demoplan.scene.model import SceneError, Shape
from demoplan.scene.state import scene_objects, scene_state
from demoplan.workbench import Workbench
from demoplan.world import cell_vocabulary
from demoplan.world.model import Atom, neg, state
from demoplan.world.task import Operator

#: A cell with a stack of three shapes (a slab, a cube on it, a roof on the cube; the roof is
#: wider than the cube and hides its top), two discs (a small one on a big one) and a roof
#: turned 30° on its own zone.
MIXED = """
[[zones]]
name = "A"
x = 0.62
y = -0.55
[[zones]]
name = "D"
x = 0.62
y = -0.15
[[zones]]
name = "M"
x = 0.47
y = -0.35
[[blocks]]
colour = "red"
zone = "D"
shape = "slab"
size = 0.075
[[blocks]]
colour = "blue"
on = "red_slab"
[[blocks]]
colour = "green"
on = "blue_block"
shape = "roof"
size = 0.055
[[blocks]]
colour = "yellow"
zone = "A"
shape = "disc"
size = 0.065
[[blocks]]
colour = "orange"
on = "yellow_disc"
shape = "disc"
size = 0.045
[[blocks]]
colour = "purple"
zone = "M"
shape = "roof"
size = 0.055
yaw = 30
[[cameras]]
name = "overhead"
pos = [1.20, -0.35, 1.60]
target = [0.60, -0.35, 0.75]
fovy = 45
"""
#: Height over width per shape, as written here (not read from the code under test).
RATIO = {"cube": 1.0, "slab": 0.3, "roof": 0.5, "disc": 0.35}


@pytest.fixture(scope="module")
def mixed() -> Scene:
    return parse_scene(MIXED)


@pytest.fixture(scope="module")
def mixed_cell(mixed: Scene) -> Iterator[SimulatedCell]:
    with SimulatedCell(mixed) as cell:
        yield cell


def edited(old: str, new: str) -> str:
    assert old in MIXED
    return MIXED.replace(old, new)


# -- scene files ----------------------------------------------------------------------------------


def test_a_scene_file_gives_each_block_its_shape_size_and_name(mixed: Scene) -> None:
    assert [(b.name, b.shape, b.size) for b in mixed.blocks] == [
        ("red_slab", Shape.SLAB, 0.075),
        ("blue_block", Shape.CUBE, 0.045),
        ("green_roof", Shape.ROOF, 0.055),
        ("yellow_disc", Shape.DISC, 0.065),
        ("orange_disc", Shape.DISC, 0.045),
        ("purple_roof", Shape.ROOF, 0.055),
    ]
    assert scene_objects(mixed)["yellow_disc"] == "disc"
    assert scene_objects(mixed)["blue_block"] == "block"


@pytest.mark.parametrize(
    ("old", "new", "at", "said"),
    [
        ('shape = "slab"', 'shape = "dome"', 'shape = "dome"', "block shape must be one of"),
        (
            'colour = "purple"\nzone = "M"',
            'colour = "purple"\non = "green_roof"',
            'on = "green_roof"',
            "purple_roof cannot stand on green_roof: nothing stays on a roof's ridge",
        ),
        ("size = 0.065", "size = 0.05", "size = 0.05", "the same or 1 cm apart"),
        ('"disc"\nsize = 0.045', '"slab"\nsize = 0.035', "size = 0.035", "10 mm high"),
    ],
)
def test_a_shape_the_cell_cannot_hold_is_refused_on_its_line(
    old: str, new: str, at: str, said: str
) -> None:
    text = edited(old, new)
    line = text.splitlines().index(at) + 1
    with pytest.raises(InputError) as caught:
        parse_scene(text, "cell.toml")
    assert caught.value.line == line and said in str(caught.value)
    assert str(caught.value).startswith(f"cell.toml:{line}:")


def test_a_stack_higher_than_five_is_refused() -> None:
    blocks = [Block("red", "A", size=0.07, shape=Shape.SLAB)]
    for colour, size in (("blue", 0.06), ("green", 0.05), ("yellow", 0.04), ("orange", 0.04)):
        blocks.append(Block(colour, on=blocks[-1].name, size=size, shape=Shape.DISC))
    paper = load_scene()
    five = replace(paper, blocks=tuple(blocks))
    assert five.level_of(five.blocks[-1]) == 5
    with pytest.raises(SceneError, match="at most 5 high"):
        replace(paper, blocks=(*blocks, Block("purple", on="orange_disc", size=0.04)))


# -- the cell -------------------------------------------------------------------------------------


def test_each_shape_rests_at_its_height_on_what_it_stands_on(
    mixed: Scene, mixed_cell: SimulatedCell
) -> None:
    mixed_cell.reset(mixed)
    mixed_cell.advance(1.0)
    poses = mixed_cell.block_poses()
    table = mixed.table.height
    for block in mixed.blocks:
        below, base = block, 0.0
        while below.on is not None:
            below = mixed.block(below.on)
            base += below.size * RATIO[below.shape.value]
        centre = base + block.size * RATIO[block.shape.value] / 2
        assert poses[block.name][0][2] - table == pytest.approx(centre, abs=0.0015), block.name


def test_a_cell_built_for_cubes_does_not_take_discs(mixed: Scene) -> None:
    paper = load_scene()
    with SimulatedCell(paper) as cell:
        assert cell.fits(paper)
        disc = replace(paper, blocks=(Block("red", "D", size=0.045, shape=Shape.DISC),))
        assert not cell.fits(disc)
        with pytest.raises(ModelError, match="block shapes"):
            cell.reset(disc)


# -- perception -----------------------------------------------------------------------------------


def test_the_camera_reads_a_stack_of_mixed_heights_completely(
    mixed: Scene, mixed_cell: SimulatedCell
) -> None:
    """The roof hides the cube's top: the cube's height and the slab's top under it place it."""
    mixed_cell.reset(mixed)
    observations, percept = mixed_cell.camera_perceiver().look()
    assert percept.unknown == frozenset() and percept.unseen == frozenset()
    assert percept.state == scene_state(mixed)
    assert Atom("on", ("green_roof", "blue_block")) in percept.state
    assert Atom("smaller", ("orange_disc", "yellow_disc")) in percept.state
    shapes = {o.name: o.shape for o in observations}
    # Shapes the frame shows: every roof's ridge, the small disc and the slab's face around the
    # cube; the big disc's face is half hidden behind the small one, the cube's under the roof.
    assert shapes["green_roof"] is shapes["purple_roof"] is Shape.ROOF
    assert shapes["orange_disc"] is Shape.DISC and shapes["red_slab"] is Shape.SLAB
    assert shapes["blue_block"] is None and shapes["yellow_disc"] is None
    widths = {o.name: o.width for o in observations if o.width is not None}
    for name, width in widths.items():
        assert width == pytest.approx(mixed.block(name).size, abs=0.005), name


def test_the_pose_perceiver_reads_the_same_state(mixed: Scene, mixed_cell: SimulatedCell) -> None:
    mixed_cell.reset(mixed)
    percept = PosePerceiver(mixed_cell).percept()
    assert percept.unknown == frozenset() and percept.state == scene_state(mixed)


def test_a_block_of_another_shape_than_the_scene_says_is_not_seen(
    mixed: Scene, mixed_cell: SimulatedCell
) -> None:
    """The cell holds a purple roof; a scene that says the purple block is a cube gets nothing
    about it from the frame."""
    mixed_cell.reset(mixed)
    cube = replace(mixed.block("purple_roof"), shape=Shape.CUBE, yaw=0.0)
    wrong = mixed.with_blocks(*(b for b in mixed.blocks if b.colour != "purple"), cube)
    perceiver = CameraPerceiver(mixed_cell.camera(mixed.perception_camera), wrong)
    percept = perceiver.percept()
    assert perceiver.refused == {"purple_block": "the camera sees a roof, the scene says a cube"}
    assert "purple_block" in percept.unseen
    # Something the scene does not know stands on M: it is not empty (a cube of that width is
    # not there either: the space above the roof's ridge is free).
    assert "M" in percept.strangers
    assert percept.holds(Atom("empty", ("M",))) is False


def test_an_observation_keeps_its_shape_through_a_recording(tmp_path: Path) -> None:
    seen = Observation("red_disc", "red", 0.6, -0.2, 0.02, 0.05, 0.0, shape=Shape.DISC, width=0.05)
    blank = Observation("blue_block", "blue", 0.6, -0.5, 0.045, 0.045, 0.0)
    recording = Recording(
        t=np.array([0.0, 0.02]), ee_position=np.zeros((2, 3)), ee_rotation=np.zeros((2, 3, 3)),
        joints=np.zeros((2, 7)), suction=np.zeros(2, bool), before=frozenset(),
        after=frozenset(), before_blocks=(seen, blank), after_blocks=(), zones=(),
    )  # fmt: skip
    loaded = Recording.load(recording.save(tmp_path / "demo.npz"))
    assert loaded.before_blocks == (seen, blank)
    assert loaded.before_blocks[0].shape is Shape.DISC


# -- learning and diagnosis -----------------------------------------------------------------------


def demonstration(block: Block, target: Block) -> Demonstration:
    zone = "D"
    before = replace(target, zone="A"), replace(block, zone=zone)
    scene = replace(load_scene(), blocks=before)
    after = replace(scene, blocks=(before[0], replace(block, zone=None, on=target.name)))
    return Demonstration(
        "stack",
        (("obj", block.name), ("from", zone), ("to", target.name)),
        scene_objects(scene),
        scene_state(scene),
        scene_state(after),
        manipulated="obj",
    )


def taught(*demos: Demonstration) -> TaughtAction:
    """Stacking as the tasks' person teaches it: conservatively, every role generalised."""
    return TaughtAction(
        "stack", demos, Policy.CONSERVATIVE, generalised=frozenset({"obj", "from", "to"})
    )


CUBE = Block("red", size=0.045)
SLAB = Block("yellow", size=0.075, shape=Shape.SLAB)
ROOF = Block("blue", size=0.055, shape=Shape.ROOF)


def test_two_kinds_of_block_make_a_role_any_block_and_drop_its_shape() -> None:
    vocabulary = cell_vocabulary()
    first = taught(demonstration(CUBE, SLAB))
    assert first.operator(vocabulary).param_types() == {
        "?obj": "block",
        "?from": "zone",
        "?to": "slab",
    }
    both = first.with_demonstration(demonstration(ROOF, CUBE), vocabulary)
    op = both.operator(vocabulary)
    assert op.param_types() == {"?obj": "block", "?from": "zone", "?to": "block"}
    shaped = {
        lit.atom.predicate for lit in op.preconditions if lit.atom.args in (("?obj",), ("?to",))
    }
    assert not {p for p in shaped if p.endswith("-shaped")}


def test_a_demonstration_with_a_zone_where_a_block_was_is_its_own_action() -> None:
    vocabulary = cell_vocabulary()
    first = taught(demonstration(CUBE, SLAB))
    demo = demonstration(ROOF, CUBE)
    zone_target = replace(demo, roles=(("obj", ROOF.name), ("from", "D"), ("to", "A")))
    with pytest.raises(LearningError, match="teach it as an action of its own"):
        first.with_demonstration(zone_target, vocabulary)


def test_the_diagnosis_blames_the_roof_a_block_slid_off() -> None:
    """The slab was put on the roof and slid off onto zone M beside it: the slab's predicted
    changes (it left zone D) happened, the roof's (something on it) did not. Both "the block
    ?obj is not a slab" and "the block ?to is not a roof" held in every demonstration; the
    roof is the likelier."""
    vocabulary = cell_vocabulary()
    action = taught(demonstration(CUBE, SLAB), demonstration(ROOF, CUBE))
    op: Operator = action.operator(vocabulary)
    slab, roof, cube = "yellow_slab", "blue_roof", "red_block"
    attributes = {a for a in scene_state(replace(load_scene(), blocks=(
        replace(SLAB, zone="D"), replace(ROOF, zone="M"), replace(CUBE, zone="A"))))
        if a.predicate not in ("at", "empty", "clear")}  # fmt: skip
    places = state(("at", slab, "D"), ("at", roof, "M"), ("at", cube, "A"))
    clear = state(("clear", slab), ("clear", roof), ("clear", cube))
    pre = frozenset(attributes) | places | clear
    predicted = (pre - {Atom("at", (slab, "D")), Atom("clear", (roof,))}) | state(
        ("on", slab, roof), ("empty", "D")
    )
    observed = (pre - {Atom("at", (slab, "D"))}) | state(("at", slab, "M"), ("empty", "D"))
    objects = {slab: "slab", roof: "roof", cube: "block", "A": "zone", "D": "zone", "M": "zone"}
    result = diagnose(
        op, [slab, "D", roof], pre, predicted, observed, action.demonstrations, vocabulary, objects
    )
    said = [getattr(s.edit, "literal", None) for s in result.suggestions]
    # The roof's shape first; its colour (blue) explains it as well, but a colour never made a
    # block slide off; the slab's own shape comes after both.
    assert said[0] == neg("roof-shaped", "?to")
    assert said.index(neg("blue", "?to")) < said.index(neg("slab-shaped", "?obj"))


def test_a_block_seen_low_that_no_block_holds_higher_is_not_said_to_rest_on_the_table() -> None:
    """Its top seen 5 cm up and its lowest point 3.2 cm: on the table with its top 5 mm off,
    or held up to a block higher, where no block is under it. Held is not ruled out, so
    neither is it said to be on zone A."""
    paper = load_scene()
    scene = paper.with_blocks(Block("red", "A"), Block("blue", "D"))
    a, d = scene.zone("A"), scene.zone("D")
    red = Observation("red_block", "red", a.x, a.y, 0.05, bottom=0.032)
    blue = Observation("blue_block", "blue", d.x, d.y, 0.045, bottom=0.0)
    percept = to_percept([red, blue], scene)
    assert percept.holds(Atom("at", ("red_block", "A"))) is None
    assert percept.holds(Atom("empty", ("A",))) is not True
    assert percept.holds(Atom("at", ("blue_block", "D"))) is True


def test_what_rests_on_a_roof_is_not_ruled_out(tmp_path: Path) -> None:
    """Nothing stays on a roof in a scene the cell sets out, but a wide slab set down on one
    can rest on its ridge: the roof is then not said to be clear."""
    paper = load_scene()
    scene = paper.with_blocks(
        Block("purple", "M", size=0.07, shape=Shape.ROOF),
        Block("red", "D", size=0.08, shape=Shape.SLAB),
    )
    with SimulatedCell(scene) as cell:
        m = scene.zone("M")
        cell.put_block("red_slab", m.x, m.y)
        cell.advance(1.0)
        slab = cell.block_poses()["red_slab"][0]
        assert slab[2] - scene.table.height > 0.035  # the simulator has it up on the roof
        percept = cell.camera_perceiver().percept()
    assert percept.holds(Atom("clear", ("purple_roof",))) is not True
    assert percept.holds(Atom("empty", ("D",))) is True


def test_a_block_taken_out_and_put_back_keeps_its_shape(planner: Planner) -> None:
    paper = load_scene()
    scene = paper.with_blocks(
        Block("red", "D", size=0.075, shape=Shape.SLAB), Block("blue", "A", shape=Shape.DISC)
    )
    bench = Workbench(SymbolicWorld(scene), planner)
    bench.arrange({"red_slab": "D"})
    bench.arrange({"red_slab": "D", "blue_disc": "A"})
    assert bench.scene.block("blue_disc").shape is Shape.DISC
    assert bench.scene.block("red_slab").size == 0.075
