"""A scripted person who demonstrates by teleoperation.

The teacher looks at the scene (block observations, as a person sees them), then drives the
same teleoperation a person would — velocity commands that speed up and slow down, a hand that
is not perfectly steady, corrections when close, short pauses — to pick a block up and put it on
a zone or on another block. It never writes symbolic facts: what was demonstrated is found afterwards by
segmentation, from the recorded motion and the perceived scenes.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from demoplan.demonstration.recording import Recorder, Recording, recording_from
from demoplan.demonstration.teleop import TICK, Teleoperator
from demoplan.errors import DemoplanError, RobotError
from demoplan.perception.observe import Observation, Percept
from demoplan.robots.base import MotionFailed, Robot
from demoplan.scene.model import Scene


class Eyes(Protocol):
    """What the teacher and the recorder see: block observations and the percept of one look."""

    def look(self) -> tuple[list[Observation], Percept]: ...


class ScriptedTeacher:
    def __init__(
        self,
        robot: Robot,
        seed: int = 0,
        speed: float = 0.22,
        tremor: float = 0.0015,
        pause_chance: float = 0.3,
    ) -> None:
        self.teleop = Teleoperator(robot)
        self.robot = robot
        self.rng = np.random.default_rng(seed)
        self.speed = speed
        self.tremor = tremor
        self.pause_chance = pause_chance

    def reach(self, goal: np.ndarray, precision: float = 0.0015, slow: bool = False) -> None:
        """Steer the cup to `goal`: fast in the middle, slow and corrective at the end."""
        top_speed = self.speed * (0.35 if slow else 1.0) * self.rng.uniform(0.8, 1.2)
        for _ in range(int(30 / TICK)):
            here = self.robot.ee_pose().position
            error = goal - here
            distance = float(np.linalg.norm(error))
            if distance < precision:
                return
            # A person slows down as they close in; gain 3/s gives a smooth, bell-shaped profile.
            speed = min(top_speed, 3.0 * distance + 0.004)
            step = error / distance * speed * TICK
            shake = self.rng.normal(0.0, self.tremor * min(1.0, distance / 0.05), 3)
            target = self.teleop.target + step + shake * TICK * 10
            # Never let the commanded target run far ahead of the hand.
            lead = target - here
            if np.linalg.norm(lead) > 0.03:
                target = here + lead / np.linalg.norm(lead) * 0.03
            self.robot.set_ee_target(target)
            self.robot.advance(TICK)
        raise MotionFailed(f"the teacher could not bring the cup to {goal.round(3).tolist()}")

    def pause(self) -> None:
        if self.rng.random() < self.pause_chance:
            self.teleop.hold(float(self.rng.uniform(0.15, 0.6)))

    def move_block(
        self, block: Observation, at: tuple[float, float], table: float, support: float = 0.0
    ) -> None:
        """Pick `block` up and put it down centred on `at` (x, y), on top of `support` metres of
        blocks: a zone's centre, or the top face of the block it goes on."""
        top = np.array([block.x, block.y, table + block.top])
        self.reach(top + [0, 0, 0.10 + self.rng.uniform(0, 0.04)])
        self.pause()
        self.reach(top + [0, 0, 0.003], precision=0.001, slow=True)
        self.teleop.hold(0.2)
        if self.teleop.toggle_suction() is None:
            raise RobotError(f"the suction cup did not catch {block.name}")
        self.teleop.hold(0.2)
        grip = self.robot.ee_pose().position - top  # where the cup sits on the block
        self.reach(top + [0, 0, 0.12 + self.rng.uniform(0, 0.04)])
        self.pause()
        above = np.array([at[0], at[1], table + support + block.height]) + grip
        self.reach(above + [0, 0, 0.10 + self.rng.uniform(0, 0.03)])
        self.pause()
        self.reach(above + [0, 0, 0.003], precision=0.001, slow=True)
        self.teleop.hold(0.2)
        self.teleop.toggle_suction()
        self.teleop.hold(0.3)
        self.reach(self.robot.ee_pose().position + [0, 0, 0.10])


def demonstrate_move(
    robot: Robot,
    eyes: Eyes,
    scene: Scene,
    block: str,
    target: str,
    seed: int = 0,
) -> Recording:
    """Record the scripted teacher moving `block` onto `target`, a zone or a block: scene
    before, motion, scene after."""
    robot.park()
    before_blocks, before = _complete_look(eyes, "before")
    seen = {o.name: o for o in before_blocks}
    if block not in seen:
        raise RobotError(f"the teacher cannot see {block}; it sees {', '.join(seen) or 'nothing'}")
    at, support = _aim(scene, seen, block, target)
    recorder = Recorder()
    robot.add_listener(recorder)
    try:
        ScriptedTeacher(robot, seed=seed).move_block(seen[block], at, scene.table.height, support)
    finally:
        robot.remove_listener(recorder)
    robot.park()
    after_blocks, after = _complete_look(eyes, "after")
    return recording_from(
        recorder, before.state, after.state, before_blocks, after_blocks, scene.zones,
        teacher_seed=seed, table_height=scene.table.height,
    )  # fmt: skip


def _aim(
    scene: Scene, seen: dict[str, Observation], block: str, target: str
) -> tuple[tuple[float, float], float]:
    """Where a person puts the block down for `target`, and how high the surface there is:
    a zone's centre on whatever stands on it, or the top face of the block named."""
    zones = {z.name: z for z in scene.zones}
    if target in zones:
        zone = zones[target]
        below = [o for o in seen.values() if zone.contains(o.x, o.y) and o.name != block]
        return (zone.x, zone.y), max((o.top for o in below), default=0.0)
    if target == block:
        raise DemoplanError(f"a block cannot be put on itself: put {block} on a zone or a block")
    if target not in seen:
        if target in {b.name for b in scene.blocks}:
            raise RobotError(f"the teacher cannot see {target}, so cannot put {block} on it")
        known = ", ".join([*zones, *(b.name for b in scene.blocks if b.name != block)])
        raise DemoplanError(f"no zone or block '{target}' to put {block} on; there are {known}")
    onto = seen[target]
    above = [
        o.name for o in seen.values()
        if o.name not in (block, target) and abs(o.x - onto.x) < onto.size / 2
        and abs(o.y - onto.y) < onto.size / 2 and o.top > onto.top
    ]  # fmt: skip
    if above:
        raise RobotError(
            f"the teacher cannot put {block} on {target}: {', '.join(above)} stands on it"
        )
    return (onto.x, onto.y), onto.top


def _complete_look(eyes: Eyes, when: str) -> tuple[list[Observation], Percept]:
    """A look at the scene in which every block was seen: a demonstration is evidence only
    when the world before and after it is known."""
    observations, percept = eyes.look()
    if not percept.complete:
        hidden = ", ".join(sorted(percept.unseen)) or "the whole scene"
        raise RobotError(
            f"the camera cannot see {hidden} clearly {when} the demonstration; clear the view "
            "(park the arm, move what hides it) and demonstrate again"
        )
    return observations, percept
