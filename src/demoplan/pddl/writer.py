"""Domains and problems as PDDL text.

Requirements are derived from what the model uses: `:typing` when there are types,
`:negative-preconditions` and `:equality` only when a precondition or goal needs them, so the
files load in planners that support plain STRIPS.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping

from demoplan.world.model import ROOT_TYPE, Literal, Vocabulary
from demoplan.world.task import Domain, Operator, Problem


def requirements(domain: Domain, problem: Problem | None = None) -> list[str]:
    literals = [lit for op in domain.operators for lit in op.preconditions]
    if problem is not None:
        literals += list(problem.goal)
    reqs = [":strips"]
    if domain.vocabulary.types:
        reqs.append(":typing")
    if any(not lit.positive and not lit.is_equality for lit in literals):
        reqs.append(":negative-preconditions")
    if any(lit.is_equality for lit in literals):
        reqs.append(":equality")
    return reqs


def domain_to_pddl(domain: Domain, problem: Problem | None = None) -> str:
    """The domain's text. Pass the problem too when its goal has negative literals, so the
    domain declares `:negative-preconditions` for it."""
    vocab = domain.vocabulary
    lines = [f"(define (domain {domain.name})"]
    lines.append(f"  (:requirements {' '.join(requirements(domain, problem))})")
    if vocab.types:
        lines.append(f"  (:types {_types(vocab)})")
    if domain.constants:
        lines.append(f"  (:constants {_typed_names(domain.constants, bool(vocab.types))})")
    if vocab.predicates:
        lines.append("  (:predicates")
        for p in vocab.predicates.values():
            params = " ".join(_typed(f"?{x.name}", x.type, bool(vocab.types)) for x in p.params)
            lines.append(f"    ({' '.join(filter(None, [p.name, params]))})")
        lines.append("  )")
    for op in domain.operators:
        lines.extend(_operator(op, bool(vocab.types)))
    lines.append(")")
    return "\n".join(lines) + "\n"


def operator_to_pddl(op: Operator, typed: bool = True) -> str:
    return "\n".join(line[2:] for line in _operator(op, typed)) + "\n"


def problem_to_pddl(problem: Problem, domain: Domain) -> str:
    typed = bool(domain.vocabulary.types)
    objects = {o: t for o, t in problem.objects.items() if o not in domain.constants}
    lines = [f"(define (problem {problem.name})", f"  (:domain {domain.name})"]
    if objects:
        lines.append(f"  (:objects {_typed_names(objects, typed)})")
    lines.append("  (:init")
    lines.extend(f"    {atom}" for atom in sorted(problem.init))
    lines.append("  )")
    lines.append(f"  (:goal {_conjunction(problem.goal, '    ')})")
    lines.append(")")
    return "\n".join(lines) + "\n"


def _operator(op: Operator, typed: bool) -> list[str]:
    params = " ".join(_typed(p.variable, p.type, typed) for p in op.params)
    effects = [Literal(a, True) for a in sorted(op.add)]
    effects += [Literal(a, False) for a in sorted(op.delete)]
    return [
        f"  (:action {op.name}",
        f"    :parameters ({params})",
        f"    :precondition {_conjunction(_ordered(op.preconditions), '      ')}",
        f"    :effect {_conjunction(effects, '      ')}",
        "  )",
    ]


def _ordered(literals: Iterable[Literal]) -> list[Literal]:
    # Positive literals first: they are what the user reads as "needs", the rest as "must not".
    return sorted(literals, key=lambda lit: (not lit.positive, lit.is_equality, lit.atom))


def _conjunction(literals: Iterable[Literal], indent: str) -> str:
    items = [str(lit) for lit in literals]
    if not items:
        return "(and)"
    if len(items) == 1:
        return items[0]
    return "(and\n" + "\n".join(indent + i for i in items) + ")"


def _typed(name: str, type_: str, typed: bool) -> str:
    return f"{name} - {type_}" if typed else name


def _typed_names(names: Mapping[str, str], typed: bool) -> str:
    if not typed:
        return " ".join(sorted(names))
    by_type: dict[str, list[str]] = defaultdict(list)
    for name, type_ in names.items():
        by_type[type_].append(name)
    return " ".join(f"{' '.join(sorted(ns))} - {t}" for t, ns in sorted(by_type.items()))


def _types(vocab: Vocabulary) -> str:
    by_parent: dict[str, list[str]] = defaultdict(list)
    for t in vocab.types.values():
        by_parent[t.parent].append(t.name)
    groups = []
    for parent in sorted(by_parent, key=lambda p: (p != ROOT_TYPE, p)):
        groups.append(f"{' '.join(by_parent[parent])} - {parent}")
    return " ".join(groups)
