"""Planner processes end with demoplan however it ends, keep to their timeout on their own, and
are reaped when a planner is closed, collected or left open at exit; Ctrl-C while the command
starts is one line and exit code 130.

Each test marks the processes it starts with an environment variable, which every descendant
inherits, and finds survivors through /proc; the `tag` fixture fails a test that leaves one
(and kills it, by pid, so that the machine stays clean).
"""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from demoplan.planning import FastDownward, Outcome, plan, processes
from demoplan.planning.worker import _receive  # the helper protocol's own reader
from helpers import rearrangement

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="parent-death signals and /proc are Linux's"
)

TAG = "DEMOPLAN_TEST_PROCESS_TAG"
SRC = Path(__file__).resolve().parent.parent / "src"
#: How long a child may take to end once its parent is gone.
END_WITHIN = 2.0


def tagged(tag: str) -> dict[int, str]:
    """Live processes carrying the tag: pid → command name."""
    found = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            environ = Path(f"/proc/{name}/environ").read_bytes().split(b"\0")
            if f"{TAG}={tag}".encode() in environ:
                found[int(name)] = Path(f"/proc/{name}/comm").read_text().strip()
        except OSError:
            continue
    return found


def wait_until(condition: Callable[[], bool], seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


@pytest.fixture
def tag() -> Iterator[str]:
    value = uuid.uuid4().hex
    yield value
    left = tagged(value)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes left behind: {left}"


def environment(tag: str) -> dict[str, str]:
    path = os.pathsep.join(p for p in (str(SRC), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, TAG: tag, "PYTHONPATH": path}


def write_hard_task(folder: Path) -> tuple[Path, Path]:
    """The 15-puzzle with two tiles swapped: unsolvable (odd permutation), but neither the
    translator nor a greedy search can tell before exploring ~10^13 states. The search runs,
    and grows, until it is stopped."""
    size = 4
    cells = [f"c{r}{c}" for r in range(size) for c in range(size)]
    adjacent = [
        f"(adj c{r}{c} c{r + dr}{c + dc})"
        for r in range(size)
        for c in range(size)
        for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
        if 0 <= r + dr < size and 0 <= c + dc < size
    ]
    tiles = [f"t{i}" for i in range(1, size * size)]
    init = [f"(at {t} {c})" for t, c in zip(tiles, cells, strict=False)]
    goal = [f"(at {t} {c})" for t, c in zip(tiles, cells, strict=False)]
    goal[0], goal[1] = f"(at t1 {cells[1]})", f"(at t2 {cells[0]})"
    domain = folder / "domain.pddl"
    domain.write_text(
        textwrap.dedent(
            """\
            (define (domain puzzle)
              (:requirements :strips :typing)
              (:types block zone)
              (:predicates (at ?b - block ?z - zone) (empty ?z - zone) (adj ?a ?b - zone))
              (:action moveObject
                :parameters (?obj - block ?from - zone ?to - zone)
                :precondition (and (at ?obj ?from) (empty ?to) (adj ?from ?to))
                :effect (and (at ?obj ?to) (empty ?from)
                             (not (at ?obj ?from)) (not (empty ?to)))))
            """
        )
    )
    problem = folder / "problem.pddl"
    problem.write_text(
        f"(define (problem swapped) (:domain puzzle)\n"
        f"  (:objects {' '.join(tiles)} - block {' '.join(cells)} - zone)\n"
        f"  (:init {' '.join([*init, f'(empty {cells[-1]})', *adjacent])})\n"
        f"  (:goal (and {' '.join(goal)})))\n"
    )
    return domain, problem


@pytest.fixture(scope="module")
def hard_task(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return write_hard_task(tmp_path_factory.mktemp("hard"))


def start(command: list[str], tag: str, cwd: Path | None = None) -> subprocess.Popen[str]:
    # A session of its own, as a shell gives a foreground job: Ctrl-C goes to its whole group.
    return subprocess.Popen(
        command,
        cwd=cwd,
        env=environment(tag),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def demoplan_plan(task: tuple[Path, Path], tag: str, *options: str) -> subprocess.Popen[str]:
    return start([sys.executable, "-m", "demoplan.cli", "plan", *map(str, task), *options], tag)


def searching(tag: str) -> bool:
    return "downward" in tagged(tag).values()


def survivors(tag: str, parent: subprocess.Popen[str]) -> dict[int, str]:
    return {pid: name for pid, name in tagged(tag).items() if pid != parent.pid}


@pytest.mark.slow
@pytest.mark.parametrize(
    "planner", ["fast-downward", "fast-downward-inprocess", "fast-downward-driver"]
)
@pytest.mark.parametrize("how", ["ctrl-c", "kill -9"])
def test_ctrl_c_or_kill_during_a_search_leaves_no_process(
    planner: str, how: str, hard_task: tuple[Path, Path], tag: str
) -> None:
    command = demoplan_plan(hard_task, tag, "--planner", planner, "--timeout", "600")
    assert wait_until(lambda: searching(tag), 60), "the search never started"
    time.sleep(0.5)
    if how == "ctrl-c":
        os.killpg(command.pid, signal.SIGINT)  # what a terminal does
    else:
        command.kill()
    _, err = command.communicate(timeout=30)
    if how == "ctrl-c":
        assert (command.returncode, err) == (130, "demoplan: interrupted\n")
    else:
        assert command.returncode == -signal.SIGKILL
    assert wait_until(lambda: not tagged(tag), END_WITHIN), tagged(tag)


def test_sigint_to_demoplan_alone_ends_its_search(hard_task: tuple[Path, Path], tag: str) -> None:
    command = demoplan_plan(hard_task, tag, "--timeout", "600")
    assert wait_until(lambda: searching(tag), 60), "the search never started"
    command.send_signal(signal.SIGINT)  # `kill -INT`: the search, in its own session, gets none
    _, err = command.communicate(timeout=30)
    assert (command.returncode, err) == (130, "demoplan: interrupted\n")
    assert not tagged(tag)  # ended before demoplan exits


SCRIPT = """
import sys
from demoplan.planning import FastDownward, UPEngine
planner = {planner}
planner.warm_up()
domain, problem = (open(path).read() for path in sys.argv[1:3])
planner.solve(domain, problem, optimal=False, timeout=600)
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "planner",
    [
        "FastDownward('session')",
        # unified-planning's own Fast Downward runs its driver in a session of its own.
        "UPEngine('fast-downward')",
    ],
)
def test_a_helper_and_all_it_started_end_when_its_parent_is_killed(
    planner: str, hard_task: tuple[Path, Path], tag: str, tmp_path: Path
) -> None:
    helpers_before = helper_folders()
    script = SCRIPT.format(planner=planner)
    parent = start([sys.executable, "-c", script, *map(str, hard_task)], tag, cwd=tmp_path)
    assert wait_until(lambda: searching(tag), 60), "the search never started"
    assert len(survivors(tag, parent)) >= 2  # the helper and the search, at least
    parent.kill()
    parent.communicate(timeout=30)
    assert wait_until(lambda: not tagged(tag), END_WITHIN), tagged(tag)
    # Nothing left behind in the caller's folder (the driver's output.sas) or in the helper's.
    assert list(tmp_path.iterdir()) == []
    left = helper_folders() - helpers_before
    assert not left, {str(p): sorted(x.name for x in p.iterdir()) for p in left if p.exists()}


def helper_folders() -> set[Path]:
    return set(Path(tempfile.gettempdir()).glob("demoplan-helper-*"))


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["fast-downward", "fast-downward-driver"])
def test_children_keep_to_the_timeout_when_the_parent_cannot(
    planner: str, hard_task: tuple[Path, Path], tag: str
) -> None:
    command = demoplan_plan(hard_task, tag, "--planner", planner, "--timeout", "1")
    assert wait_until(lambda: searching(tag), 60), "the search never started"
    os.kill(command.pid, signal.SIGSTOP)  # demoplan can no longer stop anything
    try:
        # CPU-time limits: a loaded machine gives the search less than a CPU second a second.
        assert wait_until(lambda: not survivors(tag, command), 15), survivors(tag, command)
    finally:
        os.kill(command.pid, signal.SIGCONT)
    out, err = command.communicate(timeout=30)
    assert command.returncode == 1 and out == ""
    assert err.startswith(f"no plan within 1 s ({planner})"), err


def test_a_helper_keeps_to_its_bound_when_its_caller_cannot(tag: str) -> None:
    script = """
from demoplan.planning.worker import Worker
sleeper = Worker("time:sleep", "a sleeper")
sleeper.start()
print("started", flush=True)
sleeper.call(600, timeout=0.5)
"""
    parent = start([sys.executable, "-c", script], tag)
    assert parent.stdout is not None and parent.stdout.readline() == "started\n"
    time.sleep(0.2)  # the request is on its way
    os.kill(parent.pid, signal.SIGSTOP)
    try:
        # Its bound is the call's timeout plus a second.
        assert wait_until(lambda: not survivors(tag, parent), 5), survivors(tag, parent)
    finally:
        parent.kill()
        os.kill(parent.pid, signal.SIGCONT)
        parent.communicate(timeout=30)


@pytest.mark.parametrize("after", [i / 40 for i in range(1, 17)] + [1.5])
def test_a_caller_killed_while_its_helper_starts_leaves_no_folder(
    after: float, tmp_path: Path, tag: str
) -> None:
    """The caller dies (kill -9) at any moment of its helper's start: while the helper starts
    Python, installs its handlers, makes its folder or imports a slow target. (A folder made
    by the caller for a helper killed before its handlers were in place used to stay.)"""
    (tmp_path / "slow_target.py").write_text("import time\ntime.sleep(5)\ndef f(x): return x\n")
    script = f"""
import os
os.environ["PYTHONPATH"] = {str(tmp_path)!r}  # where the helper finds its target
from demoplan.planning.worker import Worker
Worker("slow_target:f", "a slow helper").start()
"""
    before = helper_folders()
    parent = start([sys.executable, "-c", script], tag, cwd=tmp_path)
    time.sleep(after)
    parent.kill()
    parent.communicate(timeout=30)
    assert wait_until(lambda: not tagged(tag), END_WITHIN), tagged(tag)
    assert helper_folders() <= before


def test_a_helper_start_interrupted_leaves_no_folder(tmp_path: Path, tag: str) -> None:
    """Ctrl-C while a helper imports its target: the helper has made its folder, which the
    caller does not know yet; the helper is asked to end, and removes it."""
    (tmp_path / "slow_target.py").write_text("import time\ntime.sleep(5)\ndef f(x): return x\n")
    script = f"""
import os, signal
os.environ["PYTHONPATH"] = {str(tmp_path)!r}
from demoplan.planning.worker import Worker
signal.signal(signal.SIGALRM, signal.default_int_handler)  # a Ctrl-C in one second
signal.setitimer(signal.ITIMER_REAL, 1.0)
try:
    Worker("slow_target:f", "a slow helper").start()
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""
    before = helper_folders()
    parent = start([sys.executable, "-c", script], tag, cwd=tmp_path)
    out, _ = parent.communicate(timeout=60)
    assert out == "interrupted\n"
    assert wait_until(lambda: not tagged(tag), END_WITHIN), tagged(tag)
    assert helper_folders() <= before


def test_a_helper_whose_caller_is_gone_removes_its_folder_itself() -> None:
    """A dead caller closes the helper's input; the helper may see that before the signal of
    the caller's death, and end on it: its folder must go then too (nobody else is left)."""
    helper = subprocess.Popen(
        [sys.executable, "-m", "demoplan.planning.worker", "time:sleep"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    assert helper.stdin is not None and helper.stdout is not None
    kind, folder = _receive(helper.stdout)
    assert kind == "ready" and Path(folder).is_dir()
    helper.stdin.close()  # as the caller's death does
    assert helper.wait(timeout=30) == 0
    assert not Path(folder).exists()


def not_started_yet(command: subprocess.Popen[str]) -> None:
    assert command.stderr is not None
    for line in command.stderr:
        # Printed when argparse, the first slow import of `demoplan.cli`, is done.
        if line.startswith("import time:") and line.split("|")[-1].strip() == "argparse":
            return
    raise AssertionError("demoplan.cli never imported argparse")


def test_ctrl_c_while_the_command_is_importing_is_one_line_and_130(
    hard_task: tuple[Path, Path], tag: str
) -> None:
    command = start(
        [
            sys.executable,
            "-X",
            "importtime",  # one line per import on stderr, as each one completes
            "-c",
            "import sys; from demoplan.cli import main; sys.exit(main())",  # the console script
            "plan",
            *map(str, hard_task),
            "--timeout",
            "600",
        ],
        tag,
    )
    not_started_yet(command)
    os.killpg(command.pid, signal.SIGINT)
    out, err = command.communicate(timeout=30)
    lines = [line for line in err.splitlines() if not line.startswith("import time:")]
    assert (command.returncode, lines, out) == (130, ["demoplan: interrupted"], "")


@pytest.mark.parametrize("delay", [0.1, 0.25, 0.5])
def test_ctrl_c_at_any_moment_of_a_cold_command_is_one_line_and_130(
    delay: float, hard_task: tuple[Path, Path], tag: str
) -> None:
    command = demoplan_plan(hard_task, tag, "--timeout", "600")
    time.sleep(delay)
    os.killpg(command.pid, signal.SIGINT)
    out, err = command.communicate(timeout=30)
    assert (command.returncode, err, out) == (130, "demoplan: interrupted\n", "")


def children() -> set[int]:
    return processes.descendants(os.getpid())


def open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


@pytest.mark.slow
def test_planners_never_closed_leave_no_process_nor_file() -> None:
    before, files = children(), open_files()
    for _ in range(20):
        planner = FastDownward()
        planner.warm_up()  # its helper process, two pipes
        assert plan(rearrangement(2), planner).solved
        assert len(children() - before) == 1
    del planner
    gc.collect()
    assert children() == before and open_files() == files


def test_planners_left_open_at_exit_leave_nothing(tag: str) -> None:
    script = """
from demoplan.planning import FastDownward
kept = [FastDownward() for _ in range(3)]
for planner in kept:
    planner.warm_up()
"""
    command = start([sys.executable, "-W", "error", "-c", script], tag)
    out, err = command.communicate(timeout=60)
    assert (command.returncode, out, err) == (0, "", "")
    assert not tagged(tag)


def test_a_planner_is_a_context_manager_that_ends_its_helper() -> None:
    before = children()
    with FastDownward() as planner:
        planner.warm_up()
        assert plan(rearrangement(2), planner).solved
        assert len(children() - before) == 1
    assert children() == before


def test_a_sessions_first_call_starts_no_process_but_the_search_its_second_a_helper() -> None:
    before = children()
    with FastDownward() as planner:
        assert plan(rearrangement(3), planner).solved  # translated in this process
        assert children() == before
        assert plan(rearrangement(3), planner).solved
        assert len(children() - before) == 1


def test_a_translation_in_this_process_keeps_to_the_timeout_and_leaves_no_alarm() -> None:
    with FastDownward() as planner:
        start = time.perf_counter()
        result = plan(rearrangement(30), planner, timeout=0.2)  # ~2 s of translation
        assert result.outcome is Outcome.TIMEOUT and "translator did not finish" in result.log
        assert time.perf_counter() - start < 1.0
    assert signal.getsignal(signal.SIGALRM) is signal.SIG_DFL
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_end_reaches_descendants_that_left_the_process_group(tag: str) -> None:
    script = """
import subprocess, sys, time
subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"], start_new_session=True)
time.sleep(600)
"""
    process = processes.start([sys.executable, "-c", script], env=environment(tag))
    assert wait_until(lambda: len(tagged(tag)) == 2, 30)
    processes.end(process)
    assert process.returncode == -signal.SIGKILL
    assert wait_until(lambda: not tagged(tag), END_WITHIN), tagged(tag)


def test_a_search_stops_at_its_cpu_limit_by_itself(
    hard_task: tuple[Path, Path], tmp_path: Path
) -> None:
    from demoplan.planning.fast_downward import (
        SATISFICING_ALIAS,
        TRANSLATE_OPTIONS,
        alias_search_options,
        search_binary,
        translate,
    )

    sas = tmp_path / "output.sas"
    translate((*map(str, hard_task), str(sas), TRANSLATE_OPTIONS))
    with open(sas) as task:
        search = processes.start(
            [str(search_binary()), *alias_search_options(SATISFICING_ALIAS)],
            cpu_seconds=1,
            stdin=task,
            stdout=subprocess.DEVNULL,
            cwd=tmp_path,
        )
    assert search.wait(timeout=15) == 23  # Fast Downward's "out of time"
