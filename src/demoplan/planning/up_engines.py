"""Any planning engine unified-planning knows, by name, run in a helper process.

The helper pays unified-planning's import once and is killed when a call overruns its timeout,
which bounds engines (pyperplan) that ignore the timeout they are given. Negative preconditions
are compiled away for engines that cannot handle them, and the plan mapped back.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from typing import Any, Self

from demoplan.errors import PlannerTimeout, PlanningError, UnknownNameError
from demoplan.planning.base import Outcome, RawPlan

# Seconds the helper may take beyond the engine's own timeout before it is killed.
_GRACE = 2.0


def up_solve(request: tuple[str, str, str, bool, float | None]) -> tuple[str, list[Any], str]:
    # Engines print banners and progress and warn that they ignore timeouts (the worker bounds
    # them); keep all of it off the user's terminal: the log is returned instead.
    warnings.simplefilter("ignore")
    with contextlib.redirect_stdout(io.StringIO()):
        return _up_solve(*request)


def _up_solve(
    domain: str, problem: str, engine: str, optimal: bool, timeout: float | None
) -> tuple[str, list[Any], str]:
    from unified_planning.engines import (
        CompilationKind,
        OptimalityGuarantee,
        PlanGenerationResultStatus,
    )
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import Compiler, OneshotPlanner, get_environment

    env = get_environment()
    env.credits_stream = None
    # The work cell names blocks after their colour: "red" is an object and a predicate.
    env.error_used_name = False
    if engine not in env.factory.engines:
        raise UnknownNameError("planner", engine, ["fast-downward", *env.factory.engines])
    task = PDDLReader(env).parse_problem_string(domain, problem)
    with OneshotPlanner(name=engine) as planner:
        if optimal and not planner.satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY):
            raise PlanningError(
                f"{engine} does not guarantee optimal plans; drop --optimal or pick an optimal "
                "engine (fast-downward, pyperplan-opt)"
            )
        # Compile away what the engine cannot read: negative conditions first; grounding also
        # settles the (= ?x ?y) tests that some engines refuse.
        map_backs: list[Any] = []
        chains = [[], [CompilationKind.NEGATIVE_CONDITIONS_REMOVING]]
        chains.append([CompilationKind.GROUNDING, CompilationKind.NEGATIVE_CONDITIONS_REMOVING])
        original = task
        for chain in chains:
            task, map_backs = original, []
            for kind in chain:
                with Compiler(problem_kind=task.kind, compilation_kind=kind) as compiler:
                    compiled = compiler.compile(task, kind)
                task = compiled.problem
                map_backs.append(compiled.map_back_action_instance)
            if planner.supports(task.kind):
                break
        else:
            raise PlanningError(f"{engine} does not support this kind of task: {original.kind}")
        result = planner.solve(task, timeout=timeout)
    log = "\n".join(m.message for m in result.log_messages or [])
    status = result.status
    if status in (
        PlanGenerationResultStatus.SOLVED_SATISFICING,
        PlanGenerationResultStatus.SOLVED_OPTIMALLY,
    ):
        plan = result.plan
        for map_back in reversed(map_backs):
            plan = plan.replace_action_instances(map_back)
        steps = [(a.action.name, tuple(str(p) for p in a.actual_parameters)) for a in plan.actions]
        return "solved", steps, log
    if status in (
        PlanGenerationResultStatus.UNSOLVABLE_PROVEN,
        PlanGenerationResultStatus.UNSOLVABLE_INCOMPLETELY,
    ):
        return "unsolvable", [], log
    if status is PlanGenerationResultStatus.TIMEOUT:
        return "timeout", [], log
    return "error", [], f"{status.name}: {log}"


class UPEngine:
    """A unified-planning engine by name (e.g. `pyperplan`, `fast-downward-opt`)."""

    def __init__(self, engine: str) -> None:
        self.engine = engine
        self.name = engine
        from demoplan.planning.worker import Worker  # not imported by those who never make one

        self._worker = Worker("demoplan.planning.up_engines:up_solve", f"planner {engine}")

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def warm_up(self) -> None:
        self._worker.start()

    def solve(
        self, domain_pddl: str, problem_pddl: str, *, optimal: bool, timeout: float | None
    ) -> RawPlan:
        bound = None if timeout is None else timeout + _GRACE
        try:
            status, steps, log = self._worker.call(
                (domain_pddl, problem_pddl, self.engine, optimal, timeout), bound
            )
        except PlannerTimeout:
            raise PlannerTimeout(f"{self.engine} did not finish within {timeout:g} s") from None
        except PlanningError as exc:
            if "UnknownNameError" in str(exc):
                raise PlanningError(str(exc).split("UnknownNameError: ", 1)[-1]) from None
            raise
        if status == "error":
            raise PlanningError(f"{self.engine} failed: {log}")
        outcome = {"solved": Outcome.SOLVED, "unsolvable": Outcome.UNSOLVABLE}.get(
            status, Outcome.TIMEOUT
        )
        return RawPlan(outcome, tuple((n, tuple(a)) for n, a in steps), log)

    def close(self) -> None:
        self._worker.close()
