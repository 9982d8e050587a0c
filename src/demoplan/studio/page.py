"""The studio's page: the cell live, and what a person does — teach, ask, run — in one window.

A page holds no logic of its own: every button is a workbench operation run on the session's
simulation thread (`session.call`), and what the page shows comes from the workbench's views and
events. Every tab and reload shows the same session.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import Awaitable, Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from nicegui import ui
from nicegui.events import KeyEventArguments, SceneDragEventArguments

from demoplan.errors import DemoplanError
from demoplan.execution.result import Outcome
from demoplan.induction.action import Generalise, Specialise
from demoplan.induction.evidence import Support
from demoplan.scene.model import COLOURS, Block, Shape, colour_of
from demoplan.studio.arm import Arm
from demoplan.studio.arrangement import Arrangement
from demoplan.studio.session import StudioSession
from demoplan.workbench import ActionView, Event, EventKind, Fix, Workbench

#: How far (m) one key press or pad button moves the cup's target; Shift moves a quarter of it.
STEP = 0.01
BLOCK_PREFIX = "block:"
GOAL_PREFIX = "goal:"
#: How near (m) a zone's centre a block must be let go to land on it: a person aims at the zone.
SNAP = 0.08
TARGET = "cup target"
SUPPORT_WORDS = {Support.ALL: "every", Support.SOME: "some", Support.NONE: "none"}


def hex_colour(rgb: Sequence[float]) -> str:
    return "#" + "".join(f"{max(0, min(255, round(c * 255))):02x}" for c in rgb[:3])


class RenderRate:
    """A 3D view's frame-rate cap. Software WebGL draws every frame on the CPU, and three.js
    draws continuously: fast while something moves or a person handles the view, slow when
    nothing does, so a still page leaves the machine to the simulation."""

    #: three.js waits 1/fps between frames, then for the screen: a cap of 60 draws about 30
    #: frames a second here, one of 4 about 4.
    STILL, MOVING = 4, 60
    #: How long (s) the view stays fast after the last movement.
    HOLD = 1.0

    def __init__(self, view: Any) -> None:
        self.view = view
        self.until = 0.0
        view.props["fps"] = self.STILL
        # A person turning, zooming or dragging in the view: draw fast while the button is held.
        view.on("pointerdown", self.moving)
        view.on("wheel", self.moving, throttle=0.3)
        view.on("pointermove", self.moving, throttle=0.3, js_handler="(e) => e.buttons && emit()")

    def moving(self) -> None:
        self.until = time.monotonic() + self.HOLD
        if self.view.props["fps"] != self.MOVING:
            self.view.props["fps"] = self.MOVING

    def tick(self) -> None:
        if time.monotonic() > self.until and self.view.props["fps"] != self.STILL:
            self.view.props["fps"] = self.STILL


class StudioPage:
    """One browser tab's view of the shared session."""

    def __init__(self, session: StudioSession, arm_parts: list[dict[str, Any]]) -> None:
        self.session = session
        self.arm_parts = arm_parts
        self.action_name = "moveObject"
        self.seen_version = -1
        #: What the browser's view was last sent, per block, "arm" and "target".
        self.sent: dict[str, Any] = {}
        self.started_at: float | None = None
        self.goal_rows: list[tuple[Any, Any]] = []

    # -- the page ---------------------------------------------------------------------------

    def build(self) -> None:
        ui.add_head_html("<style>.step-list li { margin-bottom: 0.3em }</style>")
        # A clicked button keeps the focus, and space would press it again instead of reaching
        # the teleoperation keys: let go of the focus after every click.
        ui.add_body_html(
            "<script>document.addEventListener('click', () => setTimeout(() => {"
            " const a = document.activeElement; if (a && a.closest && a.closest('button, .q-btn'))"
            " a.blur(); }, 0), true);</script>"
        )
        with ui.header().classes("items-center justify-between bg-slate-700"):
            ui.label("demoplan studio").classes("text-lg font-bold")
            with ui.row().classes("items-center gap-2"):
                self.spinner = ui.spinner(size="sm", color="white")
                self.spinner.visible = False
                self.status = ui.label("").props("id=status")
        with ui.row().classes("w-full no-wrap items-start gap-4"):
            with ui.column().classes("w-7/12 gap-2"):
                self._cell_view()
                with ui.row().classes("w-full no-wrap items-start"):
                    self.camera = ui.interactive_image("/studio/camera.png").classes("w-80")
                    with ui.column().classes("gap-1"):
                        ui.label("The robot sees").classes("font-bold")
                        self.seen = ui.label("").props("id=seen").classes("text-sm")
                self._teleop_pad()
                self._arrange_panel()
            with ui.column().classes("w-5/12 gap-2"):
                with ui.tabs().classes("w-full") as tabs:
                    teach = ui.tab("Teach")
                    ask = ui.tab("Ask")
                    run = ui.tab("Run")
                    log = ui.tab("Log")
                    pddl = ui.tab("PDDL")
                with ui.tab_panels(tabs, value=teach).classes("w-full"):
                    with ui.tab_panel(teach):
                        self._teach_panel()
                    with ui.tab_panel(ask):
                        self._ask_panel()
                    with ui.tab_panel(run):
                        self._run_panel()
                    with ui.tab_panel(log):
                        self._log_panel()
                    with ui.tab_panel(pddl):
                        self._pddl_panel()
                self.tabs = tabs
        keyboard = ui.keyboard(on_key=self._on_key, ignore=["input", "select", "textarea"])
        keyboard.on(
            "key",
            lambda: None,
            js_handler="(e) => { if ([' ', 'PageUp', 'PageDown', 'ArrowUp', 'ArrowDown']"
            ".includes(e.key)) e.event.preventDefault(); }",
        )
        for event in self.session.history:  # what happened before this tab was opened
            self._log_line(event)
        self.session.listeners.append(self._on_event)
        ui.context.client.on_disconnect(self._forget)
        ui.timer(1.0 / self.session.fps, self._refresh_view)
        ui.timer(0.25, self._refresh_status)
        ui.timer(0.3, self._refresh_camera)
        asyncio.get_event_loop().create_task(self._initial())

    async def _initial(self) -> None:
        await self._show_seen()
        await self._show_actions()
        await self._show_plan()

    def _forget(self) -> None:
        if self._on_event in self.session.listeners:
            self.session.listeners.remove(self._on_event)

    # -- the cell in 3D -----------------------------------------------------------------------

    def _cell_view(self) -> None:
        scene = self.session.scene
        table = scene.table
        self.view = ui.scene(
            width=720,
            height=460,
            grid=False,
            on_drag_end=self._on_drag,
            background_color="#dde3ea",
        ).classes("cell-view")
        self.view_rate = RenderRate(self.view)
        with self.view:
            (cx, cy), (hx, hy) = table.center, table.half_size
            self.view.box(2 * hx, 2 * hy, 0.04).material("#f4f1ea").move(
                cx, cy, table.height - 0.02
            )
            for zone in scene.zones:
                self.view.box(zone.size, zone.size, 0.002).material("#9aa5b1").move(
                    zone.x, zone.y, table.height + 0.001
                )
                self.view.text(zone.name, "font-size: 18px; font-weight: bold").move(
                    zone.x + zone.size / 2 + 0.02, zone.y, table.height + 0.01
                )
            self.blocks: dict[str, Any] = {}
            #: Per block, how its drawing sits in the block's body frame (see `Drawn`).
            self.drawn: dict[str, Drawn] = {}
            # Every colour of the cell has a block (the scene's, or a spare cube for a stranger).
            placed = {b.colour: b for b in scene.blocks}
            for colour, rgb in COLOURS.items():
                block = placed.get(colour, Block(colour))
                drawn = draw_block(self.view, block, hex_colour(rgb))
                drawn.object.draggable().with_name(BLOCK_PREFIX + block.name).visible(False)
                self.blocks[block.name] = drawn.object
                self.drawn[block.name] = drawn
            self.arm = Arm(self.arm_parts)
            with self.view.group() as cup:
                # The suction cup: a cylinder along its body's z axis (three.js draws along y).
                self.view.cylinder(0.02, 0.02, 0.03, 16).material("#555555").rotate(
                    math.pi / 2, 0, 0
                )
            self.cup = cup
            self.target = (
                self.view.sphere(0.012)
                .material("#ff00ff", opacity=0.6)
                .draggable()
                .with_name(TARGET)
            )
        self.view.move_camera(
            x=1.45, y=-0.35, z=1.45, look_at_x=0.5, look_at_y=-0.35, look_at_z=0.85, duration=0
        )
        # The browser's scene starts empty whenever it (re)connects; the arm's poses are sent
        # by the view's own calls, which it does not replay: send them again.
        self.view.on("init", self._resend)

    def _resend(self) -> None:
        self.seen_version = -1
        self.sent.clear()

    def _refresh_view(self) -> None:
        shot = self.session.snapshot
        if shot is None or shot.version == self.seen_version:
            self.view_rate.tick()
            return  # nothing moved: nothing sent, nothing to draw anew
        self.seen_version = shot.version
        self.view_rate.moving()
        shown = {b.name for b in self.session.world_scene().blocks}
        # Only what moved is sent: a still block costs nothing while the arm moves.
        for name, box in self.blocks.items():
            pose = _rounded(shot.blocks[name]) if name in shot.blocks and name in shown else None
            if pose == self.sent.get(name, ()):
                continue
            self.sent[name] = pose
            if pose is None:
                box.visible(False)
            else:
                position, rotation = self.drawn[name].placed(*pose)
                box.move(*position).rotate_R(rotation).visible(True)
        arm = _rounded(shot.arm)
        if arm != self.sent.get("arm"):
            self.sent["arm"] = arm
            self.arm.set_poses(shot.arm[:-1])
            cup = shot.arm[-1]
            self.cup.move(cup[0], cup[1], cup[2]).rotate_R(_rotation(cup[3:]))
        target = _rounded(shot.cup_target)
        if target != self.sent.get("target"):
            self.sent["target"] = target
            self.target.move(*shot.cup_target)
        x, y, z = shot.cup
        held = f", holding the {shot.held.replace('_', ' ')}" if shot.held else ""
        self.cup_label.set_text(f"cup at {x:.3f} {y:.3f} {z:.3f}{held}")

    async def _on_drag(self, event: SceneDragEventArguments) -> None:
        name = event.object_name or ""
        if name.startswith(BLOCK_PREFIX):
            block = name.removeprefix(BLOCK_PREFIX)
            camera = await self.view.get_camera()
            x, y = self._dropped_at(*self._on_table(camera, (event.x, event.y, event.z)))
            self.session.by_hand(lambda cell: cell.put_block(block, x, y, settle=False))
            self._log_text(
                f"you put the {block.replace('_', ' ')} down by hand at ({x:.2f}, {y:.2f})"
                f" (let go at {event.x:.2f}, {event.y:.2f}, {event.z:.2f})"
            )
        elif name == TARGET:
            goal = np.array([event.x, event.y, event.z])
            self._call(lambda bench: self.session.move_target(goal), "moving the arm")

    def _on_table(self, camera: Any, point: Sequence[float]) -> tuple[float, float]:
        """Where the line of sight through a dragged object's last position meets the table:
        the view drags in a plane facing the camera, a hand puts things on the table."""
        eye = np.array([camera["position"][k] for k in ("x", "y", "z")], dtype=float)
        seen = np.asarray(point, dtype=float)
        table = self.session.scene.table.height + 0.02
        ray = seen - eye
        if abs(ray[2]) < 1e-9:
            return float(seen[0]), float(seen[1])
        t = (table - eye[2]) / ray[2]
        x, y, _ = eye + t * ray
        return float(x), float(y)

    def _dropped_at(self, x: float, y: float) -> tuple[float, float]:
        """Where a block dropped by hand comes down: on the zone the hand let go over (within
        `SNAP` of its centre), else where it was let go."""
        zones = self.session.scene.zones
        nearest = min(zones, key=lambda z: math.hypot(z.x - x, z.y - y), default=None)
        if nearest is not None and math.hypot(nearest.x - x, nearest.y - y) < SNAP:
            return nearest.x, nearest.y
        return x, y

    # -- teleoperation ------------------------------------------------------------------------

    def _teleop_pad(self) -> None:
        with ui.row().classes("items-center gap-1"):
            ui.label("Arm:").classes("font-bold")
            for text, delta in (
                ("←", (0.0, -STEP, 0.0)),
                ("→", (0.0, STEP, 0.0)),
                ("↑", (-STEP, 0.0, 0.0)),
                ("↓", (STEP, 0.0, 0.0)),
                ("Up", (0.0, 0.0, STEP)),
                ("Down", (0.0, 0.0, -STEP)),
            ):
                ui.button(text, on_click=lambda d=delta: self._nudge(d)).props("dense outline")
            self.suction = ui.button("Suction", on_click=self._toggle_suction).props("dense")
            ui.button(
                "Park", on_click=lambda: self._call(lambda b: self.session.park(), "parking")
            ).props("dense outline")
            self.cup_label = ui.label("").props("id=cup").classes("text-xs font-mono")
        with ui.row().classes("items-center gap-2"):
            self.name_input = (
                ui.input("Action name", value=self.action_name).props("dense").classes("w-40")
            )
            self.record_button = ui.button("Record", on_click=self._record).props(
                "color=red id=record-button"
            )
            self.stop_record_button = ui.button("Stop", on_click=self._stop_recording).props(
                "id=stop-recording"
            )
            self.stop_record_button.disable()
            ui.label("keys: arrows, PageUp/PageDown, space for suction").classes("text-xs")

    def _on_key(self, event: KeyEventArguments) -> None:
        if not event.action.keydown:
            return
        step = STEP / 4 if event.modifiers.shift else STEP
        # As the camera shows the cell: left and right along y, up and down the screen along x.
        moves = {
            "ArrowLeft": (0.0, -step, 0.0),
            "ArrowRight": (0.0, step, 0.0),
            "ArrowUp": (-step, 0.0, 0.0),
            "ArrowDown": (step, 0.0, 0.0),
            "PageUp": (0.0, 0.0, step),
            "PageDown": (0.0, 0.0, -step),
        }
        if event.key.name in moves:
            self._nudge(moves[event.key.name])
        elif event.key.space:
            self._toggle_suction()

    def _nudge(self, delta: Sequence[float]) -> None:
        self._call(lambda bench: self.session.nudge(np.asarray(delta)), "")

    def _toggle_suction(self) -> None:
        self._call(lambda bench: self.session.toggle_suction(), "")

    def _record(self) -> None:
        async def start() -> None:
            await self.session.call(lambda bench: bench.start_demonstration(), "recording")
            self.record_button.disable()
            self.stop_record_button.enable()

        self._spawn(start())

    def _stop_recording(self) -> None:
        name = (self.name_input.value or "moveObject").strip()

        async def stop() -> None:
            view = await self.session.call(
                lambda bench: self.session.stop_and_learn(bench, name), "learning the action"
            )
            self.action_name = view.name
            self.record_button.enable()
            self.stop_record_button.disable()
            self.tabs.set_value("Teach")
            await self._show_actions()

        self._spawn(stop())

    # -- teach: the learned action ------------------------------------------------------------

    def _arrange_panel(self) -> None:
        """Where the blocks stand: a person sets the cell out (or drags blocks in the view)."""
        scene = self.session.scene
        choices = {"": "not in the cell", **{z.name: f"zone {z.name}" for z in scene.zones}}
        with ui.row().classes("items-center gap-1"):
            ui.label("Set the cell out:").classes("font-bold")
            self.placements: dict[str, Any] = {}
            for block in scene.blocks:
                ui.label(block.name.replace("_", " "))
                where = block.zone or ""
                self.placements[block.name] = ui.select(choices, value=where).props(
                    f"dense data-block={block.name}"
                )
            ui.button("Arrange", on_click=self._arrange).props("dense outline id=arrange")

    def _arrange(self) -> None:
        placements = {name: s.value for name, s in self.placements.items() if s.value}
        self._call(lambda bench: bench.arrange(placements), "setting the cell out")

    def _teach_panel(self) -> None:
        self.action_select = ui.select([], label="Action", on_change=self._pick_action).classes(
            "w-48"
        )
        self.card = ui.column().classes("w-full gap-1").props("id=action-card")

    def _pick_action(self, event: Any) -> None:
        if event.value:
            self.action_name = event.value
            self._spawn(self._show_actions())

    async def _show_actions(
        self, first: Callable[[Workbench], Any] | None = None, busy: str = ""
    ) -> None:
        """The card of the chosen action, after `first` (an edit) if given: one trip to the
        simulation thread for both, so an edit shows at once."""
        wanted = self.action_name

        def read(bench: Workbench) -> tuple[list[str], ActionView | None]:
            if first is not None:
                first(bench)
            names = sorted(bench.actions)
            chosen = wanted if wanted in names else (names[0] if names else None)
            return names, bench.view(chosen) if chosen is not None else None

        names, view = await self.session.call(read, busy)
        self.action_select.set_options(names)
        self.card.clear()
        if view is None:
            with self.card:
                ui.label("No action yet: press Record, move a block with the arm, press Stop.")
            return
        self.action_name = view.name
        if self.action_select.value != self.action_name:
            self.action_select.set_value(self.action_name)
        self._render_card(view)

    def _render_card(self, view: ActionView) -> None:
        with self.card:
            with ui.row().classes("items-center gap-2"):
                rename = ui.input("Name", value=view.name).props("dense").classes("w-40")
                ui.button(
                    "Rename",
                    on_click=lambda: self._change(lambda b: b.rename(view.name, rename.value)),
                ).props("dense flat")
                ui.label(
                    f"{view.demonstrations} demonstration(s) · {'saved' if view.saved else 'not saved'}"
                ).classes("text-xs")
            ui.label("Needs").classes("font-bold")
            for sentence in view.needs:
                ui.checkbox(
                    sentence, value=True, on_change=self._unticked(view.name, sentence, "condition")
                ).props("dense")
            ui.label("Does").classes("font-bold")
            for sentence in view.does:
                ui.checkbox(
                    sentence, value=True, on_change=self._unticked(view.name, sentence, "effect")
                ).props("dense")
            ui.label("Roles").classes("font-bold")
            for role in view.roles:
                ui.switch(
                    f"{role.role}: {role.reads}",
                    value=role.generalised,
                    on_change=self._switched(view.name, role.role),
                ).props(f"dense data-role={role.role}")
            with ui.row().classes("gap-1"):
                undo = ui.button("Undo", on_click=self._doing(lambda b: b.undo(view.name)))
                undo.props("dense")
                if not view.can_undo:
                    undo.disable()
                redo = ui.button("Redo", on_click=self._doing(lambda b: b.redo(view.name)))
                redo.props("dense")
                if not view.can_redo:
                    redo.disable()
                ui.button("Save", on_click=self._doing(lambda b: b.save(view.name))).props(
                    "dense color=green"
                )
            ui.label("Conditions you can add").classes("font-bold")
            offered = [p for p in view.proposals if not p.used_as and p.support is not Support.NONE]
            for proposal in offered:
                with ui.row().classes("items-center gap-1 no-wrap"):
                    ui.button(
                        "+", on_click=self._doing(self._adding(view.name, proposal.sentence))
                    ).props("dense flat size=sm")
                    ui.label(proposal.sentence).classes("text-sm")
                    word = SUPPORT_WORDS[proposal.support]
                    ui.badge(f"held in {word} of your demonstrations").props(
                        "color=green" if proposal.support is Support.ALL else "color=orange"
                    )

    def _unticked(self, name: str, sentence: str, kind: str) -> Callable[[Any], None]:
        def handler(event: Any) -> None:
            if event.value:
                return
            if kind == "condition":
                self._change(lambda bench: bench.remove_condition(name, sentence))
            else:
                self._change(lambda bench: bench.remove_effect(name, sentence))

        return handler

    def _switched(self, name: str, role: str) -> Callable[[Any], None]:
        def handler(event: Any) -> None:
            change = Generalise(role) if event.value else Specialise(role)
            self._change(lambda bench: bench.change(name, change))

        return handler

    @staticmethod
    def _adding(name: str, sentence: str) -> Callable[[Workbench], Any]:
        return lambda bench: bench.add_condition(name, sentence)

    def _doing(self, operation: Callable[[Workbench], Any]) -> Callable[[], None]:
        return lambda: self._change(operation)

    def _change(self, operation: Callable[[Workbench], Any]) -> None:
        self._spawn(self._show_actions(operation, "changing the action"))

    # -- ask: goals, plans, why ---------------------------------------------------------------

    def _ask_panel(self) -> None:
        scene = self.session.scene
        self._blocks = [b.name for b in scene.blocks] or [f"{c}_block" for c in COLOURS]
        # What a block can be on: a zone, or another block (a tower's goal).
        self._supports = {z.name: f"zone {z.name}" for z in scene.zones} | {
            b: f"the {b.replace('_', ' ')}" for b in self._blocks
        }
        self._goal_view()
        ui.label("…or pick the facts:").classes("text-sm")
        self.goal_box = ui.column().classes("w-full gap-1").props("id=goal-rows")
        with ui.row().classes("gap-1"):
            ui.button("+ fact", on_click=self._add_goal_row).props("dense flat")
        self._add_goal_row()
        self.goal_text = ui.input("…or say it", placeholder="the red block is on zone A").classes(
            "w-full"
        )
        with ui.row().classes("gap-2"):
            ui.button("Plan", on_click=lambda: self._plan()).props(
                "id=plan-button color=primary"
            ).mark("plan")
            ui.button("Why no plan?", on_click=self._why)
        self.plan_box = ui.column().classes("w-full gap-1").props("id=plan")

    def _goal_view(self) -> None:
        """The table seen from above, with the blocks to drag where they should end up."""
        ui.label("Drag the blocks to where they should end up:").classes("text-sm")
        table = self.session.scene.table
        (cx, cy), (hx, hy) = table.center, table.half_size
        self.goal_scene = ui.scene(
            width=440, height=260, grid=False, on_drag_end=self._on_goal_drag,
            background_color="#eef1f5",
        ).classes("goal-view")  # fmt: skip
        self.goal_rate = RenderRate(self.goal_scene)
        ui.timer(0.5, self.goal_rate.tick)
        self.arrangement = Arrangement()
        with self.goal_scene:
            self.goal_scene.box(2 * hx, 2 * hy, 0.04).material("#f4f1ea").move(
                cx, cy, table.height - 0.02
            )
            for zone in self.session.scene.zones:
                self.goal_scene.box(zone.size, zone.size, 0.002).material("#9aa5b1").move(
                    zone.x, zone.y, table.height + 0.001
                )
                self.goal_scene.text(zone.name, "font-size: 16px; font-weight: bold").move(
                    zone.x + zone.size / 2 + 0.02, zone.y, table.height + 0.01
                )
            self.goal_blocks: dict[str, Any] = {}
            self.goal_drawn: dict[str, Drawn] = {}
            for name in self._blocks:
                block = self._block(name)
                drawn = draw_block(self.goal_scene, block, hex_colour(COLOURS[block.colour]))
                self.goal_blocks[name] = drawn.object.draggable().with_name(GOAL_PREFIX + name)
                self.goal_drawn[name] = drawn
        # Close enough that the zones and the row of unplaced blocks fill the view.
        zones = self.session.scene.zones
        low_x = min((z.x - z.size / 2 for z in zones), default=cx)
        tray_x = self._tray_x()
        ys = [z.y for z in zones] or [cy]
        look_x, look_y = (low_x + tray_x) / 2, (min(ys) + max(ys)) / 2
        # fov 75° and the view's 440×260: 1.53 m seen up the screen, 2.6 m across, a metre away.
        seen = 1.1 * max((tray_x - low_x + 0.15) / 1.53, (max(ys) - min(ys) + 0.25) / 2.6)
        self.goal_scene.move_camera(
            x=look_x + 0.32 * seen, y=look_y, z=table.height + 0.95 * seen,
            look_at_x=look_x, look_at_y=look_y, look_at_z=table.height, duration=0,
        )  # fmt: skip
        self.arrangement_text = ui.label("").classes("text-sm").props("id=goal-arrangement")
        with ui.row().classes("gap-2"):
            ui.button("Plan for this arrangement", on_click=self._plan_arrangement).props(
                "dense color=primary"
            )
            ui.button(
                "Start from what the robot sees",
                on_click=lambda: self._spawn(self._arrangement_from_cell()),
            ).props("dense flat")
        self._show_arrangement()

    def _tray_x(self) -> float:
        """Where the goal view keeps blocks not placed: a row just in front of the zones."""
        zones = self.session.scene.zones
        return (
            max((z.x + z.size / 2 for z in zones), default=self.session.scene.table.center[0]) + 0.1
        )

    def _block(self, name: str) -> Block:
        blocks = self.session.scene.blocks
        return next((b for b in blocks if b.name == name), Block(colour_of(name)))

    def _show_arrangement(self) -> None:
        scene = self.session.scene
        zones = {z.name: z for z in scene.zones}
        placed = self.arrangement.heights(zones)
        table = scene.table
        ys = [z.y for z in zones.values()] or [table.center[1]]
        middle, count = (min(ys) + max(ys)) / 2, len(self.goal_blocks)
        upright = (1.0, 0.0, 0.0, 0.0)
        for i, (name, box) in enumerate(self.goal_blocks.items()):
            height = self._block(name).height
            if name in placed:
                zone, level = placed[name]
                z = zones[zone]
                # On what stands under it in its stack: the heights of those blocks.
                base = sum(
                    self._block(other).height
                    for other, (their_zone, their_level) in placed.items()
                    if their_zone == zone and their_level < level
                )
                centre = (z.x, z.y, table.height + base + height / 2)
            else:  # in a row in front of the zones: not part of the goal
                y = middle + (i - (count - 1) / 2) * 0.08
                centre = (self._tray_x(), y, table.height + height / 2)
            position, rotation = self.goal_drawn[name].placed(centre, upright)
            box.move(*position).rotate_R(rotation)
        self.goal_rate.moving()
        said = self.arrangement.sentences(scene)
        self.arrangement_text.set_text(
            "Goal: " + " and ".join(said) if said else "No block on the table yet."
        )

    async def _on_goal_drag(self, event: SceneDragEventArguments) -> None:
        name = (event.object_name or "").removeprefix(GOAL_PREFIX)
        if name not in self.goal_blocks:
            return
        camera = await self.goal_scene.get_camera()
        x, y = self._on_table(camera, (event.x, event.y, event.z))
        zones = self.session.scene.zones
        nearest = min(zones, key=lambda z: math.hypot(z.x - x, z.y - y), default=None)
        near = nearest is not None and math.hypot(nearest.x - x, nearest.y - y) < SNAP
        self.arrangement = self.arrangement.drop(name, nearest.name if near and nearest else None)
        self._show_arrangement()

    async def _arrangement_from_cell(self) -> None:
        def seen(bench: Workbench) -> frozenset[Any]:
            percept = bench.session.percept or bench.perceive()
            return percept.state

        state = await self.session.call(seen)
        self.arrangement = Arrangement.from_state(state, self.goal_blocks)
        self._show_arrangement()

    def _plan_arrangement(self) -> None:
        goal = self.arrangement.goal()
        if not goal:
            ui.notify("Put at least one block on a zone first.", type="warning")
            return
        self._plan(goal)

    def _add_goal_row(self) -> None:
        with self.goal_box, ui.row().classes("items-center gap-1 no-wrap") as row:
            ui.label("the")
            block = ui.select(
                {b: b.replace("_", " ") for b in self._blocks}, value=self._blocks[0]
            ).props("dense")
            ui.label("is on")
            where = ui.select(self._supports, value=next(iter(self._supports))).props("dense")
            fact = (block, where)
            ui.button(icon="close", on_click=lambda: self._remove_goal_row(row, fact)).props(
                "dense flat round size=sm aria-label='remove this fact'"
            ).mark("remove-fact")
        self.goal_rows.append(fact)

    def _remove_goal_row(self, row: Any, fact: tuple[Any, Any]) -> None:
        if len(self.goal_rows) > 1:  # one row always stays, to start from
            self.goal_rows.remove(fact)
            row.delete()

    def _goal(self) -> str:
        text = (self.goal_text.value or "").strip()
        if text:
            return text
        facts = [
            f"the {b.value.replace('_', ' ')} is on {self._supports[w.value]}"
            for b, w in self.goal_rows
        ]
        return " and ".join(facts)

    def _plan(self, arranged: Mapping[str, str] | None = None) -> None:
        goal: str | Mapping[str, str] = self._goal() if arranged is None else arranged

        async def plan() -> None:
            def ask(bench: Workbench) -> Any:
                bench.set_goal(goal)
                return bench.plan()

            self.started_at = time.monotonic()
            try:
                await self.session.call(ask, "planning")
            finally:
                self.started_at = None
            await self._show_plan()

        self._spawn(plan())

    def _why(self) -> None:
        async def why() -> None:
            await self.session.call(lambda bench: bench.why_no_plan(), "explaining")
            await self._show_plan()

        self._spawn(why())

    async def _show_plan(self) -> None:
        def read(bench: Workbench) -> dict[str, Any]:
            result, task = bench.last_plan, bench.last_task
            out: dict[str, Any] = {"goal": bench.goal_text() if bench.goal else ""}
            if result is not None and task is not None:
                out["solved"] = result.solved
                out["outcome"] = result.outcome.value
                if result.plan is not None:
                    out["steps"] = [bench.step_sentence(task, s) for s in result.plan.steps]
                    out["planned"] = list(result.plan.steps)
            explanation = bench.session.explanation
            if explanation is not None:
                out["why"] = explanation.lines()
            if bench.last_refusal is not None:
                out["why"] = bench.last_refusal.lines()
            out["fixes"] = bench.fixes
            return out

        shown = await self.session.call(read)
        self.plan_box.clear()
        with self.plan_box:
            if shown["goal"]:
                ui.label(f"Goal: {shown['goal']}").classes("text-sm")
            if "solved" in shown:
                if shown["solved"]:
                    ui.label(f"Plan: {len(shown['steps'])} step(s), validated against the model")
                    with ui.element("ol").classes("step-list list-decimal pl-6"):
                        steps = zip(shown["steps"], shown["planned"], strict=True)
                        for index, (said, step) in enumerate(steps, 1):
                            with ui.element("li"), ui.row().classes("items-center gap-1 no-wrap"):
                                ui.label(said).classes("step-text")
                                # The person knows a rule the model does not: this step breaks it.
                                ui.button(
                                    "not allowed",
                                    on_click=lambda i=index, s=step: self._refuse(i, s),
                                ).props(
                                    f"dense flat no-caps size=sm color=red id=refuse-{index}"
                                ).classes("shrink-0")
                else:
                    ui.label(f"No plan ({shown['outcome']}).").classes("text-red-700")
            for line in shown.get("why", []):
                ui.label(line).classes("text-sm")
            self._fix_buttons(shown["fixes"])

    def _refuse(self, index: int, step: Any) -> None:
        # A run under way stops at the next step (the refusal waits for it): the robot does not
        # go on with a plan the person objects to. The step is refused as the plan shows it.
        if self.session.busy == "executing":
            self.session.stop_requested.set()

        def refuse(bench: Workbench) -> None:
            bench.refuse(index, step)
            if bench.library is not None:
                bench.save()

        async def refused() -> None:
            await self.session.call(refuse, "noting the refusal")
            await self._show_actions()
            await self._show_plan()
            await self._show_run()

        self._spawn(refused())

    def _fix_buttons(self, fixes: Sequence[Fix]) -> None:
        for fix in fixes:
            with ui.row().classes("items-center gap-1 no-wrap"):
                ui.button(fix.text, on_click=lambda f=fix: self._accept(f)).props(
                    "dense color=amber-8 no-caps"
                )
                ui.label(fix.reason).classes("text-xs")

    def _accept(self, fix: Fix) -> None:
        async def accept() -> None:
            self.started_at = time.monotonic()
            try:
                await self.session.call(lambda bench: bench.accept(fix), "applying the fix")
            finally:
                self.started_at = None
            await self._show_actions()
            await self._show_plan()
            await self._show_run()

        self._spawn(accept())

    # -- run ----------------------------------------------------------------------------------

    def _run_panel(self) -> None:
        with ui.row().classes("gap-2"):
            ui.button("Step", on_click=self._step)
            ui.button("Run", on_click=self._run_all).props("color=primary id=run-button")
            ui.button("Stop", on_click=self._stop_run).props("color=red")
        self.progress = ui.label("").props("id=progress")
        self.steps_box = ui.column().classes("w-full gap-0").props("id=steps")
        self.run_box = ui.column().classes("w-full gap-1").props("id=run")
        history = self.session.history
        started = max(
            (i for i, e in enumerate(history) if e.kind is EventKind.RUN_STARTED), default=None
        )
        if started is not None:  # a tab opened during or after a run shows its steps
            for event in history[started:]:
                if event.kind is EventKind.STEP_DONE:
                    self._show_step(event)

    def _show_step(self, event: Event) -> None:
        """A step done: what the model expected and what the camera then saw, side by side."""
        data = event.data
        expected, observed = data["expected"], data["observed"]
        verdict = "as expected" if data["ok"] else "not as expected"
        said = data.get("said", data["step"])
        with (
            self.steps_box,
            ui.expansion(f"{data['index']}. {said} — {verdict}").classes(
                "w-full text-sm" + ("" if data["ok"] else " text-red-700")
            ),
            ui.row().classes("w-full no-wrap items-start gap-4 text-xs"),
        ):
            for title, facts, other in (
                ("Expected", expected, observed),
                ("Observed", observed, expected),
            ):
                with ui.column().classes("gap-0"):
                    ui.label(title).classes("font-bold")
                    for fact in facts:
                        # A fact on one side only is what differs: shown in bold.
                        ui.label(fact).classes("" if fact in other else "font-bold")

    def _step(self) -> None:
        async def step() -> None:
            await self.session.call(self.session.live(lambda bench: bench.step()), "executing")
            await self._show_run()

        self._spawn(step())

    def _run_all(self) -> None:
        async def run() -> None:
            self.session.stop_requested.clear()
            await self.session.call(self.session.live(self.session.run_to_end), "executing")
            await self._show_run()
            await self._show_actions()

        self._spawn(run())

    def _stop_run(self) -> None:
        self.session.stop_requested.set()

    async def _show_run(self) -> None:
        def read(bench: Workbench) -> dict[str, Any]:
            execution = bench.last_execution
            out: dict[str, Any] = {"fixes": bench.fixes}
            if execution is not None:
                out["outcome"] = execution.outcome
                out["messages"] = execution.messages
                out["diagnosis"] = execution.diagnosis.lines() if execution.diagnosis else []
            return out

        shown = await self.session.call(read)
        self.run_box.clear()
        with self.run_box:
            outcome = shown.get("outcome")
            if outcome is not None:
                colour = "text-green-700" if outcome is Outcome.SUCCESS else "text-red-700"
                text = (
                    "the goal is reached (as perceived)"
                    if outcome is Outcome.SUCCESS
                    else outcome.value
                )
                ui.label(f"Run finished: {text}").classes(f"font-bold {colour}")
            for line in shown.get("messages", []):
                ui.label(line).classes("text-sm")
            for line in shown.get("diagnosis", []):
                ui.label(line).classes("text-sm font-mono")
            self._fix_buttons(shown["fixes"])

    # -- log and PDDL ---------------------------------------------------------------------------

    def _log_panel(self) -> None:
        ui.button("Export the session (JSON)", on_click=self._export_log).props("dense flat")
        self.log = ui.log(max_lines=500).classes("w-full h-96 text-xs").props("id=log")

    def _export_log(self) -> None:
        data = json.dumps(self.session.log_json(), indent=2).encode()
        ui.download.content(data, "demoplan-session.json", "application/json")

    def _pddl_panel(self) -> None:
        self.pddl = ui.code("", language="lisp").classes("w-full text-xs")
        with ui.row():
            ui.button("Refresh", on_click=lambda: self._spawn(self._show_pddl())).props(
                "dense flat"
            )
            ui.button("Export domain", on_click=self._export_pddl).props("dense flat")

    async def _show_pddl(self) -> None:
        text = await self.session.call(lambda bench: bench.domain_pddl() if bench.actions else "")
        self.pddl.set_content(text or "; no action taught yet")

    def _export_pddl(self) -> None:
        async def export() -> None:
            text = await self.session.call(lambda bench: bench.domain_pddl())
            ui.download.content(text.encode(), "domain.pddl", "text/plain")

        self._spawn(export())

    # -- events from the session --------------------------------------------------------------

    def _on_event(self, event: Event) -> None:
        self._log_line(event)
        if event.kind is EventKind.PERCEIVED:
            self.seen.set_text(event.text)
        elif event.kind is EventKind.STEP_DONE:
            done = "done" if event.data["ok"] else "did not do what the model predicted"
            self.progress.set_text(
                f"step {event.data['index']} of {event.data['total']} {done}: "
                + event.data.get("said", event.data["step"])
            )
            self._show_step(event)
            # The camera looked after the step: what the robot sees is what it saw then.
            self.seen.set_text(event.data.get("seen", self.seen.text))
        elif event.kind is EventKind.STEP_STARTED:
            self.progress.set_text(f"step {event.data['index']} of {event.data['total']}…")
        elif event.kind is EventKind.RUN_STARTED:
            # The last run's outcome and suggestions belong to it: a new run starts blank.
            self.steps_box.clear()
            self.run_box.clear()
            self.progress.set_text(event.text)
        elif event.kind is EventKind.RUN_FINISHED:
            self.progress.set_text(event.text)
        elif event.kind in (
            EventKind.ACTION_LEARNED,
            EventKind.ACTION_CHANGED,
            EventKind.ACTION_SAVED,
        ):
            self._spawn(self._show_pddl())

    def _log_line(self, event: Event) -> None:
        if event.kind is EventKind.FRAME:
            return
        stamp = time.strftime("%H:%M:%S", time.localtime(event.time))
        self.log.push(f"{stamp} {event.kind.value}: {event.text}")

    def _log_text(self, text: str) -> None:
        self.log.push(f"{time.strftime('%H:%M:%S')} you: {text}")

    async def _show_seen(self) -> None:
        text = await self.session.call(lambda bench: bench.describe_state(bench.perceive().state))
        self.seen.set_text(text)

    def _refresh_status(self) -> None:
        busy = self.session.busy
        self.spinner.visible = bool(busy)
        if busy and self.started_at is not None:
            self.status.set_text(f"{busy}… {time.monotonic() - self.started_at:.1f} s")
        else:
            self.status.set_text(f"{busy}…" if busy else "ready")

    def _refresh_camera(self) -> None:
        if self.session.camera_version != getattr(self, "_camera_version", None):
            self._camera_version = self.session.camera_version
            self.camera.set_source(f"/studio/camera.png?v={self._camera_version}")

    # -- helpers ------------------------------------------------------------------------------

    def _call(self, operation: Callable[[Workbench], Any], busy: str) -> None:
        self._spawn(self.session.call(operation, busy))

    def _spawn(self, work: Awaitable[Any]) -> None:
        async def guarded() -> None:
            try:
                await work
            except DemoplanError as exc:
                ui.notify(str(exc), type="warning", multi_line=True)

        asyncio.get_event_loop().create_task(guarded())


def _rounded(value: Any) -> Any:
    """A pose (nested numbers) to a tenth of a millimetre, to tell a move from noise."""
    if isinstance(value, (int, float, np.floating)):
        return round(float(value), 4)
    return tuple(_rounded(v) for v in value)


@dataclass(frozen=True)
class Drawn:
    """A block drawn in a 3D view: the drawing, and where it sits in the block's body frame
    (three.js draws a cylinder along its y axis, an extrusion from its outline's plane along
    its z axis; the simulator's body has z up and its origin in the middle)."""

    object: Any
    #: The drawing's axes in the body frame (columns), and its origin there.
    axes: tuple[tuple[float, float, float], ...] = ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def placed(
        self, position: Sequence[float], quaternion: Sequence[float]
    ) -> tuple[tuple[float, float, float], list[list[float]]]:
        """Where to move the drawing and how to turn it for a body at this pose."""
        body = np.array(_rotation(quaternion))
        axes = np.array(self.axes, dtype=float).T
        x, y, z = np.asarray(position, dtype=float) + body @ np.array(self.origin)
        return (float(x), float(y), float(z)), (body @ axes).tolist()


def draw_block(view: Any, block: Block, colour: str) -> Drawn:
    """A block in its shape: a box for a cube or a slab, a cylinder for a disc, a triangular
    prism (ridge along the body's x axis) for a roof."""
    width, height = block.size, block.height
    if block.shape is Shape.DISC:
        drawing = view.cylinder(width / 2, width / 2, height, 32).material(colour)
        # The cylinder's y axis is the body's z.
        return Drawn(drawing, axes=((1, 0, 0), (0, 0, 1), (0, -1, 0)))
    if block.shape is Shape.ROOF:
        outline = [[-width / 2, -height / 2], [width / 2, -height / 2], [0.0, height / 2]]
        drawing = view.extrusion(outline, width).material(colour)
        # The outline's plane is the body's y-z plane; it is extruded along the body's x axis,
        # from the origin: the prism's middle is half its length further on.
        return Drawn(drawing, axes=((0, 1, 0), (0, 0, 1), (1, 0, 0)), origin=(-width / 2, 0, 0))
    return Drawn(view.box(width, width, height).material(colour))


def _rotation(quaternion: Sequence[float]) -> list[list[float]]:
    w, x, y, z = quaternion
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
