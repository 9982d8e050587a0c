"""The action library: round trips, crashes at any moment, broken files, two sessions at once."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from demoplan.errors import InputError, UnknownNameError
from demoplan.induction import AddPrecondition, Policy, Rename
from demoplan.induction.action import Generalise, TaughtAction
from demoplan.library import ActionLibrary, LibraryConflict, SavedAction
from demoplan.skills import MoveSkill
from demoplan.world import Vocabulary, pos
from helpers import BLUE, move_demo

WRITER = Path(__file__).with_name("library_writer.py")
SKILL = MoveSkill((0.0, 0.0, 0.001), 0.1, 0.12, (0.0, 0.0, 0.046), 0.1, 0.1, 0.25, 0.06, "test")


def taught(vocab: Vocabulary, name: str = "moveObject") -> SavedAction:
    action = TaughtAction(name, (move_demo(), move_demo(BLUE)), Policy.CHANGED, frozenset({"obj"}))
    action = action.change(AddPrecondition(pos("empty", "A")), vocab)
    return SavedAction(action, SKILL, (b"motion one", None))


def test_an_action_round_trips_with_its_skill_recordings_and_history(
    tmp_path: Path, vocab: Vocabulary
) -> None:
    library = ActionLibrary(tmp_path, vocab)
    saved = library.save(taught(vocab))
    assert saved.revision == 1
    loaded = library.get("MOVEOBJECT")
    assert loaded.action == saved.action and loaded.skill == SKILL
    assert loaded.recordings[0] is not None and loaded.recordings[1] is None
    assert (
        isinstance(loaded.recordings[0], Path)
        and loaded.recordings[0].read_bytes() == b"motion one"
    )
    folder = tmp_path / "actions" / "moveObject"
    data = json.loads((folder / "action.json").read_text())
    assert data["format"] == "demoplan-action" and data["version"] == 1
    assert data["changes"] == [
        {"kind": "add_precondition", "literal": {"atom": ["empty", "?to"], "positive": True}}
    ]
    assert "(empty A)" in (folder / "action.pddl").read_text()


def test_a_rename_moves_the_action_and_a_stale_copy_cannot_overwrite(
    tmp_path: Path, vocab: Vocabulary
) -> None:
    library = ActionLibrary(tmp_path, vocab)
    first = library.save(taught(vocab))
    _, renamed = library.update(
        "moveObject", lambda s: s.with_action(s.action.change(Rename("move"), vocab))
    )
    assert sorted(library.load().actions) == ["move"]
    assert renamed.recordings[0] is not None and Path(str(renamed.recordings[0])).exists()
    with pytest.raises(LibraryConflict, match="removed or renamed by another session"):
        library.save(first)
    other = library.get("move")
    library.save(other.with_action(other.action.change(Generalise("to"), vocab)))
    with pytest.raises(LibraryConflict, match="saved by another session"):
        library.save(other)  # loaded before the save above: refused, nothing lost
    assert Generalise("to") in library.get("move").action.changes
    with pytest.raises(UnknownNameError, match="unknown action 'moveObject'.*known: move"):
        library.get("moveObject")


BROKEN = {
    "not JSON": (lambda t: t.replace('"policy"', "policy", 1), "not valid JSON"),
    "misspelt key": (lambda t: t.replace('"generalised"', '"generalized"', 1), "Extra inputs"),
    "unknown policy": (lambda t: t.replace('"changed"', '"naive"', 1), "policy: Input should be"),
    "unknown predicate": (
        lambda t: t.replace('"empty",\n          "A"', '"vacant",\n          "A"', 1),
        "unknown predicate 'vacant'",
    ),
    "newer format": (lambda t: t.replace('"version": 1', '"version": 7', 1), "upgrade demoplan"),
    "missing recording": (
        lambda t: t.replace('"recording": "recordings/', '"recording": "recordings/x', 1),
        "is not a file",
    ),
    "empty file": (lambda t: "", "not valid JSON"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_file_is_reported_with_its_line_and_the_others_still_load(
    tmp_path: Path, vocab: Vocabulary, case: str
) -> None:
    library = ActionLibrary(tmp_path, vocab)
    library.save(taught(vocab, "good"))
    library.save(taught(vocab, "broken"))
    path = tmp_path / "actions" / "broken" / "action.json"
    text = path.read_text()
    spoil, message = BROKEN[case]
    spoilt = spoil(text)
    assert spoilt != text, "the test did not change the file"
    path.write_text(spoilt)
    contents = library.load()
    assert sorted(contents.actions) == ["good"]
    (problem,) = contents.problems
    assert problem.path == path and message in problem.message
    if case != "empty file":
        assert problem.line is not None
        changed = [
            i
            for i, (a, b) in enumerate(zip(text.splitlines(), spoilt.splitlines(), strict=False), 1)
            if a != b
        ]
        if case not in ("not JSON", "unknown predicate"):
            assert problem.line == changed[0], (problem, changed)
    with pytest.raises(InputError) as raised:
        library.get("broken")
    assert str(raised.value).startswith(f"{path}:") or case == "empty file"


@pytest.mark.slow
def test_killed_while_saving_the_library_keeps_every_earlier_save(
    tmp_path: Path, vocab: Vocabulary
) -> None:
    library = ActionLibrary(tmp_path, vocab)
    library.save(taught(vocab, "other"))
    other = library.get("other")
    rng = random.Random(7)
    confirmed = 0
    for _ in range(50):
        writer = subprocess.Popen(
            [sys.executable, str(WRITER), str(tmp_path), "loop"],
            stdout=subprocess.PIPE,
            text=True,
            cwd=WRITER.parent,
        )
        assert writer.stdout is not None
        first = writer.stdout.readline()  # it has saved once: kill it somewhere after that
        assert first.startswith("saved"), first
        time.sleep(rng.uniform(0.0, 0.15))
        writer.send_signal(signal.SIGKILL)
        rest = writer.communicate()[0]
        writer.wait()
        printed = [int(line.split()[1]) for line in [first, *rest.splitlines()] if line]
        confirmed = max(confirmed, *printed)
        contents = library.load()
        assert not contents.problems, contents.problems
        assert contents.actions["other"] == other
        survivor = contents.actions["moveObject"]
        # Every save that returned is on disk (a save may have landed without being printed).
        assert survivor.revision >= confirmed
        assert len(survivor.action.changes) == survivor.revision
        recording = survivor.recordings[0]
        assert isinstance(recording, Path) and len(recording.read_bytes()) == 300_000
    assert confirmed > 50
    # No temporary file survives the next save.
    library.update("moveObject", lambda s: s)
    assert not [p for p in (tmp_path / "actions").rglob(".*") if p.is_file()]


@pytest.mark.slow
def test_two_processes_updating_one_action_lose_nothing(tmp_path: Path, vocab: Vocabulary) -> None:
    library = ActionLibrary(tmp_path, vocab)
    library.save(SavedAction(TaughtAction("moveObject", (move_demo(),))))
    writers = [
        subprocess.Popen(
            [sys.executable, str(WRITER), str(tmp_path), "evidence", tag, "15"], cwd=WRITER.parent
        )
        for tag in ("first", "second")
    ]
    assert [w.wait(timeout=120) for w in writers] == [0, 0]
    saved = library.get("moveObject")
    sources = sorted(e.source for e in saved.action.executions)
    assert sources == sorted(f"{t}-{i}" for t in ("first", "second") for i in range(15))
    assert saved.revision == 31
