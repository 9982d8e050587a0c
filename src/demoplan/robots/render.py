"""Offscreen rendering of a fixed camera: RGB and metric depth from one render pass.

`mujoco.Renderer` renders a second time for depth; perception needs both for every frame, so
this reads the colour and the depth buffers of the same pass (half the cost on a CPU renderer).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np


class OffscreenCamera:
    def __init__(self, model: Any, width: int, height: int) -> None:
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(
                f"{width}×{height} exceeds the model's offscreen buffer "
                f"({model.vis.global_.offwidth}×{model.vis.global_.offheight})"
            )
        self.model = model
        self.width, self.height = width, height
        self._gl = mujoco.GLContext(width, height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)

    def render(self, data: Any, camera: int, depth: bool) -> tuple[np.ndarray, np.ndarray | None]:
        self._gl.make_current()
        self._camera.fixedcamid = camera
        mujoco.mjv_updateScene(
            self.model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )  # fmt: skip
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, self._depth if depth else None, self._rect, self._context)
        rgb = np.flipud(self._rgb).copy()  # OpenGL's first row is the bottom one
        if not depth:
            return rgb, None
        return rgb, np.flipud(self._metric(self._depth)).copy()

    def _metric(self, buffer: np.ndarray) -> np.ndarray:
        """Depth-buffer values (reversed Z) to distances along the optical axis, in metres."""
        extent = self.model.stat.extent
        near = np.float32(self.model.vis.map.znear * extent)
        far = np.float32(self.model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        c = np.float32(-0.5) * c - np.float32(0.5)
        d = np.float32(-0.5) * d
        return np.asarray(d / (buffer.astype(np.float64) + c), dtype=np.float32)

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Save an RGB image as PNG."""
    import cv2

    from demoplan.errors import DemoplanError
    from demoplan.files import write_atomically

    ok, data = cv2.imencode(".png", np.ascontiguousarray(rgb[:, :, ::-1]))
    if not ok:
        raise DemoplanError(f"cannot encode the image for {path}")
    write_atomically(path, data.tobytes())
