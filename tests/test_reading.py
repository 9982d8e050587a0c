"""Sentences in, literals out: every sentence the system prints is one it reads."""

from __future__ import annotations

import pytest

from demoplan.errors import DemoplanError, UnknownNameError
from demoplan.world import Vocabulary, cell_vocabulary, neg, pos
from demoplan.world.language import literal_sentence
from demoplan.world.model import Literal, candidate_atoms
from demoplan.world.reading import SentenceReader, UnknownSentenceError

CELL = {"red_block": "block", "blue_block": "block", "A": "zone", "D": "zone", "M": "zone"}
ROLES = {"?obj": "block", "?from": "zone", "?to": "zone"}


@pytest.mark.parametrize("terms", [CELL, ROLES, {**ROLES, "red_block": "block"}])
def test_every_printed_sentence_reads_back_as_its_literal(terms: dict[str, str]) -> None:
    vocabulary = cell_vocabulary()
    reader = SentenceReader(vocabulary, terms, equality=True)
    literals = [
        Literal(atom, positive)
        for atom in candidate_atoms(vocabulary, terms)
        for positive in (True, False)
    ]
    read = 0
    for lit in literals:
        text = literal_sentence(lit, terms, vocabulary)
        same = [x for x in literals if literal_sentence(x, terms, vocabulary) == text]
        if len(same) > 1:
            with pytest.raises(DemoplanError, match="can mean"):
                reader.literal(text)
            continue
        assert reader.literal(text) == lit, text
        read += 1
    assert read > 0.9 * len(literals)


def test_a_goal_of_several_sentences_in_the_persons_words(vocab: Vocabulary) -> None:
    reader = SentenceReader(vocab, CELL)
    assert reader.literals("the red block is on zone A and the blue block is on zone D") == (
        pos("at", "red_block", "A"),
        pos("at", "blue_block", "D"),
    )
    # Case, commas, semicolons, a full stop and one fact per line all read the same.
    assert reader.literals(
        "The red block is on zone a, zone M is empty;\nzone D is not empty."
    ) == (
        pos("at", "red_block", "A"),
        pos("empty", "M"),
        neg("empty", "D"),
    )


def test_pddl_atoms_read_too_in_any_case(vocab: Vocabulary) -> None:
    reader = SentenceReader(vocab, CELL)
    assert reader.literals("(AT red_block a) (not (empty D))") == (
        pos("at", "red_block", "A"),
        neg("empty", "D"),
    )
    with pytest.raises(UnknownNameError, match="unknown object 'q'"):
        reader.literal("(at red_block q)")


def test_an_unknown_word_gets_the_closest_known_sentences(vocab: Vocabulary) -> None:
    reader = SentenceReader(vocab, CELL)
    with pytest.raises(UnknownSentenceError) as raised:
        reader.literals("the red block is on zone A and the blue blok is on zone D")
    assert raised.value.text == "the blue blok is on zone D"
    assert "unknown: 'blok'" in str(raised.value)
    assert raised.value.suggestions[0] == "the blue block is on zone D"
    with pytest.raises(DemoplanError, match="no fact given"):
        reader.literals("  ")


def test_lifted_sentences_name_the_roles(vocab: Vocabulary) -> None:
    reader = SentenceReader(vocab, ROLES, equality=True)
    assert reader.literal("zone ?to is empty") == pos("empty", "?to")
    assert reader.literal("the block is not on zone ?to") == neg("at", "?obj", "?to")
    assert reader.literal("zone ?from is not the same as zone ?to") == neg("=", "?from", "?to")
    with pytest.raises(UnknownSentenceError, match="did you mean 'zone \\?to is empty'"):
        reader.literal("zone to is empty")
