"""A mission at one step, drawn from above as an image: pure drawing, no I/O.

The picture reads like the map file: row k of the map is a band of image rows, row 1 at the
top, and column j runs left to right, `PX` pixels a cell. So x (along the rows, SPEC §2)
points down the image and y (along the columns) to the right, and θ = 0 faces down: the map
file's view, the Foxglove 3-D panel's mirror image. Row and column numbers are 1-based (⟨k, j⟩).

Palette (RGB): unknown mid grey, free white, obstacle black, frontier pale yellow; observers
blue, the actor orange, a stuck robot purple, a lost one red (the recorder's colours); the
goal green; planned paths and targets blue; the actor's trail orange. A robot whose pose is
stale (the camera lost it) is drawn faded, its label ending in "?".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from base.floor import CELL
from base.grid import OBSTACLE, UNKNOWN, Cell
from seeingeye import palette
from seeingeye.palette import Colour

PX = 24  # pixels per cell side


def _bgr(colour: Colour) -> tuple[int, int, int]:
    return colour[2], colour[1], colour[0]


UNKNOWN_COLOUR, FREE_COLOUR, OBSTACLE_COLOUR = palette.UNKNOWN, palette.FREE, palette.OBSTACLE
FRONTIER_COLOUR, GOAL_COLOUR, PATH_COLOUR = palette.FRONTIER, palette.GOAL, palette.PATH
OBSERVER_COLOUR, ACTOR_COLOUR = palette.OBSERVER, palette.ACTOR
STUCK_COLOUR, LOST_COLOUR = palette.STUCK, palette.LOST
INK = palette.INK
PAPER: Colour = (250, 250, 250)
STATE_COLOURS = palette.STATES

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_LEFT = 30  # room for the row numbers
_RIGHT = 14
_TITLE = 34
_NUMBERS = 16  # the column numbers' band
_LEGEND_ROW = 22
_RADIUS = 0.4  # a robot's disc, in cells (the e-puck is 0.7 of a cell across: a bit larger)


@dataclass(frozen=True)
class Robot:
    """One robot as drawn: where it is (metres, radians), its role, and whether the mission
    gave up on it ("stuck", "lost") or not ("")."""

    id: str
    role: str  # "observer" or "actor"
    x: float
    y: float
    theta: float
    stale: bool = False
    state: str = ""


@dataclass(frozen=True)
class Scene:
    """Everything one picture shows: the known map (int8, UNKNOWN/FREE/OBSTACLE), the plan's
    frontier, paths and targets (0-based cells; a target (−1, −1) is none), the goal, the
    robots, the actors' trails (cells visited so far) and the title's facts."""

    known: np.ndarray
    step: int
    last_step: int
    status: str
    eta: float
    robots: list[Robot] = field(default_factory=list)
    frontier: list[Cell] = field(default_factory=list)
    paths: list[list[Cell]] = field(default_factory=list)
    targets: list[Cell] = field(default_factory=list)
    goal: Cell | None = None
    trails: dict[str, list[Cell]] = field(default_factory=dict)
    actor_distance: int = -1  # the actor's Manhattan distance to the goal, cells (−1: none)
    caption: str = ""  # e.g. the recording's name, right of the title


@dataclass(frozen=True)
class Layout:
    """Where the map sits in the image: its top-left pixel and the image's size."""

    rows: int
    cols: int
    left: int
    top: int
    width: int
    height: int

    def cell(self, cell: Cell) -> tuple[float, float]:
        """The pixel (u across, v down) at a cell's centre."""
        return self.left + (cell[1] + 0.5) * PX, self.top + (cell[0] + 0.5) * PX

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The pixel (u across, v down) of a floor point (metres)."""
        return self.left + y / CELL * PX, self.top + x / CELL * PX


_LEGEND: list[tuple[str, str]] = [
    ("unknown", "square"),
    ("free", "square"),
    ("obstacle", "square"),
    ("frontier", "square"),
    ("goal", "goal"),
    ("path, target", "target"),
    ("observer", "disc"),
    ("actor", "disc"),
    ("stuck", "disc"),
    ("lost", "disc"),
]
_LEGEND_COLOURS: dict[str, Colour] = {
    "unknown": UNKNOWN_COLOUR,
    "free": FREE_COLOUR,
    "obstacle": OBSTACLE_COLOUR,
    "frontier": FRONTIER_COLOUR,
    "goal": GOAL_COLOUR,
    "path, target": PATH_COLOUR,
    "observer": OBSERVER_COLOUR,
    "actor": ACTOR_COLOUR,
    "stuck": STUCK_COLOUR,
    "lost": LOST_COLOUR,
}
_ORIENTATION = "rows k down, columns j across (x down, y across: the map file's view)"


def _legend_items(width: int) -> list[list[tuple[str, str]]]:
    """The legend's entries, wrapped into lines that fit `width`."""
    lines: list[list[tuple[str, str]]] = [[]]
    used = 0
    for label, shape in _LEGEND:
        need = 22 + cv2.getTextSize(label, _FONT, 0.42, 1)[0][0] + 14
        if lines[-1] and used + need > width:
            lines.append([])
            used = 0
        lines[-1].append((label, shape))
        used += need
    return lines


def layout(shape: tuple[int, int]) -> Layout:
    """The layout of a picture of a map of `shape` (rows, cols); even sizes, for video."""
    rows, cols = shape
    orientation = cv2.getTextSize(_ORIENTATION, _FONT, 0.4, 1)[0][0]
    width = max(_LEFT + cols * PX + _RIGHT, 420, orientation + 2 * _LEFT)
    legend = len(_legend_items(width - _LEFT - _RIGHT)) + 1
    height = _TITLE + _NUMBERS + rows * PX + 8 + legend * _LEGEND_ROW + 6
    return Layout(rows, cols, _LEFT, _TITLE + _NUMBERS, width + width % 2, height + height % 2)


def _text(
    image: np.ndarray,
    text: str,
    at: tuple[float, float],
    scale: float = 0.42,
    colour: Colour = INK,
    thickness: int = 1,
    halo: bool = False,
) -> None:
    """Text with its baseline's left end at `at`; `halo`: a white rim, readable on any cell."""
    spot = (round(at[0]), round(at[1]))
    if halo:
        cv2.putText(image, text, spot, _FONT, scale, _bgr(PAPER), thickness + 3, cv2.LINE_AA)
    cv2.putText(image, text, spot, _FONT, scale, _bgr(colour), thickness, cv2.LINE_AA)


def _fixed(point: tuple[float, float]) -> tuple[int, int]:
    """A pixel position in cv2's fixed point (shift = 4): sub-pixel drawing."""
    return round(point[0] * 16), round(point[1] * 16)


def _blend(colour: Colour, other: Colour, amount: float) -> Colour:
    r, g, b = (round(a + (o - a) * amount) for a, o in zip(colour, other, strict=True))
    return r, g, b


def robot_colour(robot: Robot) -> Colour:
    return palette.robot(robot.role, robot.state)


def _map(image: np.ndarray, where: Layout, known: np.ndarray, frontier: list[Cell]) -> None:
    palette = np.array(
        [_bgr(UNKNOWN_COLOUR), _bgr(FREE_COLOUR), _bgr(OBSTACLE_COLOUR)], dtype=np.uint8
    )
    cells = palette[np.clip(known.astype(np.int16) - UNKNOWN, 0, OBSTACLE - UNKNOWN)]
    for r, c in frontier:
        if 0 <= r < where.rows and 0 <= c < where.cols:
            cells[r, c] = _bgr(FRONTIER_COLOUR)
    block = np.repeat(np.repeat(cells, PX, axis=0), PX, axis=1)
    seams = np.zeros((PX, PX), dtype=bool)
    seams[0, :] = seams[:, 0] = True  # each cell's top and left pixel lines: the grid
    seams = np.tile(seams, (where.rows, where.cols))
    block[seams] = (block[seams] * 0.85).astype(np.uint8)
    image[where.top : where.top + where.rows * PX, where.left : where.left + where.cols * PX] = (
        block
    )
    frame = (where.left - 1, where.top - 1)
    corner = (where.left + where.cols * PX, where.top + where.rows * PX)
    cv2.rectangle(image, frame, corner, _bgr(INK), 1)


def _numbers(image: np.ndarray, where: Layout) -> None:
    """1-based column numbers above the map, row numbers left of it (every one that fits)."""
    every = 1 if PX >= 20 else 5
    for c in range(where.cols):
        if (c + 1) % every and c:
            continue
        label = str(c + 1)
        w = cv2.getTextSize(label, _FONT, 0.33, 1)[0][0]
        u, _ = where.cell((0, c))
        _text(image, label, (u - w / 2, where.top - 5), 0.33, (90, 90, 90))
    for r in range(where.rows):
        label = str(r + 1)
        w = cv2.getTextSize(label, _FONT, 0.33, 1)[0][0]
        _, v = where.cell((r, 0))
        _text(image, label, (where.left - 6 - w, v + 4), 0.33, (90, 90, 90))


def _goal(image: np.ndarray, at: tuple[float, float], size: float) -> None:
    u, v = at
    corners = np.array([(u, v - size), (u + size, v), (u, v + size), (u - size, v)])
    points = np.round(corners * 16).astype(np.int32)
    cv2.fillPoly(image, [points], _bgr(GOAL_COLOUR), cv2.LINE_AA, shift=4)
    cv2.polylines(image, [points], True, _bgr(INK), 1, cv2.LINE_AA, shift=4)


def _target(image: np.ndarray, at: tuple[float, float], size: float) -> None:
    u, v = at
    top, bottom = _fixed((u - size, v - size)), _fixed((u + size, v + size))
    cv2.rectangle(image, top, bottom, _bgr(PATH_COLOUR), 2, cv2.LINE_AA, shift=4)


def _plan(image: np.ndarray, where: Layout, scene: Scene) -> None:
    overlay = image.copy()
    for robot, cells in scene.trails.items():
        if len(cells) > 1:
            colour = next((robot_colour(r) for r in scene.robots if r.id == robot), ACTOR_COLOUR)
            points = np.array([_fixed(where.cell(c)) for c in cells], dtype=np.int32)
            cv2.polylines(overlay, [points], False, _bgr(colour), 2, cv2.LINE_AA, shift=4)
    for cells in scene.paths:
        if len(cells) > 1:
            points = np.array([_fixed(where.cell(c)) for c in cells], dtype=np.int32)
            cv2.polylines(overlay, [points], False, _bgr(PATH_COLOUR), 3, cv2.LINE_AA, shift=4)
    cv2.addWeighted(overlay, 0.6, image, 0.4, 0, dst=image)
    for target in scene.targets:
        if target[0] >= 0 and target[1] >= 0:
            _target(image, where.cell(target), 0.32 * PX)
    if scene.goal is not None:
        _goal(image, where.cell(scene.goal), 0.42 * PX)


Box = tuple[float, float, float, float]  # left, top, right, bottom (pixels)


def _overlap(a: Box, b: Box) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(w, 0.0) * max(h, 0.0)


def _robots(image: np.ndarray, where: Layout, scene: Scene) -> None:
    radius = _RADIUS * PX
    taken: list[Box] = []  # what a label should not cover: discs, headings, marks, labels
    for robot in scene.robots:
        u, v = where.point(robot.x, robot.y)
        fill = robot_colour(robot)
        if robot.stale:
            fill = _blend(fill, PAPER, 0.55)
        # the heading first, from inside the disc out past its rim (θ = 0 is down the image)
        du, dv = np.sin(robot.theta), np.cos(robot.theta)
        tip = (u + 1.7 * radius * du, v + 1.7 * radius * dv)
        cv2.line(image, _fixed((u, v)), _fixed(tip), _bgr(INK), 2, cv2.LINE_AA, shift=4)
        cv2.circle(image, _fixed((u, v)), round(radius * 16), _bgr(fill), -1, cv2.LINE_AA, 4)
        cv2.circle(image, _fixed((u, v)), round(radius * 16), _bgr(INK), 1, cv2.LINE_AA, 4)
        inner = _fixed((u + 0.45 * radius * du, v + 0.45 * radius * dv))
        rim = _fixed((u + radius * du, v + radius * dv))
        cv2.line(image, inner, rim, _bgr(INK), 2, cv2.LINE_AA, shift=4)
        taken += [(u - radius, v - radius, u + radius, v + radius)]
        for k in (1.15, 1.45, 1.75):  # the heading's part outside the disc
            at = (u + k * radius * du, v + k * radius * dv)
            taken.append((at[0] - 2, at[1] - 2, at[0] + 2, at[1] + 2))
    for cell in [*(t for t in scene.targets if t[0] >= 0), *([scene.goal] if scene.goal else [])]:
        u, v = where.cell(cell)
        taken.append((u - PX / 2, v - PX / 2, u + PX / 2, v + PX / 2))
    inside: Box = (where.left, where.top, where.left + where.cols * PX, where.top + where.rows * PX)
    for robot in scene.robots:  # labels last, where they cover the least
        u, v = where.point(robot.x, robot.y)
        label = robot.id + ("?" if robot.stale else "")
        (w, h), _ = cv2.getTextSize(label, _FONT, 0.42, 1)
        spots = [  # baseline left ends: above, right, below, left of the disc
            (u - w / 2, v - radius - 4),
            (u + radius + 3, v + h / 2),
            (u - w / 2, v + radius + h + 4),
            (u - radius - 3 - w, v + h / 2),
        ]

        def cost(spot: tuple[float, float], w: int = w, h: int = h) -> float:
            box = (spot[0] - 2, spot[1] - h - 2, spot[0] + w + 2, spot[1] + 3)
            outside = w * h - _overlap(box, inside)
            return sum(_overlap(box, other) for other in taken) + 4 * outside

        best = min(spots, key=cost)
        _text(image, label, best, 0.42, INK, 1, halo=True)
        taken.append((best[0], best[1] - h, best[0] + w, best[1]))


def _title(image: np.ndarray, where: Layout, scene: Scene) -> None:
    line = f"step {scene.step} of {scene.last_step}   {scene.status}   eta {scene.eta:.1f} %"
    if scene.actor_distance >= 0:
        line += f"   actor {scene.actor_distance} from goal"
    _text(image, line, (where.left, 23), 0.6, INK, 1)
    gone = [
        (f"{state}: {', '.join(r.id for r in scene.robots if r.state == state)}", colour)
        for state, colour in STATE_COLOURS.items()
        if any(r.state == state for r in scene.robots)
    ]
    u = where.left + cv2.getTextSize(line, _FONT, 0.6, 1)[0][0] + 16
    for text, colour in gone:
        _text(image, text, (u, 23), 0.5, colour, 1)
        u += cv2.getTextSize(text, _FONT, 0.5, 1)[0][0] + 12
    if scene.caption:
        w = cv2.getTextSize(scene.caption, _FONT, 0.38, 1)[0][0]
        if where.width - _RIGHT - w > u:
            _text(image, scene.caption, (where.width - _RIGHT - w, 22), 0.38, (110, 110, 110))


def _legend(image: np.ndarray, where: Layout) -> None:
    v = where.top + where.rows * PX + 8
    for line in _legend_items(where.width - _LEFT - _RIGHT):
        u = float(where.left)
        for label, shape in line:
            colour = _LEGEND_COLOURS[label]
            centre = (u + 7, v + 11)
            if shape == "square":
                cv2.rectangle(image, (round(u), v + 4), (round(u) + 14, v + 18), _bgr(colour), -1)
                cv2.rectangle(image, (round(u), v + 4), (round(u) + 14, v + 18), _bgr(INK), 1)
            elif shape == "goal":
                _goal(image, centre, 7)
            elif shape == "target":
                _target(image, centre, 6)
            else:
                cv2.circle(image, _fixed(centre), 7 * 16, _bgr(colour), -1, cv2.LINE_AA, 4)
                cv2.circle(image, _fixed(centre), 7 * 16, _bgr(INK), 1, cv2.LINE_AA, 4)
            _text(image, label, (u + 20, v + 16))
            u += 22 + cv2.getTextSize(label, _FONT, 0.42, 1)[0][0] + 14
        v += _LEGEND_ROW
    _text(image, _ORIENTATION, (where.left, v + 14), 0.4, (90, 90, 90))


def draw(scene: Scene) -> np.ndarray:
    """The scene as a BGR image (uint8, height × width × 3), the size `layout` gives."""
    where = layout(scene.known.shape)
    image = np.full((where.height, where.width, 3), _bgr(PAPER), dtype=np.uint8)
    _map(image, where, scene.known, scene.frontier)
    _numbers(image, where)
    _plan(image, where, scene)
    _robots(image, where, scene)
    _title(image, where, scene)
    _legend(image, where)
    return image
