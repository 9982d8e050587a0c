"""`demoplan studio`: the web app, served by NiceGUI on the session's workbench.

The browser never names a file on the server: the scene and the library are those given on the
command line, and the only files served are the arm's meshes and the camera's picture.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from demoplan.scene.model import Scene
from demoplan.studio.auth import TokenGate, is_loopback, new_token
from demoplan.studio.session import StudioSession

MANIFEST = "meshes.json"
#: Changes when the way the meshes are made changes, so that old ones are made again.
MESH_VERSION = 3


def arm_parts(session: StudioSession, folder: Path) -> list[dict[str, Any]]:
    """The arm's simplified meshes as parts for the 3D view, made once and kept in `folder`."""
    from demoplan.robots.meshes import MOVING, robot_meshes, write_meshes

    manifest = folder / MANIFEST
    if manifest.exists():
        kept = json.loads(manifest.read_text())
        parts: list[dict[str, Any]] = kept.get("parts", []) if isinstance(kept, dict) else []
        fresh = isinstance(kept, dict) and kept.get("version") == MESH_VERSION
        if fresh and parts and all((folder / Path(p["url"]).name).exists() for p in parts):
            return parts

    def build(bench: Any) -> list[dict[str, Any]]:
        cell = session.world.cell
        meshes = robot_meshes(cell.model, cell.data)
        order = ["robot", *MOVING]
        meshes.sort(key=lambda m: order.index(m.name) if m.name in order else len(order))
        made = []
        for mesh, path in write_meshes(meshes, folder):
            colour = "#" + "".join(f"{round(c * 255):02x}" for c in mesh.colour)
            made.append({"url": f"/studio/meshes/{path.name}", "colour": colour,
                         "moves": mesh.name != "robot"})  # fmt: skip
        return made

    parts = session.submit(build, "preparing the arm's meshes").result()
    from demoplan.files import write_atomically

    write_atomically(manifest, json.dumps({"version": MESH_VERSION, "parts": parts}, indent=1))
    return parts


def run_studio(
    scene: Scene,
    library: Path,
    host: str = "127.0.0.1",
    port: int = 8765,
    say: Callable[[str], None] = print,
) -> None:
    """Serve the studio until interrupted."""
    from fastapi import Response
    from nicegui import app, ui

    from demoplan.studio.arm import mesh_folder
    from demoplan.studio.page import StudioPage

    token = "" if is_loopback(host) else new_token()
    TokenGate.token = token
    app.add_middleware(TokenGate)
    session = StudioSession(scene, library)
    folder = mesh_folder()
    folder.mkdir(parents=True, exist_ok=True)
    state: dict[str, Any] = {}

    @app.on_startup
    async def started() -> None:
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(None, lambda: session.open(loop))
        state["parts"] = await loop.run_in_executor(None, lambda: arm_parts(session, folder))
        address = f"http://{'localhost' if is_loopback(host) else host}:{port}/"
        say(f"the studio is ready: open {address}{'?token=' + token if token else ''}")

    app.on_shutdown(session.close)
    app.add_static_files("/studio/meshes", folder)

    @app.get("/studio/camera.png")
    def camera() -> Response:
        return Response(
            session.camera_png, media_type="image/png", headers={"Cache-Control": "no-store"}
        )

    def root() -> None:
        ui.page_title("demoplan studio")
        StudioPage(session, state.get("parts", [])).build()

    say(f"starting the studio on {host}:{port} (building the work cell) ...")
    ui.run(
        root,
        host=host,
        port=port,
        reload=False,
        show=False,
        title="demoplan studio",
        show_welcome_message=False,
        reconnect_timeout=10.0,
    )
