"""Shared fixtures: one warm planner for the whole run, and the paper's work-cell values."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from demoplan.planning import Planner, make_planner
from demoplan.world import Vocabulary, cell_vocabulary


@pytest.fixture(scope="session")
def planner() -> Iterator[Planner]:
    p = make_planner("fast-downward")
    try:
        yield p
    finally:
        p.close()


@pytest.fixture(scope="session")
def vocab() -> Vocabulary:
    return cell_vocabulary(("red", "blue", "green", "yellow"))
