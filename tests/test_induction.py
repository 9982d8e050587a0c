from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from demoplan.errors import LearningError, ModelError
from demoplan.induction import (
    AddEffect,
    AddPrecondition,
    Demonstration,
    EditHistory,
    Lift,
    Policy,
    RemoveEffect,
    RemovePrecondition,
    Rename,
    Unlift,
    learn_operator,
    proposals,
)
from demoplan.induction.evidence import Support
from demoplan.world import Atom, Vocabulary, neg, pos
from helpers import BLUE, RED, move_demo, scene


def strs(literals: object) -> set[str]:
    return {str(x) for x in literals}  # type: ignore[attr-defined]


def test_changed_policy_reproduces_the_papers_naive_model(vocab: Vocabulary) -> None:
    learned = learn_operator([move_demo()], vocab, policy=Policy.CHANGED, lift=())
    op = learned.operator
    assert op.params == ()
    assert strs(op.preconditions) == {"(at red_block D)"}
    assert strs(op.add) == {"(at red_block A)"}
    # The delete the paper's Program 1 forgets:
    assert strs(op.delete) == {"(at red_block D)"}
    assert dict(learned.constants) == {"red_block": "block", "D": "zone", "A": "zone"}
    assert any(
        "(empty D) became true" in n and "not about the manipulated object" in n
        for n in learned.notes
    )


def test_changed_policy_without_a_manipulated_object_uses_every_change(vocab: Vocabulary) -> None:
    demo = move_demo()
    anonymous = Demonstration(demo.action, demo.roles, demo.objects, demo.pre, demo.post)
    op = learn_operator([anonymous], vocab, policy=Policy.CHANGED).operator
    assert strs(op.preconditions) == {"(at ?obj ?from)", "(empty ?to)"}
    assert strs(op.add) == {"(at ?obj ?to)", "(empty ?from)"}
    assert strs(op.delete) == {"(at ?obj ?from)", "(empty ?to)"}


def test_conservative_policy_keeps_every_literal_that_held(vocab: Vocabulary) -> None:
    op = learn_operator([move_demo()], vocab, policy=Policy.CONSERVATIVE).operator
    pre = strs(op.preconditions)
    assert {"(at ?obj ?from)", "(empty ?to)", "(red ?obj)", "(clear ?obj)"} <= pre
    assert {"(not (empty ?from))", "(not (blue ?obj))", "(not (at ?obj ?to))"} <= pre
    assert "(not (= ?from ?to))" in pre
    assert strs(op.add) == {"(at ?obj ?to)", "(empty ?from)"}
    assert strs(op.delete) == {"(at ?obj ?from)", "(empty ?to)"}


def test_two_colours_demonstrated_say_the_colour_does_not_matter(vocab: Vocabulary) -> None:
    learned = learn_operator([move_demo(), move_demo(BLUE)], vocab, policy=Policy.CONSERVATIVE)
    pre = strs(learned.operator.preconditions)
    colours = {p.name for p in vocab.predicates.values() if p.family == "colour"}
    assert not [x for x in learned.operator.preconditions if x.atom.predicate in colours], pre
    # Everything else that held in both stays a condition.
    assert {"(at ?obj ?from)", "(empty ?to)", "(clear ?obj)", "(not (empty ?from))"} <= pre
    assert "the colour of ?obj does not matter: the demonstrations showed blue and red" in (
        learned.notes
    )
    # A green block, never demonstrated, can now be moved: one step, the colour unasked.
    green = learned.operator.ground(["green_block", "D", "A"])
    assert green.applicable(scene({"green_block": "D"}, ("A", "D")) | {pos("green", "green_block")})


def test_one_colour_demonstrated_twice_keeps_the_colour_conditions(vocab: Vocabulary) -> None:
    op = learn_operator([move_demo(), move_demo(source="A", target="D")], vocab).operator
    pre = strs(op.preconditions)
    assert {"(red ?obj)", "(not (green ?obj))", "(not (blue ?obj))"} <= pre


def test_conservative_without_negative_preconditions_learns_positive_only(
    vocab: Vocabulary,
) -> None:
    op = learn_operator([move_demo()], vocab, negative_preconditions=False, equality=False).operator
    assert all(lit.positive for lit in op.preconditions)
    assert strs(op.preconditions) == {
        "(at ?obj ?from)",
        "(empty ?to)",
        "(red ?obj)",
        "(clear ?obj)",
    }


def test_repeated_arguments_keep_delete_effects_that_are_re_added(vocab: Vocabulary) -> None:
    moved = move_demo()
    stay = Demonstration(
        "moveObject",
        ((("obj", RED)), ("from", "D"), ("to", "D")),
        moved.objects,
        moved.pre,
        moved.pre,
    )
    op = learn_operator([moved, stay], vocab, equality=False).operator
    assert Atom("at", ("?obj", "?from")) in op.delete
    assert op.ground([RED, "D", "D"]).apply(moved.pre) == moved.pre


def test_several_demonstrations_refine_by_intersection(vocab: Vocabulary) -> None:
    demos = [move_demo(RED), move_demo(BLUE)]
    op = learn_operator(demos, vocab, lift=("obj",)).operator
    pre = strs(op.preconditions)
    assert "(red ?obj)" not in pre and "(not (red ?obj))" not in pre
    assert "(not (held ?obj))" in pre  # never contradicted
    assert {"(at ?obj D)", "(empty A)"} <= pre


def test_a_kept_role_must_be_the_same_object_in_every_demonstration(vocab: Vocabulary) -> None:
    with pytest.raises(LearningError, match="role 'obj' .* lift it"):
        learn_operator([move_demo(RED), move_demo(BLUE)], vocab, lift=("from", "to"))


def test_lifting_an_unknown_role_is_refused(vocab: Vocabulary) -> None:
    with pytest.raises(LearningError, match="cannot lift \\['colour'\\]"):
        learn_operator([move_demo()], vocab, lift=("colour",))


def test_failed_transitions_add_a_distinguishing_precondition_to_the_naive_model(
    vocab: Vocabulary,
) -> None:
    ok = move_demo()
    blocked = scene({RED: "D", BLUE: "A"}, ("A", "D"))
    failure = Demonstration(
        "moveObject",
        ok.roles,
        {**ok.objects, BLUE: "block"},
        blocked,
        blocked,
        succeeded=False,
        manipulated="obj",
    )
    naive = learn_operator([ok], vocab, policy=Policy.CHANGED).operator
    assert naive.ground([RED, "D", "A"]).applicable(blocked)
    learned = learn_operator([ok, failure], vocab, policy=Policy.CHANGED)
    assert not learned.operator.ground([RED, "D", "A"]).applicable(blocked)
    assert strs(learned.operator.preconditions) == {"(at ?obj ?from)", "(empty ?to)"}
    assert any("failed: added precondition (empty ?to)" in n for n in learned.notes)
    # The conservative model already excluded that state: the failure changes nothing.
    safe = learn_operator([ok], vocab).operator
    assert learn_operator([ok, failure], vocab).operator == safe


def test_no_successful_demonstration_is_a_learning_error(vocab: Vocabulary) -> None:
    demo = move_demo()
    failed = Demonstration(
        demo.action, demo.roles, demo.objects, demo.pre, demo.pre, succeeded=False
    )
    with pytest.raises(LearningError, match="no successful demonstration"):
        learn_operator([failed], vocab)


def test_proposals_list_the_vocabulary_with_support(vocab: Vocabulary) -> None:
    demos = [move_demo(RED), move_demo(BLUE)]
    learned = learn_operator(demos, vocab, policy=Policy.CHANGED, lift=("obj",))
    props = {p.sentence: p for p in proposals(learned.operator, demos, vocab, learned.constants)}
    assert props["zone A is empty"].support is Support.ALL
    assert props["zone A is empty"].used_as == ""
    assert props["the block is on zone D"].used_as == "precondition"
    assert props["the block is red"].support is Support.SOME
    assert props["the block is on zone A"].support is Support.NONE
    assert props["the block is on zone A"].used_as == "effect"
    assert props["zone A is not empty"].support is Support.NONE


def test_edits_return_new_operators_and_history_undoes(vocab: Vocabulary) -> None:
    op = learn_operator([move_demo()], vocab, policy=Policy.CHANGED, lift=()).operator
    history = EditHistory(op)
    history = history.apply(Lift(RED, "obj", "block"))
    history = history.apply(AddPrecondition(pos("empty", "A")))
    history = history.apply(AddEffect(neg("empty", "A")))
    history = history.apply(Rename("move"))
    current = history.current
    assert current.name == "move" and [p.name for p in current.params] == ["obj"]
    assert "(empty A)" in strs(current.preconditions) and Atom("empty", ("A",)) in current.delete
    assert op.params == ()  # the original is untouched
    assert history.undo().undo().current.delete == frozenset({Atom("at", ("?obj", "D"))})
    assert history.undo().undo().undo().undo().current == op
    with pytest.raises(ModelError, match="nothing to undo"):
        EditHistory(op).undo()


def test_edits_refuse_what_does_not_apply(vocab: Vocabulary) -> None:
    op = learn_operator([move_demo()], vocab).operator
    with pytest.raises(ModelError, match="has no precondition"):
        RemovePrecondition(pos("empty", "A")).apply(op)
    with pytest.raises(ModelError, match="has no effect"):
        RemoveEffect(pos("empty", "?to")).apply(op)
    with pytest.raises(ModelError, match="not a parameter"):
        AddPrecondition(pos("empty", "?nowhere")).apply(op)
    with pytest.raises(ModelError, match="does not mention 'M'"):
        Lift("M", "via", "zone").apply(op)
    with pytest.raises(ModelError, match="refuse|no parameter"):
        Unlift("colour", RED).apply(op)
    unlifted = Unlift("to", "A").apply(op)
    assert "(empty A)" in strs(unlifted.preconditions)
    with pytest.raises(ModelError):
        EditHistory(op).apply(RemovePrecondition(pos("nothing", "A")))


ZONES = ("A", "B", "C", "D")
COLOURS = ("red", "blue", "green")


@st.composite
def random_moves(draw: st.DrawFn) -> list[Demonstration]:
    """Random single-block-per-zone scenes and one legal move in each."""
    demos = []
    for _ in range(draw(st.integers(1, 4))):
        n = draw(st.integers(1, 3))
        zones = draw(st.permutations(ZONES))
        blocks = {f"{draw(st.sampled_from(COLOURS))}_{i}": zones[i] for i in range(n)}
        block = draw(st.sampled_from(sorted(blocks)))
        target = zones[n]  # a free zone
        before = scene(blocks, ZONES)
        after = scene({**blocks, block: target}, ZONES)
        objects = {**{b: "block" for b in blocks}, **{z: "zone" for z in ZONES}}
        roles = (("obj", block), ("from", blocks[block]), ("to", target))
        demos.append(Demonstration("moveObject", roles, objects, before, after, manipulated="obj"))
    return demos


@settings(max_examples=60, deadline=None)
@given(random_moves())
def test_conservative_model_reproduces_and_never_contradicts_demonstrations(
    demos: list[Demonstration],
) -> None:
    """Safety invariant: the learned operator applies in every demonstration's pre-state, predicts
    exactly its post-state, and its preconditions held in each of them."""
    from demoplan.world import cell_vocabulary

    vocab = cell_vocabulary(COLOURS)
    op = learn_operator(demos, vocab).operator
    for demo in demos:
        ground = op.ground([o for _, o in demo.roles])
        assert ground.applicable(demo.pre)
        assert ground.apply(demo.pre) == demo.post
