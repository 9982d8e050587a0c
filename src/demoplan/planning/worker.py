"""A long-lived helper process: imports are paid once, and a call that overruns its time is
ended by killing the process (the only bound that works for engines that ignore timeouts).

The helper is `python -m demoplan.planning.worker module:function`, talking length-prefixed
pickles over its stdin/stdout. Unlike multiprocessing's spawn it never re-imports the caller's
main module, so it works from scripts without a `__main__` guard.

The helper cannot outlive its caller (see `processes`): it ends, with anything it started, when
the caller's process ends however it ends, when the `Worker` is closed or collected, and when a
call runs past its bound even if the caller is no longer there to stop it.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import weakref
from collections.abc import Callable
from typing import IO, Any, Self

from demoplan.errors import PlannerTimeout, PlanningError
from demoplan.planning import processes

_HEADER = struct.Struct("!Q")
#: Seconds a helper may take to start and import what it runs.
_START_TIMEOUT = 120.0
#: Seconds a closed helper gets to finish on its own before it is killed.
_CLOSE_TIMEOUT = 5.0
_WORKDIR_PREFIX = "demoplan-helper-"
#: How long (s) a helper ending on a signal waits for its killed children to be gone.
_CHILDREN_END_WITHIN = 1.0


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


def _helper_bound(timeout: float | None) -> float | None:
    """How long the helper lets a call run before it ends itself: beyond the caller's own
    bound, which normally ends it first."""
    return None if timeout is None else timeout + max(1.0, 0.1 * timeout)


def _environment() -> dict[str, str]:
    """This process's environment, with PYTHONPATH made absolute: the helper runs elsewhere."""
    env = dict(os.environ)
    if env.get("PYTHONPATH"):
        paths = env["PYTHONPATH"].split(os.pathsep)
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p or os.curdir) for p in paths)
    return env


def _reap(process: subprocess.Popen[bytes], kill: bool, workdir: str) -> None:
    """End a helper: let it finish on end of input, or kill it and what it started; remove
    its working directory."""
    if not kill:
        with contextlib.suppress(OSError):
            if process.stdin:
                process.stdin.close()
        try:
            process.wait(timeout=_CLOSE_TIMEOUT)
        except subprocess.TimeoutExpired:
            kill = True
    if kill:
        processes.end(process)
    for stream in (process.stdin, process.stdout):
        with contextlib.suppress(OSError):
            if stream:
                stream.close()
    _remove(workdir)


def _remove(workdir: str | None) -> None:
    # Only a directory made for a helper: never what someone passed by hand.
    if workdir and os.path.basename(workdir).startswith(_WORKDIR_PREFIX):
        shutil.rmtree(workdir, ignore_errors=True)


def _reap_children(seconds: float) -> None:
    """Wait (at most `seconds`) until every child of this process has ended, and reap them."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return  # none left
        if pid == 0:
            time.sleep(0.005)


class Worker:
    """Runs `target(request)` in a helper process, one request at a time.

    `target` is named as "package.module:function" so the helper can import it. The helper
    starts on the first call (or `start`) and is ended by `close`, by leaving a `with` block, or
    when the Worker is collected or the interpreter exits."""

    def __init__(self, target: str, name: str) -> None:
        self._target = target
        self._name = name
        self._process: subprocess.Popen[bytes] | None = None
        self._reaper: weakref.finalize[..., Worker] | None = None
        self._workdir = ""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def start(self) -> None:
        if self.running:
            return
        if self._process is not None:  # it died (or its starting thread ended): reap it
            self.close(kill=True)
        # The helper makes a working directory of its own once it can remove it whatever ends
        # it (what an engine leaves there when it is killed, the Fast Downward driver's
        # output.sas, goes with it, not into the caller's): it starts in the temporary folder.
        try:
            process = processes.start(
                [sys.executable, "-m", "demoplan.planning.worker", self._target],
                on_parent_death=signal.SIGTERM,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                cwd=tempfile.gettempdir(),
                env=_environment(),
            )
        except (OSError, subprocess.SubprocessError) as exc:
            raise PlanningError(f"{self._name} could not be started: {exc}") from None
        self._process, self._workdir = process, ""
        self._reaper = weakref.finalize(self, _reap, process, False, "")
        # Wait until the helper has imported its target, so a call's timeout measures the call.
        assert process.stdout is not None
        try:
            ready, _, _ = select.select([process.stdout], [], [], _START_TIMEOUT)
            message = _receive(process.stdout) if ready else None
            if not isinstance(message, tuple) or len(message) != 2 or message[0] != "ready":
                raise EOFError
        except (EOFError, pickle.UnpicklingError):
            self._end_starting()
            raise PlanningError(
                f"{self._name} did not start; check the installation with: "
                f"{sys.executable} -m demoplan.planning.worker {self._target}"
            ) from None
        except BaseException:  # interrupted while it starts: its "ready" would be taken for a reply
            self._end_starting()
            raise
        self._workdir = str(message[1])
        self._reaper.detach()
        self._reaper = weakref.finalize(self, _reap, process, False, self._workdir)

    def _end_starting(self) -> None:
        """End a helper that has not said it is ready: first with SIGTERM, so it removes the
        folder it may have made (this process does not know it yet), then by force."""
        process = self._process
        if process is not None and process.poll() is None:
            with contextlib.suppress(OSError):
                process.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(timeout=_CLOSE_TIMEOUT)
        self.close(kill=True)

    def call(self, request: Any, timeout: float | None) -> Any:
        self.start()
        process = self._process
        assert process is not None and process.stdin and process.stdout
        begun = time.perf_counter()
        try:
            _send(process.stdin, (request, _helper_bound(timeout)))
            ready, _, _ = select.select([process.stdout], [], [], timeout)
            if not ready:
                self.close(kill=True)
                raise PlannerTimeout(f"{self._name} did not finish within {timeout:g} s")
            reply = _receive(process.stdout)
        except (EOFError, BrokenPipeError, pickle.UnpicklingError):
            self.close(kill=True)
            if timeout is not None and time.perf_counter() - begun >= timeout:
                # The helper kept its own bound before this process got round to it.
                raise PlannerTimeout(f"{self._name} did not finish within {timeout:g} s") from None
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
        reaper, self._reaper = self._reaper, None
        if reaper is not None:
            reaper.detach()
        if process is not None:
            _reap(process, kill, self._workdir)


def serve(spec: str) -> None:
    workdir: str | None = None

    def end(number: int, frame: object) -> None:
        # SIGTERM: the caller has died. SIGALRM: a call ran past its bound, and the caller has
        # not ended it (stopped, hung). Either way: what the target started, then this process.
        processes.end_descendants()
        # A killed search may still be writing into the working directory for a moment:
        # remove it once the children are gone.
        _reap_children(_CHILDREN_END_WITHIN)
        _remove(workdir)
        os._exit(128 + number)

    signal.signal(signal.SIGTERM, end)
    signal.signal(signal.SIGALRM, end)
    # Made only now, with the handlers in place, so whatever ends the helper removes it; the
    # signals wait while it is made and named.
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGALRM})
    workdir = tempfile.mkdtemp(prefix=_WORKDIR_PREFIX)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM, signal.SIGALRM})
    os.chdir(workdir)
    # The protocol owns the real stdout; anything the target prints goes to stderr instead.
    protocol = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    requests = sys.stdin.buffer
    target = _target(spec)
    _send(protocol, ("ready", workdir))
    while True:
        try:
            request, bound = _receive(requests)
        except EOFError:
            os.chdir(tempfile.gettempdir())
            _remove(workdir)
            return
        signal.setitimer(signal.ITIMER_REAL, bound or 0)
        try:
            reply: tuple[str, ...] = ("ok", target(request))
        except Exception as exc:  # reported to the caller; the helper lives on
            reply = ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc())
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        _send(protocol, reply)


if __name__ == "__main__":
    serve(sys.argv[1])
