"""The arm in the studio's 3D view: its simplified meshes, posed all at once per frame."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nicegui.elements.scene.scene_object3d import Object3D


class Arm(Object3D, component="arm.js"):
    """`parts`: the meshes as {url, colour, moves}; the moving ones are posed by `set_poses`."""

    def __init__(self, parts: Sequence[dict[str, Any]]) -> None:
        super().__init__(list(parts))

    def set_poses(self, poses: Sequence[Sequence[float]]) -> None:
        self.run_method("set_poses", [[round(v, 4) for v in pose] for pose in poses])


def mesh_folder() -> Path:
    """Where the simplified meshes are kept between runs (beside the robot model's files)."""
    from demoplan.robots.assets import cache_dir

    return cache_dir() / "studio-meshes"
