from __future__ import annotations

import pytest

from demoplan.errors import PlanningError
from demoplan.induction import learn_operator
from demoplan.planning import (
    FastDownward,
    Outcome,
    Plan,
    Planner,
    make_planner,
    plan,
    validate,
    worker,
)
from demoplan.world import Domain, Problem, Task, Vocabulary, pos
from helpers import BLUE, RED, impossible_rearrangement, move_demo, rearrangement, scene


def optimal_length(permutation: list[int]) -> int:
    """Moves needed with one buffer zone: each non-trivial cycle of length k costs k + 1."""
    seen, total = set(), 0
    for start in range(len(permutation)):
        if start in seen or permutation[start] == start:
            continue
        length, i = 0, start
        while i not in seen:
            seen.add(i)
            i = permutation[i]
            length += 1
        total += length + 1
    return total


def test_every_fast_downward_mode_returns_a_validated_plan(planner: Planner) -> None:
    task = rearrangement(4)
    results = [plan(task, planner)]
    for mode in ("inprocess", "driver"):
        other = FastDownward(mode)
        try:
            results.append(plan(task, other))
        finally:
            other.close()
    for result in results:
        assert result.solved and result.validated and result.plan is not None
        validate(task, result.plan)
    assert {r.planner for r in results} == {
        "fast-downward",
        "fast-downward-inprocess",
        "fast-downward-driver",
    }


def test_optimal_search_finds_the_shortest_plan(planner: Planner) -> None:
    permutation = [1, 0, 3, 2, 4]
    result = plan(rearrangement(5, permutation), planner, optimal=True)
    assert result.plan is not None and len(result.plan) == optimal_length(permutation) == 6


def test_unsolvable_task_is_reported_not_raised(planner: Planner, vocab: Vocabulary) -> None:
    result = plan(impossible_rearrangement(3), planner)
    assert result.outcome is Outcome.UNSOLVABLE and result.plan is None and not result.validated


def test_a_unified_planning_engine_by_name_with_negative_preconditions(vocab: Vocabulary) -> None:
    learned = learn_operator([move_demo(), move_demo(BLUE)], vocab)  # negative literals and (= ...)
    init = scene({BLUE: "A", RED: "D"}, ("A", "D", "M"))
    objects = {RED: "block", BLUE: "block", "A": "zone", "D": "zone", "M": "zone"}
    task = Task(
        Domain("cell", vocab, (learned.operator,)),
        Problem("swap", "cell", objects, init, (pos("at", RED, "A"), pos("at", BLUE, "D"))),
    )
    engine = make_planner("pyperplan")
    try:
        result = plan(task, engine, timeout=30)
    finally:
        engine.close()
    assert result.solved and result.validated and result.planner == "pyperplan"
    assert result.plan is not None and len(result.plan) == 3


def test_an_engine_that_ignores_timeouts_is_still_bounded() -> None:
    # Relaxed-reachable but impossible: pyperplan must exhaust ~360k states, far beyond 0.5 s.
    impossible = impossible_rearrangement(8)
    engine = make_planner("pyperplan")
    try:
        result = plan(impossible, engine, timeout=0.5)
        assert result.outcome is Outcome.TIMEOUT and "did not finish within 0.5 s" in result.log
        # The killed helper is replaced on the next call.
        assert plan(rearrangement(2), engine, timeout=30).solved
    finally:
        engine.close()


def test_fast_downward_timeout_and_recovery(planner: Planner) -> None:
    assert plan(rearrangement(30), planner, timeout=0.05).outcome is Outcome.TIMEOUT
    assert plan(rearrangement(3), planner).solved


def test_unknown_engine_lists_the_known_ones() -> None:
    engine = make_planner("no-such-planner")
    try:
        with pytest.raises(
            PlanningError, match="unknown planner 'no-such-planner'.*fast-downward.*pyperplan"
        ):
            plan(rearrangement(2), engine)
    finally:
        engine.close()


def test_planners_print_nothing_on_stdout(
    planner: Planner, capfd: pytest.CaptureFixture[str]
) -> None:
    plan(rearrangement(3), planner)
    engine = make_planner("pyperplan")
    try:
        plan(rearrangement(3), engine, timeout=30)
    finally:
        engine.close()
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_validation_rejects_a_wrong_plan() -> None:
    task = rearrangement(2)
    with pytest.raises(PlanningError, match="not applicable"):
        validate(task, Plan((("moveObject", ("b0", "z0", "z1")),)))
    with pytest.raises(PlanningError, match="does not reach the goal"):
        validate(task, Plan((("moveObject", ("b0", "z0", "z2")),)))


def test_plan_names_are_mapped_back_to_the_models_spelling(planner: Planner) -> None:
    result = plan(rearrangement(2), planner)
    assert result.plan is not None
    assert all(name == "moveObject" for name, _ in result.plan.steps)
    assert result.plan.ipc().startswith("(moveObject ")


def test_a_call_interrupted_between_request_and_reply_does_not_poison_the_next(
    planner: Planner, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert isinstance(planner, FastDownward)
    planner.warm_up()  # the helper, not this process, translates

    def interrupted(*args: object) -> None:
        raise KeyboardInterrupt  # Ctrl-C after the request went out, before the reply came

    with monkeypatch.context() as patch:
        patch.setattr(worker.select, "select", interrupted)
        with pytest.raises(KeyboardInterrupt):
            plan(rearrangement(3), planner)
    result = plan(rearrangement(3), planner)
    assert result.solved and result.plan is not None and len(result.plan) == 4


def test_a_timeout_must_be_positive(planner: Planner) -> None:
    for timeout in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="positive number of seconds"):
            plan(rearrangement(3), planner, timeout=timeout)
