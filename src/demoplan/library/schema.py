"""The action file's schema, and the line of a JSON value for error messages.

`action.json` is validated with pydantic (`extra="forbid"`: a misspelt key is an error, not
ignored). Its errors name a path of keys and indices; `line_of` finds that path's line in the
text with lark, which keeps positions (json does not).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import Annotated, Any, Literal

from lark import Lark, Token, Tree
from pydantic import BaseModel, ConfigDict, Field

ACTION_FORMAT = "demoplan-action"
ACTION_VERSION = 1

Name = Annotated[str, Field(min_length=1)]
AtomJson = Annotated[list[Name], Field(min_length=1)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LiteralJson(_Strict):
    atom: AtomJson
    positive: bool = True


class DemonstrationJson(_Strict):
    action: Name
    roles: list[tuple[Name, Name]]
    objects: dict[str, Name]
    pre: list[AtomJson]
    post: list[AtomJson]
    succeeded: bool = True
    manipulated: str | None = None
    source: str = ""
    #: The recorded motion, relative to the action's folder, when it came from one.
    recording: str | None = None


class RoleChangeJson(_Strict):
    kind: Literal["generalise", "specialise"]
    role: Name


class RenameJson(_Strict):
    kind: Literal["rename"]
    name: Name


class LiteralChangeJson(_Strict):
    kind: Literal["add_precondition", "remove_precondition", "add_effect", "remove_effect"]
    literal: LiteralJson


ChangeJson = Annotated[RoleChangeJson | RenameJson | LiteralChangeJson, Field(discriminator="kind")]


class SkillJson(_Strict):
    grasp_offset: tuple[float, float, float]
    approach_height: float
    lift_height: float
    release_offset: tuple[float, float, float]
    lower_height: float
    retreat_height: float
    carry_speed: Annotated[float, Field(gt=0)]
    descent_speed: Annotated[float, Field(gt=0)]
    source: str = ""
    #: Saved before blocks had heights of their own: the cell's cube, 4.5 cm.
    carried_height: Annotated[float, Field(gt=0)] = 0.045


class ActionJson(_Strict):
    format: Literal["demoplan-action"]
    version: Literal[1]
    revision: Annotated[int, Field(ge=0)]
    name: Name
    policy: Literal["changed", "conservative"]
    generalised: list[Name] = []
    demonstrations: Annotated[list[DemonstrationJson], Field(min_length=1)]
    executions: list[DemonstrationJson] = []
    refusals: list[DemonstrationJson] = []
    changes: list[ChangeJson] = []
    undone: list[ChangeJson] = []
    skill: SkillJson | None = None


_JSON_GRAMMAR = r"""
    ?value: object | array | string | NUMBER -> number | "true" -> true | "false" -> false
          | "null" -> null
    array: "[" [value ("," value)*] "]"
    object: "{" [pair ("," pair)*] "}"
    pair: string ":" value
    string: ESCAPED_STRING
    NUMBER: /-?\d+(\.\d+)?([eE][+-]?\d+)?/
    %import common.ESCAPED_STRING
    %import common.WS
    %ignore WS
"""


@cache
def _json_parser() -> Lark:
    return Lark(_JSON_GRAMMAR, start="value", parser="lalr", propagate_positions=True)


def line_of(text: str, path: Sequence[str | int]) -> int | None:
    """The line where the value at `path` (keys and indices) starts, or the deepest part of
    the path that exists; None when the text is not JSON."""
    try:
        node: Any = _json_parser().parse(text)
    except Exception:  # lark raises several error types; any of them means "no line"
        return None
    line = _line(node)
    for step in path:
        child = _child(node, step)
        if child is None:
            break
        node, line = child, _line(child) or line
    return line


def _child(node: Any, step: str | int) -> Any:
    if not isinstance(node, Tree):
        return None
    if node.data == "array" and isinstance(step, int):
        items = [c for c in node.children if c is not None]
        return items[step] if 0 <= step < len(items) else None
    if node.data == "object" and isinstance(step, str):
        for pair in node.children:
            if pair is None:
                continue
            key, value = pair.children
            if _string(key) == step:
                return value
    return None


def _string(node: Any) -> str | None:
    if isinstance(node, Tree) and node.data == "string":
        token = node.children[0]
        return str(token)[1:-1] if isinstance(token, Token) else None
    return None


def _line(node: Any) -> int | None:
    if isinstance(node, Token):
        return node.line
    if isinstance(node, Tree) and not node.meta.empty:
        return int(node.meta.line)
    return None
