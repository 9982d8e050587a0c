"""Mutated input files and the command lines that read them, for fuzzing the CLI.

Seeds are valid files of each format (domains, problems, SAM and AMLGym trajectories, scenes);
a mutation is a list of (mutator, seed) pairs applied in order, so a case is plain data that
hypothesis can shrink and a benchmark can draw from a `random.Random`.

`run_case` writes the files and runs `demoplan.cli.main` in-process on them, returning what a
user would see: the exit code and stderr, or the exception that escaped (a traceback), or a
hang (more than `HANG_SECONDS` of CPU).
"""

from __future__ import annotations

import contextlib
import io
import random
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import ipc_corpus as corpus
from demoplan.cli import main
from demoplan.pddl import domain_to_pddl, problem_to_pddl
from demoplan.planning import Planner
from demoplan.scene import default_scene_path
from helpers import rearrangement

FORMATS = ("domain", "problem", "trajectory", "scene")
HANG_SECONDS = 30.0

# --- seeds ---------------------------------------------------------------------------------------

_TASK = rearrangement(3)
DOMAIN = domain_to_pddl(_TASK.domain)
PROBLEM = problem_to_pddl(_TASK.problem, _TASK.domain)
#: IPC-2000's blocks domain (track 1, untyped) and a problem of it, verbatim: upper case.
IPC_BLOCKS_DOMAIN = """(define (domain BLOCKS)
  (:requirements :strips)
  (:predicates (on ?x ?y)
               (ontable ?x)
               (clear ?x)
               (handempty)
               (holding ?x)
               )

  (:action pick-up
             :parameters (?x)
             :precondition (and (clear ?x) (ontable ?x) (handempty))
             :effect
             (and (not (ontable ?x))
                   (not (clear ?x))
                   (not (handempty))
                   (holding ?x)))

  (:action put-down
             :parameters (?x)
             :precondition (holding ?x)
             :effect
             (and (not (holding ?x))
                   (clear ?x)
                   (handempty)
                   (ontable ?x)))
  (:action stack
             :parameters (?x ?y)
             :precondition (and (holding ?x) (clear ?y))
             :effect
             (and (not (holding ?x))
                   (not (clear ?y))
                   (clear ?x)
                   (handempty)
                   (on ?x ?y)))
  (:action unstack
             :parameters (?x ?y)
             :precondition (and (on ?x ?y) (clear ?x) (handempty))
             :effect
             (and (holding ?x)
                   (clear ?y)
                   (not (clear ?x))
                   (not (handempty))
                   (not (on ?x ?y)))))
"""
IPC_BLOCKS_PROBLEM = """(define (problem BLOCKS-4-0)
(:domain BLOCKS)
(:objects D B A C )
(:INIT (CLEAR C) (CLEAR A) (CLEAR B) (CLEAR D) (ONTABLE C) (ONTABLE A)
 (ONTABLE B) (ONTABLE D) (HANDEMPTY))
(:goal (AND (ON D C) (ON C B) (ON B A)))
)
"""
SKELETON = """(define (domain cell)
  (:requirements :strips :typing :negative-preconditions)
  (:types block zone)
  (:predicates (at ?b - block ?z - zone) (empty ?z - zone))
  (:action moveObject :parameters (?obj - block ?from - zone ?to - zone)))
"""
TRAJECTORY_PROBLEM = """(define (problem p1) (:domain cell)
  (:objects r g - block A D M - zone)
  (:init (at r D) (at g A) (empty M))
  (:goal (and (at r M))))
"""
SAM = """((:init (at r D) (at g A) (empty M))
(operator: (moveObject r D M))
(:state (at r M) (at g A) (empty D))
(operator: (moveObject g A M))
(:transition_status failure)
(:state (at r M) (at g A) (empty D))
(operator: (moveObject g A D))
(:state (at r M) (at g D) (empty A))
)
"""
AMLGYM = """(:trajectory
(:state (at r D) (at g A) (empty M))
(:action (moveObject r D M))
(:state (at r M) (at g A) (empty D))
)
"""
SCENE = default_scene_path().read_text()


def seeds(kind: str) -> list[str]:
    if kind == "domain":
        return [
            DOMAIN,
            IPC_BLOCKS_DOMAIN,
            *(corpus.domain_path(n).read_text() for n in corpus.DOMAINS),
        ]
    if kind == "problem":
        return [PROBLEM, IPC_BLOCKS_PROBLEM]
    if kind == "trajectory":
        return [SAM, AMLGYM]
    if kind == "scene":
        return [SCENE]
    raise ValueError(kind)


# --- mutators -------------------------------------------------------------------------------------

_PDDL_WORDS = [
    "(",
    ")",
    "(and",
    "(not",
    "(or",
    "(=",
    "(forall (?x)",
    "(when",
    "-",
    "?x",
    "?X",
    ":init",
    ":INIT",
    ":goal",
    ":objects",
    ":action",
    ":parameters",
    ":precondition",
    ":effect",
    ":requirements",
    ":strips",
    ":adl",
    ":typing",
    ":negative-preconditions",
    ":equality",
    "(:types",
    "either",
    "object",
    "AT",
    "at",
    "empty",
    "b0",
    "B0",
    "z1",
    "q",
    "x",
    "1",
    "-1",
    "nan",
    "inf",
    ";",
    "\n",
    "\t",
    "\u00e9",
    "\u2028",
    "\x00",
    "\ufeff",
    "(operator:",
    ":state",
    "(:transition_status",
    "success",
    "failure",
    ":trajectory",
    "define",
    "domain",
    "problem",
    "moveObject",
    "MOVEOBJECT",
]
_TOML_WORDS = [
    "[",
    "]",
    "{",
    "}",
    "=",
    ",",
    '"',
    "'",
    "#",
    "\n",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "1e309",
    "-0.0",
    "0",
    "1" * 401,
    "true",
    "false",
    "[table]",
    "[[zones]]",
    "[[blocks]]",
    "[[cameras]]",
    "[perception]",
    "name",
    "x",
    "y",
    "size",
    "height",
    "0.55",
    "0.95",
    "0.75",
    "yaw",
    "pos",
    "target",
    "fovy",
    "width",
    "wrist",
    "colour",
    '"red"',
    '"blue"',
    '"pink"',
    "zone",
    "on",
    '"A"',
    '"D"',
    "offset",
    "[1, 2]",
    "[nan, 0]",
    "center",
    "half_size",
    '"""',
    "\x00",
]


def _words(text: str) -> list[str]:
    return _TOML_WORDS if "[[zones]]" in text else _PDDL_WORDS


def _span(text: str, rng: random.Random) -> tuple[int, int]:
    if not text:
        return 0, 0
    start = rng.randrange(len(text))
    return start, min(len(text), start + rng.randint(1, 40))


def _delete(text: str, rng: random.Random) -> str:
    a, b = _span(text, rng)
    return text[:a] + text[b:]


def _duplicate(text: str, rng: random.Random) -> str:
    a, b = _span(text, rng)
    return text[:b] + text[a:b] + text[b:]


def _insert(text: str, rng: random.Random) -> str:
    at = rng.randint(0, len(text))
    return text[:at] + " " + rng.choice(_words(text)) + " " + text[at:]


def _replace_word(text: str, rng: random.Random) -> str:
    words = text.split(" ")
    if words:
        words[rng.randrange(len(words))] = rng.choice(_words(text))
    return " ".join(words)


def _swap_lines(text: str, rng: random.Random) -> str:
    lines = text.split("\n")
    if len(lines) > 1:
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def _case(text: str, rng: random.Random) -> str:
    a, b = _span(text, rng)
    part = text[a:b].upper() if rng.random() < 0.5 else text[a:b].lower()
    return text[:a] + part + text[b:]


def _truncate(text: str, rng: random.Random) -> str:
    return text[: rng.randint(0, len(text))]


def _nest(text: str, rng: random.Random) -> str:
    """Deep nesting at a random place: `(and (and ...` for PDDL, `[[[...` for TOML."""
    depth = rng.choice([50, 500, 1200, 3000])
    at = rng.randint(0, len(text))
    if "[[zones]]" in text:
        return text[:at] + "[" * depth + "1" + "]" * depth + text[at:]
    opener = rng.choice(["(and ", "(", "(not ", "((success"])
    return text[:at] + opener * depth + "(at b0 z1)" + ")" * depth + text[at:]


def _number(text: str, rng: random.Random) -> str:
    """A number replaced by an extreme one."""
    import re

    numbers = list(re.finditer(r"-?\d+(\.\d+)?", text))
    if not numbers:
        return _insert(text, rng)
    m = rng.choice(numbers)
    value = rng.choice(["nan", "inf", "-inf", "1e309", "1" * 401, "-0.0", "0", "1e-400", "0.55"])
    return text[: m.start()] + value + text[m.end() :]


def _grow(text: str, rng: random.Random) -> str:
    """A line repeated many times (size)."""
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    return "\n".join(lines[:i] + [lines[i]] * rng.choice([10, 1000, 20000]) + lines[i:])


def _bytes(text: str, rng: random.Random) -> str:
    """A character that makes the file invalid UTF-8 once written (surrogate escape)."""
    at = rng.randint(0, len(text))
    return text[:at] + rng.choice(["\udcff", "\udcfe", "\udc80"]) + text[at:]


MUTATORS: dict[str, Callable[[str, random.Random], str]] = {
    "delete": _delete,
    "duplicate": _duplicate,
    "insert": _insert,
    "replace": _replace_word,
    "swap-lines": _swap_lines,
    "case": _case,
    "truncate": _truncate,
    "nest": _nest,
    "number": _number,
    "grow": _grow,
    "bytes": _bytes,
}


@dataclass(frozen=True)
class Case:
    kind: str
    seed: int  # which seed file
    mutations: tuple[tuple[str, int], ...]

    def text(self) -> str:
        base = seeds(self.kind)
        text = base[self.seed % len(base)]
        for name, value in self.mutations:
            text = MUTATORS[name](text, random.Random(value))
        return text


def random_case(kind: str, rng: random.Random) -> Case:
    count = rng.choice([1, 1, 1, 2, 3, 5])
    return Case(
        kind,
        rng.randrange(8),
        tuple((rng.choice(list(MUTATORS)), rng.randrange(2**32)) for _ in range(count)),
    )


# --- running ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    code: int | None  # None: an exception escaped or it hung
    stderr: str
    escaped: str = ""  # the exception's type and message, when one escaped
    hung: bool = False
    seconds: float = 0.0

    @property
    def traceback(self) -> bool:
        return bool(self.escaped)

    @property
    def one_line(self) -> bool:
        return self.stderr.count("\n") == 1 and self.stderr.endswith("\n")


class _Hang(BaseException):
    pass


@contextlib.contextmanager
def _cpu_limit(seconds: float) -> Iterator[None]:
    """Raise `_Hang` after `seconds` of CPU (ITIMER_PROF: the CLI's own timeout alarm uses
    ITIMER_REAL, so the two do not interfere)."""

    def expire(signum: int, frame: object) -> None:
        raise _Hang

    previous = signal.signal(signal.SIGPROF, expire)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)


class _Shared:
    """A planner that survives `close()`: one warm session serves every case."""

    def __init__(self, planner: Planner) -> None:
        self._planner = planner

    def __getattr__(self, name: str) -> object:
        return getattr(self._planner, name)

    def close(self) -> None:
        pass


def command(case: Case, directory: Path) -> list[str]:
    """Write the case's files (a mutated one among valid ones) and the command that reads them."""
    directory.mkdir(parents=True, exist_ok=True)
    text = case.text()

    def write(name: str, content: str) -> Path:
        path = directory / name
        path.write_text(content, encoding="utf-8", errors="surrogateescape")
        return path

    if case.kind == "domain":
        return ["plan", str(write("domain.pddl", text)), str(write("problem.pddl", PROBLEM)),
                "--timeout", "10"]  # fmt: skip
    if case.kind == "problem":
        domain = IPC_BLOCKS_DOMAIN if "BLOCKS" in text else DOMAIN
        return ["plan", str(write("domain.pddl", domain)), str(write("problem.pddl", text)),
                "--timeout", "10"]  # fmt: skip
    if case.kind == "trajectory":
        write("skeleton.pddl", SKELETON)
        if text.lstrip().lower().startswith("(:trajectory"):
            write("1_cell_prob.pddl", TRAJECTORY_PROBLEM)
            trajectory = write("1_cell_traj", text)
        else:
            write("p1.pddl", TRAJECTORY_PROBLEM)
            trajectory = write("p1.trajectory", text)
        out = write("learned.pddl", "previous result\n")
        return ["learn", str(directory / "skeleton.pddl"), str(trajectory), "-o", str(out)]
    if case.kind == "scene":
        return ["cell", "--scene", str(write("scene.toml", text))]
    raise ValueError(case.kind)


def run_case(
    case: Case, directory: Path, planner: Planner, build_cell: bool = False
) -> tuple[Outcome, list[str]]:
    """Run the case's command in-process. Scenes: unless `build_cell`, a scene that loads is
    not built in the simulator (that takes a second); its loading is what is fuzzed."""
    import time

    args = command(case, directory)
    err = io.StringIO()
    started = time.process_time()
    patches: list[contextlib.AbstractContextManager[object]] = [
        mock.patch("demoplan.planning.make_planner", lambda name="": _Shared(planner))
    ]
    if case.kind == "scene" and not build_cell:
        patches.append(mock.patch("demoplan.cli.cell.cmd_cell", _load_only))
    try:
        with contextlib.ExitStack() as stack:
            for p in patches:
                stack.enter_context(p)
            stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
            stack.enter_context(contextlib.redirect_stderr(err))
            with _cpu_limit(HANG_SECONDS):
                try:
                    code = main(args)
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 2
    except _Hang:
        return Outcome(None, err.getvalue(), hung=True, seconds=HANG_SECONDS), args
    except Exception as exc:  # what a user would see as a traceback
        escaped = f"{type(exc).__name__}: {str(exc)[:200]}"
        return Outcome(None, err.getvalue(), escaped), args
    return Outcome(code, err.getvalue(), seconds=time.process_time() - started), args


def _load_only(args: object) -> int:
    from demoplan.scene import load_scene

    load_scene(getattr(args, "scene", None))
    return 0


def outcome_ok(outcome: Outcome) -> str:
    """'' when the outcome is acceptable, else what is wrong with it."""
    if outcome.hung:
        return "hang"
    if outcome.traceback:
        return f"traceback: {outcome.escaped}"
    if outcome.code not in (0, 1, 2, 130):
        return f"exit {outcome.code}"
    if outcome.code == 2 and not outcome.one_line:
        return f"exit 2 without one line on stderr: {outcome.stderr[:300]!r}"
    return ""


def kinds(names: Sequence[str] | None = None) -> tuple[str, ...]:
    return tuple(names) if names else FORMATS
