"""The default vocabulary of the block-and-zone work cell.

Blocks are named like `red_block` (read "the red block"): a block called `red` would share its
name with the colour predicate, which PDDL allows but some planners refuse.
"""

from __future__ import annotations

from demoplan.world.model import Param, Predicate, TypeDef, Vocabulary

#: Colours the work cell knows; each is a one-place predicate on blocks.
COLOURS = ("red", "blue", "green", "yellow", "orange", "purple")
#: Shapes of blocks, each a one-place predicate too (`scene.model.Shape` has their geometry).
SHAPES = ("cube", "slab", "roof", "disc")

BLOCK = TypeDef("block", phrase="the {name}", lifted="the block")
ZONE = TypeDef("zone", phrase="zone {name}", lifted="zone {name}")
#: Kinds of block by shape, typed as iRoPro types objects by their dimensions; a cube is a
#: plain `block`. A parameter learned from blocks of two kinds is a `block`.
KINDS = tuple(
    TypeDef(shape, parent="block", phrase="the {name}", lifted=f"the {shape}")
    for shape in ("slab", "roof", "disc")
)


def colour_predicate(colour: str) -> Predicate:
    return Predicate(colour, (Param("b", "block"),), "{b} is " + colour, family="colour")


def shape_predicate(shape: str) -> Predicate:
    """`(roof-shaped ?b)`: "the block is a roof". Named apart from the kinds of block (types),
    which PDDL keeps in another namespace but planners warn about."""
    article = "an" if shape[0] in "aeiou" else "a"
    return Predicate(
        shape_predicate_name(shape), (Param("b", "block"),), f"{{b}} is {article} {shape}",
        family="shape",
    )  # fmt: skip


def shape_predicate_name(shape: str) -> str:
    return f"{shape}-shaped"


def cell_vocabulary(colours: tuple[str, ...] = COLOURS) -> Vocabulary:
    """Blocks on zones, stacked blocks, empty zones, a held block, and what each block is: its
    colour, its shape, and which blocks it is smaller than."""
    return Vocabulary.of(
        [BLOCK, ZONE, *KINDS],
        [
            Predicate("at", (Param("b", "block"), Param("z", "zone")), "{b} is on {z}"),
            Predicate("empty", (Param("z", "zone"),), "{z} is empty"),
            Predicate("on", (Param("x", "block"), Param("y", "block")), "{x} is on {y}"),
            Predicate("clear", (Param("b", "block"),), "{b} is clear"),
            Predicate("held", (Param("b", "block"),), "{b} is held by the gripper"),
            *(colour_predicate(c) for c in colours),
            *(shape_predicate(s) for s in SHAPES),
            Predicate(
                "smaller",
                (Param("x", "block"), Param("y", "block")),
                "{x} is smaller than {y}",
                family="size",
            ),
        ],
    )
