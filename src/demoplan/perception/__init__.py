"""From the work cell to symbolic states: poses or camera frames → percepts."""

from demoplan.perception.camera import Camera, Frame, Intrinsics
from demoplan.perception.observe import Observation, Percept, scene_objects, to_percept
from demoplan.perception.perceivers import CameraPerceiver, Perceiver, PosePerceiver

__all__ = [
    "Camera",
    "CameraPerceiver",
    "Frame",
    "Intrinsics",
    "Observation",
    "Perceiver",
    "Percept",
    "PosePerceiver",
    "scene_objects",
    "to_percept",
]
