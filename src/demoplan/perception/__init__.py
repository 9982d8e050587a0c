"""From the work cell to symbolic states: poses or camera frames → percepts that say what is
true, what is false, and what was not seen.

The perceivers (OpenCV) load on first use, so that code needing only the values — observations,
percepts — does not pay for the image libraries.
"""

from typing import TYPE_CHECKING, Any

from demoplan.perception.camera import Camera, Frame, Intrinsics
from demoplan.perception.observe import Observation, Percept, scene_objects, to_percept
from demoplan.perception.space import FrameSpace, FreeSpace, NothingSeen

if TYPE_CHECKING:
    from demoplan.perception.perceivers import CameraPerceiver, Perceiver, PosePerceiver

__all__ = [
    "Camera",
    "CameraPerceiver",
    "Frame",
    "FrameSpace",
    "FreeSpace",
    "Intrinsics",
    "NothingSeen",
    "Observation",
    "Perceiver",
    "Percept",
    "PosePerceiver",
    "scene_objects",
    "to_percept",
]


def __getattr__(name: str) -> Any:
    if name in ("CameraPerceiver", "Perceiver", "PosePerceiver"):
        from demoplan.perception import perceivers

        return getattr(perceivers, name)
    raise AttributeError(f"module 'demoplan.perception' has no attribute '{name}'")
