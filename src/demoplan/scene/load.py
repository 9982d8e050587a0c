"""Reading a scene from a TOML file, with errors that name the file and line."""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from demoplan.errors import DemoplanError, InputError
from demoplan.scene.model import Block, Camera, Scene, Table, Zone

_KEYS = {
    "": {"table", "zones", "blocks", "cameras", "perception"},
    "table": {"center", "half_size", "height"},
    "zones": {"name", "x", "y", "size"},
    "blocks": {"colour", "zone", "on", "size", "offset", "yaw"},
    "cameras": {"name", "pos", "target", "fovy", "width", "height", "wrist"},
    "perception": {"camera"},
}


def default_scene_path() -> Path:
    return Path(str(resources.files("demoplan.scene") / "data" / "paper.toml"))


def load_scene(path: str | Path | None = None) -> Scene:
    """The scene in a TOML file (the paper's cell when no path is given)."""
    path = Path(path) if path is not None else default_scene_path()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(path, None, f"cannot read the scene file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(path, None, "not a text file: a scene file is TOML in UTF-8") from None
    return parse_scene(text, path)


def parse_scene(text: str, path: str | Path = "<scene>") -> Scene:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        line = int(where.group(1)) if where else None
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc))
        raise InputError(path, line, f"not valid TOML: {message}") from None
    try:
        return _scene(data)
    except (DemoplanError, TypeError, ValueError, KeyError) as exc:
        message = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
        raise InputError(path, _line_of(text, message), message) from None


def _scene(data: dict[str, Any]) -> Scene:
    _check_keys("", data)
    table = data.get("table", {})
    _check_keys("table", table)
    zones = [_zone(z) for z in _tables(data, "zones")]
    blocks = [_block(b) for b in _tables(data, "blocks")]
    cameras = [_camera(c) for c in _tables(data, "cameras")]
    perception = data.get("perception", {})
    _check_keys("perception", perception)
    defaults = Table()
    return Scene(
        zones=tuple(zones),
        blocks=tuple(blocks),
        table=Table(
            center=_pair(table.get("center", defaults.center), "table center"),
            half_size=_pair(table.get("half_size", defaults.half_size), "table half_size"),
            height=_number(table.get("height", defaults.height), "table height"),
        ),
        cameras=tuple(cameras),
        perception_camera=str(perception.get("camera", "overhead")),
    )


def _tables(data: dict[str, Any], key: str) -> list[dict[str, Any]]:
    items = data.get(key, [])
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise ValueError(f"'{key}' must be a list of tables: write [[{key}]] sections")
    for item in items:
        _check_keys(key, item)
    return items


def _check_keys(section: str, table: Any) -> None:
    if not isinstance(table, dict):
        raise ValueError(f"'{section}' must be a table: write [{section}]")
    unknown = sorted(set(table) - _KEYS[section])
    if unknown:
        where = f"in [{section}]" if section else "at the top level"
        raise ValueError(
            f"unknown key '{unknown[0]}' {where}; expected one of {', '.join(sorted(_KEYS[section]))}"
        )


def _zone(z: dict[str, Any]) -> Zone:
    return Zone(
        name=_text(z, "name", "zone"),
        x=_number(z.get("x"), "zone x"),
        y=_number(z.get("y"), "zone y"),
        size=_number(z.get("size", 0.10), "zone size"),
    )


def _block(b: dict[str, Any]) -> Block:
    return Block(
        colour=_text(b, "colour", "block"),
        zone=b.get("zone"),
        on=b.get("on"),
        size=_number(b.get("size", 0.045), "block size"),
        offset=_pair(b.get("offset", [0.0, 0.0]), "block offset"),
        yaw=_number(b.get("yaw", 0.0), "block yaw"),
    )


def _camera(c: dict[str, Any]) -> Camera:
    return Camera(
        name=_text(c, "name", "camera"),
        pos=_triple(c.get("pos", (0.0, 0.0, 0.0)), "camera pos"),
        target=_triple(c.get("target", (0.0, 0.0, 0.0)), "camera target"),
        fovy=_number(c.get("fovy", 45.0), "camera fovy"),
        width=int(_number(c.get("width", 320), "camera width")),
        height=int(_number(c.get("height", 240), "camera height")),
        wrist=_flag(c.get("wrist", False), "camera wrist"),
    )


def _flag(value: Any, what: str) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{what} must be true or false, got {value!r}")
    return value


def _text(table: dict[str, Any], key: str, what: str) -> str:
    value = table.get(key)
    if not isinstance(value, str) or not value:
        raise ValueError(f"each {what} needs a '{key}' (a string)")
    return value


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{what} must be a number, got {value!r}")
    return float(value)


def _pair(value: Any, what: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ValueError(f"{what} must be two numbers [x, y], got {value!r}")
    return (_number(value[0], what), _number(value[1], what))


def _triple(value: Any, what: str) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ValueError(f"{what} must be three numbers [x, y, z], got {value!r}")
    return (_number(value[0], what), _number(value[1], what), _number(value[2], what))


def _line_of(text: str, message: str) -> int | None:
    """The line a message's first quoted name (or zone/block mention) appears on."""
    candidates = re.findall(r"'([^']+)'", message)
    candidates += re.findall(r"\b(?:zones?|blocks?|camera)\s+([A-Za-z]\w*)", message)
    candidates += re.findall(r"\b(\w+)_block\b", message)
    for word in candidates:
        pattern = rf"(?<![\w\-]){re.escape(word)}(?![\w\-])"
        for number, line in enumerate(text.splitlines(), 1):
            if not line.lstrip().startswith("#") and re.search(pattern, line):
                return number
    return None
