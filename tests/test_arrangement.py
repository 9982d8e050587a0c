"""The studio's goal view: what a person's drops make of the arrangement."""

from __future__ import annotations

from demoplan.scene import load_scene
from demoplan.studio.arrangement import Arrangement
from demoplan.world.model import Atom


def test_a_block_pulled_out_of_a_stack_leaves_the_rest_standing() -> None:
    zones = ("A", "B")
    arranged = Arrangement().drop("red", "A").drop("blue", "A").drop("green", "A")
    assert arranged.goal() == {"red": "A", "blue": "red", "green": "blue"}
    assert arranged.heights(zones) == {"red": ("A", 0), "blue": ("A", 1), "green": ("A", 2)}
    moved = arranged.drop("blue", "B")
    assert moved.goal() == {"red": "A", "green": "red", "blue": "B"}
    assert moved.drop("red", None).goal() == {"green": "A", "blue": "B"}
    # Put back on its own zone, a block goes on top of what stands there.
    assert arranged.drop("red", "A").goal() == {"blue": "A", "green": "blue", "red": "green"}


def test_an_arrangement_read_from_a_state() -> None:
    state = {Atom("at", ("red", "D")), Atom("on", ("blue", "red")), Atom("empty", ("A",))}
    arranged = Arrangement.from_state(state, ["red", "blue", "green"])
    assert arranged.goal() == {"blue": "red", "red": "D"}
    assert arranged.sentences(load_scene()) == ["the blue is on the red", "the red is on zone D"]
