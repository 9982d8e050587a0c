"""Fast Downward, as shipped by `up-fast-downward`.

Three ways to run it, same answers:

* `session` (default): the translator runs in a long-lived helper process that imported it once;
  the search binary runs per call. A session's first call translates in this process instead
  (on the main thread, where an alarm bounds it): a helper pays for itself only
  from the second call on, and a one-shot command would spend more on starting it than on the
  translation. The helper starts with the second call, or with `warm_up()`.
* `inprocess`: the translator runs in this process (fastest for tiny tasks; bounded by the
  timeout on the main thread, unbounded on other threads).
* `driver`: the shipped `fast-downward.py` driver as a subprocess, exactly as on the command line
  (plus `--overall-time-limit` when a timeout is given).

Every process started here ends when this process ends, however it ends, and keeps to the
timeout on its own: the search binary has a CPU-time limit, the driver its overall time limit,
the helper a bound per call (see `processes`). A timeout or an interrupt (Ctrl-C) ends the
processes of the call before it is reported.

The session passes `--keep-unreachable-facts` to the translator: the search prunes those facts
anyway, and the translator's reachability pass is a fifth of its time on large tasks.
"""

from __future__ import annotations

import contextlib
import gc
import importlib.util
import io
import math
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

from demoplan.errors import PlannerTimeout, PlanningError
from demoplan.planning import processes
from demoplan.planning.base import Outcome, RawPlan, Step

if TYPE_CHECKING:  # imported when a session first needs its helper: one-shot calls never do
    from demoplan.planning.worker import Worker

SATISFICING_ALIAS = "lama-first"
OPTIMAL_ALIAS = "seq-opt-lmcut"
TRANSLATE_OPTIONS = ("--keep-unreachable-facts",)
#: The translator makes millions of small objects and little cyclic garbage: collecting the young
#: generation every 100 000 allocations rather than every 700 saves about a sixth of its time.
_TRANSLATE_GC_THRESHOLD = 100_000
#: The translator keeps its options in module globals: one translation at a time per process.
_TRANSLATING_HERE = threading.Lock()
MODES = ("session", "inprocess", "driver")

# https://www.fast-downward.org/ExitCodes
_SOLVED = {0}
_UNSOLVABLE = {10, 11, 12}
#: Also a search or translator ended by its CPU-time limit before it could say so: by this
#: process's limit (a signal, -24) or the driver's (which passes the signal on as 256 - 24).
_TIMEOUT = {21, 23, -signal.SIGXCPU, 256 - signal.SIGXCPU}


@cache
def downward_dir() -> Path:
    # Located without importing up_fast_downward, which would import unified-planning (~1.5 s).
    spec = importlib.util.find_spec("up_fast_downward")
    locations = list(spec.submodule_search_locations or []) if spec else []
    path = Path(locations[0]) / "downward" if locations else Path("up_fast_downward-missing")
    if not (path / "fast-downward.py").exists():
        raise PlanningError(
            f"Fast Downward is not where up-fast-downward puts it ({path}); "
            "reinstall with: pip install --force-reinstall up-fast-downward==1.0.0"
        )
    return path


def search_binary() -> Path:
    return downward_dir() / "builds" / "release" / "bin" / "downward"


@cache
def alias_search_options(alias: str) -> tuple[str, ...]:
    """The search options behind a driver alias, read from the driver itself."""
    util = downward_dir() / "driver" / "aliases.py"
    spec = importlib.util.spec_from_file_location(
        "driver.aliases", util, submodule_search_locations=None
    )
    # aliases.py imports `.util` relative to its package: load the package first.
    package = importlib.util.spec_from_file_location(
        "driver", downward_dir() / "driver" / "__init__.py"
    )
    assert spec and spec.loader and package and package.loader
    if "driver" not in sys.modules:
        module = importlib.util.module_from_spec(package)
        sys.modules["driver"] = module
        package.loader.exec_module(module)
    aliases = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(aliases)
    return tuple(aliases.ALIASES[alias])


def translate(request: tuple[str, str, str, tuple[str, ...]]) -> str:
    """Run the translator on files, writing the SAS task; returns its log."""
    from fast_downward.translate import pddl_parser
    from fast_downward.translate.main import main
    from fast_downward.translate.options import set_options

    domain, problem, sas, options = request
    set_options([domain, problem, "--sas-file", sas, *options])
    log = io.StringIO()
    thresholds = gc.get_threshold()
    try:
        gc.set_threshold(max(thresholds[0], _TRANSLATE_GC_THRESHOLD), *thresholds[1:])
        with contextlib.redirect_stdout(log):
            main()
    except pddl_parser.ParseError as exc:
        raise PlanningError(f"Fast Downward could not parse the task: {exc}") from None
    except SystemExit as exc:
        if exc.code not in (0, None):
            raise PlanningError(
                f"Fast Downward's translator stopped with code {exc.code}"
            ) from None
    finally:
        gc.set_threshold(*thresholds)
    return log.getvalue()


class _Overrun(BaseException):
    """Raised by the alarm inside the translator; a BaseException, so nothing there catches it."""


def can_bound_here() -> bool:
    """Whether a call in this thread can be bounded by an alarm (SIGALRM, main thread only),
    without disturbing an alarm someone else has set."""
    return (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.SIG_IGN)
        and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    )


def within(seconds: float, function: Callable[[Any], Any], argument: Any) -> Any:
    """`function(argument)` in this thread, ended by `PlannerTimeout` after `seconds`.

    Only on the main thread (see `can_bound_here`); the function must be pure Python, as the
    alarm interrupts it between bytecodes."""
    armed = True

    def expired(number: int, frame: object) -> None:
        if armed:
            raise _Overrun

    previous = signal.signal(signal.SIGALRM, expired)
    try:
        try:
            signal.setitimer(signal.ITIMER_REAL, seconds)
            return function(argument)
        finally:
            armed = False
            signal.setitimer(signal.ITIMER_REAL, 0)
    except _Overrun:
        raise PlannerTimeout(
            f"Fast Downward's translator did not finish within {seconds:g} s"
        ) from None
    finally:
        signal.signal(signal.SIGALRM, previous)


def read_plan_file(path: Path) -> tuple[Step, ...]:
    steps = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith("(") and line.endswith(")"):
            words = line[1:-1].split()
            steps.append((words[0], tuple(words[1:])))
    return tuple(steps)


class FastDownward:
    """Fast Downward behind the `Planner` interface; a context manager that ends its helper."""

    def __init__(self, mode: str = "session") -> None:
        if mode not in MODES:
            raise PlanningError(f"unknown Fast Downward mode '{mode}'; known: {', '.join(MODES)}")
        self.mode = mode
        self.name = "fast-downward" if mode == "session" else f"fast-downward-{mode}"
        self._worker: Worker | None = None  # the session's helper, made when first needed
        self._calls = 0

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def warm_up(self) -> None:
        """Start the translator process now rather than on the second call."""
        if self.mode == "session":
            self._helper().start()

    def _helper(self) -> Worker:
        if self._worker is None:
            from demoplan.planning.worker import Worker

            self._worker = Worker(
                "demoplan.planning.fast_downward:translate", "Fast Downward translator"
            )
        return self._worker

    def solve(
        self, domain_pddl: str, problem_pddl: str, *, optimal: bool, timeout: float | None
    ) -> RawPlan:
        self._calls += 1
        with tempfile.TemporaryDirectory(prefix="demoplan-fd-") as tmp:
            work = Path(tmp)
            (work / "domain.pddl").write_text(domain_pddl)
            (work / "problem.pddl").write_text(problem_pddl)
            if self.mode == "driver":
                return self._driver(work, optimal, timeout)
            return self._translate_and_search(work, optimal, timeout)

    def _translate(
        self, request: tuple[str, str, str, tuple[str, ...]], timeout: float | None
    ) -> str:
        here = can_bound_here()
        running = self._worker is not None and self._worker.running
        if self.mode == "session" and (running or self._calls > 1 or not here):
            log: str = self._helper().call(request, timeout)
            return log
        with _TRANSLATING_HERE:
            if timeout is not None and here:
                log = within(timeout, translate, request)
                return log
            return translate(request)

    def _translate_and_search(self, work: Path, optimal: bool, timeout: float | None) -> RawPlan:
        start = time.perf_counter()
        request = (
            str(work / "domain.pddl"),
            str(work / "problem.pddl"),
            str(work / "output.sas"),
            TRANSLATE_OPTIONS,
        )
        log = self._translate(request, timeout)
        remaining = None if timeout is None else max(0.01, timeout - (time.perf_counter() - start))
        search = alias_search_options(OPTIMAL_ALIAS if optimal else SATISFICING_ALIAS)
        plan_file = work / "plan"
        with open(work / "output.sas") as sas:
            code, output = _run(
                [str(search_binary()), *search, "--internal-plan-file", str(plan_file)],
                sas,
                remaining,
                work,
                cpu_limited=True,
            )
        return _raw(code, plan_file, log + output)

    def _driver(self, work: Path, optimal: bool, timeout: float | None) -> RawPlan:
        plan_file = work / "plan"
        # Run through `processes` as a script: the driver's translator and search then end with
        # it when this process dies.
        command = [sys.executable, processes.__file__, str(downward_dir() / "fast-downward.py")]
        if timeout is not None:
            # One second more than the timeout, which this process keeps by the clock: the
            # driver gives each part the whole seconds left, and a part given 0 s dies at once.
            command += ["--overall-time-limit", f"{math.ceil(timeout) + 1}s"]
        command += [
            "--plan-file",
            str(plan_file),
            "--alias",
            OPTIMAL_ALIAS if optimal else SATISFICING_ALIAS,
            str(work / "domain.pddl"),
            str(work / "problem.pddl"),
        ]
        code, output = _run(command, None, timeout, work, cpu_limited=False)
        return _raw(code, plan_file, output)

    def close(self) -> None:
        if self._worker is not None:
            self._worker.close()


def _run(
    command: list[str], stdin: Any, timeout: float | None, cwd: Path, *, cpu_limited: bool
) -> tuple[int, str]:
    """Run a command that ends with this process; on a timeout or an interrupt, end it and all
    it started. A `cpu_limited` command also stops itself at the timeout (RLIMIT_CPU); other
    commands are Python scripts that end their own children when this process dies."""
    try:
        process = processes.start(
            command,
            cpu_seconds=timeout if cpu_limited else None,
            on_parent_death=signal.SIGKILL if cpu_limited else signal.SIGTERM,
            stdin=stdin,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=cwd,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        raise PlanningError(f"cannot run Fast Downward ({command[0]}): {exc}") from None
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        processes.end(process)
        raise PlannerTimeout(f"Fast Downward did not finish within {timeout:g} s") from None
    except BaseException:
        processes.end(process)
        raise
    return process.returncode, output


def _raw(code: int, plan_file: Path, log: str) -> RawPlan:
    if code in _SOLVED and plan_file.exists():
        return RawPlan(Outcome.SOLVED, read_plan_file(plan_file), log)
    if code in _UNSOLVABLE:
        return RawPlan(Outcome.UNSOLVABLE, (), log)
    if code in _TIMEOUT:
        return RawPlan(Outcome.TIMEOUT, (), log)
    tail = " ".join(log.strip().splitlines()[-3:])
    raise PlanningError(f"Fast Downward failed with exit code {code}: {tail}")
