"""Everything that happens in a session, as events: front ends show them, logs record them."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np


class EventKind(Enum):
    SCENE_LOADED = "scene loaded"
    PERCEIVED = "perceived"
    DEMONSTRATION_STARTED = "demonstration started"
    DEMONSTRATED = "demonstrated"
    ACTION_LEARNED = "action learned"
    ACTION_CHANGED = "action changed"
    ACTION_SAVED = "action saved"
    GOAL_SET = "goal set"
    PLANNED = "planned"
    NO_PLAN = "no plan"
    RUN_STARTED = "run started"
    STEP_STARTED = "step started"
    STEP_DONE = "step done"
    #: The person said a step of the plan is not allowed.
    STEP_REFUSED = "step refused"
    NARRATION = "narration"
    RUN_FINISHED = "run finished"
    PERSON_MOVED_BLOCK = "person moved a block"
    FRAME = "frame"
    PROGRESS = "progress"
    #: A part of a scripted session begins (a scenario of the study).
    SECTION = "section"


@dataclass(frozen=True)
class Event:
    """One thing that happened: `text` is a line for people, `data` the details as JSON values
    (for a session log: e.g. the model's PDDL before and after a change). Frames carry their
    picture in `image`, which is not part of the JSON."""

    kind: EventKind
    text: str
    data: Mapping[str, Any] = field(default_factory=dict)
    time: float = field(default_factory=time.time)
    image: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    def to_json(self) -> dict[str, Any]:
        return {"time": self.time, "kind": self.kind.value, "text": self.text, **self.data}


Listener = Callable[[Event], None]


class EventLog:
    """The session's events in order, and whoever listens to them."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._listeners: list[Listener] = []

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call `listener` with every new event; returns what unsubscribes it."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener)

    def emit(self, event: Event) -> Event:
        self.events.append(event)
        for listener in list(self._listeners):
            listener(event)
        return event

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def __len__(self) -> int:
        return len(self.events)

    def to_json(self) -> list[dict[str, Any]]:
        return [e.to_json() for e in self.events if e.kind is not EventKind.FRAME]
