"""Tasks that compose several taught actions: symbolically (fast), then once each in the cell."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from demoplan.cli import TASK_NAMES, main
from demoplan.errors import ModelError
from demoplan.execution.cell import CellWorld
from demoplan.execution.result import Outcome
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.library import ActionLibrary
from demoplan.planning import Planner, plan
from demoplan.scene import Scene
from demoplan.study.tasks import TASKS, TaskOutcome, TaskRecord, TaskStudy, arranged
from demoplan.workbench import Workbench
from demoplan.world import cell_vocabulary

#: Each task's goal as the block → support it asks for.
GOALS = {
    "tower": {
        "red_block": "blue_block",
        "blue_block": "green_block",
        "green_block": "yellow_block",
    },
    "sort": {"red_block": "A", "blue_block": "B", "green_block": "D", "yellow_block": "M"},
    "swap": {"red_block": "A", "blue_block": "D"},
    "hanoi": {"blue_disc": "M", "green_disc": "blue_disc", "red_disc": "green_disc"},
    "house": {"yellow_slab": "A", "red_block": "yellow_slab", "blue_roof": "red_block"},
}
#: The fewest moves from each task's start (counted by hand from its scene), and the actions
#: the plan needs: the sorting unstacks blue from red and moves the others zone to zone. The
#: house has no free zone, and nothing can go on the roof: the cube on the slab (D), the roof
#: to A, the cube to M, the roof on the cube, the slab to A, the roof to D, the cube on the
#: slab, the roof on the cube. (Seven with any move, but no taught action moves a block from
#: one block to another.)
OPTIMAL = {"tower": 3, "sort": 5, "swap": 3, "hanoi": 7, "house": 8}
EVERY_ACTION = {"moveObject", "stack", "unstack"}
USED = {
    "tower": {"stack"},
    "sort": {"moveObject", "unstack"},
    "swap": {"moveObject"},
    "hanoi": EVERY_ACTION,
    "house": EVERY_ACTION,
}
#: The suggestions the person accepts: the house's lessons never put anything on the roof, the
#: first plan does, and the block slides off. The Tower of Hanoi's lessons showed discs of
#: several sizes, so the learner takes the size not to matter; the first plan puts the green
#: disc on the red one, and the person refuses that step.
FIXES = {
    "house": ["add the condition 'the block ?to is not a roof'"],
    "hanoi": ["add the condition 'the disc ?obj is smaller than the disc ?to'"],
}
REFUSED = {
    "hanoi": [
        "stack the middle-sized green disc, zone M, the small red disc → zone M is empty; the "
        "middle-sized green disc is on the small red disc"
    ]
}
#: Where the first good plan found (the workbench's default: LAMA with this Fast Downward) is
#: longer than the fewest.
FIRST_PLAN = {"house": 9}


def supports(state: frozenset[object]) -> dict[str, str]:
    return {
        a.args[0]: a.args[1]  # type: ignore[attr-defined]
        for a in state
        if a.predicate in ("at", "on")  # type: ignore[attr-defined]
    }


def test_the_command_line_names_every_task() -> None:
    assert tuple(sorted(TASKS)) == TASK_NAMES


@pytest.mark.parametrize("name", sorted(TASKS))
def test_each_task_is_taught_and_reached_symbolically(name: str, planner: Planner) -> None:
    task = TASKS[name]
    bench = Workbench(SymbolicWorld(task.scene), planner)
    record = TaskStudy(bench, task).run()
    assert record.outcome is TaskOutcome.REACHED, record.detail
    actions = {lesson.action for lesson in task.lessons}
    assert len(actions) >= 1 and set(bench.actions) == actions
    assert record.demonstrations <= 2 * len(actions)
    assert record.accepted == FIXES.get(name, [])
    assert record.refused == REFUSED.get(name, [])
    assert len(record.plan) == FIRST_PLAN.get(name, OPTIMAL[name])
    final = supports(bench.perceive().state)
    assert all(final[b] == under for b, under in GOALS[name].items()), final
    assert {line.split()[0] for line in record.plan} == USED[name]


def test_a_workbench_asked_for_the_fewest_steps_plans_them(planner: Planner) -> None:
    """Sorting from a stack of three on A (green on red on blue): every block moves, and red
    twice (blue, under it, must leave A first): 5 steps at the fewest, where the first good plan
    found takes 7."""
    task = TASKS["sort"]
    bench = Workbench(SymbolicWorld(task.scene), planner, optimal=True)
    TaskStudy(bench, task).teach(TaskRecord(task))
    start = {"blue_block": "A", "yellow_block": "D", "red_block": "blue_block",
             "green_block": "red_block"}  # fmt: skip
    bench.load_scene(arranged(task.scene, start))
    bench.set_goal(task.goal)
    result = bench.plan()
    assert result.solved and result.plan is not None
    assert len(result.plan.steps) == 5, result.plan.steps
    assert bench.execute().outcome is Outcome.SUCCESS


def scene_file(scene: Scene, path: Path) -> Path:
    """The scene as a TOML file a person would write (zones, blocks, the overhead camera)."""
    lines = [
        "[table]",
        f"center = {list(scene.table.center)}",
        f"half_size = {list(scene.table.half_size)}",
        f"height = {scene.table.height}",
    ]
    for z in scene.zones:
        lines += ["[[zones]]", f'name = "{z.name}"', f"x = {z.x}", f"y = {z.y}"]
    for b in scene.blocks:
        where = f'zone = "{b.zone}"' if b.zone else f'on = "{b.on}"'
        lines += ["[[blocks]]", f'colour = "{b.colour}"', where, f'shape = "{b.shape.value}"',
                  f"size = {b.size}"]  # fmt: skip
    camera = scene.camera(scene.perception_camera)
    lines += ["[[cameras]]", f'name = "{camera.name}"', f"pos = {list(camera.pos)}",
              f"target = {list(camera.target)}", f"fovy = {camera.fovy}",
              "[perception]", f'camera = "{camera.name}"']  # fmt: skip
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.slow
def test_do_optimal_plans_the_fewest_steps_from_what_the_camera_sees(
    planner: Planner, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = TASKS["sort"]
    library = ActionLibrary(tmp_path / "library", cell_vocabulary())
    TaskStudy(Workbench(SymbolicWorld(task.scene), planner, library), task).teach(TaskRecord(task))
    start = {"blue_block": "A", "yellow_block": "D", "red_block": "blue_block",
             "green_block": "red_block"}  # fmt: skip
    scene = scene_file(arranged(task.scene, start), tmp_path / "start.toml")
    steps = {}
    for extra in ([], ["--optimal"]):
        args = ["do", task.goal, "--scene", str(scene), "--library", str(tmp_path / "library")]
        assert main([*args, "--dry-run", *extra]) == 0
        out = capsys.readouterr().out
        assert "the green block is on the red block; the red block is on the blue block" in out
        steps[bool(extra)] = int(out.split("Plan: ")[1].split(" step")[0])
    assert steps == {False: 7, True: 5}


@pytest.mark.slow
def test_do_refuse_keeps_the_refusal_and_prints_the_condition_that_forbids_the_step(
    planner: Planner, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The Tower of Hanoi on the command line: the person reads the plan, refuses the step that
    puts the green disc on the red one, and applies the condition printed."""
    task = TASKS["hanoi"]
    library = tmp_path / "library"
    store = ActionLibrary(library, cell_vocabulary())
    TaskStudy(Workbench(SymbolicWorld(task.scene), planner, store), task).teach(TaskRecord(task))
    scene = scene_file(task.scene, tmp_path / "hanoi.toml")
    args = ["do", task.goal, "--scene", str(scene), "--library", str(library)]
    assert main([*args, "--refuse", "3"]) == 0
    out = capsys.readouterr().out
    assert (
        "Step 3 refused as not allowed: stack the middle-sized green disc, zone M, the small red "
        "disc" in out
    )
    assert "Nothing was executed." in out
    edit = (
        "demoplan actions edit stack --add 'the disc ?obj is smaller than the disc ?to' "
        f"--library {library}"
    )
    assert f"  {edit}" in out.splitlines()
    (refused,) = ActionLibrary(library, cell_vocabulary()).get("stack").action.refusals
    assert refused.role_map["obj"] == "green_disc" and refused.role_map["to"] == "red_disc"

    assert main(["actions", "edit", "stack", "--add", "the disc ?obj is smaller than the disc ?to",
                 "--library", str(library)]) == 0  # fmt: skip
    capsys.readouterr()
    assert main([*args, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "Plan: 7 step(s)" in out and "green disc is on the small red disc" not in out

    assert main([*args, "--refuse", "8"]) == 2
    err = capsys.readouterr().err.strip()
    assert "there is no step 8 to refuse: the plan's steps are 1 to 7" in err
    assert len(err.splitlines()) == 1
    with pytest.raises(SystemExit) as refused:
        main([*args, "--refuse", "3", "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert refused.value.code == 2 and len(err.splitlines()) == 1
    assert "argument --dry-run: not allowed with argument --refuse" in err

    # A step refused by mistake is forgotten.
    assert main(["actions", "forget-refusals", "stack", "--library", str(library)]) == 0
    assert "stack: forgot 1 refused step(s)" in capsys.readouterr().out
    assert not ActionLibrary(library, cell_vocabulary()).get("stack").action.refusals


def test_an_arrangement_that_stacks_in_a_loop_or_on_nothing_is_refused() -> None:
    scene = TASKS["tower"].scene
    with pytest.raises(ModelError, match="loop"):
        arranged(scene, {"red_block": "blue_block", "blue_block": "red_block"})
    with pytest.raises(ModelError, match="no zone and no block placed"):
        arranged(scene, {"red_block": "green_block"})


@pytest.mark.parametrize(
    ("extra", "said"),
    [(["--scene", "x.toml"], "--task and --scene"), (["--policy", "changed"], "conservatively")],
)
def test_a_task_brings_its_own_cell_and_person(
    extra: list[str], said: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["study", "--task", "tower", *extra]) == 2
    err = capsys.readouterr().err
    assert said in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name", sorted(TASKS))
def test_the_fewest_steps_the_taught_actions_allow(name: str, planner: Planner) -> None:
    task = TASKS[name]
    bench = Workbench(SymbolicWorld(task.scene), planner)
    TaskStudy(bench, task).run()
    bench.load_scene(task.scene)
    bench.set_goal(task.goal)
    fewest = plan(bench.task(), planner, optimal=True)
    assert fewest.plan is not None and len(fewest.plan.steps) == OPTIMAL[name]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sort", "swap", "hanoi", "house"])
def test_each_task_in_the_cell(name: str, planner: Planner) -> None:
    task = TASKS[name]
    with CellWorld(task.scene) as world:
        bench = Workbench(world, planner)
        record = TaskStudy(bench, task).run()
        assert record.outcome is TaskOutcome.REACHED, record.detail
        assert record.accepted == FIXES.get(name, [])
        assert record.refused == REFUSED.get(name, [])
        # The simulator's own poses: each goal block on its zone, or centred over the block
        # it goes on and higher.
        truth = {name: pose[0] for name, pose in world.cell.block_poses().items()}
        for block, under in GOALS[name].items():
            x, y, z = truth[block]
            if under in {zone.name for zone in task.scene.zones}:
                zone = task.scene.zone(under)
                assert abs(x - zone.x) < zone.size / 2 and abs(y - zone.y) < zone.size / 2
            else:
                lower = task.scene.block(under)
                below = truth[under]
                resting = (task.scene.block(block).height + lower.height) / 2
                assert abs(x - below[0]) < lower.size / 2 and abs(y - below[1]) < lower.size / 2
                assert abs(z - below[2] - resting) < 0.005


@pytest.mark.slow
def test_study_task_tower_writes_its_report(tmp_path: Path) -> None:
    report = tmp_path / "report"
    assert main(["study", "--task", "tower", "--report", str(report)]) == 0
    log = json.loads((report / "log.json").read_text())
    assert log["outcome"] == "goal reached (as perceived)"
    assert log["demonstrations"] == 4 and log["accepted_suggestions"] == []
    assert [step.split()[0] for step in log["plan"]] == ["stack", "stack", "stack"]
    text = (report / "report.md").read_text()
    assert "A person demonstrates stack: the red block onto the blue block" in text
    assert "Observed (stack red_block D blue_block)" in text
    assert sorted(p.name for p in (report / "library" / "actions").iterdir()) == [
        "stack",
        "unstack",
    ]
    assert any(p.suffix == ".png" for p in report.iterdir())
