"""A taught motion, generalised to new arguments by retargeting its keyframes.

Why keyframes rather than a movement primitive fitted to the whole path: a teleoperated
demonstration is a sequence of deliberate phases (approach above the block, descend, grasp,
lift, carry, descend, release, retreat) joined by hesitant, shaky motion. What generalises is
the phases' geometry relative to the objects — where the cup sits on the block, how high the
approach and the lift go, where over the target zone the block is let go — and their speeds.
Keyframes keep exactly that and are exact at the two moments that matter for suction, grasp and
release; a primitive fitted to the shaky path would reproduce the shake and need the
grasp and release re-imposed as via-points anyway.

From a recording: the grasp offset (cup relative to the block's top face), the approach height
above it, the lift height, the release offset relative to the target zone's surface (the table,
or the top of what is on it), the height the block is carried down from, the retreat height,
and the speeds of the carry and of the descents.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demoplan.demonstration.recording import Recording
from demoplan.demonstration.segment import find_segments

#: How far (m) the cup may drift sideways and still count as "above the same spot".
SAME_SPOT = 0.03


@dataclass(frozen=True)
class MoveSkill:
    """How to move a block onto a zone, learned from one demonstration."""

    grasp_offset: tuple[float, float, float]  # cup at the grasp, from the block's top centre
    approach_height: float  # above the grasp pose, where the descent starts
    lift_height: float  # above the grasp pose, before carrying
    release_offset: tuple[float, float, float]  # cup at the release, from the target surface
    lower_height: float  # above the release pose, where the final descent starts
    retreat_height: float  # above the release pose, after letting go
    carry_speed: float  # m/s
    descent_speed: float  # m/s
    source: str = ""
    #: The height (m) of the block demonstrated: the release offset holds the cup on its top,
    #: so a block of another height is let go that much higher or lower.
    carried_height: float = 0.045


def learn_move_skill(recording: Recording, table: float, source: str = "") -> MoveSkill:
    """Keyframes of a recorded move of one block onto a zone."""
    parts = find_segments(recording, table)
    cup = recording.ee_position
    t = recording.t
    block = next(o for o in recording.before_blocks if o.name == parts.block)
    block_top = np.array([block.x, block.y, table + block.top])
    grasp = cup[parts.grasp]
    release = cup[parts.release]
    zone = next(z for z in recording.zones if z.name == parts.target_zone)
    surface = table + max(
        (
            o.top
            for o in recording.before_blocks
            if zone.contains(o.x, o.y) and o.name != block.name
        ),
        default=0.0,
    )
    before_grasp = _same_spot(cup, grasp, range(parts.grasp, -1, -1))
    after_grasp = _same_spot(cup, grasp, range(parts.grasp, parts.release))
    before_release = _same_spot(cup, release, range(parts.release, parts.grasp, -1))
    after_release = _same_spot(cup, release, range(parts.release, len(cup)))
    carry = range(after_grasp[-1], before_release[-1] + 1)
    descent = range(before_release[-1], parts.release + 1)
    return MoveSkill(
        grasp_offset=tuple(float(v) for v in grasp - block_top),  # type: ignore[arg-type]
        approach_height=float(cup[before_grasp, 2].max() - grasp[2]),
        lift_height=float(cup[after_grasp, 2].max() - grasp[2]),
        release_offset=tuple(float(v) for v in release - [zone.x, zone.y, surface]),  # type: ignore[arg-type]
        lower_height=float(cup[before_release, 2].max() - release[2]),
        retreat_height=float(cup[after_release, 2].max() - release[2]),
        carry_speed=_speed(cup, t, carry, default=0.25),
        descent_speed=_speed(cup, t, descent, default=0.06),
        source=source,
        carried_height=block.height,
    )


def _same_spot(cup: np.ndarray, spot: np.ndarray, indices: range) -> list[int]:
    """The samples, walking from a keyframe, until the cup leaves its vertical."""
    kept = []
    for i in indices:
        if np.hypot(*(cup[i, :2] - spot[:2])) > SAME_SPOT:
            break
        kept.append(i)
    return kept or [indices.start]


def _speed(cup: np.ndarray, t: np.ndarray, indices: range, default: float) -> float:
    """A typical speed over a phase: the 80th percentile, so pauses do not count."""
    i = np.array(list(indices))
    if len(i) < 3:
        return default
    steps = np.linalg.norm(np.diff(cup[i], axis=0), axis=1) / np.maximum(np.diff(t[i]), 1e-6)
    moving = steps[steps > 0.005]
    return float(np.clip(np.percentile(moving, 80), 0.03, 0.5)) if len(moving) else default
