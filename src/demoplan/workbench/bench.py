"""The workbench: everything a person does with demoplan, as one application layer.

One `Workbench` per person's session holds the scene, the action library, the goal, the last
plan and the last run. Front ends — the command line, the studio, the paper's study — are thin:
they call these operations, each of which returns values and emits an event (`events`) that a
front end shows and a session log records. If a front end can do something this class cannot,
this class is missing an operation.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from demoplan.demonstration.recording import Recording
from demoplan.demonstration.segment import segment
from demoplan.diagnosis import Diagnosis, Explanation, explain
from demoplan.diagnosis.diagnose import Suggestion, diagnose_refusal
from demoplan.errors import DemoplanError, ModelError, UnknownNameError
from demoplan.execution.executor import BetweenSteps, Executor, Run
from demoplan.execution.result import Execution, Outcome, StepRecord
from demoplan.execution.world import RecordingWorld, Taught, TeachingWorld
from demoplan.induction import (
    AddEffect,
    AddPrecondition,
    Edit,
    Lift,
    Policy,
    RemoveEffect,
    RemovePrecondition,
    Rename,
    Unlift,
)
from demoplan.induction.action import Change, Generalise, Specialise, TaughtAction
from demoplan.induction.proposals import Proposal
from demoplan.library import ActionLibrary, SavedAction
from demoplan.pddl.writer import domain_to_pddl, operator_to_pddl
from demoplan.planning import Plan, Planner, PlanResult, plan
from demoplan.planning.base import Step
from demoplan.scene.model import Block, Scene, colour_of
from demoplan.scene.state import scene_objects, size_words
from demoplan.skills.keyframes import learn_move_skill
from demoplan.workbench.events import Event, EventKind, EventLog
from demoplan.world.cell import cell_vocabulary
from demoplan.world.language import Words, literal_sentence, operator_sentences, phrase, sentence
from demoplan.world.model import Atom, Literal, Vocabulary, pos
from demoplan.world.percept import Percept
from demoplan.world.reading import SentenceReader
from demoplan.world.task import Domain, Problem, Task

DOMAIN_NAME = "workcell"


@dataclass(frozen=True)
class RoleView:
    role: str
    #: The objects it was in the demonstrations (in order, each once), and its type.
    demonstrated: str
    type: str
    generalised: bool
    #: "the red block" when fixed, "any block" when generalised.
    reads: str


@dataclass(frozen=True)
class ActionView:
    """An action as a person reads it."""

    name: str
    needs: tuple[str, ...]
    does: tuple[str, ...]
    proposals: tuple[Proposal, ...]
    roles: tuple[RoleView, ...]
    pddl: str
    demonstrations: int
    changes: tuple[str, ...]
    can_undo: bool
    can_redo: bool
    saved: bool
    #: What the learner left out and why (for experts), and changes that no longer apply.
    notes: tuple[str, ...] = ()
    skipped: tuple[str, ...] = ()


@dataclass(frozen=True)
class Fix:
    """A suggested change to an action, in the person's words, ready to accept."""

    action: str
    change: Change
    text: str
    reason: str


@dataclass
class _Session:
    """What the person is working on now."""

    goal: tuple[Literal, ...] = ()
    percept: Percept | None = None
    plan: PlanResult | None = None
    task: Task | None = None
    run: Run | None = None
    execution: Execution | None = None
    explanation: Explanation | None = None
    #: The last step the person refused, with the conditions that would forbid it.
    refusal: Diagnosis | None = None
    fixes: list[Fix] = field(default_factory=list)
    #: Actions changed since they were saved, and, for a renamed one, the name it was saved as.
    dirty: set[str] = field(default_factory=set)
    saved_as: dict[str, str] = field(default_factory=dict)


class Workbench:
    def __init__(
        self,
        world: TeachingWorld,
        planner: Planner,
        library: ActionLibrary | None = None,
        *,
        vocabulary: Vocabulary | None = None,
        policy: Policy = Policy.CHANGED,
        pictures: bool = False,
        optimal: bool = False,
    ) -> None:
        self.world = world
        self.planner = planner
        #: Plans of the fewest steps (an optimal search; slower on big cells) instead of the
        #: first good plan found.
        self.optimal = optimal
        self.vocabulary = vocabulary or cell_vocabulary()
        self.library = library
        self.policy = policy
        self.events = EventLog()
        self.actions: dict[str, SavedAction] = {}
        self.problems: tuple[str, ...] = ()
        self.session = _Session()
        #: Every block of the scenes set out so far, by name: a block taken out of the cell and
        #: put back keeps its shape and size.
        self._blocks: dict[str, Block] = {}
        self._words: Words = {}
        self._remember(world.scene.blocks)
        if library is not None:
            contents = library.load()
            self.actions = dict(contents.actions)
            self.problems = tuple(str(p) for p in contents.problems)
        self._sync_skills()
        # Pictures cost a render each: taken only for front ends that show or keep them.
        world.on_frame = self._frame if pictures else None

    # -- events ---------------------------------------------------------------------------

    def emit(self, kind: EventKind, text: str, **data: Any) -> Event:
        return self.events.emit(Event(kind, text, data))

    def say(self, text: str) -> None:
        self.emit(EventKind.NARRATION, text)

    def _frame(self, label: str, image: Any) -> None:
        self.events.emit(Event(EventKind.FRAME, label, image=image))

    # -- the scene --------------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        return self.world.scene

    def load_scene(self, scene: Scene) -> Percept:
        """Set the cell up as the scene says, and look at it."""
        self.world.arrange(scene)
        self._remember(scene.blocks)
        self.session.plan = self.session.run = self.session.refusal = None
        blocks = ", ".join(b.name.replace("_", " ") for b in scene.blocks) or "no blocks"
        zones = ", ".join(z.name for z in scene.zones)
        self.emit(EventKind.SCENE_LOADED, f"the cell: zones {zones}; {blocks}")
        return self.perceive()

    def perceive(self) -> Percept:
        percept = self.world.observe()
        self.session.percept = percept
        text = self.describe_state(percept.state)
        if percept.fault:
            text = f"nothing: the camera image is unusable ({percept.fault})"
        if percept.unseen and not percept.fault:
            text += f"; cannot see {', '.join(sorted(percept.unseen))}"
        if percept.strangers:
            zones = ", ".join(z if " " in z else f"zone {z}" for z in sorted(percept.strangers))
            text += f"; something unknown stands on {zones}"
        objects = scene_objects(self.scene)
        self.emit(
            EventKind.PERCEIVED,
            text,
            state=[str(a) for a in sorted(percept.state)],
            sentences=[self._sentence(a, objects) for a in sorted(percept.state)],
            unknown=[str(a) for a in sorted(percept.unknown)],
        )
        return percept

    def place_by_hand(self, block: str, target: str) -> Percept:
        """A person puts a block on a zone or a block (the human in the cell)."""
        self.world.place_by_hand(block, target)
        self.emit(
            EventKind.PERSON_MOVED_BLOCK,
            f"a person put {self._phrase(block)} on {self._phrase(target)}",
            block=block,
            target=target,
        )
        return self.perceive()

    def arrange(self, placements: Mapping[str, str]) -> Percept:
        """A person sets the blocks out: each named block on the zone (or the block) given;
        the scene's other blocks leave the cell."""
        base = self.world.scene
        zones = {z.name for z in base.zones}
        known = {**self._blocks, **{b.name: b for b in base.blocks}}
        blocks = [
            (known.get(name) or Block(colour_of(name))).set_on(target, zones)
            for name, target in placements.items()
        ]
        return self.load_scene(replace(base, blocks=tuple(blocks)))

    def describe_state(self, state: frozenset[Atom]) -> str:
        objects = scene_objects(self.scene)
        placed = [a for a in sorted(state) if a.predicate in ("at", "on", "held")]
        return "; ".join(self._sentence(a, objects) for a in placed) or "nothing"

    # -- teaching ---------------------------------------------------------------------------

    def demonstrate(
        self,
        name: str,
        block: str,
        target: str,
        *,
        seed: int = 0,
        generalise: Sequence[str] = (),
        policy: Policy | None = None,
    ) -> ActionView:
        """A scripted person demonstrates moving `block` onto `target`; the action `name` is
        taught from it (or, if it exists, learns from it as another demonstration)."""
        self.scene.block(block)  # refuse unknown names before anything moves
        self.scene.target(target)
        self.emit(
            EventKind.DEMONSTRATION_STARTED,
            f"a person demonstrates {name}: {self._phrase(block)} onto {self._phrase(target)}",
        )
        taught = self.world.demonstrate(block, target, seed=seed)
        return self._learn(name, taught, generalise, policy)

    def start_demonstration(self) -> None:
        """From now on the person's teleoperation is recorded (a world that records motion)."""
        self._recorder().start_recording()
        self.emit(EventKind.DEMONSTRATION_STARTED, "recording a demonstration")

    def stop_demonstration(
        self, name: str, *, generalise: Sequence[str] = (), policy: Policy | None = None
    ) -> ActionView:
        """Stop recording; the action `name` is taught from the motion (or learns from it)."""
        taught = self._recorder().stop_recording()
        return self._learn(name, taught, generalise, policy)

    def _recorder(self) -> RecordingWorld:
        if not isinstance(self.world, RecordingWorld):
            raise DemoplanError("this world records no motion: demonstrate in the work cell")
        return self.world

    def demonstrate_from_recording(
        self,
        name: str,
        path: str | Path,
        *,
        generalise: Sequence[str] = (),
        policy: Policy | None = None,
    ) -> ActionView:
        """Teach from a saved recording (`.npz`) instead of demonstrating now."""
        recording = Recording.load(path)
        table = float(recording.meta.get("table_height", self.scene.table.height))
        taught = Taught(
            segment(recording, source=str(path)),
            recording.to_bytes(),
            learn_move_skill(recording, table, source=str(path)),
        )
        return self._learn(name, taught, generalise, policy)

    def _learn(
        self, name: str, taught: Taught, generalise: Sequence[str], policy: Policy | None
    ) -> ActionView:
        # A recording does not know what the person will call the action: now it is named.
        demo = replace(taught.demonstration, action=name)
        taught = replace(taught, demonstration=demo)
        self.emit(
            EventKind.DEMONSTRATED,
            f"observed {demo.label()}",
            demonstration=demo.to_json(),
        )
        existing = self.find(name)
        if existing is None:
            action = TaughtAction(
                name,
                (demo,),
                policy or self.policy,
                frozenset(generalise),
            )
            action.model(self.vocabulary)  # refuse what cannot be learned before keeping it
            saved = SavedAction(action, taught.skill, (taught.recording,))
            verb = "learned"
        else:
            action = existing.action.with_demonstration(demo, self.vocabulary)
            action.model(self.vocabulary)
            saved = SavedAction(
                action,
                existing.skill or taught.skill,
                (*existing.recordings, taught.recording),
                existing.revision,
            )
            verb = f"learned again from {len(action.demonstrations)} demonstrations"
        self.actions[saved.name] = saved
        self.session.dirty.add(saved.name)
        self._sync_skills()
        view = self.view(saved.name)
        self.emit(
            EventKind.ACTION_LEARNED,
            f"{view.name} {verb}",
            action=view.name,
            pddl=view.pddl,
            needs=list(view.needs),
            does=list(view.does),
        )
        return view

    # -- actions ----------------------------------------------------------------------------

    def action(self, name: str) -> SavedAction:
        found = self.find(name)
        if found is None:
            raise UnknownNameError("action", name, self.actions, "the library")
        return found

    def find(self, name: str) -> SavedAction | None:
        """The action of that name (in any case), if there is one."""
        return {n.lower(): a for n, a in self.actions.items()}.get(name.lower())

    def view(self, name: str) -> ActionView:
        saved = self.action(name)
        action = saved.action
        model = action.model(self.vocabulary)
        needs, does = operator_sentences(model.operator, self.vocabulary, model.constants)
        demo = action.demonstrations[0]
        roles = []
        for role in action.roles:
            obj = demo.role_map[role]
            type_ = demo.objects[obj]
            lifted = role in action.lifted
            reads = (
                f"any {type_}" if lifted else phrase(obj, demo.objects, self.vocabulary, self.words)
            )
            shown = dict.fromkeys(d.role_map[role] for d in action.demonstrations)
            roles.append(RoleView(role, ", ".join(shown), type_, lifted, reads))
        return ActionView(
            name=saved.name,
            needs=tuple(needs),
            does=tuple(does),
            proposals=tuple(action.proposals(self.vocabulary)),
            roles=tuple(roles),
            pddl=operator_to_pddl(model.operator),
            demonstrations=len(action.demonstrations),
            changes=tuple(action.describe(c, self.vocabulary) for c in action.changes),
            can_undo=bool(action.changes),
            can_redo=bool(action.undone),
            saved=saved.name not in self.session.dirty and saved.revision > 0,
            notes=model.notes,
            skipped=model.skipped,
        )

    def change(self, name: str, change: Change) -> ActionView:
        """Apply one change to an action (refused, with the reason, when it does not apply)."""
        saved = self.action(name)
        before = saved.action
        after = before.change(change, self.vocabulary)
        return self._changed(saved, after, before.describe(after.changes[-1], self.vocabulary))

    def add_condition(self, name: str, text: str) -> ActionView:
        return self.change(name, AddPrecondition(self.read_literal(name, text)))

    def remove_condition(self, name: str, text: str) -> ActionView:
        return self.change(name, RemovePrecondition(self.read_literal(name, text)))

    def add_effect(self, name: str, text: str) -> ActionView:
        return self.change(name, AddEffect(self.read_literal(name, text)))

    def remove_effect(self, name: str, text: str) -> ActionView:
        return self.change(name, RemoveEffect(self.read_literal(name, text)))

    def generalise(self, name: str, role: str) -> ActionView:
        return self.change(name, Generalise(role.removeprefix("?")))

    def specialise(self, name: str, role: str) -> ActionView:
        return self.change(name, Specialise(role.removeprefix("?")))

    def rename(self, name: str, new_name: str) -> ActionView:
        if new_name.lower() != name.lower() and self.find(new_name) is not None:
            raise ModelError(f"there is already an action called {new_name}; pick another name")
        return self.change(name, Rename(new_name))

    def undo(self, name: str) -> ActionView:
        saved = self.action(name)
        after, undone = saved.action.undo()
        return self._changed(
            saved, after, f"undid: {saved.action.describe(undone, self.vocabulary)}"
        )

    def redo(self, name: str) -> ActionView:
        saved = self.action(name)
        after, again = saved.action.redo()
        return self._changed(
            saved, after, f"redid: {saved.action.describe(again, self.vocabulary)}"
        )

    def read_literal(self, name: str, text: str) -> Literal:
        """A condition or effect about an action's objects and roles, in its own sentences."""
        action = self.action(name).action
        reader = SentenceReader(self.vocabulary, action.terms(self.vocabulary), equality=True)
        return reader.literal(text)

    def sentence_of(self, name: str, lit: Literal) -> str:
        """How an action's literal (over its terms) reads."""
        action = self.action(name).action
        return literal_sentence(lit, action.terms(self.vocabulary), self.vocabulary)

    def _changed(self, saved: SavedAction, after: TaughtAction, what: str) -> ActionView:
        old_name = saved.name
        before_pddl = operator_to_pddl(saved.action.operator(self.vocabulary))
        updated = saved.with_action(after)
        if updated.name != old_name:
            del self.actions[old_name]
            self.session.dirty.discard(old_name)
            if saved.revision > 0:
                self.session.saved_as[updated.name] = self.session.saved_as.pop(old_name, old_name)
        self.actions[updated.name] = updated
        self.session.dirty.add(updated.name)
        self._sync_skills()
        view = self.view(updated.name)
        self.emit(
            EventKind.ACTION_CHANGED,
            f"{view.name}: {what}",
            action=view.name,
            change=what,
            before=before_pddl,
            after=view.pddl,
            needs=list(view.needs),
            does=list(view.does),
        )
        return view

    def save(self, name: str | None = None) -> list[str]:
        """Write one action (or every changed one) to the library; returns the names saved."""
        if self.library is None:
            raise DemoplanError("this session has no action library to save to")
        names = [self.action(name).name] if name is not None else sorted(self.session.dirty)
        for each in names:
            saved = self.library.save(self.actions[each], self.session.saved_as.pop(each, None))
            self.actions[each] = saved
            self.session.dirty.discard(each)
            self.emit(
                EventKind.ACTION_SAVED,
                f"{each} saved to {self.library.folder_of(each)}",
                action=each,
                revision=saved.revision,
            )
        return names

    @contextmanager
    def editing(self, name: str) -> Iterator[str]:
        """A transaction on one saved action: it is loaded afresh under the library's lock,
        changed by the caller, and saved when the block ends — so edits from other sessions
        are never lost. Yields the action's name."""
        if self.library is None:
            raise DemoplanError("this session has no action library")
        with self.library.locked():
            fresh = self.library.get(name)
            stale = self.find(name)
            if stale is not None:
                del self.actions[stale.name]
            self.actions[fresh.name] = fresh
            self.session.dirty.discard(fresh.name)
            self._sync_skills()
            yield fresh.name
            self.save()

    def _sync_skills(self) -> None:
        self.world.skills = {
            name: saved.skill for name, saved in self.actions.items() if saved.skill is not None
        }

    # -- goal and plan ----------------------------------------------------------------------

    def set_goal(self, goal: str | Sequence[Literal] | Mapping[str, str]) -> tuple[Literal, ...]:
        """The goal as sentences ("the red block is on zone A and ..."), PDDL atoms, literals,
        or an arrangement of the scene (block → the zone or block it should stand on)."""
        if isinstance(goal, str):
            objects = scene_objects(self.scene)
            reader = SentenceReader(self.vocabulary, objects, words=self.words)
            literals = reader.literals(goal)
        elif isinstance(goal, Mapping):
            zones = {z.name for z in self.scene.zones}
            literals = tuple(
                pos("at" if target in zones else "on", block, target)
                for block, target in goal.items()
            )
        else:
            literals = tuple(goal)
        objects = scene_objects(self.scene)
        for lit in literals:
            self.vocabulary.check_atom(lit.atom, objects, "the goal")
        self.session.goal = literals
        self.session.plan = self.session.refusal = None
        text = self.goal_text()
        self.emit(EventKind.GOAL_SET, f"goal: {text}", goal=[str(g) for g in literals])
        return literals

    def goal_text(self) -> str:
        objects = scene_objects(self.scene)
        return " and ".join(
            literal_sentence(g, objects, self.vocabulary, self.words) for g in self.session.goal
        )

    def domain(self) -> Domain:
        """Every action of the session, as one planning domain."""
        operators, constants = [], dict[str, str]()
        for saved in self.actions.values():
            model = saved.action.model(self.vocabulary)
            operators.append(model.operator)
            constants.update(model.constants)
        return Domain(DOMAIN_NAME, self.vocabulary, tuple(operators), constants)

    def domain_pddl(self) -> str:
        return domain_to_pddl(self.domain())

    def task(self, percept: Percept | None = None) -> Task:
        """The planning task from what the camera sees now (or `percept`) to the goal."""
        if not self.session.goal:
            raise DemoplanError("no goal: say what should be true first")
        if not self.actions:
            raise DemoplanError("no action has been taught yet: demonstrate one first")
        percept = percept or self.perceive()
        domain = self.domain()
        objects = {o: t for o, t in scene_objects(self.scene).items() if o not in domain.constants}
        problem = Problem("request", DOMAIN_NAME, objects, percept.state, self.session.goal)
        return Task(domain, problem)

    def plan(self, percept: Percept | None = None) -> PlanResult:
        """Perceive, and plan with every action from what is seen to the goal."""
        task = self.task(percept)
        result = plan(task, self.planner, optimal=self.optimal)
        self.session.task, self.session.plan = task, result
        self.session.run = self.session.execution = None
        self.session.explanation = self.session.refusal = None
        if result.solved:
            assert result.plan is not None
            steps = [self.step_sentence(task, s) for s in result.plan.steps]
            self.emit(
                EventKind.PLANNED,
                f"plan of {len(steps)} step(s), validated against the model",
                steps=result.plan.ipc().splitlines(),
                sentences=steps,
                seconds=result.seconds,
            )
        else:
            self.emit(EventKind.NO_PLAN, f"no plan ({result.outcome.value})")
        return result

    def why_no_plan(self) -> Explanation:
        """Why the last plan request found nothing, with the fixes that would lift each reason."""
        task = self.session.task or self.task()
        roles = {
            obj: role
            for saved in self.actions.values()
            for role, obj in saved.action.fixed_objects().items()
        }
        explanation = explain(task, roles=roles, words=self.words)
        self.session.explanation = explanation
        self.session.refusal = None
        self.session.fixes = [
            fix
            for action, edit, reason in explanation.fixes()
            if (fix := self._fix(action, edit, reason)) is not None
        ]
        self.emit(
            EventKind.NO_PLAN,
            "why no plan: " + " ".join(explanation.lines()),
            lines=explanation.lines(),
            fixes=[f.text for f in self.session.fixes],
        )
        return explanation

    def step_sentence(self, task: Task, step: Step) -> str:
        """A plan step as a person reads it: the action, its objects, what it achieves."""
        objects, vocab, words = task.objects, self.vocabulary, self.words
        ground = task.ground_action(*step)
        said = ", ".join(phrase(a, objects, vocab, words) for a in step[1])
        result = "; ".join(sentence(a, objects, vocab, words) for a in sorted(ground.add))
        return f"{step[0]} {said}".rstrip() + (f" → {result}" if result else "")

    # -- running ----------------------------------------------------------------------------

    @property
    def fixes(self) -> list[Fix]:
        """The suggestions of the last failed run or "why no plan"."""
        return list(self.session.fixes)

    @property
    def running(self) -> Run | None:
        run = self.session.run
        return run if run is not None and not run.done else None

    def start_run(self) -> Run:
        """Begin executing the last plan (planning first when there is none)."""
        result = self.session.plan or self.plan()
        task = self.session.task
        if not result.solved or result.plan is None or task is None:
            raise DemoplanError("there is no plan to execute: set a goal the actions can reach")
        executor = Executor(
            self.world, self.planner, self._evidence(), say=self.say, optimal=self.optimal,
            words=self.words,
        )  # fmt: skip
        run = executor.start(task, result.plan)
        self.session.run = run
        self.session.fixes = []  # a new run: the last one's suggestions are gone
        self.emit(EventKind.RUN_STARTED, f"executing {len(result.plan)} step(s)")
        return run

    def step(self) -> StepRecord | None:
        """Perform the next step of the run (starting one if needed)."""
        run = self.running or self.start_run()
        total = run.index + len(run.steps)
        if run.steps:
            self.emit(
                EventKind.STEP_STARTED,
                f"executing step {run.index + 1} of {total}",
                index=run.index + 1,
                total=total,
            )
        record = run.step()
        if record is not None:
            self._report_step(run, record, total)
        if run.done:
            self._finished(run)
        return record

    def execute(self, between_steps: BetweenSteps | None = None) -> Execution:
        """Run the plan to the end, monitoring every step (replanning when the scene changes)."""
        run = self.running or self.start_run()
        while not run.done:
            if between_steps is not None:
                between_steps(run.index)
            self.step()
        assert self.session.execution is not None
        return self.session.execution

    def stop(self) -> Execution | None:
        run = self.session.run
        if run is None:
            return None
        run.stop()
        self._finished(run)
        return run.result

    def _report_step(self, run: Run, record: StepRecord, total: int) -> None:
        objects = run.task.objects
        ok = record.failure is None and run.task.ground_action(*record.step).effects_hold(
            record.observed
        )
        self.emit(
            EventKind.STEP_DONE,
            f"step {run.index} of {total}: {record.text} " + ("done" if ok else "did not work"),
            step=record.text,
            said=self.step_sentence(run.task, record.step),
            index=run.index,
            total=total,
            expected=[self._sentence(a, objects) for a in sorted(record.predicted)],
            observed=[self._sentence(a, objects) for a in sorted(record.observed)],
            seen=self.describe_state(record.observed),
            ok=ok,
        )
        if ok and not record.unknown:
            # What the robot did is evidence of what the action does, whatever the model
            # predicted: the world, not the model, decided the outcome.
            name = record.step[0]
            saved = self.find(name)
            if saved is not None:
                evidence = saved.action.execution(
                    record.step[1], self.vocabulary, record.before, record.observed,
                    scene_objects(self.scene),
                )  # fmt: skip
                self.actions[saved.name] = saved.with_action(saved.action.with_execution(evidence))
                self.session.dirty.add(saved.name)

    def _finished(self, run: Run) -> None:
        result = run.result
        self.session.execution = result
        self.session.fixes = []
        lines: list[str] = []
        if result.diagnosis is not None and result.failed_step is not None:
            lines = result.diagnosis.lines()
            name = result.failed_step.step[0]
            self.session.fixes = [
                fix for s in result.diagnosis.suggestions if (fix := self._suggested(name, s))
            ]
        if result.explanation is not None:
            lines = result.explanation.lines()
            self.session.fixes = [
                fix
                for action, edit, reason in result.explanation.fixes()
                if (fix := self._fix(action, edit, reason)) is not None
            ]
        self.emit(
            EventKind.RUN_FINISHED,
            f"run finished: {result.outcome.value}"
            + ("; the goal is reached (as perceived)" if result.outcome is Outcome.SUCCESS else ""),
            outcome=result.outcome.value,
            executed=[s.text for s in result.steps],
            plans=[Plan(tuple(p)).ipc().splitlines() for p in result.plans],
            final=[str(a) for a in sorted(result.final_state)],
            final_sentences=[
                self._sentence(a, run.task.objects) for a in sorted(result.final_state)
            ],
            diagnosis=lines,
            messages=list(result.messages),
            fixes=[f.text for f in self.session.fixes],
        )

    def _evidence(self) -> dict[str, tuple[Any, ...]]:
        return {name: saved.action.evidence for name, saved in self.actions.items()}

    def refuse(self, index: int, shown: Step | None = None) -> Diagnosis:
        """The person says step `index` (from 1) of the plan is not allowed; `shown` is the
        step as the front end showed it, refused if the plan has changed since.

        A run under way stops first (the arm is at rest between steps); its steps count on from
        those done. The step is kept with its action as a refused transition from the state the
        model predicts it would start in, and the conditions that held every time the action
        was shown or done, but not there, are offered as fixes. The plan is dropped: accept a
        fix, or plan again."""
        run = self.running
        if run is not None:
            steps, task, state, first = run.remaining, run.task, run.expected, run.index + 1
            which = "the steps left are"
        else:
            result, planned = self.session.plan, self.session.task
            if result is None or result.plan is None or planned is None:
                raise DemoplanError("there is no plan to refuse a step of: plan first")
            steps, task, state, first = list(result.plan.steps), planned, planned.problem.init, 1
            which = "the plan's steps are"
        last = first + len(steps) - 1
        if not first <= index <= last:
            span = f"{which} {first} to {last}" if steps else "no step is left"
            raise DemoplanError(f"there is no step {index} to refuse: {span}")
        if shown is not None and tuple(steps[index - first]) != tuple(shown):
            raise DemoplanError(
                f"step {index} is no longer ({' '.join((shown[0], *shown[1]))}): the plan has "
                "changed since it was shown; look at it again"
            )
        if run is not None:
            self.stop()
        before = state
        for step in steps[: index - first]:
            before = task.ground_action(*step).apply(before)
        name, args = steps[index - first]
        saved = self.action(name)
        objects = scene_objects(self.scene)
        refused = saved.action.refusal(args, self.vocabulary, before, objects)
        action = saved.action.with_refusal(refused)
        self.actions[saved.name] = saved.with_action(action)
        self.session.dirty.add(saved.name)
        model = action.model(self.vocabulary)
        diagnosis = diagnose_refusal(
            model.operator, args, before, action.evidence, self.vocabulary,
            {**objects, **model.constants},
        )  # fmt: skip
        self.session.plan = None
        self.session.refusal = diagnosis
        self.session.fixes = [
            fix for s in diagnosis.suggestions if (fix := self._suggested(saved.name, s))
        ]
        said = self.step_sentence(task, (name, args))
        self.emit(
            EventKind.STEP_REFUSED,
            f"step {index} refused as not allowed: {said}",
            step=f"({' '.join((name, *args))})",
            said=said,
            index=index,
            diagnosis=diagnosis.lines(),
            fixes=[f.text for f in self.session.fixes],
        )
        return diagnosis

    def forget_refusals(self, name: str) -> ActionView:
        """Forget the steps of an action the person refused (one refused by mistake, say)."""
        saved = self.action(name)
        refused = len(saved.action.refusals)
        if not refused:
            raise ModelError(f"no step of {saved.name} was refused: nothing to forget")
        return self._changed(
            saved, saved.action.without_refusals(), f"forgot {refused} refused step(s)"
        )

    # -- fixes ------------------------------------------------------------------------------

    def accept(self, *fixes: Fix) -> PlanResult:
        """Apply suggested changes to their actions, save them (when there is a library), and
        plan again from what the camera sees."""
        if not fixes:
            raise DemoplanError("no fix to accept")
        changed = [self.change(fix.action, fix.change).name for fix in fixes]
        # The other suggestions stay on offer until the next run or explanation.
        self.session.fixes = [f for f in self.session.fixes if f not in fixes]
        if self.library is not None:
            for name in dict.fromkeys(changed):
                self.save(name)
        return self.plan()

    def _suggested(self, action: str, suggestion: Suggestion) -> Fix | None:
        return self._fix(action, suggestion.edit, f"{suggestion.kind.value}: {suggestion.reason}")

    def _fix(self, action: str, edit: Edit, reason: str) -> Fix | None:
        saved = self.find(action)
        if saved is None:
            return None
        change = self._as_change(saved.action, edit)
        if change is None:
            return None
        try:
            saved.action.change(change, self.vocabulary)
        except DemoplanError:
            return None  # a suggestion that does not apply to the action is no fix
        return Fix(saved.name, change, saved.action.describe(change, self.vocabulary), reason)

    @staticmethod
    def _as_change(action: TaughtAction, edit: Edit) -> Change | None:
        if isinstance(edit, Lift):
            roles = {obj: role for role, obj in action.fixed_objects().items()}
            role = roles.get(edit.constant)
            return Generalise(role) if role is not None else None
        if isinstance(edit, Unlift):
            return Specialise(edit.param)
        if isinstance(
            edit, AddPrecondition | RemovePrecondition | AddEffect | RemoveEffect | Rename
        ):
            return edit
        return None

    # -- for front ends ----------------------------------------------------------------------

    @property
    def last_plan(self) -> PlanResult | None:
        return self.session.plan

    @property
    def last_task(self) -> Task | None:
        return self.session.task

    @property
    def last_execution(self) -> Execution | None:
        return self.session.execution

    @property
    def last_diagnosis(self) -> Diagnosis | None:
        execution = self.session.execution
        return execution.diagnosis if execution is not None else None

    @property
    def last_refusal(self) -> Diagnosis | None:
        return self.session.refusal

    @property
    def goal(self) -> tuple[Literal, ...]:
        return self.session.goal

    @property
    def words(self) -> Words:
        """Size words for the blocks of the session's scenes ("the small red disc"), among
        every block set out so far: a block keeps its word when the others leave the cell
        (it changes only when a smaller or a bigger block of its shape comes in)."""
        return self._words

    def _remember(self, blocks: Sequence[Block]) -> None:
        self._blocks.update({b.name: b for b in blocks})
        self._words = size_words(self._blocks.values())

    def _phrase(self, term: str) -> str:
        return phrase(term, scene_objects(self.scene), self.vocabulary, self.words)

    def _sentence(self, atom: Atom, objects: Mapping[str, str]) -> str:
        return sentence(atom, objects, self.vocabulary, self.words)
