"""Child processes that end with demoplan and keep to their time limit on their own.

* `start` runs a command in a session of its own, so a terminal's Ctrl-C reaches only demoplan,
  which then ends its children itself; with a parent-death signal (Linux `PR_SET_PDEATHSIG`), so
  a child is signalled when demoplan ends, even by SIGKILL; and optionally with a CPU-time limit
  (`RLIMIT_CPU`), so a search stops at its timeout even when nobody is left to stop it.
* `end` stops a process and everything it started, including descendants that left its process
  group (unified-planning starts each planner in a session of its own), then kills and reaps it.
* `protect` is for a Python child that starts processes of its own: when its parent dies (the
  parent-death signal is then SIGTERM) it ends its descendants before itself.

Run as a script, `python processes.py SCRIPT ARG...` runs the Python script SCRIPT protected that
way: the Fast Downward driver, whose translator and search would otherwise outlive it. This module
imports only the standard library, so that start costs no more than the driver's own.

The child's setup runs as `preexec_fn`, between fork and exec: two system calls and a check,
nothing that takes a lock another thread could hold. The parent-death signal is sent when the
*thread* that started the child ends. Children started for one call end with the call's thread
anyway; a planner's helper started from a thread that ends before the planner does is ended
with it, and the planner's next call starts another.
"""

from __future__ import annotations

import contextlib
import math
import os
import resource
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from functools import cache
from typing import Any

_PR_SET_PDEATHSIG = 1


@cache
def _prctl() -> Callable[..., int] | None:
    """libc's prctl, looked up in the parent: the child must not load libraries between fork
    and exec."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        function = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    function.restype = ctypes.c_int
    prctl: Callable[..., int] = function
    return prctl


def _cpu_limit(seconds: float) -> tuple[int, int]:
    """Soft and hard RLIMIT_CPU for `seconds`: SIGXCPU at the soft limit (Fast Downward then exits
    with its out-of-time code), SIGKILL one second later, within any limit already imposed."""
    soft, hard = max(1, math.ceil(seconds)), max(1, math.ceil(seconds)) + 1
    _, existing = resource.getrlimit(resource.RLIMIT_CPU)
    if existing != resource.RLIM_INFINITY:
        soft, hard = min(soft, existing), min(hard, existing)
    return soft, hard


def _child_setup(death_signal: int, cpu_seconds: float | None) -> Callable[[], None]:
    parent = os.getpid()
    prctl = _prctl()
    limit = _cpu_limit(cpu_seconds) if cpu_seconds is not None else None

    def setup() -> None:
        # Runs in the child between fork and exec: no imports, no allocation-heavy work.
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, death_signal, 0, 0)
        if os.getppid() != parent:  # the parent died before the signal was armed
            os.kill(os.getpid(), signal.SIGKILL)
        if limit is not None:
            resource.setrlimit(resource.RLIMIT_CPU, limit)

    return setup


def start(
    command: Sequence[str],
    *,
    cpu_seconds: float | None = None,
    on_parent_death: signal.Signals = signal.SIGKILL,
    **options: Any,
) -> subprocess.Popen[Any]:
    """`subprocess.Popen(command, **options)` in a new session, signalled with `on_parent_death`
    when this process ends, and limited to `cpu_seconds` of CPU time if given.

    Use `on_parent_death=signal.SIGTERM` for a Python child that calls `protect()`."""
    return subprocess.Popen(
        command,
        start_new_session=True,
        preexec_fn=_child_setup(on_parent_death, cpu_seconds),
        **options,
    )


def _children() -> dict[int, list[int]]:
    """Every process's children, from /proc (empty where there is no /proc)."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return children
    for name in entries:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as stat:
                # "pid (command) state ppid ...": the command may hold spaces and parentheses.
                ppid = int(stat.read().rsplit(b")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(name))
    return children


def descendants(pid: int) -> set[int]:
    """The processes started by `pid`, by those, and so on (found through /proc)."""
    children = _children()
    found: set[int] = set()
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _signal(pid: int, number: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.kill(pid, number)


def _end_tree(root: int, *, include_root: bool) -> None:
    # Stop first, then kill: a stopped process cannot start another one behind our back, and its
    # children still point to it, so the next scan finds them.
    stopped: set[int] = set()
    while True:
        tree = descendants(root) | ({root} if include_root else set())
        new = tree - stopped
        if not new:
            break
        for pid in new:
            _signal(pid, signal.SIGSTOP)
        stopped |= new
    for pid in stopped:
        _signal(pid, signal.SIGKILL)


def end(process: subprocess.Popen[Any]) -> None:
    """Kill the process, its process group and all its descendants; reap the process."""
    if process.returncode is None:
        # Until it is reaped, its pid (and so its group's id) cannot go to another process.
        _end_tree(process.pid, include_root=True)
        # Members of its group whose parent has already gone (it leads its own session).
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def end_descendants() -> None:
    """End everything this process started (and what that started)."""
    _end_tree(os.getpid(), include_root=False)


def end_descendants_and_exit(code: int) -> None:
    """End everything this process started, then this process (for signal handlers: it does
    not return, and runs no cleanup that could block)."""
    end_descendants()
    os._exit(code)


def protect() -> None:
    """In a child started with `on_parent_death=signal.SIGTERM`: when the parent dies (or anyone
    sends SIGTERM), end the descendants too."""
    signal.signal(signal.SIGTERM, lambda number, frame: end_descendants_and_exit(128 + number))


def _run_script(argv: Sequence[str]) -> None:
    import runpy

    protect()
    script = argv[0]
    sys.argv = list(argv)
    sys.path[0] = os.path.dirname(os.path.abspath(script))
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    _run_script(sys.argv[1:])
