"""Performing a taught move for new arguments, on any `Robot`.

The keyframes are placed relative to where the block is now (from perception) and to the target
zone's surface: the table at the zone's centre, or the top face of what stands on the zone. The
final descent stops when the block touches something, so a block is set down on whatever is
there, as a person would. If anything goes wrong while a block is held, it is first set down
where the arm is, then the arm retreats: nothing is dropped from the air.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from demoplan.errors import DemoplanError
from demoplan.perception.observe import Observation
from demoplan.robots.base import GraspLost, MotionFailed, Robot, UnreachableTarget
from demoplan.scene.model import Zone
from demoplan.skills.keyframes import MoveSkill

#: How far (m) a block carried to a stack clears the stack's top.
STACK_CLEARANCE = 0.05
#: The least height (m) the cup keeps above a grasp or a release when the arm reaches no
#: higher, and the step (m) by which it tries lower.
CLEARANCE = 0.03
REACH_STEP = 0.02


class Failure(Enum):
    GRASP = "grasp failed"
    GRASP_LOST = "grasp lost"
    COLLISION = "collision"
    IK = "unreachable (IK)"
    PERCEPTION = "perception error"


@dataclass(frozen=True)
class MoveOutcome:
    failure: Failure | None = None
    detail: str = ""
    #: The block touched something before the demonstrated release height.
    set_down_early: bool = False

    @property
    def ok(self) -> bool:
        return self.failure is None


def perform_move(
    robot: Robot,
    skill: MoveSkill,
    block: Observation,
    zone: Zone,
    table: float,
    blocks: list[Observation],
    carrying: Callable[[], None] | None = None,
) -> MoveOutcome:
    """Move `block` onto `zone`; `blocks` is what is seen now (for the surface of the zone).
    `carrying` is called once the block is lifted (a moment worth a picture)."""
    top = np.array([block.x, block.y, table + block.top])
    grasp = top + skill.grasp_offset
    on_zone = [o for o in blocks if zone.contains(o.x, o.y) and o.name != block.name]
    # On an empty zone the block goes to the zone's centre; on a stack, to the centre of the
    # top face seen there, as a person stacks: a stack is seldom centred on its zone.
    below = max(on_zone, key=lambda o: o.top, default=None)
    if below is None:
        release = np.array([zone.x, zone.y, table]) + skill.release_offset
    else:
        release = np.array([below.x, below.y, table + below.top]) + skill.release_offset
    # The cup lets go on the block's top: a block shorter than the one shown is set down lower
    # (not dropped), a taller one higher (not pressed into what is below).
    release[2] += block.height - skill.carried_height
    # Above a stack the demonstrated descent, added to the stack's height, would carry the
    # block out of the arm's reach near its body: clearing the stack's top is enough there.
    above = skill.lower_height if below is None else min(skill.lower_height, STACK_CLEARANCE)
    carry = max(grasp[2] + skill.lift_height, release[2] + above)
    # Every height above a block or a stack is one the arm may not reach near its body: each
    # is tried, then lower, down to a clearance over what is below.
    lowest = max(grasp[2], release[2]) + CLEARANCE
    try:
        high = grasp[2] + skill.approach_height
        _reach_up(robot, grasp[:2], high, grasp[2] + CLEARANCE, skill.carry_speed)
        robot.move_ee(grasp, skill.descent_speed)
        if robot.set_suction(True) != block.name:
            robot.set_suction(False)
            _reach_up(robot, grasp[:2], high, grasp[2] + CLEARANCE, skill.descent_speed)
            robot.park()
            return MoveOutcome(Failure.GRASP, f"the cup did not catch {block.name}")
        robot.advance(0.1)
        held = block.name
        carry = _reach_up(robot, grasp[:2], carry, lowest, skill.descent_speed, held)
        if carrying is not None:
            carrying()
        _reach_up(robot, release[:2], carry, lowest, skill.carry_speed, held)
        early = robot.move_ee(release, skill.descent_speed, stop_on_contact=True, holding=held)
        robot.advance(0.1)
        robot.set_suction(False)
        robot.advance(0.2)
        here = robot.ee_pose().position
        _reach_up(robot, here[:2], here[2] + skill.retreat_height, here[2] + CLEARANCE,
                  skill.descent_speed)  # fmt: skip
        robot.park()
        return MoveOutcome(set_down_early=early)
    except GraspLost as exc:
        _set_down_and_retreat(robot)
        return MoveOutcome(Failure.GRASP_LOST, str(exc))
    except UnreachableTarget as exc:
        _set_down_and_retreat(robot)
        return MoveOutcome(Failure.IK, str(exc))
    except MotionFailed as exc:
        _set_down_and_retreat(robot)
        return MoveOutcome(Failure.COLLISION, str(exc))


def _reach_up(
    robot: Robot,
    xy: np.ndarray,
    high: float,
    low: float,
    speed: float,
    holding: str | None = None,
) -> float:
    """Bring the cup over `xy` at height `high`, or as high as the arm gets there, in steps of
    `REACH_STEP` down to `low`; returns the height reached. Near the robot's body the arm's
    top-down reach ends lower (measured: at (0.47, -0.22), over a 3-high stack, the approach
    at 1.02 m was out of reach)."""
    height = high
    while True:
        try:
            robot.move_ee(np.array([xy[0], xy[1], height]), speed, holding=holding)
            return height
        except (MotionFailed, UnreachableTarget):
            if height <= low:
                raise
            height = max(low, height - REACH_STEP)


def _set_down_and_retreat(robot: Robot) -> None:
    """Lower whatever is held until it touches something, let go, and back off."""
    try:
        if robot.suction:
            here = robot.ee_pose().position
            floor = robot.workspace.low[2] + 0.01
            robot.move_ee(
                np.array([here[0], here[1], max(floor, here[2] - 0.3)]), 0.05, stop_on_contact=True
            )
            robot.set_suction(False)
            robot.advance(0.2)
        here = robot.ee_pose().position
        robot.move_ee(
            np.array([here[0], here[1], min(here[2] + 0.1, robot.workspace.high[2])]), 0.1
        )
        robot.park()
    except DemoplanError:
        robot.set_suction(False)  # the last resort: never hold on while stuck
