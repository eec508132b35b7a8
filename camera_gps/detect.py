"""The camera GPS pipeline of SPEC §7, made robust: frames in, robot poses out. Pure, no I/O.

1. `find_leds`: subtract the empty-floor frame, smooth with a 3 × 3 Gaussian, keep the bright
   blobs (connected pixels above a threshold) and take each one's intensity-weighted centroid:
   sub-pixel peaks, one per LED, where a raw maximum picks a wrong or ambiguous pixel.
2. `to_floor`: pixels to floor metres through the camera model, then the paper's perspective
   correction r′ = r (H − h) / H for points h above the floor.
3. `triplets`: group the points three by three by the e-puck's fixed LED distances (A–B and
   A–C 45° apart on the ring, B–C 90° apart); a point in no such triple (a reflection) is no
   robot, and each point serves at most one robot (best-fitting triples first).
4. `pose_of`: the centre from the real LED layout — on the line from A through M, the midpoint
   of BC, at the ring's radius from A (SPEC §7's note: the paper's AM = MD is off by ~14 mm) —
   and the heading from the centre to A.
5. `associate`: new poses to the previous ones by an optimal assignment (the Hungarian method,
   `assignment.assign`), with a gate: a detection too far from every track is nobody's.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from base.assignment import assign
from base.camera import LED_HEIGHT, LED_RING, Camera, led_spacing

Pose2 = tuple[float, float, float]  # x, y, θ


def find_leds(frame: np.ndarray, empty: np.ndarray, threshold: float = 60.0) -> np.ndarray:
    """Sub-pixel (u, v) of every bright blob in `frame` that is not in `empty`."""
    diff = cv2.subtract(frame, empty)  # saturating: what got darker is 0
    smooth = cv2.GaussianBlur(diff, (3, 3), 0)
    # an LED on a bright floor cannot rise more than 255 − floor: the threshold is capped at
    # half of that headroom, pixel by pixel
    level, bright = _levels(empty, threshold)
    # and an LED outshines the floor itself: a grey body over a black strip rises above the
    # empty frame too, but never above the bright floor
    lit = cv2.compare(cv2.GaussianBlur(frame, (3, 3), 0), bright, cv2.CMP_GT)
    mask = cv2.bitwise_and(cv2.compare(smooth, level, cv2.CMP_GT), lit)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    found = []
    for label in range(1, count):
        left, top, w, h, size = stats[label]
        if size > 200:  # an LED is a few pixels; bigger is a lamp or the sun
            continue
        box = labels[top : top + h, left : left + w] == label
        # only what rises above the threshold weighs: a blob half on the dark body, half on
        # the floor, is cut unevenly below it and would be pulled towards the floor
        cut = level[top : top + h, left : left + w]
        weight = (smooth[top : top + h, left : left + w].astype(np.float64) - cut) * box
        v, u = np.indices(weight.shape)
        total = weight.sum()
        found.append((left + (weight * u).sum() / total, top + (weight * v).sum() / total))
    return np.array(found, dtype=np.float64).reshape(-1, 2)


_LEVELS: dict[tuple[int, float], tuple[np.ndarray, np.ndarray, float]] = {}


def _levels(empty: np.ndarray, threshold: float) -> tuple[np.ndarray, float]:
    """For one empty frame (computed once: a process keeps one for its whole life): each
    pixel's rise threshold, min(threshold, half its headroom), and the brightness an LED must
    pass, half-way from the bright floor (its 95th percentile) to white."""
    key = (id(empty), threshold)
    held = _LEVELS.get(key)
    if held is None or held[0] is not empty:
        smooth = cv2.GaussianBlur(empty, (3, 3), 0)
        headroom = 255.0 - smooth.astype(np.float32)
        level = np.minimum(threshold, 0.5 * headroom).astype(np.uint8)
        floor = float(np.percentile(smooth, 95))
        _LEVELS.clear()
        _LEVELS[key] = held = (empty, level, floor + 0.5 * (255.0 - floor))
    return held[1], held[2]


def to_floor(points: np.ndarray, camera: Camera, h: float = LED_HEIGHT) -> np.ndarray:
    """Pixels → floor metres (x, y) of points h above the floor."""
    if len(points) == 0:
        return np.zeros((0, 2))
    x, y = camera.floor_point(points[:, 0], points[:, 1])
    x, y = camera.lifted(x, y, h)
    return np.column_stack([x, y])


def triplets(points: np.ndarray, tolerance: float = 0.006) -> list[tuple[int, int, int]]:
    """(A, B, C) index triples whose distances fit one e-puck's front LEDs."""
    side, base = led_spacing()
    if len(points) < 3:
        return []
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    near = np.abs(d - side) <= tolerance  # pairs a 45° step apart on some ring
    found = []
    for a in range(len(points)):
        mates = np.flatnonzero(near[a])
        for i, b in enumerate(mates):
            for c in mates[i + 1 :]:
                error = max(abs(d[a, b] - side), abs(d[a, c] - side), abs(d[b, c] - base))
                if error <= tolerance:
                    found.append((error, a, int(b), int(c)))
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
    """The robot's centre and heading from its front LEDs A (ahead), B and C."""
    m = (b + c) / 2
    ahead = a - m
    ahead = ahead / np.linalg.norm(ahead)
    centre = a - ring * ahead
    return float(centre[0]), float(centre[1]), math.atan2(ahead[1], ahead[0])


def poses(frame: np.ndarray, empty: np.ndarray, camera: Camera) -> list[Pose2]:
    """Every robot seen in `frame`."""
    points = to_floor(find_leds(frame, empty), camera)
    return [pose_of(points[a], points[b], points[c]) for a, b, c in triplets(points)]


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
    from base.epuck import CELL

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
