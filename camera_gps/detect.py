"""The camera GPS pipeline of SPEC §7, made robust: frames in, robot poses out. Pure, no I/O.

1. `spots` (`find_leds`): LEDs as small bright blobs by their shape — the Hessian's
   determinant at an LED's scale, both curvatures down — less the empty frame's own (strip
   corners), so an LED counts against its own surroundings, the white floor or the dark body,
   however dim or saturated; only the tiles that changed from the empty frame are looked at
   (bodies, LEDs, reflections), and the threshold rises with the frame's noise. Each spot's
   response-weighted centroid is its sub-pixel centre, and its response over the threshold its
   margin (a thin one says the exposure is too low).
2. `to_floor`: pixels to floor metres through the camera model, then the paper's perspective
   correction r′ = r (H − h) / H for points h above the floor.
3. `triplets`: group the points three by three by the e-puck's fixed LED distances (A–B and
   A–C 45° apart on the ring, B–C 90° apart) up to a common scale; a point in no such triple
   (a reflection) is no robot, and each point serves at most one robot (best-fitting triples
   first).
4. `pose_of`: the centre from the real LED layout — on the line from A through M, the midpoint
   of BC, at the ring's radius (at the triangle's scale) from A (SPEC §7's note: the paper's
   AM = MD is off by ~14 mm) — and the heading from the centre to A.
5. `associate`: new poses to the previous ones by an optimal assignment (the Hungarian method,
   `assignment.assign`), with a gate: a detection too far from every track is nobody's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from base.assignment import assign
from base.camera import Camera, led_spacing
from base.epuck import LED_HEIGHT, LED_RING
from base.grid import FREE, Cell

Pose2 = tuple[float, float, float]  # x, y, θ


#: LEDs are blobs of the Hessian's determinant at this scale (pixels): about an LED's blur
SCALE = 1.0
#: a blob's response must pass this, or NOISE_GAIN × the frame's noise variance if more
RESPONSE = 1200.0
NOISE_GAIN = 80.0
#: pixels are looked at only in tiles of this size where the frame moved from the empty one ...
TILE = 16
#: ... by this many grey levels, or CHANGE_GAIN × the noise's σ if more, in frames SHRINK
#: times smaller
CHANGE = 12
CHANGE_GAIN = 5.0
SHRINK = 4
#: a blob reaches down to this share of the threshold: its skirt weighs in its centre too
#: (a blurred or saturated LED's response is wide and flat-topped)
SKIRT = 0.25
#: a margin below this says the exposure is too low (the camera's log and `lab check` say so)
THIN_MARGIN = 2.0
_PAD = 12  # pixels of context around a window, so its borders make no blobs


class Spots(NamedTuple):
    """The LEDs found in a frame: sub-pixel (u, v) and each one's margin, its response over
    the threshold (1 is the least a spot can have; below 2 the exposure is thin)."""

    points: np.ndarray
    margins: np.ndarray


def find_leds(frame: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """Sub-pixel (u, v) of every LED-like spot in `frame` that is not in `empty`."""
    return spots(frame, empty).points


def spots(frame: np.ndarray, empty: np.ndarray) -> Spots:
    """The LED-like spots of `frame`: small bright blobs, found by their shape against their
    own surroundings (the Hessian's determinant, both curvatures down), less what the empty
    frame has there (strip corners) — so an LED shows on the white floor and on the dark
    body alike, saturated or barely above the floor. Only tiles that changed from the empty
    frame are looked at; each spot's centre is its response-weighted centroid."""
    steady, still = _empty_of(empty)
    h, w = frame.shape
    rows, cols = h // TILE, w // TILE
    noise = _noise(frame, empty)
    small = _shrunk(frame[: rows * TILE, : cols * TILE], still.shape[::-1])
    change = max(CHANGE, CHANGE_GAIN * noise)
    _, moved = cv2.threshold(cv2.absdiff(small, still), change, 255, cv2.THRESH_BINARY)
    tiles = cv2.resize(moved, (cols, rows), interpolation=cv2.INTER_AREA)
    hot = (tiles > 0).astype(np.uint8)
    cut = max(RESPONSE, NOISE_GAIN * noise**2)
    count, _, boxes, _ = cv2.connectedComponentsWithStats(hot, connectivity=8)
    if count <= 1:
        return Spots(np.zeros((0, 2)), np.zeros(0))
    # every window, with _PAD pixels of context, side by side in one mosaic: one pass of the
    # filters and one labelling for all of them
    windows = []
    for left, top, width, height, _ in boxes[1:]:
        v0, u0 = max(0, top * TILE - _PAD), max(0, left * TILE - _PAD)
        v1, u1 = min(h, (top + height) * TILE + _PAD), min(w, (left + width) * TILE + _PAD)
        windows.append((v0, v1, u0, u1))
    tall = max(v1 - v0 for v0, v1, _, _ in windows)
    starts = np.cumsum([0] + [u1 - u0 for _, _, u0, u1 in windows])
    mosaic = np.zeros((tall, int(starts[-1])), dtype=np.uint8)
    held = np.zeros(mosaic.shape, dtype=np.float32)
    inner = np.zeros(mosaic.shape, dtype=bool)
    for (v0, v1, u0, u1), at in zip(windows, starts, strict=False):
        mosaic[: v1 - v0, at : at + u1 - u0] = frame[v0:v1, u0:u1]
        held[: v1 - v0, at : at + u1 - u0] = steady[v0:v1, u0:u1]
        inner[_PAD : v1 - v0 - _PAD, at + _PAD : at + u1 - u0 - _PAD] = True
    response = _blobness(mosaic) - held
    # blobs down to SKIRT × the threshold (their faint skirts weigh too), kept when their peak
    # passes the threshold itself
    count, labels = cv2.connectedComponents(
        ((response > SKIRT * cut) & inner).astype(np.uint8), connectivity=8
    )
    # each blob's response-weighted centroid and peak, over its pixels only
    at = np.flatnonzero(labels)
    label = labels.ravel()[at]
    rise = response.ravel()[at].astype(np.float64)
    weight = rise - SKIRT * cut
    row, col = np.divmod(at, labels.shape[1])
    total = np.bincount(label, weight, count)
    v = np.bincount(label, weight * row, count)[1:] / total[1:]
    u = np.bincount(label, weight * col, count)[1:] / total[1:]
    peaks = np.zeros(count)
    np.maximum.at(peaks, label, rise)
    # an LED is a few pixels, bigger is a lamp or the sun
    kept = (np.bincount(label, minlength=count)[1:] <= 200) & (peaks[1:] > cut)
    u, v, peaks = u[kept], v[kept], peaks[1:][kept]
    which = np.searchsorted(starts, u, side="right") - 1
    corner = np.array([(v0, u0) for v0, _, u0, _ in windows], dtype=np.float64)[which]
    return Spots(np.column_stack([u - starts[which] + corner[:, 1], v + corner[:, 0]]), peaks / cut)


def _blobness(image: np.ndarray) -> np.ndarray:
    """The determinant of the Hessian at SCALE where both curvatures point down (a bright
    peak), else 0: large on a spot, small along an edge, whatever the levels around it."""
    g = cv2.GaussianBlur(image.astype(np.float32), (7, 7), SCALE)  # to 3 σ
    xx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    yy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    xy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3)
    det = xx * yy - xy * xy
    return det * ((xx + yy) < 0)


def _shrunk(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """`image` made (width, height) SHRINK times smaller, each pixel the mean of the 2 × 2
    at its centre (bilinear: a quarter of INTER_AREA's cost)."""
    return cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)


def _noise(frame: np.ndarray, empty: np.ndarray) -> float:
    """The sensor noise's σ, grey levels: from the frame's difference with the empty one
    (robust: the median absolute difference over every 16th pixel, robots and all, as the
    two frames share their light; the two frames' noise add)."""
    sample = (np.ascontiguousarray(frame[::16, ::16]), np.ascontiguousarray(empty[::16, ::16]))
    return 1.4826 * float(np.median(cv2.absdiff(*sample))) / math.sqrt(2.0)


_EMPTIES: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _empty_of(empty: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For one empty frame (computed once: a process keeps one for its whole life): its own
    blobs (strip corners, a screw) and its SHRINK-times smaller copy, what frames are compared
    with."""
    held = _EMPTIES.get(id(empty))
    if held is None or held[0] is not empty:
        steady = np.maximum(_blobness(empty), 0.0)
        _EMPTIES.clear()
        rows, cols = empty.shape[0] // TILE, empty.shape[1] // TILE
        small = (cols * TILE // SHRINK, rows * TILE // SHRINK)
        still = _shrunk(empty[: rows * TILE, : cols * TILE], small)
        _EMPTIES[id(empty)] = held = (empty, steady, still)
    return held[1], held[2]


def to_floor(points: np.ndarray, camera: Camera, h: float = LED_HEIGHT) -> np.ndarray:
    """Pixels → floor metres (x, y) of points h above the floor."""
    if len(points) == 0:
        return np.zeros((0, 2))
    x, y = camera.floor_point(points[:, 0], points[:, 1])
    x, y = camera.lifted(x, y, h)
    return np.column_stack([x, y])


#: the LEDs' triangle may look this much smaller or larger than the ring's: a spot's centre
#: sits off its LED by the same amount on every LED, towards the body or the floor
SCALES = (0.85, 1.2)


def triplets(points: np.ndarray, tolerance: float = 0.006) -> list[tuple[int, int, int]]:
    """(A, B, C) index triples whose distances fit one e-puck's front LEDs, up to a common
    scale within SCALES (each distance within `tolerance`, scaled, of the ring's)."""
    side, base = led_spacing()
    if len(points) < 3:
        return []
    low, high = SCALES
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    near = (d >= low * side - tolerance) & (d <= high * side + tolerance)
    norm = 2 * side * side + base * base
    found = []
    for a in range(len(points)):
        mates = np.flatnonzero(near[a]).tolist()
        row = d[a].tolist()
        for i, b in enumerate(mates):
            for c in mates[i + 1 :]:
                ab, ac, bc = row[b], row[c], float(d[b, c])
                scale = min(high, max(low, (side * (ab + ac) + base * bc) / norm))
                error = max(abs(ab - scale * side), abs(ac - scale * side), abs(bc - scale * base))
                if error <= tolerance * scale:
                    found.append((error, a, b, c))
    found.sort()
    return _most_triples(found[:MAX_CANDIDATES])


MAX_CANDIDATES = 40  # triples considered for the packing; beyond, the rest go greedily


def _most_triples(found: list[tuple[float, int, int, int]]) -> list[tuple[int, int, int]]:
    """The set of disjoint triples with the most members, then the least total error: a
    greedy best-first pick lets one triple mixing two robots' LEDs use up both robots."""
    best: tuple[int, float, list[tuple[int, int, int]]] = (0, 0.0, [])

    def search(i: int, used: frozenset[int], chosen: list, error: float) -> None:
        nonlocal best
        if len(chosen) > best[0] or (len(chosen) == best[0] and error < best[1]):
            best = (len(chosen), error, list(chosen))
        if i == len(found):
            return
        if len(chosen) + (len(found) - i) < best[0]:
            return  # cannot beat the best even taking every remaining triple
        e, a, b, c = found[i]
        if not {a, b, c} & used:
            chosen.append((a, b, c))
            search(i + 1, used | {a, b, c}, chosen, error + e)
            chosen.pop()
        search(i + 1, used, chosen, error)

    search(0, frozenset(), [], 0.0)
    return best[2]


def pose_of(a: np.ndarray, b: np.ndarray, c: np.ndarray, ring: float = LED_RING) -> Pose2:
    """The robot's centre and heading from its front LEDs A (ahead), B and C. The LEDs sit
    on the body's rim, half over the floor: each spot is pulled the same way along its
    radius, so the triangle is the ring's scaled about the centre. The centre is A less the
    ring's radius at the triangle's own scale along the heading."""
    side, base = led_spacing(ring)
    scale = (math.dist(a, b) + math.dist(a, c) + math.dist(b, c)) / (2 * side + base)
    m = (b + c) / 2
    ahead = a - m
    ahead = ahead / np.linalg.norm(ahead)
    centre = a - ring * scale * ahead
    return float(centre[0]), float(centre[1]), math.atan2(ahead[1], ahead[0])


def poses(frame: np.ndarray, empty: np.ndarray, camera: Camera) -> list[Pose2]:
    """Every robot seen in `frame`."""
    return [pose for pose, _ in sightings(frame, empty, camera)]


def sightings(frame: np.ndarray, empty: np.ndarray, camera: Camera) -> list[tuple[Pose2, float]]:
    """Every robot seen in `frame`, and the margin of its weakest LED (see `Spots`)."""
    found = spots(frame, empty)
    points = to_floor(found.points, camera)
    return [
        (pose_of(points[a], points[b], points[c]), float(found.margins[[a, b, c]].min()))
        for a, b, c in triplets(points)
    ]


def associate(
    previous: list[Pose2], seen: list[Pose2], gate: float | list[float] = 0.05
) -> dict[int, int]:
    """Previous index → seen index, minimising the total distance; a pair beyond its track's
    gate (metres; one for all or one per track) is impossible, not merely dropped afterwards
    (that track was not seen; that detection is nobody's)."""
    if not previous or not seen:
        return {}
    gates = np.broadcast_to(np.asarray(gate, dtype=float), (len(previous),))
    cost = np.array([[math.dist(p[:2], s[:2]) for s in seen] for p in previous])
    beyond = cost > gates[:, None]
    big = 1e6
    rows, cols = assign(np.where(beyond, big, cost))
    return {int(r): int(c) for r, c in zip(rows, cols, strict=True) if not beyond[r, c]}


def obstacle_grid(
    empty: np.ndarray, camera: Camera, shape: tuple[int, int], share: float = 0.5
) -> np.ndarray:
    """The obstacle map from the empty-floor frame: a pixel is dark below half the frame's
    mean brightness (the threshold follows the lighting), and a cell is an obstacle when at
    least `share` of the pixels that see its inner 80 % (its edges blur into the neighbours)
    are dark. Every pixel is taken back to the floor, so any calibration works, a rotated or
    tilted camera's too. 0 free, 1 obstacle, as map files."""
    from base.floor import CELL

    dark = cv2.GaussianBlur(empty, (3, 3), 0) < 0.5 * float(empty.mean())
    v, u = np.mgrid[0 : empty.shape[0], 0 : empty.shape[1]]
    x, y = camera.floor_point(u.ravel(), v.ravel())
    r, c = np.floor(x / CELL), np.floor(y / CELL)
    inner = (np.abs(x / CELL - r - 0.5) <= 0.4) & (np.abs(y / CELL - c - 0.5) <= 0.4)
    inner &= (r >= 0) & (r < shape[0]) & (c >= 0) & (c < shape[1])
    index = (r[inner] * shape[1] + c[inner]).astype(np.int64)
    size = shape[0] * shape[1]
    seen = np.bincount(index, minlength=size)
    black = np.bincount(index, weights=dark.ravel()[inner], minlength=size)
    grid = (seen > 0) & (black >= share * np.maximum(seen, 1))
    return grid.reshape(shape).astype(np.int8)


def floor_seen(
    empty: np.ndarray, camera: Camera, truth: np.ndarray, hidden: list[Cell]
) -> np.ndarray:
    """The obstacle grid of the empty-floor frame, the `hidden` cells taken from the map file
    instead: a real camera's empty frame is taken with the robots on their start cells (their
    LEDs off), and a dark body over most of a cell would read as an obstacle there."""
    grid = obstacle_grid(empty, camera, truth.shape)
    for cell in hidden:
        grid[cell] = truth[cell] != FREE
    return grid
