"""The simulated work cell: motion, suction, perception from poses and from the camera,
demonstrations from teleoperated motion, scene files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from demoplan.cli import main
from demoplan.demonstration import Recording, SegmentationError, demonstrate_move, segment
from demoplan.demonstration.recording import Recorder, recording_from
from demoplan.errors import InputError
from demoplan.induction import Policy, learn_operator
from demoplan.perception import PosePerceiver
from demoplan.robots import UnreachableTarget
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, parse_scene
from demoplan.world import cell_vocabulary
from demoplan.world.language import operator_sentences

pytestmark = pytest.mark.slow


def pick_and_place(
    cell: SimulatedCell, block: str, x: float, y: float, support: float = 0.0
) -> None:
    size = 0.045
    top = cell.block_poses()[block][0] + [0, 0, size / 2]
    cell.move_ee(top + [0, 0, 0.12], 0.3)
    cell.move_ee(top + [0, 0, 0.002], 0.08)
    assert cell.set_suction(True) == block
    cell.advance(0.1)
    cell.move_ee(top + [0, 0, 0.12], 0.15)
    offset = cell.block_poses()[block][0] - cell.ee_pose().position
    goal = np.array([x, y, cell.scene.table.height + support + size / 2 + 0.002]) - offset
    cell.move_ee(goal + [0, 0, 0.12], 0.3)
    cell.move_ee(goal, 0.08)
    cell.set_suction(False)
    cell.advance(0.3)
    cell.park()


def test_pick_and_place_d_to_a_lands_on_the_zone_centre(cell: SimulatedCell, scene: Scene) -> None:
    cell.reset(scene)
    zone = scene.zone("A")
    pick_and_place(cell, "red_block", zone.x, zone.y)
    position = cell.block_poses()["red_block"][0]
    assert np.hypot(position[0] - zone.x, position[1] - zone.y) < 0.005
    for perceiver in (PosePerceiver(cell), cell.camera_perceiver()):
        s = perceiver.percept().state
        assert {str(a) for a in s} >= {"(at red_block A)", "(empty D)", "(at blue_block M)"}
        assert "(at red_block D)" not in {str(a) for a in s}


def test_stacking_for_real_is_seen_as_on(cell: SimulatedCell, scene: Scene) -> None:
    cell.reset(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    zone = scene.zone("A")
    pick_and_place(cell, "red_block", zone.x, zone.y, support=0.045)
    camera = cell.camera_perceiver().percept().state
    assert {str(a) for a in camera} >= {
        "(on red_block blue_block)",
        "(at blue_block A)",
        "(clear red_block)",
    }
    assert "(clear blue_block)" not in {str(a) for a in camera}
    assert camera == PosePerceiver(cell).percept().state


SCENES = [
    (Block("red", zone="D"), Block("blue", zone="M")),
    (Block("blue", zone="A"), Block("red", on="blue_block")),
    (
        Block("green", zone="A"),
        Block("red", on="green_block"),
        Block("yellow", on="red_block"),
        Block("purple", zone="M"),
        Block("orange", zone="D"),
        Block("blue", on="orange_block"),
    ),
    (Block("yellow", zone="M"),),
    (),
]


@pytest.mark.parametrize("blocks", SCENES, ids=["paper", "stack2", "six-blocks", "one", "empty"])
def test_camera_perception_equals_pose_perception(
    cell: SimulatedCell, scene: Scene, blocks: tuple[Block, ...]
) -> None:
    cell.reset(scene.with_blocks(*blocks))
    cell.park()
    percept = cell.camera_perceiver().percept()
    # Every block in view and accounted for: nothing is left unknown.
    assert percept.complete and not percept.unseen
    assert percept.state == PosePerceiver(cell).percept().state


def test_a_lifted_block_is_held_not_on_a_zone(cell: SimulatedCell, scene: Scene) -> None:
    cell.reset(scene)
    top = cell.block_poses()["red_block"][0] + [0, 0, 0.0225]
    cell.move_ee(top + [0, 0, 0.1], 0.3)
    cell.move_ee(top + [0, 0, 0.002], 0.08)
    cell.set_suction(True)
    cell.move_ee(top + [0, 0, 0.15], 0.15)
    for perceiver in (PosePerceiver(cell), cell.camera_perceiver()):
        atoms = {str(a) for a in perceiver.percept().state}
        assert "(held red_block)" in atoms and "(empty D)" in atoms
        assert not any(a.startswith("(at red_block") for a in atoms)
    cell.set_suction(False)


def test_unreachable_targets_are_refused(cell: SimulatedCell, scene: Scene) -> None:
    cell.reset(scene)
    with pytest.raises(UnreachableTarget, match="outside the workspace: z=0.600"):
        cell.move_ee(np.array([0.6, -0.4, 0.6]), 0.3)
    with pytest.raises(UnreachableTarget, match="x=1.500"):
        cell.set_ee_target(np.array([1.5, -0.4, 0.9]))


def test_a_scripted_demonstration_segments_to_the_right_object_and_zones(
    cell: SimulatedCell, scene: Scene, tmp_path: Path
) -> None:
    cell.reset(scene)
    recording = demonstrate_move(cell, cell.camera_perceiver(), scene, "red_block", "A", seed=3)
    assert recording.rate >= 30
    assert recording.suction.any() and not recording.suction[0] and not recording.suction[-1]
    demo = segment(recording)
    assert demo.roles == (("obj", "red_block"), ("from", "D"), ("to", "A"))
    assert "(at red_block A)" in {str(a) for a in demo.post}
    # The recording is a file that loads back to the same demonstration.
    path = recording.save(tmp_path / "demo.npz")
    loaded = Recording.load(path)
    assert np.array_equal(loaded.ee_position, recording.ee_position)
    assert segment(loaded) == demo
    # ...and it teaches the paper's scenario-1 model.
    learned = learn_operator([demo], cell_vocabulary(), policy=Policy.CHANGED, lift=())
    pre, eff = operator_sentences(learned.operator, cell_vocabulary(), learned.constants)
    assert pre == ["the red block is on zone D"]
    assert eff == ["the red block is on zone A", "the red block is not on zone D"]


def test_a_recording_without_a_grasp_does_not_segment(cell: SimulatedCell, scene: Scene) -> None:
    cell.reset(scene)
    recorder = Recorder()
    cell.add_listener(recorder)
    cell.advance(0.5)
    cell.remove_listener(recorder)
    perceived = PosePerceiver(cell)
    recording = recording_from(
        recorder,
        perceived.percept().state,
        perceived.percept().state,
        perceived.observations(),
        perceived.observations(),
        scene.zones,
    )
    assert len(recording.t) == 25
    with pytest.raises(SegmentationError, match="never switched on"):
        segment(recording)


def test_malformed_recording_files_are_clear_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(InputError, match="bad.npz: not a demonstration recording"):
        Recording.load(bad)
    np.savez(tmp_path / "partial.npz", t=np.zeros(3))
    with pytest.raises(InputError, match="missing ee_position"):
        Recording.load(tmp_path / "partial.npz")


GOOD = (Path(__file__).parents[1] / "src/demoplan/scene/data/paper.toml").read_text()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ('colour = "blue"', 'colour = "pink"'),
            "unknown colour 'pink'; known: blue, green, orange",
        ),
        (("x = 0.47\ny = -0.35", "x = 0.62\ny = -0.20"), "zones D and M overlap"),
        (
            ("x = 0.62\ny = -0.55", "x = 0.85\ny = -0.55"),
            "zone A at (0.85, -0.55) is out of the arm's reach",
        ),
        (('zone = "M"', 'zone = "Q"'), "blue_block is on zone 'Q'; zones: A, D, M"),
        (("height = 0.75", "height = 0.75\ncolor = 3"), "unknown key 'color' in [table]"),
        (("fovy = 45", "fovy = [45"), "not valid TOML"),
        (("fovy = 45", "fovy = 200"), "camera overhead: fovy 200.0° is outside 1–150°"),
        (("wrist = true", 'wrist = "no"'), "camera wrist must be true or false"),
    ],
)
def test_bad_scene_files_name_the_line(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    text = GOOD.replace(*change, 1)
    assert text != GOOD
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        parse_scene(text, path)
    assert message in str(error.value)
    assert error.value.line is not None
    lines = text.splitlines()
    culprit = next(i for i, t in enumerate(lines, 1) if change[1].splitlines()[-1] in t)
    if message == "not valid TOML":
        assert error.value.line >= culprit  # the TOML parser reports where it gave up
    else:
        named = lines[error.value.line - 1]
        assert error.value.line == culprit or "name" in named, (error.value.line, named)


def test_cell_command_renders_and_reports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "frame.png"
    assert main(["cell", "--render", str(out), "--camera", "overhead"]) == 0
    import cv2

    image = cv2.imread(str(out))
    assert image is not None and image.shape == (240, 320, 3)
    assert "the red block is on zone D" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace('colour = "red"', 'colour = "teal"'))
    assert main(["cell", "--scene", str(bad)]) == 2
    err = capsys.readouterr().err
    line = next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if "teal" in t)
    assert (
        err
        == f"demoplan: error: {bad}:{line}: unknown colour 'teal'; known: blue, green, orange, purple, red, yellow\n"
    )


def test_levels_from_heights_including_a_hidden_middle_block(scene: Scene) -> None:
    from demoplan.perception.observe import Observation, to_percept

    bottom = Observation("blue_block", "blue", 0.60, -0.15, 0.045, bottom=0.005)
    # Only a sliver of the middle block shows: neither its top nor its bottom looks resting.
    middle = Observation("green_block", "green", 0.61, -0.14, 0.075, bottom=0.062)
    top = Observation("orange_block", "orange", 0.61, -0.15, 0.134, bottom=0.093)
    lifted = Observation("red_block", "red", 0.45, -0.30, 0.16, bottom=0.115)
    # Where the scene says the blocks started does not matter: only which blocks there are.
    stack = scene.with_blocks(
        Block("blue", zone="D"),
        Block("green", on="blue_block"),
        Block("orange", on="green_block"),
        Block("red", zone="M"),
    )
    percept = to_percept([bottom, middle, top, lifted], stack)
    assert percept.complete
    assert {str(a) for a in percept.state if a.predicate in ("at", "on", "held")} == {
        "(at blue_block D)",
        "(on green_block blue_block)",
        "(on orange_block green_block)",
        "(held red_block)",
    }


def test_a_scene_may_leave_the_table_out_and_must_name_its_perception_camera() -> None:
    zones = '[[zones]]\nname = "A"\nx = 0.62\ny = -0.55\n'
    camera = (
        '[[cameras]]\nname = "overhead"\npos = [1.2, -0.35, 1.6]\ntarget = [0.6, -0.35, 0.75]\n'
    )
    assert parse_scene(zones + camera).table.height == 0.75
    with pytest.raises(InputError, match="perception camera 'overhead' is not among the cameras"):
        parse_scene(zones)
