"""Faults injected into the simulated cell, for the fault tests and the execution benchmark:
a camera that gives spoilt frames, a vacuum that lets go, a person's hand that takes a block
away just before the grasp or puts down an object the scene does not list."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from demoplan.perception import Frame
from demoplan.robots.sim import PARK, SimulatedCell
from demoplan.scene import Scene


class FaultyCamera:
    """A camera whose chosen reads (1 = the first) come back black or half flat grey."""

    def __init__(self, inner: Any, spoilt: dict[int, str]) -> None:
        self.inner = inner
        self.name = getattr(inner, "name", "camera")
        self.spoilt = spoilt
        self.reads = 0

    def read(self) -> Frame:
        frame: Frame = self.inner.read()
        self.reads += 1
        how = self.spoilt.get(self.reads)
        if how == "black":
            return replace(frame, rgb=np.zeros_like(frame.rgb))
        if how == "half grey":
            rgb = frame.rgb.copy()
            rgb[:, : rgb.shape[1] // 2] = 128
            return replace(frame, rgb=rgb)
        return frame


class SuctionCut:
    """Switches the vacuum off once a block has been held for `after` control steps."""

    def __init__(self, cell: SimulatedCell, after: int = 40) -> None:
        self.cell, self.after, self.ticks, self.done = cell, after, 0, False

    def __call__(self, robot: object) -> None:
        if self.cell.held is not None and not self.done:
            self.ticks += 1
            if self.ticks >= self.after:
                self.done = True
                self.cell.set_suction(False)


class Snatcher:
    """A person's hand takes `block` away to (x, y) as the cup comes down on it."""

    def __init__(self, cell: SimulatedCell, block: str, to: tuple[float, float]) -> None:
        self.cell, self.block, self.to, self.done = cell, block, to, False

    def __call__(self, robot: object) -> None:
        if self.done or self.cell.held is not None:
            return
        where = self.cell.block_poses()[self.block][0]
        cup = self.cell.ee_pose().position
        if np.hypot(*(cup[:2] - where[:2])) < 0.02 and cup[2] - where[2] < 0.08:
            self.done = True
            self.cell.put_block(self.block, *self.to)


class Intruder:
    """A person puts an object the scene does not list on a zone while a block is carried."""

    def __init__(self, cell: SimulatedCell, scene: Scene, zone: str) -> None:
        self.cell, self.zone, self.done = cell, scene.zone(zone), False

    def __call__(self, robot: object) -> None:
        if self.cell.held is not None and not self.done:
            self.done = True
            self.cell.put_stranger(self.zone.x, self.zone.y)


def at_rest(cell: SimulatedCell) -> bool:
    """The arm parked, the suction off."""
    return not cell.suction and float(np.linalg.norm(cell.ee_pose().position - PARK)) < 0.02
