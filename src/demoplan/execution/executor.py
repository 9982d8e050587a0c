"""Executing a validated plan in a world, watching every step: the only place that monitors.

A `World` is where steps happen and are seen: the simulated work cell (the arm performs the
taught motion, the camera reads the scene) or the symbolic world (a model of the cell's true
dynamics). Before each step the world is observed and compared with what the model expects at
that point; after it, with the model's prediction:

* everything as predicted — carry on;
* the step did its job but the scene differs elsewhere (a person moved a block, or the model
  does not know a side effect) — replan from the perceived state and carry on;
* the step's own effects did not happen — stop, report expected against observed in sentences,
  and return the diagnosis (only when the robot did its part: a failed motion is the robot's
  fault, not the model's);
* the camera cannot see what the step needs (an object, or a fact the step depends on) — stop
  and say what it cannot see: the robot never acts on a fact it did not observe.

A plan is only ever executed after it was validated on the model. `Run` executes one step at a
time (what a person stepping through a plan uses); `Executor.run` runs it to the end.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from demoplan.diagnosis import diagnose, explain
from demoplan.execution.result import (
    Execution,
    Notice,
    Noticed,
    Outcome,
    Performed,
    StepFailure,
    StepRecord,
)
from demoplan.execution.world import World
from demoplan.induction import Demonstration
from demoplan.planning import Plan, Planner, plan, validate
from demoplan.planning.base import Step
from demoplan.world.language import NO_WORDS, Words, no_longer, sentence
from demoplan.world.model import Atom, State
from demoplan.world.task import Task

if TYPE_CHECKING:
    from demoplan.world.percept import Percept

#: Called before each step with its index: where a scripted person may change the scene.
BetweenSteps = Callable[[int], None]


class Executor:
    def __init__(
        self,
        world: World,
        planner: Planner,
        evidence: Mapping[str, Sequence[Demonstration]],
        say: Callable[[str], None] = print,
        max_replans: int = 10,
        optimal: bool = False,
        words: Words = NO_WORDS,
    ) -> None:
        self.world = world
        self.planner = planner
        self.evidence = evidence
        self.say = say
        self.max_replans = max_replans
        #: Replan with an optimal search (the fewest steps), as the first plan was.
        self.optimal = optimal
        #: Size words for the blocks in what the run says ("the small red disc").
        self.words = words

    def start(self, task: Task, initial: Plan) -> Run:
        """A run of `initial`, which must be a plan the model validates for `task`."""
        validate(task, initial)  # never execute a plan the model does not vouch for
        return Run(self, task, list(initial.steps))

    def run(
        self,
        task: Task,
        initial: Plan | None = None,
        between_steps: BetweenSteps | None = None,
    ) -> Execution:
        """Execute `initial` (a plan validated for `task`) or a plan found now, to the end."""
        if initial is None:
            found = plan(task, self.planner, optimal=self.optimal)
            if not found.solved or found.plan is None:
                return Execution(Outcome.NO_PLAN, explanation=explain(task, words=self.words))
            initial = found.plan
        current = self.start(task, initial)
        while not current.done:
            if between_steps is not None:
                between_steps(current.index)
            current.step()
        return current.result


class Run:
    """One plan being executed; `step()` performs the next step (replanning first if the scene
    changed) until `done`."""

    def __init__(self, executor: Executor, task: Task, steps: list[Step]) -> None:
        self.executor = executor
        self.world = executor.world
        self.task = task
        self.steps = steps
        self.expected = task.problem.init
        self.index = 0
        self.done = False
        self.result = Execution(Outcome.SUCCESS, plans=[list(steps)])
        self._strangers: set[str] = set()

    @property
    def remaining(self) -> list[Step]:
        return list(self.steps)

    def stop(self) -> Execution:
        """End the run here (a person pressed Stop); the arm is already at rest between steps."""
        if not self.done:
            self._finish(Outcome.STOPPED, self.world.observe().state)
            self.result.notices.append(
                Notice(Noticed.SCENE_CHANGED, f"stopped by the person before step {self.index + 1}")
            )
        return self.result

    def step(self) -> StepRecord | None:
        """Perform the next step; None when the run ended without performing one."""
        if self.done:
            return None
        percept = self._look(f"before step {self.index + 1}")
        if percept is None:
            return None
        seen, unknown = percept.state, percept.unknown
        if _known(seen, unknown) != _known(self.expected, unknown):
            if not percept.complete:
                # A plan from a partial view would treat what is unseen as false.
                self._cannot_see(percept.unknown, percept, f"before step {self.index + 1}")
                return None
            changes = self._changes(self.expected, seen, unknown)
            self._notice(
                Noticed.SCENE_CHANGED,
                f"The scene changed before step {self.index + 1}: {changes}. Replanning from "
                "what I see.",
            )
            self.task = _from(self.task, seen)
            self.expected = seen
            if not self._replan():
                return None
        if not self.steps:
            self._finish_at_goal(percept)
            return None
        step = self.steps[0]
        ground = self.task.ground_action(*step)
        if _blind(step, ground.pos | ground.neg, percept):
            self._cannot_see(ground.pos | ground.neg, percept, f"before {_text(step)}", step)
            return None
        self.steps.pop(0)
        return self._perform(step, seen)

    # -- one step -------------------------------------------------------------------------

    def _perform(self, step: Step, before: State) -> StepRecord:
        task, say = self.task, self.executor.say
        ground = task.ground_action(*step)
        say(f"    Executing {_text(step)} ...")
        started, simulated = time.perf_counter(), self.world.time
        performed = self.world.perform(step, task)
        after = self._look(f"after {_text(step)}")
        record = StepRecord(
            step=step,
            before=before,
            predicted=ground.apply(self.expected),
            observed=after.state if after is not None else frozenset(),
            unknown=after.unknown if after is not None else frozenset(),
            seconds=time.perf_counter() - started,
            simulated=self.world.time - simulated,
            failure=performed.failure,
            note=performed.detail,
        )
        self.result.steps.append(record)
        self.index += 1
        if after is None:  # the camera failed: the run already ended, saying so
            self.result.failure = performed.failure
            return record
        if performed.failure is not None:
            self._robot_failed(step, performed, before, after)
            return record
        effects = ground.add | ground.delete
        if _blind(step, effects, after):
            self._cannot_see(effects, after, f"after {_text(step)}", step)
            return record
        if not ground.effects_hold(after.state):
            zones = {a for a in step[1] if a in after.strangers}
            if zones:
                where = ", ".join(f"zone {z}" for z in sorted(zones))
                self._notice(
                    Noticed.UNKNOWN_OBJECT,
                    f"{_text(step)} did not do what the model predicts: something I do not know "
                    f"is on {where}. The model is not to blame; clear it and run again.",
                )
                self._finish(Outcome.STEP_FAILED, after.state)
                return record
            diagnosis = diagnose(
                task.domain.operator(step[0]), step[1], self.expected, record.predicted,
                after.state, self.executor.evidence.get(step[0], ()), task.domain.vocabulary,
                task.objects, words=self.executor.words,
            )  # fmt: skip
            self.result.diagnosis = diagnosis
            self._notice(
                Noticed.MODEL_WRONG,
                f"{_text(step)} did not do what the model predicts, and the robot did its part: "
                "the model is wrong",
            )
            self._finish(Outcome.STEP_FAILED, after.state)
            return record
        predicted_known = _known(record.predicted, after.unknown)
        if _known(after.state, after.unknown) != predicted_known:
            if not after.complete:
                self._cannot_see(after.unknown, after, f"after {_text(step)}", step)
                return record
            side = self._changes(record.predicted, after.state, after.unknown)
            self._notice(Noticed.SIDE_EFFECT, f"Also changed, not predicted: {side}.")
            # Go on from what is there, with a plan made for it.
            self.task = _from(task, after.state)
            self.expected = after.state
            if self.steps:
                self._replan()
        else:
            self.expected = record.predicted
        return record

    def _robot_failed(
        self, step: Step, performed: Performed, before: State, after: Percept
    ) -> None:
        """The robot could not do its part. If the step's object is not where it was seen, a
        person moved it: the scene changed, and a plan from what is seen now carries on.
        Otherwise it is the robot's failure: no edit of the model would help."""
        failure = performed.failure
        assert failure is not None
        moved = next(
            (a for a in step[1] if _placement(before, a) != _placement(after.state, a)), None
        )
        if failure is StepFailure.GRASP and moved is not None:
            self._notice(
                Noticed.SCENE_CHANGED,
                f"{moved.replace('_', ' ').capitalize()} was not where I saw it when I reached "
                f"for it ({performed.detail}): the scene changed. Replanning from what I see.",
            )
            if not after.complete:
                self._cannot_see(after.unknown, after, f"after {_text(step)}", step)
                return
            self.task = _from(self.task, after.state)
            self.expected = after.state
            self._replan()
            return
        kind = {
            StepFailure.GRASP: Noticed.GRASP_FAILED,
            StepFailure.GRASP_LOST: Noticed.GRASP_LOST,
        }.get(failure, Noticed.MOTION_FAILED)
        self._notice(
            kind,
            f"The robot could not do {_text(step)}: {performed.detail or failure.value} "
            f"({kind.value}; the model is not to blame).",
        )
        self.result.failure = failure
        self._finish(Outcome.STEP_FAILED, after.state)

    def _look(self, when: str) -> Percept | None:
        """A percept from the camera; an unusable image is read again once, and if it is still
        unusable the run stops (None). Objects the scene does not list are reported once."""
        percept = self.world.observe()
        if percept.fault:
            self._notice(Noticed.CAMERA_GLITCH, f"The camera image {when} was unusable "
                         f"({percept.fault}); reading it again.")  # fmt: skip
            percept = self.world.observe()
            if percept.fault:
                self._notice(
                    Noticed.CAMERA_FAILED,
                    f"The camera image is unusable {when} ({percept.fault}); I stopped, with the "
                    "arm at rest: check the camera.",
                )
                self._finish(Outcome.CAMERA_FAILED, self.expected)
                return None
        new = sorted(percept.strangers - self._strangers)
        if new:
            self._strangers |= set(new)
            where = ", ".join(z if " " in z else f"zone {z}" for z in new)
            self._notice(
                Noticed.UNKNOWN_OBJECT,
                f"Something I do not know stands on {where}; I keep clear of it.",
            )
        return percept

    def _notice(self, kind: Noticed, text: str) -> None:
        self.executor.say(f"    {text}")
        self.result.notices.append(Notice(kind, text, self.index))

    def _replan(self) -> bool:
        """A validated plan from the (perceived) initial state; False — with the outcome set —
        when the replanning budget is spent or there is no plan."""
        result = self.result
        if result.replans >= self.executor.max_replans:
            self._notice(
                Noticed.SCENE_CHANGED, f"gave up after {self.executor.max_replans} replans"
            )
            self._finish(Outcome.GOAL_NOT_REACHED, self.expected)
            return False
        result.replans += 1
        found = plan(self.task, self.executor.planner, optimal=self.executor.optimal)
        if not found.solved or found.plan is None:
            result.explanation = explain(self.task, words=self.executor.words)
            self._finish(Outcome.NO_PLAN, self.expected)
            return False
        self.steps = list(found.plan.steps)
        result.plans.append(list(self.steps))
        shown = " ".join(_text(s) for s in self.steps) or "(nothing to do)"
        self.executor.say(f"    New plan, validated against the model: {shown}")
        return True

    # -- endings --------------------------------------------------------------------------

    def _finish(self, outcome: Outcome, final: State) -> None:
        self.result.outcome = outcome
        self.result.final_state = final
        self.done = True

    def _finish_at_goal(self, percept: Percept) -> None:
        goal_atoms = frozenset(lit.atom for lit in self.task.problem.goal)
        if _blind(None, goal_atoms, percept):
            self._cannot_see(goal_atoms, percept, "at the end")
            return
        reached = self.task.goal_reached(percept.state)
        self._finish(Outcome.SUCCESS if reached else Outcome.GOAL_NOT_REACHED, percept.state)

    def _cannot_see(
        self, needed: frozenset[Atom], percept: Percept, when: str, step: Step | None = None
    ) -> None:
        """Stop: what the run needs now is not observed (`when` says at which moment)."""
        vocab, objects = self.task.domain.vocabulary, self.task.objects
        hidden = sorted(o for o in (step[1] if step else ()) if o in percept.unseen)
        hidden = hidden or sorted(percept.unseen)
        undecided = sorted(a for a in needed if a in percept.unknown)
        if hidden:
            what = f"I cannot see {', '.join(o.replace('_', ' ') for o in hidden)} {when}"
        else:
            words = self.executor.words
            facts = " or ".join(sentence(a, objects, vocab, words) for a in undecided[:3])
            what = f"I cannot tell from the camera whether {facts} {when}"
        message = f"{what}; I will not act on what I did not observe: clear the camera's view."
        self._notice(Noticed.CANNOT_SEE, message)
        self.result.unseen = tuple(sorted(percept.unseen))
        self._finish(Outcome.CANNOT_SEE, percept.state)

    def _changes(self, expected: State, seen: State, unknown: frozenset[Atom]) -> str:
        vocab, objects = self.task.domain.vocabulary, self.task.objects
        expected, seen = _known(expected, unknown), _known(seen, unknown)
        # Where blocks are says it all; emptiness and clearness follow from it.
        shown = ("at", "on", "held")
        gone = [a for a in sorted(expected - seen) if a.predicate in shown]
        new = [a for a in sorted(seen - expected) if a.predicate in shown]
        if not gone and not new:
            gone, new = sorted(expected - seen), sorted(seen - expected)
        words = self.executor.words
        parts = [sentence(a, objects, vocab, words) for a in new]
        parts += [no_longer(sentence(a, objects, vocab, words)) for a in gone]
        return "; ".join(parts)


def _placement(s: State, obj: str) -> frozenset[Atom]:
    """Where a block stands (its `at`/`on` facts) in a state."""
    return frozenset(a for a in s if a.predicate in ("at", "on", "held") and a.args[0] == obj)


def _known(s: State, unknown: frozenset[Atom]) -> State:
    return s - unknown if unknown else s


def _blind(step: Step | None, needed: frozenset[Atom], percept: Percept) -> bool:
    """Whether the percept leaves a needed fact, or an object of the step, undecided."""
    if any(a in percept.unknown for a in needed):
        return True
    return step is not None and any(o in percept.unseen for o in step[1])


def _from(task: Task, init: State) -> Task:
    return Task(task.domain, replace(task.problem, init=init))


def _text(step: Step) -> str:
    return f"({' '.join((step[0], *step[1]))})"
