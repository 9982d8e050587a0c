"""Two perceivers producing a `Percept`: one reads block poses from a pose source (the
simulator's truth), the other reads RGB-D frames from a `Camera`, as a real cell would. Neither
sees the simulator itself.

Camera perception, step by step:
1. read one RGB-D frame from the perception camera;
2. back-project every pixel through the frame's camera model (position, orientation, field of
   view) to a point in the robot frame, and keep the points above the table top;
3. segment block colours with OpenCV in HSV: saturated, bright pixels, each classified by the
   nearest palette hue, cleaned by a morphological opening, largest connected part per colour;
4. per block: top height = the high end of its points' heights, centre = median of its topmost
   points; then `observe.to_percept` assigns levels, stacks, zones and held blocks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from demoplan.perception.camera import Camera, Frame
from demoplan.perception.observe import Observation, Percept, to_percept
from demoplan.scene.model import COLOURS, Scene


class Perceiver(Protocol):
    def percept(self) -> Percept: ...


class PoseSource(Protocol):
    """Whatever knows where the blocks are (the simulator): positions and quaternions."""

    scene: Scene

    def block_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]: ...


class PosePerceiver:
    """The state as the simulator knows it."""

    def __init__(self, source: PoseSource) -> None:
        self.source = source

    def observations(self) -> list[Observation]:
        scene = self.source.scene
        poses = self.source.block_poses()
        result = []
        for block in scene.blocks:
            position, _ = poses[block.name]
            top = position[2] + block.size / 2 - scene.table.height
            result.append(
                Observation(
                    block.name,
                    block.colour,
                    position[0],
                    position[1],
                    top,
                    block.size,
                    top - block.size,
                )
            )
        return result

    def percept(self) -> Percept:
        return to_percept(self.observations(), self.source.scene)

    def look(self) -> tuple[list[Observation], Percept]:
        observations = self.observations()
        return observations, to_percept(observations, self.source.scene)


def _palette_hues() -> dict[str, float]:
    hues = {}
    for colour, rgb in COLOURS.items():
        pixel = np.round(np.array([[rgb]]) * 255).astype(np.uint8)
        hues[colour] = float(cv2.cvtColor(pixel, cv2.COLOR_RGB2HSV)[0, 0, 0])
    return hues


PALETTE_HUES = _palette_hues()


@dataclass
class CameraTiming:
    render: float = 0.0
    process: float = 0.0
    frames: int = 0


class CameraPerceiver:
    """The state read from the perception camera's RGB and depth images."""

    #: Saturation and value (0-255) a pixel needs to count as a block colour.
    MIN_SATURATION = 110
    MIN_VALUE = 50
    MIN_PIXELS = 12

    def __init__(self, camera: Camera, scene: Scene) -> None:
        self.camera = camera
        self.scene = scene
        self.timing = CameraTiming()

    def percept(self) -> Percept:
        return self.look()[1]

    def observations(self) -> list[Observation]:
        return self.look()[0]

    def observations_by_name(self) -> dict[str, Observation]:
        return {o.name: o for o in self.observations()}

    def look(self) -> tuple[list[Observation], Percept]:
        """Read one frame: the blocks seen in it and the percept."""
        started = time.perf_counter()
        frame = self.camera.read()
        read = time.perf_counter()
        observations = self.read(frame)
        percept = to_percept(observations, self.scene)
        self.timing.render += read - started
        self.timing.process += time.perf_counter() - read
        self.timing.frames += 1
        return observations, percept

    def read(self, frame: Frame) -> list[Observation]:
        """Blocks in one RGB-D frame (the work the camera perceiver does per frame)."""
        scene = self.scene
        rgb, depth = frame.rgb, frame.depth
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        # Only saturated, bright pixels can be blocks; everything after works on those alone.
        rows, cols = np.nonzero(
            (hsv[..., 1] >= self.MIN_SATURATION) & (hsv[..., 2] >= self.MIN_VALUE)
        )
        points = frame.points(rows, cols)
        height = points[:, 2] - scene.table.height
        keep = _over_table(points, scene) & (height > 0.004) & (height < 0.6)
        rows, cols, points, height = rows[keep], cols[keep], points[keep], height[keep]
        hue = hsv[rows, cols, 0].astype(np.float32)
        names = list(PALETTE_HUES)
        nearest = np.argmin(np.stack([_hue_distance(hue, PALETTE_HUES[n]) for n in names]), axis=0)
        kernel = np.ones((3, 3), np.uint8)
        sizes = {b.colour: b.size for b in scene.blocks}
        index_of = np.full(depth.shape, -1, dtype=np.int64)
        index_of[rows, cols] = np.arange(len(rows))
        observations = []
        for index, colour in enumerate(names):
            mine = nearest == index
            if mine.sum() < self.MIN_PIXELS:
                continue
            mask: np.ndarray = np.zeros(depth.shape, np.uint8)
            mask[rows[mine], cols[mine]] = 1
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
            count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            if count < 2:
                continue
            largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            if stats[largest, cv2.CC_STAT_AREA] < self.MIN_PIXELS:
                continue
            members = index_of[labels == largest]
            blob, heights = points[members], height[members]
            top = float(np.percentile(heights, 95))
            upper = blob[heights > top - 0.008]
            observations.append(
                Observation(
                    f"{colour}_block",
                    colour,
                    float(np.median(upper[:, 0])),
                    float(np.median(upper[:, 1])),
                    top,
                    sizes.get(colour, 0.045),
                    float(np.percentile(heights, 3)),
                )
            )
        return observations


def _hue_distance(hue: np.ndarray, centre: float) -> np.ndarray:
    difference = np.abs(hue - centre)
    return np.minimum(difference, 180.0 - difference)  # OpenCV hue wraps at 180


def _over_table(points: np.ndarray, scene: Scene, margin: float = 0.1) -> np.ndarray:
    (cx, cy), (hx, hy) = scene.table.center, scene.table.half_size
    return (np.abs(points[..., 0] - cx) <= hx + margin) & (
        np.abs(points[..., 1] - cy) <= hy + margin
    )
