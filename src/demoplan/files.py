"""Writing files so that a reader never sees half of one and a failure leaves the old one."""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from pathlib import Path

from demoplan.errors import InputError


def write_atomically(path: str | Path, data: str | bytes) -> Path:
    """Write next to the target and rename over it; unwritable places are an `InputError`.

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
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(path, None, f"cannot write here: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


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
