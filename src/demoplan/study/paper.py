"""The paper's four scenarios, as a scripted person using the workbench.

Every step of the protocol — arranging the cell, demonstrating, reading the model, asking for a
goal, "why no plan?", accepting a suggested fix, executing with monitoring — is a call of the
`Workbench` that the command line and the studio use too, so the three cannot drift apart. The
world is the simulated work cell (`demoplan study`) or the symbolic world, whose outcomes come
from a model of the cell's dynamics (`demoplan scenarios`).

Blocks of the scene other than the red and the blue one stay where the scene file puts them, as
distractors the plans must respect.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

from demoplan.errors import DemoplanError, LearningError
from demoplan.execution.result import Outcome
from demoplan.induction import AddEffect, AddPrecondition, Policy
from demoplan.induction.action import Generalise
from demoplan.induction.evidence import Support
from demoplan.scene.model import Block, Scene, colour_of
from demoplan.workbench import Event, EventKind, Fix, Workbench

RED, BLUE = "red_block", "blue_block"
ACTION = "moveObject"
ZONES_NEEDED = ("A", "D", "M")


class ScenarioOutcome(Enum):
    TAUGHT = "taught"
    REACHED = "goal reached (as perceived)"
    REFUSED = "refused: the model already requires a free arrival zone"
    FIXED = "fixed: the model now refuses to stack onto an occupied zone"
    UNEXPECTED_PLAN = "unexpected: a plan where the paper has none"
    NO_FIX = "failed, and nothing to suggest"
    STILL_UNSAFE = "still plans onto an occupied zone"
    NOT_REACHED = "goal not reached"


#: What each scenario must end in for the study to have told the paper's story.
EXPECTED = {
    Policy.CHANGED: (
        ScenarioOutcome.TAUGHT,
        ScenarioOutcome.REACHED,
        ScenarioOutcome.FIXED,
        ScenarioOutcome.REACHED,
    ),
    Policy.CONSERVATIVE: (
        ScenarioOutcome.TAUGHT,
        ScenarioOutcome.REACHED,
        ScenarioOutcome.REFUSED,
        ScenarioOutcome.REACHED,
    ),
}


@dataclass
class ScenarioRecord:
    number: int
    title: str
    outcome: ScenarioOutcome | None = None
    #: The workbench's events while the scenario ran, in order.
    events: list[Event] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    detail: str = ""

    def of(self, kind: EventKind) -> list[Event]:
        return [e for e in self.events if e.kind is kind]

    @property
    def operator_stages(self) -> list[str]:
        """The model's PDDL each time it was learned or changed, in order."""
        kinds = (EventKind.ACTION_LEARNED, EventKind.ACTION_CHANGED)
        return [
            str(e.data.get("pddl") or e.data.get("after")) for e in self.events if e.kind in kinds
        ]

    @property
    def plans(self) -> list[list[str]]:
        found: list[list[str]] = []
        for event in self.events:
            if event.kind is EventKind.PLANNED:
                found.append(list(event.data["steps"]))
            elif event.kind is EventKind.RUN_FINISHED:
                found += [list(p) for p in event.data["plans"][1:]]  # the replans
        return found

    @property
    def executed(self) -> list[str]:
        return [str(e.data["step"]) for e in self.of(EventKind.STEP_DONE)]

    @property
    def final_state(self) -> list[str]:
        """What the robot saw when the scenario's last run ended (or at its last look)."""
        finished = self.of(EventKind.RUN_FINISHED)
        if finished:
            return list(finished[-1].data["final_sentences"])
        perceived = self.of(EventKind.PERCEIVED)
        return list(perceived[-1].data["sentences"]) if perceived else []

    def to_json(self) -> dict[str, Any]:
        finished = self.of(EventKind.RUN_FINISHED)
        return {
            "number": self.number,
            "name": self.title,
            "outcome": self.outcome.value if self.outcome else "",
            "operator_pddl": self.operator_stages[-1] if self.operator_stages else "",
            "operator_pddl_stages": self.operator_stages,
            "plan": self.plans[-1] if self.plans else [],
            "plans": self.plans,
            "executed_steps": self.executed,
            "perceived_final_state": self.final_state,
            "explanations": [
                list(e.data["lines"]) for e in self.of(EventKind.NO_PLAN) if "lines" in e.data
            ],
            "diagnosis": [line for e in finished for line in e.data.get("diagnosis", [])],
            "fixes": [str(e.data["change"]) for e in self.of(EventKind.ACTION_CHANGED)],
            "notes": [m for e in finished for m in e.data.get("messages", [])],
            "timings": self.timings,
        }


def check_scene(scene: Scene) -> None:
    """The protocol needs zones A, D and M, and the red and the blue block free to be placed."""
    names = {z.name for z in scene.zones}
    missing = [z for z in ZONES_NEEDED if z not in names]
    if missing:
        raise DemoplanError(
            f"the study needs zones named {', '.join(ZONES_NEEDED)}; this scene lacks "
            f"{', '.join(missing)} (its zones: {', '.join(sorted(names))})"
        )
    for block in scene.blocks:
        if block.name in (RED, BLUE):
            continue
        if block.zone in ZONES_NEEDED:
            raise DemoplanError(
                f"{block.name} stands on zone {block.zone}, which the study needs free: put it "
                "on another zone (it stays there as a distractor)"
            )
        if block.on in (RED, BLUE):
            raise DemoplanError(
                f"{block.name} stands on {block.on}, which the study moves: put it elsewhere"
            )


class PaperStudy:
    """The four scenarios with one workbench; `interference` has a person move a block back
    during the swap, so the robot must notice and replan."""

    def __init__(
        self,
        bench: Workbench,
        scene: Scene,
        policy: Policy = Policy.CHANGED,
        interference: bool = True,
    ) -> None:
        check_scene(scene)
        self.bench = bench
        self.scene = scene
        self.policy = policy
        self.interference = interference
        self.records: list[ScenarioRecord] = []
        self._unsubscribe: Callable[[], None] | None = None

    def run(self) -> list[ScenarioRecord]:
        self.records = []
        for scenario in (self.scenario_1, self.scenario_2, self.scenario_3, self.scenario_4):
            scenario()
        self._end()
        return self.records

    @property
    def expected(self) -> tuple[ScenarioOutcome, ...]:
        return EXPECTED[self.policy]

    @property
    def as_expected(self) -> bool:
        return tuple(r.outcome for r in self.records) == self.expected

    # -- the scenarios ----------------------------------------------------------------------

    def scenario_1(self) -> None:
        record = self._begin(1, "Teach moveObject: the red block from zone D to zone A")
        self._arrange({RED: "D"})
        self._demonstrate(RED, "D", "A", seed=0)
        record.outcome = ScenarioOutcome.TAUGHT

    def scenario_2(self) -> None:
        record = self._begin(2, "A blue block on zone D: can moveObject move it to zone A?")
        bench = self.bench
        self._arrange({BLUE: "D"})
        bench.set_goal("the blue block is on zone A")
        if bench.plan().solved:
            record.outcome = ScenarioOutcome.UNEXPECTED_PLAN
            return
        bench.why_no_plan()
        generalise = [f for f in bench.fixes if isinstance(f.change, Generalise)]
        result = bench.accept(generalise[0]) if generalise else bench.plan()
        if not result.solved and self.policy is Policy.CONSERVATIVE:
            bench.why_no_plan()
            bench.say("The safe model needs evidence that the colour does not matter: show it.")
            self._demonstrate(BLUE, "D", "A", seed=1)
            self._arrange({BLUE: "D"})
            result = bench.plan()
        record.outcome = self._execute() if result.solved else ScenarioOutcome.NOT_REACHED

    def scenario_3(self) -> None:
        record = self._begin(3, "Blue on A, red on D: move the red block to zone A")
        bench = self.bench
        self._arrange({BLUE: "A", RED: "D"})
        bench.set_goal("the red block is on zone A")
        if not bench.plan().solved:
            bench.why_no_plan()
            record.outcome = ScenarioOutcome.REFUSED
            return
        outcome = self._execute()
        if outcome is ScenarioOutcome.REACHED:
            record.outcome = outcome
            return
        self._offer_conditions()
        fixes = self._paper_fixes(bench.fixes)
        if not fixes:
            record.outcome = ScenarioOutcome.NO_FIX
            return
        self._arrange({BLUE: "A", RED: "D"})
        if bench.accept(*fixes).solved:
            record.outcome = ScenarioOutcome.STILL_UNSAFE
            return
        bench.why_no_plan()
        record.outcome = ScenarioOutcome.FIXED

    def scenario_4(self) -> None:
        record = self._begin(4, "Blue on A, red on D, a free zone M: swap the two blocks")
        bench = self.bench
        for role in ("from", "to"):
            bench.generalise(ACTION, role)
        if bench.library is not None:
            bench.save(ACTION)
        self._arrange({BLUE: "A", RED: "D"})
        bench.set_goal("the red block is on zone A and the blue block is on zone D")
        record.outcome = self._execute() if bench.plan().solved else ScenarioOutcome.NOT_REACHED

    # -- the scripted person ------------------------------------------------------------------

    def _demonstrate(self, block: str, source: str, target: str, seed: int) -> None:
        bench = self.bench
        view = bench.demonstrate(ACTION, block, target, seed=seed, policy=self.policy)
        demo = bench.action(ACTION).action.demonstrations[-1]
        if demo.role_map != {"obj": block, "from": source, "to": target}:
            raise LearningError(
                f"the demonstration was read as {demo.label()}, not as moving {block} from "
                f"{source} to {target}"
            )
        if bench.library is not None:
            bench.save(view.name)

    def _arrange(self, blocks: dict[str, str]) -> None:
        """The protocol's red and blue blocks where it needs them, the scene's others where
        the scene file has them."""
        # The red and blue cubes as large as the file has them, or as its first block.
        sizes = {b.name: b.size for b in self.scene.blocks}
        usual = self.scene.blocks[0].size if self.scene.blocks else Block("red").size
        # The protocol's blocks are the red and the blue cube: whatever else of those colours
        # the file has (a red disc) makes way for them.
        kept = [b for b in self.scene.blocks if b.colour not in ("red", "blue")]
        placed = [
            Block(colour_of(name), zone=zone, size=sizes.get(name, usual))
            for name, zone in blocks.items()
        ]
        self.bench.load_scene(replace(self.scene, blocks=(*kept, *placed)))

    def _execute(self) -> ScenarioOutcome:
        person = self._person() if self.interference and len(self.bench.goal) > 1 else None
        started, simulated = time.perf_counter(), self.bench.world.time
        execution = self.bench.execute(between_steps=person)
        record = self.records[-1]
        record.timings["execution wall s"] = round(time.perf_counter() - started, 2)
        record.timings["execution simulated s"] = round(self.bench.world.time - simulated, 2)
        if execution.outcome is Outcome.SUCCESS:
            return ScenarioOutcome.REACHED
        record.detail = execution.outcome.value
        return ScenarioOutcome.NOT_REACHED

    def _person(self) -> Callable[[int], None]:
        """After the robot's first move of the swap, a person puts that block back."""
        bench = self.bench
        start = {a.args[0]: a.args[1] for a in bench.perceive().state if a.predicate == "at"}

        def between_steps(index: int) -> None:
            if index != 1:
                return
            now = bench.perceive().state
            for block, zone in sorted(start.items()):
                if ("at", block, zone) not in {(a.predicate, *a.args) for a in now}:
                    bench.place_by_hand(block, zone)
                    return

        return between_steps

    def _offer_conditions(self) -> None:
        """The pre-defined conditions the paper's users asked for: every condition that held
        in all the action's demonstrations (and successful steps) the model does not use."""
        view = self.bench.view(ACTION)
        offered = [p.sentence for p in view.proposals if p.support is Support.ALL and not p.used_as]
        self.bench.say(
            "Conditions that held every time and the model does not use: "
            + "; ".join(f"'{s}'" for s in offered)
        )

    @staticmethod
    def _paper_fixes(fixes: Sequence[Fix]) -> list[Fix]:
        """The fix the paper's users converged on: the most likely missing condition, and the
        effects every demonstration showed that the model lacks."""
        chosen = [next((f for f in fixes if isinstance(f.change, AddPrecondition)), None)]
        chosen += [f for f in fixes if isinstance(f.change, AddEffect)]
        return [f for f in chosen if f is not None]

    # -- records ------------------------------------------------------------------------------

    def _begin(self, number: int, title: str) -> ScenarioRecord:
        self._end()
        record = ScenarioRecord(number, title)
        self.records.append(record)
        self._unsubscribe = self.bench.events.subscribe(record.events.append)
        self.bench.emit(EventKind.SECTION, f"Scenario {number}: {title}", number=number)
        return record

    def _end(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None
