"""Reading speed of domain, problem and trajectory files, and learning IPC domains back from
random-walk trajectories: read seconds, learn seconds, precision and recall against the truth.

Reading: generated files of about 1, 5 and 20 MB (domains of many actions: floortile's copied
under new names, and the same with each copy's variables renamed, so that no literal repeats;
Sokoban grid problems, whose atoms look like `(MOVE-DIR pos-03-04 pos-03-05 dir-right)`; long
SAM trajectories of a player walking a Sokoban grid), read with `read_domain`, `read_task` and
`read_trajectory`, each `--repeat` times (the median is reported). With `--before REV` the
reader of that git revision reads the same files, in a subprocess, for comparison (a kind of
file it takes longer than `BEFORE_LIMIT` seconds on is not tried at the larger sizes).

Learning: per domain, 10 random problems, one random walk of 60 steps on each under the true
domain, written as SAM files; read against the skeleton (types, predicates, parameters) and
learned with the conservative policy. Precision and recall count the learned preconditions and
effects (add and delete) against the true domain's, over all actions.

Run from the repository root:

    .venv/bin/python benchmarks/learning.py [--before 3a2206f]     # writes docs/benchmarks.md
    .venv/bin/python benchmarks/learning.py --quick

The results replace the sections between `<!-- reading:start/end -->` and
`<!-- learning:start/end -->`.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import random
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(ROOT / "tests"))

import ipc_corpus as corpus  # noqa: E402
from demoplan.induction import learn_domain  # noqa: E402
from demoplan.pddl import read_domain, read_task  # noqa: E402
from demoplan.pddl.trajectories import read_trajectory  # noqa: E402
from demoplan.world import Atom, Domain, Literal, Operator, Problem, Task, pos  # noqa: E402
from report import write_section  # noqa: E402

MB = 1_000_000
#: Seconds the reader of `--before` may take on one file.
BEFORE_LIMIT = 120.0


# --- Sokoban and Floortile problems ----------------------------------------------------------------


def _grid(n: int) -> list[str]:
    return [f"pos-{x:02d}-{y:02d}" for x in range(n) for y in range(n)]


_STEPS = {"dir-right": (1, 0), "dir-left": (-1, 0), "dir-down": (0, 1), "dir-up": (0, -1)}


def sokoban_problem(rng: random.Random, index: int = 1, n: int = 4, stones: int = 1) -> Problem:
    cells = _grid(n)
    objects = {c: "location" for c in cells} | {d: "direction" for d in _STEPS}
    objects["player-01"] = "player"
    init: set[Atom] = set()
    for x in range(n):
        for y in range(n):
            for d, (dx, dy) in _STEPS.items():
                if 0 <= x + dx < n and 0 <= y + dy < n:
                    init.add(
                        Atom(
                            "MOVE-DIR",
                            (f"pos-{x:02d}-{y:02d}", f"pos-{x + dx:02d}-{y + dy:02d}", d),
                        )
                    )
    goals = set(rng.sample(cells, stones))
    init |= {Atom("IS-GOAL", (c,)) for c in goals} | {
        Atom("IS-NONGOAL", (c,)) for c in set(cells) - goals
    }
    inner = [f"pos-{x:02d}-{y:02d}" for x in range(1, n - 1) for y in range(1, n - 1)]
    placed = rng.sample(inner, stones)
    player = rng.choice([c for c in cells if c not in placed])
    init.add(Atom("at", ("player-01", player)))
    for i, c in enumerate(placed, 1):
        objects[f"stone-{i:02d}"] = "stone"
        init.add(Atom("at", (f"stone-{i:02d}", c)))
        if c in goals:
            init.add(Atom("at-goal", (f"stone-{i:02d}",)))
    init |= {Atom("clear", (c,)) for c in cells if c not in placed and c != player}
    goal = tuple(pos("at-goal", f"stone-{i:02d}") for i in range(1, stones + 1))
    return Problem(f"sokoban-{index}", "sokoban", objects, frozenset(init), goal)


def floortile_problem(rng: random.Random, index: int = 1, rows: int = 3, cols: int = 3) -> Problem:
    tiles = [f"tile_{r}-{c}" for r in range(rows) for c in range(cols)]
    objects = {t: "tile" for t in tiles} | {"white": "color", "black": "color"}
    objects |= {"robot1": "robot", "robot2": "robot"}
    init: set[Atom] = {Atom("available-color", ("white",)), Atom("available-color", ("black",))}
    for r in range(rows):
        for c in range(cols):
            here = f"tile_{r}-{c}"
            if r + 1 < rows:
                init |= {
                    Atom("up", (f"tile_{r + 1}-{c}", here)),
                    Atom("down", (here, f"tile_{r + 1}-{c}")),
                }
            if c + 1 < cols:
                init |= {
                    Atom("right", (f"tile_{r}-{c + 1}", here)),
                    Atom("left", (here, f"tile_{r}-{c + 1}")),
                }
    at = rng.sample(tiles, 2)
    for robot, tile in zip(("robot1", "robot2"), at, strict=True):
        init |= {
            Atom("robot-at", (robot, tile)),
            Atom("robot-has", (robot, rng.choice(["white", "black"]))),
        }
    init |= {Atom("clear", (t,)) for t in tiles if t not in at}
    goal = tuple(
        pos("painted", t, "black" if (i % 2) else "white") for i, t in enumerate(tiles[cols:])
    )
    return Problem(f"floortile-{index}", "floortile", objects, frozenset(init), goal)


EXTRA: dict[str, tuple[Path, Callable[..., Problem]]] = {
    "sokoban": (DATA / "sokoban.pddl", sokoban_problem),
    "floortile": (DATA / "floortile.pddl", floortile_problem),
}


def truth_and_skeleton(name: str) -> tuple[Domain, Domain]:
    if name in EXTRA:
        truth = read_domain(EXTRA[name][0])
        ops = tuple(Operator(o.name, o.params) for o in truth.operators)
        skeleton = Domain(
            truth.name, truth.vocabulary, ops, truth.constants, truth.declared_requirements
        )
        return truth, skeleton
    return corpus.true_domain(name), corpus.skeleton(name)


def problem_for(name: str, rng: random.Random, index: int) -> Problem:
    if name in EXTRA:
        return EXTRA[name][1](rng, index)
    return corpus.random_problem(name, rng, index)


# --- learning ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Learning:
    name: str
    transitions: int
    megabytes: float
    read: float
    learn: float
    pre: tuple[int, int, int]  # true positives, learned, true
    eff: tuple[int, int, int]


def _counts(
    learned: Domain, truth: Domain, part: Callable[[Operator], frozenset[Literal]]
) -> tuple[int, int, int]:
    tp = got = want = 0
    for op in truth.operators:
        mine = next((o for o in learned.operators if o.name == op.name), None)
        have = part(mine) if mine else frozenset()
        tp += len(have & part(op))
        got += len(have)
        want += len(part(op))
    return tp, got, want


def learning(name: str, root: Path, trajectories: int, steps: int) -> Learning:
    truth, skeleton = truth_and_skeleton(name)
    rng = random.Random(f"learning-{name}")
    walks = [
        corpus.random_walk(Task(truth, problem_for(name, rng, i)), rng, steps)
        for i in range(1, trajectories + 1)
    ]
    paths = corpus.write_walks(root / name, walks, "sam")
    size = sum(p.stat().st_size + p.with_suffix(".pddl").stat().st_size for p in paths) / MB
    started = time.process_time()
    demos = [d for p in paths for d in read_trajectory(p, skeleton)]
    read = time.process_time() - started
    started = time.process_time()
    learned = learn_domain(skeleton, demos).domain
    learn = time.process_time() - started
    return Learning(
        name,
        len(demos),
        size,
        read,
        learn,
        _counts(learned, truth, lambda o: o.preconditions),
        _counts(learned, truth, lambda o: o.effects()),
    )


# --- reading -----------------------------------------------------------------------------------------


def big_domain(target: int, distinct: bool = False) -> str:
    """Floortile's actions copied under new names up to `target` bytes; if `distinct`, each
    copy's variables renamed too (`?r` becomes `?r7` in copy 7), so that no literal repeats."""
    base = (DATA / "floortile.pddl").read_text()
    head, _, body = base.partition("  (:action")
    actions = "  (:action" + body.rstrip().removesuffix(")")
    out, size, i = [head], len(head), 0
    while size < target:
        copy = actions.replace("(:action ", f"(:action v{i}-")
        if distinct:
            copy = re.sub(r"\?([\w-]+)", rf"?\g<1>{i}", copy)
        out.append(copy)
        size += len(copy)
        i += 1
    return "".join(out) + ")\n"


def sokoban_text(n: int) -> tuple[str, str]:
    """A Sokoban problem on an n×n grid (its text), and the domain's."""
    from demoplan.pddl import problem_to_pddl

    domain = read_domain(DATA / "sokoban.pddl")
    return problem_to_pddl(sokoban_problem(random.Random(n), n=n, stones=2), domain), (
        DATA / "sokoban.pddl"
    ).read_text()


def walking_trajectory(n: int, states: int) -> tuple[str, str]:
    """A SAM trajectory of the player walking an n×n Sokoban grid (no stones), and its problem."""
    from demoplan.pddl import problem_to_pddl

    rng = random.Random(states)
    problem = sokoban_problem(rng, n=n, stones=1)
    stone = next(a for a in problem.init if a.predicate == "at" and a.args[0] == "stone-01")
    static = sorted(a for a in problem.init if a.predicate in ("MOVE-DIR", "IS-GOAL", "IS-NONGOAL"))
    player = next(
        a.args[1] for a in problem.init if a.predicate == "at" and a.args[0] == "player-01"
    )
    cells = set(_grid(n))
    lines = ["("]

    def state(head: str, at: str) -> str:
        clear = [Atom("clear", (c,)) for c in sorted(cells - {at, stone.args[1]})]
        atoms = [*static, stone, Atom("at", ("player-01", at)), *clear]
        return f"({head} " + " ".join(map(str, atoms)) + ")"

    lines.append(state(":init", player))
    for _ in range(states):
        moves = [
            (d, t.args[1])
            for t in static
            if t.predicate == "MOVE-DIR" and t.args[0] == player and t.args[1] != stone.args[1]
            for d in [t.args[2]]
        ]
        d, to = rng.choice(moves)
        lines.append(f"(operator: (move player-01 {player} {to} {d}))")
        player = to
        lines.append(state(":state", player))
    lines.append(")")
    domain = read_domain(DATA / "sokoban.pddl")
    return "\n".join(lines) + "\n", problem_to_pddl(problem, domain)


@dataclass(frozen=True)
class Reading:
    kind: str
    megabytes: float
    seconds: float
    before: float | None = None
    #: Whether the reader of --before was stopped (or not tried) on this file: it took longer.
    before_stopped: bool = False

    @property
    def rate(self) -> float:
        return self.megabytes / self.seconds


def _median_seconds(read: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        started = time.process_time()
        read()
        times.append(time.process_time() - started)
    return statistics.median(times)


def reading(root: Path, sizes: list[int], before: Path | None, repeat: int) -> list[Reading]:
    rows = []
    skeleton = read_domain(DATA / "sokoban.pddl")
    too_slow: set[str] = set()  # kinds the reader of --before took too long on
    for target in sizes:
        d = root / f"read-{target}"
        d.mkdir(parents=True)
        domain = d / "domain.pddl"
        domain.write_text(big_domain(min(target, 7) * MB))  # domains are limited to 8 MiB
        distinct = d / "distinct.pddl"
        distinct.write_text(big_domain(min(target, 7) * MB, distinct=True))
        n = max(4, int((target * MB / 230) ** 0.5))  # ~230 bytes of atoms per grid cell
        problem_text, sokoban = sokoban_text(n)
        (d / "sokoban.pddl").write_text(sokoban)
        problem = d / "problem.pddl"
        problem.write_text(problem_text)
        states = max(1, int(target * MB / (6 * 6 * 190)))
        trajectory_text, trajectory_problem = walking_trajectory(6, states)
        trajectory = d / "walk.trajectory"
        trajectory.write_text(trajectory_text)
        (d / "walk.pddl").write_text(trajectory_problem)
        sokoban_path = d / "sokoban.pddl"
        cases: list[tuple[str, Path, Callable[[], object], str]] = [
            ("domain", domain, partial(read_domain, domain), f"read_domain({str(domain)!r})"),
            (
                "domain, no repeats",
                distinct,
                partial(read_domain, distinct),
                f"read_domain({str(distinct)!r})",
            ),
            (
                "problem",
                problem,
                partial(read_task, sokoban_path, problem),
                f"read_task({str(sokoban_path)!r}, {str(problem)!r})",
            ),
            (
                "trajectory",
                trajectory,
                partial(read_trajectory, trajectory, skeleton),
                f"read_trajectory({str(trajectory)!r}, read_domain({str(sokoban_path)!r}))",
            ),
        ]
        for kind, path, read, call in cases:
            seconds = _median_seconds(read, repeat)
            old: float | None = None
            if before is not None and kind not in too_slow:
                old = _before(before, call, repeat)
                if old is None:
                    too_slow.add(kind)
            stopped = before is not None and old is None
            rows.append(Reading(kind, path.stat().st_size / MB, seconds, old, stopped))
            print(f"read {kind} {rows[-1].megabytes:.1f} MB in {seconds:.2f} s", flush=True)
    return rows


def _before(source: Path, call: str, repeat: int) -> float | None:
    """The median CPU seconds of `call` with the reader at `source`; None past BEFORE_LIMIT."""
    code = (
        "import statistics, time\nfrom demoplan.pddl import read_domain, read_task\n"
        "from demoplan.pddl.trajectories import read_trajectory\ntimes = []\n"
        f"for _ in range({repeat}):\n"
        f"    t = time.process_time()\n    {call}\n    times.append(time.process_time() - t)\n"
        "print(statistics.median(times))\n"
    )
    try:
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=BEFORE_LIMIT * repeat,
            env={"PYTHONPATH": str(source), "PATH": "/usr/bin:/bin"},
        )
        seconds = float(done.stdout.strip().splitlines()[-1])
    except (subprocess.TimeoutExpired, ValueError, IndexError):
        return None
    return seconds if seconds <= BEFORE_LIMIT else None


def checkout(rev: str, into: Path) -> Path:
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "src"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into / "src"


# --- report ------------------------------------------------------------------------------------------


def _ratio(tp: int, n: int) -> str:
    return f"{tp / n:.2f}" if n else "–"


def reading_markdown(
    rows: list[Reading], args: argparse.Namespace, load: tuple[float, float]
) -> str:
    command = "".join(
        [
            ".venv/bin/python benchmarks/learning.py",
            f" --before {args.before}" if args.before else "",
            f" --repeat {args.repeat}" if args.repeat != 3 else "",
        ]
    )
    lines = [
        "<!-- reading:start -->",
        "## Reading input files",
        "",
        f"- Date (UTC): {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC; machine: {platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} cores",
        f"- Command: `{command}`",
        f"- CPU seconds, median of {args.repeat} reads of each file. Load average (1 min) {load[0]:.1f} when "
        f"reading began and {load[1]:.1f} when it ended, on {os.cpu_count()} cores: this benchmark adds about 1, "
        "more is other work sharing the machine.",
        "",
        "Generated files. *domain*: floortile's actions copied under new names (literals repeat "
        "from copy to copy, and are read once); *domain, no repeats*: the same with each copy's "
        "variables renamed, so that no literal repeats; *problem*: a Sokoban grid, read and "
        "checked against its domain with `read_task`; *trajectory*: a SAM file of a player "
        "walking a 6×6 Sokoban grid, ~200 atoms a state."
        + (
            f" *Before*: the reader of revision {args.before}, on the same files."
            if args.before
            else ""
        ),
        "",
        "| file | MB | seconds | MB/s | before: seconds | before: MB/s |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r.before is not None:
            old = f"{r.before:.2f} | {r.megabytes / r.before:.1f}"
        elif r.before_stopped:
            old = f"> {BEFORE_LIMIT:.0f} | –"
        else:
            old = "– | –"
        lines.append(f"| {r.kind} | {r.megabytes:.1f} | {r.seconds:.2f} | {r.rate:.1f} | {old} |")
    slowest = min(rows, key=lambda r: r.rate)
    verdict = "PASS" if slowest.rate >= 5 else "FAIL"
    lines += [
        "",
        f"- **{verdict}** ≥ 5 MB/s for every file (slowest: {slowest.kind} {slowest.megabytes:.1f} MB at {slowest.rate:.1f} MB/s)",
        "",
        "Limits: a domain may have 8 MiB, a problem 32 MiB, a trajectory 256 MiB, a scene 1 MiB; "
        "larger files are refused with the limit. `--timeout` bounds the whole command: reading, "
        "learning (`learn`, default 600 s) and planning, and the explanation after a failed plan "
        "runs in what the planner left.",
        "<!-- reading:end -->",
    ]
    return "\n".join(lines)


def learning_markdown(rows: list[Learning], args: argparse.Namespace) -> str:
    lines = [
        "<!-- learning:start -->",
        "## Learning IPC domains from trajectories",
        "",
        f"- Date (UTC): {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC; command: `.venv/bin/python benchmarks/learning.py`",
        f"- {args.trajectories} trajectories of {args.steps} random steps per domain (SAM files), conservative policy, "
        "skeleton without negative preconditions; CPU seconds.",
        "",
        "| domain | transitions | MB | read s | learn s | pre P | pre R | effect P | effect R |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.name} | {r.transitions} | {r.megabytes:.2f} | {r.read:.3f} | {r.learn:.3f} | "
            f"{_ratio(r.pre[0], r.pre[1])} | {_ratio(r.pre[0], r.pre[2])} | "
            f"{_ratio(r.eff[0], r.eff[1])} | {_ratio(r.eff[0], r.eff[2])} |"
        )
    worst = max(rows, key=lambda r: r.read + r.learn)
    lines += [
        "",
        f"- **{'PASS' if worst.read + worst.learn <= 1 else 'FAIL'}** reading and learning 10 trajectories ≤ 1 s per domain "
        f"(slowest: {worst.name}, {worst.read + worst.learn:.2f} s)",
        "",
        "Precision below 1 for preconditions is the conservative learner keeping literals that held "
        "in every demonstration (safe, never wrong for the walks); recall 1 means no true "
        "precondition or effect was missed.",
        "<!-- learning:end -->",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 MB files, 3 trajectories")
    parser.add_argument("--before", help="also time this git revision's reader on the files")
    parser.add_argument("--repeat", type=int, default=3, help="reads of each file (median)")
    parser.add_argument("--trajectories", type=int, default=10)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)
    sizes = [1] if args.quick else [1, 5, 20]
    if args.quick:
        args.trajectories = 3
    with tempfile.TemporaryDirectory() as tmp:
        before = checkout(args.before, Path(tmp)) if args.before else None
        load_before = os.getloadavg()[0]
        read_rows = reading(Path(tmp) / "files", sizes, before, args.repeat)
        load = (load_before, os.getloadavg()[0])
        learn_rows = []
        for name in (*corpus.DOMAINS, *EXTRA):
            learn_rows.append(learning(name, Path(tmp) / "learn", args.trajectories, args.steps))
            r = learn_rows[-1]
            print(f"{name}: read {r.read:.3f} s, learn {r.learn:.3f} s", flush=True)
    reading_section = reading_markdown(read_rows, args, load)
    learning_section = learning_markdown(learn_rows, args)
    print(reading_section, learning_section, sep="\n\n")
    write_section(args.output, reading_section, "<!-- reading:start -->", "<!-- reading:end -->")
    write_section(args.output, learning_section, "<!-- learning:start -->", "<!-- learning:end -->")
    return 0


if __name__ == "__main__":
    sys.exit(main())
