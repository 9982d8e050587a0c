"""Fuzzing the command line at length: mutated domains, problems, trajectories and scenes
(tests/fuzz_corpus.py) through `demoplan plan`, `learn` and `cell`, in-process, one warm planner
for the whole run.

Counts every outcome: exit codes, tracebacks (an exception escaping `main`), hangs (more than
30 s of CPU on one input), and whether each exit 2 was one line naming `file:line`. Scenes that
load are also built in the simulated cell and perceived, for a sample of them (`--cells`).

Run from the repository root:

    .venv/bin/python benchmarks/fuzz.py                 # 10 000 cases, writes docs/benchmarks.md
    .venv/bin/python benchmarks/fuzz.py --cases 400     # a short run

The results replace the section between `<!-- fuzz:start -->` and `<!-- fuzz:end -->`.
"""

from __future__ import annotations

import argparse
import collections
import datetime as dt
import platform
import random
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from demoplan.planning import make_planner  # noqa: E402
from fuzz_corpus import FORMATS, Outcome, outcome_ok, random_case, run_case  # noqa: E402
from report import write_section  # noqa: E402

START, END = "<!-- fuzz:start -->", "<!-- fuzz:end -->"
LOCATED = re.compile(r"^demoplan: error: .+?:\d+: ")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cells", type=int, default=40, help="loaded scenes built in the cell")
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args(argv)

    rng = random.Random(args.seed)
    counts: dict[str, collections.Counter[str]] = {k: collections.Counter() for k in FORMATS}
    problems: list[str] = []
    slowest: tuple[float, str] = (0.0, "")
    cells_built = 0
    started = time.perf_counter()
    planner = make_planner("fast-downward")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(args.cases):
                kind = FORMATS[i % len(FORMATS)]
                case = random_case(kind, rng)
                build = False
                outcome, command = run_case(case, Path(tmp) / "case", planner)
                if kind == "scene" and outcome.code == 0 and cells_built < args.cells:
                    outcome, command = run_case(case, Path(tmp) / "case", planner, build_cell=True)
                    build = True
                    cells_built += 1
                tally(counts[kind], outcome, build)
                wrong = outcome_ok(outcome)
                if wrong:
                    problems.append(f"{kind}: {wrong} — {case}")
                if outcome.seconds > slowest[0]:
                    slowest = (outcome.seconds, f"{kind} {command[0]}")
                if (i + 1) % 1000 == 0:
                    print(f"{i + 1} cases, {len(problems)} problems", flush=True)
    finally:
        planner.close()
    seconds = time.perf_counter() - started
    section = markdown(args, counts, problems, slowest, seconds)
    print(section)
    write_section(args.output, section, START, END)
    return 1 if problems else 0


def tally(counter: collections.Counter[str], outcome: Outcome, built: bool) -> None:
    counter["cases"] += 1
    if outcome.hung:
        counter["hang"] += 1
    elif outcome.traceback:
        counter["traceback"] += 1
    else:
        counter[f"exit {outcome.code}"] += 1
        if outcome.code == 2:
            counter["exit 2, one line"] += outcome.one_line
            counter["exit 2, file:line"] += bool(LOCATED.match(outcome.stderr))
    if built:
        counter["built in the cell"] += 1
        counter["built, exit 0"] += outcome.code == 0


def markdown(
    args: argparse.Namespace,
    counts: dict[str, collections.Counter[str]],
    problems: list[str],
    slowest: tuple[float, str],
    seconds: float,
) -> str:
    columns = [
        "cases",
        "exit 0",
        "exit 1",
        "exit 2",
        "exit 2, one line",
        "exit 2, file:line",
        "exit 130",
        "traceback",
        "hang",
    ]
    total: collections.Counter[str] = collections.Counter()
    for c in counts.values():
        total.update(c)
    rows = [
        f"| {kind} | " + " | ".join(str(counts[kind][c]) for c in columns) + " |"
        for kind in FORMATS
    ]
    rows.append("| **all** | " + " | ".join(f"**{total[c]}**" for c in columns) + " |")
    other = sum(
        v
        for k, v in total.items()
        if k.startswith("exit ") and k.split()[1].rstrip(",") not in ("0", "1", "2", "130")
    )
    lines = [
        START,
        "## Fuzzing the command line",
        "",
        f"- Date (UTC): {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC",
        f"- Command: `.venv/bin/python benchmarks/fuzz.py --cases {args.cases} --seed {args.seed}`",
        f"- Machine: {platform.platform()}; Python {platform.python_version()}; {seconds:.0f} s wall",
        "",
        "Mutated inputs (tests/fuzz_corpus.py: deletions, duplications, inserted keywords and "
        "brackets, swapped lines, changed case, truncation, nesting 50–3000 deep, extreme numbers "
        "(nan, inf, 1e309, 401 digits), a line repeated up to 20 000 times, invalid UTF-8) of "
        "valid domains, problems (including a verbatim upper-case IPC-2000 one), SAM and AMLGym "
        "trajectories and the paper's scene, through `demoplan plan --timeout 10`, `demoplan "
        "learn` and `demoplan cell`, in-process with one warm planner. A scene that loads is built "
        f"in the simulated cell and perceived for the first {args.cells} of them.",
        "",
        "| format | " + " | ".join(columns) + " |",
        "|---|" + "---:|" * len(columns),
        *rows,
        "",
        f"Scenes built in the cell: {counts['scene']['built in the cell']}, of which exit 0: "
        f"{counts['scene']['built, exit 0']}. Slowest case: {slowest[0]:.1f} s CPU ({slowest[1]}).",
        "",
        f"- **{'PASS' if not total['traceback'] else 'FAIL'}** 0 tracebacks ({total['traceback']})",
        f"- **{'PASS' if not total['hang'] else 'FAIL'}** 0 hangs ({total['hang']})",
        f"- **{'PASS' if not other else 'FAIL'}** 0 exits other than 0/1/2/130 ({other})",
        f"- **{'PASS' if total['exit 2'] == total['exit 2, one line'] else 'FAIL'}** every exit 2 "
        f"is one line on stderr ({total['exit 2, one line']} of {total['exit 2']}; "
        f"{total['exit 2, file:line']} name a line, the others a file: unreadable, too large, "
        "or missing)",
    ]
    if problems:
        lines += ["", "Problems:", "", *[f"- {p}" for p in problems[:30]]]
    lines.append(END)
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
