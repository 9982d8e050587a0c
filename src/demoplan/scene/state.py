"""The symbolic state a scene file describes: where its blocks stand, as atoms."""

from __future__ import annotations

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
    """The symbolic objects of a scene: its blocks and zones, with their types. A block's type
    is its shape's, a kind of block (a slab, a roof, a disc), or `block` for a cube, the cell's
    plain block."""
    return {
        **{b.name: "block" if b.shape is Shape.CUBE else b.shape.value for b in scene.blocks},
        **{z.name: "zone" for z in scene.zones},
    }
