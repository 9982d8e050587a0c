"""The simulated work cell as a world: the arm performs taught motions, the camera sees.

Steps are performed with the taught motion of their action (keyframes retargeted to where the
camera sees the block now and to the target's surface); demonstrations are teleoperated, by a
person through `teleoperator` between `start_recording` and `stop_recording`, or by the
scripted teacher; a person's hand can put a block anywhere at any time. Pictures for people
(reports, the studio) are taken only when somebody listens (`on_frame`), with the zones
labelled.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from demoplan.demonstration import Recorder, Teleoperator, demonstrate_move, segment
from demoplan.demonstration.recording import Recording, recording_from
from demoplan.errors import DemoplanError, RobotError
from demoplan.execution.result import Performed, StepFailure
from demoplan.execution.world import FrameListener, Taught, move_of
from demoplan.perception.camera import Camera, Frame
from demoplan.perception.observe import Observation, Percept
from demoplan.perception.perceivers import CameraPerceiver
from demoplan.planning.base import Step
from demoplan.robots.sim import SimulatedCell
from demoplan.scene.model import Scene
from demoplan.skills import Failure, MoveSkill, learn_move_skill, perform_move
from demoplan.world.task import Task

_FAILURES = {
    Failure.GRASP: StepFailure.GRASP,
    Failure.GRASP_LOST: StepFailure.GRASP_LOST,
    Failure.COLLISION: StepFailure.COLLISION,
    Failure.IK: StepFailure.UNREACHABLE,
    Failure.PERCEPTION: StepFailure.NOT_SEEN,
}


class CellWorld:
    """The MuJoCo cell behind the world interfaces; `connect()` builds it (about a second)."""

    def __init__(self, scene: Scene, progress: Callable[[str], None] | None = None) -> None:
        self.scene = scene
        self.skills: dict[str, MoveSkill] = {}
        self.on_frame: FrameListener | None = None
        self.progress = progress or (lambda _: None)
        self._cell: SimulatedCell | None = None
        #: What the world sees through: the cell's perception camera (or a real camera's driver).
        self.camera: Camera | None = None
        self._seen: dict[str, Observation] = {}
        self._recorder: Recorder | None = None
        self._recording_before: tuple[list[Observation], Percept] | None = None

    # -- lifecycle -----------------------------------------------------------------------

    def connect(self) -> CellWorld:
        if self._cell is None:
            self.progress("building the work cell (MuJoCo physics, Baxter arm, camera)")
            self._cell = SimulatedCell(self.scene).connect()
            self.camera = self._cell.camera(self.scene.perception_camera)
        return self

    def close(self) -> None:
        if self._cell is not None:
            self._cell.close()
            self._cell = None
            self.camera = None

    def __enter__(self) -> CellWorld:
        return self.connect()

    def __exit__(self, *_: object) -> None:
        self.close()

    @property
    def cell(self) -> SimulatedCell:
        if self._cell is None:
            self.connect()
        assert self._cell is not None
        return self._cell

    @property
    def time(self) -> float:
        return self.cell.time

    def arrange(self, scene: Scene) -> None:
        if self._cell is not None and not self._cell.fits(scene):
            self.close()  # another layout, or blocks of other shapes: another cell
        self.scene = scene
        self.cell.reset(scene)
        self.picture("the scene")

    # -- seeing and acting ---------------------------------------------------------------

    def observe(self) -> Percept:
        observations, percept = self._perceiver().look()
        self._seen = {o.name: o for o in observations}
        return percept

    def _perceiver(self) -> CameraPerceiver:
        cell = self.cell
        camera = self.camera or cell.camera(self.scene.perception_camera)
        return CameraPerceiver(camera, self.scene)

    def perform(self, step: Step, task: Task) -> Performed:
        """The step's taught motion, aimed at where the camera last saw things."""
        skill = self.skills.get(step[0])
        if skill is None:
            return Performed(
                StepFailure.NO_SKILL,
                f"no taught motion for '{step[0]}': teach it by demonstration first",
            )
        move = move_of(task, step)
        if move is None:
            return Performed(
                StepFailure.NO_SKILL, f"({step[0]}) does not say where it puts a block"
            )
        block = self._seen.get(move.block)
        if block is None:
            return Performed(StepFailure.NOT_SEEN, f"the camera did not see {move.block}")
        zone = self._zone_under(move.target)
        if zone is None:
            return Performed(StepFailure.NOT_SEEN, f"the camera did not see {move.target}")
        text = f"({' '.join((step[0], *step[1]))})"
        self.picture(f"before {text}")
        outcome = perform_move(
            self.cell, skill, block, self.scene.zone(zone), self.scene.table.height,
            list(self._seen.values()), carrying=lambda: self.picture(f"during {text}"),
        )  # fmt: skip
        self.picture(f"after {text}")
        if outcome.failure is None:
            return Performed(detail=outcome.detail)
        return Performed(_FAILURES[outcome.failure], outcome.detail)

    def _zone_under(self, target: str) -> str | None:
        if target in {z.name for z in self.scene.zones}:
            return target
        seen = self._seen.get(target)
        if seen is None:
            return None
        return next((z.name for z in self.scene.zones if z.contains(seen.x, seen.y)), None)

    # -- teaching ------------------------------------------------------------------------

    def demonstrate(self, block: str, target: str, seed: int = 0) -> Taught:
        """The scripted person teleoperates the arm to move `block` onto `target` (a zone or a
        block)."""
        recording = demonstrate_move(
            self.cell, self._perceiver(), self.scene, block, target, seed=seed
        )
        self.picture("after the demonstration")
        return self._taught(recording)

    @property
    def teleoperator(self) -> Teleoperator:
        return Teleoperator(self.cell)

    @property
    def recording(self) -> bool:
        return self._recorder is not None

    def start_recording(self) -> None:
        """From now on the arm's motion is recorded (50 Hz) with the scene seen first."""
        if self._recorder is not None:
            raise DemoplanError("a demonstration is already being recorded; stop it first")
        looked = self._perceiver().look()
        if not looked[1].complete:
            hidden = ", ".join(sorted(looked[1].unseen)) or "the whole scene"
            raise RobotError(
                f"the camera cannot see {hidden} clearly: move the arm out of the view before "
                "you start demonstrating"
            )
        self._recording_before = looked
        self._recorder = Recorder()
        self.cell.add_listener(self._recorder)

    def stop_recording(self) -> Taught:
        """Stop recording, set the arm aside so the camera sees, and segment the motion."""
        if self._recorder is None or self._recording_before is None:
            raise DemoplanError("no demonstration is being recorded: start one first")
        if self.cell.suction and self.cell.held is not None:
            raise DemoplanError(
                f"the cup still holds the {self.cell.held.replace('_', ' ')}: set it down and switch "
                "the suction off before you stop"
            )
        recorder, (before_blocks, before) = self._recorder, self._recording_before
        self.cell.remove_listener(recorder)
        self._recorder = self._recording_before = None
        self.cell.set_suction(False)
        self.cell.park()
        after_blocks, after = self._perceiver().look()
        if not after.complete:
            hidden = ", ".join(sorted(after.unseen)) or "the whole scene"
            raise RobotError(
                f"the camera cannot see {hidden} clearly after the demonstration; nothing was "
                "learned"
            )
        recording = recording_from(
            recorder, before.state, after.state, before_blocks, after_blocks, self.scene.zones,
            table_height=self.scene.table.height, teacher="a person",
        )  # fmt: skip
        return self._taught(recording)

    def _taught(self, recording: Recording) -> Taught:
        demo = segment(recording, source="a demonstration in the work cell")
        skill = learn_move_skill(recording, self.scene.table.height, source="demonstration")
        return Taught(demo, recording.to_bytes(), skill)

    def place_unknown_object(self, zone: str) -> str:
        """A person sets an object the scene does not list down on a zone; returns what it is."""
        where = self.scene.zone(zone)
        placed = self.cell.put_stranger(where.x, where.y)
        self.picture(f"a person put something unknown on zone {zone}")
        return placed

    def place_by_hand(self, block: str, target: str) -> None:
        """A person's hand sets a block down on a zone (or on the block there)."""
        if target in {z.name for z in self.scene.zones}:
            zone = self.scene.zone(target)
            x, y = zone.x, zone.y
        else:
            seen = self._perceiver().observations_by_name().get(target)
            if seen is None:
                raise DemoplanError(f"cannot put {block} on {target}: it is not in view")
            x, y = seen.x, seen.y
        self.cell.put_block(block, x, y)
        self.picture(f"a person put {block.replace('_', ' ')} on {target}")

    # -- pictures ------------------------------------------------------------------------

    def picture(self, label: str) -> None:
        """Tell the frame listener, if any, what the camera sees, zones labelled."""
        if self.on_frame is None:
            return
        frame = self.cell.frame(self.scene.perception_camera)
        self.on_frame(label, label_zones(frame, self.scene))


def label_zones(frame: Frame, scene: Scene) -> np.ndarray:
    """The frame's image with each zone's name written beside it."""
    image = np.ascontiguousarray(frame.rgb.copy())
    near = [(z.x + z.size / 2, z.y, scene.table.height) for z in scene.zones]
    rows, cols, depth = frame.pixels(np.array(near))
    h, w = image.shape[:2]
    for zone, row, col, d in zip(scene.zones, rows, cols, depth, strict=True):
        if d <= 0 or not (0 <= row < h and 0 <= col < w):
            continue
        at = (int(col) - 5, min(h - 3, int(row) + 14))
        cv2.putText(image, zone.name, at, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3)
        cv2.putText(image, zone.name, at, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
    return image
