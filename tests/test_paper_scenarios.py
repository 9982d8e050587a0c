"""The paper's four scenarios, at the symbolic level, and the safety of the conservative learner."""

from __future__ import annotations

import itertools

import pytest

from demoplan.diagnosis import SuggestionKind, diagnose, explain
from demoplan.execution.symbolic import SymbolicWorld
from demoplan.induction import AddEffect, AddPrecondition, Lift, Policy, learn_operator
from demoplan.induction.evidence import Support
from demoplan.planning import Outcome, Planner, plan
from demoplan.scene import load_scene
from demoplan.study.paper import PaperStudy, ScenarioOutcome
from demoplan.workbench import Workbench
from demoplan.world import Atom, Domain, Operator, Problem, Task, Vocabulary, pos, simulate
from demoplan.world.language import operator_sentences
from helpers import BLUE, MOVE_OBJECT, RED, move_demo, scene


def task_for(
    op: Operator,
    constants: dict[str, str],
    vocab: Vocabulary,
    blocks: dict[str, str],
    zones: tuple[str, ...],
    goal: list[tuple[str, ...]],
) -> Task:
    init = scene(blocks, zones)
    objects = {**{b: "block" for b in blocks}, **{z: "zone" for z in zones}}
    objects = {o: t for o, t in objects.items() if o not in constants}
    domain = Domain("workcell", vocab, (op,), constants)
    return Task(domain, Problem("p", "workcell", objects, init, tuple(pos(*g) for g in goal)))


def test_scenario_1_red_block_d_to_a(vocab: Vocabulary) -> None:
    learned = learn_operator([move_demo()], vocab, policy=Policy.CHANGED, lift=())
    pre, eff = operator_sentences(learned.operator, vocab, learned.constants)
    assert pre == ["the red block is on zone D"]
    assert eff == ["the red block is on zone A", "the red block is not on zone D"]


def test_scenario_2_blue_block_needs_the_block_generalised(
    vocab: Vocabulary, planner: Planner
) -> None:
    learned = learn_operator([move_demo()], vocab, policy=Policy.CHANGED, lift=())
    constants = dict(learned.constants)
    task = task_for(
        learned.operator, constants, vocab, {BLUE: "D"}, ("A", "D"), [("at", BLUE, "A")]
    )
    assert plan(task, planner).outcome is Outcome.UNSOLVABLE
    explanation = explain(task, roles={RED: "obj"})
    text = " ".join(explanation.lines())
    assert "'the blue block is on zone A' can never be made true" in text
    assert "only ever makes 'the red block is on zone A' true" in text and "red block" in text
    lift = explanation.suggestions()[0]
    assert lift == Lift(RED, "obj", "block")
    op = lift.apply(learned.operator)
    del constants[RED]
    task = task_for(op, constants, vocab, {BLUE: "D"}, ("A", "D"), [("at", BLUE, "A")])
    result = plan(task, planner)
    assert result.solved and result.validated
    assert result.plan is not None and result.plan.steps == (("moveObject", (BLUE,)),)


def test_scenario_2_conservative_names_the_colour_condition(
    vocab: Vocabulary, planner: Planner
) -> None:
    learned = learn_operator([move_demo()], vocab, lift=("obj",))
    task = task_for(
        learned.operator,
        dict(learned.constants),
        vocab,
        {BLUE: "D"},
        ("A", "D"),
        [("at", BLUE, "A")],
    )
    assert not plan(task, planner).solved
    lines = explain(task).lines()
    assert "  - moveObject needs 'the block is red'; the blue block is not red" in lines
    # A blue demonstration generalises the colour.
    both = learn_operator([move_demo(), move_demo(BLUE)], vocab, lift=("obj",))
    task = task_for(
        both.operator, dict(both.constants), vocab, {BLUE: "D"}, ("A", "D"), [("at", BLUE, "A")]
    )
    assert plan(task, planner).solved


def test_scenario_3_occupied_arrival_zone_is_diagnosed(vocab: Vocabulary, planner: Planner) -> None:
    demo = move_demo()
    op = Lift(RED, "obj", "block").apply(
        learn_operator([demo], vocab, policy=Policy.CHANGED, lift=()).operator
    )
    constants = {"A": "zone", "D": "zone"}
    blocks = {BLUE: "A", RED: "D"}
    task = task_for(op, constants, vocab, blocks, ("A", "D"), [("at", RED, "A")])
    result = plan(task, planner)
    assert result.solved and result.plan is not None
    assert result.plan.steps == (("moveObject", (RED,)),)  # the naive model moves red onto A
    before = task.problem.init
    predicted = task.ground_action("moveObject", (RED,)).apply(before)
    observed = scene({BLUE: "A"}, ("A", "D"), stacked={RED: BLUE})  # red landed on blue
    diagnosis = diagnose(op, (RED,), before, predicted, observed, [demo], vocab, task.objects)
    assert diagnosis.failed
    assert "the red block is on zone A" in diagnosis.expected_not_observed
    assert "the red block is on the blue block" in diagnosis.unexpected
    top = diagnosis.suggestions[0]
    assert top.kind is SuggestionKind.MISSING_PRECONDITION and top.sentence == "zone A is empty"
    assert top.edit == AddPrecondition(pos("empty", "A"))
    missing_effects = {s.sentence for s in diagnosis.suggestions if isinstance(s.edit, AddEffect)}
    assert missing_effects == {"zone D is empty", "zone A is not empty"}
    fixed = top.edit.apply(op)
    for s in diagnosis.suggestions:
        if isinstance(s.edit, AddEffect):
            fixed = s.edit.apply(fixed)
    task = task_for(fixed, constants, vocab, blocks, ("A", "D"), [("at", RED, "A")])
    assert not plan(task, planner).solved
    assert "  - moveObject needs 'zone A is empty'; zone A is not empty" in explain(task).lines()


PAPER_FINAL = MOVE_OBJECT  # the paper's final model, with the deletes Program 1 forgets


def swap_task(vocab: Vocabulary) -> Task:
    """Scenario 4: blue on A, red on D, M free; swap them."""
    goal = [("at", RED, "A"), ("at", BLUE, "D")]
    return task_for(PAPER_FINAL, {}, vocab, {BLUE: "A", RED: "D"}, ("A", "D", "M"), goal)


def test_scenario_4_swap_via_a_third_zone_in_three_steps(
    vocab: Vocabulary, planner: Planner
) -> None:
    task = swap_task(vocab)
    result = plan(task, planner)
    assert result.solved and result.validated and result.plan is not None
    assert len(result.plan) == 3
    final = simulate(task, result.plan.steps)[-1]
    assert task.goal_reached(final)


@pytest.mark.parametrize("policy", list(Policy))
def test_the_whole_protocol_runs_through_the_workbench(policy: Policy, planner: Planner) -> None:
    scene = load_scene()
    bench = Workbench(SymbolicWorld(scene), planner, policy=policy)
    study = PaperStudy(bench, scene, policy)
    records = study.run()
    assert study.as_expected, [r.outcome for r in records]
    s3, s4 = records[2].to_json(), records[3].to_json()
    if policy is Policy.CHANGED:
        assert records[2].outcome is ScenarioOutcome.FIXED
        assert any("'zone A is empty'" in line for line in s3["diagnosis"])
        assert s3["fixes"][0] == "add the condition 'zone A is empty'"
    else:
        assert records[2].outcome is ScenarioOutcome.REFUSED  # never stacks onto blue
        assert s3["diagnosis"] == [] and s3["executed_steps"] == []
    assert len(s4["plans"][0]) == 3
    # The person put the blue block back after the first move: the robot replanned.
    assert len(s4["plans"]) == 2 and any("scene changed" in n for n in s4["notes"])
    assert {"the red block is on zone A", "the blue block is on zone D"} <= set(
        s4["perceived_final_state"]
    )


def test_the_robots_successful_steps_are_evidence_for_proposals(planner: Planner) -> None:
    """After the blue block was moved in scenario 2, "the block is red" no longer held every
    time the action was done, so it is not offered as a condition any more."""
    scene = load_scene()
    bench = Workbench(SymbolicWorld(scene), planner)
    study = PaperStudy(bench, scene)
    study.scenario_1()
    before = {p.sentence: p.support for p in bench.view("moveObject").proposals}
    assert before["the red block is red"] is Support.ALL
    study.scenario_2()
    after = {p.sentence: p.support for p in bench.view("moveObject").proposals}
    assert after["the block is red"] is Support.SOME
    assert len(bench.action("moveObject").action.executions) == 1


def test_one_red_demonstration_never_yields_an_unsafe_plan(
    vocab: Vocabulary, planner: Planner
) -> None:
    """Every plan the conservative model makes, from one red demonstration with everything lifted,
    is valid for the true operator (which forbids moving onto an occupied zone)."""
    learned = learn_operator([move_demo()], vocab)
    zones = ("A", "D", "M")
    solved = 0
    for red_at, blue_at in itertools.permutations(zones, 2):
        for goal_red, goal_blue in itertools.permutations(zones, 2):
            blocks = {RED: red_at, BLUE: blue_at}
            goal = [("at", RED, goal_red), ("at", BLUE, goal_blue)]
            task = task_for(learned.operator, {}, vocab, blocks, zones, goal)
            result = plan(task, planner)
            if not result.solved:
                continue
            assert result.plan is not None
            for _name, args in result.plan.steps:
                assert args[0] == RED  # it only ever moves red blocks: it has seen nothing else
            truth = task_for(PAPER_FINAL, {}, vocab, blocks, zones, goal)
            assert truth.goal_reached(simulate(truth, result.plan.steps)[-1])
            solved += 1
    assert solved > 0


def test_plans_also_validate_with_unified_planning(
    vocab: Vocabulary, planner: Planner, tmp_path: object
) -> None:
    from pathlib import Path

    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator, get_environment

    from demoplan.pddl import domain_to_pddl, problem_to_pddl

    get_environment().credits_stream = None
    get_environment().error_used_name = False
    task = swap_task(vocab)
    result = plan(task, planner)
    assert result.plan is not None
    base = Path(str(tmp_path))
    (base / "d.pddl").write_text(domain_to_pddl(task.domain))
    (base / "p.pddl").write_text(problem_to_pddl(task.problem, task.domain))
    problem = PDDLReader().parse_problem(str(base / "d.pddl"), str(base / "p.pddl"))
    actions = [
        ActionInstance(problem.action(name.lower()), [problem.object(a.lower()) for a in args])
        for name, args in result.plan.steps
    ]
    with PlanValidator(name="sequential_plan_validator") as validator:
        assert validator.validate(problem, SequentialPlan(actions)).status.name == "VALID"
    # and the paper's Program 1 without its delete effect would teleport: demoplan learns the delete.
    assert Atom("at", ("?obj", "?from")) in learn_operator([move_demo()], vocab).operator.delete
