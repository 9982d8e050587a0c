"""The studio's responsiveness in headless Chromium: click → page updated, frame rate, server CPU.

Each figure is timed in the page itself: a script clicks the element and a MutationObserver
notes when the part of the page that should change shows the new text, so the time covers the
round trip to the server, the workbench operation and the page's update. Nothing is read from
the studio's own code: the page's text, the browser's renderer and the kernel's process clock.

- an edit: switching the role "obj" of the taught action (any block ↔ the red block), the card
  rebuilt;
- a plan: the goal said in words, Plan clicked, until the numbered steps show, in cells of
  2–6 blocks (6 colours: the cell's perceiver tells blocks by colour, so 6 is its most);
- Stop → card: a demonstration teleoperated with the keys (the red block between zones D and A,
  each one a new action), Stop clicked, until the card shows the new action's conditions;
- frame rate: the 3D view's renders per second (three.js `renderer.info`) and the arm's pose
  updates received per second, while a plan runs and while nothing moves;
- server CPU: the studio process's CPU time (/proc) over the same windows, as % of one core.

Results go to docs/benchmarks.md between the studio markers.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / "tests"))

from playwright.sync_api import Browser, Page, expect, sync_playwright  # noqa: E402

from demoplan.scene.model import COLOURS, reachable  # noqa: E402
from report import cpu, write_section  # noqa: E402
from studio_browser import CHROMIUM, FLAGS, Hands, Studio, teach_final_move  # noqa: E402

START, END = "<!-- studio:start -->", "<!-- studio:end -->"
TABLE, BLOCK = 0.75, 0.045

#: Click `click`, then wait until `watch`'s text matches `pattern`; the milliseconds between.
TIME_CLICK = """async ([click, watch, pattern]) => {
    const watched = document.querySelector(watch);
    const wanted = new RegExp(pattern);
    return await new Promise((resolve, reject) => {
        const started = performance.now();
        const done = () => {
            if (!wanted.test(watched.innerText)) return;
            observer.disconnect();
            resolve(performance.now() - started);
        };
        const observer = new MutationObserver(done);
        observer.observe(watched, {subtree: true, childList: true, characterData: true});
        setTimeout(() => { observer.disconnect(); reject(new Error("no update: " + pattern)); },
                   120000);
        document.querySelector(click).click();
    });
}"""

#: Whether the arm's meshes are in the 3D view (they load after the page).
ARM_LOADED = """() => {
    const view = getElement(document.querySelector(".cell-view").id.slice(1));
    return [...view.objects.values()].some(o => o.component && o.component.set_poses);
}"""
#: From now on, count the arm's pose updates the 3D view receives.
COUNT_UPDATES = """() => {
    const view = getElement(document.querySelector(".cell-view").id.slice(1));
    const arm = [...view.objects.values()]
        .map(o => o.component).find(c => c && typeof c.set_poses === "function");
    if (window.armUpdates === undefined) {
        window.armUpdates = 0;
        const pose = arm.set_poses.bind(arm);
        arm.set_poses = (poses) => { window.armUpdates += 1; pose(poses); };
    }
}"""
COUNTERS = """() => {
    const view = getElement(document.querySelector(".cell-view").id.slice(1));
    return [view.renderer.info.render.frame, window.armUpdates, performance.now()];
}"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edits", type=int, default=30, help="role switches timed")
    parser.add_argument("--plans", type=int, default=12, help="plans timed per cell size")
    parser.add_argument("--demos", type=int, default=4, help="demonstrations taught and timed")
    parser.add_argument("--window", type=float, default=10.0, help="seconds per rate window")
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    rows: list[tuple[str, list[float], float]] = []
    rates: dict[str, tuple[float, float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        folder = Path(tmp)
        # Stop → card, from an empty library.
        with studio(folder / "empty") as server:
            page = open_page(browser, server)
            rows.append(("Stop → learned card", stop_to_card(page, args.demos), 500))
            page.close()
        # An edit, the frame rate and the CPU, with the paper's final moveObject.
        library = teach_final_move(folder / "taught")
        with studio(library) as server:
            page = open_page(browser, server)
            rows.append(("edit (role switch) → card", edits(page, args.edits), 100))
            rates = frame_rates(page, server, args.window)
            page.close()
        # A plan, in cells of 2 to 6 blocks.
        for count in (2, 4, 6):
            scene = write_scene(folder / f"cell-{count}.toml", count)
            with studio(library, scene) as server:
                page = open_page(browser, server)
                rows.append(
                    (f"Plan → steps shown, {count} blocks", plans(page, count, args.plans), 300)
                )
                page.close()
        browser.close()
    lines = report(rows, rates, args)
    write_section(args.output, "\n".join(lines), START, END)
    print("\n".join(lines))
    return 0


@contextlib.contextmanager
def studio(library: Path, scene: Path | None = None) -> Iterator[Studio]:
    library.mkdir(parents=True, exist_ok=True)
    server = Studio(library, scene=scene)
    try:
        yield server
    finally:
        server.close()


def open_page(browser: Browser, server: Studio) -> Page:
    page = browser.new_page(viewport={"width": 1500, "height": 1000})
    page.goto(server.url)
    expect(page.locator("#cup")).to_contain_text("cup at", timeout=60_000)
    expect(page.locator("#status")).to_have_text("ready", timeout=60_000)
    return page


def timed_click(page: Page, click: str, watch: str, pattern: str) -> float:
    return float(page.evaluate(TIME_CLICK, [click, watch, pattern]))


def edits(page: Page, count: int) -> list[float]:
    page.get_by_role("tab", name="Teach").click()
    card = page.locator("#action-card")
    expect(card).to_contain_text("obj: any block", timeout=30_000)
    times = []
    for i in range(count):
        shows = "obj: the red block" if i % 2 == 0 else "obj: any block"
        times.append(timed_click(page, "[data-role=obj]", "#action-card", shows))
        expect(page.locator("#status")).to_have_text("ready", timeout=30_000)
    return times


def plans(page: Page, count: int, repeats: int) -> list[float]:
    """Alternately two goals, each moving every block one or two zones on along a row of zones."""
    page.get_by_role("tab", name="Ask").click()
    said = page.get_by_label("…or say it")
    names = [f"{c}_block" for c in list(COLOURS)[:count]]
    zones = [chr(ord("A") + i) for i in range(count + 1)]
    goals = []
    for shift in (1, 2):
        facts = [f"the {b.replace('_', ' ')} is on zone {zones[(i + shift) % len(zones)]}"
                 for i, b in enumerate(names)]  # fmt: skip
        goals.append(" and ".join(facts))
    times = []
    for i in range(repeats):
        goal = goals[i % 2]
        said.fill(goal)
        expect(said).to_have_value(goal)
        pattern = f"Goal: {goal}[\\s\\S]*Plan: \\d+ step"
        times.append(timed_click(page, "#plan-button", "#plan", pattern))
        expect(page.locator("#status")).to_have_text("ready", timeout=30_000)
    return times


def stop_to_card(page: Page, count: int) -> list[float]:
    top = TABLE + BLOCK
    zones = {"D": (0.62, -0.15), "A": (0.62, -0.55)}
    here, there = "D", "A"
    times = []
    for taught in range(1, count + 1):
        hands = Hands(page)  # Stop parks the arm: each demonstration starts from there
        hands.settle()
        # Each demonstration teaches an action of its own (the block goes back and forth, and
        # "from D to A" and "from A to D" are one action only once its zones are generalised).
        name = f"move{taught}"
        page.get_by_label("Action name").fill(name)
        page.locator("#record-button").click()
        expect(page.locator("#stop-recording")).to_be_enabled(timeout=30_000)
        hands.go(z=1.00)
        hands.go(x=zones[here][0], y=zones[here][1])
        hands.go(z=top + 0.005)
        hands.suction()
        expect(page.locator("#cup")).to_contain_text("holding the red block", timeout=30_000)
        hands.go(z=top + 0.10)
        hands.go(x=zones[there][0], y=zones[there][1])
        hands.go(z=top + 0.006)
        hands.suction()
        hands.go(z=top + 0.12)
        expect(page.locator("#status")).to_have_text("ready", timeout=30_000)
        # The new action's card: what it needs is where this demonstration started.
        pattern = f"1 demonstration\\(s\\)[\\s\\S]*Needs\\s+the red block is on zone {here}"
        times.append(timed_click(page, "#stop-recording", "#action-card", pattern))
        here, there = there, here
        print(f"demonstration {taught}: Stop → card {times[-1]:.0f} ms", flush=True)
    return times


def frame_rates(page: Page, server: Studio, window: float) -> dict[str, tuple[float, float, float]]:
    """(renders/s, arm updates/s, server CPU %) while nothing moves and while a plan runs."""
    page.wait_for_function(ARM_LOADED, timeout=60_000)
    page.evaluate(COUNT_UPDATES)
    out = {"nothing moves": measure(page, server, window)}
    page.get_by_role("tab", name="Ask").click()
    said = page.get_by_label("…or say it")
    said.fill("the red block is on zone A and the blue block is on zone D")
    page.locator("#plan-button").click()
    expect(page.locator("#plan")).to_contain_text("step(s)", timeout=60_000)
    page.get_by_role("tab", name="Run").click()
    page.locator("#run-button").click()
    expect(page.locator("#progress")).to_contain_text("step", timeout=60_000)
    time.sleep(1.0)  # the arm is on its way
    out["a plan runs"] = measure(page, server, window)
    expect(page.locator("#run")).to_contain_text("Run finished", timeout=300_000)
    return out


def measure(page: Page, server: Studio, window: float) -> tuple[float, float, float]:
    frames0, updates0, at0 = page.evaluate(COUNTERS)
    cpu0, wall0 = process_cpu(server.process.pid), time.monotonic()
    time.sleep(window)
    frames1, updates1, at1 = page.evaluate(COUNTERS)
    cpu1, wall1 = process_cpu(server.process.pid), time.monotonic()
    seconds = (at1 - at0) / 1000
    return (
        (frames1 - frames0) / seconds,
        (updates1 - updates0) / seconds,
        100 * (cpu1 - cpu0) / (wall1 - wall0),
    )


def process_cpu(pid: int) -> float:
    """Seconds of CPU the process has used (all its threads), from the kernel."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def write_scene(path: Path, blocks: int) -> Path:
    """A cell with `blocks` blocks on a row of reachable zones, one zone more than blocks."""
    spots = [(x, y) for x in (0.57, 0.69, 0.43) for y in (-0.22, -0.36, -0.50, -0.64)
             if reachable(x, y)]  # fmt: skip
    assert len(spots) > blocks, "not enough reachable zones"
    text = ["[table]", "center = [0.65, -0.35]", "half_size = [0.30, 0.50]", "height = 0.75", ""]
    for i, (x, y) in enumerate(spots[: blocks + 1]):
        text += [
            "[[zones]]",
            f'name = "{chr(ord("A") + i)}"',
            f"x = {x}",
            f"y = {y}",
            "size = 0.09",
            "",
        ]
    for i, colour in enumerate(list(COLOURS)[:blocks]):
        text += ["[[blocks]]", f'colour = "{colour}"', f'zone = "{chr(ord("A") + i)}"', ""]
    text += ["[[cameras]]", 'name = "overhead"', "pos = [1.20, -0.35, 1.60]",
             "target = [0.60, -0.35, 0.75]", "fovy = 45", "",
             "[[cameras]]", 'name = "wrist"', "wrist = true", "fovy = 65", "",
             "[perception]", 'camera = "overhead"']  # fmt: skip
    path.write_text("\n".join(text) + "\n")
    return path


def p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))]


def report(
    rows: list[tuple[str, list[float], float]],
    rates: dict[str, tuple[float, float, float]],
    args: argparse.Namespace,
) -> list[str]:
    lines = [
        START,
        "## The studio in headless Chromium",
        "",
        f"- Date (UTC): {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
        f"- Command: `{' '.join([Path(sys.executable).name, *sys.argv])}`",
        f"- Machine: {platform.platform()}; {cpu()}; Python {platform.python_version()}; "
        "Debian's Chromium, headless, software WebGL (SwiftShader); the studio server and the "
        "browser on the same 2 cores",
        "",
        "| click → page updated | runs | median | p95 | target (median) | verdict |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for name, times, target in rows:
        median = statistics.median(times)
        lines.append(
            f"| {name} | {len(times)} | {median:.0f} ms | {p95(times):.0f} ms | ≤ {target} ms | "
            f"**{'PASS' if median <= target else 'FAIL'}** |"
        )
    lines += [
        "",
        f"| live view, {args.window:.0f} s windows | 3D renders/s | arm updates received/s | "
        "server CPU (% of a core) | target |",
        "|---|---:|---:|---:|---|",
    ]
    for name, (renders, updates, load) in rates.items():
        target = "≤ 5 % CPU, no updates" if name == "nothing moves" else "≥ 20 renders/s"
        lines.append(f"| {name} | {renders:.1f} | {updates:.1f} | {load:.1f} % | {target} |")
    idle, running = rates.get("nothing moves"), rates.get("a plan runs")
    if idle and running:
        lines += [
            "",
            f"Verdicts: frame rate while running **{'PASS' if running[0] >= 20 else 'FAIL'}**, "
            f"server CPU while idle **{'PASS' if idle[2] <= 5 else 'FAIL'}**, no updates while "
            f"nothing moves **{'PASS' if idle[1] == 0 else 'FAIL'}**.",
        ]
    lines += [
        "",
        "Method: the times are taken in the page (a script clicks, a MutationObserver sees the "
        "new text), so they include the socket round trip, the workbench's operation on the "
        "simulation thread and the page's update. A plan's time includes Fast Downward's search "
        "and the plan's validation; Stop's includes segmenting the recording, learning the new "
        "action and its motion, and saving the library. The 3D view draws up to 60 frames a "
        "second while something moves or a person handles the view, 4 otherwise (three.js "
        "`renderer.info` counts them); the arm's updates are counted where the view receives "
        "them. Server CPU is the studio "
        "process's own time from /proc (its planner processes not included).",
        END,
    ]
    return lines


if __name__ == "__main__":
    sys.exit(main())
