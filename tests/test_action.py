"""A taught action: changes kept in role form, undo and redo, relearning from new demonstrations."""

from __future__ import annotations

import pytest

from demoplan.errors import DemoplanError, LearningError, ModelError
from demoplan.induction import (
    AddEffect,
    AddPrecondition,
    Policy,
    RemovePrecondition,
    Rename,
)
from demoplan.induction.action import (
    Generalise,
    Specialise,
    TaughtAction,
    change_from_json,
    change_to_json,
)
from demoplan.world import Vocabulary, neg, pos
from helpers import BLUE, move_demo


def test_a_condition_added_before_generalising_follows_the_role(vocab: Vocabulary) -> None:
    action = TaughtAction("moveObject", (move_demo(),))
    action = action.change(AddPrecondition(pos("empty", "A")), vocab)
    # Kept as a condition on the role, not on zone A ...
    assert action.changes[0] == AddPrecondition(pos("empty", "?to"))
    assert pos("empty", "A") in action.operator(vocab).preconditions
    # ... so it is still there, lifted, once the role is any zone.
    action = action.change(Generalise("to"), vocab)
    op = action.operator(vocab)
    assert [p.name for p in op.params] == ["to"]
    assert (
        pos("empty", "?to") in op.preconditions and pos("at", "red_block", "D") in op.preconditions
    )


def test_changes_survive_another_demonstration(vocab: Vocabulary) -> None:
    action = TaughtAction("moveObject", (move_demo(),), generalised=frozenset({"obj", "to"}))
    action = action.change(AddEffect(pos("empty", "D")), vocab)
    again = action.with_demonstration(move_demo(BLUE, "D", "M", zones=("A", "D", "M")))
    op = again.operator(vocab)
    assert len(again.demonstrations) == 2 and pos("empty", "D") in op.effects()
    assert not again.model(vocab).skipped


def test_undo_and_redo_walk_the_history(vocab: Vocabulary) -> None:
    taught = TaughtAction("moveObject", (move_demo(),))
    first = taught.change(Generalise("obj"), vocab)
    second = first.change(AddPrecondition(pos("empty", "A")), vocab)
    undone, change = second.undo()
    assert change == AddPrecondition(pos("empty", "?to"))
    assert undone.operator(vocab) == first.operator(vocab) and undone.undone == (change,)
    redone, again = undone.redo()
    assert again == change and redone.operator(vocab) == second.operator(vocab)
    # A new change after an undo forgets what was undone.
    other = undone.change(Rename("move"), vocab)
    assert other.undone == () and other.current_name == "move"
    with pytest.raises(ModelError, match="nothing to redo"):
        other.redo()
    with pytest.raises(ModelError, match="nothing to undo"):
        taught.undo()


def test_changes_that_do_not_apply_are_refused_with_the_reason(vocab: Vocabulary) -> None:
    action = TaughtAction("moveObject", (move_demo(),))
    with pytest.raises(ModelError, match="like that already"):
        action.change(AddPrecondition(pos("at", "red_block", "D")), vocab)
    with pytest.raises(ModelError, match="has no precondition"):
        action.change(RemovePrecondition(pos("empty", "A")), vocab)
    with pytest.raises(ModelError, match="no role 'block'; its roles are obj, from, to"):
        action.change(Generalise("block"), vocab)
    with pytest.raises(ModelError, match="already fixed"):
        action.change(Specialise("obj"), vocab)
    both = TaughtAction(
        "moveObject", (move_demo(), move_demo(BLUE)), generalised=frozenset({"obj"})
    )
    with pytest.raises(LearningError, match="in different demonstrations"):
        both.change(Specialise("obj"), vocab)


def test_a_demonstration_of_another_kind_is_refused(vocab: Vocabulary) -> None:
    action = TaughtAction("moveObject", (move_demo(),))
    stacked = move_demo(BLUE, "D", "A")
    off_a_block = type(stacked)(
        "moveObject",
        (("obj", BLUE), ("from", "red_block"), ("to", "A")),
        {BLUE: "block", "red_block": "block", "A": "zone"},
        stacked.pre,
        stacked.post,
    )
    with pytest.raises(LearningError, match="teach it as an action of its own"):
        action.with_demonstration(off_a_block)


def test_the_conservative_policy_generalises_by_relearning(vocab: Vocabulary) -> None:
    action = TaughtAction("moveObject", (move_demo(),), Policy.CONSERVATIVE)
    lifted = action.change(Generalise("from"), vocab).change(Generalise("to"), vocab)
    op = lifted.operator(vocab)
    # Relearning (not substituting) finds the inequality between the two zones.
    assert neg("=", "?from", "?to") in op.preconditions
    assert pos("empty", "?to") in op.preconditions


@pytest.mark.parametrize(
    "change",
    [
        Generalise("obj"),
        Specialise("to"),
        Rename("moveBlock"),
        AddPrecondition(pos("empty", "?to")),
        RemovePrecondition(neg("empty", "?from")),
        AddEffect(neg("empty", "?to")),
    ],
)
def test_changes_round_trip_through_json(change: object) -> None:
    assert change_from_json(change_to_json(change)) == change  # type: ignore[arg-type]


def test_an_unknown_change_kind_is_a_clear_error() -> None:
    with pytest.raises(DemoplanError, match="unknown change kind 'teleport'"):
        change_from_json({"kind": "teleport"})
