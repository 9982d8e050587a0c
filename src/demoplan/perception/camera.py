"""What a perceiver reads: RGB-D frames from a camera, with the camera's model and pose.

A perceiver never sees the simulator (or a robot driver): only `Camera.read()`. The simulated
cell's cameras implement it; a real RGB-D camera's driver would too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera with square pixels and the principal point at the image centre."""

    width: int
    height: int
    #: Vertical field of view, degrees.
    fovy: float

    @property
    def focal(self) -> float:
        """Focal length in pixels."""
        return float((self.height / 2) / np.tan(np.deg2rad(self.fovy) / 2))


@dataclass(frozen=True)
class Frame:
    """One RGB image and its depth, taken from one pose.

    `depth` is the distance along the optical axis in metres (0 or inf where nothing was hit).
    `rotation` holds the camera's axes as columns in the robot frame: right, up, backward (the
    camera looks along its -z axis, as in OpenGL and MuJoCo).
    """

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres
    intrinsics: Intrinsics
    position: np.ndarray  # (3,)
    rotation: np.ndarray  # (3, 3)

    def points(
        self, rows: np.ndarray, cols: np.ndarray, depth: np.ndarray | None = None
    ) -> np.ndarray:
        """The 3D points (N, 3) in the robot frame seen at these pixels (at `depth` instead of
        the frame's own, when given: a smoothed depth, say)."""
        focal = self.intrinsics.focal
        h, w = self.depth.shape
        d = self.depth[rows, cols] if depth is None else depth
        camera_frame = np.stack(
            [(cols + 0.5 - w / 2) / focal * d, -(rows + 0.5 - h / 2) / focal * d, -d], axis=-1
        )
        return np.asarray(self.position + camera_frame @ self.rotation.T)

    def pixels(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where points (N, 3) of the robot frame appear: rows, columns (float) and their
        depth along the optical axis (negative or zero behind the camera)."""
        focal = self.intrinsics.focal
        h, w = self.depth.shape
        local = (np.asarray(points, dtype=float) - self.position) @ self.rotation
        depth = -local[:, 2]
        safe = np.where(depth > 1e-9, depth, np.nan)
        cols = local[:, 0] / safe * focal + w / 2 - 0.5
        rows = -local[:, 1] / safe * focal + h / 2 - 0.5
        return rows, cols, depth


class Camera(Protocol):
    """A source of RGB-D frames."""

    name: str

    def read(self) -> Frame: ...
