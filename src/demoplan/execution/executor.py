"""Executing a validated plan on a robot, watching every step.

Before each step the scene is perceived and compared with what the model expects at that point;
after it, with the model's prediction. Three things can happen:

* everything as predicted — carry on;
* the step did its job but the scene differs elsewhere (a person moved a block, or the model
  does not know a side effect) — replan from the perceived state and carry on;
* the step's own effects did not happen — stop (the skill has already set down anything it held
  and retreated), report expected against observed in sentences, and return the diagnosis.

A plan is only ever executed after the planner's plan was validated on the model.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from demoplan.diagnosis import diagnose, explain
from demoplan.execution.result import Execution, Outcome, StepRecord
from demoplan.induction import Demonstration
from demoplan.perception.observe import Observation
from demoplan.perception.perceivers import CameraPerceiver
from demoplan.planning import Plan, Planner, plan, validate
from demoplan.planning.base import Step
from demoplan.robots.base import Robot
from demoplan.scene.model import Scene
from demoplan.skills import Failure, MoveSkill, perform_move
from demoplan.world.language import sentence
from demoplan.world.model import State
from demoplan.world.task import Task

#: Called before each step with its index: where a scripted person may change the scene.
BetweenSteps = Callable[[int], None]


class Executor:
    def __init__(
        self,
        robot: Robot,
        perceiver: CameraPerceiver,
        scene: Scene,
        planner: Planner,
        skills: dict[str, MoveSkill],
        demos: Sequence[Demonstration],
        say: Callable[[str], None] = print,
        frame: Callable[[str], None] | None = None,
    ) -> None:
        self.robot = robot
        self.perceiver = perceiver
        self.scene = scene
        self.planner = planner
        self.skills = skills
        self.demos = list(demos)
        self.say = say
        self.frame = frame or (lambda label: None)

    def run(
        self,
        task: Task,
        initial: Plan | None = None,
        max_replans: int = 10,
        between_steps: BetweenSteps | None = None,
    ) -> Execution:
        """Execute `initial` (a plan validated for `task`) or a plan found now."""
        result = Execution(Outcome.NO_PLAN)
        if initial is None:
            found = plan(task, self.planner)
            if not found.solved or found.plan is None:
                result.explanation = explain(task)
                return result
            initial = found.plan
        validate(task, initial)  # never execute a plan the model does not vouch for
        steps = list(initial.steps)
        result.plans.append(list(steps))
        expected = task.problem.init
        index = 0
        while steps:
            if between_steps is not None:
                between_steps(index)
            blocks, percept = self.perceiver.look()
            seen = percept.state
            if seen != expected:
                changes = self._changes(expected, seen, task)
                self.say(f"    The scene changed: {changes}. Replanning from what I see.")
                result.messages.append(f"scene changed before step {index + 1}: {changes}")
                task = _from(task, seen)
                replanned = self._replan(task, result, max_replans)
                if replanned is None:
                    result.final_state = seen
                    return result
                steps = replanned
                expected = seen
                if not steps:
                    break
            step = steps.pop(0)
            record = self._step(task, step, expected, blocks)
            result.steps.append(record)
            index += 1
            ground = task.ground_action(*step)
            if record.failure is not None or not ground.effects_hold(record.observed):
                result.outcome = Outcome.STEP_FAILED
                result.failure = record.failure or "effects not observed"
                result.diagnosis = diagnose(
                    task.domain.operator(step[0]), step[1], expected, record.predicted,
                    record.observed, self.demos, task.domain.vocabulary, task.objects,
                )  # fmt: skip
                result.final_state = record.observed
                return result
            if record.observed != record.predicted:
                side = self._changes(record.predicted, record.observed, task)
                self.say(f"    Also changed, not predicted: {side}.")
                result.messages.append(f"after {record.text}: not predicted: {side}")
                # Go on from what is there, with a plan made for it.
                task = _from(task, record.observed)
                expected = record.observed
                if steps:
                    replanned = self._replan(task, result, max_replans)
                    if replanned is None:
                        result.final_state = record.observed
                        return result
                    steps = replanned
            else:
                expected = record.predicted
        final = self.perceiver.percept().state
        result.final_state = final
        reached = task.goal_reached(final)
        result.outcome = Outcome.SUCCESS if reached else Outcome.GOAL_NOT_REACHED
        return result

    def _replan(self, task: Task, result: Execution, max_replans: int) -> list[Step] | None:
        """A validated plan from the task's (perceived) initial state, or `None` — with the
        outcome set — when the replanning budget is spent or there is no plan."""
        if result.replans >= max_replans:
            result.outcome = Outcome.GOAL_NOT_REACHED
            result.messages.append(f"gave up after {max_replans} replans")
            return None
        result.replans += 1
        found = plan(task, self.planner)
        if not found.solved or found.plan is None:
            result.outcome = Outcome.NO_PLAN
            result.explanation = explain(task)
            return None
        steps = list(found.plan.steps)
        result.plans.append(list(steps))
        self.say(
            f"    New plan, validated: {' '.join(_text(s) for s in steps) or '(nothing to do)'}"
        )
        return steps

    def _step(self, task: Task, step: Step, before: State, blocks: list[Observation]) -> StepRecord:
        name, args = step
        skill = self.skills.get(name)
        if skill is None:
            raise KeyError(f"no taught motion for action '{name}'")
        block, zone = args[0], _target_zone(task, step)
        self.say(f"    Executing {_text(step)} ...")
        self.frame(f"before {_text(step)}")
        seen = {o.name: o for o in blocks}
        started, simulated = time.perf_counter(), self.robot.time
        outcome = perform_move(
            self.robot, skill, seen[block], self.scene.zone(zone), self.scene.table.height,
            list(seen.values()),
        ) if block in seen else None  # fmt: skip
        observed = self.perceiver.percept().state
        self.frame(f"after {_text(step)}")
        predicted = task.ground_action(name, args).apply(before)
        return StepRecord(
            step=step,
            predicted=predicted,
            observed=observed,
            seconds=time.perf_counter() - started,
            simulated=self.robot.time - simulated,
            failure=_failure(Failure.PERCEPTION if outcome is None else outcome.failure),
            note="" if outcome is None else outcome.detail,
        )

    def _changes(self, expected: State, seen: State, task: Task) -> str:
        vocab = task.domain.vocabulary
        objects = task.objects
        # Where blocks are says it all; emptiness and clearness follow from it.
        shown = ("at", "on", "held")
        gone = [a for a in sorted(expected - seen) if a.predicate in shown]
        new = [a for a in sorted(seen - expected) if a.predicate in shown]
        if not gone and not new:
            gone, new = sorted(expected - seen), sorted(seen - expected)
        parts = [sentence(a, objects, vocab) for a in new]
        parts += [f"no longer {sentence(a, objects, vocab)}" for a in gone]
        return "; ".join(parts)


def _failure(failure: Failure | None) -> str | None:
    return None if failure is None else failure.value


def _from(task: Task, init: State) -> Task:
    return Task(task.domain, replace(task.problem, init=init))


def _text(step: Step) -> str:
    return f"({' '.join((step[0], *step[1]))})"


def _target_zone(task: Task, step: Step) -> str:
    """The zone an action puts its block on: its add effect `at(block, zone)`."""
    ground = task.ground_action(*step)
    for atom in sorted(ground.add):
        if atom.predicate == "at":
            return atom.args[1]
    zones = [a for a in step[1] if task.objects.get(a) == "zone"]
    if zones:
        return zones[-1]
    raise KeyError(f"{_text(step)} puts its block on no zone")
