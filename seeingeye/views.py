"""What the Foxglove app draws of a mission, as foxglove-sdk's typed messages (protobuf on the
wire, decoded by the app with no schema rules of ours). Pure: messages in, messages out.

The floor's frame is `floor`: x along the map's rows (k), y along its columns (j), z up,
metres, 10 cm cells (`epuck.centre`). Each robot has its frame `robot/<id>` (x ahead), which
`/tf` moves over the floor, so a 3-D panel can follow one robot.

- `grid`: the known map as a foxglove.Grid whose cells carry their own colour (red, green, blue,
  alpha: unknown grey, free white, obstacle black) and the occupancy (−1 unknown, 0 free,
  100 obstacle), so the panel's colour mode `rgba-fields` shows the three apart.
- `robots`: each robot a disc with an arrow for its heading and its id above, coloured by role
  (observer blue, actor orange), purple once stuck, red once lost, faint while its pose is
  stale; its true pose as a hollow ring beside it when the world publishes one.
- `plan`: the goal, each observer's target and planned path, the known map's frontier cells.
- `transforms`: floor → robot/<id> for every robot.
- `camera`, `marks`: a camera frame and what the detector found in it; `log`: a log line.
"""

from __future__ import annotations

import math

import numpy as np
from foxglove import messages as fm

from base.epuck import RADIUS
from base.floor import CELL, centre
from base.grid import FREE, OBSTACLE, Cell, frontier_mask
from base.messages import Frame, Log, Plan, Pose
from seeingeye import palette

FLOOR = "floor"
STUCK_COLOUR = palette.unit(palette.STUCK)
LOST_COLOUR = palette.unit(palette.LOST)
PATH_COLOUR = palette.unit(palette.PATH)
GOAL_COLOUR = palette.unit(palette.GOAL)
FRONTIER_COLOUR = palette.unit(palette.FRONTIER)
SEEN_COLOUR, STALE_COLOUR = palette.unit(palette.SEEN), palette.unit(palette.STALE)
LED_COLOUR = palette.unit(palette.LED)
INK = palette.unit(palette.INK)


def stamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def robot_frame(robot: str) -> str:
    return f"robot/{robot}"


def colour(rgb: tuple[float, float, float], a: float = 1.0) -> fm.Color:
    return fm.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def robot_colour(robot: str, role: str, lost: set[str], stuck: set[str]) -> tuple[float, ...]:
    state = "stuck" if robot in stuck else "lost" if robot in lost else ""
    return palette.unit(palette.robot(role, state))


def _turn(theta: float) -> fm.Quaternion:
    """A turn by θ about z (the SDK's messages are write-only: build each part afresh)."""
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def _pose(x: float, y: float, z: float, theta: float = 0.0) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_turn(theta))


def _point(cell: Cell, z: float) -> fm.Point3:
    x, y = centre(cell)
    return fm.Point3(x=x, y=y, z=z)


def _at(cell: Cell, z: float) -> fm.Pose:
    x, y = centre(cell)
    return _pose(x, y, z)


def grid(known: np.ndarray, ns: int) -> fm.Grid:
    """The known map: Foxglove's rows run along y (our columns j), its columns along x (k)."""
    cells = np.empty((*known.shape, 5), np.uint8)
    cells[...] = (*palette.UNKNOWN, 255, 255)  # opaque; occupancy −1 as an int8 byte
    cells[known == FREE] = (*palette.FREE, 255, 0)
    cells[known == OBSTACLE] = (*palette.OBSTACLE, 255, 100)
    data = np.ascontiguousarray(cells.transpose(1, 0, 2))  # row-major in y, then x
    u8, i8 = fm.PackedElementFieldNumericType.Uint8, fm.PackedElementFieldNumericType.Int8
    fields = [
        fm.PackedElementField(name=name, offset=i, type=u8)
        for i, name in enumerate(("red", "green", "blue", "alpha"))
    ]
    fields.append(fm.PackedElementField(name="occupancy", offset=4, type=i8))
    return fm.Grid(
        timestamp=stamp(ns),
        frame_id=FLOOR,
        pose=_pose(0.0, 0.0, 0.0),
        column_count=int(known.shape[0]),
        cell_size=fm.Vector2(x=CELL, y=CELL),
        row_stride=int(known.shape[0]) * 5,
        cell_stride=5,
        fields=fields,
        data=data.tobytes(),
    )


def _robot(pose: Pose, rgb: tuple[float, ...], ns: int) -> fm.SceneEntity:
    alpha = 0.35 if pose.stale else 0.95
    body = fm.CylinderPrimitive(
        pose=_pose(pose.x, pose.y, 0.025, pose.theta),
        size=fm.Vector3(x=2 * RADIUS, y=2 * RADIUS, z=0.05),
        color=colour(rgb, alpha),  # type: ignore[arg-type]
    )
    heading = fm.ArrowPrimitive(
        pose=_pose(pose.x, pose.y, 0.055, pose.theta),
        shaft_length=0.05,
        shaft_diameter=0.01,
        head_length=0.025,
        head_diameter=0.025,
        color=colour(INK, alpha),
    )
    label = fm.TextPrimitive(
        pose=_pose(pose.x, pose.y, 0.12),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=colour(rgb),  # type: ignore[arg-type]
        text=pose.robot + (" (stale)" if pose.stale else ""),
    )
    return fm.SceneEntity(
        timestamp=stamp(ns),
        frame_id=FLOOR,
        id=robot_frame(pose.robot),
        cylinders=[body],
        arrows=[heading],
        texts=[label],
    )


def _truth(pose: Pose, ns: int) -> fm.SceneEntity:
    """The world's true pose: a dark ring and a thin arrow, where the camera's disc should be."""
    ring = [
        fm.Point3(x=pose.x + RADIUS * math.cos(a), y=pose.y + RADIUS * math.sin(a), z=0.002)
        for a in np.linspace(0, 2 * math.pi, 25)
    ]
    ink = colour(INK, 0.8)  # dark: the free floor is white
    return fm.SceneEntity(
        timestamp=stamp(ns),
        frame_id=FLOOR,
        id=f"truth/{pose.robot}",
        lines=[
            fm.LinePrimitive(pose=_pose(0.0, 0.0, 0.0), thickness=0.004, points=ring, color=ink)
        ],
        arrows=[
            fm.ArrowPrimitive(
                pose=_pose(pose.x, pose.y, 0.003, pose.theta),
                shaft_length=0.04,
                shaft_diameter=0.004,
                head_length=0.015,
                head_diameter=0.012,
                color=ink,
            )
        ],
    )


def robots(
    poses: dict[str, Pose],
    truths: dict[str, Pose],
    roles: dict[str, str],
    lost: set[str],
    stuck: set[str],
    ns: int,
) -> fm.SceneUpdate:
    """Every robot at its newest measured pose, and its true pose where there is one."""
    entities = [
        _robot(pose, robot_colour(robot, roles.get(robot, ""), lost, stuck), ns)
        for robot, pose in sorted(poses.items())
    ]
    entities += [_truth(pose, ns) for _, pose in sorted(truths.items())]
    return fm.SceneUpdate(entities=entities)


def transforms(poses: dict[str, Pose], ns: int) -> fm.FrameTransforms:
    """floor → robot/<id> at each robot's newest measured pose."""
    out = []
    for robot, pose in sorted(poses.items()):
        out.append(
            fm.FrameTransform(
                timestamp=stamp(ns),
                parent_frame_id=FLOOR,
                child_frame_id=robot_frame(robot),
                translation=fm.Vector3(x=pose.x, y=pose.y, z=0.0),
                rotation=_turn(pose.theta),
            )
        )
    return fm.FrameTransforms(transforms=out)


def plan(step_plan: Plan, known: np.ndarray | None, ns: int) -> fm.SceneUpdate:
    """The goal (green), each target (a blue square), each planned path (a blue line) and
    the frontier cells of the `known` map (faint yellow tiles; none without a map)."""
    flat = fm.Vector3(x=CELL, y=CELL, z=0.002)
    tint = colour(FRONTIER_COLOUR, 0.5)
    frontier = [] if known is None else np.argwhere(frontier_mask(known)).tolist()
    cubes = [fm.CubePrimitive(pose=_at(c, 0.001), size=flat, color=tint) for c in frontier]
    if step_plan.goal is not None:
        cubes.append(
            fm.CubePrimitive(
                pose=_at(step_plan.goal, 0.01),
                size=fm.Vector3(x=0.08, y=0.08, z=0.02),
                color=colour(GOAL_COLOUR),
            )
        )
    square = fm.Vector3(x=0.05, y=0.05, z=0.02)
    cubes += [
        fm.CubePrimitive(pose=_at(t, 0.01), size=square, color=colour(PATH_COLOUR))
        for t in step_plan.targets
        if t[0] >= 0
    ]
    lines = [
        fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            pose=_pose(0.0, 0.0, 0.0),
            thickness=0.012,
            points=[_point(c, 0.02) for c in path],
            color=colour(PATH_COLOUR),
        )
        for path in step_plan.paths
        if len(path) > 1
    ]
    entity = fm.SceneEntity(
        timestamp=stamp(ns), frame_id=FLOOR, id="plan", cubes=cubes, lines=lines
    )
    return fm.SceneUpdate(entities=[entity])


def camera(frame: Frame, ns: int) -> fm.CompressedImage:
    return fm.CompressedImage(
        timestamp=stamp(ns), frame_id="camera", data=frame.data, format=frame.format
    )


def marks(frame: Frame, ns: int) -> fm.ImageAnnotations:
    """Over a camera frame: each LED spot found (yellow points), each robot's track (a ring,
    green when seen in this frame, red when its pose is stale) and its id (a frame whose lists
    disagree in length: as many tracks as all three give)."""
    at = stamp(ns)
    circles, texts = [], []
    for robot, (u, v), seen in zip(frame.robots, frame.centres, frame.seen, strict=False):
        rgb = SEEN_COLOUR if seen else STALE_COLOUR
        circles.append(
            fm.CircleAnnotation(
                timestamp=at,
                position=fm.Point2(x=u, y=v),
                diameter=28.0,
                thickness=2.0,
                fill_color=fm.Color(r=0.0, g=0.0, b=0.0, a=0.0),
                outline_color=colour(rgb),
            )
        )
        texts.append(
            fm.TextAnnotation(
                timestamp=at,
                position=fm.Point2(x=u + 16, y=v + 5),
                text=robot,
                font_size=12.0,
                text_color=colour(rgb),
                background_color=fm.Color(r=0.0, g=0.0, b=0.0, a=0.5),
            )
        )
    points = [
        fm.PointsAnnotation(
            timestamp=at,
            type=fm.PointsAnnotationType.Points,
            points=[fm.Point2(x=u, y=v) for u, v in frame.leds],
            outline_color=colour(LED_COLOUR),
            fill_color=colour(LED_COLOUR),
            thickness=4.0,
        )
    ]
    return fm.ImageAnnotations(circles=circles, points=points if frame.leds else [], texts=texts)


_LEVELS = {
    1: fm.LogLevel.Debug,
    2: fm.LogLevel.Info,
    3: fm.LogLevel.Warning,
    4: fm.LogLevel.Error,
    5: fm.LogLevel.Fatal,
}


def log(line: Log, ns: int) -> fm.Log:
    return fm.Log(
        timestamp=stamp(ns),
        level=_LEVELS.get(line.level, fm.LogLevel.Unknown),
        message=line.message,
        name=line.name,
    )
