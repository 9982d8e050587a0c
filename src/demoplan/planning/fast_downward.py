"""Fast Downward, as shipped by `up-fast-downward`.

Three ways to run it, same answers:

* `session` (default): the translator runs in a long-lived helper process that imported it once;
  the search binary runs per call. Each call is bounded by its timeout.
* `inprocess`: the translator runs in this process (fastest for tiny tasks; only the search is
  bounded by the timeout).
* `driver`: the shipped `fast-downward.py` driver as a subprocess, exactly as on the command line.

The session passes `--keep-unreachable-facts` to the translator: the search prunes those facts
anyway, and the translator's reachability pass is a fifth of its time on large tasks.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import signal
import subprocess
import sys
import tempfile
import time
from functools import cache
from pathlib import Path
from typing import Any

from demoplan.errors import PlannerTimeout, PlanningError
from demoplan.planning.base import Outcome, RawPlan, Step
from demoplan.planning.worker import Worker

SATISFICING_ALIAS = "lama-first"
OPTIMAL_ALIAS = "seq-opt-lmcut"
TRANSLATE_OPTIONS = ("--keep-unreachable-facts",)
MODES = ("session", "inprocess", "driver")

# https://www.fast-downward.org/ExitCodes
_SOLVED = {0}
_UNSOLVABLE = {10, 11, 12}
_TIMEOUT = {21, 23}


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
    try:
        with contextlib.redirect_stdout(log):
            main()
    except pddl_parser.ParseError as exc:
        raise PlanningError(f"Fast Downward could not parse the task: {exc}") from None
    except SystemExit as exc:
        if exc.code not in (0, None):
            raise PlanningError(
                f"Fast Downward's translator stopped with code {exc.code}"
            ) from None
    return log.getvalue()


def read_plan_file(path: Path) -> tuple[Step, ...]:
    steps = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith("(") and line.endswith(")"):
            words = line[1:-1].split()
            steps.append((words[0], tuple(words[1:])))
    return tuple(steps)


class FastDownward:
    """Fast Downward behind the `Planner` interface."""

    def __init__(self, mode: str = "session") -> None:
        if mode not in MODES:
            raise PlanningError(f"unknown Fast Downward mode '{mode}'; known: {', '.join(MODES)}")
        self.mode = mode
        self.name = "fast-downward" if mode == "session" else f"fast-downward-{mode}"
        self._worker = (
            Worker("demoplan.planning.fast_downward:translate", "Fast Downward translator")
            if mode == "session"
            else None
        )

    def warm_up(self) -> None:
        """Start the translator process now rather than on the first call."""
        if self._worker is not None:
            self._worker.start()

    def solve(
        self, domain_pddl: str, problem_pddl: str, *, optimal: bool, timeout: float | None
    ) -> RawPlan:
        with tempfile.TemporaryDirectory(prefix="demoplan-fd-") as tmp:
            work = Path(tmp)
            (work / "domain.pddl").write_text(domain_pddl)
            (work / "problem.pddl").write_text(problem_pddl)
            if self.mode == "driver":
                return self._driver(work, optimal, timeout)
            return self._translate_and_search(work, optimal, timeout)

    def _translate_and_search(self, work: Path, optimal: bool, timeout: float | None) -> RawPlan:
        start = time.perf_counter()
        request = (
            str(work / "domain.pddl"),
            str(work / "problem.pddl"),
            str(work / "output.sas"),
            TRANSLATE_OPTIONS,
        )
        log = self._worker.call(request, timeout) if self._worker else translate(request)
        remaining = None if timeout is None else max(0.01, timeout - (time.perf_counter() - start))
        search = alias_search_options(OPTIMAL_ALIAS if optimal else SATISFICING_ALIAS)
        plan_file = work / "plan"
        with open(work / "output.sas") as sas:
            code, output = _run(
                [str(search_binary()), *search, "--internal-plan-file", str(plan_file)],
                sas,
                remaining,
                work,
            )
        return _raw(code, plan_file, log + output)

    def _driver(self, work: Path, optimal: bool, timeout: float | None) -> RawPlan:
        plan_file = work / "plan"
        command = [
            sys.executable,
            str(downward_dir() / "fast-downward.py"),
            "--plan-file",
            str(plan_file),
            "--alias",
            OPTIMAL_ALIAS if optimal else SATISFICING_ALIAS,
            str(work / "domain.pddl"),
            str(work / "problem.pddl"),
        ]
        code, output = _run(command, None, timeout, work)
        return _raw(code, plan_file, output)

    def close(self) -> None:
        if self._worker is not None:
            self._worker.close()


def _run(command: list[str], stdin: Any, timeout: float | None, cwd: Path) -> tuple[int, str]:
    """Run a command in its own process group, so a timeout also ends what it started."""
    try:
        process = subprocess.Popen(
            command,
            stdin=stdin,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=cwd,
            start_new_session=True,
        )
    except OSError as exc:
        raise PlanningError(f"cannot run Fast Downward ({command[0]}): {exc}") from None
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        raise PlannerTimeout(f"Fast Downward did not finish within {timeout:g} s") from None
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
