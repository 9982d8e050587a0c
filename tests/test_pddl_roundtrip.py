"""PDDL written by demoplan reads back to the same model, and loads in other tools.

Over the corpus domains (tests/data/ipc), problems generated for them, and domains demoplan
learns (from random walks, and the work cell learned from one demonstration with negative
preconditions, inequality and a constant): `domain_to_pddl`/`problem_to_pddl` →
`read_domain_text`/`read_problem_text` gives the same operators, constants, types and
predicates; every written file parses with unified-planning and with the `pddl` package; and
the declared requirements are exactly the ones the model needs.
"""

from __future__ import annotations

import random
import re
from pathlib import Path
from typing import Any

import pytest

import ipc_corpus as corpus
from demoplan.induction import Demonstration, Policy, learn_domain, learn_operator
from demoplan.pddl import domain_to_pddl, problem_to_pddl, read_domain_text, read_problem_text
from demoplan.world import (
    Atom,
    Domain,
    Problem,
    State,
    cell_vocabulary,
    neg,
    pos,
)

DOMAINS = corpus.DOMAINS


def structure(domain: Domain) -> dict[str, Any]:
    """What a domain says, without sentence templates (which PDDL does not carry)."""
    vocab = domain.vocabulary
    return {
        "name": domain.name,
        "types": {t.name: t.parent for t in vocab.types.values()},
        "predicates": {
            p.name: tuple((x.name, x.type) for x in p.params) for p in vocab.predicates.values()
        },
        "constants": dict(domain.constants),
        "operators": {o.name: o for o in domain.operators},
    }


def problem_structure(problem: Problem) -> dict[str, Any]:
    return {
        "name": problem.name,
        "domain": problem.domain,
        "objects": dict(problem.objects),
        "init": problem.init,
        "goal": sorted(problem.goal),
    }


def requirements(text: str) -> set[str]:
    match = re.search(r"\(:requirements([^)]*)\)", text)
    assert match, text
    return set(match.group(1).split())


def declared_types(text: str) -> list[str]:
    """The type names a domain declares (left of each `- parent`), not the parents."""
    match = re.search(r"\(:types([^)]*)\)", text)
    if not match:
        return []
    words = match.group(1).split()
    parents = {i + 1 for i, w in enumerate(words) if w == "-"}
    return [w for i, w in enumerate(words) if w != "-" and i not in parents]


def needed_requirements(domain: Domain, problem: Problem | None = None) -> set[str]:
    literals = [lit for op in domain.operators for lit in op.preconditions]
    literals += list(problem.goal) if problem else []
    needed = {":strips"}
    if domain.vocabulary.types:
        needed.add(":typing")
    if any(not lit.positive and not lit.is_equality for lit in literals):
        needed.add(":negative-preconditions")
    if any(lit.is_equality for lit in literals):
        needed.add(":equality")
    return needed


def check_domain_text(domain: Domain, text: str, problem: Problem | None = None) -> None:
    assert structure(read_domain_text(text)) == structure(domain)
    assert requirements(text) == needed_requirements(domain, problem)
    assert "object" not in declared_types(text)


def parse_with_other_tools(domain_file: Path, problem_file: Path | None = None) -> None:
    import pddl
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None
    parsed = pddl.parse_domain(domain_file)
    if problem_file is None:
        PDDLReader().parse_problem(str(domain_file))
        return
    problem = pddl.parse_problem(problem_file)
    assert str(problem.domain_name) == str(parsed.name)
    up_problem = PDDLReader().parse_problem(str(domain_file), str(problem_file))
    assert len(up_problem.all_objects) == len(problem.objects) + len(parsed.constants)


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.write_text(text)
    return path


# --- the corpus --------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["domain", "skeleton"])
@pytest.mark.parametrize("name", DOMAINS)
def test_corpus_domains_round_trip(name: str, kind: str, tmp_path: Path) -> None:
    domain = corpus.true_domain(name) if kind == "domain" else corpus.skeleton(name)
    text = domain_to_pddl(domain)
    check_domain_text(domain, text)
    assert ":negative-preconditions" not in text
    assert ":equality" not in text
    parse_with_other_tools(write(tmp_path, "domain.pddl", text))


@pytest.mark.parametrize("name", DOMAINS)
def test_generated_problems_round_trip(name: str, tmp_path: Path) -> None:
    domain = corpus.true_domain(name)
    domain_file = write(tmp_path, "domain.pddl", domain_to_pddl(domain))
    rng = random.Random(f"roundtrip-{name}")
    for i in range(1, 3):
        problem = corpus.random_problem(name, rng, i)
        text = problem_to_pddl(problem, domain)
        assert problem_structure(read_problem_text(text)) == problem_structure(problem)
        parse_with_other_tools(domain_file, write(tmp_path, f"p{i}.pddl", text))


def test_a_negative_goal_makes_the_domain_declare_negative_preconditions(tmp_path: Path) -> None:
    domain = corpus.true_domain("cell")
    base = corpus.random_problem("cell", random.Random("negative-goal"))
    problem = Problem(
        base.name, base.domain, base.objects, base.init, (*base.goal, neg("empty", "z1"))
    )
    text = domain_to_pddl(domain, problem)
    check_domain_text(domain, text, problem)
    assert ":negative-preconditions" in requirements(text)
    assert ":negative-preconditions" not in requirements(domain_to_pddl(domain))
    problem_text = problem_to_pddl(problem, domain)
    assert problem_structure(read_problem_text(problem_text)) == problem_structure(problem)
    parse_with_other_tools(
        write(tmp_path, "domain.pddl", text), write(tmp_path, "p.pddl", problem_text)
    )


# --- learned domains ---------------------------------------------------------------------------


LEARNING_VARIANTS = {
    "plain": (),
    "negative": (":negative-preconditions",),
    "negative+equality": (":negative-preconditions", ":equality"),
}


@pytest.mark.parametrize("variant", LEARNING_VARIANTS)
@pytest.mark.parametrize("name", DOMAINS)
def test_domains_learned_from_walks_round_trip(name: str, variant: str, tmp_path: Path) -> None:
    requirements_ = LEARNING_VARIANTS[variant]
    skeleton = (
        corpus.skeleton_variant(name, *requirements_) if requirements_ else corpus.skeleton(name)
    )
    walks = corpus.walks(name, random.Random(f"roundtrip-learn-{name}"), 3, 30)
    demos = [d for w in walks for d in corpus.demonstrations(w)]
    learned = learn_domain(skeleton, demos).domain
    text = domain_to_pddl(learned)
    check_domain_text(learned, text)
    negatives = any(
        not lit.positive and not lit.is_equality
        for op in learned.operators
        for lit in op.preconditions
    )
    assert negatives == bool(requirements_)
    domain_file = write(tmp_path, "domain.pddl", text)
    problem_text = problem_to_pddl(walks[0].task.problem, learned)
    parse_with_other_tools(domain_file, write(tmp_path, "p.pddl", problem_text))


def _cell_scene() -> tuple[dict[str, str], State, State]:
    """The red block moved from zone D to the empty zone A; the blue block stays on B."""
    objects = {
        "red_block": "block",
        "blue_block": "block",
        "A": "zone",
        "B": "zone",
        "D": "zone",
    }
    common = {
        Atom("red", ("red_block",)),
        Atom("blue", ("blue_block",)),
        Atom("at", ("blue_block", "B")),
        Atom("clear", ("red_block",)),
        Atom("clear", ("blue_block",)),
    }
    before = frozenset({*common, Atom("at", ("red_block", "D")), Atom("empty", ("A",))})
    after = frozenset({*common, Atom("at", ("red_block", "A")), Atom("empty", ("D",))})
    return objects, before, after


def _cell_demo() -> Demonstration:
    objects, before, after = _cell_scene()
    return Demonstration(
        "moveObject",
        (("obj", "red_block"), ("from", "D"), ("to", "A")),
        objects,
        before,
        after,
        manipulated="obj",
    )


CELL_LEARNING = {
    "conservative": {"policy": Policy.CONSERVATIVE},
    "conservative-from-constant": {"policy": Policy.CONSERVATIVE, "lift": ("obj", "to")},
    "changed": {"policy": Policy.CHANGED},
}


@pytest.mark.parametrize("how", CELL_LEARNING)
def test_the_cell_learned_from_one_demonstration_round_trips(how: str, tmp_path: Path) -> None:
    vocab = cell_vocabulary()
    learned = learn_operator(
        [_cell_demo()], vocab, negative_preconditions=True, equality=True, **CELL_LEARNING[how]
    )
    domain = Domain("cell", vocab, (learned.operator,), learned.constants)
    op = learned.operator
    if how.startswith("conservative"):
        assert neg("held", "?obj") in op.preconditions
        assert neg("blue", "?obj") in op.preconditions
    if how == "conservative":
        assert neg("=", "?from", "?to") in op.preconditions
    if how == "conservative-from-constant":
        assert dict(domain.constants) == {"D": "zone"}
        assert pos("at", "?obj", "D") in op.preconditions
    text = domain_to_pddl(domain)
    check_domain_text(domain, text)
    if how == "conservative":
        assert {":negative-preconditions", ":equality"} <= requirements(text)
    if how == "changed":
        assert requirements(text) == {":strips", ":typing"}

    objects, before, _ = _cell_scene()
    problem = Problem(
        "move-red", "cell", objects, before, (pos("at", "red_block", "A"), neg("empty", "A"))
    )
    domain_file = write(tmp_path, "domain.pddl", domain_to_pddl(domain, problem))
    check_domain_text(domain, domain_file.read_text(), problem)
    problem_text = problem_to_pddl(problem, domain)
    back = read_problem_text(problem_text)
    expected = problem_structure(problem)
    # Objects that are domain constants are declared by the domain, not the problem.
    expected["objects"] = {o: t for o, t in objects.items() if o not in domain.constants}
    assert problem_structure(back) == expected
    parse_with_other_tools(domain_file, write(tmp_path, "p.pddl", problem_text))


def test_the_cell_vocabulary_round_trips_without_its_sentences() -> None:
    domain = Domain("cell", cell_vocabulary(), ())
    back = read_domain_text(domain_to_pddl(domain))
    assert structure(back) == structure(domain)
    assert back.vocabulary != domain.vocabulary  # the templates and phrases are not in PDDL


# --- known reader limitations ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["blocksworld", "logistics"])
def test_reading_keeps_the_order_of_actions_and_predicates(name: str) -> None:
    domain = corpus.true_domain(name)
    text = corpus.domain_path(name).read_text()
    in_file = re.findall(r"\(:action\s+([\w-]+)", text)
    assert [o.name for o in domain.operators] == in_file
    block = text[text.index("(:predicates") : text.index("(:action")]
    assert list(domain.vocabulary.predicates) == re.findall(r"\(([\w-]+)\s*[?)]", block)


def test_parameter_only_skeletons_read_like_empty_bodies() -> None:
    """The corpus skeletons declare `:parameters` only; spelling out the empty precondition and
    effect reads the same."""
    for name in DOMAINS:
        text = corpus.skeleton_path(name).read_text()
        assert ":precondition" not in text and ":effect" not in text
        spelled = re.sub(r"(:parameters \([^)]*\))", r"\1 :precondition (and) :effect (and)", text)
        assert structure(read_domain_text(spelled)) == structure(corpus.skeleton(name))


HALF_BODIES = {
    "effect-only": ":parameters (?b - block) :effect (and)",
    "precondition-only": ":parameters (?b - block) :precondition (clear ?b)",
}


@pytest.mark.parametrize("body", HALF_BODIES)
def test_an_action_may_omit_its_precondition_or_its_effect(body: str) -> None:
    text = (
        "(define (domain t) (:requirements :strips :typing) (:types block)\n"
        "  (:predicates (clear ?b - block))\n"
        f"  (:action a {HALF_BODIES[body]}))\n"
    )
    (op,) = read_domain_text(text).operators
    assert op.add == op.delete == frozenset()


def test_a_syntax_error_leaves_tracebacks_alone(tmp_path: Path) -> None:
    import sys

    from demoplan.errors import InputError
    from demoplan.pddl import read_domain

    had, before = hasattr(sys, "tracebacklimit"), getattr(sys, "tracebacklimit", None)
    path = write(tmp_path, "broken.pddl", "(define (domain t) (:predicates (p))")
    try:
        if had:  # the default: no limit set (an earlier failed parse may have left one)
            del sys.tracebacklimit
        with pytest.raises(InputError):
            read_domain(path)
        assert getattr(sys, "tracebacklimit", None) is None
    finally:
        if had:
            sys.tracebacklimit = before
        elif hasattr(sys, "tracebacklimit"):
            del sys.tracebacklimit
