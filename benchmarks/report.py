"""What every benchmark script writes alike: the machine's CPU, and its own section of
docs/benchmarks.md (between its markers, replaced whole, the file written atomically)."""

from __future__ import annotations

import platform
from pathlib import Path


def cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"CPU: {line.split(':', 1)[1].strip()}"
    except OSError:
        pass
    return f"CPU: {platform.processor() or 'unknown'}"


def write_section(path: Path, section: str, start: str, end: str) -> None:
    """`section` (from `start` to `end`, its markers included) in place of the one in `path`,
    or after what is there."""
    section = section.rstrip("\n")
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    if start in text and end in text and text.index(start) < text.index(end):
        before, rest = text.split(start, 1)
        after = rest.split(end, 1)[1]
        text = before + section + after
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(text)
    partial.replace(path)
