"""Demonstrations from motion: teleoperation, recording, a scripted teacher, segmentation."""

from demoplan.demonstration.recording import Recorder, Recording
from demoplan.demonstration.segment import SegmentationError, Segments, find_segments, segment
from demoplan.demonstration.teacher import ScriptedTeacher, demonstrate_move
from demoplan.demonstration.teleop import Teleoperator

__all__ = [
    "Recorder",
    "Recording",
    "ScriptedTeacher",
    "SegmentationError",
    "Segments",
    "Teleoperator",
    "demonstrate_move",
    "find_segments",
    "segment",
]
