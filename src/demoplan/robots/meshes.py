"""The robot's visual meshes, simplified for a web page that renders on the CPU.

The Baxter model's meshes have about 330 000 triangles; a browser drawing with software WebGL
pays for every one of them every frame (measured in headless Chromium at 720×460: the arm at
18 000 triangles took 30 ms a frame, at 6 000 17 ms, the table and blocks alone 4 ms). Vertex clustering (snap the vertices
to a grid, merge each cell's vertices into their mean, drop the triangles that collapse) keeps
the silhouette of each link at a fraction of that; the grid is chosen per link to meet a
triangle budget. Links that never move (the torso, the head, the tucked left arm) are merged
into one mesh.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from demoplan.files import write_atomically

#: The bodies that move: the right arm, from the shoulder to the suction cup.
MOVING = (
    "right_upper_shoulder",
    "right_lower_shoulder",
    "right_upper_elbow",
    "right_lower_elbow",
    "right_upper_forearm",
    "right_lower_forearm",
    "right_wrist",
)


@dataclass(frozen=True)
class BodyMesh:
    """A body's visual mesh in the body's own frame."""

    name: str
    vertices: np.ndarray  # (V, 3) float32, metres
    faces: np.ndarray  # (F, 3) int32
    colour: tuple[float, float, float]


def cluster(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering on a grid of `cell` metres."""
    keys = np.floor(vertices / cell).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    count = int(inverse.max()) + 1 if len(inverse) else 0
    merged = np.zeros((count, 3))
    np.add.at(merged, inverse, vertices)
    merged /= np.bincount(inverse, minlength=count)[:, None]
    mapped = inverse[faces]
    distinct = (
        (mapped[:, 0] != mapped[:, 1])
        & (mapped[:, 1] != mapped[:, 2])
        & (mapped[:, 0] != mapped[:, 2])
    )
    mapped = mapped[distinct]
    # A triangle and its copies (any rotation of its corners) once.
    canonical = np.sort(mapped, axis=1)
    _, first = np.unique(canonical, axis=0, return_index=True)
    return merged.astype(np.float32), mapped[np.sort(first)].astype(np.int32)


def simplify(vertices: np.ndarray, faces: np.ndarray, budget: int) -> tuple[np.ndarray, np.ndarray]:
    """The finest clustering with at most `budget` triangles (the mesh as it is if it fits)."""
    if len(faces) <= budget:
        return vertices.astype(np.float32), faces.astype(np.int32)
    extent = float(np.ptp(vertices, axis=0).max()) or 1.0
    low, high = extent / 2000, extent / 4
    best = cluster(vertices, faces, high)
    for _ in range(14):
        middle = (low * high) ** 0.5
        candidate = cluster(vertices, faces, middle)
        if len(candidate[1]) <= budget:
            best, high = candidate, middle
        else:
            low = middle
    return best


def robot_meshes(model: Any, data: Any, budget: int = 6_000) -> list[BodyMesh]:
    """The visual meshes of the model's robot: one per moving link, one for the rest (posed as
    in `data`: the left arm tucked), within `budget` triangles in all (shared in proportion to
    each part's size)."""
    import mujoco

    parts: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for geom in range(model.ngeom):
        if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        body = model.body(int(model.geom_bodyid[geom])).name
        key = body if body in MOVING else "robot"
        mesh = int(model.geom_dataid[geom])
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        vertices = model.mesh_vert[start : start + count].astype(float)
        fstart, fcount = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        faces = model.mesh_face[fstart : fstart + fcount].astype(np.int64)
        placed = _in_body_frame(model, data, geom, vertices, key == "robot")
        parts.setdefault(key, []).append((placed, faces, model.geom_rgba[geom][:3]))
    total = sum(len(f) for pieces in parts.values() for _, f, _ in pieces)
    meshes = []
    for name, pieces in parts.items():
        vertices, faces = _join(pieces)
        share = max(200, int(budget * len(faces) / total))
        v, f = simplify(vertices, faces, share)
        colour = tuple(float(c) for c in np.mean([c for _, _, c in pieces], axis=0))
        meshes.append(BodyMesh(name, v, f, colour))  # type: ignore[arg-type]
    return meshes


def _in_body_frame(
    model: Any, data: Any, geom: int, vertices: np.ndarray, world: bool
) -> np.ndarray:
    """A mesh geom's vertices in its body's frame (`world`: in the world frame, posed as in
    `data`, for the parts that never move)."""
    import mujoco

    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.geom_quat[geom])
    local = vertices @ rotation.reshape(3, 3).T + model.geom_pos[geom]
    if not world:
        return np.asarray(local)
    body = int(model.geom_bodyid[geom])
    return np.asarray(local @ data.xmat[body].reshape(3, 3).T + data.xpos[body])


def _join(
    pieces: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces, offset = [], [], 0
    for v, f, _ in pieces:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(vertices), np.concatenate(faces)


def stl_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """A binary STL file of a mesh."""
    triangles = vertices[faces].astype(np.float32)  # (F, 3, 3)
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = (normals / np.where(lengths > 0, lengths, 1)).astype(np.float32)
    records = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    records["n"], records["v"] = normals, triangles
    return b"demoplan".ljust(80, b" ") + struct.pack("<I", len(faces)) + records.tobytes()


def write_meshes(meshes: Sequence[BodyMesh], folder: Path) -> Iterator[tuple[BodyMesh, Path]]:
    """Each mesh as `folder/<name>.stl`."""
    for mesh in meshes:
        path = folder / f"{mesh.name}.stl"
        write_atomically(path, stl_bytes(mesh.vertices, mesh.faces))
        yield mesh, path
