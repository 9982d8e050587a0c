"""The studio's page logic, fast, with NiceGUI's simulated user (no browser): what the page shows
after clicks and keys, on a real session (MuJoCo cell, Fast Downward, the action library).

The browser tests (test_studio_browser.py) cover what only a browser does: rendering, dragging
in the 3D views, reloads and tabs, the token.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator, Iterator

import pytest
import pytest_asyncio
from nicegui import ui
from nicegui.testing import User, user_simulation

from demoplan.cli import main
from demoplan.scene import load_scene
from demoplan.studio.page import StudioPage
from demoplan.studio.session import StudioSession

pytestmark = [pytest.mark.slow, pytest.mark.asyncio]
KEY = {"action": "keydown", "code": "", "location": 0, "repeat": False, "altKey": False,
       "ctrlKey": False, "metaKey": False, "shiftKey": False}  # fmt: skip


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[StudioSession]:
    """One cell for the module (it takes seconds to build), with moveObject taught as the paper's
    first demonstration (the red block from zone D to zone A)."""
    library = tmp_path_factory.mktemp("library")
    assert main(["teach", "moveObject", "--block", "red_block", "--to", "A",
                 "--library", str(library)]) == 0  # fmt: skip
    opened = StudioSession(load_scene(), library).open()
    yield opened
    opened.close()


@pytest_asyncio.fixture
async def user(session: StudioSession) -> AsyncIterator[User]:
    session._loop = asyncio.get_running_loop()
    try:
        async with user_simulation(root=lambda: StudioPage(session, []).build()) as simulated:
            await simulated.open("/")
            yield simulated
    finally:
        session.listeners.clear()
        session._loop = None


async def test_the_page_says_what_the_camera_reads(user: User) -> None:
    await user.should_see("the red block is on zone D", retries=50)
    await user.should_see("the blue block is on zone M")
    await user.should_see("ready", retries=50)


async def test_keys_move_the_cups_target(user: User, session: StudioSession) -> None:
    await user.should_see("cup at", retries=50)
    before = _target(session)
    keyboard = user.find(ui.keyboard)
    for _ in range(3):
        keyboard.trigger("key", {**KEY, "key": "PageUp", "code": "PageUp"})
    keyboard.trigger("key", {**KEY, "key": "ArrowLeft", "code": "ArrowLeft"})
    for _ in range(50):
        now = _target(session)
        if now[2] - before[2] > 0.029 and before[1] - now[1] > 0.009:
            break
        await asyncio.sleep(0.1)
    after = _target(session)
    assert after[2] - before[2] == pytest.approx(0.03, abs=1e-6)
    assert after[1] - before[1] == pytest.approx(-0.01, abs=1e-6)
    user.find("Park").click()  # the next test starts from the parked arm
    await user.should_see("ready", retries=100)


async def test_the_card_switches_a_role_and_undoes_it(user: User) -> None:
    await user.should_see("Needs", retries=50)
    await user.should_see("obj: the red block")
    user.find("obj: the red block").click()
    await user.should_see("obj: any block", retries=50)
    await user.should_not_see("obj: the red block")
    user.find("Undo").click()
    await user.should_see("obj: the red block", retries=50)
    await user.should_see("held in every of your demonstrations")


async def test_a_goal_in_words_is_planned_and_a_refusal_explained(user: User) -> None:
    await user.should_see("Needs", retries=50)
    user.find("…or say it").type("the red block is on zone A")
    user.find(marker="plan").click()
    await user.should_see("Plan: 1 step(s), validated against the model", retries=100)
    await user.should_see("moveObject → the red block is on zone A")
    user.find("…or say it").clear().type("the blue block is on zone A")
    user.find(marker="plan").click()
    await user.should_see("No plan", retries=100)
    user.find("Why no plan?").click()
    await user.should_see("any block", retries=100)  # the fix offered: generalise the block


async def test_facts_picked_from_the_menus_are_added_and_removed(user: User) -> None:
    await user.should_see("Needs", retries=50)
    user.find("+ fact").click()
    await user.should_see(marker="remove-fact")
    assert len(user.find(marker="remove-fact").elements) == 2
    user.find(marker="remove-fact").click()  # every row's button: one row always stays
    assert len(user.find(marker="remove-fact").elements) == 1
    user.find("…or say it").clear()
    user.find(marker="plan").click()
    # The row as it starts: the first block on the first zone.
    await user.should_see("Goal: the red block is on zone A", retries=100)


async def test_a_block_can_be_asked_to_stand_on_another(user: User) -> None:
    await user.should_see("Needs", retries=50)
    user.find("…or say it").clear()
    menus = [e for e in user.find(ui.select).elements if isinstance(e.options, dict)]
    # The goal row's places: zones and the other blocks, as a person reads them.
    where = [e for e in menus if {"zone A", "the blue block"} <= set(e.options.values())]
    assert len(where) == 1, [e.options for e in menus]
    where[0].set_value("blue_block")
    user.find(marker="plan").click()
    await user.should_see("Goal: the red block is on the blue block", retries=100)


async def test_the_goal_view_starts_from_what_the_robot_sees(user: User) -> None:
    await user.should_see("No block on the table yet.", retries=50)
    user.find("Start from what the robot sees").click()
    goal = "Goal: the blue block is on zone M and the red block is on zone D"
    await user.should_see(goal, retries=50)
    user.find("Plan for this arrangement").click()
    await user.should_see("Plan: 0 step(s), validated against the model", retries=100)


async def test_the_log_exports_as_json_and_the_pddl_shows(user: User) -> None:
    await user.should_see("Needs", retries=50)
    user.find("Export the session (JSON)").click()
    events = json.loads((await user.download.next(timeout=5)).content)
    kinds = {e["kind"] for e in events}
    assert {"scene loaded", "perceived"} <= kinds, kinds
    assert all(isinstance(e["time"], float) and e["text"] for e in events)
    user.find("Refresh").click()
    await user.should_see("(:action moveObject", retries=50)


def _target(session: StudioSession) -> tuple[float, float, float]:
    shot = session.snapshot
    assert shot is not None
    return tuple(float(v) for v in shot.cup_target)  # type: ignore[return-value]
