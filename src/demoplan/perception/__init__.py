"""From the work cell to symbolic states: poses or camera frames → percepts that say what is
true, what is false, and what was not seen."""

from demoplan.perception.camera import Camera, Frame, Intrinsics
from demoplan.perception.observe import Observation, Percept, scene_objects, to_percept
from demoplan.perception.perceivers import CameraPerceiver, Perceiver, PosePerceiver
from demoplan.perception.space import FrameSpace, FreeSpace, NothingSeen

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
