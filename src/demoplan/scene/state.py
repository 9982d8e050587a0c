"""The symbolic state a scene file describes: where its blocks stand, as atoms."""

from __future__ import annotations

from collections.abc import Iterable

from demoplan.scene.model import Block, Scene, Shape
from demoplan.world.cell import COLOURS, shape_predicate_name
from demoplan.world.model import Atom, State


def attribute_atoms(block: Block, scene: Scene) -> dict[Atom, bool]:
    """What a block is, whatever it stands on: its colour and shape (each a one-place predicate,
    true for its own value and false for the others) and which blocks it is smaller than."""
    values = {Atom(colour, (block.name,)): colour == block.colour for colour in COLOURS}
    values |= {
        Atom(shape_predicate_name(shape.value), (block.name,)): shape is block.shape
        for shape in Shape
    }
    values |= {
        Atom("smaller", (block.name, other.name)): block.smaller_than(other)
        for other in scene.blocks
    }
    return values


def scene_state(scene: Scene) -> State:
    """`at` for a block on a zone, `on` for one on a block, `empty`, `clear`, and what each
    block is (colour, shape, `smaller`)."""
    atoms: set[Atom] = set()
    supports = {b.on for b in scene.blocks if b.on is not None}
    for block in scene.blocks:
        atoms |= {a for a, true in attribute_atoms(block, scene).items() if true}
        if block.on is not None:
            atoms.add(Atom("on", (block.name, block.on)))
        elif block.zone is not None:
            atoms.add(Atom("at", (block.name, block.zone)))
        if block.name not in supports:
            atoms.add(Atom("clear", (block.name,)))
    occupied = {b.zone for b in scene.blocks if b.zone is not None}
    atoms |= {Atom("empty", (z.name,)) for z in scene.zones if z.name not in occupied}
    return frozenset(atoms)


def scene_objects(scene: Scene) -> dict[str, str]:
    """The symbolic objects of a scene: its blocks and zones, with their types."""
    return {
        **{b.name: block_type(b.shape) for b in scene.blocks},
        **{z.name: "zone" for z in scene.zones},
    }


def block_type(shape: Shape) -> str:
    """A block's type is its shape's, a kind of block (a slab, a roof, a disc), or `block` for
    a cube, the cell's plain block."""
    return "block" if shape is Shape.CUBE else shape.value


def type_in(state: State, block: str) -> str:
    """A block's type by the shape a state says it has (`block` when it says none)."""
    for shape in Shape:
        if Atom(shape_predicate_name(shape.value), (block,)) in state:
            return block_type(shape)
    return "block"


def size_words(blocks: Iterable[Block]) -> dict[str, str]:
    """ "small", "big" (and "middle-sized" between) for blocks of one shape whose widths differ:
    the sentences say "the small red disc". A block alone of its shape, or of the one width of
    its shape, has no size word: there is nothing it is smaller or bigger than."""
    by_shape: dict[Shape, dict[str, float]] = {}
    for block in blocks:
        by_shape.setdefault(block.shape, {})[block.name] = block.size
    words = {}
    for widths in by_shape.values():
        sizes = sorted(set(widths.values()))
        if len(sizes) < 2:
            continue
        for name, size in widths.items():
            words[name] = (
                "small" if size == sizes[0] else "big" if size == sizes[-1] else "middle-sized"
            )
    return words
