"""Faults during execution, each told apart: the camera, the grasp, the scene, an unknown
object, or the model — and only a wrong model gets suggested edits."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from demoplan.execution.cell import CellWorld
from demoplan.execution.executor import Executor
from demoplan.execution.result import Execution, Noticed, Outcome, StepFailure
from demoplan.execution.world import Taught
from demoplan.induction import Demonstration, Policy, learn_operator
from demoplan.perception import scene_objects
from demoplan.planning import Planner
from demoplan.scene import Block, Scene
from demoplan.world import Domain, Problem, Task, cell_vocabulary, pos
from fault_injection import FaultyCamera, Intruder, Snatcher, SuctionCut, at_rest

pytestmark = pytest.mark.slow
VOCAB = cell_vocabulary()


@pytest.fixture(scope="module")
def taught(world: CellWorld, scene: Scene) -> Taught:
    world.arrange(scene)
    done = world.demonstrate("red_block", "A", seed=4)
    assert done.skill is not None
    return done


@pytest.fixture
def run(world: CellWorld, scene: Scene, planner: Planner, taught: Taught) -> Iterator[object]:
    """Run the paper's final model on a goal from a scene, in the cell; restores the camera."""
    camera = world.camera

    def execute(blocks: dict[str, str], goal: dict[str, str]) -> Execution:
        world.arrange(scene.with_blocks(*(Block(c, zone=z) for c, z in blocks.items())))
        demo = taught.demonstration
        anonymous = Demonstration(demo.action, demo.roles, demo.objects, demo.pre, demo.post)
        op = learn_operator([anonymous], VOCAB, policy=Policy.CHANGED).operator
        goals = tuple(pos("at", f"{b}_block", z) for b, z in goal.items())
        init = world.observe().state
        task = Task(
            Domain("cell", VOCAB, (op,)),
            Problem("p", "cell", scene_objects(world.scene), init, goals),
        )
        assert taught.skill is not None
        world.skills = {"moveObject": taught.skill}
        evidence = {"moveObject": [taught.demonstration]}
        return Executor(world, planner, evidence, say=lambda _: None).run(task)

    yield execute
    world.camera = camera
    for listener in list(world.cell._listeners):
        world.cell.remove_listener(listener)


def test_one_spoilt_frame_is_read_again_and_the_run_goes_on(world: CellWorld, run: object) -> None:
    # Read 1 is the initial look; 2 comes before the step, 4 after it.
    world.camera = FaultyCamera(world.camera, {2: "half grey", 4: "black"})
    result = run({"red": "D", "blue": "M"}, {"red": "A"})  # type: ignore[operator]
    assert result.outcome is Outcome.SUCCESS, result.messages
    assert [n.kind for n in result.notices].count(Noticed.CAMERA_GLITCH) == 2
    assert result.diagnosis is None


def test_a_camera_that_stays_black_stops_the_run_and_says_so(world: CellWorld, run: object) -> None:
    world.camera = FaultyCamera(world.camera, {n: "black" for n in range(3, 20)})
    result = run({"red": "D", "blue": "M"}, {"red": "A"})  # type: ignore[operator]
    assert result.outcome is Outcome.CAMERA_FAILED
    assert result.noticed(Noticed.CAMERA_FAILED) and "the image is black" in result.messages[-1]
    assert result.diagnosis is None and at_rest(world.cell)


def test_suction_lost_while_carrying_is_the_grasp_not_the_model(
    world: CellWorld, run: object
) -> None:
    cell = world.cell
    cell.add_listener(SuctionCut(cell))
    result = run({"red": "D", "blue": "M"}, {"red": "A"})  # type: ignore[operator]
    assert result.outcome is Outcome.STEP_FAILED and result.failure is StepFailure.GRASP_LOST
    assert result.noticed(Noticed.GRASP_LOST) and result.diagnosis is None
    assert at_rest(cell)


def test_a_block_taken_away_before_the_grasp_is_a_changed_scene(
    world: CellWorld, run: object, scene: Scene
) -> None:
    cell = world.cell
    snatch = Snatcher(cell, "red_block", (scene.zone("M").x, scene.zone("M").y))
    cell.add_listener(snatch)
    result = run({"red": "D"}, {"red": "A"})  # type: ignore[operator]
    assert snatch.done
    assert result.noticed(Noticed.SCENE_CHANGED) and not result.noticed(Noticed.MODEL_WRONG)
    assert result.outcome is Outcome.SUCCESS and result.replans == 1, result.messages
    assert result.diagnosis is None
    red = cell.block_poses()["red_block"][0]
    assert np.hypot(red[0] - scene.zone("A").x, red[1] - scene.zone("A").y) < 0.02


def test_an_unknown_object_out_of_the_way_is_reported_and_kept_clear_of(
    world: CellWorld, run: object, scene: Scene
) -> None:
    intruder = Intruder(world.cell, scene, "M")
    world.cell.add_listener(intruder)
    result = run({"red": "D"}, {"red": "A"})  # type: ignore[operator]
    assert intruder.done
    assert result.outcome is Outcome.SUCCESS, result.messages
    assert result.noticed(Noticed.UNKNOWN_OBJECT)
    assert any("zone M" in m for m in result.messages) and result.diagnosis is None


def test_an_unknown_object_in_the_way_leaves_no_plan_and_says_why(
    world: CellWorld, run: object, scene: Scene
) -> None:
    cell = world.cell
    cell.add_listener(Intruder(cell, scene, "A"))  # where the red block is being carried
    result = run({"red": "D", "blue": "M"}, {"red": "A", "blue": "D"})  # type: ignore[operator]
    assert result.noticed(Noticed.UNKNOWN_OBJECT) and result.diagnosis is None
    assert result.outcome in (Outcome.NO_PLAN, Outcome.STEP_FAILED), result.messages
    assert not result.noticed(Noticed.MODEL_WRONG)
    assert at_rest(cell)


def test_the_model_is_blamed_only_when_the_robot_did_its_part(
    world: CellWorld, run: object
) -> None:
    result = run({"red": "D", "blue": "M"}, {"red": "A"})  # type: ignore[operator]
    assert result.outcome is Outcome.SUCCESS and not result.notices
