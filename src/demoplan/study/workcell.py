"""The paper's protocol in the simulated work cell: `demoplan study`.

The world of the protocol is the MuJoCo cell: a scripted person teleoperates the demonstration,
the motion is recorded and segmented, the taught motion becomes the skill that executes plans,
states come from the camera, and during the swap a scripted person moves a block back so the
robot has to notice and replan.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from demoplan.demonstration import demonstrate_move, segment
from demoplan.errors import DemoplanError, InputError
from demoplan.execution.executor import Executor
from demoplan.execution.result import Execution
from demoplan.induction import Demonstration, Policy
from demoplan.planning import Plan, Planner
from demoplan.robots.render import write_png
from demoplan.robots.sim import SimulatedCell
from demoplan.scene.model import Block, Scene
from demoplan.skills import MoveSkill, learn_move_skill
from demoplan.study.paper import PaperStudy, ScenarioRecord
from demoplan.world.model import State
from demoplan.world.task import Task

ZONES_NEEDED = ("A", "D", "M")


class CellWorld:
    def __init__(
        self,
        cell: SimulatedCell,
        planner: Planner,
        frames: Path,
        say: Callable[[str], None] = print,
        interference: bool = True,
    ) -> None:
        self.cell = cell
        self.scene = cell.scene
        self.planner = planner
        self.frames = frames
        self.say = say
        self.interference = interference
        self.perceiver = cell.camera_perceiver()
        self.skills: dict[str, MoveSkill] = {}
        self._record: ScenarioRecord | None = None
        self._shots = 0

    def begin(self, record: ScenarioRecord) -> None:
        self._record = record

    def arrange(self, blocks: dict[str, str], zones: Sequence[str]) -> State:
        size = self.scene.blocks[0].size if self.scene.blocks else Block("red").size
        placed = [
            Block(name.removesuffix("_block"), zone=zone, size=size)
            for name, zone in blocks.items()
        ]
        self.cell.reset(self.scene.with_blocks(*placed))
        self.perceiver = self.cell.camera_perceiver()
        self.frame("scene")
        return self.perceiver.percept().state

    def demonstrate(
        self, block: str, target: str, blocks: dict[str, str], zones: Sequence[str]
    ) -> Demonstration:
        self.arrange(blocks, zones)
        recording = demonstrate_move(
            self.cell, self.perceiver, self.cell.scene, block, target, seed=len(self.skills)
        )
        name = f"demonstration-{self._shots:02d}.npz"
        recording.save(self.frames / name)
        self.frame("after the demonstration")
        demo = segment(recording, source=name)
        # The first demonstration of an action teaches its motion.
        self.skills.setdefault(
            demo.action, learn_move_skill(recording, self.scene.table.height, source=name)
        )
        self.say(
            f"  Recorded {len(recording.t)} samples at {recording.rate:.0f} Hz "
            f"({recording.t[-1] - recording.t[0]:.1f} s of teleoperation); segmented as "
            f"{demo.label()}."
        )
        return demo

    def execute(
        self, task: Task, found: Plan, demos: Sequence[Demonstration], record: ScenarioRecord
    ) -> Execution:
        executor = Executor(
            self.cell, self.perceiver, self.cell.scene, self.planner, self.skills, demos,
            say=self.say, frame=self.frame,
        )  # fmt: skip
        started, simulated = time.perf_counter(), self.cell.time
        person = self._person(task) if self.interference else None
        execution = executor.run(task, initial=found, between_steps=person)
        record.timings["execution wall s"] = round(time.perf_counter() - started, 2)
        record.timings["execution simulated s"] = round(self.cell.time - simulated, 2)
        self.frame("final")
        return execution

    def _person(self, task: Task) -> Callable[[int], None] | None:
        """In the swap, after the first move, a person puts that block back where it was."""
        if len(task.problem.goal) < 2:
            return None
        moved: dict[str, object] = {}

        def between_steps(index: int) -> None:
            if index == 0:
                moved.update(self.perceiver.observations_by_name())
            if index != 1 or moved.get("done"):
                return
            moved["done"] = True
            for atom in sorted(task.problem.init):
                if atom.predicate != "at":
                    continue
                block, zone = atom.args
                now = self.perceiver.observations_by_name().get(block)
                start = self.scene.zone(zone)
                if now is not None and not start.contains(now.x, now.y):
                    self.say(f"    A person puts {block.replace('_', ' ')} back on zone {zone}.")
                    self.cell.put_block(block, start.x, start.y)
                    self.frame(f"a person put {block} back")
                    return

        return between_steps

    def frame(self, label: str) -> None:
        if self._record is None:
            return
        self._shots += 1
        name = f"{self._record.number}-{self._shots:02d}.png"
        write_png(self.frames / name, self.cell.image(self.scene.perception_camera))
        self._record.frames.append((label, name))


class CellStudy(PaperStudy):
    """The protocol with the cell as its world; tells the world which scenario is running."""

    def _begin(self, number: int, title: str) -> ScenarioRecord:
        record = super()._begin(number, title)
        if isinstance(self.world, CellWorld):
            self.world.begin(record)
        return record


def check_scene(scene: Scene) -> None:
    missing = [z for z in ZONES_NEEDED if z not in {zone.name for zone in scene.zones}]
    if missing:
        raise DemoplanError(
            f"the study needs zones named {', '.join(ZONES_NEEDED)}; this scene lacks "
            f"{', '.join(missing)} (its zones: {', '.join(z.name for z in scene.zones)})"
        )


def run_study(
    scene: Scene,
    planner: Planner,
    policy: Policy,
    report: Path,
    say: Callable[[str], None] = print,
    interference: bool = True,
) -> list[ScenarioRecord]:
    """Run the four scenarios in the cell; write report.md, log.json and frames to `report`.

    The report is assembled in a temporary folder next to `report` and moved into place at the
    end, so an earlier report is never left half-overwritten."""
    check_scene(scene)
    if report.exists() and not report.is_dir():
        raise InputError(report, None, "exists and is not a folder; give a folder for the report")
    try:
        report.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            report, None, f"cannot write the report here: {exc.strerror or exc}"
        ) from None
    staging = Path(tempfile.mkdtemp(prefix=f".{report.name}.", dir=report.parent))
    started = time.perf_counter()
    try:
        with SimulatedCell(scene) as cell:
            built = time.perf_counter() - started
            world = CellWorld(cell, planner, staging, say, interference)
            study = CellStudy(planner, policy, say=say, world=world)
            records = study.run()
            simulated = cell.time
        total = time.perf_counter() - started
        write_report(
            staging,
            records,
            policy,
            scene,
            {"build s": built, "total wall s": total, "simulated s": simulated},
        )
        if report.exists():
            shutil.rmtree(report)
        staging.rename(report)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return records


def write_report(
    folder: Path,
    records: Sequence[ScenarioRecord],
    policy: Policy,
    scene: Scene,
    timings: dict[str, float],
) -> None:
    log = {
        "policy": policy.value,
        "zones": [z.name for z in scene.zones],
        "timings": {k: round(v, 2) for k, v in timings.items()},
        "scenarios": [
            {
                "number": r.number,
                "name": r.title,
                "operator_pddl": r.operator_pddl[-1] if r.operator_pddl else "",
                "operator_pddl_stages": r.operator_pddl,
                "plan": r.plans[-1] if r.plans else [],
                "plans": r.plans,
                "executed_steps": r.executed,
                "outcome": r.outcome,
                "perceived_final_state": r.final_state,
                "explanations": r.explanations,
                "diagnosis": r.diagnosis,
                "fixes": r.applied,
                "notes": r.notes,
                "frames": [{"label": label, "file": name} for label, name in r.frames],
                "timings": r.timings,
            }
            for r in records
        ],
    }
    (folder / "log.json").write_text(json.dumps(log, indent=2) + "\n")
    lines = [
        "# demoplan study: the paper's four scenarios in the work cell",
        "",
        f"Policy `{policy.value}`; zones {', '.join(z.name for z in scene.zones)}; "
        f"total {timings['total wall s']:.1f} s wall for {timings['simulated s']:.1f} s simulated.",
        "",
    ]
    for r in records:
        lines += [f"## Scenario {r.number}: {r.title}", "", f"**Outcome:** {r.outcome}", ""]
        for i, text in enumerate(r.operator_pddl, 1):
            lines += [f"Model, stage {i}:", "", "```pddl", text.rstrip(), "```", ""]
        for plan in r.plans:
            lines += ["Plan (validated):", "", "```", *plan, "```", ""]
        if r.executed:
            lines += [f"Executed: {' '.join(r.executed)}", ""]
        for explanation in r.explanations:
            lines += ["Why no plan:", "", *[f"    {x}" for x in explanation], ""]
        if r.diagnosis:
            lines += ["Diagnosis:", "", *[f"    {x}" for x in r.diagnosis], ""]
        if r.applied:
            lines += ["Fixes applied: " + "; ".join(r.applied), ""]
        if r.notes:
            lines += ["Notes: " + "; ".join(r.notes), ""]
        if r.final_state:
            lines += ["Perceived at the end: " + "; ".join(r.final_state), ""]
        if r.timings:
            lines += ["Timings: " + ", ".join(f"{k} {v}" for k, v in r.timings.items()), ""]
        for label, name in r.frames:
            lines += [f"![{label}]({name})", f"*{label}*", ""]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
