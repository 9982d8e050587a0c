"""The paper's protocol in the simulated work cell: `demoplan study`, and its report folder.

The world is the MuJoCo cell: a scripted person teleoperates the demonstrations, the motion is
recorded and segmented, the taught motion performs the plans, states come from the camera, and
during the swap a scripted person moves a block back so the robot has to notice and replan.

The report is written, in the order things happened, into a staging folder next to the target
and switched in at the end: the old report is renamed aside first, then the new one in, then the
old one deleted — a crash at any moment leaves a complete report (the old one, aside, is put
back by the next run).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from demoplan.errors import InputError
from demoplan.execution.cell import CellWorld
from demoplan.files import check_folder
from demoplan.induction import Policy
from demoplan.library import ActionLibrary
from demoplan.planning import Planner
from demoplan.robots.render import write_png
from demoplan.scene.model import Scene
from demoplan.study.paper import PaperStudy, ScenarioRecord, check_scene
from demoplan.study.tasks import CellTask, TaskRecord, TaskStudy
from demoplan.workbench import Event, EventKind, Workbench
from demoplan.world.cell import cell_vocabulary


@dataclass(frozen=True)
class StudyResult:
    records: list[ScenarioRecord]
    as_expected: bool
    expected: tuple[str, ...]
    timings: dict[str, float]


def run_study(
    scene: Scene,
    planner: Planner,
    policy: Policy,
    report: Path,
    on_event: Callable[[Event], None] | None = None,
    interference: bool = True,
) -> StudyResult:
    """Run the four scenarios in the cell; write report.md, log.json, the frames and the
    taught action's library to `report`."""
    check_scene(scene)
    staging = _staging(report)
    started = time.perf_counter()
    try:
        frames: dict[int, str] = {}
        with CellWorld(scene, progress=_progress(on_event)) as world:
            world.connect()
            built = time.perf_counter() - started
            bench = Workbench(
                world, planner, ActionLibrary(staging / "library", cell_vocabulary()),
                policy=policy, pictures=True,
            )  # fmt: skip
            bench.events.subscribe(_frame_saver(staging, frames))
            if on_event is not None:
                bench.events.subscribe(on_event)
            study = PaperStudy(bench, scene, policy, interference)
            records = study.run()
            simulated = world.time
        timings = {
            "build s": round(built, 2),
            "total wall s": round(time.perf_counter() - started, 2),
            "simulated s": round(simulated, 2),
        }
        write_report(staging, records, policy, scene, timings, frames, bench)
        _switch_in(staging, report)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return StudyResult(records, study.as_expected, tuple(o.value for o in study.expected), timings)


def run_task_study(
    task: CellTask,
    planner: Planner,
    report: Path,
    on_event: Callable[[Event], None] | None = None,
) -> TaskRecord:
    """One task in the cell, its scripted person teaching every action it needs and asking for
    its goal; report.md, log.json, the frames and the taught library go to `report`."""
    staging = _staging(report)
    started = time.perf_counter()
    try:
        frames: dict[int, str] = {}
        events: list[Event] = []
        with CellWorld(task.scene, progress=_progress(on_event)) as world:
            world.connect()
            bench = Workbench(
                world, planner, ActionLibrary(staging / "library", cell_vocabulary()),
                policy=Policy.CONSERVATIVE, pictures=True,
            )  # fmt: skip
            bench.events.subscribe(_frame_saver(staging, frames))
            bench.events.subscribe(events.append)
            if on_event is not None:
                bench.events.subscribe(on_event)
            record = TaskStudy(bench, task).run()
            simulated = world.time
        timings = {
            "total wall s": round(time.perf_counter() - started, 2),
            "simulated s": round(simulated, 2),
        }
        write_task_report(staging, record, events, timings, frames)
        _switch_in(staging, report)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return record


def write_task_report(
    folder: Path,
    record: TaskRecord,
    events: Sequence[Event],
    timings: dict[str, float],
    frames: dict[int, str],
) -> None:
    task = record.task
    log = {
        "task": task.name,
        "title": task.title,
        "goal": task.goal,
        "zones": [z.name for z in task.scene.zones],
        "blocks": [b.name for b in task.scene.blocks],
        "outcome": record.outcome.value if record.outcome else "",
        "demonstrations": record.demonstrations,
        "accepted_suggestions": record.accepted,
        "refused_steps": record.refused,
        "plan": record.plan,
        "timings": timings,
        "events": [e.to_json() for e in events if e.kind is not EventKind.FRAME],
    }
    (folder / "log.json").write_text(json.dumps(log, indent=2) + "\n")
    lines = [
        f"# demoplan study --task {task.name}: {task.title}",
        "",
        f"Goal: {task.goal}. Zones {', '.join(z.name for z in task.scene.zones)}; blocks "
        f"{', '.join(b.name for b in task.scene.blocks)}; {timings['total wall s']:.1f} s wall "
        f"for {timings['simulated s']:.1f} s simulated. Everything below is in the order it "
        "happened.",
        "",
    ]
    previous: EventKind | None = None
    for event in events:
        changed = previous in (EventKind.SCENE_LOADED, EventKind.PERSON_MOVED_BLOCK)
        lines += _report_lines(event, frames, shown_scene=changed)
        if event.kind is not EventKind.FRAME:
            previous = event.kind
    outcome = record.outcome.value if record.outcome else "not finished"
    lines += [
        f"**Outcome:** {outcome}"
        + (f" ({record.detail})" if record.detail else "")
        + f"; {record.demonstrations} demonstrations, {len(record.accepted)} suggestions "
        f"accepted, {len(record.refused)} plan steps refused.",
        "",
    ]
    (folder / "report.md").write_text("\n".join(lines) + "\n")


def _progress(on_event: Callable[[Event], None] | None) -> Callable[[str], None]:
    def progress(text: str) -> None:
        if on_event is not None:
            on_event(Event(EventKind.PROGRESS, text))

    return progress


def _frame_saver(folder: Path, frames: dict[int, str]) -> Callable[[Event], None]:
    shots = {"scenario": 0, "count": 0}

    def save(event: Event) -> None:
        if event.kind is EventKind.SECTION:
            shots["scenario"] = int(event.data.get("number", shots["scenario"] + 1))
        if event.kind is not EventKind.FRAME or event.image is None:
            return
        shots["count"] += 1
        name = f"{shots['scenario']}-{shots['count']:02d}.png"
        write_png(folder / name, event.image)
        frames[id(event)] = name

    return save


# -- the report folder ------------------------------------------------------------------------


def _staging(report: Path) -> Path:
    if report.exists() and not report.is_dir():
        raise InputError(report, None, "exists and is not a folder; give a folder for the report")
    check_folder(report.parent, "report")
    try:
        _recover(report)
        return Path(tempfile.mkdtemp(prefix=f".{report.name}.{os.getpid()}.", dir=report.parent))
    except OSError as exc:
        raise InputError(
            report, None, f"cannot write the report here: {exc.strerror or exc}"
        ) from None


def _recover(report: Path) -> None:
    """Tidy what killed runs left next to the report: put an old report set aside back if no
    report took its place, and remove staging folders of processes that are gone."""
    pattern = re.compile(rf"^\.{re.escape(report.name)}\.(\d+)\.(.+)$")
    for leftover in sorted(report.parent.glob(f".{report.name}.*")):
        match = pattern.match(leftover.name)
        if match is None or _alive(int(match.group(1))):
            continue
        if match.group(2) == "old" and not report.exists():
            leftover.rename(report)
        else:
            shutil.rmtree(leftover, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _switch_in(staging: Path, report: Path) -> None:
    aside = report.parent / f".{report.name}.{os.getpid()}.old"
    if report.exists():
        report.rename(aside)
    staging.rename(report)
    if aside.exists():
        shutil.rmtree(aside)


def write_report(
    folder: Path,
    records: Sequence[ScenarioRecord],
    policy: Policy,
    scene: Scene,
    timings: dict[str, float],
    frames: dict[int, str],
    bench: Workbench,
) -> None:
    log = {
        "policy": policy.value,
        "zones": [z.name for z in scene.zones],
        "blocks": [b.name for b in scene.blocks],
        "timings": timings,
        "scenarios": [r.to_json() for r in records],
        "events": bench.events.to_json(),
    }
    (folder / "log.json").write_text(json.dumps(log, indent=2) + "\n")
    lines = [
        "# demoplan study: the paper's four scenarios in the work cell",
        "",
        f"Policy `{policy.value}`; zones {', '.join(z.name for z in scene.zones)}; blocks "
        f"{', '.join(b.name for b in scene.blocks)}; {timings['total wall s']:.1f} s wall for "
        f"{timings['simulated s']:.1f} s simulated. Everything below is in the order it "
        "happened.",
        "",
    ]
    for r in records:
        lines += [f"## Scenario {r.number}: {r.title}", ""]
        previous: EventKind | None = None
        for event in r.events:
            changed = previous in (EventKind.SCENE_LOADED, EventKind.PERSON_MOVED_BLOCK)
            lines += _report_lines(event, frames, shown_scene=changed)
            if event.kind is not EventKind.FRAME:
                previous = event.kind
        outcome = r.outcome.value if r.outcome else "not finished"
        lines += [f"**Outcome:** {outcome}" + (f" ({r.detail})" if r.detail else ""), ""]
        if r.timings:
            lines += ["Timings: " + ", ".join(f"{k} {v}" for k, v in r.timings.items()), ""]
    (folder / "report.md").write_text("\n".join(lines) + "\n")


def _report_lines(event: Event, frames: dict[int, str], shown_scene: bool) -> list[str]:
    """An event as markdown; `shown_scene`: a look at the scene right after it was set up or
    changed by a person (other looks only confirm what the report already says)."""
    kind, text, data = event.kind, event.text, event.data
    if kind is EventKind.FRAME:
        name = frames.get(id(event))
        return [f"![{text}]({name})", f"*{text}*", ""] if name else []
    if kind in (EventKind.ACTION_LEARNED, EventKind.ACTION_CHANGED):
        needs = "; ".join(f"'{s}'" for s in data["needs"]) or "nothing"
        does = "; ".join(f"'{s}'" for s in data["does"]) or "nothing"
        pddl = str(data.get("pddl") or data.get("after"))
        return [
            f"**Model — {text}.** Needs {needs}; does {does}.",
            "",
            "```pddl",
            pddl.rstrip(),
            "```",
            "",
        ]
    if kind is EventKind.PLANNED:
        steps = [f"{i}. {s}" for i, s in enumerate(data["sentences"], 1)]
        return ["**Plan** (validated against the model):", "", *steps, ""]
    if kind is EventKind.NO_PLAN:
        if "lines" not in data:
            return [f"**No plan** ({text.removeprefix('no plan (').rstrip(')')}).", ""]
        return ["**Why no plan:**", "", *[f"    {x}" for x in data["lines"]], ""]
    if kind is EventKind.STEP_REFUSED:
        return [
            f"**The person refuses step {data['index']}, {data['said']}:** it is not allowed.",
            "",
            *[f"    {x}" for x in data["diagnosis"]],
            "",
        ]
    if kind is EventKind.RUN_FINISHED:
        out = [f"**{text[0].upper()}{text[1:]}.**", ""]
        if data.get("diagnosis"):
            out += ["Diagnosis:", "", *[f"    {x}" for x in data["diagnosis"]], ""]
        return out
    if kind in (
        EventKind.SECTION,
        EventKind.RUN_STARTED,
        EventKind.STEP_STARTED,
        EventKind.ACTION_SAVED,
    ):
        return []
    if kind is EventKind.PERCEIVED:
        return [f"The camera sees: {text}.", ""] if shown_scene else []
    if kind is EventKind.STEP_DONE:
        return [
            f"Step {data['index']} of {data['total']}: {data['step']}"
            + ("" if data["ok"] else " — did not do what the model predicted"),
            "",
        ]
    said = text.strip()
    if not said:
        return []
    return [said[0].upper() + said[1:] + ("" if said.endswith(".") else "."), ""]
