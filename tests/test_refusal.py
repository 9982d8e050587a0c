"""A step the person refuses ("not allowed"): the rule it breaks is proposed back, and sizes
generalise like the other attributes. The Tower of Hanoi is the case: its lessons show discs
of several sizes, and nothing in them forbids a disc on a smaller one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from demoplan.diagnosis.diagnose import diagnose_refusal
from demoplan.errors import DemoplanError
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.library import ActionLibrary
from demoplan.planning import Planner
from demoplan.scene import Block
from demoplan.scene.state import size_words
from demoplan.study.tasks import TASKS, TaskRecord, TaskStudy
from demoplan.workbench import EventKind, Workbench
from demoplan.world import Atom, cell_vocabulary

HANOI = TASKS["hanoi"]
SMALLER = "the disc ?obj is smaller than the disc ?to"
#: The first plan's third step, as the model without the size rule plans it.
GREEN_ON_RED = ("stack", ("green_disc", "M", "red_disc"))


def taught(planner: Planner, library: Path | None = None) -> Workbench:
    store = ActionLibrary(library, cell_vocabulary()) if library is not None else None
    bench = Workbench(SymbolicWorld(HANOI.scene), planner, store)
    TaskStudy(bench, HANOI).teach(TaskRecord(HANOI))
    bench.load_scene(HANOI.scene)
    bench.set_goal(HANOI.goal)
    return bench


def preconditions(bench: Workbench, name: str) -> set[str]:
    return {str(lit) for lit in bench.action(name).action.operator(bench.vocabulary).preconditions}


def test_two_sizes_shown_make_the_size_not_matter(planner: Planner) -> None:
    bench = taught(planner)
    # Discs of two sizes were moved and stacked on: no comparison of two terms' sizes is kept
    # (a term's with itself says nothing, and stays).
    for name in ("stack", "unstack"):
        op = bench.action(name).action.operator(bench.vocabulary)
        compared = {
            str(lit) for lit in op.preconditions
            if lit.atom.predicate == "smaller" and len(set(lit.atom.args)) == 2
        }  # fmt: skip
        assert not compared, name
    notes = bench.view("stack").notes
    assert any(n.startswith("the size of ?obj does not matter") for n in notes), notes
    assert any(n.startswith("the size of ?to does not matter") for n in notes), notes


def test_one_size_shown_keeps_the_comparisons(planner: Planner) -> None:
    """The tower's blocks are all one size: "not smaller" held in every lesson and stays."""
    task = TASKS["tower"]
    bench = Workbench(SymbolicWorld(task.scene), planner)
    TaskStudy(bench, task).teach(TaskRecord(task))
    kept = preconditions(bench, "stack")
    assert "(not (smaller ?obj ?to))" in kept and "(not (smaller ?to ?obj))" in kept
    assert not any("size" in n for n in bench.view("stack").notes)


def test_a_refused_step_proposes_the_rule_it_broke(planner: Planner, tmp_path: Path) -> None:
    bench = taught(planner, tmp_path / "library")
    result = bench.plan()
    assert result.plan is not None and result.plan.steps[2] == GREEN_ON_RED
    diagnosis = bench.refuse(3)
    assert diagnosis.refused and diagnosis.step == "(stack green_disc M red_disc)"
    assert diagnosis.lines()[0] == (
        "(stack green_disc M red_disc) is not allowed, you said; the model allows it."
    )
    assert diagnosis.suggestions[0].sentence == SMALLER
    assert bench.fixes[0].text == f"add the condition '{SMALLER}'"
    assert bench.last_plan is None  # the refused plan is not run
    (event,) = [e for e in bench.events if e.kind is EventKind.STEP_REFUSED]
    assert event.data["index"] == 3 and event.data["fixes"][0] == bench.fixes[0].text
    # Kept with the action, from the state the step would have started in; the model is
    # told it still allows it.
    (kept,) = bench.action("stack").action.refusals
    assert not kept.succeeded and kept.role_map == {"obj": "green_disc", "from": "M",
                                                    "to": "red_disc"}  # fmt: skip
    assert Atom("at", ("green_disc", "M")) in kept.pre
    assert Atom("at", ("red_disc", "D")) in kept.pre
    assert any("refused by the person, but the action still allows it" in n
               for n in bench.view("stack").notes)  # fmt: skip
    bench.save()
    reloaded = ActionLibrary(tmp_path / "library", cell_vocabulary()).get("stack")
    assert reloaded.action.refusals == (kept,)

    replanned = bench.accept(bench.fixes[0])
    assert replanned.plan is not None and len(replanned.plan.steps) == 7
    assert GREEN_ON_RED not in replanned.plan.steps
    assert "(smaller ?obj ?to)" in preconditions(bench, "stack")
    assert not any("still allows" in n for n in bench.view("stack").notes)


def test_a_step_refused_during_a_run_stops_it_first(planner: Planner) -> None:
    bench = taught(planner)
    bench.plan()
    bench.step()
    bench.step()
    assert bench.running is not None and bench.running.index == 2
    with pytest.raises(DemoplanError, match="no step 2 to refuse: the steps left are 3 to 7"):
        bench.refuse(2)
    assert bench.running is not None  # a step that cannot be refused stops nothing
    diagnosis = bench.refuse(3)
    assert bench.running is None
    finished = [e for e in bench.events if e.kind is EventKind.RUN_FINISHED]
    assert finished[-1].data["outcome"] == "stopped"
    assert diagnosis.suggestions[0].sentence == SMALLER
    # From where the run had got to: the red disc on zone D, the green disc on zone M.
    (kept,) = bench.action("stack").action.refusals
    assert {Atom("at", ("red_disc", "D")), Atom("at", ("green_disc", "M"))} <= kept.pre


@pytest.mark.parametrize(
    ("index", "said"), [(0, "no step 0"), (8, "no step 8"), (-1, "no step -1")]
)
def test_a_step_that_is_not_in_the_plan_cannot_be_refused(
    planner: Planner, index: int, said: str
) -> None:
    bench = taught(planner)
    with pytest.raises(DemoplanError, match="plan first"):
        bench.refuse(1)
    bench.plan()
    with pytest.raises(DemoplanError, match=f"{said} to refuse: the plan's steps are 1 to 7"):
        bench.refuse(index)
    assert not bench.action("stack").action.refusals


def test_blocks_of_one_shape_and_several_widths_read_with_a_size_word(planner: Planner) -> None:
    assert size_words(HANOI.scene.blocks) == {
        "red_disc": "small", "green_disc": "middle-sized", "blue_disc": "big"
    }  # fmt: skip
    # The house has one block of each shape: nothing to be small or big beside.
    assert size_words(TASKS["house"].scene.blocks) == {}
    two = [
        Block("red", "A", size=0.04),
        Block("blue", "D", size=0.06),
        Block("green", "M", size=0.04),
    ]
    assert size_words(two) == {"red_block": "small", "blue_block": "big", "green_block": "small"}
    bench = taught(planner)
    seen = bench.perceive()
    assert bench.describe_state(seen.state) == (
        "the big blue disc is on zone A; the middle-sized green disc is on the big blue disc; "
        "the small red disc is on the middle-sized green disc"
    )
    # Goals read with the words or without them; they are said with them.
    bench.set_goal("the big blue disc is on zone M and the green disc is on the blue disc")
    assert bench.goal_text() == (
        "the big blue disc is on zone M and the middle-sized green disc is on the big blue disc"
    )
    assert [str(g) for g in bench.goal] == ["(at blue_disc M)", "(on green_disc blue_disc)"]
    assert bench.view("stack").roles[0].reads == "any disc"
    # A block keeps its word when the others leave the cell (the workbench knows them).
    bench.arrange({"red_disc": "D"})
    assert bench.describe_state(bench.perceive().state) == "the small red disc is on zone D"


def test_a_refusal_checks_the_step_it_was_shown_and_can_be_forgotten(
    planner: Planner, tmp_path: Path
) -> None:
    bench = taught(planner, tmp_path / "library")
    bench.plan()
    # A front end names the step it showed: a plan changed since is not refused blindly.
    with pytest.raises(DemoplanError, match="no longer .* the plan has changed"):
        bench.refuse(3, ("stack", ("red_disc", "M", "green_disc")))
    bench.refuse(3, GREEN_ON_RED)
    assert bench.last_refusal is not None
    bench.set_goal(HANOI.goal)  # a new request: the last refusal is no longer what is shown
    assert bench.last_refusal is None
    forgotten = bench.forget_refusals("stack")
    assert not bench.action("stack").action.refusals
    assert not any("still allows" in n for n in forgotten.notes)
    with pytest.raises(DemoplanError, match="nothing to forget"):
        bench.forget_refusals("stack")
    bench.save()
    # No refused step: the file says nothing of refusals, as before they existed.
    text = (tmp_path / "library" / "actions" / "stack" / "action.json").read_text()
    assert "refusals" not in text


def test_a_refusal_in_a_library_file_that_names_other_roles_is_refused_on_its_line(
    planner: Planner, tmp_path: Path
) -> None:
    bench = taught(planner, tmp_path / "library")
    bench.plan()
    bench.refuse(3)
    bench.save()
    path = tmp_path / "library" / "actions" / "stack" / "action.json"
    data = json.loads(path.read_text())
    data["refusals"][0]["roles"][2][0] = "onto"
    path.write_text(json.dumps(data, indent=2))
    lines = path.read_text().splitlines()
    item = next(i for i, text in enumerate(lines, 1) if '"refusals"' in text) + 1
    with pytest.raises(DemoplanError) as refused:
        ActionLibrary(tmp_path / "library", cell_vocabulary()).get("stack")
    assert str(refused.value) == (
        f"{path}:{item}: a refused step has the roles ['obj', 'from', 'onto'], but the action "
        "has ['obj', 'from', 'to']"
    )


def test_a_refusal_no_condition_explains_says_so(planner: Planner) -> None:
    bench = taught(planner)
    op = bench.action("stack").action.operator(bench.vocabulary)
    demo = bench.action("stack").action.demonstrations[0]
    args = [demo.role_map[p.name] for p in op.params]
    # The very state of a lesson: every condition that held then holds.
    diagnosis = diagnose_refusal(op, args, demo.pre, [demo], bench.vocabulary, dict(demo.objects))
    assert diagnosis.suggestions == ()
    assert (
        diagnosis.lines()[1]
        .strip()
        .startswith("No condition that held every time the action was shown or done fails here")
    )
