"""The paper's four scenarios: the teaching protocol, on any `World`.

The loop of the paper — demonstrate, inspect the model, face a new context, fix the model,
plan, execute — is the same whether the world is the simulated work cell (`study.workcell`:
demonstrations recorded from motion, states read from the camera, steps executed by the arm) or
the symbolic `RecordedWorld`, whose scenes and step outcomes are the protocol's recorded data
(the scenes of the paper's figure 4). Everything else — the learned operator, planning,
explanations, the diagnosis of the failed step and the fixes — is computed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from demoplan.diagnosis import Diagnosis, diagnose, explain
from demoplan.errors import LearningError
from demoplan.execution.result import Execution, Outcome, StepRecord
from demoplan.induction import (
    AddEffect,
    AddPrecondition,
    Demonstration,
    Edit,
    EditHistory,
    Lift,
    Policy,
    learn_operator,
    proposals,
)
from demoplan.induction.evidence import Support
from demoplan.pddl.writer import operator_to_pddl
from demoplan.planning import Plan, Planner, PlanResult, plan
from demoplan.world import Atom, Domain, Operator, Problem, State, Task, Vocabulary
from demoplan.world.cell import cell_vocabulary
from demoplan.world.language import literal_sentence, operator_sentences, sentence
from demoplan.world.model import pos

RED, BLUE = "red_block", "blue_block"
ROLES = (("obj", RED), ("from", "D"), ("to", "A"))


def scene(
    blocks: dict[str, str], zones: Sequence[str], stacked: dict[str, str] | None = None
) -> State:
    """A perceived state: `blocks` maps block → zone it sits on, `stacked` block → block below.
    Colours come from the block names; empty zones and clear blocks are derived."""
    stacked = stacked or {}
    atoms = {Atom("at", (b, z)) for b, z in blocks.items()}
    atoms |= {Atom("on", (b, below)) for b, below in stacked.items()}
    atoms |= {Atom(b.split("_")[0], (b,)) for b in [*blocks, *stacked]}
    atoms |= {Atom("empty", (z,)) for z in zones if z not in blocks.values()}
    atoms |= {Atom("clear", (b,)) for b in [*blocks, *stacked] if b not in stacked.values()}
    return frozenset(atoms)


def objects_of(s: State, zones: Sequence[str]) -> dict[str, str]:
    """The blocks and zones a state speaks of, and the zones asked for."""
    blocks = {a.args[0] for a in s if a.predicate in ("at", "on", "held")}
    seen = {a.args[1] for a in s if a.predicate == "at"} | {
        a.args[0] for a in s if a.predicate == "empty"
    }
    return {**{b: "block" for b in sorted(blocks)}, **{z: "zone" for z in sorted({*zones, *seen})}}


class World(Protocol):
    """Where the protocol happens."""

    def arrange(self, blocks: dict[str, str], zones: Sequence[str]) -> State:
        """Put the blocks on their zones; the state as perceived."""

    def demonstrate(
        self, block: str, target: str, blocks: dict[str, str], zones: Sequence[str]
    ) -> Demonstration:
        """A person shows moving `block` onto `target`, from the arrangement `blocks`."""

    def execute(
        self, task: Task, found: Plan, demos: Sequence[Demonstration], record: ScenarioRecord
    ) -> Execution:
        """Execute a validated plan, watching each step."""


@dataclass
class ScenarioRecord:
    number: int
    title: str
    operator_pddl: list[str] = field(default_factory=list)
    plans: list[list[str]] = field(default_factory=list)
    explanations: list[list[str]] = field(default_factory=list)
    diagnosis: list[str] = field(default_factory=list)
    applied: list[str] = field(default_factory=list)
    outcome: str = ""
    final_state: list[str] = field(default_factory=list)
    executed: list[str] = field(default_factory=list)
    #: (label, path) of images of the scene, when the world takes them.
    frames: list[tuple[str, str]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        return dict(self.__dict__)


class PaperStudy:
    """Runs the four scenarios with one planner; `say` receives the narrative line by line."""

    def __init__(
        self,
        planner: Planner,
        policy: Policy = Policy.CHANGED,
        say: Callable[[str], None] = print,
        world: World | None = None,
        vocabulary: Vocabulary | None = None,
    ) -> None:
        self.planner = planner
        self.policy = policy
        self.say = say
        self.vocabulary = vocabulary or cell_vocabulary()
        self.world: World = world or RecordedWorld(say)
        self.demos: list[Demonstration] = []
        self.history: EditHistory | None = None
        self.constants: dict[str, str] = {}
        self.records: list[ScenarioRecord] = []
        self._last_diagnosis: Diagnosis | None = None

    # -- the protocol ---------------------------------------------------------------------

    def run(self) -> list[ScenarioRecord]:
        """The four scenarios, from a model nobody has taught yet."""
        self.demos, self.records, self.history, self.constants = [], [], None, {}
        self._last_diagnosis = None
        self.scenario_1()
        self.scenario_2()
        self.scenario_3()
        self.scenario_4()
        return self.records

    def scenario_1(self) -> ScenarioRecord:
        record = self._begin(1, "Teach moveObject: the red block from zone D to zone A")
        demo = self.demonstrate(RED, "D", "A", blocks={RED: "D"}, zones=("A", "D"))
        self.say(f"  Demonstration {demo.label()} observed.")
        self._learn(lift=())
        self._show_model(record)
        record.outcome = "taught"
        return record

    def scenario_2(self) -> ScenarioRecord:
        record = self._begin(2, "A blue block on zone D: can moveObject move it to zone A?")
        task = self._task("s2", {BLUE: "D"}, ("A", "D"), goal=[("at", BLUE, "A")])
        if self._plan(task, record).solved:
            record.outcome = "unexpected plan"
            return record
        explanation = explain(task, roles={RED: "obj"})
        self._explain(explanation.lines(), record)
        lift = next((e for e in explanation.suggestions() if isinstance(e, Lift)), None)
        if lift is not None:
            self._apply([lift], record)
        task = self._task("s2", {BLUE: "D"}, ("A", "D"), goal=[("at", BLUE, "A")])
        result = self._plan(task, record)
        if not result.solved and self.policy is Policy.CONSERVATIVE:
            self._explain(explain(task).lines(), record)
            self.say("  The safe model needs evidence that colour does not matter: demonstrate it.")
            demo = self.demonstrate(BLUE, "D", "A", blocks={BLUE: "D"}, zones=("A", "D"))
            self.say(f"  Demonstration {demo.label()} observed.")
            self._learn(lift=("obj",))
            record.applied.append("relearned from both demonstrations")
            self._show_model(record)
            task = self._task("s2", {BLUE: "D"}, ("A", "D"), goal=[("at", BLUE, "A")])
            result = self._plan(task, record)
        record.outcome = self._execute(task, result, record)
        return record

    def scenario_3(self) -> ScenarioRecord:
        record = self._begin(3, "Blue on A, red on D: move the red block to zone A")
        blocks = {BLUE: "A", RED: "D"}
        task = self._task("s3", blocks, ("A", "D"), goal=[("at", RED, "A")])
        result = self._plan(task, record)
        if not result.solved:
            self._explain(explain(task).lines(), record)
            record.outcome = "refused: the model already requires a free arrival zone"
            return record
        outcome = self._execute(task, result, record)
        if outcome == "success":
            record.outcome = outcome
            return record
        self._offer_vocabulary()
        fixes = self._fixes(record)
        if not fixes:
            record.outcome = f"failed ({outcome}); no change to suggest"
            return record
        self._apply(fixes, record)
        task = self._task("s3", blocks, ("A", "D"), goal=[("at", RED, "A")])
        again = self._plan(task, record)
        if again.solved:
            record.outcome = "still plans onto an occupied zone"
            return record
        self._explain(explain(task).lines(), record)
        record.outcome = "fixed: the model now refuses to stack onto an occupied zone"
        return record

    def scenario_4(self) -> ScenarioRecord:
        record = self._begin(4, "Blue on A, red on D, a free zone M: swap the two blocks")
        zones = ("A", "D", "M")
        if self.policy is Policy.CHANGED:
            self._apply([Lift("D", "from", "zone"), Lift("A", "to", "zone")], record)
        else:
            self._learn(lift=None)
            record.applied.append("relearned with the zones generalised")
            self._show_model(record)
        task = self._task(
            "s4", {BLUE: "A", RED: "D"}, zones, goal=[("at", RED, "A"), ("at", BLUE, "D")]
        )
        result = self._plan(task, record)
        record.outcome = self._execute(task, result, record)
        return record

    # -- steps ----------------------------------------------------------------------------

    def demonstrate(
        self, block: str, source: str, target: str, blocks: dict[str, str], zones: Sequence[str]
    ) -> Demonstration:
        demo = self.world.demonstrate(block, target, blocks, zones)
        if demo.role_map != {"obj": block, "from": source, "to": target}:
            raise LearningError(
                f"the demonstration was read as {demo.label()}, not as moving {block} from "
                f"{source} to {target}"
            )
        self.demos.append(demo)
        return demo

    @property
    def operator(self) -> Operator:
        assert self.history is not None, "teach an action first"
        return self.history.current

    def _learn(self, lift: tuple[str, ...] | None) -> None:
        learned = learn_operator(self.demos, self.vocabulary, policy=self.policy, lift=lift)
        self.history = EditHistory(learned.operator)
        self.constants = dict(learned.constants)

    def _apply(self, edits: Sequence[Edit], record: ScenarioRecord) -> None:
        assert self.history is not None
        for edit in edits:
            self.history = self.history.apply(edit)
            record.applied.append(edit.describe())
            self.say(f"  Fix applied: {edit.describe()}")
        self.constants = {c: t for c, t in self.constants.items() if c in self.operator.constants()}
        self._show_model(record)

    def _task(
        self, name: str, blocks: dict[str, str], zones: Sequence[str], goal: list[tuple[str, ...]]
    ) -> Task:
        init = self.world.arrange(blocks, zones)
        objects = {o: t for o, t in objects_of(init, zones).items() if o not in self.constants}
        domain = Domain("workcell", self.vocabulary, (self.operator,), self.constants)
        problem = Problem(name, "workcell", objects, init, tuple(pos(*g) for g in goal))
        task = Task(domain, problem)
        goal_text = " and ".join(
            literal_sentence(g, task.objects, self.vocabulary) for g in problem.goal
        )
        self.say(f"  Scene: {self._describe(init, task)}. Goal: {goal_text}.")
        return task

    def _plan(self, task: Task, record: ScenarioRecord) -> PlanResult:
        result = plan(task, self.planner)
        if result.solved:
            assert result.plan is not None
            steps = result.plan.ipc().splitlines()
            record.plans.append(steps)
            self.say(f"  Plan ({len(steps)} step(s), validated): {' '.join(steps)}")
        else:
            self.say(f"  No plan ({result.outcome.value}).")
        return result

    def _explain(self, lines: list[str], record: ScenarioRecord) -> None:
        record.explanations.append(lines)
        for line in lines:
            self.say(f"  Why: {line}")

    def _execute(self, task: Task, result: PlanResult, record: ScenarioRecord) -> str:
        if not result.solved:
            return "no plan"
        assert result.plan is not None
        execution = self.world.execute(task, result.plan, self.demos, record)
        record.executed = [s.text for s in execution.steps]
        record.plans += [Plan(tuple(p)).ipc().splitlines() for p in execution.plans[1:]]
        record.notes += execution.messages
        record.final_state = self._sentences(execution.final_state, task)
        if execution.diagnosis is not None:
            record.diagnosis = execution.diagnosis.lines()
            for line in execution.diagnosis.lines():
                self.say(f"  {line}")
            self._last_diagnosis = execution.diagnosis
        if execution.outcome is Outcome.STEP_FAILED:
            return "step failed"
        reached = execution.outcome is Outcome.SUCCESS
        self.say(
            f"  Executed; the goal is {'reached' if reached else 'NOT reached'} (as perceived)."
        )
        return "success" if reached else execution.outcome.value

    def _offer_vocabulary(self) -> None:
        """The pre-defined conditions the paper's users asked for: every literal over the
        operator's terms that held in all demonstrations and the model does not use yet."""
        offered = [
            p
            for p in proposals(self.operator, self.demos, self.vocabulary, self.constants)
            if p.support is Support.ALL and not p.used_as
        ]
        self.say("  Conditions that held in every demonstration and the model does not use:")
        for p in offered:
            self.say(f"    - {p.sentence}")

    def _fixes(self, record: ScenarioRecord) -> list[Edit]:
        """The fix the paper's users converged on: the top missing precondition, and the
        effects every demonstration showed that the model lacks."""
        diagnosis = self._last_diagnosis
        if diagnosis is None:
            return []
        edits: list[Edit] = []
        top = next(
            (s.edit for s in diagnosis.suggestions if isinstance(s.edit, AddPrecondition)), None
        )
        if top is not None:
            edits.append(top)
        edits += [s.edit for s in diagnosis.suggestions if isinstance(s.edit, AddEffect)]
        return edits

    # -- narrative --------------------------------------------------------------------------

    def _begin(self, number: int, title: str) -> ScenarioRecord:
        record = ScenarioRecord(number, title)
        self.records.append(record)
        self.say("")
        self.say(f"Scenario {number}: {title}")
        return record

    def _show_model(self, record: ScenarioRecord) -> None:
        op = self.operator
        pre, eff = operator_sentences(op, self.vocabulary, self.constants)
        self.say(f"  Model {op.name}:")
        self.say(f"    preconditions: {_join(pre)}")
        self.say(f"    effects:       {_join(eff)}")
        text = operator_to_pddl(op)
        record.operator_pddl.append(text)
        for line in text.rstrip().splitlines():
            self.say(f"    | {line}")

    def _describe(self, s: State, task: Task) -> str:
        placed = [a for a in sorted(s) if a.predicate in ("at", "on")]
        return "; ".join(sentence(a, task.objects, self.vocabulary) for a in placed)

    def _sentences(self, s: State, task: Task) -> list[str]:
        return [sentence(a, task.objects, self.vocabulary) for a in sorted(s)]


def _join(items: list[str]) -> str:
    return "; ".join(f"'{i}'" for i in items) or "none"


class RecordedWorld:
    """The protocol's recorded data instead of a work cell: scenes as a robot would perceive
    them, and each step's outcome as the paper's figure 4 shows it — a block put on an occupied
    zone lands on the block already there; otherwise the move happens as demonstrated."""

    def __init__(self, say: Callable[[str], None] = print) -> None:
        self.say = say

    def arrange(self, blocks: dict[str, str], zones: Sequence[str]) -> State:
        return scene(blocks, zones)

    def demonstrate(
        self, block: str, target: str, blocks: dict[str, str], zones: Sequence[str]
    ) -> Demonstration:
        before = scene(blocks, zones)
        after = scene({**blocks, block: target}, zones)
        return Demonstration(
            "moveObject",
            (("obj", block), ("from", blocks[block]), ("to", target)),
            objects_of(before, zones),
            before,
            after,
            manipulated="obj",
            source="recorded demonstration",
        )

    def execute(
        self, task: Task, found: Plan, demos: Sequence[Demonstration], record: ScenarioRecord
    ) -> Execution:
        execution = Execution(Outcome.SUCCESS, plans=[list(found.steps)])
        state = task.problem.init
        for step in found.steps:
            ground = task.ground_action(*step)
            predicted = ground.apply(state)
            observed = self._outcome(task, step, state)
            execution.steps.append(StepRecord(step, predicted, observed))
            if observed != predicted:
                diagnosis = diagnose(
                    task.domain.operator(step[0]), step[1], state, predicted, observed, demos,
                    task.domain.vocabulary, task.objects,
                )  # fmt: skip
                if diagnosis.failed:
                    execution.outcome = Outcome.STEP_FAILED
                    execution.diagnosis = diagnosis
                    execution.final_state = observed
                    return execution
                for line in diagnosis.lines():
                    self.say(f"  {line}")
            state = observed
        execution.final_state = state
        if not task.goal_reached(state):
            execution.outcome = Outcome.GOAL_NOT_REACHED
        return execution

    def _outcome(self, task: Task, step: tuple[str, tuple[str, ...]], before: State) -> State:
        ground = task.ground_action(step[0], step[1])
        moved = [a.args[0] for a in ground.add if a.predicate == "at"]
        target = [a.args[1] for a in ground.add if a.predicate == "at"]
        if not moved:
            return ground.apply(before)
        block, zone = moved[0], target[0]
        blocks = {a.args[0]: a.args[1] for a in before if a.predicate == "at"}
        stacked = {a.args[0]: a.args[1] for a in before if a.predicate == "on"}
        zones = sorted({o for o, t in task.objects.items() if t == "zone"})
        occupant = next((b for b, z in blocks.items() if z == zone and b != block), None)
        blocks.pop(block, None)
        if occupant is None:
            return scene({**blocks, block: zone}, zones, stacked)
        return scene(blocks, zones, {**stacked, block: occupant})
