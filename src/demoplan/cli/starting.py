"""Ctrl-C while the command is still starting: the one line and exit code 130 of an interrupted
command, not a traceback.

Importing this module, first thing in `demoplan.cli`, puts a SIGINT handler in place for the
imports that follow; `release`, last thing in that module, gives SIGINT back to Python, whose
KeyboardInterrupt `main` then catches. So importing `demoplan.cli` changes nothing that lasts,
and a SIGINT handler other than Python's own is left alone.

It uses `_signal`, the interpreter's built-in part of `signal`: `signal` itself imports `enum`,
which costs more than the rest of this module, and the point is to be in place early.
"""

from __future__ import annotations

import _signal  # type: ignore[import-not-found]  # no stubs: the same functions as `signal`
import os


def _interrupted(number: int, frame: object) -> None:
    os.write(2, b"demoplan: interrupted\n")
    os._exit(130)


_installed = False
if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    try:
        _signal.signal(_signal.SIGINT, _interrupted)
        _installed = True
    except ValueError:  # not the main thread: nothing to do
        pass


def release() -> None:
    global _installed
    if _installed and _signal.getsignal(_signal.SIGINT) is _interrupted:
        _signal.signal(_signal.SIGINT, _signal.default_int_handler)
    _installed = False
