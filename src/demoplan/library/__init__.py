"""Saved actions: a folder of taught actions with their demonstrations, skills and changes."""

from demoplan.library.store import (
    ActionLibrary,
    LibraryConflict,
    LibraryContents,
    LibraryProblem,
    SavedAction,
    default_library,
)

__all__ = [
    "ActionLibrary",
    "LibraryConflict",
    "LibraryContents",
    "LibraryProblem",
    "SavedAction",
    "default_library",
]
