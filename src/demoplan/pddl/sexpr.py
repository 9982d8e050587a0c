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

#: One token of the whole text: a list of symbols only, on one line (most atoms: read in one
#: step); a '(' and the symbol right after it, if any (`(and`); a ')'; a line break and the
#: indentation after it; a comment (to the end of its line); or a symbol.
_TOKEN = re.compile(r"\([^();\n]*\)|\((?:[^\s();]+)?|\)|\n[ \t]*|;[^\n]*|[^\s();]+")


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

    # The parser makes its lists without calling this (it sets the same four attributes): a
    # call per list is a fifth of the parsing time.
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
    top = SList(1)
    current = top
    items, lines = top.items, top.lines
    # The lists enclosing the current one.
    stack: list[SList] = []
    make = SList.__new__
    number = 1
    for token in _TOKEN.findall(text):
        first = token[0]
        if first == "(":
            new = make(SList)
            new.line = number
            items.append(new)
            lines.append(number)
            if token[-1] == ")":  # a list of symbols: done
                new.text = inside = token[1:-1]
                new.items = inside.split()
                new._lines = None
                continue
            new.text = None
            stack.append(current)
            current = new
            if len(token) > 1:  # the symbol after '('
                new.items = items = [token[1:]]
                new._lines = lines = [number]
            else:
                new.items = items = []
                new._lines = lines = []
        elif first == "\n":
            number += 1
        elif first == ")":
            if not stack:
                raise InputError(path, number, "unexpected ')': no '(' is open here")
            current = stack.pop()
            items, lines = current.items, current._lines  # type: ignore[assignment]
        elif first != ";":
            items.append(token)
            lines.append(number)
    return top.items, current.line if stack else None


def stream_items(text: str, path: str | Path) -> Iterator[tuple[SExpr, int]]:
    """The items of the one top-level list of the text, each with its line, as each closes.

    Items are handed over and forgotten, so a long trajectory is read in the memory of one of
    its states. Anything before or after the one list is an error, on its line."""
    # The innermost list open: None until the top-level list opens. `done` once it has closed.
    current: SList | None = None
    done = False
    # The lists enclosing the current one (empty while the top-level list is the current one,
    # whose items are handed over rather than kept), and the current one's items and lines.
    stack: list[SList] = []
    items: list[SExpr] = []
    lines: list[int] = []
    make = SList.__new__
    number = 1
    for token in _TOKEN.findall(text):
        first = token[0]
        if first == "\n":
            number += 1
            continue
        if first == ";":
            continue
        if done:
            raise InputError(path, number, "expected nothing after the closing ')' of the list")
        if first == "(":
            if token[-1] == ")":  # a list of symbols
                if current is None:  # the top-level list: it has no lists to hand over
                    done = True
                    continue
                flat = make(SList)
                flat.line = number
                flat.text = inside = token[1:-1]
                flat.items = inside.split()
                flat._lines = None
                if stack:
                    items.append(flat)
                    lines.append(number)
                else:
                    yield flat, number
                continue
            head = token[1:]  # the symbol after '(', if any
            new = make(SList)
            new.line = number
            new.text = None
            new.items = [head] if head else []
            new._lines = [number] if head else []
            if current is None:  # the top-level list
                current = new
                if head:
                    yield head, number
                continue
            if stack:
                items.append(new)
                lines.append(number)
            stack.append(current)
            current = new
            items, lines = new.items, new._lines
        elif first == ")":
            if current is None:
                raise InputError(path, number, "unexpected ')': no '(' is open here")
            if not stack:
                done = True
                continue
            closed = current
            current = stack.pop()
            if stack:
                items, lines = current.items, current._lines  # type: ignore[assignment]
            else:
                yield closed, closed.line
        elif current is None:
            raise InputError(path, number, f"expected '(' starting the list, got '{token}'")
        elif stack:
            items.append(token)
            lines.append(number)
        else:
            yield token, number
    if current is None and not done:
        raise InputError(path, 1, "expected a parenthesised list, found nothing")
    if current is not None and not done:
        raise never_closed(path, current.line)  # the innermost list still open


def never_closed(path: str | Path, line: int) -> InputError:
    return InputError(
        path, line, "this '(' is never closed: expected ')' before the end of the file"
    )
