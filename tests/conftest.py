"""Shared fixtures: one warm planner for the whole run, and the paper's work cell (its values,
the simulated cell, the cell as a world)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from demoplan.execution.cell import CellWorld
from demoplan.planning import Planner, make_planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import Scene, load_scene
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


@pytest.fixture(scope="module")
def scene() -> Scene:
    """The paper's cell layout."""
    return load_scene()


@pytest.fixture(scope="module")
def world(scene: Scene) -> Iterator[CellWorld]:
    """The cell as a world (perceive, perform, demonstrate), one per test module."""
    with CellWorld(scene) as w:
        yield w


@pytest.fixture(scope="module")
def cell(scene: Scene) -> Iterator[SimulatedCell]:
    """One simulated cell per test module (building one takes about a second)."""
    with SimulatedCell(scene) as c:
        yield c
