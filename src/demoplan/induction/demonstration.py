"""A symbolic demonstration: one observed transition of a named action."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from demoplan.errors import LearningError, ModelError
from demoplan.world.model import State
from demoplan.world.serialize import state_from_json, state_to_json
from demoplan.world.task import Operator


@dataclass(frozen=True)
class Demonstration:
    """The world before and after one execution of `action`, with the objects involved.

    `roles` are (role, object) pairs in the action's parameter order: ("obj", "red"),
    ("from", "D"), ("to", "A"). `manipulated` names the role of the object the person moved,
    when known (the `changed` policy focuses on it). A failed transition (`succeeded=False`)
    records a state in which the action could not be executed: negative evidence.
    """

    action: str
    roles: tuple[tuple[str, str], ...]
    objects: Mapping[str, str]
    pre: State
    post: State
    succeeded: bool = True
    manipulated: str | None = None
    source: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", MappingProxyType(dict(self.objects)))
        object.__setattr__(self, "roles", tuple((r, o) for r, o in self.roles))
        names = [r for r, _ in self.roles]
        if len(set(names)) != len(names):
            raise ModelError(f"demonstration of '{self.action}' repeats a role: {names}")
        for role, obj in self.roles:
            if obj not in self.objects:
                raise ModelError(
                    f"demonstration of '{self.action}': role '{role}' is '{obj}', "
                    f"which is not among its objects {sorted(self.objects)}"
                )
        if self.manipulated is not None and self.manipulated not in names:
            raise ModelError(
                f"demonstration of '{self.action}': manipulated role '{self.manipulated}' "
                f"is not one of its roles {names}"
            )

    @property
    def role_map(self) -> dict[str, str]:
        return dict(self.roles)

    @property
    def added(self) -> State:
        return self.post - self.pre

    @property
    def deleted(self) -> State:
        return self.pre - self.post

    def label(self) -> str:
        args = " ".join(o for _, o in self.roles)
        where = f" ({self.source})" if self.source else ""
        return f"({self.action} {args}){where}".replace(" )", ")")

    def binding(self, op: Operator) -> dict[str, str]:
        """The operator's variables bound to this demonstration's objects, by role name."""
        roles = self.role_map
        missing = [p.name for p in op.params if p.name not in roles]
        if missing:
            raise LearningError(
                f"action '{op.name}' has parameter(s) {', '.join('?' + m for m in missing)} "
                f"that demonstration {self.label()} does not name; its roles are "
                f"{', '.join(roles)}"
            )
        return {p.variable: roles[p.name] for p in op.params}

    def to_json(self) -> dict[str, Any]:
        return {
            "action": self.action,
            "roles": [list(r) for r in self.roles],
            "objects": dict(self.objects),
            "pre": state_to_json(self.pre),
            "post": state_to_json(self.post),
            "succeeded": self.succeeded,
            "manipulated": self.manipulated,
            "source": self.source,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Demonstration:
        try:
            return cls(
                action=data["action"],
                roles=tuple((r, o) for r, o in data["roles"]),
                objects=data["objects"],
                pre=state_from_json(data["pre"]),
                post=state_from_json(data["post"]),
                succeeded=bool(data.get("succeeded", True)),
                manipulated=data.get("manipulated"),
                source=data.get("source", ""),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(
                "a demonstration needs 'action', 'roles' [[role, object], ...], 'objects' "
                f"{{object: type}}, 'pre' and 'post' (lists of atoms): {exc}"
            ) from None
