"""Skills, monitored execution with replanning, and the study end to end in the work cell."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from demoplan.errors import DemoplanError, PlanningError
from demoplan.execution.cell import CellWorld
from demoplan.execution.executor import Executor
from demoplan.execution.result import Outcome
from demoplan.execution.world import Taught
from demoplan.induction import Demonstration, Lift, Policy, learn_operator
from demoplan.perception import PosePerceiver, scene_objects
from demoplan.planning import Plan, Planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, Zone
from demoplan.skills import perform_move
from demoplan.study.workcell import run_study
from demoplan.world import Domain, Problem, Task, cell_vocabulary, pos

pytestmark = pytest.mark.slow
VOCAB = cell_vocabulary()


@pytest.fixture(scope="module")
def cell(world: CellWorld) -> SimulatedCell:
    return world.cell


@pytest.fixture(scope="module")
def taught(world: CellWorld, scene: Scene) -> Taught:
    world.arrange(scene)
    done = world.demonstrate("red_block", "A", seed=5)
    assert done.skill is not None
    return done


def model_task(world: CellWorld, goal: dict[str, str], demo: Demonstration) -> Task:
    """The paper's final model, learned from the recorded demonstration with every change
    counted, and the cell's perceived state as the initial state."""
    anonymous = Demonstration(demo.action, demo.roles, demo.objects, demo.pre, demo.post)
    op = learn_operator([anonymous], VOCAB, policy=Policy.CHANGED).operator
    init = world.observe().state
    goals = tuple(pos("at", b, z) for b, z in goal.items())
    return Task(
        Domain("cell", VOCAB, (op,)),
        Problem("p", "cell", scene_objects(world.scene), init, goals),
    )


@pytest.mark.parametrize(
    ("block", "start", "target"),
    [("blue_block", "M", "A"), ("green_block", "A", "D"), ("yellow_block", "D", "M")],
)
def test_the_taught_motion_generalises_to_other_blocks_and_zones(
    cell: SimulatedCell,
    scene: Scene,
    taught: Taught,
    block: str,
    start: str,
    target: str,
) -> None:
    skill = taught.skill
    assert skill is not None
    cell.reset(scene.with_blocks(Block(block.removesuffix("_block"), zone=start)))
    eyes = cell.camera_perceiver()
    seen = eyes.observations_by_name()
    outcome = perform_move(
        cell, skill, seen[block], scene.zone(target), scene.table.height, list(seen.values())
    )
    assert outcome.ok, outcome.detail
    position = cell.block_poses()[block][0]
    zone = scene.zone(target)
    assert np.hypot(position[0] - zone.x, position[1] - zone.y) < 0.006
    assert f"(at {block} {target})" in {str(a) for a in eyes.percept().state}
    assert not cell.suction


def test_a_block_put_on_an_off_centre_stack_lands_on_its_top_face(
    cell: SimulatedCell, scene: Scene, taught: Taught
) -> None:
    skill = taught.skill
    assert skill is not None
    cell.reset(
        scene.with_blocks(
            Block("red", zone="A", offset=(0.012, -0.012), yaw=20.0),
            Block("blue", on="red_block", offset=(0.01, -0.01)),
            Block("green", zone="D"),
        )
    )
    eyes = cell.camera_perceiver()
    seen = eyes.observations_by_name()
    outcome = perform_move(
        cell, skill, seen["green_block"], scene.zone("A"), scene.table.height, list(seen.values())
    )
    assert outcome.ok, outcome.detail
    poses = cell.block_poses()
    green, blue = poses["green_block"][0], poses["blue_block"][0]
    # The stack's top is 3 cm off the zone's centre: aimed at the centre, it would miss by that.
    assert np.hypot(*(green[:2] - blue[:2])) < 0.006
    assert "(on green_block blue_block)" in {str(a) for a in eyes.percept().state}


def moved_in_layout(
    taught: Taught, scene: Scene, zones: tuple[Zone, ...], blocks: tuple[Block, ...],
    block: str, target: str,
) -> set[str]:  # fmt: skip
    """The taught motion moves `block` onto zone `target` in a cell of other zones; returns
    what the camera then sees."""
    skill = taught.skill
    assert skill is not None
    layout = Scene(zones=zones, table=scene.table, cameras=scene.cameras)
    with SimulatedCell(layout.with_blocks(*blocks)) as other:
        eyes = other.camera_perceiver()
        seen = eyes.observations_by_name()
        outcome = perform_move(
            other, skill, seen[block], layout.zone(target), layout.table.height,
            list(seen.values()),
        )  # fmt: skip
        assert outcome.ok, outcome.detail
        return {str(a) for a in eyes.percept().state}


def test_a_block_near_the_robots_body_is_carried_onto_a_stack_within_reach(
    taught: Taught, scene: Scene
) -> None:
    """The demonstrated carry height plus a two-block stack is out of reach above (0.45, -0.21):
    measured, the arm stopped 26 mm short there."""
    zones = (Zone("P", 0.453, -0.205), Zone("Q", 0.468, -0.603))
    blocks = (Block("red", zone="Q"), Block("blue", on="red_block"), Block("green", zone="P"))
    seen = moved_in_layout(taught, scene, zones, blocks, "green_block", "Q")
    assert "(on green_block blue_block)" in seen


def test_a_block_is_taken_off_a_high_stack_near_the_robots_body(
    taught: Taught, scene: Scene
) -> None:
    """Above a 3-high stack at (0.47, -0.22) the demonstrated approach is out of the arm's
    reach: the skill approaches as high as the arm gets there instead of failing."""
    zones = (Zone("B", 0.469, -0.215), Zone("A", 0.571, -0.421))
    blocks = (
        Block("green", zone="B"),
        Block("yellow", on="green_block"),
        Block("blue", on="yellow_block"),
    )
    seen = moved_in_layout(taught, scene, zones, blocks, "blue_block", "A")
    assert {"(at blue_block A)", "(on yellow_block green_block)"} <= seen


def test_the_skill_works_in_another_layout(taught: Taught, scene: Scene) -> None:
    zones = (Zone("P", 0.46, -0.66), Zone("Q", 0.70, -0.12))
    seen = moved_in_layout(taught, scene, zones, (Block("purple", zone="P"),), "purple_block", "Q")
    assert "(at purple_block Q)" in seen


def executor(world: CellWorld, planner: Planner, taught: Taught) -> Executor:
    assert taught.skill is not None
    world.skills = {"moveObject": taught.skill}
    return Executor(world, planner, {"moveObject": [taught.demonstration]}, say=lambda _: None)


def test_a_swap_is_executed_and_the_goal_verified_by_perception(
    world: CellWorld, scene: Scene, planner: Planner, taught: Taught
) -> None:
    world.arrange(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(world, {"red_block": "A", "blue_block": "D"}, taught.demonstration)
    result = executor(world, planner, taught).run(task)
    assert result.outcome is Outcome.SUCCESS and len(result.steps) == 3 and result.replans == 0
    assert task.goal_reached(PosePerceiver(world.cell).percept().state)


def test_a_person_moving_a_block_mid_plan_makes_the_robot_replan(
    world: CellWorld, scene: Scene, planner: Planner, taught: Taught
) -> None:
    world.arrange(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(world, {"red_block": "A", "blue_block": "D"}, taught.demonstration)

    def person(index: int) -> None:
        if index == 1:  # after the first move, blue goes back onto A
            world.place_by_hand("blue_block", "A")

    result = executor(world, planner, taught).run(task, between_steps=person)
    assert result.replans == 1
    assert any("scene changed before step 2" in m for m in result.messages)
    assert result.outcome is Outcome.SUCCESS
    assert task.goal_reached(PosePerceiver(world.cell).percept().state)


def test_the_scenario_3_model_really_stacks_and_the_monitor_sees_it(
    world: CellWorld, scene: Scene, planner: Planner, taught: Taught
) -> None:
    naive = learn_operator([taught.demonstration], VOCAB, policy=Policy.CHANGED, lift=()).operator
    op = Lift("red_block", "obj", "block").apply(naive)
    world.arrange(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    init = world.observe().state
    objects = {o: t for o, t in scene_objects(world.scene).items() if o not in ("A", "D")}
    task = Task(
        Domain("cell", VOCAB, (op,), {"A": "zone", "D": "zone"}),
        Problem("p", "cell", objects, init, (pos("at", "red_block", "A"),)),
    )
    result = executor(world, planner, taught).run(task)
    assert result.outcome is Outcome.STEP_FAILED and result.failure is None
    poses = world.cell.block_poses()
    red, blue = poses["red_block"][0], poses["blue_block"][0]
    assert red[2] - blue[2] == pytest.approx(0.045, abs=0.003)  # physically on top of it
    assert "(on red_block blue_block)" in {str(a) for a in result.final_state}
    assert (
        result.diagnosis is not None
        and result.diagnosis.suggestions[0].sentence == "zone A is empty"
    )
    assert not world.cell.suction
    assert "(held red_block)" not in {str(a) for a in result.final_state}


def test_an_unvalidated_plan_is_never_executed(
    world: CellWorld, scene: Scene, planner: Planner, taught: Taught
) -> None:
    world.arrange(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(world, {"red_block": "A"}, taught.demonstration)
    before = world.cell.block_poses()["red_block"][0].copy()
    with pytest.raises(PlanningError, match="not applicable"):
        executor(world, planner, taught).run(
            task, initial=Plan((("moveObject", ("red_block", "D", "A")),))
        )
    assert np.allclose(world.cell.block_poses()["red_block"][0], before)


def test_a_step_without_a_taught_motion_is_a_robot_failure_not_a_crash(
    world: CellWorld, scene: Scene, planner: Planner, taught: Taught
) -> None:
    world.arrange(scene.with_blocks(Block("red", zone="D")))
    task = model_task(world, {"red_block": "A"}, taught.demonstration)
    run = Executor(world, planner, {}, say=lambda _: None)
    world.skills = {}
    result = run.run(task)
    assert result.outcome is Outcome.STEP_FAILED and result.diagnosis is None
    assert result.failure is not None and result.failure.value == "no taught motion"
    assert "teach it by demonstration" in result.steps[-1].note


def with_distractor(scene: Scene) -> Scene:
    """The paper's cell with a fourth zone E and a green block on it."""
    zones = (*scene.zones, Zone("E", 0.47, -0.60))
    return Scene(
        zones=zones,
        blocks=(*scene.blocks, Block("green", zone="E")),
        table=scene.table,
        cameras=scene.cameras,
    )


@pytest.mark.parametrize("policy", [Policy.CHANGED, Policy.CONSERVATIVE])
def test_demoplan_study_end_to_end(
    tmp_path: Path, planner: Planner, scene: Scene, policy: Policy
) -> None:
    report = tmp_path / "report"
    layout = with_distractor(scene) if policy is Policy.CHANGED else scene
    result = run_study(layout, planner, policy, report)
    assert result.as_expected, [r.outcome for r in result.records]
    log = json.loads((report / "log.json").read_text())
    outcomes = [s["outcome"] for s in log["scenarios"]]
    assert outcomes == list(result.expected)
    s3, s4 = log["scenarios"][2], log["scenarios"][3]
    text = (report / "report.md").read_text()
    scenario_3 = text[text.index("## Scenario 3") : text.index("## Scenario 4")]
    if policy is Policy.CHANGED:
        assert s3["executed_steps"] == ["(moveObject red_block)"]
        assert any("'zone A is empty'" in line for line in s3["diagnosis"])
        assert "the red block is on the blue block" in s3["perceived_final_state"]
        # In the order it happened: the plan that stacked red on blue, the diagnosis, then
        # the model with "zone A is empty", then why there is no plan any more.
        order = [
            scenario_3.index("**Plan**"),
            scenario_3.index("Diagnosis:"),
            scenario_3.index("add the condition 'zone A is empty'"),
            scenario_3.index("**Why no plan:**"),
        ]
        assert order == sorted(order)
        assert "(empty A)" not in scenario_3[: order[2]]
        # The distractor is in the cell, in the log and in every frame's scene, never moved.
        assert "green_block" in log["blocks"]
        assert "the green block is on zone E" in s4["perceived_final_state"]
        assert all("green_block" not in step for p in s4["plans"] for step in p)
    else:
        assert s3["executed_steps"] == [] and s3["explanations"]
    assert len(s4["plan"]) == 3
    assert any("scene changed" in line for line in s4["notes"])
    assert {"the red block is on zone A", "the blue block is on zone D"} <= set(
        s4["perceived_final_state"]
    )
    assert "(:action moveObject" in s4["operator_pddl"]
    assert "## Scenario 4" in text and "*during (moveObject" in text
    frames = [
        line[line.rindex("](") + 2 : -1] for line in text.splitlines() if line.startswith("![")
    ]
    assert frames and all((report / f).stat().st_size > 1000 for f in frames)
    library = report / "library" / "actions" / "moveObject" / "action.json"
    assert json.loads(library.read_text())["changes"]


def test_the_study_needs_its_zones(tmp_path: Path, planner: Planner, scene: Scene) -> None:
    other = Scene(
        zones=(Zone("A", 0.62, -0.55), Zone("B", 0.62, -0.15)),
        table=scene.table,
        cameras=scene.cameras,
    )
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "keep.txt").write_text("earlier report")
    with pytest.raises(DemoplanError, match="needs zones named A, D, M; this scene lacks D, M"):
        run_study(other, planner, Policy.CHANGED, tmp_path / "report")
    assert (tmp_path / "report" / "keep.txt").read_text() == "earlier report"
