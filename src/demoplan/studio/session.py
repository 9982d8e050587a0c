"""The studio's one session: the work cell and the workbench on a thread of their own.

MuJoCo's offscreen renderer belongs to the thread that made it, and the physics must not be
stepped from two threads; so one thread owns the cell and the workbench, and every operation a
page asks for runs there, one at a time, in order (`call`). The web server's event loop never
waits on the physics: a page awaits the call's future.

What a page shows of the cell comes from snapshots the simulation thread takes while the arm
moves (at most `fps` a second, and none while nothing moves), and from the workbench's events,
which are handed to the event loop as they happen. A person's hand can act on the cell at any
time, also in the middle of a motion: those requests go into a queue the simulation reads at
every control step, so they never wait behind a running plan. While a page watches, the
simulation keeps to real time (`speed` × the wall clock), so motions can be followed.
"""

from __future__ import annotations

import asyncio
import contextlib
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from demoplan.errors import DemoplanError
from demoplan.execution.cell import CellWorld
from demoplan.library import ActionLibrary
from demoplan.planning import Planner, make_planner
from demoplan.robots.sim import SimulatedCell
from demoplan.scene.model import Scene
from demoplan.workbench import Event, Workbench
from demoplan.world.cell import cell_vocabulary

T = TypeVar("T")
#: The bodies drawn as the arm, in the order a snapshot gives their poses.
ARM_BODIES = (
    "right_upper_shoulder",
    "right_lower_shoulder",
    "right_upper_elbow",
    "right_lower_elbow",
    "right_upper_forearm",
    "right_lower_forearm",
    "right_wrist",
    "suction_cup",
)


@dataclass(frozen=True)
class Snapshot:
    """Where everything is at one moment of the simulation."""

    version: int
    time: float
    blocks: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]  # name → (xyz, wxyz)
    arm: tuple[tuple[float, ...], ...]  # per ARM_BODIES: x, y, z, qw, qx, qy, qz
    cup_target: tuple[float, float, float]
    #: Where the cup's face is (the point that takes hold of a block).
    cup: tuple[float, float, float]
    suction: bool
    held: str | None


@dataclass
class _Pace:
    """Keeps the simulation to `speed` times the wall clock while it is on."""

    speed: float = 1.0
    on: bool = False
    wall: float = 0.0
    sim: float = 0.0

    def start(self, sim_time: float) -> None:
        self.wall, self.sim, self.on = time.perf_counter(), sim_time, True

    def wait(self, sim_time: float) -> None:
        if not self.on or self.speed <= 0:
            return
        ahead = (sim_time - self.sim) / self.speed - (time.perf_counter() - self.wall)
        if ahead > 0:
            time.sleep(min(ahead, 0.1))


@dataclass
class StudioSession:
    """Everything the studio's pages share. `open()` starts the simulation thread."""

    scene: Scene
    library: Path
    fps: float = 30.0
    speed: float = 1.0
    version: int = 0
    snapshot: Snapshot | None = None
    listeners: list[Callable[[Event], None]] = field(default_factory=list)
    _pool: ThreadPoolExecutor | None = None
    _hand: queue.Queue[Callable[[SimulatedCell], None]] = field(default_factory=queue.Queue)
    _loop: asyncio.AbstractEventLoop | None = None
    _last_shot: float = 0.0
    _pace: _Pace = field(default_factory=_Pace)
    #: Set by Stop: a running plan ends after the step it is in.
    stop_requested: threading.Event = field(default_factory=threading.Event)
    busy: str = ""
    #: The camera's latest picture (PNG, zones labelled), and a counter of pictures taken.
    camera_png: bytes = b""
    camera_version: int = 0
    camera_every: float = 0.25
    _last_picture: float = 0.0

    # -- lifecycle --------------------------------------------------------------------------

    def open(self, loop: asyncio.AbstractEventLoop | None = None) -> StudioSession:
        self._loop = loop
        self._pace.speed = self.speed
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cell")
        self._pool.submit(self._build).result()
        return self

    def close(self) -> None:
        if self._pool is None:
            return
        self._pool.submit(self._teardown).result()
        self._pool.shutdown(wait=True)
        self._pool = None

    def _build(self) -> None:
        self.planner: Planner = make_planner()
        self.world = CellWorld(self.scene).connect()
        self.bench = Workbench(
            self.world,
            self.planner,
            ActionLibrary(self.library, cell_vocabulary()),
            pictures=False,
        )
        self.bench.events.subscribe(self._forward)
        self.bench.load_scene(self.scene)
        self.world.cell.add_listener(self._tick)
        self._take_snapshot(force=True)
        self._take_picture(force=True)

    def _teardown(self) -> None:
        self.world.close()
        self.planner.close()

    # -- running things on the simulation thread ------------------------------------------

    async def call(self, fn: Callable[[Workbench], T], busy: str = "") -> T:
        """Run `fn(workbench)` on the simulation thread; awaitable from a page."""
        return await asyncio.wrap_future(self.submit(fn, busy))

    def submit(self, fn: Callable[[Workbench], T], busy: str = "") -> Future[T]:
        assert self._pool is not None, "the session is not open"
        self._queued += 1

        def run() -> T:
            self._queued -= 1
            self.busy = busy
            before = self.version
            try:
                return fn(self.bench)
            finally:
                self.busy = ""
                self._take_snapshot(force=True)
                self._take_picture(force=True)
                if self.version != before:
                    self._look()

        return self._pool.submit(run)

    def live(self, fn: Callable[[Workbench], T]) -> Callable[[Workbench], T]:
        """`fn` with the simulation kept to real time while it runs (motions a person watches)."""

        def paced(bench: Workbench) -> T:
            self._pace.start(self.world.cell.time)
            try:
                return fn(bench)
            finally:
                self._pace.on = False

        return paced

    def by_hand(self, action: Callable[[SimulatedCell], None]) -> None:
        """A person's hand acts on the cell at the next control step, whatever is running."""
        self._hand.put(action)
        if not self.busy:
            self.submit(lambda bench: self.world.cell.advance(0.3))

    # -- from the simulation thread ---------------------------------------------------------

    def _tick(self, cell: Any) -> None:
        while True:
            try:
                action = self._hand.get_nowait()
            except queue.Empty:
                break
            action(cell)
        self._pace.wait(cell.time)
        self._take_snapshot()
        self._take_picture()

    def _take_snapshot(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self._last_shot < 1.0 / self.fps:
            return
        self._last_shot = now
        cell = self.world.cell
        blocks = {
            name: (tuple(map(float, p)), tuple(map(float, q)))
            for name, (p, q) in cell.block_poses().items()
        }
        arm = tuple((*map(float, p), *map(float, q)) for p, q in cell.body_poses(ARM_BODIES))
        x, y, z = (float(v) for v in np.asarray(cell.ee_target))
        cx, cy, cz = (float(v) for v in cell.ee_pose().position)
        previous = self.snapshot
        moved = (
            previous is None
            or previous.blocks != blocks
            or previous.arm != arm
            or previous.suction != cell.suction
        )
        if moved:
            self.version += 1
            self.snapshot = Snapshot(
                self.version,
                cell.time,
                blocks,
                arm,
                (x, y, z),
                (cx, cy, cz),
                cell.suction,
                cell.held,
            )

    def _take_picture(self, force: bool = False) -> None:
        """The camera's view for the page, when the cell changed (at most every
        `camera_every` s while the arm moves, unless `force`)."""
        now = time.perf_counter()
        if self.snapshot is None or (not force and now - self._last_picture < self.camera_every):
            return
        if self.camera_version and self._pictured == self.snapshot.version:
            return  # nothing moved since: the picture would be the same
        import cv2

        from demoplan.execution.cell import label_zones

        self._last_picture = now
        self._pictured = self.snapshot.version
        frame = self.world.cell.frame(self.world.scene.perception_camera)
        ok, data = cv2.imencode(
            ".png", np.ascontiguousarray(label_zones(frame, self.world.scene)[:, :, ::-1])
        )
        if ok:
            self.camera_png = data.tobytes()
            self.camera_version += 1

    _pictured: int = -1
    #: Calls waiting for the simulation thread, and whether the arm is being let settle.
    _queued: int = 0
    _settling: bool = False

    # -- what pages ask for (each runs on the simulation thread) -----------------------------

    def _look(self) -> None:
        """Let the camera read the cell again after it changed, so pages say what it sees."""
        with contextlib.suppress(DemoplanError):  # a look for the page never fails the call
            self.bench.perceive()

    def world_scene(self) -> Scene:
        return self.world.scene

    @property
    def history(self) -> list[Event]:
        return list(self.bench.events.events)

    def log_json(self) -> list[dict[str, Any]]:
        return self.bench.events.to_json()

    def nudge(self, delta: np.ndarray) -> None:
        """Teleoperation: move the cup's target by `delta`; the arm follows in real time (and
        goes on following once the keys stop: `_settle`)."""
        cell = self.world.cell
        cell.set_ee_target(np.asarray(cell.ee_target) + delta)
        self._follow(0.02)
        self._settle_soon()

    def move_target(self, goal: np.ndarray) -> None:
        cell = self.world.cell
        cell.set_ee_target(np.clip(goal, cell.workspace.low, cell.workspace.high))
        self._settle_soon()

    def toggle_suction(self) -> None:
        cell = self.world.cell
        cell.set_suction(not cell.suction)
        self._follow(0.1)

    def _settle_soon(self) -> None:
        if not self._settling and self._pool is not None:
            self._settling = True
            self._pool.submit(self._settle)

    def _settle(self) -> None:
        """Let the arm reach its target, a little at a time, giving way to whatever a person
        asks meanwhile (the next key press, say) and coming back after it."""
        self._settling = False
        cell = self.world.cell
        for _ in range(60):  # at most 3 s at a time
            if self._queued:
                self._settle_soon()
                return
            before = cell.ee_pose().position
            self._follow(0.05)
            here = cell.ee_pose().position
            close = float(np.linalg.norm(here - np.asarray(cell.ee_target))) < 0.002
            if close and float(np.linalg.norm(here - before)) < 0.0005:
                return

    def park(self) -> None:
        self._pace.start(self.world.cell.time)
        try:
            self.world.cell.park()
        finally:
            self._pace.on = False

    def _follow(self, seconds: float) -> None:
        self._pace.start(self.world.cell.time)
        try:
            self.world.cell.advance(seconds)
        finally:
            self._pace.on = False

    def stop_and_learn(self, bench: Workbench, name: str) -> Any:
        """Stop recording; the action is learned (or learns again) and saved."""
        view = bench.stop_demonstration(name)
        bench.save(view.name)
        return bench.view(view.name)

    def run_to_end(self, bench: Workbench) -> Any:
        """Execute the plan step by step until it ends or a person presses Stop."""
        run = bench.running or bench.start_run()
        while not run.done:
            if self.stop_requested.is_set():
                self.stop_requested.clear()
                return bench.stop()
            bench.step()
        if bench.library is not None and bench.session.dirty:
            bench.save()
        return bench.last_execution

    def _forward(self, event: Event) -> None:
        for listener in list(self.listeners):
            if self._loop is not None and self._loop.is_running():
                self._loop.call_soon_threadsafe(listener, event)
            else:
                listener(event)
