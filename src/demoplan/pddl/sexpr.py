"""A small s-expression reader that remembers line numbers, for trajectory files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from demoplan.errors import InputError


@dataclass(frozen=True)
class Symbol:
    text: str
    line: int

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class SList:
    items: tuple[SExpr, ...]
    line: int
    #: Offset of the closing parenthesis in the text.
    end: int = -1

    def head(self) -> str:
        return (
            self.items[0].text.lower() if self.items and isinstance(self.items[0], Symbol) else ""
        )


SExpr = Symbol | SList


def parse_sexprs(text: str, path: str | Path) -> list[SExpr]:
    """All top-level expressions; `;` starts a comment to the end of the line."""
    stack: list[tuple[list[SExpr], int]] = [([], 0)]
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == ";":
            while i < n and text[i] != "\n":
                i += 1
        elif c == "(":
            stack.append(([], line))
            i += 1
        elif c == ")":
            if len(stack) == 1:
                raise InputError(path, line, "unexpected ')': no '(' is open here")
            items, start = stack.pop()
            stack[-1][0].append(SList(tuple(items), start, i))
            i += 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in "();":
                j += 1
            stack[-1][0].append(Symbol(text[i:j], line))
            i = j
    if len(stack) > 1:
        raise InputError(
            path, stack[-1][1], "this '(' is never closed: expected ')' before the end of the file"
        )
    return stack[0][0]
