"""Taught motions, generalised: keyframes from a demonstration, performed for new arguments."""

from demoplan.skills.keyframes import MoveSkill, learn_move_skill
from demoplan.skills.perform import Failure, MoveOutcome, perform_move

__all__ = ["Failure", "MoveOutcome", "MoveSkill", "learn_move_skill", "perform_move"]
