"""Planning time on block-rearrangement tasks: demoplan's warm planner session against the
Fast Downward driver run directly on the same PDDL files, and a cold `demoplan plan` command (a
new process for one plan, as from a shell) against a cold driver.

Each task has n blocks b0..b(n-1) on zones z0..z(n-1) and one empty buffer zone zn; the goal puts
the blocks in a permutation of their zones. Two goals per n: a seeded random permutation and the
cycle i -> (i+1) mod n. With one buffer zone the shortest plan moves every misplaced block once,
plus one extra move per non-trivial cycle.

Run from the repository root:

    .venv/bin/python benchmarks/planning.py            # full run, writes docs/benchmarks.md
    .venv/bin/python benchmarks/planning.py --quick    # a short run to check the setup

The results replace the section between `<!-- planning:start -->` and `<!-- planning:end -->` in
the output file; other sections are kept.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import os
import platform
import random
import re
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from demoplan.errors import DemoplanError
from demoplan.pddl import domain_to_pddl, problem_to_pddl, read_domain, read_problem
from demoplan.planning import Planner, PlanResult, make_planner, validate
from demoplan.planning import plan as demoplan_plan
from demoplan.planning.base import Plan
from demoplan.planning.fast_downward import SATISFICING_ALIAS, downward_dir
from demoplan.world import (
    Domain,
    Operator,
    Param,
    Predicate,
    Problem,
    Task,
    TypeDef,
    Vocabulary,
    pos,
)
from demoplan.world.model import Atom
from report import cpu, write_section

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SIZES = "2,3,4,5,6,8,10,15,20,30,40,50"
QUICK_SIZES = "2,5,8"
START = "<!-- planning:start -->"
END = "<!-- planning:end -->"
#: Target: the warm demoplan call takes at most this long (median) for every n up to SMALL_N.
FAST_SECONDS = 0.1
SMALL_N = 8
#: Target: demoplan's median over the direct driver's median, at every n.
MAX_RATIO = 1.0
GOALS = ("random", "cyclic")
#: Cold runs: one `demoplan plan` process against one driver process, per size (random goal).
COLD_SIZES = "6,20"
QUICK_COLD_SIZES = "6"
#: Target: cold `demoplan plan` median over the cold driver's median, at every cold size.
MAX_COLD_RATIO = 1.0
#: "as installed": the environment as it is; "cached": both commands' bytecode kept between runs
#: in a fresh cache (PYTHONPYCACHEPREFIX), filled by an untimed first run of each.
BYTECODE = ("as installed", "cached")

Step = tuple[str, tuple[str, ...]]


# --- the tasks ---------------------------------------------------------------------------------


def rearrangement_domain() -> Domain:
    """The learned-style move: a block goes from its zone to an empty zone."""
    vocabulary = Vocabulary.of(
        [
            TypeDef("block", phrase="block {name}", lifted="the block"),
            TypeDef("zone", phrase="zone {name}", lifted="zone {name}"),
        ],
        [
            Predicate("at", (Param("b", "block"), Param("z", "zone")), "{b} is on {z}"),
            Predicate("empty", (Param("z", "zone"),), "{z} is empty"),
        ],
    )
    move = Operator(
        "moveObject",
        (Param("obj", "block"), Param("from", "zone"), Param("to", "zone")),
        preconditions=frozenset({pos("at", "?obj", "?from"), pos("empty", "?to")}),
        add=frozenset({Atom("at", ("?obj", "?to")), Atom("empty", ("?from",))}),
        delete=frozenset({Atom("at", ("?obj", "?from")), Atom("empty", ("?to",))}),
    )
    return Domain("rearrange", vocabulary, (move,))


def rearrangement_problem(domain: Domain, permutation: Sequence[int], name: str) -> Problem:
    """Block i starts on zone i and must end on zone permutation[i]; zone n starts empty."""
    n = len(permutation)
    objects = {f"b{i}": "block" for i in range(n)}
    objects.update({f"z{i}": "zone" for i in range(n + 1)})
    init = {Atom("at", (f"b{i}", f"z{i}")) for i in range(n)} | {Atom("empty", (f"z{n}",))}
    goal = tuple(pos("at", f"b{i}", f"z{permutation[i]}") for i in range(n))
    return Problem(name, domain.name, objects, frozenset(init), goal)


def goal_permutation(kind: str, n: int, seed: int) -> list[int]:
    if kind == "cyclic":
        return [(i + 1) % n for i in range(n)]
    permutation = list(range(n))
    random.Random(f"{seed}-{n}").shuffle(permutation)
    return permutation


def cycle_lengths(permutation: Sequence[int]) -> list[int]:
    seen = [False] * len(permutation)
    lengths = []
    for start in range(len(permutation)):
        length, i = 0, start
        while not seen[i]:
            seen[i] = True
            i = permutation[i]
            length += 1
        if length:
            lengths.append(length)
    return lengths


def optimal_length(permutation: Sequence[int]) -> int:
    """Each non-trivial cycle costs its length plus one move through the buffer zone."""
    return sum(length + 1 for length in cycle_lengths(permutation) if length > 1)


def replay(permutation: Sequence[int], steps: Sequence[Step]) -> bool:
    """An independent check of a plan: every move legal, every block where the goal wants it."""
    n = len(permutation)
    where = {f"b{i}": f"z{i}" for i in range(n)}
    empty = {f"z{n}"}
    for name, args in steps:
        if name.lower() != "moveobject" or len(args) != 3:
            return False
        block, source, target = (a.lower() for a in args)
        if where.get(block) != source or target not in empty:
            return False
        where[block] = target
        empty.remove(target)
        empty.add(source)
    return all(where[f"b{i}"] == f"z{permutation[i]}" for i in range(n))


@dataclass
class Instance:
    n: int
    goal: str
    permutation: list[int]
    folder: Path

    @property
    def domain_file(self) -> Path:
        return self.folder / "domain.pddl"

    @property
    def problem_file(self) -> Path:
        return self.folder / "problem.pddl"

    @property
    def optimal(self) -> int:
        return optimal_length(self.permutation)


def write_instance(root: Path, n: int, goal: str, seed: int) -> Instance:
    permutation = goal_permutation(goal, n, seed)
    folder = root / f"n{n}-{goal}"
    folder.mkdir()
    domain = rearrangement_domain()
    problem = rearrangement_problem(domain, permutation, f"rearrange-{goal}-{n}")
    Task(domain, problem)  # the model accepts what is written
    (folder / "domain.pddl").write_text(domain_to_pddl(domain, problem))
    (folder / "problem.pddl").write_text(problem_to_pddl(problem, domain))
    return Instance(n, goal, permutation, folder)


# --- the two ways to solve ---------------------------------------------------------------------


@dataclass
class Sample:
    seconds: float
    steps: tuple[Step, ...] | None
    #: Parts of `seconds`, as far as they can be told apart.
    parts: dict[str, float] = field(default_factory=dict)
    error: str = ""


def solve_with_demoplan(instance: Instance, planner: Planner, timeout: float | None) -> Sample:
    """Read the files, build the task, plan and validate: all of it timed."""
    start = time.perf_counter()
    try:
        domain = read_domain(instance.domain_file)
        problem = read_problem(instance.problem_file, domain)
        task = Task(domain, problem)
        read = time.perf_counter() - start
        result: PlanResult = demoplan_plan(task, planner, timeout=timeout)
    except DemoplanError as exc:  # a timeout or a rejected plan: recorded, the run goes on
        return Sample(time.perf_counter() - start, None, error=f"{type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - start
    if not result.solved or result.plan is None:
        return Sample(seconds, None, error=f"{result.outcome.value}")
    if not result.validated:
        return Sample(seconds, None, error="plan not validated")
    translate, search = log_times(result.log)
    parts = {
        "read": read,
        "translate": translate,
        "search": search,
        # Writing the PDDL, temporary files, process round trips, starting the search binary,
        # mapping names back and validating.
        "other": seconds - read - translate - search,
    }
    return Sample(seconds, result.plan.steps, parts)


def driver_command(instance: Instance, plan_file: Path) -> list[str]:
    return [
        sys.executable,
        str(downward_dir() / "fast-downward.py"),
        "--plan-file",
        str(plan_file),
        "--alias",
        SATISFICING_ALIAS,
        str(instance.domain_file),
        str(instance.problem_file),
    ]


def solve_directly(instance: Instance, timeout: float | None) -> Sample:
    """The Fast Downward driver as a subprocess; only `subprocess.run` is timed."""
    plan_file = instance.folder / "direct.plan"
    plan_file.unlink(missing_ok=True)
    command = driver_command(instance, plan_file)
    start = time.perf_counter()
    try:
        # The driver writes its output.sas to the working directory: keep it in the instance's.
        done = subprocess.run(
            command, cwd=instance.folder, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return Sample(time.perf_counter() - start, None, error="timeout")
    seconds = time.perf_counter() - start
    if done.returncode != 0 or not plan_file.exists():
        return Sample(seconds, None, error=f"driver exit code {done.returncode}")
    translate, search = log_times(done.stdout)
    parts = {"translate": translate, "search": search, "other": seconds - translate - search}
    return Sample(seconds, read_plan(plan_file), parts)


def read_plan(path: Path) -> tuple[Step, ...]:
    return read_plan_text(path.read_text())


def read_plan_text(text: str) -> tuple[Step, ...]:
    steps = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("(") and line.endswith(")"):
            name, *args = line[1:-1].split()
            steps.append((name, tuple(args)))
    return tuple(steps)


_TRANSLATE_DONE = re.compile(r"^Done! \[[\d.]+s CPU, ([\d.]+)s wall-clock\]", re.MULTILINE)
_SEARCH_TOTAL = re.compile(r"\] Total time: ([\d.]+)s", re.MULTILINE)


def log_times(log: str) -> tuple[float, float]:
    """The translator's and the search's own wall-clock times, as Fast Downward logs them."""
    translate = _TRANSLATE_DONE.findall(log)
    search = _SEARCH_TOTAL.findall(log)
    return (float(translate[-1]) if translate else 0.0, float(search[-1]) if search else 0.0)


# --- running -----------------------------------------------------------------------------------


@dataclass
class Row:
    instance: Instance
    demoplan: list[Sample]
    direct: list[Sample]

    def ok(self, samples: list[Sample]) -> list[Sample]:
        return [s for s in samples if s.steps is not None]

    def median(self, samples: list[Sample]) -> float:
        good = self.ok(samples)
        return statistics.median(s.seconds for s in good) if good else float("nan")

    def part(self, samples: list[Sample], name: str) -> float:
        good = self.ok(samples)
        return statistics.median(s.parts.get(name, 0.0) for s in good) if good else float("nan")

    @property
    def demoplan_seconds(self) -> float:
        return self.median(self.demoplan)

    @property
    def direct_seconds(self) -> float:
        return self.median(self.direct)

    @property
    def ratio(self) -> float:
        return self.demoplan_seconds / self.direct_seconds

    @property
    def validated(self) -> bool:
        """Every demoplan repeat returned a plan that demoplan validated and the replay accepted."""
        return all(s.steps is not None for s in self.demoplan)

    @staticmethod
    def lengths(samples: list[Sample]) -> list[int]:
        return sorted({len(s.steps) for s in samples if s.steps is not None})

    def errors(self) -> list[str]:
        return [f"demoplan: {s.error}" for s in self.demoplan if s.error] + [
            f"direct: {s.error}" for s in self.direct if s.error
        ]


def repeats_for(n: int, args: argparse.Namespace) -> int:
    if args.repeats is not None:
        return int(args.repeats)
    return int(args.repeats_small if n <= args.large_above else args.repeats_large)


def warm_up(planner: Planner, root: Path, timeout: float | None) -> None:
    """Start the planner's helper and solve one small task, and run the driver once: untimed."""
    start_helper = getattr(planner, "warm_up", None)
    if callable(start_helper):
        start_helper()
    instance = write_instance(root, 3, "cyclic", 0)
    solve_with_demoplan(instance, planner, timeout)
    solve_directly(instance, timeout)


def check(instance: Instance, sample: Sample, task: Task, who: str) -> None:
    """Both plans must be valid: for demoplan's model and for an independent replay."""
    if sample.steps is None:
        return
    try:
        validate(task, Plan(sample.steps))
    except Exception as exc:
        sample.error = f"{who} plan rejected by demoplan: {exc}"
        sample.steps = None
        return
    if not replay(instance.permutation, sample.steps):
        sample.error = f"{who} plan rejected by the independent replay"
        sample.steps = None


def run(args: argparse.Namespace, sizes: list[int]) -> list[Row]:
    rows: list[Row] = []
    with (
        make_planner(args.planner) as planner,
        tempfile.TemporaryDirectory(prefix="demoplan-bench-") as tmp,
    ):
        root = Path(tmp)
        (root / "warm-up").mkdir()
        warm_up(planner, root / "warm-up", args.timeout)
        for n in sizes:
            for goal in GOALS:
                instance = write_instance(root, n, goal, args.seed)
                domain = read_domain(instance.domain_file)
                task = Task(domain, read_problem(instance.problem_file, domain))
                row = Row(instance, [], [])
                for _ in range(repeats_for(n, args)):
                    ours = solve_with_demoplan(instance, planner, args.timeout)
                    check(instance, ours, task, "demoplan")
                    row.demoplan.append(ours)
                    theirs = solve_directly(instance, args.timeout)
                    check(instance, theirs, task, "direct")
                    row.direct.append(theirs)
                rows.append(row)
                print(progress_line(row), flush=True)
    return rows


# --- cold: a new process for one plan ----------------------------------------------------------


@dataclass
class ColdRow(Row):
    bytecode: str = ""
    #: Of demoplan's time, importing the reader and reading the files (a separate process).
    reading: float = float("nan")

    def cpu(self, samples: list[Sample]) -> float:
        return self.part(samples, "cpu")

    @property
    def cpu_ratio(self) -> float:
        return self.cpu(self.demoplan) / self.cpu(self.direct)

    @property
    def ratio_without_reading(self) -> float:
        """An estimate: what the ratio would be if reading the files cost nothing."""
        return (self.demoplan_seconds - self.reading) / self.direct_seconds


def demoplan_command() -> list[str]:
    """The installed `demoplan` command beside this interpreter, else the same through `-m`."""
    script = Path(sys.executable).with_name("demoplan")
    return [str(script)] if script.exists() else [sys.executable, "-m", "demoplan.cli"]


def cold_environment(bytecode: str, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    if bytecode == "cached":
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def timed(command: list[str], env: dict[str, str], cwd: Path, timeout: float | None) -> Sample:
    """Run the command; its wall-clock time, and as part "cpu" the CPU time of it and its
    children (user + system), which the machine's other load disturbs less."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    try:
        done = subprocess.run(
            command, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return Sample(time.perf_counter() - start, None, error="timeout")
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    sample = Sample(seconds, None, {"cpu": cpu})
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or [""])[-1]
        sample.error = f"exit code {done.returncode}: {last}"
    else:
        sample.steps = read_plan_text(done.stdout)
    return sample


def cold_demoplan(instance: Instance, env: dict[str, str], timeout: float | None) -> Sample:
    command = [*demoplan_command(), "plan", str(instance.domain_file), str(instance.problem_file)]
    if timeout is not None:
        command += ["--timeout", f"{timeout:g}"]
    return timed(command, env, instance.folder, timeout)


def cold_direct(instance: Instance, env: dict[str, str], timeout: float | None) -> Sample:
    plan_file = instance.folder / "direct.plan"
    plan_file.unlink(missing_ok=True)
    sample = timed(driver_command(instance, plan_file), env, instance.folder, timeout)
    if sample.error or not plan_file.exists():
        sample.error = sample.error or "no plan file"
        sample.steps = None
    else:
        sample.steps = read_plan(plan_file)
    return sample


_READ_ONLY = """
import sys, time
start = time.perf_counter()
from demoplan.pddl import read_task
from demoplan.world.cell import cell_vocabulary
read_task(sys.argv[1], sys.argv[2], cell_vocabulary())
print(time.perf_counter() - start)
"""


def cold_reading(instance: Instance, env: dict[str, str]) -> float:
    """Seconds a new process spends importing demoplan's reader and reading both files, as
    `demoplan plan` does first (timed inside that process)."""
    command = [sys.executable, "-c", _READ_ONLY, str(instance.domain_file)]
    command.append(str(instance.problem_file))
    times = []
    for _ in range(3):
        done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
        times.append(float(done.stdout))
    return statistics.median(times)


def run_cold(args: argparse.Namespace) -> list[ColdRow]:
    rows: list[ColdRow] = []
    with tempfile.TemporaryDirectory(prefix="demoplan-bench-cold-") as tmp:
        root = Path(tmp)
        for bytecode in BYTECODE:
            cache = root / f"bytecode-{bytecode.replace(' ', '-')}"
            env = cold_environment(bytecode, cache)
            for n in args.cold_sizes:
                folder = root / bytecode.replace(" ", "-")
                folder.mkdir(exist_ok=True)
                instance = write_instance(folder, n, "random", args.seed)
                domain = read_domain(instance.domain_file)
                task = Task(domain, read_problem(instance.problem_file, domain))
                cold_demoplan(instance, env, args.timeout)  # untimed: fills the cache if any
                cold_direct(instance, env, args.timeout)
                row = ColdRow(instance, [], [], bytecode)
                for _ in range(args.cold_repeats):
                    ours = cold_demoplan(instance, env, args.timeout)
                    check(instance, ours, task, "demoplan")
                    row.demoplan.append(ours)
                    theirs = cold_direct(instance, env, args.timeout)
                    check(instance, theirs, task, "direct")
                    row.direct.append(theirs)
                row.reading = cold_reading(instance, env)
                rows.append(row)
                print(
                    f"cold n={n:>3} bytecode {bytecode:<12} demoplan plan "
                    f"{row.demoplan_seconds:7.3f} s  driver {row.direct_seconds:7.3f} s  "
                    f"ratio {row.ratio:5.2f} (CPU {row.cpu_ratio:5.2f}; reading "
                    f"{row.reading:.3f} s)"
                    + (f"  ERRORS: {'; '.join(row.errors())}" if row.errors() else ""),
                    flush=True,
                )
    return rows


def progress_line(row: Row) -> str:
    i = row.instance
    text = (
        f"n={i.n:>3} {i.goal:<6} demoplan {row.demoplan_seconds:8.3f} s  "
        f"direct {row.direct_seconds:8.3f} s  ratio {row.ratio:5.2f}  "
        f"length {fmt_lengths(Row.lengths(row.demoplan))}/{fmt_lengths(Row.lengths(row.direct))}"
        f" (optimal {i.optimal})"
    )
    errors = row.errors()
    return text + (f"  ERRORS: {'; '.join(errors)}" if errors else "")


# --- reporting ---------------------------------------------------------------------------------


def fmt_lengths(lengths: list[int]) -> str:
    return "/".join(map(str, lengths)) if lengths else "–"


def fmt_seconds(value: float) -> str:
    if value != value:  # nan
        return "–"
    return f"{value:.3f}" if value < 10 else f"{value:.2f}"


@dataclass
class Verdict:
    name: str
    passed: bool
    detail: str


def verdicts(rows: list[Row]) -> list[Verdict]:
    small = [r for r in rows if r.instance.n <= SMALL_N]
    slow = [r for r in small if not r.demoplan_seconds <= FAST_SECONDS]
    fast_detail = (
        f"slowest: n={max(small, key=lambda r: r.demoplan_seconds).instance.n} "
        f"{max(small, key=lambda r: r.demoplan_seconds).instance.goal} at "
        f"{max(r.demoplan_seconds for r in small):.3f} s"
        if small
        else "no size ≤ 8 was run"
    )
    if slow:
        fast_detail += "; over the target: " + ", ".join(
            f"n={r.instance.n} {r.instance.goal} ({r.demoplan_seconds:.3f} s)" for r in slow
        )
    over = [r for r in rows if not r.ratio <= MAX_RATIO]
    worst = max(rows, key=lambda r: r.ratio) if rows else None
    ratio_detail = (
        f"highest: {worst.ratio:.2f} at n={worst.instance.n} {worst.instance.goal}"
        if worst
        else "nothing was run"
    )
    if over:
        ratio_detail += "; over the target: " + ", ".join(
            f"n={r.instance.n} {r.instance.goal} ({r.ratio:.2f})" for r in over
        )
    failures = [r for r in rows if r.errors()]
    return [
        Verdict(
            f"demoplan ≤ {FAST_SECONDS:g} s (median, warm) at every n ≤ {SMALL_N}",
            bool(small) and not slow and not any(r in failures for r in small),
            fast_detail,
        ),
        Verdict(
            f"ratio demoplan / direct ≤ {MAX_RATIO:g} at every n",
            bool(rows) and not over and not failures,
            ratio_detail,
        ),
    ]


def cold_verdicts(rows: list[ColdRow]) -> list[Verdict]:
    results = []
    for bytecode in BYTECODE:
        mine = [r for r in rows if r.bytecode == bytecode]
        if not mine:
            continue
        over = [r for r in mine if not r.ratio <= MAX_COLD_RATIO]
        worst = max(mine, key=lambda r: r.ratio)
        detail = f"highest: {worst.ratio:.2f} at n={worst.instance.n}"
        if over:
            detail += "; over the target: " + ", ".join(
                f"n={r.instance.n} ({r.ratio:.2f})" for r in over
            )
        results.append(
            Verdict(
                f"cold `demoplan plan` / cold driver ≤ {MAX_COLD_RATIO:g} (median wall clock) at "
                f"every n, bytecode {bytecode}",
                not over and not any(r.errors() for r in mine),
                detail,
            )
        )
    return results


def source_revision() -> str:
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "src"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        return "unknown"
    if not head:
        return "unknown"
    return f"{head} (with uncommitted changes under src/)" if dirty else head


def version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def command_line() -> str:
    argv = getattr(sys, "orig_argv", None) or [sys.executable, *sys.argv]
    return shlex.join(argv)


def cold_markdown(rows: list[ColdRow], args: argparse.Namespace) -> list[str]:
    if not rows:
        return []
    bytecode_now = (
        "PYTHONDONTWRITEBYTECODE=1 here: demoplan's modules, an editable install that pip "
        "never compiled, are compiled on every run, while pip compiled the driver's at install"
        if os.environ.get("PYTHONDONTWRITEBYTECODE")
        else "bytecode written and read as Python does by default"
    )
    lines = [
        "",
        "### Cold: a new process for one plan",
        "",
        f"`{shlex.join(['demoplan', 'plan', 'DOMAIN', 'PROBLEM'])}` (run as "
        f"`{shlex.join(demoplan_command())}`) against "
        f"`fast-downward.py --alias {SATISFICING_ALIAS}` on the same files, each a new process "
        "as from a shell, alternately, "
        f"{args.cold_repeats} times each; random goal. demoplan's time covers starting Python, "
        "its imports, reading and checking both files, translating (in that process: a one-shot "
        "call starts no helper), the search binary and validating the plan; the driver's covers "
        "starting Python, the driver, the translator as a second Python process and the search "
        "binary. Bytecode *as installed*: the environment as it is "
        f"({bytecode_now}). *Cached*: both commands' bytecode kept in a fresh "
        "`PYTHONPYCACHEPREFIX` filled by an untimed first run of each, as after any first run "
        "of an ordinary installation. CPU is user + system time of the process and its children "
        "(medians). *Of which reading*: a new process importing demoplan's PDDL reader and "
        "reading both files, timed inside it (median of 3), the part of `demoplan plan` before "
        "any planning; *ratio without reading* is (demoplan plan − reading) / driver, an "
        "estimate of the rest of the command against the driver.",
        "",
        "| n | bytecode | demoplan plan s | of which reading s | driver s | ratio "
        "| ratio without reading | demoplan CPU s | driver CPU s | CPU ratio | demoplan length "
        "| driver length |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        lines.append(
            f"| {row.instance.n} | {row.bytecode} | {fmt_seconds(row.demoplan_seconds)} "
            f"| {fmt_seconds(row.reading)} | {fmt_seconds(row.direct_seconds)} | {row.ratio:.2f} "
            f"| {row.ratio_without_reading:.2f} "
            f"| {fmt_seconds(row.cpu(row.demoplan))} | {fmt_seconds(row.cpu(row.direct))} "
            f"| {row.cpu_ratio:.2f} | {fmt_lengths(Row.lengths(row.demoplan))} "
            f"| {fmt_lengths(Row.lengths(row.direct))} |"
        )
    errors = [(row, e) for row in rows for e in row.errors()]
    if errors:
        lines += ["", "Cold failures:", ""]
        lines += [f"- n={r.instance.n} ({r.bytecode}): {e}" for r, e in errors]
    return lines


def load_note(loads: tuple[float, float]) -> str:
    text = f"load average (1 min) {loads[0]:.1f} at the start, {loads[1]:.1f} at the end"
    if max(loads) > 0.5:
        text += (
            f" on {os.cpu_count()} cores: other work shared the machine, so compare the "
            "ratios (each measured side by side) rather than the absolute times"
        )
    return text


def markdown(
    rows: list[Row],
    cold: list[ColdRow],
    args: argparse.Namespace,
    sizes: list[int],
    started: str,
    loads: tuple[float, float],
) -> str:
    repeats = sorted({repeats_for(n, args) for n in sizes})
    lines = [
        START,
        "## Planning: demoplan against the Fast Downward driver",
        "",
        f"- Date (UTC): {started}",
        f"- Command: `{command_line()}`",
        f"- Machine: {platform.platform()}; {cpu()}; {os.cpu_count()} cores; {load_note(loads)}",
        f"- Python {platform.python_version()}; up-fast-downward {version('up-fast-downward')}; "
        f"pddl {version('pddl')}; demoplan {source_revision()}",
        f"- Planner: demoplan `{args.planner}` (one session for the whole run) against "
        f"`fast-downward.py --alias {SATISFICING_ALIAS}`; goal seed {args.seed}; "
        f"repeats per instance: {', '.join(map(str, repeats))}",
        "",
        "Task: n blocks b0..b(n-1) on zones z0..z(n-1) and one empty buffer zone zn, one action "
        "`moveObject(?obj - block ?from - zone ?to - zone)`. Goals: a seeded random permutation "
        "and the cycle block i → zone (i+1) mod n. Optimal length: each non-trivial cycle of the "
        "permutation costs its length + 1 moves.",
        "",
        "| n | goal | optimal | demoplan s | direct s | ratio | demoplan length | direct length "
        "| demoplan validated? | demoplan optimal? |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for row in rows:
        i = row.instance
        ours = Row.lengths(row.demoplan)
        lines.append(
            f"| {i.n} | {i.goal} | {i.optimal} | {fmt_seconds(row.demoplan_seconds)} "
            f"| {fmt_seconds(row.direct_seconds)} | {row.ratio:.2f} | {fmt_lengths(ours)} "
            f"| {fmt_lengths(Row.lengths(row.direct))} "
            f"| {'yes' if row.validated else 'no'} "
            f"| {'yes' if ours == [i.optimal] else 'no' if ours else '–'} |"
        )
    lines += [
        "",
        "Where the time goes (medians, seconds; translate and search are Fast Downward's own "
        "wall-clock figures from its log; *other* is the rest: for demoplan writing the PDDL, "
        "temporary files, the round trip to the translator process, starting the search binary, "
        "and validating the plan; for the driver starting Python, importing the translator "
        "and starting the search binary):",
        "",
        "| n | goal | demoplan read | demoplan translate | demoplan search | demoplan other "
        "| direct translate | direct search | direct other |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        i = row.instance
        cells = [row.part(row.demoplan, p) for p in ("read", "translate", "search", "other")]
        cells += [row.part(row.direct, p) for p in ("translate", "search", "other")]
        lines.append(f"| {i.n} | {i.goal} | " + " | ".join(fmt_seconds(c) for c in cells) + " |")
    errors = [(row, e) for row in rows for e in row.errors()]
    if errors:
        lines += ["", "Failures:", ""]
        lines += [f"- n={r.instance.n} {r.instance.goal}: {e}" for r, e in errors]
    lines += cold_markdown(cold, args)
    lines += ["", "Targets:", ""]
    for verdict in [*verdicts(rows), *cold_verdicts(cold)]:
        lines.append(
            f"- **{'PASS' if verdict.passed else 'FAIL'}** {verdict.name} ({verdict.detail})"
        )
    lines += [
        "",
        "Method: the PDDL files of each instance are written once with demoplan's writer. "
        "Each instance is then solved alternately through demoplan and directly (demoplan, "
        "direct, demoplan, direct, ...), so drift in the machine's load affects both alike; the "
        "table gives the median of the repeats. The demoplan time covers the whole call: reading "
        "both files with `read_domain`/`read_problem`, building the `Task`, and `plan()`, which "
        "writes the PDDL, runs the translator in the planner's long-lived helper process and the "
        "search binary, maps the names back and replays the plan on the model. One planner "
        "session serves the whole run and is warmed up (helper started, one small task solved, "
        "and the driver run once) before anything is timed. The direct time is `subprocess.run` "
        "of the driver on the same files. Every plan of both ways is checked with demoplan's "
        "validator and with an independent replay of the moves.",
        END,
    ]
    return "\n".join(lines) + "\n"


def parse_sizes(text: str) -> list[int]:
    sizes = [int(s) for s in text.split(",") if s.strip()]
    if not sizes or any(s < 1 for s in sizes):
        raise argparse.ArgumentTypeError("sizes are positive integers, e.g. 2,5,8")
    return sizes


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--sizes", type=parse_sizes, help=f"numbers of blocks (default {DEFAULT_SIZES})"
    )
    parser.add_argument(
        "--repeats", type=int, help="repeats per instance at every n (overrides the two below)"
    )
    parser.add_argument(
        "--repeats-small", type=int, default=5, help="repeats for n ≤ --large-above (default 5)"
    )
    parser.add_argument("--repeats-large", type=int, default=3, help="repeats above it (default 3)")
    parser.add_argument(
        "--large-above",
        type=int,
        default=20,
        help="where the large sizes start (default: above 20)",
    )
    parser.add_argument(
        "--quick", action="store_true", help=f"sizes {QUICK_SIZES} and 2 repeats unless given"
    )
    parser.add_argument(
        "--cold-sizes",
        type=parse_sizes,
        help=f"numbers of blocks of the cold runs (default {COLD_SIZES}; --quick: "
        f"{QUICK_COLD_SIZES})",
    )
    parser.add_argument(
        "--cold-repeats", type=int, help="repeats per cold run (default 11; --quick: 3)"
    )
    parser.add_argument("--no-cold", action="store_true", help="skip the cold runs")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random goals (default 0)")
    parser.add_argument(
        "--timeout", type=float, default=600.0, help="seconds per solve (default 600)"
    )
    parser.add_argument(
        "--planner", default="fast-downward", help="demoplan planner (default fast-downward)"
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=ROOT / "docs" / "benchmarks.md",
        help="markdown file to update (default docs/benchmarks.md)",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.sizes = args.sizes or parse_sizes(QUICK_SIZES)
        if args.repeats is None:
            args.repeats = 2
    args.sizes = args.sizes or parse_sizes(DEFAULT_SIZES)
    args.cold_sizes = args.cold_sizes or parse_sizes(QUICK_COLD_SIZES if args.quick else COLD_SIZES)
    if args.cold_repeats is None:
        args.cold_repeats = 3 if args.quick else 11
    for name in ("repeats", "repeats_small", "repeats_large", "cold_repeats"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    started = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    load_at_start = os.getloadavg()[0]
    rows = run(args, args.sizes)
    cold = [] if args.no_cold else run_cold(args)
    loads = (load_at_start, os.getloadavg()[0])
    for verdict in [*verdicts(rows), *cold_verdicts(cold)]:
        print(f"{'PASS' if verdict.passed else 'FAIL'}: {verdict.name} ({verdict.detail})")
    write_section(args.output, markdown(rows, cold, args, args.sizes, started, loads), START, END)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
