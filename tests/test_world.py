from __future__ import annotations

import json

import pytest

from demoplan.errors import ModelError, UnknownNameError
from demoplan.induction import Demonstration
from demoplan.world import (
    Atom,
    Domain,
    Operator,
    Param,
    Predicate,
    Problem,
    Task,
    TypeDef,
    Vocabulary,
    cell_vocabulary,
    neg,
    pos,
    simulate,
    state,
)
from demoplan.world.language import literal_sentence, negate, operator_sentences, sentence
from demoplan.world.serialize import (
    operator_from_json,
    operator_to_json,
    state_from_json,
    state_to_json,
    vocabulary_from_json,
    vocabulary_to_json,
)
from helpers import MOVE_OBJECT, move_demo

OBJECTS = {"red_block": "block", "blue_block": "block", "A": "zone", "D": "zone"}
MOVE = MOVE_OBJECT


def test_sentences_use_templates_and_object_phrases(vocab: Vocabulary) -> None:
    assert sentence(Atom("at", ("red_block", "A")), OBJECTS, vocab) == "the red block is on zone A"
    assert sentence(Atom("empty", ("A",)), OBJECTS, vocab) == "zone A is empty"
    assert sentence(Atom("red", ("red_block",)), OBJECTS, vocab) == "the red block is red"
    assert sentence(Atom("on", ("red_block", "blue_block")), OBJECTS, vocab) == (
        "the red block is on the blue block"
    )
    assert literal_sentence(neg("empty", "A"), OBJECTS, vocab) == "zone A is not empty"
    assert negate("nothing happens") == "it is not the case that nothing happens"


def test_lifted_sentences_name_parameters_only_when_ambiguous(vocab: Vocabulary) -> None:
    pre, eff = operator_sentences(MOVE, vocab, {})
    assert pre == ["the block is on zone ?from", "zone ?to is empty"]
    assert "zone ?from is empty" in eff and "the block is not on zone ?from" in eff


def test_apply_is_delete_then_add_and_applicability_is_a_subset_test() -> None:
    ga = MOVE.ground(["red_block", "D", "A"])
    s = state(("at", "red_block", "D"), ("empty", "A"))
    assert ga.applicable(s)
    assert ga.apply(s) == state(("at", "red_block", "A"), ("empty", "D"))
    assert not ga.applicable(state(("at", "red_block", "D")))
    assert [str(lit) for lit in ga.failed_preconditions(state(("at", "red_block", "D")))] == [
        "(empty A)"
    ]


def test_inequality_preconditions_are_static() -> None:
    op = Operator("go", (Param("a", "zone"), Param("b", "zone")), frozenset({neg("=", "?a", "?b")}))
    assert not op.ground(["A", "A"]).applicable(frozenset())
    assert op.ground(["A", "D"]).applicable(frozenset())


def test_simulate_names_the_failing_step_and_precondition(vocab: Vocabulary) -> None:
    domain = Domain("cell", vocab, (MOVE,))
    problem = Problem(
        "p",
        "cell",
        OBJECTS,
        state(("at", "red_block", "D"), ("empty", "A")),
        (pos("at", "red_block", "A"),),
    )
    task = Task(domain, problem)
    states = simulate(task, [("moveObject", ("red_block", "D", "A"))])
    assert task.goal_reached(states[-1])
    with pytest.raises(
        ModelError, match=r"step 2 .* \(at red_block D\), \(empty A\) does not hold"
    ):
        simulate(task, [("moveObject", ("red_block", "D", "A"))] * 2)


def test_a_type_named_object_is_refused() -> None:
    with pytest.raises(ModelError, match="root type"):
        TypeDef("object")


def test_unknown_names_list_the_known_ones(vocab: Vocabulary) -> None:
    domain = Domain("cell", vocab, (MOVE,))
    bad_goal = Problem("p", "cell", OBJECTS, frozenset(), (pos("at", "green_block", "A"),))
    with pytest.raises(
        UnknownNameError, match="unknown object 'green_block'.*known: A, D, blue_block"
    ):
        Task(domain, bad_goal)
    bad_predicate = Problem("p", "cell", OBJECTS, frozenset(), (pos("onn", "red_block", "A"),))
    with pytest.raises(UnknownNameError, match="unknown predicate 'onn'.*known: at, blue, clear"):
        Task(domain, bad_predicate)


def test_atoms_are_type_checked(vocab: Vocabulary) -> None:
    with pytest.raises(ModelError, match="'A' is a zone, but 'at' expects a block"):
        vocab.check_atom(Atom("at", ("A", "A")), OBJECTS)
    with pytest.raises(ModelError, match="takes 2 argument"):
        vocab.check_atom(Atom("at", ("red_block",)), OBJECTS)


def test_templates_must_name_parameters() -> None:
    with pytest.raises(ModelError, match="names '{x}'"):
        Predicate("p", (Param("b", "block"),), "{x} is p")


def test_users_can_add_predicates_and_types() -> None:
    vocab = (
        cell_vocabulary()
        .with_types(TypeDef("tray", phrase="tray {name}"))
        .with_predicates(
            Predicate("in", (Param("b", "block"), Param("t", "tray")), "{b} is in {t}")
        )
    )
    assert sentence(
        Atom("in", ("red_block", "T1")), {"red_block": "block", "T1": "tray"}, vocab
    ) == ("the red block is in tray T1")


def test_type_hierarchy() -> None:
    vocab = Vocabulary.of([TypeDef("thing"), TypeDef("block", "thing")], [])
    assert vocab.is_subtype("block", "thing") and not vocab.is_subtype("thing", "block")
    with pytest.raises(UnknownNameError):
        Vocabulary.of([TypeDef("block", "missing")], [])


def test_json_round_trips(vocab: Vocabulary) -> None:
    s = state(("at", "red_block", "D"), ("empty", "A"))
    assert state_from_json(json.loads(json.dumps(state_to_json(s)))) == s
    assert vocabulary_from_json(json.loads(json.dumps(vocabulary_to_json(vocab)))) == vocab
    assert operator_from_json(json.loads(json.dumps(operator_to_json(MOVE)))) == MOVE
    demo = move_demo()
    assert Demonstration.from_json(json.loads(json.dumps(demo.to_json()))) == demo


def test_malformed_json_is_a_clear_error() -> None:
    with pytest.raises(ModelError, match="an atom is a list of strings"):
        state_from_json([["at", 3]])
    with pytest.raises(ModelError, match="a demonstration needs 'action'"):
        Demonstration.from_json({"roles": []})


def test_the_symbolic_core_imports_no_simulator() -> None:
    import subprocess
    import sys

    code = (
        "import sys, demoplan.cli, demoplan.study.paper, demoplan.diagnosis, demoplan.planning;"
        "heavy = [m for m in ('mujoco', 'mink', 'cv2', 'unified_planning') if m in sys.modules];"
        "print(heavy); sys.exit(1 if heavy else 0)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_type_table_agrees_with_the_hierarchy() -> None:
    vocab = Vocabulary.of(
        [TypeDef("thing"), TypeDef("block", "thing"), TypeDef("zone")],
        [Predicate("on", (Param("x", "thing"), Param("z", "zone")))],
    )
    assert vocab.ancestors("block") == ("block", "thing", "object")
    assert vocab.accepted_types("on") == (frozenset({"thing", "block"}), frozenset({"zone"}))
    assert vocab.accepted_types("nope") is None
    vocab.check_atom(Atom("on", ("b", "z")), {"b": "block", "z": "zone"})
    with pytest.raises(ModelError, match="'z' is a zone, but 'on' expects a thing there"):
        vocab.check_atom(Atom("on", ("z", "z")), {"z": "zone"})
    with pytest.raises(UnknownNameError):
        vocab.check_atom(Atom("on", ("b", "q")), {"b": "block"})


def test_values_made_checked_are_checked_again_once_changed(vocab: Vocabulary) -> None:
    from demoplan.pddl import domain_to_pddl, read_domain_text

    domain = read_domain_text(domain_to_pddl(Domain("cell", vocab, (MOVE,))))  # checked=True
    wrong = Operator("wrong", (), add=frozenset({Atom("nope", ())}))
    with pytest.raises(UnknownNameError, match="nope"):
        domain.with_operator(wrong)
    problem = Problem("p", "cell", OBJECTS, frozenset({Atom("at", ("A", "red_block"))}), ())
    with pytest.raises(ModelError, match="'A' is a zone, but 'at' expects a block"):
        Task(domain, problem)  # unless made with checked=True, as the problem reader does
