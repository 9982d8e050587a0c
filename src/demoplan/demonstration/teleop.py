"""Teleoperation: how a person (through a user interface, or the scripted teacher) drives the arm.

Commands move the suction cup's target by small steps or at a velocity; the cup stays pointing
down; the vacuum toggles. Targets outside the workspace are refused (`UnreachableTarget`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from demoplan.robots.base import Robot

TICK = 0.02


class Teleoperator:
    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    @property
    def target(self) -> np.ndarray:
        return np.asarray(self.robot.ee_target)

    def nudge(self, delta: Sequence[float] | np.ndarray) -> np.ndarray:
        """Move the target by `delta` (metres) and let the arm follow for one control step."""
        target: np.ndarray = self.target + np.asarray(delta, dtype=float)
        self.robot.set_ee_target(target)
        self.robot.advance(TICK)
        return target

    def velocity(self, velocity: Sequence[float], seconds: float) -> None:
        """Drive the target at a constant velocity (m/s) for a while."""
        step = np.asarray(velocity, dtype=float) * TICK
        for _ in range(max(1, round(seconds / TICK))):
            self.nudge(step)

    def hold(self, seconds: float) -> None:
        """Keep still."""
        self.robot.advance(seconds)

    def toggle_suction(self) -> str | None:
        """Switch the vacuum; returns the object now held, if any."""
        return self.robot.set_suction(not self.robot.suction)
