"""Two perceivers producing a `Percept`: one reads block poses from a pose source (the
simulator's truth), the other reads RGB-D frames from a `Camera`, as a real cell would. Neither
sees the simulator itself.

Camera perception, step by step:
1. read one RGB-D frame from the perception camera (a noisy image goes through a median first);
2. keep the saturated pixels whose back-projected point lies over the table and above its top;
3. give each the nearest hue among the colours of the scene's blocks, if near enough and on
   the side clipping allows: a blob of a colour no block of the scene has is no block;
4. per colour, clean the mask (morphological opening), take its largest connected part and the
   other parts that fit the same block;
5. per block, from its points (their depth smoothed over the block's own pixels when the frame
   is noisy): its top (the median of its uppermost points; a roof's, its ridge) and bottom (a
   low percentile); the rectangle its centre must be in for its points to fit a square
   footprint of its width whose faces seen are turned to the camera, less the centres the free
   space in front of them rules out; and the free space over its top;
6. per block, from the band of points under its highest: its shape and its footprint's width,
   when they show (a ridge is a roof; a top face seen whole is a disc or a square, a square a
   cube or a slab by its height); a block whose shape or width is not the scene's is not used;
7. drop any two blocks that would fill the same space (one of them is wrong, which one is not
   known);
8. `observe.to_percept` assigns heights, supports and zones, and decides `empty` and `clear`
   only where the frame's free space or the blocks accounted for show them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Protocol

import cv2
import numpy as np

from demoplan.perception.camera import Camera, Frame
from demoplan.perception.faults import frame_fault, strangers
from demoplan.perception.observe import (
    FREE_ABOVE,
    Observation,
    Percept,
    solid_width,
    to_percept,
    unreadable,
)
from demoplan.perception.space import STEP, FrameSpace, FreeSpace, possible_centres
from demoplan.scene.model import COLOURS, Block, Scene, Shape


class Perceiver(Protocol):
    def percept(self) -> Percept: ...


class PoseSource(Protocol):
    """Whatever knows where the blocks are (the simulator): positions and quaternions."""

    scene: Scene

    def block_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]: ...


class PosePerceiver:
    """The state as the simulator knows it."""

    def __init__(self, source: PoseSource) -> None:
        self.source = source

    def observations(self) -> list[Observation]:
        scene = self.source.scene
        poses = self.source.block_poses()
        result = []
        for block in scene.blocks:
            position, _ = poses[block.name]
            top = position[2] + block.height / 2 - scene.table.height
            result.append(
                Observation(
                    block.name,
                    block.colour,
                    float(position[0]),
                    float(position[1]),
                    float(top),
                    block.size,
                    float(top - block.height),
                    height=block.height,
                    shape=block.shape,
                    width=block.size,
                )
            )
        return result

    def percept(self) -> Percept:
        return to_percept(self.observations(), self.source.scene)

    def look(self) -> tuple[list[Observation], Percept]:
        observations = self.observations()
        return observations, to_percept(observations, self.source.scene)


def _palette_hues() -> dict[str, float]:
    hues = {}
    for colour, rgb in COLOURS.items():
        pixel = np.round(np.array([[rgb]]) * 255).astype(np.uint8)
        hues[colour] = float(cv2.cvtColor(pixel, cv2.COLOR_RGB2HSV)[0, 0, 0])
    return hues


#: OpenCV hues (0–180) of the palette's colours.
PALETTE_HUES = _palette_hues()


@dataclass
class CameraTiming:
    render: float = 0.0
    process: float = 0.0
    frames: int = 0


@dataclass(frozen=True)
class _Blob:
    colour: str
    rows: np.ndarray
    cols: np.ndarray
    #: Found in a median-filtered image: its edge pixels may belong to what is next to it.
    blurred: bool = False
    #: Found in an image with noise in its colours: its outline is ragged.
    grainy: bool = False


class CameraPerceiver:
    """The state read from the perception camera's RGB and depth images."""

    #: Saturation (0-255) a pixel needs to count as a block colour: the table, the zones and
    #: the grey robot stay below ~60 even at brightness ×0.3, blocks above ~200.
    MIN_SATURATION = 100
    #: Value (0-255) it needs: the darkest block face at brightness ×0.3 is ~28.
    MIN_VALUE = 16
    #: Hue distance (OpenCV units, 2°) beyond which a pixel is no colour of the scene: wider
    #: than a hue shift of 10° plus noise, narrower than the gap between palette colours.
    MAX_HUE_DISTANCE = 12.0
    #: How much nearer (OpenCV hue units) a pixel's hue must be to one colour than to any other.
    HUE_MARGIN = 2.0
    MIN_PIXELS = 12
    #: How far (m) a block's points may stick out of a cube of its size (depth noise).
    FIT_TOLERANCE = 0.005
    #: How far (m) a footprint's width measured may be from the scene's before the block seen
    #: is not the scene's: widths read up to ~4 mm narrow (edge pixels are lost to the mask's
    #: opening), and sizes of one scene are 1 cm apart.
    WIDTH_TOLERANCE = 0.007

    def __init__(self, camera: Camera, scene: Scene) -> None:
        self.camera = camera
        self.scene = scene
        self.timing = CameraTiming()
        #: Blocks of the last frame whose shape or width seen is not the scene's, and why.
        self.refused: dict[str, str] = {}

    def percept(self) -> Percept:
        return self.look()[1]

    def observations(self) -> list[Observation]:
        return self.look()[0]

    def observations_by_name(self) -> dict[str, Observation]:
        return {o.name: o for o in self.observations()}

    def look(self) -> tuple[list[Observation], Percept]:
        """Read one frame: the blocks seen in it and the percept."""
        started = time.perf_counter()
        frame = self.camera.read()
        read = time.perf_counter()
        fault = frame_fault(frame)
        if fault:
            observations: list[Observation] = []
            percept = unreadable(self.scene, fault)
        else:
            space = FrameSpace(frame)
            observations = self._observe(frame, space)
            others = strangers(frame, observations, self.scene)
            percept = to_percept(observations, self.scene, space, others)
        self.timing.render += read - started
        self.timing.process += time.perf_counter() - read
        self.timing.frames += 1
        return observations, percept

    def read(self, frame: Frame) -> list[Observation]:
        """Blocks in one RGB-D frame."""
        return self._observe(frame, FrameSpace(frame))

    def _observe(self, frame: Frame, space: FrameSpace) -> list[Observation]:
        found = []
        self.refused = {}
        least = min(b.height for b in self.scene.blocks) if self.scene.blocks else 0.045
        for blob in self._blobs(frame):
            block = self._block(blob.colour)
            obs = _measure(
                blob, frame, space, self.scene.table.height, block, least, self.FIT_TOLERANCE
            )
            if obs is None:
                continue
            unlike = _unlike(obs, block, self.WIDTH_TOLERANCE)
            if unlike:
                # Not the scene's block of this colour: nothing it says about it can be used.
                self.refused[block.name] = unlike
                continue
            found.append(obs)
        return _without_collisions(found)

    def _block(self, colour: str) -> Block:
        return next(b for b in self.scene.blocks if b.colour == colour)

    def _blobs(self, frame: Frame) -> list[_Blob]:
        """Per colour of the scene's blocks, the pixels of the block of that colour."""
        colours = sorted({b.colour for b in self.scene.blocks})
        if not colours:
            return []
        noise = image_noise(frame.rgb)
        rgb = _denoised(frame.rgb, noise)
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        depth = frame.depth
        rows, cols = np.nonzero(
            (hsv[..., 1] >= self.MIN_SATURATION)
            & (hsv[..., 2] >= self.MIN_VALUE)
            & np.isfinite(depth)
            & (depth > 0)
        )
        points = frame.points(rows, cols)
        height = points[:, 2] - self.scene.table.height
        keep = _over_table(points, self.scene) & (height > 0.004) & (height < 0.6)
        rows, cols = rows[keep], cols[keep]
        hue = hsv[rows, cols, 0].astype(np.float32)
        distance = _colour_distances(hue, rgb[rows, cols], [PALETTE_HUES[c] for c in colours])
        nearest = np.argmin(distance, axis=0)
        ranked = np.sort(distance, axis=0)
        close = ranked[0] <= self.MAX_HUE_DISTANCE
        if len(colours) > 1:
            # A hue about as near one colour as another says neither: such a pixel of one
            # block would pass for a pixel of its neighbour.
            with np.errstate(invalid="ignore"):
                close &= ranked[1] - ranked[0] >= self.HUE_MARGIN
        blobs = []
        for index, colour in enumerate(colours):
            mine = close & (nearest == index)
            if mine.sum() < self.MIN_PIXELS:
                continue
            parts = _parts(rows[mine], cols[mine], self.MIN_PIXELS)
            if parts:
                blob = self._block_of(colour, parts, frame, rgb is not frame.rgb)
                blobs.append(replace(blob, grainy=noise >= _GRAINY))
        return blobs

    def _block_of(
        self,
        colour: str,
        parts: list[tuple[np.ndarray, np.ndarray]],
        frame: Frame,
        blurred: bool,
    ) -> _Blob:
        """The largest part of a colour's pixels, with the other parts that fit the same block
        (an occluder in front can cut a block in two)."""
        size = self._block(colour).size
        rows, cols = parts[0]
        for more_rows, more_cols in parts[1:]:
            joined_rows = np.concatenate([rows, more_rows])
            joined_cols = np.concatenate([cols, more_cols])
            xy = frame.points(joined_rows, joined_cols)[:, :2]
            if _centre_region(xy, size, self.FIT_TOLERANCE) is not None:
                rows, cols = joined_rows, joined_cols
        return _Blob(colour, rows, cols, blurred)


def _unlike(obs: Observation, block: Block, tolerance: float) -> str:
    """How a block seen differs from the scene's block of its colour ("" when it does not)."""
    if obs.shape is not None and obs.shape is not block.shape:
        return f"the camera sees a {obs.shape.value}, the scene says a {block.shape.value}"
    if obs.width is not None and abs(obs.width - block.size) > tolerance:
        return (
            f"the camera sees it {obs.width * 100:.1f} cm wide, the scene says "
            f"{block.size * 100:.1f} cm"
        )
    return ""


def image_noise(rgb: np.ndarray) -> float:
    """The image's noise: what a 3×3 median takes off the grey image, robustly (a rendered
    frame reads 0, RGB noise σ 10 ~6, σ 25 ~12)."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    residual = cv2.absdiff(grey, cv2.medianBlur(grey, 3))[::2, ::2]
    return 1.4826 * float(np.median(residual))


def _denoised(rgb: np.ndarray, noise: float) -> np.ndarray:
    """The image, through a 5×5 median when it is very noisy, so that noise does not scatter
    the hues of a block's faces. Otherwise it passes unchanged: a median would also wipe out
    the slivers of blocks seen between others."""
    if noise < 8.0:
        return rgb  # clean, or noisy enough to scatter a hue by a few units only
    return np.asarray(cv2.medianBlur(rgb, 5))


def _parts(rows: np.ndarray, cols: np.ndarray, least: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The connected parts (8-connected, after a 3×3 opening drops specks and one-pixel
    bridges) of a set of pixels with at least `least` pixels, largest first. Works on the
    pixels' bounding box only."""
    top, left = int(rows.min()) - 1, int(cols.min()) - 1
    raw = np.zeros((int(rows.max()) - top + 2, int(cols.max()) - left + 2), np.uint8)
    raw[rows - top, cols - left] = 1
    mask = cv2.morphologyEx(raw, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    big = [i for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= least]
    if not big:
        return []
    r, c = np.nonzero(labels)
    label = labels[r, c]
    big.sort(key=lambda i: -stats[i, cv2.CC_STAT_AREA])
    return [(r[label == i] + top, c[label == i] + left) for i in big]


def _measure(
    blob: _Blob,
    frame: Frame,
    space: FrameSpace,
    table: float,
    block: Block,
    least: float,
    tolerance: float,
) -> Observation | None:
    """One block's observation from its pixels, or None when they do not fit the block of the
    scene of that colour (taller than it, wider, or of another shape): `least` is the height of
    the scene's lowest block."""
    found = _block_points(blob, frame, space)
    if found is None:
        return None
    size = block.size
    points, jitter = found
    heights = points[:, 2] - table
    ranked = np.sort(heights)
    low, high = ranked[len(ranked) // 50], ranked[len(ranked) - 1 - len(ranked) // 50]
    if high - low > block.height + tolerance + jitter:
        return None  # taller than the block: pixels of another one are mixed in
    upper = heights >= ranked[int(0.9 * (len(ranked) - 1))] - 0.006
    top = float(np.median(heights[upper]))
    # Low, not lowest: a few pixels of a block below with a near hue must not lower it.
    bottom = float(ranked[int(0.1 * (len(ranked) - 1))])
    # A few hundred points are plenty to fit a footprint; fewer points only widen the region.
    every = _thinned(points[:, :2], 240)
    sides = _thinned(points[heights < top - 0.008, :2], 160)
    region = _centre_region(every, size, tolerance + jitter, sides, frame.position[:2])
    if region is None:
        return None
    if max(region[2], region[3]) > 0.004:
        band = np.linspace(bottom + 0.003, max(top - 0.003, bottom + 0.003), 3)
        region = _narrowed(region, space, table + band, solid_width(block))
    x, y, spread_x, spread_y = region
    # The mean of points on its top face (or the top of a face) is over its footprint.
    column = points[upper, :2].mean(axis=0)
    if block.shape is Shape.ROOF:
        top = float(ranked[-1 - len(ranked) // 50])  # its ridge, not the middle of its slopes
    ceiling = _ceiling(space, column, table + top, least)
    free = ceiling is not None and ceiling <= table + top + FREE_ABOVE * least
    if blob.blurred or blob.grainy or space.noise > _EXACT_DEPTH:
        # Points moved by noise or a median filter, or an outline frayed by colour noise: a
        # face's outline and a ridge's slopes are not read from them.
        shape, width = None, None
    else:
        shape, width = _form(points[:, :2], heights, tolerance, free)
    return Observation(
        block.name,
        blob.colour,
        x,
        y,
        top,
        size,
        bottom,
        None if ceiling is None else ceiling - table,
        spread_x,
        spread_y,
        height=block.height,
        shape=shape,
        width=width,
    )


def _block_points(blob: _Blob, frame: Frame, space: FrameSpace) -> tuple[np.ndarray, float] | None:
    """A blob's 3D points, and how far (m) depth noise may have moved them; None when too few
    have a depth."""
    raw = frame.depth[blob.rows, blob.cols]
    if blob.blurred or space.noise > _EXACT_DEPTH:
        depth = _smoothed_depth(frame.depth, blob.rows, blob.cols)
    else:  # a clean depth image and sharp edges: each pixel's own depth is exact
        depth = np.where(raw > 0, raw, np.nan).astype(np.float32)
    good = np.isfinite(depth)
    if good.sum() < CameraPerceiver.MIN_PIXELS:
        return None
    # What the smoothing removed is a measure of the noise left in the points.
    jitter = 1.4826 * float(np.median(np.abs(raw[good] - depth[good])))
    return frame.points(blob.rows[good], blob.cols[good], depth[good]), jitter


#: Offsets of a pixel's 5×5 neighbourhood.
_NEAR = np.array([(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)])


def _smoothed_depth(depth: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Each pixel's depth as the median over its 5×5 neighbours that belong to the same blob,
    taken in mirrored pairs (a neighbour counts only with its opposite one): noise averages
    out, no neighbouring object's depth leaks in at the silhouette, and on a slanted face the
    median stays the pixel's own depth even at the blob's edge (a one-sided neighbourhood would
    pull it towards the inside)."""
    h, w = depth.shape
    mine = np.full((h + 4, w + 4), np.nan, np.float32)
    mine[rows + 2, cols + 2] = depth[rows, cols]
    samples = mine[rows[:, None] + 2 + _NEAR[:, 0], cols[:, None] + 2 + _NEAR[:, 1]]
    with np.errstate(invalid="ignore"):
        usable = samples > 0  # not NaN: in the blob with a depth
    samples[~(usable & usable[:, ::-1])] = np.nan  # _NEAR is in mirrored order
    samples.sort(axis=1)  # NaNs last
    counts = np.isfinite(samples).sum(axis=1)
    middle = np.maximum(counts - 1, 0) // 2
    low = samples[np.arange(len(rows)), middle]
    high = samples[np.arange(len(rows)), np.maximum(counts // 2, 0)]
    result = np.where(counts % 2 == 1, low, (low + high) / 2)
    return np.where(counts > 0, result, np.nan).astype(np.float32)


#: Yaws tried (radians) when fitting a block's footprint; a square repeats every 90°.
_YAWS = np.deg2rad(np.arange(0.0, 90.0, 3.0))
#: Projections on the u axes (first half of the columns) and v axes (second half) of the
#: yaws: a point's (u, v) at every yaw is `xy @ _AXES`.
_AXES = np.concatenate(
    [np.stack([np.cos(_YAWS), np.sin(_YAWS)]), np.stack([-np.sin(_YAWS), np.cos(_YAWS)])], axis=1
)


def _centre_region(
    xy: np.ndarray,
    size: float,
    tolerance: float,
    sides: np.ndarray | None = None,
    camera: np.ndarray | None = None,
) -> tuple[float, float, float, float] | None:
    """Where a cube of `size` holding all these points (in plan) may have its centre: the
    middle and half-sizes of the box around every such centre, over the yaws it may have;
    None when no yaw fits. The extreme 2 % of points on each side are ignored (noise).

    `sides` are the points seen on its side faces (below its top), `camera` where the camera
    is (x, y). A side face seen is turned towards the camera, so at the block's yaw every side
    point lies on one of the two faces turned that way, and a face seen over some width fixes
    the centre half a block behind it. Yaws at which they do not are dropped (unless none is
    left: then the points alone decide)."""
    if len(xy) < 3:
        return None
    count = len(_YAWS)
    low, high = _ends(xy @ _AXES)
    fits = (high[:count] - low[:count] <= size + tolerance) & (
        high[count:] - low[count:] <= size + tolerance
    )
    if not fits.any():
        return None
    half = size / 2 + tolerance / 2
    # The centre's u (first half) and v (second half) at every yaw lie in [start, end].
    start, end = high - half, low + half
    if sides is not None and camera is not None and len(sides) >= 8:
        faced, face_start, face_end = _faces(
            sides, camera - xy.mean(axis=0), size, max(tolerance - 0.002, 0.003)
        )
        if (fits & faced).any():
            start, end = np.maximum(start, face_start), np.minimum(end, face_end)
            fits &= faced & (start[:count] <= end[:count]) & (start[count:] <= end[count:])
            if not fits.any():
                return None
    chosen = np.nonzero(fits)[0]
    c, s = np.cos(_YAWS[chosen]), np.sin(_YAWS[chosen])
    corners = [
        (cu * c - cv * s, cu * s + cv * c)
        for cu in (start[chosen], end[chosen])
        for cv in (start[chosen + count], end[chosen + count])
    ]
    xs = np.concatenate([x for x, _ in corners])
    ys = np.concatenate([y for _, y in corners])
    x0, x1, y0, y1 = float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max())
    return (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2


def _thinned(points: np.ndarray, most: int) -> np.ndarray:
    """At most `most` of the points, evenly taken."""
    step = -(-len(points) // most)
    return points[::step] if step > 1 else points


def _ends(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column, the 2nd and 98th percentiles (the extremes, less outliers)."""
    k = len(values) // 50
    ends = [k, len(values) - 1 - k]
    low, high = np.partition(values, ends, axis=0)[ends]
    return low, high


def _faces(
    sides: np.ndarray, towards: np.ndarray, size: float, tolerance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per yaw: whether the side points lie on the faces turned towards the camera; and the
    bounds of the centre's u and v (as in `_centre_region`) those faces give."""
    count = len(_YAWS)
    projected = sides @ _AXES  # (N, 2 yaws): u at every yaw, then v
    sign = np.where(towards @ _AXES >= 0, 1.0, -1.0)  # which way each axis faces the camera
    outward = projected * sign
    face = _ends(outward)[1]
    on = outward >= face - tolerance
    faced = (on[:, :count] | on[:, count:]).mean(axis=0) >= 0.95
    # A face seen over some width (not just the end of the neighbouring face) places the
    # centre half a block behind it; its width runs along the other axis.
    across = np.concatenate([projected[:, count:], projected[:, :count]], axis=1)
    wide = np.where(on, across, np.inf).min(axis=0)
    far = np.where(on, across, -np.inf).max(axis=0)
    seen = (on.sum(axis=0) >= 5) & (far - wide >= 0.006)
    behind = (face - size / 2) * sign
    start = np.where(seen, behind - tolerance / 2, -np.inf)
    end = np.where(seen, behind + tolerance / 2, np.inf)
    return faced, start, end


def _narrowed(
    region: tuple[float, float, float, float], space: FreeSpace, band: np.ndarray, size: float
) -> tuple[float, float, float, float]:
    """The centre region less the centres that would put the block where the frame shows free
    space at heights the block surely fills (between its lowest and highest points seen): the
    rays that reached its visible faces passed through free space in front of them."""
    x, y, sx, sy = region
    area = (x - sx, x + sx, y - sy, y + sy)
    centres = possible_centres(space, area, band, size)
    if not len(centres):
        return region  # the frame contradicts itself here; keep what the points alone say
    margin = STEP / math.sqrt(2)
    x0, y0 = np.maximum(centres.min(axis=0) - margin, (area[0], area[2]))
    x1, y1 = np.minimum(centres.max(axis=0) + margin, (area[1], area[3]))
    return float(x0 + x1) / 2, float(y0 + y1) / 2, float(x1 - x0) / 2, float(y1 - y0) / 2


#: Heights (m) over a block's top at which the column above it is looked at.
_ABOVE = np.arange(0.008, 0.0451, 0.008)


def _ceiling(space: FreeSpace, column: np.ndarray, top: float, least: float) -> float | None:
    """The lowest height (robot frame) from which the column over a block's top is seen free
    all the way up to the height of the scene's lowest block higher; None when it is not."""
    heights = top + _ABOVE * (least / 0.045)
    points = np.column_stack([np.full((len(heights), 2), column), heights])
    free = space.free(points)
    if not free[-1]:
        return None
    lowest = len(free) - 1
    while lowest > 0 and free[lowest - 1]:
        lowest -= 1
    return float(heights[lowest])


def _without_collisions(observations: list[Observation]) -> list[Observation]:
    """Two blocks cannot fill the same space: two observations that would are not both right,
    and which one is wrong (a patch of odd colour on the other, say) cannot be told — neither
    is kept, so both blocks count as not seen."""
    return [
        obs
        for obs in observations
        if not any(other is not obs and _collide(obs, other) for other in observations)
    ]


def _collide(a: Observation, b: Observation) -> bool:
    """Whether two blocks seen would overlap: centres closer than 0.6 of the narrower one, and
    more than half the lower one's height of what they surely fill in common."""
    near = math.hypot(a.x - b.x, a.y - b.y) < 0.6 * min(a.size, b.size)
    # What each surely fills: up to its top seen, down from where its bottom is at the highest
    # (a block whose top is hidden under another one reaches higher than its top seen).
    a_low = min(a.highest, a.top + a.height) - a.height
    b_low = min(b.highest, b.top + b.height) - b.height
    shared = min(a.top, b.top) - max(a_low, b_low)
    return near and shared > 0.5 * min(a.height, b.height)


#: OpenCV hues of the primaries red, green and blue.
_PRIMARY_HUES = np.array([0.0, 60.0, 120.0], np.float32)
#: How far (OpenCV hue units) a clipped pixel's hue may be off on the side clipping cannot
#: explain (quantisation, a slight hue shift).
_CLIP_SLACK = 3.0


def _colour_distances(hue: np.ndarray, rgb: np.ndarray, centres: list[float]) -> np.ndarray:
    """The hue distance (K, N) from each pixel to each of K colours; infinite where the colour
    cannot be the pixel's.

    A pixel with one channel at 255 was clipped: its real value was higher, and its real hue
    lies between the hue measured and that channel's primary (clipping pulls hues away from
    it — a bright orange face reads yellowish). A colour on the other side of the measured hue
    is not this pixel's colour, however near."""
    clipped = rgb >= 255
    single = clipped.sum(axis=1) == 1
    primary = _PRIMARY_HUES[np.argmax(clipped, axis=1)]
    towards = _signed_hue(primary, hue)
    distances = []
    for centre in centres:
        offset = _signed_hue(np.float32(centre), hue)
        beyond = (np.sign(offset) != np.sign(towards)) | (
            np.abs(offset) > np.abs(towards) + _CLIP_SLACK
        )
        excluded = single & beyond & (np.abs(offset) > _CLIP_SLACK)
        distances.append(np.where(excluded, np.inf, np.abs(offset)))
    return np.stack(distances)


def _signed_hue(target: np.ndarray | np.float32, hue: np.ndarray) -> np.ndarray:
    """From `hue` to `target`, the short way round (OpenCV hue wraps at 180)."""
    return np.asarray((target - hue + 90.0) % 180.0 - 90.0)


def _over_table(points: np.ndarray, scene: Scene, margin: float = 0.1) -> np.ndarray:
    (cx, cy), (hx, hy) = scene.table.center, scene.table.half_size
    return (np.abs(points[..., 0] - cx) <= hx + margin) & (
        np.abs(points[..., 1] - cy) <= hy + margin
    )


def _form(
    xy: np.ndarray, heights: np.ndarray, tolerance: float, free_above: bool
) -> tuple[Shape | None, float | None]:
    """The shape and footprint width one block's points show, or None for what they do not
    show clearly.

    Its top is the band of points within `_TOP_BAND` of its highest. A roof's top band is its
    ridge, a thin strip with free space over it (under a block, the strip seen may be just the
    upper edge of a side); every other shape's is its top face. The top face tells a shape only
    when it is seen whole (its rectangle about square; a face half hidden behind a block on it
    is not): a disc is as wide in every direction and fills π/4 of its rectangle, a square face
    is √2 times as wide across its diagonal as across its sides. A flat face is a slab's
    when the block's whole height, from the table, is low for its width, and a cube's when the
    points seen of it already span most of its width in height."""
    ranked = np.sort(heights)
    top = ranked[-1 - len(ranked) // 50]
    band = xy[heights >= top - _TOP_BAND].astype(np.float32)
    if len(band) < _LEAST_RIDGE_POINTS:
        return None, None
    centre, (a, b), angle = cv2.minAreaRect(band)
    narrow, long = sorted((float(a), float(b)))
    _, footprint, _ = cv2.minAreaRect(xy.astype(np.float32))
    ridge = long >= max(_LEAST_WIDTH, _WHOLE * max(footprint))  # as long as the block
    if narrow < _RIDGE_RATIO * long and ridge and free_above:
        # A ridge, or what is left of a top face some of whose pixels were not read: a roof's
        # slopes fall away from the ridge at its pitch, a cube's sides drop straight down at
        # its edge.
        along = np.deg2rad(angle if a >= b else angle + 90.0)
        across = np.array([-np.sin(along), np.cos(along)])
        distance = np.abs((xy - np.asarray(centre)) @ across)
        middle = (distance > _SLOPE_FROM) & (distance < _SLOPE_TO * long)
        if middle.sum() < _LEAST_RIDGE_POINTS:
            return None, None
        pitch = float(np.median((top - heights[middle]) / distance[middle]))
        if not _PITCH[0] <= pitch <= _PITCH[1]:
            return None, None
        return Shape.ROOF, float(max(footprint))
    if (
        len(band) < _LEAST_TOP_POINTS
        or long < _LEAST_WIDTH
        or narrow < _SQUARE * long
        or long < _WHOLE * max(footprint)
    ):
        # Part of the face is hidden (behind a block in front, under one on it): neither its
        # shape nor its width shows. A face seen whole spans what is seen of the block.
        return None, None
    # Across every direction, a disc is as wide as its diameter; a square face, from its side
    # to its diagonal (√2 times as wide). Its middle may be hidden under a block on it: the
    # extremes are at its rim, so every point counts (a few points make a square's corner).
    # A disc also fills only π/4 of its rectangle; a square face seen whole fills all of it,
    # but one partly hidden under a block on it can fill as little.
    projected = band @ _DIRECTIONS
    widths = projected.max(axis=0) - projected.min(axis=0)
    spread = float(widths.max() / widths.min())
    fill = float(cv2.contourArea(cv2.convexHull(band))) / (narrow * long)
    if spread < _ROUND and fill < _DISC_FILL:
        return Shape.DISC, long
    if spread < _SQUARE_SPREAD:
        return None, None
    width = (narrow + long) / 2  # the rectangle of a square face is the face
    seen_height = top - ranked[len(ranked) // 50]
    if seen_height > _CUBE_RATIO * width:
        return Shape.CUBE, width
    if top < _SLAB_RATIO * width + tolerance:
        return Shape.SLAB, width
    return None, width


#: Depth noise (m) above which a frame's points do not show shapes (the depth is smoothed).
_EXACT_DEPTH = 0.0003
#: The band (m) under a block's highest point taken as its top.
_TOP_BAND = 0.0025
_LEAST_TOP_POINTS = 20
_LEAST_RIDGE_POINTS = 8
#: Where a roof's slopes are looked at: from this far (m) off the ridge line to this share of
#: the ridge's length (a roof is as long as it is wide: its eaves are at half); and the drop
#: per metre off the ridge they show (a roof's sides rise one in one).
_SLOPE_FROM = 0.004
_SLOPE_TO = 0.35
_PITCH = (0.6, 1.6)
#: A top band narrower than this share of its length is a ridge.
_RIDGE_RATIO = 0.3
#: A face's rectangle is seen whole when its sides are this close to equal, and at least
#: this wide (m).
_SQUARE = 0.88
_LEAST_WIDTH = 0.015
_WHOLE = 0.85
#: Image noise (see `image_noise`) from which a blob's outline is too ragged to tell shapes.
_GRAINY = 2.0
#: The widest over the narrowest a face is across every direction, at most for a disc (1) and
#: at least for a square (√2), and how much of its rectangle a disc fills at most (π/4);
#: measured in the cell: discs 1.03–1.16 and 0.79–0.85, squares 1.2–1.75 and 0.6–0.98.
_ROUND = 1.17
_SQUARE_SPREAD = 1.25
_DISC_FILL = 0.88
_DIRECTIONS = np.stack(
    [np.cos(np.deg2rad(np.arange(0, 180, 5))), np.sin(np.deg2rad(np.arange(0, 180, 5)))]
).astype(np.float32)
#: Height over width above which a block is a cube; below which, from the table, a slab.
_CUBE_RATIO = 0.6
_SLAB_RATIO = 0.45
