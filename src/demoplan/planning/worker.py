"""A long-lived helper process: imports are paid once, and a call that overruns its time is
ended by killing the process (the only bound that works for engines that ignore timeouts).

The helper is `python -m demoplan.planning.worker module:function`, talking length-prefixed
pickles over its stdin/stdout. Unlike multiprocessing's spawn it never re-imports the caller's
main module, so it works from scripts without a `__main__` guard.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import select
import struct
import subprocess
import sys
import traceback
from collections.abc import Callable
from typing import IO, Any

from demoplan.errors import PlannerTimeout, PlanningError

_HEADER = struct.Struct("!Q")
#: Seconds a helper may take to start and import what it runs.
_START_TIMEOUT = 120.0


def _send(stream: IO[bytes], message: Any) -> None:
    data = pickle.dumps(message)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _receive(stream: IO[bytes]) -> Any:
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        raise EOFError
    (size,) = _HEADER.unpack(header)
    return pickle.loads(stream.read(size))


def _target(spec: str) -> Callable[[Any], Any]:
    module, _, name = spec.partition(":")
    function: Callable[[Any], Any] = getattr(importlib.import_module(module), name)
    return function


class Worker:
    """Runs `target(request)` in a helper process, one request at a time.

    `target` is named as "package.module:function" so the helper can import it."""

    def __init__(self, target: str, name: str) -> None:
        self._target = target
        self._name = name
        self._process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        if self._process is not None and self._process.poll() is None:
            return
        self._process = subprocess.Popen(
            [sys.executable, "-m", "demoplan.planning.worker", self._target],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        # Wait until the helper has imported its target, so a call's timeout measures the call.
        assert self._process.stdout is not None
        ready, _, _ = select.select([self._process.stdout], [], [], _START_TIMEOUT)
        try:
            if not ready or _receive(self._process.stdout) != ("ready",):
                raise EOFError
        except (EOFError, pickle.UnpicklingError):
            self.close(kill=True)
            raise PlanningError(
                f"{self._name} did not start; check the installation with: "
                f"{sys.executable} -m demoplan.planning.worker {self._target}"
            ) from None

    def call(self, request: Any, timeout: float | None) -> Any:
        self.start()
        process = self._process
        assert process is not None and process.stdin and process.stdout
        try:
            _send(process.stdin, request)
            ready, _, _ = select.select([process.stdout], [], [], timeout)
            if not ready:
                self.close(kill=True)
                raise PlannerTimeout(f"{self._name} did not finish within {timeout:g} s")
            reply = _receive(process.stdout)
        except (EOFError, BrokenPipeError, pickle.UnpicklingError):
            self.close(kill=True)
            raise PlanningError(f"{self._name} stopped unexpectedly") from None
        except BaseException:
            # Interrupted between request and reply: the helper's next answer would be this
            # request's, so it cannot be trusted with another.
            self.close(kill=True)
            raise
        if reply[0] == "error":
            raise PlanningError(f"{self._name} failed: {reply[1]}")
        return reply[1]

    def close(self, kill: bool = False) -> None:
        process, self._process = self._process, None
        if process is None:
            return
        if kill:
            process.kill()
        with contextlib.suppress(OSError):
            if process.stdin:
                process.stdin.close()
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        if process.stdout:
            process.stdout.close()


def serve(spec: str) -> None:
    # The protocol owns the real stdout; anything the target prints goes to stderr instead.
    protocol = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    requests = sys.stdin.buffer
    target = _target(spec)
    _send(protocol, ("ready",))
    while True:
        try:
            request = _receive(requests)
        except EOFError:
            return
        try:
            _send(protocol, ("ok", target(request)))
        except Exception as exc:  # reported to the caller; the helper lives on
            _send(protocol, ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc()))


if __name__ == "__main__":
    serve(sys.argv[1])
