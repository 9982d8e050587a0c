"""Writing files so that a reader never sees half of one and a failure leaves the old one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from demoplan.errors import InputError


def write_atomically(path: str | Path, data: str | bytes) -> Path:
    """Write next to the target and rename over it; unwritable places are an `InputError`."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, "is a folder; give a file name to write")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise InputError(path, None, f"cannot write here: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
