from __future__ import annotations

from demoplan.diagnosis import SuggestionKind, diagnose, explain, relaxed_reachability
from demoplan.induction import Policy, RemovePrecondition, learn_operator
from demoplan.world import Atom, Domain, Problem, Task, Vocabulary, neg, pos
from helpers import BLUE, RED, impossible_rearrangement, move_demo, rearrangement, scene


def test_a_step_that_worked_only_reports_unlearned_side_effects(vocab: Vocabulary) -> None:
    demo = move_demo()
    op = learn_operator([demo], vocab, policy=Policy.CHANGED).operator  # all lifted, naive
    before = scene({BLUE: "D"}, ("A", "D"))
    ground = op.ground([BLUE, "D", "A"])
    observed = scene({BLUE: "A"}, ("A", "D"))
    d = diagnose(
        op,
        (BLUE, "D", "A"),
        before,
        ground.apply(before),
        observed,
        [demo],
        vocab,
        {BLUE: "block", "A": "zone", "D": "zone"},
    )
    assert not d.failed
    assert {s.kind for s in d.suggestions} == {SuggestionKind.MISSING_EFFECT}
    assert {s.sentence for s in d.suggestions} == {"zone ?from is empty", "zone ?to is not empty"}
    assert (
        d.lines()[0]
        == "(moveObject blue_block D A) worked; it also changed what the model does not predict:"
    )


def test_a_failed_step_says_its_blocks_with_their_size_words(vocab: Vocabulary) -> None:
    demo = move_demo()
    op = learn_operator([demo], vocab, policy=Policy.CHANGED).operator
    before = scene({BLUE: "D"}, ("A", "D"))
    ground = op.ground([BLUE, "D", "A"])
    objects = {BLUE: "block", "A": "zone", "D": "zone"}
    args = (op, (BLUE, "D", "A"), before, ground.apply(before), before, [demo], vocab, objects)
    d = diagnose(*args, words={BLUE: "big"})
    assert d.failed and d.expected_not_observed == ("the big blue block is on zone A",)
    assert diagnose(*args).expected_not_observed == ("the blue block is on zone A",)


def test_over_specific_colour_precondition_is_proposed_for_removal(vocab: Vocabulary) -> None:
    demo = move_demo()
    op = learn_operator([demo], vocab).operator
    before = scene({RED: "D", BLUE: "A"}, ("A", "D", "M"))
    ground = op.ground([RED, "D", "M"])
    observed = before  # nothing happened: the block slipped
    d = diagnose(
        op,
        (RED, "D", "M"),
        before,
        ground.apply(before),
        observed,
        [demo],
        vocab,
        {RED: "block", BLUE: "block", "A": "zone", "D": "zone", "M": "zone"},
    )
    assert d.failed
    over = [s for s in d.suggestions if s.kind is SuggestionKind.OVER_SPECIFIC]
    assert [s.sentence for s in over] == ["the block is clear", "the block is red"]
    assert over[1].edit == RemovePrecondition(pos("red", "?obj"))
    wrong = [s for s in d.suggestions if s.kind is SuggestionKind.WRONG_EFFECT]
    assert wrong and all("likelier cause" in s.reason for s in wrong)


def test_suggestions_apply_with_one_call(vocab: Vocabulary) -> None:
    demo = move_demo()
    op = learn_operator([demo], vocab, policy=Policy.CHANGED, lift=("obj",)).operator
    before = scene({BLUE: "A", RED: "D"}, ("A", "D"))
    observed = scene({BLUE: "A"}, ("A", "D"), stacked={RED: BLUE})
    d = diagnose(
        op,
        (RED,),
        before,
        op.ground([RED]).apply(before),
        observed,
        [demo],
        vocab,
        {RED: "block", BLUE: "block", "A": "zone", "D": "zone"},
    )
    for suggestion in d.suggestions:
        changed = suggestion.edit.apply(op)
        assert changed != op


def test_relaxed_reachability_handles_negative_preconditions(vocab: Vocabulary) -> None:
    task = rearrangement(2)
    reach = relaxed_reachability(task)
    assert Atom("at", ("b0", "z2")) in reach.true
    assert reach.possible(neg("empty", "z2"))  # a reachable action fills the buffer
    assert not reach.possible(pos("held", "b0"))


def test_explanation_of_a_negative_goal(vocab: Vocabulary) -> None:
    op = learn_operator([move_demo()], vocab, policy=Policy.CHANGED, lift=()).operator
    init = scene({RED: "A"}, ("A", "D"))
    domain = Domain("cell", vocab, (op,), {RED: "block", "A": "zone", "D": "zone"})
    task = Task(domain, Problem("p", "cell", {}, init, (neg("red", RED),)))
    lines = explain(task).lines()
    assert lines == [
        "'the red block is not red' can never be made true:",
        "  - no taught action makes anything 'red' false",
    ]


def test_explanation_when_goals_interfere(vocab: Vocabulary) -> None:
    explanation = explain(impossible_rearrangement(2))
    assert explanation.interference and not explanation.unreachable
    assert "not all of them together" in explanation.lines()[0]
