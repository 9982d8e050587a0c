"""From recorded motion to a symbolic demonstration.

The vacuum switching on and off marks the grasp and the release. The manipulated object is the
block under the cup at the grasp, in the scene seen before; the source is what that block stood
on (a zone, or the block under it), the target what it stands on after (a zone, or the block it
was put on). The core gets a `Demonstration` of `moveObject(obj, from, to)` with the perceived
states before and after; a move off or onto a block is a demonstration whose role is a block, so
its facts (`on(obj, from)`, `clear(from)`) can be learned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demoplan.demonstration.recording import Recording
from demoplan.errors import DemoplanError
from demoplan.induction.demonstration import Demonstration
from demoplan.scene.state import type_in
from demoplan.world.model import State


class SegmentationError(DemoplanError):
    """The recording does not show one grasp and one release of a block."""


@dataclass(frozen=True)
class Segments:
    grasp: int  # sample index where the vacuum came on
    release: int  # sample index where it went off
    block: str
    #: What the block stood on before and after (a zone or a block) ...
    source: str
    target: str
    #: ... and the zones under it then.
    source_zone: str
    target_zone: str


def find_segments(recording: Recording, table: float | None = None) -> Segments:
    suction = recording.suction.astype(bool)
    if not suction.any():
        raise SegmentationError("no grasp: the suction was never switched on in this recording")
    switches = np.flatnonzero(np.diff(suction.astype(int)))
    ons = [i + 1 for i in switches if suction[i + 1]]
    offs = [i + 1 for i in switches if not suction[i + 1]]
    if suction[0]:
        raise SegmentationError(
            "the recording starts with the suction on: start it before the grasp"
        )
    if len(ons) != 1 or len(offs) != 1 or offs[0] < ons[0]:
        raise SegmentationError(
            f"expected one grasp then one release, found {len(ons)} grasp(s) and "
            f"{len(offs)} release(s); record one move per demonstration"
        )
    grasp, release = int(ons[0]), int(offs[0])
    cup = recording.ee_position[grasp]
    blocks = recording.before_blocks
    if not blocks:
        raise SegmentationError("no block was seen before the demonstration")
    surface = table if table is not None else _table_height(recording)
    # The block under the cup: nearest in the plane, its top just below the cup.
    candidates = [o for o in blocks if abs(surface + o.top - cup[2]) < 0.02] or list(blocks)
    block = min(candidates, key=lambda o: (o.x - cup[0]) ** 2 + (o.y - cup[1]) ** 2)
    if np.hypot(block.x - cup[0], block.y - cup[1]) > block.size:
        raise SegmentationError(
            f"no block under the cup at the grasp (t={recording.t[grasp]:.2f} s); the nearest, "
            f"{block.name}, is {np.hypot(block.x - cup[0], block.y - cup[1]) * 1000:.0f} mm away"
        )
    source_zone = _zone_of(block.name, recording.before)
    release_at = recording.ee_position[release]
    target_zone = next(
        (z.name for z in recording.zones if z.contains(release_at[0], release_at[1])), None
    )
    if source_zone is None:
        raise SegmentationError(f"{block.name} was on no zone before the demonstration")
    if target_zone is None:
        raise SegmentationError(
            f"the block was released at ({release_at[0]:.3f}, {release_at[1]:.3f}), over no zone"
        )
    source = _support(block.name, recording.before) or source_zone
    target = _support(block.name, recording.after)
    if target is None:
        raise SegmentationError(
            f"{block.name} stands on nothing the camera recognises after the demonstration "
            f"(released over zone {target_zone}): set it down on a zone or a block"
        )
    return Segments(grasp, release, block.name, source, target, source_zone, target_zone)


def segment(recording: Recording, source: str = "") -> Demonstration:
    """The symbolic demonstration of a recorded move."""
    parts = find_segments(recording)
    # Typed by the shapes the state before records, as the scene's objects are.
    objects = {
        **{o.name: type_in(recording.before, o.name) for o in recording.before_blocks},
        **{z.name: "zone" for z in recording.zones},
    }
    return Demonstration(
        action=recording.action,
        roles=(("obj", parts.block), ("from", parts.source), ("to", parts.target)),
        objects=objects,
        pre=recording.before,
        post=recording.after,
        manipulated="obj",
        source=source or "recorded demonstration",
    )


def _support(block: str, s: State) -> str | None:
    """What a block rests on: its zone, or the block under it."""
    for atom in s:
        if atom.predicate in ("at", "on") and atom.args[0] == block:
            return atom.args[1]
    return None


def _zone_of(block: str, s: State) -> str | None:
    """The zone under a block, following `on` down a stack."""
    seen = set()
    while block not in seen:
        seen.add(block)
        for atom in s:
            if atom.predicate == "at" and atom.args[0] == block:
                return atom.args[1]
        below = next((a.args[1] for a in s if a.predicate == "on" and a.args[0] == block), None)
        if below is None:
            return None
        block = below
    return None


def _table_height(recording: Recording) -> float:
    return float(recording.meta.get("table_height", 0.75))
