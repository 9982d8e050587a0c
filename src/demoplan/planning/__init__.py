"""Planners behind one interface, and validated planning of a task."""

from demoplan.planning.base import Outcome, Plan, Planner, PlanResult, RawPlan
from demoplan.planning.fast_downward import FastDownward
from demoplan.planning.solve import DEFAULT_PLANNER, PLANNERS, make_planner, plan, validate
from demoplan.planning.up_engines import UPEngine

__all__ = [
    "DEFAULT_PLANNER",
    "PLANNERS",
    "FastDownward",
    "Outcome",
    "Plan",
    "PlanResult",
    "Planner",
    "RawPlan",
    "UPEngine",
    "make_planner",
    "plan",
    "validate",
]
