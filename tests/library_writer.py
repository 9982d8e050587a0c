"""A process that saves to an action library as fast as it can (the library tests kill it).

    python tests/library_writer.py LIBRARY (loop | evidence TAG COUNT)

`loop` saves `moveObject` again and again, each time with one more change and a new recording,
printing "saved N" after save N returned. `evidence` adds COUNT pieces of evidence, tagged, each
in its own locked update, as two sessions editing the same action at once would.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from demoplan.induction.action import Generalise, Specialise, TaughtAction
from demoplan.library import ActionLibrary, SavedAction
from demoplan.world import cell_vocabulary
from helpers import move_demo

VOCAB = cell_vocabulary()


def loop(library: ActionLibrary) -> None:
    if "moveObject" in library.load().actions:
        saved = library.get("moveObject")
    else:
        saved = SavedAction(TaughtAction("moveObject", (move_demo(),)), recordings=(b"first",))
    while True:
        action = saved.action
        toggle = Specialise("to") if "to" in action.lifted else Generalise("to")
        changed = saved.with_action(action.change(toggle, VOCAB))
        # A new recording of ~300 kB each time, so that kills land inside writes too.
        changed = SavedAction(changed.action, None, (os.urandom(300_000),), saved.revision)
        saved = library.save(changed)
        print(f"saved {saved.revision}", flush=True)


def evidence(library: ActionLibrary, tag: str, count: int) -> None:
    for i in range(count):
        demo = move_demo()
        step = type(demo)(
            demo.action, demo.roles, demo.objects, demo.pre, demo.post,
            manipulated="obj", source=f"{tag}-{i}",
        )  # fmt: skip
        library.update(
            "moveObject", lambda saved, s=step: saved.with_action(saved.action.with_execution(s))
        )


if __name__ == "__main__":
    lib = ActionLibrary(Path(sys.argv[1]), VOCAB)
    if sys.argv[2] == "loop":
        loop(lib)
    else:
        evidence(lib, sys.argv[3], int(sys.argv[4]))
