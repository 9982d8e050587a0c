"""Writing files so that a reader never sees half of one and a failure leaves the old one."""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
import tempfile
from pathlib import Path

from demoplan.errors import InputError


def write_atomically(path: str | Path, data: str | bytes) -> Path:
    """Write next to the target, flush it to disk and rename it over the target, then flush
    the folder: a crash at any moment leaves the old file or the new one, never a part.
    Unwritable places are an `InputError`.

    A file that is replaced keeps its permissions; a new one gets the usual ones (0666 less
    the umask), as if written with `open(path, "w")`."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, "is a folder; give a file name to write")
    _check_folders(path)
    try:
        mode = stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise InputError(path, None, f"cannot write here: {exc.strerror or exc}") from None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp, fd = _create_beside(path)
    except OSError as exc:
        raise InputError(path, None, f"cannot write here: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data.encode() if isinstance(data, str) else data)
            if mode is not None:
                os.fchmod(handle.fileno(), mode)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        _sync_folder(path.parent)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(path, None, f"cannot write here: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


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
    _check_folders(folder / "x")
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


def _check_folders(path: Path) -> None:
    """Refuse a path whose folders include a file (`/etc/hostname/x.pddl`), naming it."""
    for parent in reversed(path.parents):
        if parent.exists() and not parent.is_dir():
            raise InputError(path, None, f"cannot write here: {parent} is a file, not a folder")


def _create_beside(path: Path) -> tuple[Path, int]:
    """A new, hidden file next to `path`, created with mode 0666 so the umask applies."""
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        with contextlib.suppress(FileExistsError):
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    raise FileExistsError(f"no free temporary name beside {path}")


def _sync_folder(folder: Path) -> None:
    # The rename is durable only once the folder's entry is on disk too.
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
