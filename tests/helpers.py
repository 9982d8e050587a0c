"""Values the tests share: demonstrations in the paper's work cell."""

from __future__ import annotations

from collections.abc import Sequence

from demoplan.induction import Demonstration
from demoplan.study.paper import BLUE, RED
from demoplan.world import Atom, Domain, Operator, Param, Problem, State, Task, cell_vocabulary, pos

__all__ = ["BLUE", "RED"]


def scene(
    blocks: dict[str, str], zones: Sequence[str], stacked: dict[str, str] | None = None
) -> State:
    """A perceived state: `blocks` maps block → zone it sits on, `stacked` block → block below.
    Colours come from the block names; empty zones and clear blocks are derived."""
    stacked = stacked or {}
    atoms = {Atom("at", (b, z)) for b, z in blocks.items()}
    atoms |= {Atom("on", (b, below)) for b, below in stacked.items()}
    atoms |= {Atom(b.split("_")[0], (b,)) for b in [*blocks, *stacked]}
    atoms |= {Atom("empty", (z,)) for z in zones if z not in blocks.values()}
    atoms |= {Atom("clear", (b,)) for b in [*blocks, *stacked] if b not in stacked.values()}
    return frozenset(atoms)


def move_demo(
    block: str = RED,
    source: str = "D",
    target: str = "A",
    others: dict[str, str] | None = None,
    zones: tuple[str, ...] = ("A", "D"),
) -> Demonstration:
    """A demonstration of moving `block` from `source` to `target` on a free zone."""
    blocks = {**(others or {}), block: source}
    before = scene(blocks, zones)
    after = scene({**blocks, block: target}, zones)
    objects = {**{b: "block" for b in blocks}, **{z: "zone" for z in zones}}
    return Demonstration(
        "moveObject",
        (("obj", block), ("from", source), ("to", target)),
        objects,
        before,
        after,
        manipulated="obj",
    )


def rearrangement(n: int, permutation: list[int] | None = None) -> Task:
    """n blocks on zones z0..z(n-1), one free buffer zone, goal: block i on zone permutation[i]."""
    perm = permutation or [(i + 1) % n for i in range(n)]
    blocks = {f"b{i}": f"z{i}" for i in range(n)}
    zones = tuple(f"z{i}" for i in range(n + 1))
    objects = {**{b: "block" for b in blocks}, **{z: "zone" for z in zones}}
    init = frozenset(a for a in scene(blocks, zones) if a.predicate in ("at", "empty"))
    goal = tuple(pos("at", f"b{i}", f"z{perm[i]}") for i in range(n))
    domain = Domain("rearrange", cell_vocabulary(()), (MOVE_OBJECT,))
    return Task(domain, Problem(f"rearrange{n}", "rearrange", objects, init, goal))


def impossible_rearrangement(n: int) -> Task:
    """Goals each reachable alone but not together: two blocks on zone z1."""
    task = rearrangement(n)
    goal = (pos("at", "b0", "z1"), pos("at", "b1", "z1"))
    problem = Problem("x", task.problem.domain, task.problem.objects, task.problem.init, goal)
    return Task(task.domain, problem)


MOVE_OBJECT = Operator(
    "moveObject",
    (Param("obj", "block"), Param("from", "zone"), Param("to", "zone")),
    frozenset({pos("at", "?obj", "?from"), pos("empty", "?to")}),
    frozenset({Atom("at", ("?obj", "?to")), Atom("empty", ("?from",))}),
    frozenset({Atom("at", ("?obj", "?from")), Atom("empty", ("?to",))}),
)
