"""From the work cell to symbolic states: poses or camera images → atoms."""

from demoplan.perception.observe import Observation, scene_objects, to_state
from demoplan.perception.perceivers import CameraPerceiver, Perceiver, PosePerceiver

__all__ = [
    "CameraPerceiver",
    "Observation",
    "Perceiver",
    "PosePerceiver",
    "scene_objects",
    "to_state",
]
