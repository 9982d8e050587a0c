"""Reading PDDL domains and problems (the STRIPS fragment with typing, negative preconditions and
equality) into the project's values.

The reader is demoplan's own: one pass over the s-expressions of `sexpr`, iterative and linear
in the size of the file, so a deeply nested goal or a problem of millions of atoms reads without
recursion and in time proportional to its size. Every error is an `InputError` naming the file,
the line of the construct at fault (from the parser's own positions) and what was expected;
constructs outside the fragment are refused by name, on the line they appear.

PDDL is case-insensitive: keywords, requirements, and names of types, predicates, actions,
objects and variables are matched without regard to case. Each name keeps the spelling of its
declaration, which is what the model shows and writes.

Speed: the usual constructs (an atom on one line, a conjunction of such atoms and their
negations, a parameter list on one line) are read in a few dictionary lookups, and anything else
the long way, which also says what is wrong; atoms and parameter lists that repeat under the
same parameters are read once. The values are made with `checked=True`: every check of their
constructors has been made here, on its line, and is not made twice.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

from demoplan.errors import DemoplanError, InputError
from demoplan.pddl.sexpr import SExpr, SList, never_closed, no_gc, parse_sexprs_closing, show
from demoplan.world.model import (
    EQUALITY,
    ROOT_TYPE,
    Atom,
    Literal,
    Param,
    Predicate,
    TypeDef,
    Vocabulary,
    check_name,
)
from demoplan.world.task import Domain, Operator, Problem, Task

SUPPORTED_REQUIREMENTS = frozenset({"strips", "typing", "negative-preconditions", "equality"})

MiB = 1 << 20
#: The largest files read, in bytes. A domain is a few kilobytes; the largest IPC problems a
#: few megabytes. Past these the planner's grounding would not finish anyway.
MAX_DOMAIN_BYTES = 8 * MiB
MAX_PROBLEM_BYTES = 32 * MiB

#: Formula heads outside the fragment, and the requirement each needs.
_CONSTRUCTS = {
    "or": "disjunctive-preconditions",
    "imply": "disjunctive-preconditions",
    "exists": "existential-preconditions",
    "forall": "universal-preconditions",
    "when": "conditional-effects",
    "increase": "numeric-fluents",
    "decrease": "numeric-fluents",
    "assign": "numeric-fluents",
    "scale-up": "numeric-fluents",
    "scale-down": "numeric-fluents",
    "<": "numeric-fluents",
    ">": "numeric-fluents",
    "<=": "numeric-fluents",
    ">=": "numeric-fluents",
}
_NEEDS_NEGATION = "'(not ...)' needs :negative-preconditions; add it to the domain's :requirements"
#: Heads a literal may not have: connectives and the constructs above.
_NOT_ATOMS = frozenset({"and", "not", *_CONSTRUCTS})
_DOMAIN_SECTIONS = (":requirements", ":types", ":constants", ":predicates", ":action")
_PROBLEM_SECTIONS = (":domain", ":requirements", ":objects", ":init", ":goal", ":metric")


def read_text(path: Path, limit: int = MAX_PROBLEM_BYTES, what: str = "file") -> str:
    """The file's text (UTF-8, a byte-order mark allowed), refused past `limit` bytes."""
    try:
        with path.open("rb") as handle:
            data = handle.read(limit + 1)
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except IsADirectoryError:
        raise InputError(path, None, f"is a folder, not a {what}") from None
    except OSError as exc:
        raise InputError(path, None, f"cannot read it: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise InputError(
            path,
            None,
            f"is larger than {_size(limit)}, the most demoplan reads for a {what}; "
            "split it or make it smaller",
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(
            path,
            None,
            f"cannot read it: not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line})",
        ) from None


def _size(limit: int) -> str:
    return f"{limit // MiB} MiB" if limit >= MiB else f"{limit} bytes"


def read_domain(path: str | Path, language: Vocabulary | None = None) -> Domain:
    """Read a domain file. `language` supplies sentence templates and type phrases for
    predicates and types of the same name and signature (e.g. the work cell's)."""
    path = Path(path)
    text = read_text(path, MAX_DOMAIN_BYTES, "domain")
    with no_gc():
        return _DomainReader(path, language).read(text)


def read_problem(path: str | Path, domain: Domain) -> Problem:
    """Read a problem file and check it against the domain: names resolve to the domain's
    spelling, and every atom is checked, each error on its line."""
    path = Path(path)
    text = read_text(path, MAX_PROBLEM_BYTES, "problem")
    with no_gc():
        return _ProblemReader(path, domain).read(text)


def read_domain_text(text: str, name: str = "<domain>") -> Domain:
    """Parse domain text (writes nothing to disk): used by round-trip checks."""
    return _DomainReader(Path(name), None).read(text)


def read_problem_text(text: str, name: str = "<problem>", domain: Domain | None = None) -> Problem:
    """Parse problem text; with a domain, check it against it as `read_problem` does."""
    return _ProblemReader(Path(name), domain).read(text)


def read_task(
    domain_path: str | Path, problem_path: str | Path, language: Vocabulary | None = None
) -> Task:
    """Read a domain and a problem and check them against each other; a problem naming
    unknown objects or predicates is reported on its line, with the known names."""
    domain = read_domain(domain_path, language)
    problem = read_problem(problem_path, domain)
    return Task(domain, problem, checked=True)  # read_problem checked it all, on its lines


# --- shared ------------------------------------------------------------------------------------


class _Reader:
    """What reading a domain and a problem have in common: one file, its errors, typed lists."""

    kind = "file"

    def __init__(self, path: Path) -> None:
        self.path = path
        #: The line of a '(' never closed: reported when nothing more precise is found.
        self.unclosed: int | None = None
        #: Names found valid (whatever they name): each distinct name is checked once.
        self._valid_names: set[str] = set()

    def finish(self) -> None:
        if self.unclosed is not None:
            raise never_closed(self.path, self.unclosed)

    def fail(self, line: int | None, message: str) -> NoReturn:
        raise InputError(self.path, line, message)

    def top(self, text: str, kind: str) -> tuple[SList, str, int]:
        """The one `(define (KIND NAME) ...)` of the text: the list, the name and its line."""
        exprs, self.unclosed = parse_sexprs_closing(text, self.path)
        if not exprs:
            self.fail(1, f"the file is empty: expected (define ({kind} NAME) ...)")
        first = exprs[0]
        if not isinstance(first, SList) or first.head() != "define":
            line = first.line if isinstance(first, SList) else 1
            self.fail(line, f"expected (define ({kind} NAME) ...), got '{show(first)}'")
        if len(exprs) > 1:
            extra = exprs[1]
            line = extra.line if isinstance(extra, SList) else _last_line(first)
            self.fail(line, f"expected nothing after the (define ...), got '{show(extra)}'")
        header = first.items[1] if len(first.items) > 1 else None
        if (
            not isinstance(header, SList)
            or header.head() != kind
            or len(header.items) != 2
            or not isinstance(header.items[1], str)
        ):
            line = first.lines[1] if len(first.items) > 1 else first.line
            got = f", got '{show(header)}'" if header is not None else ""
            self.fail(line, f"expected ({kind} NAME) after 'define'{got}")
        name = header.items[1]
        assert isinstance(name, str)
        self.name_ok(name, kind, header.line)
        return first, name, header.line

    def name_ok(self, name: str, kind: str, line: int) -> str:
        if name in self._valid_names:
            return name
        try:
            check_name(name, kind)
        except DemoplanError as exc:
            self.fail(line, str(exc))
        self._valid_names.add(name)
        return name

    def sections(self, top: SList, allowed: tuple[str, ...]) -> Iterator[tuple[str, SList]]:
        """The `(:keyword ...)` sections after the header, each with its lower-cased keyword."""
        for item, line in zip(top.items[2:], top.lines[2:], strict=True):
            if not isinstance(item, SList) or not item.head().startswith(":"):
                self.fail(
                    line,
                    f"unexpected '{show(item)}' in the {self.kind}: expected a section such as "
                    f"({allowed[-1]} ...); is a ')' misplaced?",
                )
            yield item.head(), item

    def typed_list(
        self, items: list[SExpr], lines: list[int], variables: bool, what: str
    ) -> list[tuple[str, str, int, int]]:
        """`a b - t c` → [(a, t, line, line of t), (b, ...), (c, object, line, line)]; names
        and types as written."""
        out: list[tuple[str, str, int, int]] = []
        untyped: list[tuple[str, int]] = []
        i, n = 0, len(items)
        while i < n:
            item, line = items[i], lines[i]
            if item == "-":
                if not untyped:
                    self.fail(line, f"'-' with no {what} before it: expected 'name - type'")
                if i + 1 >= n:
                    self.fail(line, f"'-' at the end of the {what} list: expected a type after it")
                type_ = items[i + 1]
                if isinstance(type_, SList):
                    if type_.head() == "either":
                        self.fail(lines[i + 1], "'either' types are not supported")
                    self.fail(lines[i + 1], f"expected a type name after '-', got '{show(type_)}'")
                out.extend((name, type_, at, lines[i + 1]) for name, at in untyped)
                untyped = []
                i += 2
                continue
            if isinstance(item, SList):
                self.fail(line, f"expected a {what} name, {_got(item)}")
            if variables != item.startswith("?"):
                expected = "a ?variable" if variables else "a name (not a ?variable)"
                self.fail(line, f"expected {expected} in the {what} list, got '{item}'")
            untyped.append((item, line))
            i += 1
        out.extend((name, ROOT_TYPE, at, at) for name, at in untyped)
        return out

    def requirements(self, section: SList) -> set[str]:
        reqs = set()
        for item, line in zip(section.items[1:], section.lines[1:], strict=True):
            if not isinstance(item, str) or not item.startswith(":"):
                self.fail(line, f"expected a requirement like :strips, {_got(item)}")
            req = item[1:].lower()
            if req not in SUPPORTED_REQUIREMENTS:
                self.fail(
                    line,
                    f"requirement :{req} is not supported; demoplan handles "
                    f"{' '.join(':' + r for r in sorted(SUPPORTED_REQUIREMENTS))}",
                )
            reqs.add(req)
        return reqs


def _got(item: SExpr) -> str:
    """ "got '...'", and a hint when the item is a section or keyword that a missing `)` has
    put inside the list before it."""
    if isinstance(item, SList) and item.head().startswith(":"):
        return f"got '({item.head()} ...)'; is a ')' missing before it?"
    if isinstance(item, str) and item.startswith(":"):
        return f"got '{item}'; is a ')' missing before it?"
    return f"got '{show(item)}'"


def _last_line(expr: SList) -> int:
    """The line of the last item of a list (an approximation of where it closes)."""
    while expr.items:
        last = expr.items[-1]
        if not isinstance(last, SList):
            return expr.lines[-1]
        expr = last
    return expr.line


def _unsupported(head: str, part: str, action: str) -> str:
    requirement = _CONSTRUCTS[head]
    if requirement == "numeric-fluents":
        return (
            f"'({head} ...)' in {part} needs :numeric-fluents, which demoplan does not support; "
            "use a conjunction of literals"
        )
    return (
        f"'({head} ...)' needs :{requirement}, which demoplan does not support; "
        "use a conjunction of literals"
    )


def _plain_literals(expr: SExpr, line: int) -> list[tuple[bool, SList, int]] | None:
    """The literals of the usual formula, an atom or `(and ...)` of atoms and `(not atom)`s,
    each atom on one line, as `_Formula.literals` gives them; None for any other formula
    (which `_Formula` then reads, saying what is wrong)."""
    if type(expr) is not SList:
        return None
    items = expr.items
    if expr.text is not None:  # one atom
        if not items or items[0].lower() in _NOT_ATOMS:  # type: ignore[union-attr]
            return None
        return [(True, expr, line)]
    first = items[0] if items else None
    if type(first) is not str or first.lower() != "and":
        return None
    out: list[tuple[bool, SList, int]] = []
    for item, at in zip(items[1:], expr.lines[1:], strict=True):
        if type(item) is not SList:
            return None
        words = item.items
        if item.text is None:  # (not atom)
            if len(words) != 2 or type(words[0]) is not str or words[0].lower() != "not":
                return None
            item = words[1]
            if type(item) is not SList or not item.text:
                return None
            words = item.items
            positive = False
        else:
            positive = True
        if not words or words[0].lower() in _NOT_ATOMS:  # type: ignore[union-attr]
            return None
        out.append((positive, item, at))
    return out


class _Formula:
    """Flattening a conjunction of literals, iteratively (any nesting of `and`)."""

    def __init__(self, reader: _Reader, part: str, effect: bool) -> None:
        self.reader = reader
        self.part = part
        self.effect = effect

    def literals(self, expr: SExpr, line: int) -> Iterator[tuple[bool, SList, int]]:
        """(positive, atom list, line) for each literal, in source order."""
        stack: list[tuple[SExpr, int]] = [(expr, line)]
        while stack:
            item, at = stack.pop()
            if type(item) is str:
                self.reader.fail(
                    at, f"expected a literal like (predicate arg ...) in {self.part}, {_got(item)}"
                )
            assert isinstance(item, SList)
            items = item.items
            if not items:
                continue  # `()`: the empty conjunction
            first = items[0]
            head = first.lower() if type(first) is str else ""
            if head == "and":
                stack.extend(reversed(list(zip(items[1:], item.lines[1:], strict=True))))
                continue
            if head == "not":
                if len(items) != 2 or type(items[1]) is not SList:
                    self.reader.fail(at, f"expected (not (predicate arg ...)) in {self.part}")
                inner = items[1]
                assert isinstance(inner, SList)
                inner_head = inner.head()
                if inner_head in ("and", "not") or inner_head in _CONSTRUCTS:
                    self.reader.fail(
                        at,
                        f"'(not ({inner_head} ...))' in {self.part}: only a conjunction of "
                        "literals is supported",
                    )
                yield False, inner, at
                continue
            if head in _CONSTRUCTS:
                self.reader.fail(at, _unsupported(head, self.part, ""))
            yield True, item, at


# --- domains -----------------------------------------------------------------------------------


@dataclass
class _Declared:
    """Declarations so far, by lower-cased name: spelling and line."""

    types: dict[str, tuple[str, str, int]] = field(default_factory=dict)  # name, parent, line
    predicates: dict[str, tuple[Predicate, int]] = field(default_factory=dict)
    constants: dict[str, tuple[str, str, int]] = field(default_factory=dict)  # name, type, line


class _DomainReader(_Reader):
    kind = "domain"

    def __init__(self, path: Path, language: Vocabulary | None) -> None:
        super().__init__(path)
        self.language = language
        self.declared = _Declared()
        self.requirements_: set[str] = set()
        self._action_lines: dict[str, int] = {}
        #: Parameters made so far, shared between the actions that have the same one, and the
        #: parameter lists of one line read so far, by their text (each is read once).
        self._params: dict[tuple[str, str], Param] = {}
        self._param_lists: dict[str, tuple[list[Param], int]] = {}
        #: Atoms of one line already read under the same parameters (name and type of each,
        #: numbered), by that number and the atom's text, and their literals by the sign too:
        #: atoms that repeat (in an action, or from action to action) are read once. And the
        #: terms of each parameter list.
        self._signatures_seen: dict[tuple[tuple[str, str], ...], int] = {}
        self._atoms: dict[tuple[int, str], Atom] = {}
        self._literals: dict[tuple[int, str, bool], Literal] = {}
        self._terms: dict[int, dict[str, tuple[str, str]]] = {}
        #: Per lower-cased predicate: its spelling, the types each argument accepts and the
        #: length of its atoms' lists (the arity + 1); and the constants as terms. Both are set
        #: once the declarations are read.
        self._signatures: dict[str, tuple[str, tuple[frozenset[str], ...], int]] = {}
        self._constant_terms: dict[str, tuple[str, str]] = {}

    def read(self, text: str) -> Domain:
        top, name, _ = self.top(text, "domain")
        seen: dict[str, int] = {}
        actions: list[SList] = []
        types: SList | None = None
        constants: SList | None = None
        predicates: list[SList] = []
        for keyword, section in self.sections(top, _DOMAIN_SECTIONS):
            if keyword != ":action" and keyword in seen:
                self.fail(
                    section.line,
                    f"a second ({keyword} ...) section (the first is on line {seen[keyword]})",
                )
            seen[keyword] = section.line
            if keyword == ":requirements":
                self.requirements_ = self.requirements(section)
            elif keyword == ":types":
                types = section
            elif keyword == ":constants":
                constants = section
            elif keyword == ":predicates":
                predicates.append(section)
            elif keyword == ":action":
                actions.append(section)
            elif keyword == ":functions":
                self.fail(section.line, "functions (numeric fluents) are not supported")
            elif keyword == ":derived":
                self.fail(section.line, "derived predicates are not supported")
            elif keyword == ":durative-action":
                self.fail(section.line, "durative actions are not supported")
            else:
                self.fail(
                    section.line,
                    f"unexpected '({keyword} ...)' in a domain: expected "
                    f"{', '.join(_DOMAIN_SECTIONS)}",
                )
        self.types(types)
        vocabulary = self.vocabulary(predicates)
        self.constants(constants)
        self._signatures = {
            key: (p.name, accepts, len(accepts) + 1)
            for key, (p, _) in self.declared.predicates.items()
            for accepts in [vocabulary.accepted_types(p.name) or ()]
        }
        self._constant_terms = {k: (n, t) for k, (n, t, _) in self.declared.constants.items()}
        operators = [self.action(section, vocabulary) for section in actions]
        consts = {n: t for n, t, _ in self.declared.constants.values()}
        self.finish()
        # Every check of the constructors has been made above, each error on its line.
        return Domain(
            name,
            vocabulary,
            tuple(operators),
            consts,
            frozenset(self.requirements_),
            checked=True,
        )

    # -- declarations

    def types(self, section: SList | None) -> None:
        if section is None:
            return
        declared = self.declared.types
        parents: list[tuple[str, int]] = []
        for name, parent, line, parent_line in self.typed_list(
            section.items[1:], section.lines[1:], False, "type"
        ):
            if name.lower() == ROOT_TYPE:
                continue  # `object` is PDDL's root; declaring it says nothing
            self.name_ok(name, "type", line)
            if name.lower() in declared:
                first = declared[name.lower()][2]
                self.fail(line, f"type '{name}' is declared twice (first on line {first})")
            declared[name.lower()] = (name, parent, line)
            parents.append((parent, parent_line))
        for parent, line in parents:  # a parent never declared is a type of its own
            if parent.lower() != ROOT_TYPE and parent.lower() not in declared:
                self.name_ok(parent, "type", line)
                declared[parent.lower()] = (parent, ROOT_TYPE, line)
        for key, (name, _, line) in declared.items():
            seen = {key}
            parent = declared[key][1].lower()
            while parent != ROOT_TYPE:
                if parent in seen:
                    self.fail(line, f"the types form a cycle through '{name}'")
                seen.add(parent)
                parent = declared[parent][1].lower()

    def type_name(self, name: str, line: int, where: str) -> str:
        if name.lower() == ROOT_TYPE:
            return ROOT_TYPE
        found = self.declared.types.get(name.lower())
        if found is None:
            known = ", ".join(sorted(n for n, _, _ in self.declared.types.values())) or "none"
            self.fail(line, f"unknown type '{name}' in {where}; known: {known}")
        return found[0]

    def vocabulary(self, sections: list[SList]) -> Vocabulary:
        language = self.language
        declared = self.declared
        for section in sections:
            for item, line in zip(section.items[1:], section.lines[1:], strict=True):
                if (
                    not isinstance(item, SList)
                    or not item.items
                    or not isinstance(item.items[0], str)
                    or item.items[0].startswith((":", "?"))
                ):
                    self.fail(
                        line,
                        f"unexpected '{show(item)}' in (:predicates ...): expected a predicate "
                        "like (name ?x - type); is a ')' missing before it?",
                    )
                name = item.items[0]
                assert isinstance(name, str)
                self.name_ok(name, "predicate", line)
                if name.lower() in declared.predicates:
                    first = declared.predicates[name.lower()][1]
                    self.fail(line, f"predicate '{name}' is declared twice (first on line {first})")
                params = self.params(item.items[1:], item.lines[1:], f"predicate '{name}'")
                known = language.predicates.get(name) if language else None
                if known and [p.type for p in known.params] == [p.type for p in params]:
                    predicate = Predicate(name, known.params, known.template, known.family)
                else:
                    predicate = Predicate(name, tuple(params))
                declared.predicates[name.lower()] = (predicate, line)
        types = []
        for name, parent, _ in declared.types.values():
            parent_name = self.type_name(parent, 0, "") if parent != ROOT_TYPE else ROOT_TYPE
            known_t = language.types.get(name) if language else None
            types.append(
                TypeDef(name, parent_name, known_t.phrase, known_t.lifted)
                if known_t
                else TypeDef(name, parent_name)
            )
        return Vocabulary.of(types, [p for p, _ in declared.predicates.values()])

    def plain_params(self, words: list[str]) -> list[Param] | None:
        """The parameters `?a ?b - type ?c ...` of a list of symbols, when nothing is wrong
        with them; else None, and `params` says what is wrong."""
        types, valid, made = self.declared.types, self._valid_names, self._params
        params: list[Param] = []
        untyped: list[str] = []
        seen: set[str] = set()
        i, n = 0, len(words)
        while i < n:
            word = words[i]
            if word == "-":
                if not untyped or i + 1 == n:
                    return None
                key = words[i + 1].lower()
                if key == ROOT_TYPE:
                    type_ = ROOT_TYPE
                else:
                    found = types.get(key)
                    if found is None:
                        return None
                    type_ = found[0]
                i += 2
            elif word[0] == "?":
                name = word[1:]
                if name not in valid:
                    try:
                        check_name(name, "parameter")
                    except DemoplanError:
                        return None
                    valid.add(name)
                if name.lower() in seen:
                    return None
                seen.add(name.lower())
                untyped.append(name)
                i += 1
                if i < n:
                    continue
                type_ = ROOT_TYPE
            else:
                return None
            for name in untyped:
                param = made.get((name, type_))
                if param is None:
                    param = made[name, type_] = Param(name, type_)
                params.append(param)
            untyped = []
        return params

    def params(self, items: list[SExpr], lines: list[int], where: str) -> list[Param]:
        params: list[Param] = []
        seen: dict[str, int] = {}
        for variable, type_, line, type_line in self.typed_list(items, lines, True, "parameter"):
            name = variable[1:]
            self.name_ok(name, "parameter", line)
            if name.lower() in seen:
                self.fail(line, f"{where} repeats the parameter '{variable}'")
            seen[name.lower()] = line
            type_name = self.type_name(type_, type_line, where)
            param = self._params.get((name, type_name))
            if param is None:
                param = self._params[name, type_name] = Param(name, type_name)
            params.append(param)
        return params

    def constants(self, section: SList | None) -> None:
        if section is None:
            return
        declared = self.declared.constants
        for name, type_, line, type_line in self.typed_list(
            section.items[1:], section.lines[1:], False, "constant"
        ):
            self.name_ok(name, "constant", line)
            if name.lower() in declared:
                first = declared[name.lower()][2]
                self.fail(line, f"constant '{name}' is declared twice (first on line {first})")
            type_ = self.type_name(type_, type_line, f"constant '{name}'")
            declared[name.lower()] = (name, type_, line)

    # -- actions

    def action(self, section: SList, vocabulary: Vocabulary) -> Operator:
        items, lines = section.items, section.lines
        if len(items) < 2 or not isinstance(items[1], str) or items[1].startswith(":"):
            self.fail(section.line, "expected (:action NAME :parameters (...) ...)")
        name = items[1]
        assert isinstance(name, str)
        self.name_ok(name, "action", lines[1])
        first = self._action_lines.get(name.lower())
        if first is not None:
            self.fail(section.line, f"action '{name}' is declared twice (first on line {first})")
        self._action_lines[name.lower()] = section.line
        where = f"action '{name}'"
        parts: dict[str, tuple[SExpr, int]] = {}
        i = 2
        while i < len(items):
            key, line = items[i], lines[i]
            if not isinstance(key, str) or key.lower() not in (
                ":parameters",
                ":precondition",
                ":effect",
            ):
                self.fail(
                    line,
                    f"expected :parameters, :precondition or :effect in {where}, {_got(key)}",
                )
            key = key.lower()
            if key in parts:
                self.fail(line, f"{where} has a second {key}")
            if i + 1 >= len(items):
                self.fail(line, f"{key} of {where} has no value: expected '(' after it")
            parts[key] = (items[i + 1], lines[i + 1])
            i += 2
        params: list[Param] = []
        if ":parameters" in parts:
            value, line = parts[":parameters"]
            if not isinstance(value, SList):
                self.fail(line, f"expected a list of ?parameters after :parameters, got '{value}'")
            if value.text is None:
                params = self.params(value.items, value.lines, where)
                signature = self.signature(params)
            elif value.text in self._param_lists:
                params, signature = self._param_lists[value.text]
            else:
                words: list[str] = value.items  # type: ignore[assignment]  # text is set
                params = self.plain_params(words) or self.params(value.items, value.lines, where)
                signature = self.signature(params)
                self._param_lists[value.text] = (params, signature)
        else:
            signature = self.signature(params)
        terms = self._terms.get(signature)
        if terms is None:
            terms = self._terms[signature] = self.terms(params)
        pre: list[Literal] = []
        if ":precondition" in parts:
            pre = self.conjunction(
                *parts[":precondition"], vocabulary, terms, signature, where, False
            )
        effects: list[Literal] = []
        if ":effect" in parts:
            effects = self.conjunction(*parts[":effect"], vocabulary, terms, signature, where, True)
        add: list[Atom] = []
        delete: list[Atom] = []
        for lit in effects:
            (add if lit.positive else delete).append(lit.atom)
        # The name, its parameters and every term of its literals have been checked above.
        return Operator(
            name, tuple(params), frozenset(pre), frozenset(add), frozenset(delete), checked=True
        )

    def signature(self, params: list[Param]) -> int:
        """A number for the parameters' names and types: the same for the same ones."""
        typed = tuple([(p.name, p.type) for p in params])
        return self._signatures_seen.setdefault(typed, len(self._signatures_seen))

    def terms(self, params: list[Param]) -> dict[str, tuple[str, str]]:
        """Lower-cased term → (spelling, type): the constants and the action's variables."""
        terms = dict(self._constant_terms)
        for p in params:
            variable = p.variable
            terms[variable.lower()] = (variable, p.type)
        return terms

    def conjunction(
        self,
        expr: SExpr,
        line: int,
        vocabulary: Vocabulary,
        terms: Mapping[str, tuple[str, str]],
        signature: int,
        where: str,
        effect: bool,
    ) -> list[Literal]:
        """The literals of a precondition or effect. `terms` are the constants and the action's
        parameters, which `signature` numbers (the same for the same names and types)."""
        part = f"the effect of {where}" if effect else f"the precondition of {where}"
        cache, atoms, signatures = self._literals, self._atoms, self._signatures
        negation_ok = effect or "negative-preconditions" in self.requirements_
        typing: dict[str, str] | None = None
        literals = []
        plain = _plain_literals(expr, line)
        for positive, atom_list, at in (
            plain if plain is not None else _Formula(self, part, effect).literals(expr, line)
        ):
            text = atom_list.text
            lit = cache.get((signature, text, positive)) if text else None
            if lit is None and text:
                found = atoms.get((signature, text))
                if found is None:
                    # The common case in a few lookups: a declared predicate over terms of its
                    # types, on one line. Anything else takes the long way, which says what is
                    # wrong.
                    words: list[str] = atom_list.items  # type: ignore[assignment]  # text is set
                    predicate = signatures.get(words[0].lower()) if words else None
                    if predicate is not None and len(words) == predicate[2]:
                        args = []
                        i = 1
                        for accepted in predicate[1]:
                            term = terms.get(words[i].lower())
                            if term is None or term[1] not in accepted:
                                break
                            args.append(term[0])
                            i += 1
                        else:
                            found = atoms[signature, text] = Atom(predicate[0], tuple(args))
                if found is not None:
                    lit = cache[signature, text, positive] = Literal(found, positive)
            if lit is not None:
                if not positive and not negation_ok:
                    self.fail(at, _NEEDS_NEGATION)
                literals.append(lit)
                continue
            atom = self.atom(atom_list, at, terms, where, vocabulary)
            if atom.predicate == EQUALITY:
                if effect:
                    self.fail(at, f"{where} has an equality in its effect")
                if "equality" not in self.requirements_:
                    self.fail(at, "'(= ...)' needs :equality; add it to the domain's :requirements")
            elif not positive and not negation_ok:
                self.fail(at, _NEEDS_NEGATION)
            if typing is None:
                typing = {spelling: type_ for spelling, type_ in terms.values()}
            try:
                vocabulary.check_atom(atom, typing, where)
            except DemoplanError as exc:
                self.fail(at, str(exc))
            literals.append(Literal(atom, positive))
        return literals

    def atom(
        self,
        expr: SList,
        line: int,
        terms: Mapping[str, tuple[str, str]],
        where: str,
        vocabulary: Vocabulary,
    ) -> Atom:
        words = expr.items
        if not words or not all(isinstance(w, str) for w in words):
            self.fail(line, f"expected an atom of names like (predicate arg ...), got '{expr}'")
        head = str(words[0])
        if head == EQUALITY:
            predicate = EQUALITY
        else:
            found = self.declared.predicates.get(head.lower())
            if found is None:
                known = ", ".join(vocabulary.predicates) or "none"
                self.fail(line, f"unknown predicate '{head}' in {where}; known: {known}")
            predicate = found[0].name
        args: list[str] = []
        for word in words[1:]:
            assert isinstance(word, str)
            term = terms.get(word.lower())
            if term is None:
                if word.startswith("?"):
                    known = ", ".join(sorted(t for t, _ in terms.values() if t.startswith("?")))
                    self.fail(
                        line, f"unknown parameter '{word}' in {where}; known: {known or 'none'}"
                    )
                known = ", ".join(sorted(t for t, _ in terms.values() if not t.startswith("?")))
                self.fail(
                    line,
                    f"unknown constant '{word}' in {where}; known: {known or 'none'} "
                    "(declare it in (:constants ...))",
                )
            args.append(term[0])
        return Atom(predicate, tuple(args))


# --- problems ----------------------------------------------------------------------------------


def known_names(names: Iterable[str], most: int = 20) -> str:
    """A sorted listing for messages, cut after `most` names."""
    listing = sorted(set(names))
    if not listing:
        return "none"
    if len(listing) <= most:
        return ", ".join(listing)
    return f"{', '.join(listing[:most])}, ... ({len(listing) - most} more)"


class AtomReader:
    """Ground atoms from lists of names, resolved to the declared spelling (case-insensitively)
    and checked against the predicates and the objects' types.

    Lookup tables are built once. With `share`, each distinct atom is checked once and then
    shared, so a trajectory of thousands of states costs a dictionary lookup per repeated atom;
    without it (a problem's atoms are distinct), nothing is kept."""

    def __init__(
        self, path: Path, vocabulary: Vocabulary, objects: Mapping[str, str], share: bool = True
    ) -> None:
        self.path = path
        self.vocabulary = vocabulary
        self.objects = {name.lower(): (name, type_) for name, type_ in objects.items()}
        #: The same, also under each name's own spelling (found without lower-casing it).
        self.spelled = {**{obj[0]: obj for obj in self.objects.values()}, **self.objects}
        self.predicates = {name.lower(): p for name, p in vocabulary.predicates.items()}
        #: Per predicate, lower-cased and as spelled: its spelling, the object types each
        #: argument accepts, and the length of its atoms' lists (the arity + 1).
        signatures = {
            name.lower(): (name, accepts, len(accepts) + 1)
            for name in vocabulary.predicates
            for accepts in [vocabulary.accepted_types(name) or ()]
        }
        self.signatures = {**{s[0]: s for s in signatures.values()}, **signatures}
        self.cache: dict[object, Atom] | None = {} if share else None

    def object(self, word: str, line: int, where: str) -> tuple[str, str]:
        found = self.objects.get(word.lower())
        if found is None:
            known = known_names(n for n, _ in self.objects.values())
            raise InputError(self.path, line, f"unknown object '{word}' in {where}; known: {known}")
        return found

    def atom(self, expr: SList, line: int, where: str) -> Atom:
        """The atom a list of names stands for; an `InputError` on `line` when it is wrong."""
        cache = self.cache
        if cache is not None:
            key: object = expr.text if expr.text is not None else tuple(expr.items)
            found = cache.get(key)
            if found is not None:
                return found
        # The common case in a few dictionary lookups: a list of names on one line. Anything
        # unusual takes the long way, which says what is wrong.
        words: list[str] = expr.items  # type: ignore[assignment]  # when text is set
        signature = None
        if expr.text and words:
            head = words[0]
            signature = self.signatures.get(head) or self.signatures.get(head.lower())
        if signature is not None and len(words) == signature[2]:
            spelled, objects = self.spelled, self.objects
            names = []
            i = 1
            for accepted in signature[1]:
                word = words[i]
                obj = spelled.get(word) or objects.get(word.lower())
                if obj is None or obj[1] not in accepted:
                    break
                names.append(obj[0])
                i += 1
            else:
                atom = Atom(signature[0], tuple(names))
                if cache is not None:
                    cache[key] = atom
                return atom
        atom = self._check(expr, line, where)
        if cache is not None:
            cache[key] = atom
        return atom

    def facts(self, items: list[SExpr], lines: list[int], start: int, where: str) -> list[Atom]:
        """The atoms of `items[start:]`, a list of facts (an initial state): as `atom` reads
        each, with the common case inline; an `InputError` on the line of the first wrong one."""
        signatures, spelled, objects = self.signatures, self.spelled, self.objects
        out = []
        # (Index loops: faster here than zip, which matters at a million atoms.)
        for k, item in enumerate(items[start:], start):
            if type(item) is SList and item.text:
                words: list[str] = item.items  # type: ignore[assignment]  # text is set
                head = words[0] if words else ""
                signature = signatures.get(head) or signatures.get(head.lower())
                if signature is not None and len(words) == signature[2]:
                    names = []
                    i = 1
                    for accepted in signature[1]:
                        word = words[i]
                        obj = spelled.get(word) or objects.get(word.lower())
                        if obj is None or obj[1] not in accepted:
                            break
                        names.append(obj[0])
                        i += 1
                    else:
                        out.append(Atom(signature[0], tuple(names)))
                        continue
            # Anything else: said to be wrong, or read the long way.
            line = lines[k]
            if type(item) is not SList:
                self.fail(line, f"{where} may only list atoms, {_got(item)}")
            atom = self.atom(item, line, where)
            if atom.predicate == EQUALITY:
                self.fail(line, f"{where} may only list atoms, {_got(item)}")
            out.append(atom)
        return out

    def _check(self, expr: SList, line: int, where: str) -> Atom:
        words = expr.items
        if not words:
            self.fail(line, f"expected an atom like (predicate arg ...) in {where}, got '()'")
        if not all(isinstance(w, str) for w in words):
            self.fail(line, f"expected an atom of names in {where}, got '{expr}'")
        head = str(words[0])
        if head.startswith(":"):
            self.fail(line, f"expected an atom in {where}, {_got(expr)}")
        if head.lower() == "not":
            self.fail(line, f"{where} may only list atoms (what is true), got '{expr}'")
        if head == EQUALITY:
            if len(words) != 3:
                self.fail(line, f"equality takes two arguments, got '{expr}'")
            args = tuple(self.object(str(w), line, where)[0] for w in words[1:])
            return Atom(EQUALITY, args)
        predicate = self.predicates.get(head.lower())
        if predicate is None:
            known = known_names(self.vocabulary.predicates)
            self.fail(line, f"unknown predicate '{head}' in {where}; known: {known}")
        if len(words) - 1 != predicate.arity:
            self.fail(
                line,
                f"{expr}: '{predicate.name}' takes {predicate.arity} argument(s) "
                f"{predicate} in {where}",
            )
        names: list[str] = []
        for word, param, accepted in zip(
            words[1:], predicate.params, self.signatures[head.lower()][1], strict=True
        ):
            name, type_ = self.object(str(word), line, where)
            if type_ not in accepted:
                self.fail(
                    line,
                    f"{expr}: '{name}' is a {type_}, but '{predicate.name}' expects a "
                    f"{param.type} there in {where}",
                )
            names.append(name)
        return Atom(predicate.name, tuple(names))

    def fail(self, line: int, message: str) -> NoReturn:
        raise InputError(self.path, line, message)


class _ProblemReader(_Reader):
    kind = "problem"

    def __init__(self, path: Path, domain: Domain | None) -> None:
        super().__init__(path)
        self.domain = domain

    def read(self, text: str) -> Problem:
        top, name, _ = self.top(text, "problem")
        found: dict[str, SList] = {}
        for keyword, section in self.sections(top, _PROBLEM_SECTIONS):
            if keyword not in _PROBLEM_SECTIONS:
                self.fail(
                    section.line,
                    f"unexpected '({keyword} ...)' in a problem: expected "
                    f"{', '.join(_PROBLEM_SECTIONS)}",
                )
            if keyword in found:
                self.fail(
                    section.line,
                    f"a second ({keyword} ...) section (the first is on line "
                    f"{found[keyword].line})",
                )
            found[keyword] = section
        domain_name = self.domain_name(found.get(":domain"), top)
        requirements = (
            self.requirements(found[":requirements"]) if ":requirements" in found else set()
        )
        if self.domain is not None:
            requirements |= set(self.domain.declared_requirements)
        objects = self.objects(found.get(":objects"))
        for keyword in (":init", ":goal"):
            if keyword not in found:
                self.fail(
                    _last_line(top),
                    f"the problem has no ({keyword} ...) section: expected one"
                    + (" (it may be empty)" if keyword == ":init" else ""),
                )
        atoms = self.atoms(objects)
        init = self.init(found[":init"], atoms)
        goal = self.goal(found[":goal"], atoms, requirements)
        self.finish()
        try:
            return Problem(name, domain_name, objects, init, goal)
        except DemoplanError as exc:  # every check above has a line; this is a safety net
            self.fail(top.line, str(exc))

    def domain_name(self, section: SList | None, top: SList) -> str:
        if section is None:
            self.fail(top.line, "the problem has no (:domain NAME): expected it after the name")
        if len(section.items) != 2 or not isinstance(section.items[1], str):
            self.fail(section.line, f"expected (:domain NAME), got '{section}'")
        name = section.items[1]
        assert isinstance(name, str)
        if self.domain is not None and name.lower() != self.domain.name.lower():
            self.fail(section.line, f"problem is for domain '{name}', not '{self.domain.name}'")
        return self.domain.name if self.domain is not None else name

    def objects(self, section: SList | None) -> dict[str, str]:
        if section is None:
            return {}
        domain = self.domain
        types = {t.lower(): t for t in domain.vocabulary.types} if domain else {}
        constants = {c.lower(): (c, t) for c, t in domain.constants.items()} if domain else {}
        objects: dict[str, str] = {}
        lines: dict[str, int] = {}
        spelling: dict[str, str] = {}
        for name, type_, line, type_line in self.typed_list(
            section.items[1:], section.lines[1:], False, "object"
        ):
            self.name_ok(name, "object", line)
            key = name.lower()
            if key in lines:
                self.fail(line, f"object '{name}' is declared twice (first on line {lines[key]})")
            lines[key] = line
            if domain is not None:
                if type_.lower() == ROOT_TYPE:
                    type_ = ROOT_TYPE
                elif type_.lower() in types:
                    type_ = types[type_.lower()]
                else:
                    known = known_names(domain.vocabulary.types)
                    self.fail(
                        type_line, f"unknown type '{type_}' in object '{name}'; known: {known}"
                    )
                if key in constants:
                    constant, constant_type = constants[key]
                    if constant_type != type_:
                        self.fail(
                            line,
                            f"object '{name}' is a {type_} in the problem but a {constant_type} "
                            "constant in the domain",
                        )
                    name = constant
            spelling[key] = name
            objects[name] = type_
        return objects

    def atoms(self, objects: Mapping[str, str]) -> AtomReader | None:
        if self.domain is None:
            return None
        return AtomReader(
            self.path, self.domain.vocabulary, {**self.domain.constants, **objects}, share=False
        )

    def init(self, section: SList, atoms: AtomReader | None) -> frozenset[Atom]:
        if atoms is not None:
            return frozenset(atoms.facts(section.items, section.lines, 1, "the initial state"))
        read = self.plain_atom
        init = []
        for item, line in zip(section.items[1:], section.lines[1:], strict=True):
            if type(item) is not SList:
                self.fail(line, f"the initial state may only list atoms, {_got(item)}")
            atom = read(item, line, "the initial state")
            if atom.predicate == EQUALITY:
                self.fail(line, f"the initial state may only list atoms, {_got(item)}")
            init.append(atom)
        return frozenset(init)

    def plain_atom(self, item: SList, line: int, where: str = "") -> Atom:
        words = item.items
        if not words or not all(isinstance(w, str) for w in words) or item.head().startswith(":"):
            self.fail(line, f"expected an atom of names like (predicate arg ...), {_got(item)}")
        return Atom(str(words[0]), tuple(str(w) for w in words[1:]))

    def goal(
        self, section: SList, atoms: AtomReader | None, requirements: set[str]
    ) -> tuple[Literal, ...]:
        if len(section.items) > 2:
            self.fail(section.lines[2], "expected one goal formula: join the goals with (and ...)")
        if len(section.items) < 2:
            return ()
        literals: list[Literal] = []
        lines: dict[Atom, tuple[bool, int]] = {}
        formula = _Formula(self, "the goal", effect=False)
        for positive, item, line in formula.literals(section.items[1], section.lines[1]):
            if atoms is not None:
                atom = atoms.atom(item, line, "the goal")
            else:
                atom = self.plain_atom(item, line)
            lit = Literal(atom, positive)
            if atom.predicate == EQUALITY:
                if "equality" not in requirements:
                    self.fail(
                        line, "'(= ...)' needs :equality; add it to the domain's :requirements"
                    )
                if len(atom.args) != 2:
                    self.fail(line, f"equality takes two arguments, got '{item}'")
                same = atom.args[0].lower() == atom.args[1].lower()
                if same != positive:
                    why = (
                        "two different objects to be one"
                        if positive
                        else "an object to differ from itself"
                    )
                    self.fail(line, f"the goal can never hold: {lit} asks {why}")
            earlier = lines.get(atom)
            if earlier is not None and earlier[0] != positive:
                self.fail(
                    line,
                    f"the goal contradicts itself: it asks for {lit} here and for "
                    f"{lit.negate()} on line {earlier[1]}",
                )
            lines.setdefault(atom, (positive, line))
            literals.append(lit)
        return tuple(literals)
