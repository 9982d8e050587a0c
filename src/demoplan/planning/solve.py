"""Planning a task: write its PDDL, ask a planner, map names back, validate, return."""

from __future__ import annotations

import time
from collections.abc import Callable

from demoplan.errors import ModelError, PlannerTimeout, PlanningError
from demoplan.pddl.writer import domain_to_pddl, problem_to_pddl
from demoplan.planning.base import Outcome, Plan, Planner, PlanResult, RawPlan, Step
from demoplan.planning.fast_downward import FastDownward
from demoplan.planning.up_engines import UPEngine
from demoplan.world.task import Task, simulate

#: Planners demoplan runs itself; any other name is looked up among unified-planning's engines.
PLANNERS: dict[str, Callable[[], Planner]] = {
    "fast-downward": lambda: FastDownward("session"),
    "fast-downward-inprocess": lambda: FastDownward("inprocess"),
    "fast-downward-driver": lambda: FastDownward("driver"),
}
DEFAULT_PLANNER = "fast-downward"


def make_planner(name: str = DEFAULT_PLANNER) -> Planner:
    factory = PLANNERS.get(name)
    return factory() if factory else UPEngine(name)


def plan(
    task: Task,
    planner: Planner,
    *,
    optimal: bool = False,
    timeout: float | None = None,
) -> PlanResult:
    """Solve the task; a returned plan has been replayed on the model and reaches the goal.

    A timeout is an outcome (`Outcome.TIMEOUT`), not an exception."""
    if timeout is not None and not timeout > 0:
        raise ValueError(f"a timeout is a positive number of seconds, not {timeout}")
    start = time.perf_counter()
    try:
        raw = planner.solve(
            domain_to_pddl(task.domain, task.problem),
            problem_to_pddl(task.problem, task.domain),
            optimal=optimal,
            timeout=timeout,
        )
    except PlannerTimeout as exc:
        # However the bound was hit (helper killed, search stopped), the caller sees one outcome.
        raw = RawPlan(Outcome.TIMEOUT, (), str(exc))
    seconds = time.perf_counter() - start
    if raw.outcome is not Outcome.SOLVED:
        return PlanResult(raw.outcome, None, planner.name, seconds, False, optimal, raw.log)
    found = Plan(_original_names(task, raw))
    validate(task, found)
    return PlanResult(Outcome.SOLVED, found, planner.name, seconds, True, optimal, raw.log)


def validate(task: Task, found: Plan) -> None:
    """Replay the plan on the model; raise if a step is inapplicable or the goal is missed."""
    try:
        states = simulate(task, found.steps)
    except ModelError as exc:
        raise PlanningError(f"the planner's plan is not valid for the model: {exc}") from None
    if not task.goal_reached(states[-1]):
        missing = [str(g) for g in task.problem.goal if not g.holds(states[-1])]
        raise PlanningError(f"the planner's plan does not reach the goal: {' '.join(missing)}")


def _original_names(task: Task, raw: RawPlan) -> tuple[Step, ...]:
    # Planners lower-case PDDL names; map them back to the model's spelling.
    actions = {o.name.lower(): o.name for o in task.domain.operators}
    objects = {o.lower(): o for o in task.objects}
    steps = []
    for name, args in raw.steps:
        steps.append(
            (
                actions.get(name.lower(), name),
                tuple(objects.get(a.lower(), a) for a in args),
            )
        )
    return tuple(steps)
