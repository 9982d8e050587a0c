"""Sentences in, literals out: the inverse of `world.language`.

Every sentence the system prints about a literal is one it reads back: the reader enumerates the
literals over the objects (or an action's parameters) in question, says each with the
vocabulary's own templates, and looks the person's words up among those sentences. PDDL atoms
(`(at red_block A)`, `(not (empty A))`) are read too. A phrase that matches nothing is refused
with the closest sentences the reader knows.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from demoplan.errors import DemoplanError
from demoplan.world.language import NO_WORDS, Words, literal_sentence
from demoplan.world.model import Atom, Literal, Vocabulary, candidate_atoms

#: What may join two sentences: "and", a comma or a semicolon (also ", and").
_JOINER = re.compile(r"\s*(?:,\s*and\b|;\s*and\b|,|;|\band\b)\s*", re.IGNORECASE)
_ATOM = re.compile(r"^\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)$")
_NEGATED = re.compile(r"^\(\s*not\s+(\(.*\))\s*\)$", re.IGNORECASE)


class UnknownSentenceError(DemoplanError):
    """Words that say no known fact; carries the closest sentences the reader knows."""

    def __init__(self, text: str, suggestions: list[str], unknown_words: list[str]) -> None:
        self.text = text
        self.suggestions = tuple(suggestions)
        message = f"cannot read '{text}' as a fact"
        if unknown_words:
            message += f" (unknown: {', '.join(repr(w) for w in unknown_words)})"
        if suggestions:
            message += "; did you mean " + " or ".join(f"'{s}'" for s in suggestions)
        super().__init__(message + "?" if suggestions else message)


def normalise(text: str) -> str:
    """Case, spacing, quotes and a final full stop do not matter."""
    text = text.strip().strip("'\"").strip()
    text = re.sub(r"[.!]+$", "", text)
    return re.sub(r"\s+", " ", text).lower()


@dataclass
class SentenceReader:
    """Reads facts over `terms` (objects and/or `?variables` → type) of a vocabulary; objects
    that `words` describe ("the small red disc") read with those words or without them."""

    vocabulary: Vocabulary
    terms: Mapping[str, str]
    negative: bool = True
    equality: bool = False
    words: Words = field(default_factory=lambda: NO_WORDS)
    _index: dict[str, list[Literal]] = field(init=False, repr=False)
    _spelling: dict[str, str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._index = {}
        self._spelling = {}
        for atom in candidate_atoms(self.vocabulary, self.terms, equality=self.equality):
            for positive in (True, False) if self.negative else (True,):
                lit = Literal(atom, positive)
                plain = literal_sentence(lit, self.terms, self.vocabulary)
                described = literal_sentence(lit, self.terms, self.vocabulary, self.words)
                for text in dict.fromkeys((described, plain)):
                    key = normalise(text)
                    self._index.setdefault(key, []).append(lit)
                    self._spelling.setdefault(key, text)

    @property
    def sentences(self) -> list[str]:
        """Every sentence this reader understands, as the system prints it."""
        return sorted(self._spelling.values())

    def literal(self, text: str) -> Literal:
        """One fact, as a sentence or a PDDL atom."""
        stripped = text.strip()
        if stripped.startswith("("):
            return self._pddl(stripped)
        key = normalise(stripped)
        found = self._index.get(key)
        if not found:
            raise UnknownSentenceError(stripped, self.closest(key), self._unknown_words(key))
        if len(found) > 1:
            raise DemoplanError(
                f"'{stripped}' can mean {' or '.join(str(lit) for lit in found)}; "
                "write it as a PDDL atom to say which"
            )
        return found[0]

    def literals(self, text: str) -> tuple[Literal, ...]:
        """Facts joined by "and", commas or semicolons (or given one per line)."""
        result: list[Literal] = []
        for line in text.splitlines():
            if line.strip():
                result += self._clauses(line.strip())
        if not result:
            raise DemoplanError("no fact given: say what should be true, e.g. " + self._example())
        return tuple(dict.fromkeys(result))

    def closest(self, text: str, n: int = 3) -> list[str]:
        keys = difflib.get_close_matches(normalise(text), list(self._spelling), n=n, cutoff=0.5)
        return [self._spelling[k] for k in keys]

    def _clauses(self, line: str) -> list[Literal]:
        """Split a line at joiners where that leaves known sentences; a template that itself
        contains "and" still reads, because pieces are rejoined when only the whole is known."""
        atoms = self._pddl_list(line)
        if atoms is not None:
            return atoms
        pieces = _JOINER.split(line)
        joiners = _JOINER.findall(line)
        # best[i]: a reading of pieces[:i] as literals, or None.
        best: list[list[Literal] | None] = [[]] + [None] * len(pieces)
        for end in range(1, len(pieces) + 1):
            for start in range(end - 1, -1, -1):
                done = best[start]
                if done is None:
                    continue
                text = pieces[start]
                for k in range(start + 1, end):
                    text += joiners[k - 1] + pieces[k]
                if not text.strip():  # a joiner at the end, or two in a row
                    best[end] = done
                    break
                lit = self._known(text)
                if lit is not None:
                    best[end] = [*done, lit]
                    break
        reading = best[-1]
        if reading is not None:
            return reading
        # Some piece reads as nothing: `literal` raises for it, naming the closest sentences.
        unread = next(p for p in pieces if p.strip() and self._known(p) is None)
        return [self.literal(unread)]

    def _known(self, text: str) -> Literal | None:
        stripped = text.strip()
        if stripped.startswith("("):
            try:
                return self._pddl(stripped)
            except DemoplanError:
                return None
        found = self._index.get(normalise(stripped))
        return found[0] if found and len(found) == 1 else None

    def _pddl_list(self, line: str) -> list[Literal] | None:
        """PDDL atoms side by side (perhaps joined by "and"), or None when the line is not
        only that."""
        if not line.startswith("("):
            return None
        items, depth, start, outside = [], 0, 0, []
        for i, char in enumerate(line):
            if char == "(":
                depth += 1
                if depth == 1:
                    start = i
            elif char == ")":
                depth -= 1
                if depth == 0:
                    items.append(line[start : i + 1])
                elif depth < 0:
                    return None
            elif depth == 0:
                outside.append(char)
        rest = _JOINER.sub(" ", "".join(outside)).strip()
        if depth != 0 or rest:
            return None
        return [self._pddl(item) for item in items]

    def _pddl(self, text: str) -> Literal:
        negated = _NEGATED.match(text)
        if negated:
            return self._pddl(negated.group(1)).negate()
        match = _ATOM.match(text)
        if not match:
            raise DemoplanError(f"'{text}' is not a PDDL atom like (at red_block A)")
        name, args = match.group(1), tuple(match.group(2).split())
        predicates = {p.lower(): p for p in self.vocabulary.predicates}
        terms = {t.lower(): t for t in self.terms}
        atom = Atom(
            predicates.get(name.lower(), name), tuple(terms.get(a.lower(), a) for a in args)
        )
        self.vocabulary.check_atom(atom, self.terms)
        return Literal(atom, True)

    def _unknown_words(self, text: str) -> list[str]:
        known = {w for key in self._spelling for w in key.split()}
        return [w for w in text.split() if w not in known]

    def _example(self) -> str:
        positive = [s for s in self.sentences if " not " not in s]
        return f"'{positive[0]}'" if positive else "a fact"
