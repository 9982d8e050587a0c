"""JSON round trips for the core values. Plain dicts and lists, stable key order."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from demoplan.errors import ModelError
from demoplan.world.model import (
    ROOT_TYPE,
    Atom,
    Literal,
    Param,
    Predicate,
    State,
    TypeDef,
    Vocabulary,
)
from demoplan.world.task import Operator

Json = dict[str, Any]


def atom_to_json(atom: Atom) -> list[str]:
    return [atom.predicate, *atom.args]


def atom_from_json(data: Any) -> Atom:
    if not isinstance(data, list) or not data or not all(isinstance(x, str) for x in data):
        raise ModelError(f"an atom is a list of strings [predicate, arg, ...], got {data!r}")
    return Atom(data[0], tuple(data[1:]))


def state_to_json(s: Iterable[Atom]) -> list[list[str]]:
    return [atom_to_json(a) for a in sorted(s)]


def state_from_json(data: Any) -> State:
    if not isinstance(data, list):
        raise ModelError(f"a state is a list of atoms, got {type(data).__name__}")
    return frozenset(atom_from_json(a) for a in data)


def literal_to_json(lit: Literal) -> Json:
    return {"atom": atom_to_json(lit.atom), "positive": lit.positive}


def literal_from_json(data: Json) -> Literal:
    return Literal(atom_from_json(data["atom"]), bool(data.get("positive", True)))


def vocabulary_to_json(v: Vocabulary) -> Json:
    return {
        "types": [
            {"name": t.name, "parent": t.parent, "phrase": t.phrase, "lifted": t.lifted}
            for t in v.types.values()
        ],
        "predicates": [
            {
                "name": p.name,
                "params": [[x.name, x.type] for x in p.params],
                "template": p.template,
                **({"family": p.family} if p.family else {}),
            }
            for p in v.predicates.values()
        ],
    }


def vocabulary_from_json(data: Json) -> Vocabulary:
    return Vocabulary.of(
        [
            TypeDef(
                t["name"],
                t.get("parent", ROOT_TYPE),
                t.get("phrase", "{name}"),
                t.get("lifted", "{name}"),
            )
            for t in data.get("types", [])
        ],
        [
            Predicate(
                p["name"],
                tuple(Param(n, t) for n, t in p["params"]),
                p.get("template", ""),
                p.get("family", ""),
            )
            for p in data.get("predicates", [])
        ],
    )


def operator_to_json(op: Operator) -> Json:
    return {
        "name": op.name,
        "params": [[p.name, p.type] for p in op.params],
        "preconditions": [literal_to_json(lit) for lit in sorted(op.preconditions)],
        "add": state_to_json(op.add),
        "delete": state_to_json(op.delete),
    }


def operator_from_json(data: Json) -> Operator:
    return Operator(
        name=data["name"],
        params=tuple(Param(n, t) for n, t in data["params"]),
        preconditions=frozenset(literal_from_json(x) for x in data["preconditions"]),
        add=state_from_json(data["add"]),
        delete=state_from_json(data["delete"]),
    )


def dumps(data: Any) -> str:
    return json.dumps(data, indent=2, sort_keys=False) + "\n"
