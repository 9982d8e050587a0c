"""The studio in a real browser: a new user does the paper's four scenarios with clicks and key
presses only; a block moved by hand during a run; reloads and second tabs; the token.

Chromium is Debian's (`make test` installs it), driven by Playwright; screenshots of every stage
are saved (build/artifacts, or $DEMOPLAN_ARTIFACTS).
"""

from __future__ import annotations

import re
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect, sync_playwright

from demoplan.execution.symbolic import SymbolicWorld
from demoplan.library import ActionLibrary
from demoplan.planning import Planner
from demoplan.scene import load_scene
from demoplan.study.tasks import TASKS, TaskRecord, TaskStudy
from demoplan.workbench import Workbench
from demoplan.world import cell_vocabulary
from studio_browser import (
    CHROMIUM,
    FLAGS,
    Hands,
    Studio,
    arrange,
    choose,
    drag,
    screen_position,
    shot,
    teach_final_move,
    world_to_screen,
)
from test_shapes import MIXED
from test_tasks import scene_file

pytestmark = pytest.mark.slow
TABLE = 0.75
BLOCK = 0.045
LONG = 120_000  # ms: a run of several steps in real time, on a loaded machine


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    server = Studio(tmp_path_factory.mktemp("library"))
    yield server
    server.close()


@pytest.fixture(scope="module")
def taught(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    """A studio whose library already holds the paper's final moveObject, taught on the command
    line, so the tests of it do not depend on the scenarios' test."""
    library = teach_final_move(tmp_path_factory.mktemp("taught"))
    server = Studio(library)
    yield server
    server.close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    # Module scope: the sync API keeps an event loop of its own for as long as it runs.
    with sync_playwright() as p:
        launched = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield launched
        launched.close()


def open_page(browser: Browser, server: Studio) -> Page:
    opened = browser.new_page(viewport={"width": 1500, "height": 1000})
    opened.goto(server.url)
    expect(opened.locator("#cup")).to_contain_text("cup at", timeout=30_000)
    return opened


@pytest.fixture
def page(browser: Browser, studio: Studio) -> Iterator[Page]:
    opened = open_page(browser, studio)
    yield opened
    opened.close()


@pytest.fixture
def taught_page(browser: Browser, taught: Studio) -> Iterator[Page]:
    opened = open_page(browser, taught)
    yield opened
    opened.close()


def plan(page: Page, *facts: tuple[str, str]) -> None:
    """Ask for a goal with the menus ("the [block] is on [zone Z]"), then Plan."""
    page.get_by_role("tab", name="Ask").click()
    rows = page.locator("#goal-rows .q-select")
    expect(rows.first).to_be_visible()
    while rows.count() < 2 * len(facts):
        page.get_by_role("button", name="+ fact").click()
    for i, (block, zone) in enumerate(facts):
        choose(page, rows.nth(2 * i), f"{block} block")
        choose(page, rows.nth(2 * i + 1), f"zone {zone}")
    page.get_by_role("button", name="Plan", exact=True).click()


def run(page: Page) -> None:
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Run", exact=True).click()


def test_a_new_user_does_the_papers_four_scenarios(page: Page) -> None:
    shot(page, "0-start")
    expect(page.get_by_text("No action yet")).to_be_visible()

    # 1. Teach moveObject: teleoperate the red block from D to A with the keys.
    hands = Hands(page)
    page.get_by_role("button", name="Record").click()
    top = TABLE + BLOCK
    hands.go(z=1.00)
    hands.go(x=0.62, y=-0.15)
    hands.go(z=top + 0.005)
    hands.suction()
    expect(page.locator("#cup")).to_contain_text("holding the red block")
    hands.go(z=top + 0.10)
    shot(page, "1-carrying")
    hands.go(y=-0.55)
    hands.go(z=top + 0.006)
    hands.suction()
    hands.go(z=top + 0.12)
    page.get_by_role("button", name="Stop").click()
    card = page.locator("#action-card")
    expect(card).to_contain_text("the red block is on zone D", timeout=60_000)
    expect(card).to_contain_text("the red block is on zone A")
    expect(card).to_contain_text("held in every of your demonstrations")
    shot(page, "1-taught")

    # 2. A blue block on D: refused, explained, generalised with one click, then moved.
    arrange(page, red="", blue="D")
    expect(page.locator("#seen")).to_have_text("the blue block is on zone D", timeout=30_000)
    plan(page, ("blue", "A"))
    expect(page.locator("#plan")).to_contain_text("No plan", timeout=30_000)
    page.get_by_role("button", name="Why no plan?").click()
    fix = page.get_by_role("button", name=re.compile("let the red block"))
    expect(fix).to_be_visible(timeout=30_000)
    shot(page, "2-refused")
    fix.click()
    expect(page.locator("#plan")).to_contain_text("Plan: 1 step(s)", timeout=30_000)
    run(page)
    expect(page.locator("#run")).to_contain_text("the goal is reached", timeout=LONG)
    expect(page.locator("#seen")).to_have_text("the blue block is on zone A", timeout=30_000)
    shot(page, "2-moved")

    # 3. Blue on A, red on D: red lands on blue; the fix "zone A is empty" in one click.
    arrange(page, red="D", blue="A")
    expect(page.locator("#seen")).to_have_text(
        "the blue block is on zone A; the red block is on zone D", timeout=30_000
    )
    plan(page, ("red", "A"))
    expect(page.locator("#plan")).to_contain_text("Plan: 1 step(s)", timeout=30_000)
    run(page)
    result = page.locator("#run")
    expect(result).to_contain_text("step failed", timeout=LONG)
    expect(result).to_contain_text("unexpected: the red block is on the blue block")
    expect(page.locator("#steps")).to_contain_text("1. moveObject")
    expect(page.locator("#steps")).to_contain_text("not as expected")
    shot(page, "3-stacked")
    for fix_text in (
        "add the condition 'zone A is empty'",
        "add the effect 'zone D is empty'",
        "add the effect 'zone A is not empty'",
    ):
        button = result.get_by_role("button", name=fix_text)
        button.click()
        expect(button).to_have_count(0, timeout=30_000)
    arrange(page, red="D", blue="A")
    expect(page.locator("#seen")).to_have_text(
        "the blue block is on zone A; the red block is on zone D", timeout=30_000
    )
    plan(page, ("red", "A"))
    expect(page.locator("#plan")).to_contain_text("No plan", timeout=30_000)
    page.get_by_role("button", name="Why no plan?").click()
    expect(page.locator("#plan")).to_contain_text("moveObject needs 'zone A is empty'")
    shot(page, "3-refused")

    # 4. Generalise the zones with the role switches; the planner swaps the blocks.
    page.get_by_role("tab", name="Teach").click()
    page.locator("[data-role=from]").click()
    expect(card).to_contain_text("zone ?from", timeout=30_000)
    page.locator("[data-role=to]").click()
    expect(card).to_contain_text("zone ?to is empty", timeout=30_000)
    plan(page, ("red", "A"), ("blue", "D"))
    expect(page.locator("#plan")).to_contain_text("Plan: 3 step(s)", timeout=30_000)
    shot(page, "4-plan")
    run(page)
    expect(page.locator("#progress")).to_contain_text("step 2 of 3", timeout=LONG)
    # Scenario 3's leftover suggestion belongs to its run, not to this one.
    expect(page.locator("#run")).not_to_contain_text("remove the effect")
    # What the robot sees follows the run: after step 1 a block waits on zone M.
    expect(page.locator("#seen")).to_contain_text("is on zone M", timeout=30_000)
    shot(page, "4-running")
    expect(page.locator("#run")).to_contain_text("the goal is reached", timeout=LONG)
    expect(page.locator("#seen")).to_have_text(
        "the blue block is on zone D; the red block is on zone A", timeout=30_000
    )
    steps = page.locator("#steps .q-expansion-item")
    expect(steps).to_have_count(3)
    for i in range(3):
        expect(steps.nth(i)).to_contain_text(f"{i + 1}. moveObject")
        expect(steps.nth(i)).to_contain_text("as expected")
        expect(steps.nth(i)).not_to_contain_text("not as expected")
    steps.nth(2).get_by_text("3. moveObject").click()  # opened: expected beside observed
    expect(steps.nth(2)).to_contain_text("Observed")
    expect(steps.nth(2)).to_contain_text("the red block is on zone A")
    shot(page, "4-swapped")


def plan_the_swap(page: Page) -> None:
    """Blue on A, red on D, set out with the menus; the swap planned in 3 steps."""
    arrange(page, red="D", blue="A")
    expect(page.locator("#seen")).to_have_text(
        "the blue block is on zone A; the red block is on zone D", timeout=30_000
    )
    plan(page, ("red", "A"), ("blue", "D"))
    expect(page.locator("#plan")).to_contain_text("Plan: 3 step(s)", timeout=30_000)


def test_a_block_moved_by_hand_during_a_run_makes_the_robot_replan(taught_page: Page) -> None:
    page = taught_page
    plan_the_swap(page)
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Step").click()
    expect(page.locator("#progress")).to_contain_text("step 1 of 3 done", timeout=LONG)
    # The person puts the blue block back on A with the mouse.
    start = screen_position(page, "block:blue_block")
    end = world_to_screen(page, (0.62, -0.55, TABLE + BLOCK / 2))
    drag(page, start, end)
    expect(page.locator("#seen")).to_contain_text("the blue block is on zone A", timeout=30_000)
    shot(page, "hand-moved")
    page.get_by_role("button", name="Run", exact=True).click()
    expect(page.locator("#run")).to_contain_text("the goal is reached", timeout=LONG)
    expect(page.locator("#run")).to_contain_text("The scene changed")
    shot(page, "hand-replanned")


def test_a_step_refused_while_the_plan_runs_stops_the_run(taught_page: Page) -> None:
    page = taught_page
    plan_the_swap(page)
    last = page.locator("#plan li").nth(2)
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Run", exact=True).click()
    expect(page.locator("#progress")).to_contain_text("step 1 of 3", timeout=LONG)
    page.get_by_role("tab", name="Ask").click()
    last.get_by_role("button", name="not allowed").click()
    # The robot stops at the next step instead of going on with a plan the person objects to.
    expect(page.locator("#plan")).to_contain_text("is not allowed, you said", timeout=LONG)
    shot(page, "refused-while-running")
    page.get_by_role("tab", name="Run").click()
    expect(page.locator("#run")).to_contain_text("Run finished: stopped")
    expect(page.locator("#run")).not_to_contain_text("the goal is reached")
    # The cell as the tests after this one find it: the swap done.
    arrange(page, red="A", blue="D")
    expect(page.locator("#seen")).to_have_text(
        "the blue block is on zone D; the red block is on zone A", timeout=30_000
    )


def test_reloading_and_a_second_tab_show_the_same_session(
    taught_page: Page, browser: Browser, taught: Studio
) -> None:
    page = taught_page
    plan(page, ("red", "M"))
    expect(page.locator("#plan")).to_contain_text("Plan: 1 step(s)", timeout=30_000)
    said = "#plan li .step-text"  # the step's sentence, beside its "not allowed" button
    step = page.locator(said).inner_text()
    assert step.startswith("moveObject the red block")
    page.reload()
    expect(page.locator("#action-card")).to_contain_text("zone ?to is empty", timeout=30_000)
    page.get_by_role("tab", name="Ask").click()
    expect(page.locator(said)).to_have_text(step, timeout=30_000)
    other = browser.new_page()
    other.goto(taught.url)
    expect(other.locator("#action-card")).to_contain_text("zone ?to is empty", timeout=30_000)
    other.get_by_role("tab", name="Log").click()
    expect(other.locator("#log")).to_contain_text("planned: plan of 1 step(s)")
    shot(other, "second-tab")
    other.close()


def test_a_goal_set_by_dragging_blocks_in_the_goal_view(taught_page: Page) -> None:
    page = taught_page
    page.get_by_role("tab", name="Ask").click()
    page.get_by_role("button", name="Start from what the robot sees").click()
    seen = page.locator("#seen").inner_text()
    arranged = page.locator("#goal-arrangement")
    for fact in seen.split("; "):
        expect(arranged).to_contain_text(fact, timeout=30_000)
    free = next(z for z in load_scene().zones if f"zone {z.name}" not in seen)
    target = free.name
    start = screen_position(page, "goal:red_block", view=".goal-view")
    end = world_to_screen(page, (free.x, free.y, TABLE + BLOCK / 2), view=".goal-view")
    drag(page, start, end)
    expect(arranged).to_contain_text(f"the red block is on zone {target}", timeout=30_000)
    shot(page, "goal-view")
    page.get_by_role("button", name="Plan for this arrangement").click()
    expect(page.locator("#plan")).to_contain_text("Plan: 1 step(s)", timeout=30_000)
    expect(page.locator("#plan li")).to_contain_text(f"the red block is on zone {target}")


def test_dragging_the_cups_target_moves_the_arm(taught_page: Page) -> None:
    page = taught_page
    hands = Hands(page)
    before = hands.cup()
    start = screen_position(page, "cup target")
    drag(page, start, world_to_screen(page, (0.55, -0.45, 1.0)))
    deadline = time.monotonic() + 40
    while time.monotonic() < deadline and abs(hands.cup()[1] - before[1]) < 0.2:
        time.sleep(0.2)
    after = hands.cup()
    assert after[1] - before[1] > 0.2, (before, after)  # towards the table, as dragged
    shot(page, "target-dragged")
    page.get_by_role("button", name="Park").click()
    expect(page.locator("#status")).to_have_text("ready", timeout=60_000)


def test_off_loopback_the_token_is_required(browser: Browser, tmp_path: Path) -> None:
    server = Studio(tmp_path, host="0.0.0.0")
    try:
        assert "?token=" in server.url
        bare = server.url.split("?")[0]
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(bare, timeout=30)
        assert refused.value.code == 401
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(bare + "studio/camera.png", timeout=30)
        page = browser.new_page()
        page.goto(bare)
        expect(page.get_by_text("the studio needs its token")).to_be_visible()
        page.goto(server.url)
        expect(page.locator("#cup")).to_contain_text("cup at", timeout=30_000)
        page.goto(bare)  # the cookie is remembered
        expect(page.locator("#cup")).to_contain_text("cup at", timeout=30_000)
        page.close()
    finally:
        server.close()


def test_blocks_of_every_shape_are_drawn_as_they_are(
    browser: Browser, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """A cell with a slab, a cube, a roof and two discs: the page says where each stands, and
    the 3D view draws each in its shape, where the simulator has it."""
    folder = tmp_path_factory.mktemp("shapes")
    scene = folder / "shapes.toml"
    scene.write_text(MIXED)
    server = Studio(folder / "library", scene=scene)
    try:
        page = open_page(browser, server)
        seen = page.locator("#seen")
        expect(seen).to_contain_text("the green roof is on the blue block", timeout=30_000)
        # Two discs of different widths: each says its size.
        expect(seen).to_contain_text("the small orange disc is on the big yellow disc")
        expect(seen).to_contain_text("the blue block is on the red slab")
        screen_position(page, "block:green_roof")  # the view has placed the blocks
        scene_id = page.eval_on_selector(".cell-view", "e => e.id.slice(1)")
        drawn = page.evaluate(
            """id => {
                const c = getElement(id), out = {};
                for (const o of c.objects.values()) {
                    const m = o.mesh;
                    if (!m || !m.name.startsWith("block:") || !m.visible) continue;
                    m.geometry.computeBoundingBox();
                    const b = m.geometry.boundingBox.clone().applyMatrix4(m.matrixWorld);
                    const x = (b.min.x + b.max.x) / 2, y = (b.min.y + b.max.y) / 2;
                    out[m.name.slice(6)] = [m.geometry.type, b.max.z, b.min.z, x, y];
                }
                return out;
            }""",
            scene_id,
        )
        shot(page, "shapes")
    finally:
        server.close()
    kinds = {name: kind for name, (kind, *_) in drawn.items()}
    assert kinds == {
        "red_slab": "BoxGeometry",
        "blue_block": "BoxGeometry",
        "green_roof": "ExtrudeGeometry",
        "yellow_disc": "CylinderGeometry",
        "orange_disc": "CylinderGeometry",
        "purple_roof": "ExtrudeGeometry",
    }
    # Tops and bottoms as the scene file's sizes put them (heights 0.3, 1, 0.5 of the widths).
    slab, cube, roof = 0.075 * 0.3, 0.045, 0.055 * 0.5
    for name, (bottom, top) in {
        "red_slab": (0.0, slab),
        "blue_block": (slab, slab + cube),
        "green_roof": (slab + cube, slab + cube + roof),
        "yellow_disc": (0.0, 0.065 * 0.35),
    }.items():
        _, high, low, _, _ = drawn[name]
        assert abs(low - TABLE - bottom) < 0.004 and abs(high - TABLE - top) < 0.004, name
    # Over the zones the file puts them on (the stacks on D and A, the lone roof on M).
    zones = {"red_slab": (0.62, -0.15), "green_roof": (0.62, -0.15), "yellow_disc": (0.62, -0.55),
             "orange_disc": (0.62, -0.55), "purple_roof": (0.47, -0.35)}  # fmt: skip
    for name, (x, y) in zones.items():
        _, _, _, seen_x, seen_y = drawn[name]
        assert abs(seen_x - x) < 0.006 and abs(seen_y - y) < 0.006, name


def test_a_step_refused_in_the_plan_teaches_the_rule_it_broke(
    browser: Browser, planner: Planner, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """The Tower of Hanoi: the plan puts the green disc on the red one; the person presses
    "not allowed" on that step, is offered the size rule, accepts it, and the new plan keeps
    every disc on a larger one."""
    folder = tmp_path_factory.mktemp("hanoi")
    task = TASKS["hanoi"]
    store = ActionLibrary(folder / "library", cell_vocabulary())
    TaskStudy(Workbench(SymbolicWorld(task.scene), planner, store), task).teach(TaskRecord(task))
    server = Studio(folder / "library", scene=scene_file(task.scene, folder / "hanoi.toml"))
    try:
        page = open_page(browser, server)
        page.get_by_role("tab", name="Ask").click()
        page.get_by_label("…or say it").fill(task.goal)
        page.get_by_role("button", name="Plan", exact=True).click()
        steps = page.locator("#plan li")
        expect(steps).to_have_count(7, timeout=LONG)
        wrong = steps.filter(has_text="the middle-sized green disc is on the small red disc")
        expect(wrong).to_have_count(1)
        wrong.get_by_role("button", name="not allowed").click()
        box = page.locator("#plan")
        expect(box).to_contain_text(
            "(stack green_disc M red_disc) is not allowed, you said", timeout=LONG
        )
        fix = page.get_by_role(
            "button", name="add the condition 'the disc ?obj is smaller than the disc ?to'"
        )
        expect(fix).to_be_visible()
        expect(steps).to_have_count(0)  # the refused plan is gone
        shot(page, "hanoi-refused")
        fix.click()
        expect(box).to_contain_text("Plan: 7 step(s)", timeout=LONG)
        expect(steps).to_have_count(7)
        expect(box).not_to_contain_text("green disc is on the small red disc")
        expect(box).not_to_contain_text("is not allowed, you said")
        shot(page, "hanoi-replanned")
    finally:
        server.close()
    (refused,) = ActionLibrary(folder / "library", cell_vocabulary()).get("stack").action.refusals
    assert refused.role_map["to"] == "red_disc"
