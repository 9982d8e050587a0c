"""Robots behind one small interface; the simulated Baxter work cell implements it."""

from demoplan.robots.base import MotionFailed, Pose, Robot, UnreachableTarget, Workspace

__all__ = ["MotionFailed", "Pose", "Robot", "UnreachableTarget", "Workspace"]
