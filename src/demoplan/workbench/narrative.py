"""A session's events as lines for a terminal: what the command line prints while work runs."""

from __future__ import annotations

from demoplan.workbench.events import Event, EventKind

_QUIET = (EventKind.FRAME, EventKind.RUN_STARTED, EventKind.SCENE_LOADED, EventKind.STEP_STARTED)


class Narrator:
    """Turns events into indented lines; `pddl` adds the model's PDDL to every model change,
    `saves` tells where each save went."""

    def __init__(self, pddl: bool = True, saves: bool = True) -> None:
        self.pddl = pddl
        self.saves = saves
        self._last: EventKind | None = None

    def lines(self, event: Event) -> list[str]:
        kind, text, data = event.kind, event.text, event.data
        if kind is EventKind.FRAME:
            return []
        previous, self._last = self._last, kind
        if kind in _QUIET:
            return []
        if kind is EventKind.SECTION:
            return ["", text]
        if kind is EventKind.PERCEIVED:
            # A scene is described once when it is set up; later looks show up as changes.
            changed = previous in (EventKind.SCENE_LOADED, EventKind.PERSON_MOVED_BLOCK)
            return [f"  The robot sees: {text}."] if changed else []
        if kind is EventKind.PROGRESS:
            return [f"  ... {text}"]
        if kind in (EventKind.ACTION_LEARNED, EventKind.ACTION_CHANGED):
            out = [f"  {text}", f"    needs: {_quoted(data['needs'])}"]
            out.append(f"    does:  {_quoted(data['does'])}")
            pddl = str(data.get("pddl") or data.get("after") or "")
            if self.pddl:
                out += [f"    | {line}" for line in pddl.rstrip().splitlines()]
            return out
        if kind is EventKind.GOAL_SET:
            return [f"  Goal: {text.removeprefix('goal: ')}."]
        if kind is EventKind.PLANNED:
            out = [f"  Plan: {len(data['steps'])} step(s), validated against the model:"]
            return out + [f"    {i}. {s}" for i, s in enumerate(data["sentences"], 1)]
        if kind is EventKind.NO_PLAN:
            if "lines" not in data:
                return [f"  {text[0].upper()}{text[1:]}."]
            out = [f"  Why: {line}" for line in data["lines"]]
            return out + [f"  Suggested: {fix}" for fix in data.get("fixes", [])]
        if kind is EventKind.STEP_REFUSED:
            out = [f"  {text[0].upper()}{text[1:]}."]
            return out + [f"  {line}" for line in data.get("diagnosis", [])]
        if kind is EventKind.RUN_FINISHED:
            out = [f"  {line}" for line in data.get("diagnosis", [])]
            return out + [f"  {text[0].upper()}{text[1:]}."]
        if kind is EventKind.STEP_DONE:
            return [] if data.get("ok") else [f"    {text}"]
        if kind is EventKind.NARRATION:
            return [text if text.startswith(" ") else f"  {text}"]
        if kind is EventKind.ACTION_SAVED:
            return [f"  Saved: {text}."] if self.saves else []
        return [f"  {text[0].upper()}{text[1:]}."]


def _quoted(items: object) -> str:
    listed = list(items) if isinstance(items, list | tuple) else []
    return "; ".join(f"'{i}'" for i in listed) or "nothing"
