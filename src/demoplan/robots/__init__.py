"""Robots behind one small interface; the simulated Baxter work cell implements it."""

import os

# Offscreen rendering on the CPU; MuJoCo reads this when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from demoplan.robots.base import MotionFailed, Pose, Robot, UnreachableTarget, Workspace

__all__ = ["MotionFailed", "Pose", "Robot", "UnreachableTarget", "Workspace"]
