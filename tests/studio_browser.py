"""What the studio's browser tests share: a studio server of its own, a real Chromium driven by
Playwright, and a person's hands on the page (keys, clicks, drags)."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from playwright.sync_api import Page, expect

from demoplan.cli import main

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
#: Where screenshots go (a CI artefact folder).
SHOTS = Path(
    os.environ.get("DEMOPLAN_ARTIFACTS", Path(__file__).parents[1] / "build" / "artifacts")
)
PARK = (0.45, -0.88, 1.05)
STEP = 0.01


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Studio:
    """`demoplan studio` as a person starts it, in a process of its own."""

    def __init__(self, library: Path, host: str = "127.0.0.1", scene: Path | None = None) -> None:
        self.port = free_port()
        # NiceGUI changes how it serves under pytest: the server must not know it is in one.
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "NICEGUI_"))}
        command = [sys.executable, "-m", "demoplan.cli", "studio", "--library", str(library),
                   "--host", host, "--port", str(self.port)]  # fmt: skip
        if scene is not None:
            command += ["--scene", str(scene)]
        self.process = subprocess.Popen(
            command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        if not self.ready.wait(120):
            self.close()
            raise AssertionError("the studio did not start:\n" + "".join(self.lines))
        printed = next(line for line in self.lines if "open http" in line)
        self.url = printed.split("open ", 1)[1].strip().replace("localhost", "127.0.0.1")

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.append(line)
            if "the studio is ready" in line:
                self.ready.set()

    def close(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(10)


def teach_final_move(library: Path) -> Path:
    """The paper's final moveObject (any block, any zones, the target zone empty) in `library`,
    taught on the command line."""
    flags = ["--library", str(library)]
    assert main(["teach", "moveObject", "--block", "red_block", "--to", "A", *flags]) == 0
    edits = ["--generalise", "obj", "--generalise", "from", "--generalise", "to",
             "--add", "zone ?to is empty", "--add-effect", "zone ?from is empty",
             "--add-effect", "zone ?to is not empty"]  # fmt: skip
    assert main(["actions", "edit", "moveObject", *edits, *flags]) == 0
    return library


def shot(page: Page, name: str) -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"studio-{name}.png"
    page.screenshot(path=str(path))
    return path


def choose(page: Page, select: Any, option: str) -> None:
    """Pick an option of a drop-down, as a person does: open it, click the option."""
    select.click()
    page.get_by_role("option", name=option, exact=True).click()
    expect(page.get_by_role("option", name=option, exact=True)).to_have_count(0)


def arrange(page: Page, **where: str) -> None:
    """Set the cell out with the page's menus: block colour → zone name, or "" to leave it out."""
    for colour, zone in where.items():
        choose(
            page,
            page.locator(f"[data-block={colour}_block]"),
            f"zone {zone}" if zone else "not in the cell",
        )
    page.get_by_role("button", name="Arrange").click()


class Hands:
    """Teleoperation with the keys: the cup's target moves a centimetre a press."""

    def __init__(self, page: Page) -> None:
        self.page = page
        self.target = list(PARK)

    def cup(self) -> list[float]:
        text = self.page.locator("#cup").inner_text()
        found = re.search(r"cup at (\S+) (\S+) ([^\s,]+)", text)
        assert found, text
        return [float(v) for v in found.groups()]

    def go(self, x: float | None = None, y: float | None = None, z: float | None = None) -> None:
        keys: list[str] = []
        axes = (
            (x, "ArrowDown", "ArrowUp"),
            (y, "ArrowRight", "ArrowLeft"),
            (z, "PageUp", "PageDown"),
        )
        for axis, (want, plus, minus) in enumerate(axes):
            if want is None:
                continue
            steps = round((want - self.target[axis]) / STEP)
            keys += [plus if steps > 0 else minus] * abs(steps)
            self.target[axis] += steps * STEP
        for key in keys:
            self.page.keyboard.press(key)
        self.settle()

    def settle(self, seconds: float = 40) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if max(abs(a - b) for a, b in zip(self.cup(), self.target, strict=True)) < 0.004:
                return
            time.sleep(0.2)
        raise AssertionError(f"the cup at {self.cup()} never reached {self.target}")

    def suction(self) -> None:
        self.page.keyboard.press(" ")
        time.sleep(0.5)


def screen_position(page: Page, name: str, view: str = ".cell-view") -> tuple[float, float]:
    """Where an object of a 3D view (by name) is on the screen, once the view has placed it
    there: a freshly loaded view holds its objects at the origin until their poses arrive."""
    scene_id = page.eval_on_selector(view, "e => e.id.slice(1)")
    handle = page.wait_for_function(
        """([id, name]) => {
            const c = getElement(id);
            const o = [...c.objects.values()].find(o => o.mesh && o.mesh.name === name);
            if (!o || o.mesh.position.lengthSq() === 0) return null;
            const v = o.mesh.getWorldPosition(new o.mesh.position.constructor()).project(c.camera);
            const r = c.renderer.domElement.getBoundingClientRect();
            const x = r.left + (v.x + 1) / 2 * r.width, y = r.top + (1 - v.y) / 2 * r.height;
            const inside = x >= r.left && x <= r.right && y >= r.top && y <= r.bottom;
            return inside ? [x, y] : null;
        }""",
        arg=[scene_id, name],
        timeout=30_000,
    )
    x, y = handle.json_value()
    return float(x), float(y)


def world_to_screen(
    page: Page, point: tuple[float, float, float], view: str = ".cell-view"
) -> tuple[float, float]:
    scene_id = page.eval_on_selector(view, "e => e.id.slice(1)")
    x, y = page.evaluate(
        """([id, p]) => {
            const c = getElement(id);
            const v = c.camera.position.clone().set(p[0], p[1], p[2]).project(c.camera);
            const r = c.renderer.domElement.getBoundingClientRect();
            return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
        }""",
        [scene_id, list(point)],
    )
    return float(x), float(y)


def drag(page: Page, start: tuple[float, float], end: tuple[float, float]) -> None:
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=15)
    page.mouse.up()
