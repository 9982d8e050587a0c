"""Skills, monitored execution with replanning, and the study end to end in the work cell."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from demoplan.demonstration import demonstrate_move
from demoplan.errors import DemoplanError, PlanningError
from demoplan.execution.executor import Executor
from demoplan.execution.result import Outcome
from demoplan.induction import Lift, Policy, learn_operator
from demoplan.perception import PosePerceiver, scene_objects
from demoplan.planning import Plan, Planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Block, Scene, Zone
from demoplan.skills import MoveSkill, learn_move_skill, perform_move
from demoplan.study.workcell import run_study
from demoplan.world import Domain, Problem, Task, cell_vocabulary, pos

pytestmark = pytest.mark.slow
VOCAB = cell_vocabulary()


@pytest.fixture(scope="module")
def taught(cell: SimulatedCell, scene: Scene) -> tuple[MoveSkill, object]:
    cell.reset(scene)
    recording = demonstrate_move(cell, cell.camera_perceiver(), scene, "red_block", "A", seed=5)
    from demoplan.demonstration import segment

    return learn_move_skill(recording, scene.table.height), segment(recording)


def model_task(cell: SimulatedCell, goal: dict[str, str], demo: object) -> Task:
    """The paper's final model, learned from the recorded demonstration with every change
    counted, and the cell's perceived state as the initial state."""
    from demoplan.induction import Demonstration

    assert isinstance(demo, Demonstration)
    anonymous = Demonstration(demo.action, demo.roles, demo.objects, demo.pre, demo.post)
    op = learn_operator([anonymous], VOCAB, policy=Policy.CHANGED).operator
    init = cell.camera_perceiver().percept().state
    goals = tuple(pos("at", b, z) for b, z in goal.items())
    return Task(
        Domain("cell", VOCAB, (op,)), Problem("p", "cell", scene_objects(cell.scene), init, goals)
    )


@pytest.mark.parametrize(
    ("block", "start", "target"),
    [("blue_block", "M", "A"), ("green_block", "A", "D"), ("yellow_block", "D", "M")],
)
def test_the_taught_motion_generalises_to_other_blocks_and_zones(
    cell: SimulatedCell,
    scene: Scene,
    taught: tuple[MoveSkill, object],
    block: str,
    start: str,
    target: str,
) -> None:
    skill, _ = taught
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


def test_the_skill_works_in_another_layout(taught: tuple[MoveSkill, object], scene: Scene) -> None:
    skill, _ = taught
    layout = Scene(
        zones=(Zone("P", 0.46, -0.66), Zone("Q", 0.70, -0.12)),
        table=scene.table,
        cameras=scene.cameras,
    )
    with SimulatedCell(layout.with_blocks(Block("purple", zone="P"))) as other:
        eyes = other.camera_perceiver()
        seen = eyes.observations_by_name()
        assert perform_move(
            other,
            skill,
            seen["purple_block"],
            layout.zone("Q"),
            layout.table.height,
            list(seen.values()),
        ).ok
        assert "(at purple_block Q)" in {str(a) for a in eyes.percept().state}


def executor(
    cell: SimulatedCell, scene: Scene, planner: Planner, taught: tuple[MoveSkill, object]
) -> Executor:
    skill, demo = taught
    return Executor(
        cell,
        cell.camera_perceiver(),
        scene,
        planner,
        {"moveObject": skill},
        [demo],
        say=lambda _: None,
    )


def test_a_swap_is_executed_and_the_goal_verified_by_perception(
    cell: SimulatedCell, scene: Scene, planner: Planner, taught: tuple[MoveSkill, object]
) -> None:
    cell.reset(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(cell, {"red_block": "A", "blue_block": "D"}, taught[1])
    result = executor(cell, scene, planner, taught).run(task)
    assert result.outcome is Outcome.SUCCESS and len(result.steps) == 3 and result.replans == 0
    assert task.goal_reached(PosePerceiver(cell).percept().state)


def test_a_person_moving_a_block_mid_plan_makes_the_robot_replan(
    cell: SimulatedCell, scene: Scene, planner: Planner, taught: tuple[MoveSkill, object]
) -> None:
    cell.reset(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(cell, {"red_block": "A", "blue_block": "D"}, taught[1])

    def person(index: int) -> None:
        if index == 1:  # after the first move, blue goes back onto A
            zone = scene.zone("A")
            cell.put_block("blue_block", zone.x, zone.y)

    result = executor(cell, scene, planner, taught).run(task, between_steps=person)
    assert result.replans == 1
    assert any("scene changed before step 2" in m for m in result.messages)
    assert result.outcome is Outcome.SUCCESS
    assert task.goal_reached(PosePerceiver(cell).percept().state)


def test_the_scenario_3_model_really_stacks_and_the_monitor_sees_it(
    cell: SimulatedCell, scene: Scene, planner: Planner, taught: tuple[MoveSkill, object]
) -> None:
    _, demo = taught
    naive = learn_operator([demo], VOCAB, policy=Policy.CHANGED, lift=()).operator  # type: ignore[list-item]
    op = Lift("red_block", "obj", "block").apply(naive)
    cell.reset(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    init = cell.camera_perceiver().percept().state
    objects = {o: t for o, t in scene_objects(cell.scene).items() if o not in ("A", "D")}
    objects["M"] = "zone"
    task = Task(
        Domain("cell", VOCAB, (op,), {"A": "zone", "D": "zone"}),
        Problem("p", "cell", objects, init, (pos("at", "red_block", "A"),)),
    )
    result = executor(cell, scene, planner, taught).run(task)
    assert result.outcome is Outcome.STEP_FAILED
    red, blue = cell.block_poses()["red_block"][0], cell.block_poses()["blue_block"][0]
    assert red[2] - blue[2] == pytest.approx(0.045, abs=0.003)  # physically on top of it
    assert "(on red_block blue_block)" in {str(a) for a in result.final_state}
    assert (
        result.diagnosis is not None
        and result.diagnosis.suggestions[0].sentence == "zone A is empty"
    )
    assert not cell.suction and "(held red_block)" not in {str(a) for a in result.final_state}


def test_an_unvalidated_plan_is_never_executed(
    cell: SimulatedCell, scene: Scene, planner: Planner, taught: tuple[MoveSkill, object]
) -> None:
    cell.reset(scene.with_blocks(Block("blue", zone="A"), Block("red", zone="D")))
    task = model_task(cell, {"red_block": "A"}, taught[1])
    before = cell.block_poses()["red_block"][0].copy()
    with pytest.raises(PlanningError, match="not applicable"):
        executor(cell, scene, planner, taught).run(
            task, initial=Plan((("moveObject", ("red_block", "D", "A")),))
        )
    assert np.allclose(cell.block_poses()["red_block"][0], before)


@pytest.mark.parametrize("policy", [Policy.CHANGED, Policy.CONSERVATIVE])
def test_demoplan_study_end_to_end(
    tmp_path: Path, planner: Planner, scene: Scene, policy: Policy
) -> None:
    report = tmp_path / "report"
    records = run_study(scene, planner, policy, report, say=lambda _: None)
    log = json.loads((report / "log.json").read_text())
    outcomes = [s["outcome"] for s in log["scenarios"]]
    assert [r.outcome for r in records] == outcomes
    assert outcomes[0] == "taught" and outcomes[1] == "success" and outcomes[3] == "success"
    s3, s4 = log["scenarios"][2], log["scenarios"][3]
    if policy is Policy.CHANGED:
        assert outcomes[2].startswith("fixed")
        assert s3["executed_steps"] == ["(moveObject red_block)"]
        assert any("'zone A is empty'" in line for line in s3["diagnosis"])
        assert "the red block is on the blue block" in s3["perceived_final_state"]
    else:
        assert outcomes[2].startswith("refused") and s3["executed_steps"] == []
    assert len(s4["plan"]) == 3 and any("scene changed" in n for n in s4["notes"])
    assert {"the red block is on zone A", "the blue block is on zone D"} <= set(
        s4["perceived_final_state"]
    )
    assert "(:action moveObject" in s4["operator_pddl"]
    text = (report / "report.md").read_text()
    assert "## Scenario 4" in text and "![" in text
    for frame in s4["frames"]:
        assert (report / frame["file"]).stat().st_size > 1000


def test_the_study_needs_its_zones(tmp_path: Path, planner: Planner, scene: Scene) -> None:
    other = Scene(
        zones=(Zone("A", 0.62, -0.55), Zone("B", 0.62, -0.15)),
        table=scene.table,
        cameras=scene.cameras,
    )
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "keep.txt").write_text("earlier report")
    with pytest.raises(DemoplanError, match="needs zones named A, D, M; this scene lacks D, M"):
        run_study(other, planner, Policy.CHANGED, tmp_path / "report", say=lambda _: None)
    assert (tmp_path / "report" / "keep.txt").read_text() == "earlier report"
