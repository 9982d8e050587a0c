"""Reading PDDL domains and problems (the STRIPS fragment with typing, negative preconditions and
equality) with the `pddl` package, into the project's values.

Syntax errors become `InputError("file", line, "expected ...")`; constructs outside the
fragment are refused by name, on the line they appear.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

from demoplan.errors import DemoplanError, InputError, UnknownNameError
from demoplan.pddl.sexpr import SList, Symbol, parse_sexprs
from demoplan.world.model import (
    EQUALITY,
    ROOT_TYPE,
    Atom,
    Literal,
    Param,
    Predicate,
    TypeDef,
    Vocabulary,
)
from demoplan.world.task import Domain, Operator, Problem, Task

T = TypeVar("T")
SUPPORTED_REQUIREMENTS = frozenset({"strips", "typing", "negative-preconditions", "equality"})


def read_domain(path: str | Path, language: Vocabulary | None = None) -> Domain:
    """Read a domain file. `language` supplies sentence templates and type phrases for
    predicates and types of the same name and signature (e.g. the work cell's)."""
    path = Path(path)
    return _read_domain(read_text(path), path, language)


def read_problem(path: str | Path, domain: Domain) -> Problem:
    path = Path(path)
    text = read_text(path)
    problem = _read_problem(text, path)
    if problem.domain.lower() != domain.name.lower():
        line = _line_of(text, problem.domain)
        raise InputError(
            path, line, f"problem is for domain '{problem.domain}', not '{domain.name}'"
        )
    return problem


def read_domain_text(text: str, name: str = "<domain>") -> Domain:
    """Parse domain text (writes nothing to disk): used by round-trip checks."""
    return _read_domain(text, Path(name), None)


def read_problem_text(text: str, name: str = "<problem>") -> Problem:
    return _read_problem(text, Path(name))


def _read_domain(text: str, path: Path, language: Vocabulary | None) -> Domain:
    from pddl.parser.domain import DomainTransformer

    body, order = _skeleton_bodies_and_order(text, path)
    tree = _parse(lambda: _grammar("domain").parse(body), path, text)
    parsed = _parse(lambda: DomainTransformer().transform(tree), path, text)
    return _convert(lambda: _domain(parsed, language, order), path, text)


def _read_problem(text: str, path: Path) -> Problem:
    from pddl.parser.problem import ProblemTransformer

    tree = _parse(lambda: _grammar("problem").parse(text), path, text)
    parsed = _parse(lambda: ProblemTransformer().transform(tree), path, text)
    return _convert(lambda: _problem(parsed), path, text)


@cache
def _grammar(start: str) -> Any:
    """The `pddl` package's grammar, compiled once. Its transformers keep state between parses
    (declared constants, requirements), so each parse gets a fresh one."""
    from lark import Lark
    from pddl.parser import GRAMMAR_FILE, PARSERS_DIRECTORY

    return Lark(
        GRAMMAR_FILE.read_text(), parser="lalr", import_paths=[PARSERS_DIRECTORY], start=start
    )


@dataclass(frozen=True)
class _SourceOrder:
    """The order predicates and actions appear in the file (the parser returns sets)."""

    predicates: tuple[str, ...] = ()
    actions: tuple[str, ...] = ()

    def rank(self, names: tuple[str, ...], name: str) -> int:
        lowered = [n.lower() for n in names]
        return lowered.index(name.lower()) if name.lower() in lowered else len(lowered)


def _skeleton_bodies_and_order(text: str, path: Path) -> tuple[str, _SourceOrder]:
    """Give actions without `:precondition` or `:effect` (learning skeletons declare only
    `:parameters`) an empty one, which the parser needs, and note the source order.

    Insertions stay on the lines they are made on, so errors still point at the user's lines."""
    try:
        exprs = parse_sexprs(text, path)
    except InputError:
        return text, _SourceOrder()  # the PDDL parser reports it, with what it expected
    inserts: list[tuple[int, int, str]] = []
    predicates: list[str] = []
    actions: list[str] = []
    lines: dict[tuple[str, str], int] = {}
    for expr in exprs:
        for item in expr.items if isinstance(expr, SList) else ():
            if not isinstance(item, SList):
                continue
            if item.head() == ":predicates":
                for declared in item.items[1:]:
                    if isinstance(declared, SList):
                        _once(declared.head(), "predicate", declared.line, predicates, lines, path)
            if item.head() != ":action":
                continue
            words = [x.text.lower() if isinstance(x, Symbol) else "" for x in item.items]
            if len(words) > 1:
                _once(words[1], "action", item.line, actions, lines, path)
            if ":precondition" not in words:
                at = _after_parameters(item, words)
                inserts.append((at, 0, " :precondition (and)"))
            if ":effect" not in words:
                inserts.append((item.end, 1, " :effect (and)"))
    # From the end backwards, so earlier offsets stay valid; at one offset the effect goes last.
    for offset, _, insert in sorted(inserts, reverse=True):
        text = text[:offset] + insert + text[offset:]
    return text, _SourceOrder(tuple(predicates), tuple(actions))


def _once(
    name: str, kind: str, line: int, seen: list[str], lines: dict[tuple[str, str], int], path: Path
) -> None:
    if name in seen:
        first = lines[(kind, name)]
        raise InputError(path, line, f"{kind} '{name}' is declared twice (first on line {first})")
    seen.append(name)
    lines[(kind, name)] = line


def _after_parameters(action: SList, words: list[str]) -> int:
    if ":parameters" in words:
        i = words.index(":parameters") + 1
        if i < len(action.items) and isinstance(action.items[i], SList):
            return action.items[i].end + 1  # type: ignore[union-attr]
    return action.end


class _Unsupported(Exception):
    def __init__(self, what: str, near: str) -> None:
        super().__init__(what)
        self.what = what
        self.near = near


def read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, None, "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read it: {exc}") from None


def _parse(parse: Callable[[], T], path: Path, text: str) -> T:
    import lark

    limit = getattr(sys, "tracebacklimit", None)
    try:
        return parse()
    except lark.exceptions.UnexpectedInput as exc:
        raise InputError(path, exc.line if exc.line > 0 else None, _expected(exc, text)) from None
    except lark.exceptions.VisitError as exc:
        raise _semantic_error(exc.orig_exc, path, text) from None
    except (ValueError, TypeError, AssertionError, KeyError, AttributeError) as exc:
        raise _semantic_error(exc, path, text) from None
    except Exception as exc:
        from pddl.exceptions import PDDLError

        if isinstance(exc, PDDLError):
            raise _semantic_error(exc, path, text) from None
        raise
    finally:
        # The `pddl` package lowers the traceback limit while parsing and may not restore it.
        if limit is None:
            if hasattr(sys, "tracebacklimit"):
                del sys.tracebacklimit
        else:
            sys.tracebacklimit = limit


def _semantic_error(exc: BaseException, path: Path, text: str) -> InputError:
    """A parse that failed on meaning, not syntax: find the line the message points at."""
    message = str(exc)
    missing = re.search(r":([\w-]+) not found", message)
    if missing and missing.group(1) in _CONSTRUCTS:
        requirement, keyword = missing.group(1), _CONSTRUCTS[missing.group(1)]
        line = _line_of_construct(text, keyword)
        if requirement in SUPPORTED_REQUIREMENTS:
            return InputError(
                path,
                line,
                f"'({keyword} ...)' needs :{requirement}; add it to the domain's :requirements",
            )
        return InputError(
            path,
            line,
            f"'({keyword} ...)' needs :{requirement}, which demoplan does not support; "
            "use a conjunction of literals",
        )
    return InputError(path, _line_of(text, message), _clean(message))


def _convert(convert: Callable[[], T], path: Path, text: str) -> T:
    try:
        return convert()
    except _Unsupported as exc:
        raise InputError(path, _line_of(text, exc.near), exc.what) from None
    except DemoplanError as exc:
        raise InputError(path, _line_of(text, str(exc)), str(exc)) from None


_CONSTRUCTS = {
    "disjunctive-preconditions": "or",
    "existential-preconditions": "exists",
    "universal-preconditions": "forall",
    "conditional-effects": "when",
    "equality": "=",
    "negative-preconditions": "not",
}


def _line_of_construct(text: str, keyword: str) -> int | None:
    for number, line in enumerate(text.splitlines(), 1):
        if re.search(rf"\(\s*{re.escape(keyword)}[\s(]", line, re.IGNORECASE):
            return number
    return None


def _expected(exc: Any, text: str) -> str:
    expected = sorted(getattr(exc, "expected", None) or getattr(exc, "allowed", None) or [])
    names = [_token_name(e) for e in expected][:8]
    token = getattr(exc, "token", None)
    if token is not None and getattr(token, "type", "") == "$END":
        return "unexpected end of file" + (
            f"; expected {' or '.join(_token_name(e) for e in expected[:8])}" if expected else ""
        )
    elif token is not None:
        found = f"'{token}'"
    else:
        char = getattr(exc, "char", "")
        found = f"'{char}'" if char else "this"
    listing = f"; expected {' or '.join(names)}" if names else ""
    return f"unexpected {found} at column {exc.column}{listing}"


_TOKEN_NAMES = {"LPAR": "'('", "RPAR": "')'", "NAME": "a name", "VARIABLE": "a ?variable"}


def _token_name(name: str) -> str:
    if name in _TOKEN_NAMES:
        return _TOKEN_NAMES[name]
    return name.lower().replace("_", "-")


def _clean(message: str) -> str:
    return re.sub(r"\s+", " ", message).strip() or "malformed PDDL"


def _line_of(text: str, message: str) -> int | None:
    """The line a message points at: an atom it quotes, else the first name it mentions;
    comments are not searched."""
    lines = [line.split(";", 1)[0] for line in text.splitlines()]
    for atom in re.findall(r"\(([^()\s]+)((?:\s+[^()\s]+)*)\)", message):
        words = [atom[0], *atom[1].split()]
        pattern = r"\(\s*" + r"\s+".join(re.escape(w) for w in words) + r"\s*\)"
        for number, line in enumerate(lines, 1):
            if re.search(pattern, line, re.IGNORECASE):
                return number
    for name in re.findall(r"'([^']+)'|\b(\w[\w\-]*)\b", message):
        word = name[0] or name[1]
        if len(word) < 2 or word.lower() in {"the", "is", "not", "of", "a", "an", "and"}:
            continue
        for number, line in enumerate(lines, 1):
            if re.search(rf"(?<![\w\-?]){re.escape(word)}(?![\w\-])", line, re.IGNORECASE):
                return number
    return None


def _tag(type_tags: Iterable[str]) -> str:
    tags = sorted(type_tags)
    if len(tags) > 1:
        raise _Unsupported(f"'either' types are not supported ({' '.join(tags)})", tags[0])
    return tags[0] if tags else ROOT_TYPE


def _domain(parsed: Any, language: Vocabulary | None, order: _SourceOrder) -> Domain:
    allowed = SUPPORTED_REQUIREMENTS
    reqs = {str(r).lstrip(":") for r in parsed.requirements}
    extra = sorted(reqs - allowed)
    if extra:
        raise _Unsupported(
            f"requirement :{extra[0]} is not supported; demoplan handles "
            f"{' '.join(':' + r for r in sorted(allowed))}",
            extra[0],
        )
    if parsed.derived_predicates or parsed.functions:
        raise _Unsupported("derived predicates and functions are not supported", "derived")
    types = []
    for name, parent in parsed.types.items():
        if str(name) == ROOT_TYPE:
            continue
        known = language.types.get(str(name)) if language else None
        parent_name = str(parent) if parent else ROOT_TYPE
        types.append(
            TypeDef(str(name), parent_name, known.phrase, known.lifted)
            if known
            else TypeDef(str(name), parent_name)
        )
    predicates = []
    for p in sorted(parsed.predicates, key=lambda p: order.rank(order.predicates, str(p.name))):
        params = tuple(Param(str(t.name), _tag(t.type_tags)) for t in p.terms)
        known_p = language.predicates.get(str(p.name)) if language else None
        if known_p and [x.type for x in known_p.params] == [x.type for x in params]:
            predicates.append(Predicate(str(p.name), known_p.params, known_p.template))
        else:
            predicates.append(Predicate(str(p.name), params))
    vocab = Vocabulary.of(types, predicates)
    constants = {str(c.name): _tag(c.type_tags) for c in parsed.constants}
    operators = tuple(_action(a) for a in parsed.actions)
    operators = tuple(sorted(operators, key=lambda o: order.rank(order.actions, o.name)))
    return Domain(str(parsed.name), vocab, operators, constants, frozenset(reqs))


def _action(action: Any) -> Operator:
    params = tuple(Param(str(v.name), _tag(v.type_tags)) for v in action.parameters)
    name = str(action.name)
    pre = _conjuncts(action.precondition, name, "precondition")
    effects = _conjuncts(action.effect, name, "effect")
    for lit in effects:
        if lit.is_equality:
            raise _Unsupported(f"action '{name}' has an equality in its effect", name)
    return Operator(
        name,
        params,
        frozenset(pre),
        frozenset(lit.atom for lit in effects if lit.positive),
        frozenset(lit.atom for lit in effects if not lit.positive),
    )


def _conjuncts(formula: Any, action: str, part: str) -> list[Literal]:
    from pddl.logic.base import And, Not
    from pddl.logic.predicates import EqualTo, Predicate

    if formula is None:
        return []
    items = list(formula.operands) if isinstance(formula, And) else [formula]
    literals = []
    for item in items:
        positive = True
        if isinstance(item, Not):
            positive, item = False, item.argument
        if isinstance(item, Predicate):
            literals.append(
                Literal(Atom(str(item.name), tuple(_term(t) for t in item.terms)), positive)
            )
        elif isinstance(item, EqualTo):
            atom = Atom(EQUALITY, (_term(item.left), _term(item.right)))
            literals.append(Literal(atom, positive))
        else:
            kind = type(item).__name__
            raise _Unsupported(
                f"the {part} of action '{action}' uses {kind}; only a conjunction of "
                "literals is supported",
                action,
            )
    return literals


def _term(term: Any) -> str:
    from pddl.logic.terms import Variable

    return f"?{term.name}" if isinstance(term, Variable) else str(term.name)


def _problem(parsed: Any) -> Problem:
    from pddl.logic.predicates import Predicate

    objects = {str(o.name): _tag(o.type_tags) for o in parsed.objects}
    init = []
    for fact in parsed.init:
        if not isinstance(fact, Predicate):
            raise _Unsupported("the initial state may only list atoms", "init")
        init.append(Atom(str(fact.name), tuple(_term(t) for t in fact.terms)))
    goal = _conjuncts(parsed.goal, "goal", "goal")
    domain_name = str(parsed.domain_name) if parsed.domain_name else ""
    return Problem(str(parsed.name), domain_name, objects, frozenset(init), tuple(goal))


def read_task(
    domain_path: str | Path, problem_path: str | Path, language: Vocabulary | None = None
) -> Task:
    """Read a domain and a problem and check them against each other; a problem naming
    unknown objects or predicates is reported on its line, with the known names."""
    domain = read_domain(domain_path, language)
    problem = read_problem(problem_path, domain)
    try:
        return Task(domain, problem)
    except DemoplanError as exc:
        text = read_text(Path(problem_path))
        near = exc.name if isinstance(exc, UnknownNameError) else str(exc)
        raise InputError(problem_path, _line_of(text, f"'{near}'"), str(exc)) from None
