"""Free space seen in an RGB-D frame, and what it rules out.

A depth pixel says two things: a surface is at that distance along the pixel's ray, and nothing
is in front of it. The second makes "no block there" an observation rather than a guess: a
point the ray passed well before reaching its surface is free, whatever is or is not seen
elsewhere. A point hidden behind something, outside the image, or on a ray without a
trustworthy depth is not free: nothing is known about it.

`FrameSpace` answers "is this point free?" from one frame; `no_block_rests` turns the answers
into "no block of this width and height can rest at this height with its centre in this
rectangle".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from demoplan.perception.camera import Frame


class FreeSpace(Protocol):
    def free(self, points: np.ndarray) -> np.ndarray:
        """For points (N, 3) in the robot frame: whether each was seen to be empty."""
        ...


class NothingSeen:
    """No frame behind it: no point is known to be free."""

    def free(self, points: np.ndarray) -> np.ndarray:
        return np.zeros(len(points), dtype=bool)


class FrameSpace:
    """The free space of one RGB-D frame.

    A point counts as free when the nearest surface seen around its pixel lies more than a
    margin beyond it along the optical axis. "Around" is a 3×3 neighbourhood of the 5×5 median
    of the depth: the median keeps one noisy pixel from opening a hole in a block, the minimum
    keeps a pixel next to an object's silhouette from seeing past it. The margin grows with the
    depth noise the frame shows (what the median removed), so noise never opens a hole.
    Pixels without a finite positive depth, and black pixels (a colour stream that shows
    nothing is not a view of the cell), see nothing; so does a whole frame without contrast.
    """

    #: Margin (m) on a noiseless frame, and per metre of estimated depth noise.
    MARGIN = 0.003
    NOISE_MARGIN = 1.2
    #: Darkest pixel (max of R, G, B) still taken as seeing something.
    MIN_BRIGHTNESS = 8

    def __init__(self, frame: Frame) -> None:
        self.frame = frame
        self._reach: np.ndarray | None = None
        self._noise = 0.0
        self.margin = self.MARGIN

    @property
    def reach(self) -> np.ndarray:
        """How far (m, along the optical axis) every pixel's ray surely went; 0 = not at all."""
        if self._reach is None:
            self._reach, self._noise = _reach(self.frame, self.MIN_BRIGHTNESS)
            self.margin = self.MARGIN + self.NOISE_MARGIN * self._noise
        return self._reach

    @property
    def noise(self) -> float:
        """The frame's depth noise (m): a robust deviation of the depth from its 5×5 median."""
        _ = self.reach
        return self._noise

    def free(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        rows, cols, depth = self.frame.pixels(points)
        h, w = self.frame.depth.shape
        with np.errstate(invalid="ignore"):
            r = np.rint(rows)
            c = np.rint(cols)
            inside = (depth > 0) & (r >= 0) & (r <= h - 1) & (c >= 0) & (c <= w - 1)
        result = np.zeros(len(points), dtype=bool)
        index = np.nonzero(inside)[0]
        reach = self.reach[r[index].astype(np.intp), c[index].astype(np.intp)]
        result[index] = reach > depth[index] + self.margin
        return result


def _reach(frame: Frame, min_brightness: int) -> tuple[np.ndarray, float]:
    """The reach map, and the depth noise (m, a robust standard deviation) it was made from."""
    import cv2  # on first use: code that reads only percepts need not load it

    depth = np.asarray(frame.depth, dtype=np.float32)
    rgb = frame.rgb
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if float(cv2.meanStdDev(grey)[1][0, 0]) < 2.0:
        return np.zeros(depth.shape, np.float32), 0.0  # a blank frame shows nothing
    brightest = np.maximum(np.maximum(rgb[..., 0], rgb[..., 1]), rgb[..., 2])
    with np.errstate(invalid="ignore"):
        seeing = np.isfinite(depth) & (depth > 0) & (brightest >= min_brightness)
    cleaned = np.where(seeing, depth, np.float32(0)).astype(np.float32)
    smoothed = cv2.medianBlur(cleaned, 5)
    sample = (seeing & (smoothed > 0))[::3, ::3]
    residual = np.abs(cleaned[::3, ::3] - smoothed[::3, ::3])[sample]
    noise = 1.4826 * float(np.median(residual)) if len(residual) else 0.0
    return np.asarray(cv2.erode(smoothed, np.ones((3, 3), np.uint8))), noise


@dataclass(frozen=True)
class Standing:
    """A block known to stand with its centre somewhere in an area (x0, x1, y0, y1): another
    block of the same level cannot have its centre closer than `clearance` to every point of
    that area (two upright cubes of size s whose centres are closer than s overlap)."""

    area: tuple[float, float, float, float]
    clearance: float

    def excludes(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether a centre at (x, y) would be closer than `clearance` to wherever it is."""
        x0, x1, y0, y1 = self.area
        dx = np.maximum(np.abs(x - x0), np.abs(x - x1))
        dy = np.maximum(np.abs(y - y0), np.abs(y - y1))
        return np.asarray(np.hypot(dx, dy) < self.clearance)


#: Grid step (m) of the centres and test points.
STEP = 0.004
#: Heights inside a block, as fractions of its height, at which free space is looked for.
SLICES = (0.3, 0.55, 0.8)


def no_block_rests(
    space: FreeSpace,
    area: tuple[float, float, float, float],
    base: float,
    width: float,
    height: float,
    standing: Sequence[Standing] = (),
) -> bool:
    """Whether no block filling an upright cylinder `width` wide and `height` high (a cube of
    that size, turned any way, fills one) can rest with its bottom at `base` (m, robot frame)
    and its centre in `area` (x0, x1, y0, y1)."""
    heights = base + np.array(SLICES) * height
    return len(possible_centres(space, area, heights, width, standing)) == 0


def possible_centres(
    space: FreeSpace,
    area: tuple[float, float, float, float],
    heights: np.ndarray,
    size: float,
    standing: Sequence[Standing] = (),
) -> np.ndarray:
    """Where in `area` (x0, x1, y0, y1) a block of `size` spanning `heights` (robot frame) may
    have its centre, given the free space: grid points (M, 2), every possible centre lying
    within STEP/√2 of one of them.

    A block, whatever its yaw, contains the vertical cylinder of radius size/2 about its centre.
    A free point inside that cylinder, at one of the heights, rules the centre out; so does a
    block standing too close. Free points are looked for on a grid of columns over the area and
    a margin around it; a grid centre is ruled out by the free points within the cylinder's
    radius less the grid's half diagonal, so that the centres around it are ruled out too.
    Sound and conservative: a place may fail to be seen free, a place a block fills is never
    seen free (up to the frame's margin of depth)."""
    import cv2  # on first use: code that reads only percepts need not load it

    x0, x1, y0, y1 = area
    radius = size / 2 - 0.002
    reach = int((radius - STEP / np.sqrt(2)) // STEP)
    pad = max(reach, 0) + 1
    xs = np.arange(x0 - pad * STEP, x1 + pad * STEP + STEP / 2, STEP)
    ys = np.arange(y0 - pad * STEP, y1 + pad * STEP + STEP / 2, STEP)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = (
        (gx >= x0 - STEP / 2)
        & (gx <= x1 + STEP / 2)
        & (gy >= y0 - STEP / 2)
        & (gy <= y1 + STEP / 2)
    )
    ruled_out = np.zeros(gx.shape, bool)
    if reach >= 1 and len(heights):
        columns = np.stack([gx.ravel(), gy.ravel()], axis=1)
        points = np.concatenate(
            [np.column_stack([columns, np.full(len(columns), h)]) for h in heights]
        )
        free = np.asarray(space.free(points).reshape(len(heights), *gx.shape).any(axis=0))
        offsets = np.arange(-reach, reach + 1)
        kernel = np.hypot(*np.meshgrid(offsets, offsets)) * STEP <= radius - STEP / np.sqrt(2)
        grown = cv2.dilate(free.astype(np.uint8), kernel.astype(np.uint8))
        ruled_out = np.asarray(grown).astype(bool)
    for other in standing:
        # A centre near a grid point is ruled out with it: shrink the clearance by the grid's
        # half diagonal.
        shrunk = Standing(other.area, other.clearance - STEP / np.sqrt(2))
        ruled_out |= shrunk.excludes(gx, gy)
    keep = inside & ~ruled_out
    return np.column_stack([gx[keep], gy[keep]])
