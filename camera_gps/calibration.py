"""The ceiling camera calibrated from one empty-floor frame and the map: floor points proposed,
matched to the map's corners and measured. Pure: a frame and a map in, points and a camera out.

1. `floor_outline`: the bright floor's four corners in the frame. Each pixel is compared with
   the brightest within about a cell (so vignetting and a lighting ramp do not matter): the
   floor is the largest region, wholly in view, of pixels near that brightest, where the black
   strips and the surround along the floor's edge, dark or merely darker, fall well below.
   Its convex hull is cut to four sides, each side a line fitted to the outline's points along
   its middle (a strip touching the floor's edge, or an obstacle in a corner cell, only
   notches the outline), the corners where the lines meet.
2. `oriented`: which map corner each of them is — of the four turns and their mirror images,
   the one whose homography sees the map's obstacles where the map has them
   (`detect.obstacle_grid` through it, cell by cell); a floor no order fits is not the map's.
3. `map_corners`: the grid vertices where the floor shows a corner: one or three of the four
   cells around the vertex dark, or two across a diagonal (outside the map counts as dark:
   the surround); vertex (r, c) lies at x = r · CELL, y = c · CELL (`base.epuck.CELL`).
4. `propose`: every map corner the four corners' homography puts in view is matched to the
   nearest corner OpenCV finds there (`goodFeaturesToTrack`, `cornerSubPix`) within 4 px,
   the homography fitted again to what matched, and matched again within 2 px. Then each
   corner is measured by its edges (`edge_corner`: lines fitted to sub-pixel edge crossings,
   which a blurred corner does not bias as it does cornerSubPix), the homography fitted to
   those, and points it misses by more than three times the median dropped.
5. `fitted`: `base.camera.calibrated`'s camera of the points (the launch file's own fit), and
   `differing_cells`, the cells whose obstacles seen through it are not the map's.

With a lens (`lens_matrix` K and `distortion`, `camera_gps.lens`'s fit) straight floor lines
bow, by tens of pixels near the frame's corners, and the steps above, which match corners to
a homography's prediction within a few pixels, would find few of them. So `propose` first
takes the frame through the lens model back to the ideal pinhole's pixels (`undistorted_view`:
every pixel of a canvas large enough to hold the whole frame, so the lens crops nothing, read
from where the lens puts it), proposes there, and turns the points back into the frame's own
pixels (`base.camera.distort`): the launch file's points are pixels as the lens shows them.
`fitted` then undistorts them again before the homography, and measures its errors in
undistorted pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from base.camera import Camera, calibrated, distort, undistort
from base.errors import InputError
from base.floor import CELL
from base.grid import FREE
from camera_gps.detect import obstacle_grid

Point = tuple[float, float, float, float]  # u, v pixels; x, y floor metres
Vertex = tuple[int, int]  # a grid vertex: x = r · CELL, y = c · CELL

MIN_FLOOR = 0.05  # the floor covers at least this share of the frame
MAX_DIFFERING = 0.1  # a floor whose best corner order gets more of the map's cells wrong is
# not this map's
ASPECT_SLACK = 0.2  # the outline's side ratio may be this far (relative) from the map's
GATES = (4.0, 2.0)  # pixels: a predicted corner matches a detected one this near, then nearer
OUTLIER = 3.0  # a point the fit misses by more than this many times the median is dropped
MIN_OUTLIER = 0.5  # ... and by more than this many pixels


class CalibrationError(InputError):
    """The frame does not show the map's floor well enough to calibrate on."""


@dataclass(frozen=True)
class Proposal:
    """The floor points proposed: matched pixel corners and their map corners."""

    points: list[Point]  # u, v, x, y
    vertices: list[Vertex]  # each point's grid vertex
    outline: np.ndarray  # the floor's four pixel corners, at map corners (0, 0), (0, C),
    # (R, C), (R, 0) in that order
    predicted: int  # map corners the first homography put in view
    differing: int  # cells the first homography's obstacle grid gets wrong
    tied: int  # corner orders that fit the map as well as the one taken (1: unambiguous)
    view: tuple[int, int] | None = None  # with a lens: the undistorted canvas proposed on
    # (width, height, pixels); the points and the outline are the frame's own pixels


LensModel = tuple[tuple[float, ...], tuple[float, ...]]  # K (row-major 3 × 3) and the distortion
MAX_VIEW = 2.0  # the undistorted canvas is at most this many times the frame's width and height


def undistorted_view(frame: np.ndarray, lens: LensModel) -> tuple[np.ndarray, np.ndarray]:
    """The frame as the ideal pinhole sees it (K again as the camera matrix, so pixels keep
    their scale), and the canvas's offset: canvas pixel (u, v) is the ideal pixel (u, v) −
    offset. The canvas holds the whole frame undistorted (a barrel lens's frame reaches
    beyond its own corners once straightened; the same size would cut the floor there), at
    most MAX_VIEW times the frame; where the frame shows nothing its edge is carried on (a
    floor running off the frame still runs off the canvas, and is refused as such). Each
    canvas pixel is read (bilinearly) from where `base.camera.distort` puts its ideal pixel."""
    matrix, coefficients = lens
    height, width = frame.shape[:2]
    along = np.linspace(0.0, 1.0, 129)
    ends = np.zeros_like(along), np.ones_like(along)
    border_u = np.concatenate([along, along, *ends]) * (width - 1)
    border_v = np.concatenate([*ends, along, along]) * (height - 1)
    ideal_u, ideal_v = undistort(matrix, coefficients, border_u, border_v)
    spare = (MAX_VIEW - 1) / 2
    low = np.floor(np.maximum([ideal_u.min(), ideal_v.min()], [-spare * width, -spare * height]))
    high = np.ceil(
        np.minimum(
            [ideal_u.max(), ideal_v.max()], [(1 + spare) * width - 1, (1 + spare) * height - 1]
        )
    )
    offset = -low
    size = (int(high[0] - low[0]) + 1, int(high[1] - low[1]) + 1)
    v, u = np.mgrid[0 : size[1], 0 : size[0]].astype(np.float64)
    raw_u, raw_v = distort(matrix, coefficients, u - offset[0], v - offset[1])
    view = cv2.remap(
        np.asarray(frame),
        raw_u.astype(np.float32),
        raw_v.astype(np.float32),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return view, offset


def floor_outline(frame: np.ndarray, cells: int = 500) -> np.ndarray:
    """The bright floor's four corners, sub-pixel, clockwise on the image from the one nearest
    its top-left; CalibrationError when no floor stands out from a darker surround. `cells`,
    the map's, says roughly how large a cell is in the frame."""
    gray = np.asarray(frame)
    if gray.ndim != 2 or gray.size == 0:
        raise CalibrationError("the frame is not a grayscale image")
    mask = _floor_mask(cv2.GaussianBlur(gray, (5, 5), 0), np.sqrt(gray.size / cells))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=cv2.contourArea).reshape(-1, 2).astype(np.float64)
    quad = _four_corners(cv2.convexHull(contour.astype(np.float32)).reshape(-1, 2))
    quad = _refined(quad, contour)
    if _area(quad) < 0:
        quad = quad[::-1]
    start = int(np.argmin(quad.sum(axis=1)))
    return np.roll(quad, -start, axis=0)


FLAT = 0.85  # a floor pixel is at least this share of the brightest within its reach


def _floor_mask(smooth: np.ndarray, cell: float) -> np.ndarray:
    """The floor's pixels, whatever the light: each pixel against the brightest within about
    a cell (the floor near it, if it is on or by the floor), kept at FLAT of that or more —
    the strips and the surround along the floor's edge fall below, vignetting and a lighting
    ramp do not — and of those regions the largest wholly in view."""
    reach = int(np.clip(0.8 * cell, 5, max(smooth.shape) / 4))
    brightest = cv2.dilate(smooth, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * reach + 1,) * 2))
    level = float(np.percentile(smooth, 99))
    lit = (smooth >= FLAT * brightest) & (brightest > 0.2 * level) & (smooth > 0)
    opened = cv2.morphologyEx(lit.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=4)
    left, top = stats[:, cv2.CC_STAT_LEFT], stats[:, cv2.CC_STAT_TOP]
    right = left + stats[:, cv2.CC_STAT_WIDTH]
    bottom = top + stats[:, cv2.CC_STAT_HEIGHT]
    height, width = smooth.shape
    whole = (left > 0) & (top > 0) & (right < width) & (bottom < height)
    whole[0] = False  # the background label
    area = np.where(whole, stats[:, cv2.CC_STAT_AREA], 0)
    label = int(np.argmax(area))
    share = area[label] / smooth.size
    if share < MIN_FLOOR:
        biggest = int(np.argmax(stats[1:, cv2.CC_STAT_AREA])) + 1 if count > 1 else 0
        if biggest and stats[biggest, cv2.CC_STAT_AREA] >= MIN_FLOOR * smooth.size:
            raise CalibrationError(
                "no floor outline found: the bright floor runs off the frame's edge, so its "
                "corners are not in view against a darker surround"
            )
        raise CalibrationError(
            f"no floor found: the largest bright region wholly in view covers "
            f"{100 * share:.1f} % of the frame"
        )
    mask = (labels == label).astype(np.uint8)
    inside = float(np.median(smooth[mask > 0]))
    ring = [cv2.dilate(mask, np.ones((n, n), np.uint8)) for n in (5, 9)]
    around = ring[1] - ring[0]
    outside = float(np.median(smooth[around > 0]))
    if inside < 1.1 * outside + 10:
        raise CalibrationError(
            f"no floor found: the bright region (grey {inside:.0f}) hardly stands out from "
            f"its surroundings ({outside:.0f})"
        )
    return mask


def _area(quad: np.ndarray) -> float:
    """The shoelace sum: positive for a polygon clockwise on the image (v points down)."""
    u, v = quad[:, 0], quad[:, 1]
    return float(0.5 * np.sum(u * np.roll(v, -1) - np.roll(u, -1) * v))


def _four_corners(hull: np.ndarray) -> np.ndarray:
    """The hull simplified to a quadrilateral: approxPolyDP with a growing tolerance."""
    perimeter = cv2.arcLength(hull.reshape(-1, 1, 2), True)
    for share in np.geomspace(0.002, 0.2, 40):
        approx = cv2.approxPolyDP(hull.reshape(-1, 1, 2), share * perimeter, True)
        if len(approx) == 4:
            return approx.reshape(4, 2).astype(np.float64)
        if len(approx) < 4:
            break
    raise CalibrationError("no floor outline found: the bright region is not four-sided")


def _refined(quad: np.ndarray, contour: np.ndarray) -> np.ndarray:
    """Each side a line fitted to the outline's points along its middle 80 %, the corners
    where consecutive lines meet; a notch (a strip at the edge) is far from the line and left
    out."""
    lines = []
    for i in range(4):
        a, b = quad[i], quad[(i + 1) % 4]
        point, direction = a, (b - a) / np.linalg.norm(b - a)
        length = float(np.linalg.norm(b - a))
        for gate in (max(3.0, 0.01 * length), 1.5):
            normal = np.array([-direction[1], direction[0]])
            rel = contour - point
            t = rel @ direction
            near = (np.abs(rel @ normal) <= gate) & (t >= 0.1 * length) & (t <= 0.9 * length)
            if near.sum() < 10:
                raise CalibrationError("no floor outline found: a side of the floor is hidden")
            fitted = cv2.fitLine(contour[near].astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01)
            direction = fitted[:2, 0].astype(np.float64)
            if direction @ (b - a) < 0:
                direction = -direction
            p0 = fitted[2:, 0].astype(np.float64)
            point = p0 + ((a - p0) @ direction) * direction  # the foot of a on the line
        lines.append((point, direction))
    corners = [_meet(lines[i - 1], lines[i]) for i in range(4)]
    return np.array(corners)


def _meet(first: tuple[np.ndarray, np.ndarray], second: tuple[np.ndarray, np.ndarray]):
    (p, d), (q, e) = first, second
    matrix = np.column_stack([d, -e])
    if abs(np.linalg.det(matrix)) < 1e-9:
        raise CalibrationError("no floor outline found: two sides of the floor are parallel")
    s, _ = np.linalg.solve(matrix, q - p)
    return p + s * d


def floor_corners(shape: tuple[int, int]) -> np.ndarray:
    """The map's four corners in floor metres, in `Proposal.outline`'s order."""
    rows, cols = shape
    return np.array([(0, 0), (0, cols), (rows, cols), (rows, 0)], dtype=np.float64) * CELL


def homography(floor: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """The least-squares floor → pixel homography of matched points (x, y) → (u, v)."""
    matrix, _ = cv2.findHomography(floor.astype(np.float64), pixels.astype(np.float64), 0)
    if matrix is None:
        raise CalibrationError("these points fix no homography")
    return matrix / matrix[2, 2]


def apply(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) points through a 3 × 3 homography."""
    full = np.column_stack([points, np.ones(len(points))]) @ matrix.T
    return full[:, :2] / full[:, 2:3]


def camera_of(matrix: np.ndarray, shape: tuple[int, int], size: tuple[int, int]) -> Camera:
    """The camera with this homography over a map of `shape` cells, frames of `size` px."""
    floor = (shape[0] * CELL, shape[1] * CELL)
    return Camera(floor, width_px=size[0], height_px=size[1], homography=tuple(matrix.ravel()))


def oriented(
    frame: np.ndarray, outline: np.ndarray, truth: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The outline's corners in the map's corner order — of the 4 turns × 2 mirror images the
    one whose obstacle grid agrees best with the map (ties: the sides' ratio nearest the
    map's, then the ideal camera's order) — its homography, the cells it gets wrong, and how
    many orders tie with it."""
    target = floor_corners(truth.shape).astype(np.float32)
    aspect = truth.shape[1] / truth.shape[0]  # columns per row: along u in the ideal camera
    # the grids are compared on a frame shrunk by 2 or 4 where cells stay 10 px or more
    spacing = np.sqrt(abs(_area(outline)) / truth.size)
    f = 1.0 / (4 if spacing >= 40 else 2 if spacing >= 20 else 1)
    small = cv2.resize(frame, None, fx=f, fy=f, interpolation=cv2.INTER_AREA) if f < 1 else frame
    scale = np.array([[f, 0, 0.5 * f - 0.5], [0, f, 0.5 * f - 0.5], [0, 0, 1]])
    size = (small.shape[1], small.shape[0])
    scored = []
    for mirror in (False, True):
        ring = outline[::-1] if mirror else outline
        for turn in range(4):
            order = np.roll(ring, -turn, axis=0)
            matrix = cv2.getPerspectiveTransform(target, order.astype(np.float32))
            seen = camera_of(scale @ matrix, truth.shape, size)
            grid = obstacle_grid(small, seen, truth.shape)
            wrong = int(np.count_nonzero(grid != (truth != FREE)))
            misfit = abs(_sides(order) - aspect) / aspect > ASPECT_SLACK
            scored.append((wrong, misfit, mirror, turn, order, matrix))
    scored.sort(key=lambda s: s[:4])
    wrong, misfit, _, _, order, matrix = scored[0]
    cells = truth.size
    if wrong > max(2, MAX_DIFFERING * cells) or misfit:
        ratio = _sides(outline)
        if min(abs(ratio - aspect) / aspect, abs(1 / ratio - aspect) / aspect) > ASPECT_SLACK:
            raise CalibrationError(
                f"the map's size does not fit the floor: the floor seen is {ratio:.2f} times "
                f"as long one way as the other, the map's {truth.shape[0]} × "
                f"{truth.shape[1]} cells {max(aspect, 1 / aspect):.2f}"
            )
        raise CalibrationError(
            f"the floor seen is not this map's ({truth.shape[0]} × {truth.shape[1]} cells): "
            f"turned its best way, {wrong} of its {cells} cells differ"
        )
    tied = sum(1 for s in scored if s[0] == wrong and s[1] == misfit)
    return order, matrix, wrong, tied


def _sides(order: np.ndarray) -> float:
    """The ratio of the quadrilateral's first and third sides to its second and fourth: along
    the map's columns over along its rows, when `order` is in the map's corner order."""
    length = np.linalg.norm(np.roll(order, -1, axis=0) - order, axis=1)
    return float((length[0] + length[2]) / (length[1] + length[3]))


def map_corners(truth: np.ndarray) -> list[Vertex]:
    """Grid vertices where the floor shows a corner: of the four cells meeting there, one or
    three dark, or two across a diagonal; outside the map is dark (the surround)."""
    dark = np.pad(truth != FREE, 1, constant_values=True)
    a, b, c, d = dark[:-1, :-1], dark[:-1, 1:], dark[1:, :-1], dark[1:, 1:]
    count = a.astype(int) + b + c + d
    corner = (count == 1) | (count == 3) | ((count == 2) & (a == d))
    return [(int(r), int(c)) for r, c in np.argwhere(corner)]


def cell_pixels(matrix: np.ndarray, shape: tuple[int, int]) -> float:
    """A cell's side in pixels at the floor's centre, through the homography."""
    x, y = shape[0] * CELL / 2, shape[1] * CELL / 2
    p = apply(matrix, np.array([[x, y], [x + CELL, y], [x, y + CELL]]))
    (a, b), (c, d) = p[1] - p[0], p[2] - p[0]
    return float(np.sqrt(abs(a * d - b * c)))


def image_corners(frame: np.ndarray, spacing: float, near: np.ndarray, gate: float) -> np.ndarray:
    """(N, 2) corners found in the frame within `gate` px of a point of `near`: OpenCV's
    goodFeaturesToTrack, refined by cornerSubPix; `spacing`, the pixels between grid
    vertices, sets their windows."""
    gray = np.asarray(frame, dtype=np.uint8)
    found = cv2.goodFeaturesToTrack(
        gray, maxCorners=0, qualityLevel=0.01, minDistance=max(3.0, spacing / 4), blockSize=5
    )
    if found is None or len(near) == 0:
        return np.zeros((0, 2))
    found = found.reshape(-1, 2)
    distance, _ = cKDTree(near).query(found, distance_upper_bound=gate)
    found = found[np.isfinite(distance)]
    if len(found) == 0:
        return np.zeros((0, 2))
    half = _window(spacing)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 50, 0.001)
    refined = cv2.cornerSubPix(
        gray, found.reshape(-1, 1, 2).astype(np.float32), (half, half), (-1, -1), criteria
    )
    return refined.reshape(-1, 2).astype(np.float64)


def _window(spacing: float) -> int:
    """cornerSubPix's half window: a fifth of a cell, 3 to 7 px."""
    return int(np.clip(spacing / 5, 3, 7))


def _matched(predicted: np.ndarray, found: np.ndarray, gate: float) -> list[tuple[int, int]]:
    """(predicted index, found index) pairs: each prediction's nearest found corner within
    the gate, each found corner given to its nearest prediction only."""
    if len(found) == 0 or len(predicted) == 0:
        return []
    distance, index = cKDTree(found).query(predicted, distance_upper_bound=gate)
    best: dict[int, tuple[float, int]] = {}
    for i, (d, j) in enumerate(zip(distance, index, strict=True)):
        if np.isfinite(d) and (j not in best or d < best[j][0]):
            best[int(j)] = (float(d), i)
    return sorted((i, j) for j, (_, i) in best.items())


_AXES = ((1, 0), (-1, 0), (0, 1), (0, -1))  # the four grid half-lines from a vertex
MAX_RUN = 3  # cells of a straight edge sampled from a corner
MIN_CONTRAST = 15.0  # grey levels across an edge profile


def edge_corner(
    image: np.ndarray, matrix: np.ndarray, dark: np.ndarray, vertex: Vertex, spacing: float
) -> np.ndarray | None:
    """A corner measured as the meeting of its two edges (sharper than cornerSubPix, which a
    blurred corner pulls towards its dark side): along each grid line through the vertex, the
    edge's sub-pixel crossings of the level half-way across it, perpendicular profiles every
    pixel or so over up to MAX_RUN cells of straight edge (not the last few pixels at either
    end), a line fitted to them; None when an edge is not seen clearly. `dark` is the map's
    obstacles padded by one dark cell all round; `matrix` floor → pixel."""
    r, c = vertex
    reach = float(np.clip(spacing / 6, 2.5, 6.0))
    steps = np.linspace(-reach, reach, int(8 * reach) + 1)
    lines: dict[int, list[np.ndarray]] = {0: [], 1: []}  # along x (rows), along y (columns)
    for dr, dc in _AXES:
        run = 0  # cells the edge runs straight from the vertex along this half-line
        first: tuple[bool, bool] | None = None
        while run < MAX_RUN:
            k = run if dr + dc > 0 else -run - 1  # the cells either side of the next segment
            if dr:
                sides = bool(dark[r + k + 1, c]), bool(dark[r + k + 1, c + 1])
            else:
                sides = bool(dark[r, c + k + 1]), bool(dark[r + 1, c + k + 1])
            if sides[0] == sides[1] or (run and sides != first):
                break
            first = sides
            run += 1
        if run == 0:
            continue
        start = max(0.15, 6.0 / spacing)
        s = np.linspace(start, run - start, max(6, int(run * spacing)))
        floor = np.column_stack([(r + dr * s) * CELL, (c + dc * s) * CELL])
        pixels = apply(matrix, floor)
        ahead = apply(matrix, floor + 0.01 * CELL * np.array([dr, dc])) - pixels
        ahead /= np.linalg.norm(ahead, axis=1, keepdims=True)
        normal = np.column_stack([-ahead[:, 1], ahead[:, 0]])
        grid = pixels[:, None, :] + steps[None, :, None] * normal[:, None, :]
        profile = cv2.remap(
            image, grid[..., 0].astype(np.float32), grid[..., 1].astype(np.float32),
            cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE,
        )  # fmt: skip
        low, high = profile[:, :3].mean(axis=1), profile[:, -3:].mean(axis=1)
        middle = (low + high) / 2
        above = profile > middle[:, None]
        flips = above[:, 1:] != above[:, :-1]
        clear = (np.abs(high - low) >= MIN_CONTRAST) & (flips.sum(axis=1) == 1)
        rows = np.flatnonzero(clear)
        i = np.argmax(flips[rows], axis=1)
        y0 = profile[rows, i] - middle[rows]
        y1 = profile[rows, i + 1] - middle[rows]
        t = steps[i] + (steps[i + 1] - steps[i]) * y0 / (y0 - y1)
        lines[0 if dr else 1].extend(pixels[rows] + t[:, None] * normal[rows])
    fits = []
    for axis in (0, 1):
        if len(lines[axis]) < 5:
            return None
        points = np.array(lines[axis], dtype=np.float32)
        dx, dy, x0, y0 = cv2.fitLine(points, cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
        direction, origin = np.array([dx, dy], float), np.array([x0, y0], float)
        normal = np.array([-direction[1], direction[0]])
        if np.sqrt(np.mean(((points - origin) @ normal) ** 2)) > 0.5:
            return None  # not a straight edge: something on it, or no edge at all
        fits.append((origin, direction))
    try:
        return _meet(fits[0], fits[1])
    except CalibrationError:
        return None


def measured(
    frame: np.ndarray, matrix: np.ndarray, truth: np.ndarray, vertices: list[Vertex]
) -> list[np.ndarray | None]:
    """Each vertex's corner measured by `edge_corner`, from where `matrix` predicts it."""
    image = cv2.GaussianBlur(np.asarray(frame, dtype=np.float32), (0, 0), 1.0)  # less noise
    dark = np.pad(truth != FREE, 1, constant_values=True)
    spacing = cell_pixels(matrix, truth.shape)
    return [edge_corner(image, matrix, dark, v, spacing) for v in vertices]


MIN_MATCHED = 0.5  # of the map's corners in view, at least this share must match
MIN_EDGES = 8  # corners measured by their edges enough to leave out the rest


def propose(frame: np.ndarray, truth: np.ndarray, lens: LensModel | None = None) -> Proposal:
    """The floor points of an empty-floor frame of the map `truth` (see the module's text);
    with a lens, proposed on the undistorted frame and given back in the frame's own pixels,
    as the lens shows them."""
    if lens is None:
        return _proposed(frame, truth)
    view, offset = undistorted_view(frame, lens)
    ideal = _proposed(view, truth)
    marks = np.array(ideal.points, dtype=np.float64).reshape(-1, 4)
    u, v = distort(*lens, marks[:, 0] - offset[0], marks[:, 1] - offset[1])
    ou, ov = distort(*lens, ideal.outline[:, 0] - offset[0], ideal.outline[:, 1] - offset[1])
    points = [
        (float(a), float(b), float(x), float(y))
        for a, b, x, y in zip(u, v, marks[:, 2], marks[:, 3], strict=True)
    ]
    return Proposal(
        points=points,
        vertices=ideal.vertices,
        outline=np.column_stack([ou, ov]),
        predicted=ideal.predicted,
        differing=ideal.differing,
        tied=ideal.tied,
        view=(view.shape[1], view.shape[0]),
    )


def _proposed(frame: np.ndarray, truth: np.ndarray) -> Proposal:
    """`propose` on a frame without distortion."""
    outline = floor_outline(frame, truth.size)
    order, matrix, differing, tied = oriented(frame, outline, truth)
    spacing = cell_pixels(matrix, truth.shape)
    vertices = map_corners(truth)
    floor = np.array(vertices, dtype=np.float64) * CELL
    height, width = frame.shape
    margin = _window(spacing) + 2
    predicted = apply(matrix, floor)
    in_view = (
        (predicted[:, 0] >= margin)
        & (predicted[:, 0] <= width - 1 - margin)
        & (predicted[:, 1] >= margin)
        & (predicted[:, 1] <= height - 1 - margin)
    )
    gates = [min(g, spacing / 4) for g in GATES]
    found = image_corners(frame, spacing, predicted[in_view], 2 * gates[0])
    pairs: list[tuple[int, int]] = []
    for gate in gates:
        pairs = [(i, j) for i, j in _matched(predicted, found, gate) if in_view[i]]
        if len(pairs) < 4:
            break
        matrix = homography(floor[[i for i, _ in pairs]], found[[j for _, j in pairs]])
        predicted = apply(matrix, floor)
    expected = int(in_view.sum())
    if len(pairs) < max(4, MIN_MATCHED * expected):
        raise CalibrationError(
            f"only {len(pairs)} of the map's {expected} corners in view matched a corner in "
            f"the frame (at least {max(4, int(np.ceil(MIN_MATCHED * expected)))} needed)"
        )
    chosen = [i for i, _ in pairs]
    # each corner measured by its edges; where they are not clear, cornerSubPix's point, or
    # none when enough corners were measured by their edges (cornerSubPix's are biased)
    pixels = found[[j for _, j in pairs]]
    edges = measured(frame, matrix, truth, [vertices[i] for i in chosen])
    clear = np.array([e is not None for e in edges])
    pixels = np.array([e if e is not None else p for e, p in zip(edges, pixels, strict=True)])
    if clear.sum() >= MIN_EDGES:
        chosen = [i for i, k in zip(chosen, clear, strict=True) if k]
        pixels = pixels[clear]
    matrix = homography(floor[chosen], pixels)
    if len(chosen) >= 5:  # what the fit misses by far was mismeasured
        miss = np.linalg.norm(apply(matrix, floor[chosen]) - pixels, axis=1)
        keep = miss <= max(MIN_OUTLIER, OUTLIER * float(np.median(miss)))
        chosen = [i for i, k in zip(chosen, keep, strict=True) if k]
        pixels = pixels[keep]
    points = [
        (float(p[0]), float(p[1]), float(floor[i][0]), float(floor[i][1]))
        for i, p in zip(chosen, pixels, strict=True)
    ]
    return Proposal(
        points=points,
        vertices=[vertices[i] for i in chosen],
        outline=order,
        predicted=expected,
        differing=differing,
        tied=tied,
    )


def spread(points: list[Point], count: int) -> list[int]:
    """Indices of up to `count` points spread over the floor: farthest-point sampling from
    the point nearest the floor's origin, so the floor's corners come early."""
    if len(points) <= count:
        return list(range(len(points)))
    floor = np.array([(p[2], p[3]) for p in points])
    chosen = [int(np.argmin(floor.sum(axis=1)))]
    nearest = np.linalg.norm(floor - floor[chosen[0]], axis=1)
    while len(chosen) < count:
        far = int(np.argmax(nearest))
        chosen.append(far)
        nearest = np.minimum(nearest, np.linalg.norm(floor - floor[far], axis=1))
    return sorted(chosen)


def fitted(
    points: list[Point],
    shape: tuple[int, int],
    size: tuple[int, int],
    *,
    height: float,
    nadir: tuple[float, float] | None,
    lens: LensModel | None = None,
) -> tuple[Camera, np.ndarray]:
    """`base.camera.calibrated`'s camera of the points (its InputError for points that fix no
    homography or miss by more than 3 px), and each point's reprojection error in pixels
    (`reprojection_errors`: with a lens, undistorted pixels)."""
    floor = (shape[0] * CELL, shape[1] * CELL)
    matrix, coefficients = lens if lens is not None else (None, None)
    camera, _ = calibrated(
        floor,
        points,
        height=height,
        nadir=nadir,
        size=size,
        lens_matrix=matrix,
        distortion=coefficients,
    )
    return camera, reprojection_errors(camera, points)


def reprojection_errors(camera: Camera, points: list[Point]) -> np.ndarray:
    """How far the camera's homography puts each point's floor position from its pixel:
    with a lens, in undistorted pixels (the marked pixel undistorted, the floor point through
    the homography alone), as `base.camera.calibrated` measures its 3 px limit."""
    marks = np.asarray(points, dtype=np.float64).reshape(-1, 4)
    u, v = camera.undistorted(marks[:, 0], marks[:, 1])
    seen = apply(camera.matrix, marks[:, 2:4])
    return np.hypot(seen[:, 0] - u, seen[:, 1] - v)


def differing_cells(frame: np.ndarray, camera: Camera, truth: np.ndarray) -> list[Vertex]:
    """The cells whose obstacle state seen through the camera differs from the map's."""
    grid = obstacle_grid(frame, camera, truth.shape)
    return [(int(r), int(c)) for r, c in np.argwhere(grid != (truth != FREE))]
