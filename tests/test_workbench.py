"""The workbench in the symbolic world: every operation a person has, and the events they emit."""

from __future__ import annotations

from pathlib import Path

import pytest

from demoplan.errors import DemoplanError, ModelError
from demoplan.execution.executor import Executor
from demoplan.execution.result import Outcome, Performed
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.induction.action import Generalise
from demoplan.induction.evidence import Support
from demoplan.library import ActionLibrary
from demoplan.planning import Planner
from demoplan.planning.base import Step
from demoplan.scene import Block, Scene, load_scene
from demoplan.workbench import EventKind, Workbench
from demoplan.world import Atom, Task, cell_vocabulary, pos
from demoplan.world.percept import Percept
from demoplan.world.reading import UnknownSentenceError

PAPER = load_scene()


def arranged(**blocks: str) -> Scene:
    return PAPER.with_blocks(*(Block(c, zone=z) for c, z in blocks.items()))


@pytest.fixture
def bench(planner: Planner, tmp_path: Path) -> Workbench:
    world = SymbolicWorld(arranged(red="D"))
    return Workbench(world, planner, ActionLibrary(tmp_path, cell_vocabulary()))


def taught_swap(bench: Workbench) -> None:
    """moveObject taught once, generalised and corrected as the paper's users end up with."""
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("moveObject", "red_block", "A")
    for role in ("obj", "from", "to"):
        bench.generalise("moveObject", role)
    bench.add_condition("moveObject", "zone ?to is empty")
    bench.add_effect("moveObject", "zone ?from is empty")
    bench.add_effect("moveObject", "zone ?to is not empty")


def test_an_action_names_every_object_its_roles_were_demonstrated_with(
    bench: Workbench,
) -> None:
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("moveObject", "red_block", "A", generalise=("obj", "from", "to"))
    bench.load_scene(arranged(blue="M"))
    view = bench.demonstrate("moveObject", "blue_block", "A")
    assert [r.demonstrated for r in view.roles] == ["red_block, blue_block", "D, M", "A"]
    assert bench.action("moveObject").action.demonstrations[-1].action == "moveObject"


def test_a_demonstration_is_named_after_the_action_it_teaches(bench: Workbench) -> None:
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("carry", "red_block", "A")
    demo = bench.action("carry").action.demonstrations[0]
    assert demo.action == "carry" and demo.label().startswith("(carry red_block D A)")
    observed = next(e for e in bench.events if e.kind is EventKind.DEMONSTRATED)
    assert observed.text.startswith("observed (carry red_block D A)")


def test_teaching_shows_the_action_in_sentences_with_proposals(bench: Workbench) -> None:
    bench.load_scene(arranged(red="D"))
    view = bench.demonstrate("moveObject", "red_block", "A")
    assert view.needs == ("the red block is on zone D",)
    assert view.does == ("the red block is on zone A", "the red block is not on zone D")
    offered = {p.sentence: p.support for p in view.proposals if not p.used_as}
    assert offered["zone A is empty"] is Support.ALL
    assert offered["zone A is not empty"] is Support.NONE
    assert [r.reads for r in view.roles] == ["the red block", "zone D", "zone A"]
    assert not view.saved
    kinds = [e.kind for e in bench.events]
    assert kinds.index(EventKind.DEMONSTRATED) < kinds.index(EventKind.ACTION_LEARNED)


def test_a_change_a_person_makes_is_an_event_with_the_model_before_and_after(
    bench: Workbench,
) -> None:
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("moveObject", "red_block", "A")
    view = bench.add_condition("moveObject", "zone A is empty")
    assert "zone A is empty" in view.needs and view.can_undo and not view.can_redo
    event = bench.events.events[-1]
    assert event.kind is EventKind.ACTION_CHANGED
    assert "(empty A)" in event.data["after"] and "(empty A)" not in event.data["before"]
    assert bench.undo("moveObject").needs == ("the red block is on zone D",)
    assert bench.redo("moveObject").needs == ("the red block is on zone D", "zone A is empty")
    with pytest.raises(UnknownSentenceError, match="did you mean 'zone A is empty'"):
        bench.add_condition("moveObject", "zone A is emty")
    renamed = bench.rename("moveObject", "moveBlock")
    assert renamed.name == "moveBlock" and list(bench.actions) == ["moveBlock"]


def test_save_then_a_new_session_finds_the_action(bench: Workbench, planner: Planner) -> None:
    taught_swap(bench)
    assert bench.save() == ["moveObject"] and bench.view("moveObject").saved
    library = ActionLibrary(bench.library.folder, cell_vocabulary())  # type: ignore[union-attr]
    again = Workbench(SymbolicWorld(arranged(blue="A", red="D")), planner, library)
    assert again.view("moveObject").needs == bench.view("moveObject").needs
    again.load_scene(arranged(blue="A", red="D"))
    again.set_goal("the red block is on zone A and the blue block is on zone D")
    result = again.plan()
    assert result.solved and result.plan is not None and len(result.plan) == 3


def test_goals_as_sentences_atoms_or_an_arrangement(bench: Workbench) -> None:
    taught_swap(bench)
    bench.load_scene(arranged(blue="A", red="D"))
    expected = (pos("at", "red_block", "A"), pos("at", "blue_block", "D"))
    assert bench.set_goal("the red block is on zone A and the blue block is on zone D") == expected
    assert bench.set_goal("(at red_block A) (at blue_block D)") == expected
    assert bench.set_goal({"red_block": "A", "blue_block": "D"}) == expected
    assert bench.set_goal({"red_block": "blue_block"}) == (pos("on", "red_block", "blue_block"),)
    with pytest.raises(DemoplanError, match="unknown object 'green_block'"):
        bench.set_goal({"green_block": "A"})


def test_no_plan_is_explained_and_the_fix_accepted_with_one_call(bench: Workbench) -> None:
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("moveObject", "red_block", "A")
    bench.load_scene(arranged(blue="D"))
    bench.set_goal("the blue block is on zone A")
    assert not bench.plan().solved
    explanation = bench.why_no_plan()
    assert "'the blue block is on zone A' can never be made true" in explanation.lines()[0]
    (fix,) = bench.fixes
    assert fix.change == Generalise("obj") and fix.action == "moveObject"
    replanned = bench.accept(fix)
    assert replanned.solved and bench.view("moveObject").saved  # saved with the fix


def test_step_by_step_execution_reports_each_step(bench: Workbench) -> None:
    taught_swap(bench)
    bench.load_scene(arranged(blue="A", red="D"))
    bench.set_goal("the red block is on zone A and the blue block is on zone D")
    bench.plan()
    records = []
    while (record := bench.step()) is not None:
        records.append(record)
        assert bench.events.events[-1].kind in (EventKind.STEP_DONE, EventKind.RUN_FINISHED)
    assert len(records) == 3 and bench.running is None
    execution = bench.last_execution
    assert execution is not None and execution.outcome is Outcome.SUCCESS
    steps = [e for e in bench.events if e.kind is EventKind.STEP_DONE]
    assert [e.data["index"] for e in steps] == [1, 2, 3] and steps[0].data["total"] == 3
    # What the robot did is evidence the action keeps.
    assert len(bench.action("moveObject").action.executions) == 3


def test_a_failed_step_gives_fixes_that_one_call_applies(bench: Workbench) -> None:
    bench.load_scene(arranged(red="D"))
    bench.demonstrate("moveObject", "red_block", "A")
    bench.generalise("moveObject", "obj")
    bench.load_scene(arranged(blue="A", red="D"))
    bench.set_goal("the red block is on zone A")
    execution = bench.execute()
    assert execution.outcome is Outcome.STEP_FAILED and execution.failure is None
    texts = [f.text for f in bench.fixes]
    assert texts[0] == "add the condition 'zone A is empty'"
    assert "add the effect 'zone D is empty'" in texts
    bench.load_scene(arranged(blue="A", red="D"))
    assert not bench.accept(bench.fixes[0]).solved  # now it refuses to stack


def test_stop_ends_a_run_between_steps(bench: Workbench) -> None:
    taught_swap(bench)
    bench.load_scene(arranged(blue="A", red="D"))
    bench.set_goal("the red block is on zone A and the blue block is on zone D")
    bench.step()
    stopped = bench.stop()
    assert stopped is not None and stopped.outcome is Outcome.STOPPED and len(stopped.steps) == 1


def test_operations_refuse_what_is_missing(bench: Workbench) -> None:
    with pytest.raises(DemoplanError, match="no goal"):
        bench.plan()
    bench.set_goal("the red block is on zone A")
    with pytest.raises(DemoplanError, match="no action has been taught"):
        bench.plan()
    with pytest.raises(DemoplanError, match="records no motion"):
        bench.start_demonstration()
    with pytest.raises(ModelError, match="no block 'pink_block'"):
        bench.demonstrate("moveObject", "pink_block", "A")


class HidingWorld(SymbolicWorld):
    """The symbolic world with some blocks out of the camera's view (as an arm or a hand can
    hide them): they are unseen, and every fact they could change is unknown."""

    def __init__(self, scene: Scene, hidden: set[str]) -> None:
        super().__init__(scene)
        self.hidden = hidden
        self.performed: list[Step] = []

    def observe(self) -> Percept:
        state = super().observe().state
        if not self.hidden:
            return Percept(state)
        unknown = {a for a in state if set(a.args) & self.hidden and a.predicate in ("at", "on")}
        unknown |= {Atom("empty", (z.name,)) for z in self.scene.zones}
        unknown |= {a for a in state if a.predicate == "clear"}
        return Percept(state - unknown, frozenset(unknown), frozenset(self.hidden))

    def perform(self, step: Step, task: Task) -> Performed:
        self.performed.append(step)
        return super().perform(step, task)


def test_the_robot_never_acts_on_what_it_cannot_see(planner: Planner) -> None:
    world = HidingWorld(arranged(blue="A", red="D"), set())
    bench = Workbench(world, planner)
    taught_swap(bench)
    bench.load_scene(arranged(blue="A", red="D"))
    bench.set_goal("the red block is on zone A and the blue block is on zone D")
    plan = bench.plan()
    assert plan.solved and plan.plan is not None
    world.hidden = {"blue_block"}
    task = bench.last_task
    assert task is not None
    executor = Executor(world, planner, {}, say=lambda _: None)
    result = executor.run(task, plan.plan)
    assert result.outcome is Outcome.CANNOT_SEE and world.performed == []
    assert result.unseen == ("blue_block",)
    assert "I cannot see blue block" in result.messages[-1]
