"""The robot's meshes for the studio's 3D view: within their triangle budget, each in its
body's frame, written as STL files a browser reads."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from demoplan.robots.meshes import MOVING, robot_meshes, simplify, stl_bytes, write_meshes
from demoplan.robots.sim import SimulatedCell
from demoplan.scene import load_scene

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cell() -> Iterator[SimulatedCell]:
    built = SimulatedCell(load_scene()).connect()
    yield built
    built.close()


def test_the_robot_fits_its_budget_with_every_moving_link(cell: SimulatedCell) -> None:
    meshes = robot_meshes(cell.model, cell.data, budget=6_000)
    names = [m.name for m in meshes]
    assert sorted(names) == sorted([*MOVING, "robot"])
    assert sum(len(m.faces) for m in meshes) <= 6_000 * 1.05
    for mesh in meshes:
        assert len(mesh.faces) > 0
        assert mesh.faces.max() < len(mesh.vertices)
        if mesh.name != "robot":
            # In the body's own frame: a link reaches less than 40 cm from its origin (in the
            # world's frame it would stand a metre or so away).
            assert np.linalg.norm(mesh.vertices, axis=1).max() < 0.4, mesh.name


def test_a_coarser_mesh_keeps_its_outline() -> None:
    # A finely tessellated sphere of radius 0.1: simplified 20-fold, still a ball of 0.1.
    theta, phi = np.meshgrid(np.linspace(0, np.pi, 60), np.linspace(0, 2 * np.pi, 120))
    points = 0.1 * np.stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1
    ).reshape(-1, 3)
    rows, cols = theta.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    a, b = index[:-1, :-1].ravel(), index[1:, :-1].ravel()
    c, d = index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    vertices, kept = simplify(points, faces, budget=len(faces) // 20)
    assert 0 < len(kept) <= len(faces) // 20
    radius = np.linalg.norm(vertices[np.unique(kept)], axis=1)
    assert radius.max() <= 0.1 + 1e-9
    assert radius.min() > 0.08
    assert np.ptp(vertices, axis=0).min() > 0.17  # still as wide as the ball in every direction


def test_stl_files_hold_every_triangle(cell: SimulatedCell, tmp_path: Path) -> None:
    meshes = robot_meshes(cell.model, cell.data, budget=2_000)
    for mesh, path in write_meshes(meshes, tmp_path):
        data = path.read_bytes()
        (count,) = struct.unpack("<I", data[80:84])
        assert count == len(mesh.faces)
        assert len(data) == 84 + 50 * count
        first = np.frombuffer(data[84 + 12 : 84 + 48], dtype="<f4").reshape(3, 3)
        assert np.allclose(first, mesh.vertices[mesh.faces[0]], atol=1e-6)
    assert stl_bytes(np.zeros((3, 3)), np.array([[0, 1, 2]]))[80:84] == struct.pack("<I", 1)
