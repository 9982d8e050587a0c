"""Teaching in the work cell through the workbench: a person's own teleoperation, and moves
off and onto other blocks."""

from __future__ import annotations

import numpy as np
import pytest

from demoplan.demonstration import ScriptedTeacher
from demoplan.errors import DemoplanError
from demoplan.execution.cell import CellWorld
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.planning import Planner
from demoplan.scene import Block, Scene
from demoplan.workbench import EventKind, Workbench
from demoplan.world import neg, pos

pytestmark = pytest.mark.slow


def test_a_person_teleoperates_between_start_and_stop(
    world: CellWorld, scene: Scene, planner: Planner
) -> None:
    bench = Workbench(world, planner)
    bench.load_scene(scene.with_blocks(Block("red", zone="D")))
    bench.start_demonstration()
    assert world.recording
    with pytest.raises(DemoplanError, match="already being recorded"):
        bench.start_demonstration()
    # The person drives the cup with the same teleoperation a front end sends (keys, drags).
    seen = {o.name: o for o in world.cell.camera_perceiver().observations()}
    teleop = world.teleoperator
    teleop.velocity([0.0, 0.0, 0.05], 0.4)  # lift the cup a little first
    zone = scene.zone("M")
    ScriptedTeacher(world.cell, seed=2).move_block(
        seen["red_block"], (zone.x, zone.y), scene.table.height
    )
    view = bench.stop_demonstration("moveObject")
    assert not world.recording
    assert view.needs == ("the red block is on zone D",)
    assert view.does == ("the red block is on zone M", "the red block is not on zone D")
    saved = bench.action("moveObject")
    assert saved.skill is not None and saved.recordings[0] is not None
    kinds = [e.kind for e in bench.events]
    assert kinds[-2:] == [EventKind.DEMONSTRATED, EventKind.ACTION_LEARNED]
    with pytest.raises(DemoplanError, match="no demonstration is being recorded"):
        bench.stop_demonstration("moveObject")


def test_stopping_while_holding_a_block_is_refused(world: CellWorld, scene: Scene) -> None:
    world.arrange(scene.with_blocks(Block("red", zone="D")))
    world.start_recording()
    seen = {o.name: o for o in world.cell.camera_perceiver().observations()}
    red = seen["red_block"]
    teacher = ScriptedTeacher(world.cell, seed=1)
    top = np.array([red.x, red.y, scene.table.height + red.top])
    teacher.reach(top + [0, 0, 0.10])
    teacher.reach(top + [0, 0, 0.003], precision=0.001, slow=True)
    assert world.cell.set_suction(True) == "red_block"
    with pytest.raises(DemoplanError, match="still holds the red block"):
        world.stop_recording()
    world.cell.set_suction(False)
    world.cell.advance(0.3)
    # Once let go it stops; a recording in which nothing was grasped teaches nothing.
    with pytest.raises(DemoplanError, match="no grasp"):
        world.stop_recording()
    assert not world.recording


def test_moving_a_block_off_another_learns_the_stack(
    world: CellWorld, scene: Scene, planner: Planner
) -> None:
    """Green on red on D, moved to A: the demonstration's source is the red block, so the
    action needs and ends "the green block is on the red block"."""
    stacked = scene.with_blocks(Block("red", zone="D"), Block("green", on="red_block"))
    bench = Workbench(world, planner)
    bench.load_scene(stacked)
    view = bench.demonstrate("unstack", "green_block", "A", seed=3)
    demo = bench.action("unstack").action.demonstrations[0]
    assert demo.role_map == {"obj": "green_block", "from": "red_block", "to": "A"}
    op = bench.action("unstack").action.operator(bench.vocabulary)
    assert pos("on", "green_block", "red_block") in op.preconditions
    assert neg("on", "green_block", "red_block") in op.effects()
    assert "the green block is on the red block" in view.needs


def test_the_same_move_in_the_symbolic_world_has_the_same_roles(
    planner: Planner, scene: Scene
) -> None:
    stacked = scene.with_blocks(Block("red", zone="D"), Block("green", on="red_block"))
    bench = Workbench(SymbolicWorld(stacked), planner)
    bench.load_scene(stacked)
    bench.demonstrate("unstack", "green_block", "A")
    demo = bench.action("unstack").action.demonstrations[0]
    assert demo.role_map == {"obj": "green_block", "from": "red_block", "to": "A"}
