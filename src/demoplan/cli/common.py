"""What the commands share: exit codes, argument types, the planner's lifetime, printing."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import IntEnum
from typing import NoReturn


class ExitCode(IntEnum):
    OK = 0
    #: No plan, nothing learned, or a goal or scenario not reached as expected.
    NO_RESULT = 1
    #: A file, argument or name the user gave is wrong (one line on stderr says which).
    BAD_INPUT = 2
    #: The robot or its camera could not do its part (a motion failed, something not seen).
    ROBOT = 3
    INTERRUPTED = 130
    #: Whoever read the output stopped reading (128 + SIGPIPE, as for other tools).
    OUTPUT_CLOSED = 141


POLICY_HELP = (
    "how the action is generalised from demonstrations: 'changed' (the paper's naive model: "
    "what the demonstration changed about the moved block; you refine it) or 'conservative' "
    "(safe: everything that held in every demonstration)"
)


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number of seconds") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(
            f"a timeout must be a positive number of seconds, not {text}"
        )
    return value


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, like every other bad-input error (argparse's default adds a usage block).
        self.exit(ExitCode.BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def err(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def say(message: str) -> None:
    print(message, flush=True)


def counted(n: int, thing: str) -> str:
    """ "1 demonstration", "2 demonstrations"."""
    return f"{n} {thing}" + ("" if n == 1 else "s")


def with_planner(name: str, run: Callable[..., int]) -> int:
    from demoplan.planning import make_planner

    planner = make_planner(name)
    try:
        return run(planner)
    finally:
        planner.close()


class OutOfTime(BaseException):
    """The command's --timeout passed (a BaseException, like Ctrl-C: nothing may swallow it)."""


def run_within_timeout(args: argparse.Namespace) -> int:
    """Run the command. With --timeout, the time covers the whole command: reading (and, for
    `learn`, learning) is stopped when it is up, the planner gets what is left (`remaining`),
    and what follows it runs in what the planner left (`rest_of_timeout`). `args.timed` says
    what was cut, for the message (default: reading the input)."""
    seconds = getattr(args, "timeout", None)
    if seconds is None or threading.current_thread() is not threading.main_thread():
        return int(args.run(args))

    def expire(signum: int, frame: object) -> None:
        raise OutOfTime

    args.started = time.monotonic()
    previous = signal.signal(signal.SIGALRM, expire)
    args.previous_alarm, args.expire = previous, expire
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return int(args.run(args))
    except OutOfTime:
        doing = getattr(args, "timed", "reading the input")
        err(f"no result within {seconds:g} s: {doing} took longer; try a larger --timeout")
        return ExitCode.NO_RESULT
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def remaining(args: argparse.Namespace) -> float:
    """The planner's share of --timeout: what reading left. The planner bounds its own call
    from here on (and reports a timeout as such), so the reading alarm is stopped."""
    started: float | None = getattr(args, "started", None)
    if started is None:
        return float(args.timeout)
    stop_timeout(args)
    return max(float(args.timeout) - (time.monotonic() - started), 0.001)


def stop_timeout(args: argparse.Namespace) -> None:
    """Stop the --timeout alarm, if set: what follows (the planner, which bounds its own call,
    or writing a result) is not cut. The alarm is handed back too: an in-process translation
    bounds itself with it."""
    if getattr(args, "started", None) is not None:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, args.previous_alarm)


@contextmanager
def rest_of_timeout(args: argparse.Namespace) -> Iterator[None]:
    """Run the block in what is left of --timeout after the planner; raise `OutOfTime` when
    that is up, at once if nothing is left (without --timeout's alarm: no limit)."""
    started: float | None = getattr(args, "started", None)
    if started is None:
        yield
        return
    left = float(args.timeout) - (time.monotonic() - started)
    if left < 0.001:
        raise OutOfTime
    signal.signal(signal.SIGALRM, args.expire)
    signal.setitimer(signal.ITIMER_REAL, left)
    try:
        yield
    finally:
        stop_timeout(args)
