"""What demoplan needs from a robot. The simulated cell implements it; a driver for a real arm
would too. Whoever opens a robot closes it (`try`/`finally`, or `with SimulatedCell(...)`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from demoplan.errors import RobotError
from demoplan.scene.model import Scene


class UnreachableTarget(RobotError):
    """An end-effector target outside the workspace, or one the arm cannot attain."""


class GraspLost(RobotError):
    """The cup let go of the object it was carrying."""


class MotionFailed(RobotError):
    """The arm stopped short of its target (a collision or a joint at its torque limit)."""


@dataclass(frozen=True)
class Pose:
    position: np.ndarray  # (3,) metres
    rotation: np.ndarray  # (3, 3)


@dataclass(frozen=True)
class Workspace:
    """The box end-effector targets must stay in (robot frame, metres)."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def check(self, position: np.ndarray) -> None:
        outside = [
            f"{axis}={value:.3f} not in [{lo:.2f}, {hi:.2f}]"
            for axis, value, lo, hi in zip("xyz", position, self.low, self.high, strict=True)
            if not lo <= value <= hi
        ]
        if outside:
            raise UnreachableTarget(
                f"target ({position[0]:.3f}, {position[1]:.3f}, {position[2]:.3f}) is outside the "
                f"workspace: {'; '.join(outside)}"
            )


Listener = Callable[["Robot"], None]


class Robot(Protocol):
    workspace: Workspace
    #: Where the controller is taking the suction cup.
    ee_target: np.ndarray

    @property
    def time(self) -> float: ...

    def reset(self, scene: Scene) -> None:
        """Put the arm at its ready pose and the scene's blocks where the scene says."""

    def joint_positions(self) -> np.ndarray: ...

    def ee_pose(self) -> Pose:
        """The suction cup's face."""

    def set_ee_target(self, position: np.ndarray) -> None:
        """Where the cup should go next (held top-down); refused outside the workspace."""

    def advance(self, seconds: float) -> None:
        """Let the controller track the current target for a while."""

    def move_ee(
        self,
        position: np.ndarray,
        speed: float,
        stop_on_contact: bool = False,
        holding: str | None = None,
    ) -> bool:
        """A straight-line move at `speed` m/s; raises if the target cannot be reached. With
        `stop_on_contact` it ends early when the held object touches something (returns True).
        With `holding`, the vacuum is watched all the way: `GraspLost` if it lets go of it."""

    def park(self) -> None:
        """Go to the waiting pose, out of the cameras' view of the zones."""

    def set_suction(self, on: bool) -> str | None:
        """Switch the vacuum; returns the name of the object now held, if any."""

    @property
    def suction(self) -> bool: ...

    def image(self, camera: str) -> np.ndarray:
        """An RGB image (H, W, 3) from a named camera."""

    def add_listener(self, listener: Listener) -> None:
        """Called after every control step (50 Hz): how demonstrations are recorded."""

    def remove_listener(self, listener: Listener) -> None: ...

    def close(self) -> None: ...
