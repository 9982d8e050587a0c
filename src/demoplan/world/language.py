"""Atoms and literals as sentences a person without a planning background can read."""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

from demoplan.world.model import EQUALITY, ROOT_TYPE, Atom, Literal, Vocabulary, is_variable

if TYPE_CHECKING:
    from demoplan.world.task import Operator


#: Words that describe objects beyond their names (object → "small"): the sentences say "the
#: small red disc" where the name is `red_disc`. Names stay as they are: libraries refer to them.
Words = Mapping[str, str]
NO_WORDS: Words = MappingProxyType({})


def phrase(
    term: str, types: Mapping[str, str], vocabulary: Vocabulary, words: Words = NO_WORDS
) -> str:
    """ "the red block" (or, with `words`, "the small red block") for an object, "the block" /
    "zone ?to" for a variable.

    A variable reads as its type's lifted phrase; when several variables share that type the
    phrase keeps the variable's name so the sentences stay unambiguous.
    """
    type_name = types.get(term, ROOT_TYPE)
    typedef = vocabulary.types.get(type_name)
    if is_variable(term):
        template = typedef.lifted if typedef else "{name}"
        siblings = [t for t, ty in types.items() if is_variable(t) and ty == type_name]
        if len(siblings) > 1 and "{name}" not in template:
            template = f"{template} {{name}}"
        return template.format(name=term)
    template = typedef.phrase if typedef else "{name}"
    said = template.format(name=term.replace("_", " "))
    word = words.get(term)
    if word:
        said = f"the {word} {said[4:]}" if said.startswith("the ") else f"{word} {said}"
    return said


def sentence(
    atom: Atom, types: Mapping[str, str], vocabulary: Vocabulary, words: Words = NO_WORDS
) -> str:
    if atom.predicate == EQUALITY:
        left, right = (phrase(a, types, vocabulary, words) for a in atom.args)
        return f"{left} is the same as {right}"
    predicate = vocabulary.predicates.get(atom.predicate)
    if predicate is None:
        return str(atom)
    slots = {
        p.name: phrase(arg, types, vocabulary, words)
        for p, arg in zip(predicate.params, atom.args, strict=True)
    }
    return _capitalise_nothing(predicate.template.format(**slots))


def literal_sentence(
    lit: Literal, types: Mapping[str, str], vocabulary: Vocabulary, words: Words = NO_WORDS
) -> str:
    text = sentence(lit.atom, types, vocabulary, words)
    return text if lit.positive else negate(text)


def negate(text: str) -> str:
    """ "the block is on zone A" → "the block is not on zone A"."""
    for verb in (" is ", " are ", " has ", " can "):
        if verb in text:
            return text.replace(verb, f"{verb}not ", 1)
    return f"it is not the case that {text}"


def no_longer(text: str) -> str:
    """ "zone A is empty" → "zone A is no longer empty"."""
    for verb in (" is ", " are ", " has ", " can "):
        if verb in text:
            return text.replace(verb, f"{verb}no longer ", 1)
    return f"it is no longer the case that {text}"


def quote_list(items: list[str]) -> str:
    quoted = [f"'{i}'" for i in items]
    if len(quoted) <= 1:
        return "".join(quoted)
    return ", ".join(quoted[:-1]) + " and " + quoted[-1]


def _capitalise_nothing(text: str) -> str:
    # Sentences are embedded in others ("moveObject needs '...'"), so they keep lower case and
    # collapse the double spaces an empty template slot can leave.
    return re.sub(r"\s+", " ", text).strip()


def operator_sentences(
    op: Operator, vocabulary: Vocabulary, objects: Mapping[str, str]
) -> tuple[list[str], list[str]]:
    """The operator's preconditions and effects as sentences, positive facts first."""
    terms = {**objects, **op.param_types()}

    def order(lit: Literal) -> tuple[bool, bool, Atom]:
        return (not lit.positive, lit.is_equality, lit.atom)

    pre = [literal_sentence(lit, terms, vocabulary) for lit in sorted(op.preconditions, key=order)]
    eff = [literal_sentence(lit, terms, vocabulary) for lit in sorted(op.effects(), key=order)]
    return pre, eff
