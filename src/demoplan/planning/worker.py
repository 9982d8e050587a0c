"""A long-lived helper process: imports are paid once, and a call that overruns its time is
ended by killing the process (the only bound that works for engines that ignore timeouts)."""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import traceback
from collections.abc import Callable
from typing import Any

from demoplan.errors import PlannerTimeout, PlanningError


def _serve(conn: multiprocessing.connection.Connection, target: Callable[[Any], Any]) -> None:
    while True:
        try:
            request = conn.recv()
        except EOFError:
            return
        try:
            conn.send(("ok", target(request)))
        except BaseException as exc:  # reported to the caller, the worker lives on
            conn.send(("error", f"{type(exc).__name__}: {exc}", traceback.format_exc()))


class Worker:
    """Runs `target(request)` in a separate process, one request at a time."""

    def __init__(self, target: Callable[[Any], Any], name: str) -> None:
        self._target = target
        self._name = name
        self._process: multiprocessing.process.BaseProcess | None = None
        self._conn: multiprocessing.connection.Connection | None = None

    def start(self) -> None:
        if self._process is not None and self._process.is_alive():
            return
        context = multiprocessing.get_context("spawn")
        parent, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(child, self._target), name=self._name, daemon=True
        )
        self._process.start()
        child.close()
        self._conn = parent

    def call(self, request: Any, timeout: float | None) -> Any:
        self.start()
        assert self._conn is not None
        self._conn.send(request)
        if not self._conn.poll(timeout):
            self.close(kill=True)
            raise PlannerTimeout(f"{self._name} did not finish within {timeout:g} s")
        try:
            reply = self._conn.recv()
        except EOFError:
            self.close(kill=True)
            raise PlanningError(f"{self._name} stopped unexpectedly") from None
        if reply[0] == "error":
            raise PlanningError(f"{self._name} failed: {reply[1]}")
        return reply[1]

    def close(self, kill: bool = False) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._process is not None:
            if kill:
                self._process.kill()
            self._process.join(timeout=5)
            if self._process.is_alive():
                self._process.kill()
                self._process.join()
            self._process = None
