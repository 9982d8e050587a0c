"""Reading a scene from a TOML file, with errors that name the file, the line and the key.

Three layers, each refusing what it can tell is wrong, on its line:

1. a scan of the text (no parse) refuses arrays nested more than `MAX_NESTING` deep and
   numbers of more than `MAX_DIGITS` digits, which a scene never has and which would otherwise
   exhaust the TOML parser's recursion or integer limits;
2. the file's schema (pydantic, `extra="forbid"`, strict types, finite numbers): unknown keys,
   missing keys, wrong types, nan and inf, reported with their key path (`cameras[0].pos[2]`);
3. `scene.model.validate`: ranges, the arm's reach, overlaps, references between elements.

Lines come from a map of the file's keys and tables to the lines they are written on.
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError

from demoplan.errors import InputError
from demoplan.scene.model import Block, Camera, KeyPath, Scene, SceneError, Shape, Table, Zone

#: The largest scene file read (a scene is a few hundred bytes).
MAX_SCENE_BYTES = 1 << 20
MAX_NESTING = 8
MAX_DIGITS = 30

_DEFAULT_TABLE = Table()

Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Whole = Annotated[int, Strict()]
Text = Annotated[str, Strict()]
Flag = Annotated[bool, Strict()]
Pair = Annotated[list[Number], Field(min_length=2, max_length=2)]
Triple = Annotated[list[Number], Field(min_length=3, max_length=3)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class _Table(_Section):
    center: Pair = list(_DEFAULT_TABLE.center)
    half_size: Pair = list(_DEFAULT_TABLE.half_size)
    height: Number = _DEFAULT_TABLE.height


class _Zone(_Section):
    name: Text
    x: Number
    y: Number
    size: Number = 0.10


class _Block(_Section):
    colour: Text
    zone: Text | None = None
    on: Text | None = None
    size: Number = 0.045
    offset: Pair = [0.0, 0.0]
    yaw: Number = 0.0
    shape: Annotated[Shape, Strict(False)] = Shape.CUBE


class _Camera(_Section):
    name: Text
    pos: Triple = [0.0, 0.0, 0.0]
    target: Triple = [0.0, 0.0, 0.0]
    fovy: Number = 45.0
    width: Whole = 320
    height: Whole = 240
    wrist: Flag = False


class _Perception(_Section):
    camera: Text = "overhead"


class _SceneFile(_Section):
    table: _Table = _Table()
    zones: list[_Zone] = []
    blocks: list[_Block] = []
    cameras: list[_Camera] = []
    perception: _Perception = _Perception()


_SECTIONS: dict[str, type[_Section]] = {
    "table": _Table,
    "zones": _Zone,
    "blocks": _Block,
    "cameras": _Camera,
    "perception": _Perception,
}
_SINGULAR = {"zones": "zone", "blocks": "block", "cameras": "camera"}


def default_scene_path() -> Path:
    return Path(str(resources.files("demoplan.scene") / "data" / "paper.toml"))


def load_scene(path: str | Path | None = None) -> Scene:
    """The scene in a TOML file (the paper's cell when no path is given)."""
    path = Path(path) if path is not None else default_scene_path()
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_SCENE_BYTES + 1)
    except OSError as exc:
        raise InputError(path, None, f"cannot read the scene file: {exc.strerror or exc}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise InputError(
            path, None, f"is larger than {MAX_SCENE_BYTES >> 20} MiB: not a scene file"
        )
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(
            path,
            line,
            f"not a text file (byte 0x{data[exc.start]:02x}): a scene file is TOML in UTF-8",
        ) from None
    return parse_scene(text, path)


def parse_scene(text: str, path: str | Path = "<scene>") -> Scene:
    layout = _Layout(text, path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        found = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        line = int(found.group(1)) if found else None
        if line is None and "end of document" in str(exc):
            line = text.count("\n") + (not text.endswith("\n"))
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc))
        raise InputError(path, line, f"not valid TOML: {message}") from None
    try:
        parsed = _SceneFile.model_validate(data)
    except ValidationError as exc:
        where, message = _first_error(exc, layout)
        raise InputError(path, layout.line_of(where), message) from None
    try:
        return _scene(parsed)
    except SceneError as exc:
        raise InputError(path, layout.line_of(exc.where), str(exc)) from None


def _scene(parsed: _SceneFile) -> Scene:
    t = parsed.table
    return Scene(
        zones=tuple(Zone(z.name, z.x, z.y, z.size) for z in parsed.zones),
        blocks=tuple(
            Block(b.colour, b.zone, b.on, b.size, (b.offset[0], b.offset[1]), b.yaw, b.shape)
            for b in parsed.blocks
        ),
        table=Table((t.center[0], t.center[1]), (t.half_size[0], t.half_size[1]), t.height),
        cameras=tuple(
            Camera(
                c.name,
                (c.pos[0], c.pos[1], c.pos[2]),
                (c.target[0], c.target[1], c.target[2]),
                c.fovy,
                c.width,
                c.height,
                c.wrist,
            )
            for c in parsed.cameras
        ),
        perception_camera=parsed.perception.camera,
    )


# --- schema errors as sentences -----------------------------------------------------------------


def _first_error(exc: ValidationError, layout: _Layout) -> tuple[KeyPath, str]:
    """The error that comes first in the file, as (key path, message)."""
    errors = [(tuple(e["loc"]), e) for e in exc.errors()]
    where, error = min(errors, key=lambda item: layout.line_of(item[0]) or 0)
    return where, f"{_sentence(where, error)} (at {_path_text(where)})"


def _sentence(where: KeyPath, error: Any) -> str:
    kind, value = error["type"], error.get("input")
    shown = _shown(value)
    keys = [k for k in where if isinstance(k, str)]
    section = keys[0] if keys else ""
    key = str(where[-1]) if where else ""
    if kind == "extra_forbidden":
        model = _SECTIONS.get(section) if len(keys) > 1 else None
        expected = ", ".join(sorted(model.model_fields if model else _SECTIONS))
        place = f"in [{section}]" if model else "at the top level"
        return f"unknown key '{key}' {place}; expected one of {expected}"
    what = _what(where)
    if kind == "missing":
        return f"each {_SINGULAR.get(section, section)} needs a '{key}'"
    if kind == "finite_number":
        return f"{what} must be a finite number, got {shown}"
    if kind in ("float_type", "float_parsing"):
        return f"{what} must be a number, got {shown}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"{what} must be a whole number, got {shown}"
    if kind == "bool_type":
        return f"{what} must be true or false, got {shown}"
    if kind == "enum":
        expected = error.get("ctx", {}).get("expected", "")
        return f"{what} must be one of {expected}, got {shown}"
    if kind == "string_type":
        return f"{what} must be a string, got {shown}"
    if kind in ("too_short", "too_long") or (kind == "list_type" and section != key):
        size = error.get("ctx", {}).get("min_length") or error.get("ctx", {}).get("max_length")
        axes = "[x, y]" if size == 2 else "[x, y, z]"
        return f"{what} must be {size or 'a list of'} numbers {axes}, got {shown}"
    if kind == "list_type":
        return f"'{section}' must be a list of tables: write [[{section}]] sections"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        if section in _SINGULAR:
            return f"each entry of '{section}' must be a table: write [[{section}]] sections"
        return f"'{section}' must be a table: write [{section}]"
    return f"{what}: {error['msg']}"


def _what(where: KeyPath) -> str:
    keys = [k for k in where if isinstance(k, str)]
    if not keys:
        return "the scene"
    section = _SINGULAR.get(keys[0], keys[0])
    return " ".join([section, *keys[1:]])


def _path_text(where: KeyPath) -> str:
    out = ""
    for key in where:
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else key)
    return out or "the top level"


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


# --- where things are in the text ---------------------------------------------------------------


_HEADER = re.compile(r"\s*(\[\[?)\s*([^\]\[]+?)\s*\]\]?")
_KEY = re.compile(
    r"\s*((?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*'))*)\s*="
)


class _Layout:
    """The lines of a TOML text's tables and keys, by key path; refuses (with the line) nesting
    deeper than `MAX_NESTING` and numbers longer than `MAX_DIGITS` digits."""

    def __init__(self, text: str, path: str | Path) -> None:
        self.path = path
        self.lines: dict[KeyPath, int] = {}
        counts: dict[KeyPath, int] = {}
        current: KeyPath = ()
        state = _ScanState()
        for number, line in enumerate(text.split("\n"), 1):
            if state.at_top():
                header = _HEADER.match(line)
                key = _KEY.match(line)
                if header and not key:
                    parts = _key_parts(header.group(2))
                    if header.group(1) == "[[":
                        counts[parts] = counts.get(parts, -1) + 1
                        current = (*parts, counts[parts])
                    else:
                        current = parts
                    self.lines.setdefault(current, number)
                    self.lines.setdefault(current[:1], number)
                    continue
                if key:
                    self.lines.setdefault((*current, *_key_parts(key.group(1))), number)
            state.scan(line, number, path)

    def line_of(self, where: KeyPath) -> int | None:
        """The line of a key path, or of its nearest enclosing key; a table's `name` line
        stands for the table (it names the element the message is about)."""
        for end in range(len(where), 0, -1):
            prefix = where[:end]
            if isinstance(prefix[-1], int) and (*prefix, "name") in self.lines:
                return self.lines[(*prefix, "name")]
            if prefix in self.lines:
                return self.lines[prefix]
        return None


def _key_parts(key: str) -> tuple[str, ...]:
    return tuple(p.strip().strip("\"'") for p in re.findall(r"\"[^\"]*\"|'[^']*'|[^.]+", key))


class _ScanState:
    """Strings, comments and brackets across lines, just enough to know where values nest."""

    def __init__(self) -> None:
        self.depth = 0
        self.multiline: str | None = None  # the closing quotes of an open multi-line string

    def at_top(self) -> bool:
        return self.depth == 0 and self.multiline is None

    def scan(self, line: str, number: int, path: str | Path) -> None:
        i, n = 0, len(line)
        while i < n:
            if self.multiline is not None:
                end = line.find(self.multiline, i)
                if end < 0:
                    return
                i = end + 3
                self.multiline = None
                continue
            c = line[i]
            if c == "#":
                return
            if c in "\"'":
                if line.startswith(c * 3, i):
                    self.multiline = c * 3
                    i += 3
                    continue
                i = _string_end(line, i, c)
                continue
            if c in "[{":
                self.depth += 1
                if self.depth > MAX_NESTING:
                    raise InputError(
                        path,
                        number,
                        f"arrays or tables nested more than {MAX_NESTING} deep: a scene needs "
                        "at most 2",
                    )
            elif c in "]}":
                self.depth = max(0, self.depth - 1)
            elif c.isdigit():
                j = i
                while j < n and (line[j].isdigit() or line[j] == "_"):
                    j += 1
                if j - i > MAX_DIGITS:
                    raise InputError(
                        path,
                        number,
                        f"a number of {j - i} digits: a scene's numbers are lengths in metres, "
                        "angles and pixels",
                    )
                i = j
                continue
            i += 1


def _string_end(line: str, start: int, quote: str) -> int:
    """The index after the one-line string starting at `start`."""
    i = start + 1
    while i < len(line):
        if quote == '"' and line[i] == "\\":
            i += 2
            continue
        if line[i] == quote:
            return i + 1
        i += 1
    return i
