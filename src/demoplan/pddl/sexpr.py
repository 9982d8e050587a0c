"""A small s-expression reader for PDDL and trajectory files.

It is iterative (any nesting depth reads without recursion) and linear in the size of the text.
Every list remembers the line of its `(` and the line of each of its items, so errors point at
the user's line without searching the text. Symbols are plain strings, spelled as written;
`;` starts a comment to the end of the line.
"""

from __future__ import annotations

import gc
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from demoplan.errors import InputError

#: A list of symbols only on one line (most atoms: read in one step), a parenthesis, a symbol.
_TOKEN = re.compile(r"\([^()]*\)|[()]|[^\s()]+")


@contextmanager
def no_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector while reading.

    Reading builds millions of small containers and no reference cycles (parse trees, atoms and
    states are trees), so refcounting frees everything; the collector's repeated passes over the
    growing heap would otherwise take more than half of the reading time."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


class SList:
    """A parenthesised list: its items (symbols and lists), and where each one is."""

    __slots__ = ("_lines", "items", "line", "text")

    def __init__(self, line: int, text: str | None = None) -> None:
        #: The line of this list's `(`.
        self.line = line
        #: For a list of symbols on one line, the text between its parentheses (a cheap key for
        #: lists that repeat, such as the atoms of a trajectory's states); else None.
        self.text = text
        self.items: list[SExpr] = [] if text is None else text.split()  # type: ignore[assignment]
        # None: every item is on the list's own line.
        self._lines: list[int] | None = [] if text is None else None

    @property
    def lines(self) -> list[int]:
        """The line of each item (for a list, the line of its `(`)."""
        if self._lines is None:
            return [self.line] * len(self.items)
        return self._lines

    def head(self) -> str:
        """The first item, lower-cased, when it is a symbol; else ''."""
        first = self.items[0] if self.items else None
        return first.lower() if isinstance(first, str) else ""

    def __len__(self) -> int:
        return len(self.items)

    def __str__(self) -> str:
        return show(self)

    def __repr__(self) -> str:
        return f"SList({show(self)!r}, line={self.line})"


SExpr = str | SList


def show(expr: SExpr, limit: int = 60) -> str:
    """The expression as text, cut at about `limit` characters (iteratively: any depth)."""
    out: list[str] = []
    size = 0
    # Each entry: the list being written and the index of its next item.
    stack: list[tuple[SList, int]] = []
    pending: SExpr | None = expr
    while pending is not None or stack:
        if size > limit:
            return "".join(out)[:limit] + " ..."
        if pending is not None:
            if isinstance(pending, str):
                out.append(pending)
                size += len(pending)
            else:
                out.append("(")
                size += 1
                stack.append((pending, 0))
            pending = None
            continue
        current, index = stack.pop()
        if index < len(current.items):
            if index:
                out.append(" ")
                size += 1
            stack.append((current, index + 1))
            pending = current.items[index]
        else:
            out.append(")")
            size += 1
    return "".join(out)


def parse_sexprs(text: str, path: str | Path) -> list[SExpr]:
    """All top-level expressions of the text."""
    exprs, unclosed = parse_sexprs_closing(text, path)
    if unclosed is not None:
        raise never_closed(path, unclosed)
    return exprs


def parse_sexprs_closing(text: str, path: str | Path) -> tuple[list[SExpr], int | None]:
    """All top-level expressions, with lists left open at the end of the text closed there,
    and the line of the innermost of those (None when every list is closed).

    A reader can then look for the place a `)` is missing (a section inside another one) and
    name its line, rather than the line of the `(` that is never closed."""
    parser = _Parser(path, keep=True)
    for _ in parser.run(text):
        pass
    return parser.top.items, parser.unclosed


def stream_items(text: str, path: str | Path) -> Iterator[tuple[SExpr, int]]:
    """The items of the one top-level list of the text, each with its line, as each closes.

    Items are handed over and forgotten, so a long trajectory is read in the memory of one of
    its states. Anything before or after the one list is an error, on its line."""
    parser = _Parser(path, keep=False)
    yield from parser.run(text)
    if parser.unclosed is not None:
        raise never_closed(path, parser.unclosed)
    if not parser.top.items:
        raise InputError(path, 1, "expected a parenthesised list, found nothing")


def never_closed(path: str | Path, line: int) -> InputError:
    return InputError(
        path, line, "this '(' is never closed: expected ')' before the end of the file"
    )


class _Parser:
    """Builds the lists of a text under `top`. Unless `keep`, the items of the first top-level
    list are yielded as they close instead of kept, and nothing may follow that list."""

    def __init__(self, path: str | Path, keep: bool) -> None:
        self.path = path
        self.keep = keep
        self.top = SList(1)
        #: The line of the innermost list still open at the end of the text.
        self.unclosed: int | None = None

    def run(self, text: str) -> Iterator[tuple[SExpr, int]]:
        path, keep = self.path, self.keep
        stack = [self.top]
        current = self.top
        items = current.items
        lines: list[int] = []
        lines = current._lines if current._lines is not None else lines
        depth = 0
        closed_top = False
        findall = _TOKEN.findall
        for number, raw in enumerate(text.split("\n"), 1):
            code = raw.partition(";")[0] if ";" in raw else raw
            for token in findall(code):
                if closed_top:
                    raise InputError(
                        path, number, "expected nothing after the closing ')' of the list"
                    )
                if token[0] == "(":
                    if token == "(":
                        new = SList(number)
                        if keep or depth != 1:
                            items.append(new)
                            lines.append(number)
                        stack.append(new)
                        current = new
                        items = new.items
                        lines = new._lines  # type: ignore[assignment]
                        depth += 1
                        continue
                    flat = SList(number, token[1:-1])
                    if keep or depth != 1:
                        items.append(flat)
                        lines.append(number)
                    else:
                        yield flat, number
                    if depth == 0 and not keep:
                        closed_top = True
                elif token == ")":
                    if depth == 0:
                        raise InputError(path, number, "unexpected ')': no '(' is open here")
                    done = stack.pop()
                    current = stack[-1]
                    items = current.items
                    lines = current._lines  # type: ignore[assignment]
                    depth -= 1
                    if not keep and depth == 1:
                        yield done, done.line
                    elif not keep and depth == 0:
                        closed_top = True
                elif not keep and depth == 1:
                    yield token, number
                elif not keep and depth == 0:
                    raise InputError(path, number, f"expected '(' starting the list, got '{token}'")
                else:
                    items.append(token)
                    lines.append(number)
        if depth:
            self.unclosed = current.line
