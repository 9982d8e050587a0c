"""What a frame says about itself: whether the camera gave an image at all, and whether
something stands on a zone that is none of the scene's blocks.

A dead or disconnected sensor gives a black image, a frozen one a flat one, a failing link a
frame part of which is one flat grey: real images are never flat over large areas (there is
noise), rendered ones only in a few tiles (measured: 10 of 300 16×16 tiles of the cell's view),
and a tile clipped white by overexposure is no fault. Such a frame is unusable: nothing in it is
evidence, not even of free space.

An object the scene does not list — a tool left on a zone, a block of another colour — is
seen by its points standing on the zone's surface, low, where no block of the scene is seen:
the zone is then seen not empty, whatever stands there.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from demoplan.perception.camera import Frame
from demoplan.perception.observe import Observation
from demoplan.scene.model import Scene

TILE = 16
#: Flat, unclipped tiles beyond this share of the image mean the image is not a picture.
MAX_FLAT = 0.25
#: Heights (m above the table) at which something standing on a zone shows, and the block
#: margin (m) around a seen block's area within which its own edges may show.
LOW_BAND = (0.012, 0.035)
MARGIN = 0.015
#: Points it takes, on one zone, to say something stands there.
MIN_STRANGER_POINTS = 25
#: What `strangers` calls the part of the table between the zones.
ON_THE_TABLE = "the table"
#: The table's rim left out of the search: its edge shows at the band's heights from the side.
TABLE_EDGE = 0.02


def frame_fault(frame: Frame) -> str:
    """Why the frame cannot be read, or "" when it can."""
    rgb = frame.rgb
    depth = frame.depth
    valid = np.isfinite(depth) & (depth > 0)
    if valid.mean() < 0.5:
        return "the depth image is missing"
    mean = float(rgb.mean())
    if mean < 3.0:
        return "the image is black"
    if mean > 252.0:
        return "the image is white"
    h, w = rgb.shape[0] // TILE * TILE, rgb.shape[1] // TILE * TILE
    tiles = rgb[:h, :w].reshape(h // TILE, TILE, w // TILE, TILE, 3)
    # A tile is flat when every pixel equals its first (one comparison: 8× faster than its
    # maximum against its minimum).
    flat = (tiles == tiles[:, :1, :, :1, :]).all(axis=(1, 3, 4))
    level = tiles[:, 0, :, 0, :].max(axis=-1)
    unclipped = (level > 4) & (level < 251)
    share = float((flat & unclipped).mean())
    if share > MAX_FLAT:
        return f"{share:.0%} of the image is one flat colour"
    return ""


def strangers(frame: Frame, observations: Sequence[Observation], scene: Scene) -> frozenset[str]:
    """Zones with something standing on them that is no block seen — the points the frame shows
    just above the zone's surface, away from every block seen there — and `ON_THE_TABLE` when
    such a thing stands elsewhere on the table."""
    import cv2  # on first use: code that reads only percepts need not load it

    box = _table_in_view(frame, scene)
    if box is None:
        return frozenset()
    top, bottom, left, right = box
    depth = frame.depth[top:bottom, left:right].astype(np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    # A 5×5 median keeps the surface where it is and the depth noise out of the low band.
    smooth = cv2.medianBlur(np.where(valid, depth, 0.0).astype(np.float32), 5)
    rows, cols = np.nonzero(valid & (smooth > 0))
    points = frame.points(rows + top, cols + left, depth=smooth[rows, cols])
    height = points[:, 2] - scene.table.height
    low = (height > LOW_BAND[0]) & (height < LOW_BAND[1])
    points, height = points[low], height[low]
    for obs in observations:
        x0, x1, y0, y1 = obs.area
        half = obs.size / 2 + MARGIN
        inside = (
            (points[:, 0] > x0 - half)
            & (points[:, 0] < x1 + half)
            & (points[:, 1] > y0 - half)
            & (points[:, 1] < y1 + half)
            # Only its own height: what shows under a raised block is something else.
            & (height > obs.top - obs.height - MARGIN)
        )
        points, height = points[~inside], height[~inside]
    found = set()
    elsewhere = np.ones(len(points), dtype=bool)
    for zone in scene.zones:
        half = zone.size / 2
        on = (np.abs(points[:, 0] - zone.x) <= half) & (np.abs(points[:, 1] - zone.y) <= half)
        elsewhere &= ~on
        if int(on.sum()) >= MIN_STRANGER_POINTS:
            found.add(zone.name)
    (cx, cy), (hx, hy) = scene.table.center, scene.table.half_size
    inside = (np.abs(points[:, 0] - cx) < hx - TABLE_EDGE) & (
        np.abs(points[:, 1] - cy) < hy - TABLE_EDGE
    )
    if int((elsewhere & inside).sum()) >= MIN_STRANGER_POINTS:
        found.add(ON_THE_TABLE)
    return frozenset(found)


def _table_in_view(frame: Frame, scene: Scene) -> tuple[int, int, int, int] | None:
    """The image rectangle (rows, columns) the table top projects into, a little grown: a thing
    pushed off the zones still stands on it."""
    (cx, cy), (hx, hy) = scene.table.center, scene.table.half_size
    corners = np.array(
        [
            (cx + dx * (hx - TABLE_EDGE), cy + dy * (hy - TABLE_EDGE), scene.table.height + h)
            for dx in (-1, 1)
            for dy in (-1, 1)
            for h in (0.0, LOW_BAND[1])
        ]
    )
    rows, cols, depth = frame.pixels(corners)
    seen = depth > 0
    if not seen.any():
        return None
    height, width = frame.depth.shape
    top = max(0, int(np.floor(rows[seen].min())) - 3)
    bottom = min(height, int(np.ceil(rows[seen].max())) + 4)
    left = max(0, int(np.floor(cols[seen].min())) - 3)
    right = min(width, int(np.ceil(cols[seen].max())) + 4)
    return (top, bottom, left, right) if top < bottom and left < right else None
