"""The action library: taught actions saved in a folder, safe against crashes and other sessions.

    LIBRARY/
      .lock                                 held while anything is written
      actions/<name>/action.json            the action: demonstrations, roles, changes, skill
      actions/<name>/action.pddl            its operator as PDDL (a view, rewritten on save)
      actions/<name>/recordings/<hash>.npz  the recorded motions of its demonstrations

`action.json` is the commit point: recordings are written before it (under names derived from
their content, so they never overwrite one another), the PDDL after it; each file is written to a
temporary name, flushed to disk and renamed into place. A process killed at any moment leaves
every earlier save intact. Every write happens under an exclusive lock on `.lock`, and a save
checks that nobody saved the action since it was loaded, so two sessions cannot silently undo
each other's work.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

from pydantic import ValidationError

from demoplan.errors import DemoplanError, InputError, UnknownNameError
from demoplan.files import write_atomically
from demoplan.induction.action import TaughtAction, change_from_json, change_to_json
from demoplan.induction.demonstration import Demonstration
from demoplan.induction.learn import POLICIES
from demoplan.library.schema import ACTION_FORMAT, ACTION_VERSION, ActionJson, line_of
from demoplan.pddl.writer import operator_to_pddl
from demoplan.skills.keyframes import MoveSkill
from demoplan.world.model import Vocabulary, check_name

ACTION_FILE = "action.json"
T = TypeVar("T")


class LibraryConflict(DemoplanError):
    """Another session saved the action after this one loaded it."""


@dataclass(frozen=True)
class SavedAction:
    """A taught action with what the robot needs to perform it.

    `recordings[i]` is the recorded motion of demonstration i: a file already in the library
    (its path), its bytes waiting to be saved, or None (a demonstration with no motion)."""

    action: TaughtAction
    skill: MoveSkill | None = None
    recordings: tuple[Path | bytes | None, ...] = ()
    #: How many times it was saved; 0 for an action never saved.
    revision: int = 0

    def __post_init__(self) -> None:
        missing = len(self.action.demonstrations) - len(self.recordings)
        if missing > 0:
            object.__setattr__(self, "recordings", (*self.recordings, *([None] * missing)))

    @property
    def name(self) -> str:
        return self.action.current_name

    def with_action(self, action: TaughtAction) -> SavedAction:
        return replace(self, action=action)


@dataclass(frozen=True)
class LibraryProblem:
    """A file of the library that could not be read; the others still load."""

    path: Path
    line: int | None
    message: str

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line is not None else str(self.path)
        return f"{where}: {self.message}"


@dataclass(frozen=True)
class LibraryContents:
    actions: dict[str, SavedAction] = field(default_factory=dict)
    problems: tuple[LibraryProblem, ...] = ()


def default_library() -> Path:
    """`$DEMOPLAN_LIBRARY`, else the user's data directory (XDG)."""
    if os.environ.get("DEMOPLAN_LIBRARY"):
        return Path(os.environ["DEMOPLAN_LIBRARY"])
    data = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data) / "demoplan" / "library"


class ActionLibrary:
    def __init__(self, folder: str | Path, vocabulary: Vocabulary) -> None:
        self.folder = Path(folder)
        self.vocabulary = vocabulary
        self._holding = 0

    @property
    def actions_folder(self) -> Path:
        return self.folder / "actions"

    def folder_of(self, name: str) -> Path:
        return self.actions_folder / name

    # -- reading -------------------------------------------------------------------------

    def load(self) -> LibraryContents:
        """Every action that reads; each file that does not is a problem, with its line."""
        actions: dict[str, SavedAction] = {}
        problems: list[LibraryProblem] = []
        if not self.actions_folder.is_dir():
            return LibraryContents()
        for folder in sorted(p for p in self.actions_folder.iterdir() if p.is_dir()):
            if folder.name.startswith("."):
                continue
            try:
                saved = self._read(folder)
            except InputError as exc:
                problems.append(LibraryProblem(Path(exc.path), exc.line, exc.detail))
                continue
            if saved.name in actions:
                problems.append(
                    LibraryProblem(folder / ACTION_FILE, None, f"a second action '{saved.name}'")
                )
                continue
            actions[saved.name] = saved
        return LibraryContents(actions, tuple(problems))

    def get(self, name: str) -> SavedAction:
        contents = self.load()
        found = {n.lower(): a for n, a in contents.actions.items()}.get(name.lower())
        if found is not None:
            return found
        broken = [p for p in contents.problems if p.path.parent.name.lower() == name.lower()]
        if broken:
            raise InputError(broken[0].path, broken[0].line, broken[0].message)
        raise UnknownNameError(
            "action", name, contents.actions, f"the library {self.folder}"
        ) from None

    def _read(self, folder: Path) -> SavedAction:
        path = folder / ACTION_FILE
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(path, None, "missing: this folder holds no saved action") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(path, None, f"cannot read it: {exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(path, exc.lineno, f"not valid JSON: {exc.msg}") from None
        if isinstance(data, dict) and data.get("format") == ACTION_FORMAT:
            version = data.get("version")
            if isinstance(version, int) and version > ACTION_VERSION:
                raise InputError(
                    path,
                    line_of(text, ["version"]),
                    f"saved by a newer demoplan (format version {version}; this one reads "
                    f"{ACTION_VERSION}): upgrade demoplan to use it",
                )
        try:
            parsed = ActionJson.model_validate(data)
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"]) or "the file"
            raise InputError(
                path, line_of(text, list(first["loc"])), f"{where}: {first['msg']}"
            ) from None
        return self._saved(parsed, data, text, folder)

    def _saved(self, parsed: ActionJson, data: Any, text: str, folder: Path) -> SavedAction:
        path = folder / ACTION_FILE

        def each(kind: str, make: Callable[[Any], T]) -> tuple[T, ...]:
            items = []
            for index, item in enumerate(data.get(kind, [])):
                try:
                    items.append(make(item))
                except (DemoplanError, KeyError, TypeError, ValueError) as exc:
                    raise InputError(path, line_of(text, [kind, index]), str(exc)) from None
            return tuple(items)

        def demonstration(item: Any) -> Demonstration:
            demo = Demonstration.from_json(item)
            for atom in sorted(demo.pre | demo.post):
                self.vocabulary.check_atom(atom, demo.objects, "its states")
            return demo

        demos = each("demonstrations", demonstration)
        executions = each("executions", demonstration)
        refusals = each("refusals", demonstration)
        roles = [r for r, _ in demos[0].roles] if demos else []
        for index, refused in enumerate(refusals):
            if [r for r, _ in refused.roles] != roles:
                raise InputError(
                    path,
                    line_of(text, ["refusals", index]),
                    f"a refused step has the roles {[r for r, _ in refused.roles]}, but the "
                    f"action has {roles}",
                )
        changes = each("changes", change_from_json)
        undone = each("undone", change_from_json)
        try:
            action = TaughtAction(
                parsed.name,
                demos,
                POLICIES[parsed.policy],
                frozenset(parsed.generalised),
                changes,
                undone,
                executions,
                refusals,
            )
            action.model(self.vocabulary)  # an action that cannot be learned is no action
        except DemoplanError as exc:
            raise InputError(path, line_of(text, ["name"]), str(exc)) from None
        recordings: list[Path | None] = []
        for i, demo in enumerate(parsed.demonstrations):
            if demo.recording is None:
                recordings.append(None)
                continue
            file = (folder / demo.recording).resolve()
            if folder.resolve() not in file.parents or not file.is_file():
                raise InputError(
                    path,
                    line_of(text, ["demonstrations", i, "recording"]),
                    f"recording '{demo.recording}' is not a file in {folder}",
                )
            recordings.append(file)
        skill = MoveSkill(**parsed.skill.model_dump()) if parsed.skill else None
        return SavedAction(action, skill, tuple(recordings), parsed.revision)

    # -- writing -------------------------------------------------------------------------

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the library's write lock (other processes wait); re-entrant within this
        object, so a transaction can save."""
        if self._holding:
            self._holding += 1
            try:
                yield
            finally:
                self._holding -= 1
            return
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            handle = open(self.folder / ".lock", "a+")  # noqa: SIM115 - held for the block
        except OSError as exc:
            raise InputError(
                self.folder, None, f"cannot use this folder as a library: {exc.strerror or exc}"
            ) from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
            self._holding = 1
            yield
        finally:
            self._holding = 0
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()

    def save(self, saved: SavedAction, previous_name: str | None = None) -> SavedAction:
        """Write an action; returns it with its new revision.

        Refused (`LibraryConflict`) when the library holds a newer revision than the one the
        action was loaded at. `previous_name` is the name it was saved under before a rename."""
        with self.locked():
            return self._save(saved, previous_name)

    def update(
        self, name: str, change: Callable[[SavedAction], SavedAction]
    ) -> tuple[SavedAction, SavedAction]:
        """Load, change and save one action under the lock: concurrent updates all land.
        Returns the action before and after."""
        with self.locked():
            before = self.get(name)
            after = change(before)
            return before, self._save(after, before.name)

    def remove(self, name: str) -> SavedAction:
        with self.locked():
            saved = self.get(name)
            shutil.rmtree(self.folder_of(saved.name))
            return saved

    def _save(self, saved: SavedAction, previous_name: str | None) -> SavedAction:
        name = check_name(saved.name, "action")
        previous = previous_name if previous_name is not None else name
        on_disk = self._revision(previous)
        if on_disk is None and saved.revision > 0:
            raise LibraryConflict(
                f"'{previous}' was removed or renamed by another session since this one loaded "
                "it; load the library again"
            )
        if on_disk is not None and on_disk != saved.revision:
            raise LibraryConflict(
                f"'{previous}' was saved by another session since this one loaded it (revision "
                f"{on_disk}, this one has {saved.revision}); load it again and redo the change"
            )
        if previous.lower() != name.lower() and self._revision(name) is not None:
            raise DemoplanError(f"the library already has an action '{name}'; pick another name")
        folder = self.folder_of(name)
        self._clean(folder)
        recordings = self._write_recordings(folder, saved)
        revision = saved.revision + 1
        document = self._document(saved, revision, folder, recordings)
        write_atomically(folder / ACTION_FILE, json.dumps(document, indent=2) + "\n")
        if previous.lower() != name.lower() and self.folder_of(previous).exists():
            shutil.rmtree(self.folder_of(previous))
        operator = saved.action.operator(self.vocabulary)
        write_atomically(folder / "action.pddl", operator_to_pddl(operator))
        self._remove_unreferenced(folder, recordings)
        return replace(saved, recordings=tuple(recordings), revision=revision)

    def _revision(self, name: str) -> int | None:
        path = self.folder_of(name) / ACTION_FILE
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            return int(data["revision"])
        except (OSError, ValueError, KeyError, TypeError):
            return None  # a broken file is replaced by a good one

    def _write_recordings(self, folder: Path, saved: SavedAction) -> list[Path | None]:
        written: list[Path | None] = []
        for recording in saved.recordings:
            if recording is None:
                written.append(None)
                continue
            data = recording if isinstance(recording, bytes) else recording.read_bytes()
            target = folder / "recordings" / f"{hashlib.sha256(data).hexdigest()[:16]}.npz"
            if not target.exists():
                write_atomically(target, data)
            written.append(target)
        return written

    def _document(
        self, saved: SavedAction, revision: int, folder: Path, recordings: list[Path | None]
    ) -> dict[str, Any]:
        action = saved.action
        demos = []
        for demo, recording in zip(action.demonstrations, recordings, strict=True):
            entry = demo.to_json()
            entry["recording"] = str(recording.relative_to(folder)) if recording else None
            demos.append(entry)
        return {
            "format": ACTION_FORMAT,
            "version": ACTION_VERSION,
            "revision": revision,
            "name": action.name,
            "policy": action.policy.value,
            "generalised": sorted(action.generalised),
            "demonstrations": demos,
            "executions": [d.to_json() for d in action.executions],
            "changes": [change_to_json(c) for c in action.changes],
            "undone": [change_to_json(c) for c in action.undone],
            "skill": asdict(saved.skill) if saved.skill else None,
            # Written only when there are any: a library without refused steps stays readable
            # by versions that do not know them.
            **({"refusals": [d.to_json() for d in action.refusals]} if action.refusals else {}),
        }

    @staticmethod
    def _clean(folder: Path) -> None:
        """Temporary files a killed save left behind (nobody else writes: we hold the lock)."""
        if not folder.is_dir():
            return
        for leftover in [*folder.glob(".*"), *folder.glob("recordings/.*")]:
            if leftover.is_file():
                leftover.unlink(missing_ok=True)

    @staticmethod
    def _remove_unreferenced(folder: Path, recordings: list[Path | None]) -> None:
        kept = {p.name for p in recordings if p is not None}
        for file in (folder / "recordings").glob("*.npz"):
            if file.name not in kept:
                file.unlink(missing_ok=True)
