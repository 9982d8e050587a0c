"""Writing files so that a reader never sees half of one and a failure leaves the old one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from demoplan.errors import InputError


def write_atomically(path: str | Path, data: str | bytes) -> Path:
    """Write next to the target, flush it to disk and rename it over the target, then flush
    the folder: a crash at any moment leaves the old file or the new one, never a part.
    Unwritable places are an `InputError`."""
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
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        _sync_folder(path.parent)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _sync_folder(folder: Path) -> None:
    # The rename is durable only once the folder's entry is on disk too.
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def check_writable(path: str | Path, what: str) -> Path:
    """Refuse an output file that cannot be written, before any long work starts: the folder
    is made if needed and a file is tried in it, so the answer is the file system's own."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, f"is a folder; give a file name for the {what}")
    check_folder(path.parent, what)
    return path


def check_folder(folder: Path, what: str) -> Path:
    """Make sure `folder` exists (or can be made) and files can be created in it."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(folder, None, f"cannot write the {what} here: {existing} is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(
            folder, None, f"cannot write the {what} here: {exc.strerror or exc}"
        ) from None
    return folder
