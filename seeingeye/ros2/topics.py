"""A mission in ROS 2's terms: our bus messages as standard ROS 2 messages, the ones rviz2, Nav2
and the Foxglove app show without plugins. Pure: the export (`bag`) and the live bridge
(`bridge`) feed it the same messages and get the same ROS 2 messages.

| ROS 2 topic | type | from |
|---|---|---|
| `/map` (latched) | nav_msgs/OccupancyGrid | `map`: −1 unknown, 0 free, 100 obstacle |
| `/tf` | tf2_msgs/TFMessage | each pose: `map` → `<id>/base_link` |
| `/tf_static` (latched) | tf2_msgs/TFMessage | camera missions: `map` → `camera` |
| `/<id>/pose`, `/<id>/true_pose` | geometry_msgs/PoseStamped | `robot/<id>/pose`, `…/truth` |
| `/<id>/plan`, `/<id>/target` | nav_msgs/Path, geometry_msgs/PoseStamped | `plan` |
| `/goal` (latched) | geometry_msgs/PoseStamped | `plan`'s goal, the actor's |
| `/<id>/cmd_vel` | geometry_msgs/Twist | `robot/<id>/drive`'s wheel speeds |
| `/markers` | visualization_msgs/MarkerArray | each step: robots by role and state, F, targets |
| `/camera/image/compressed` | sensor_msgs/CompressedImage | `camera/frame` |
| `/rosout` (latched) | rcl_interfaces/Log | `log/<process>` |

Cell ⟨k, j⟩ (0-based row r, column c) is the floor square x ∈ [r, r + 1) · CELL, y ∈ [c, c + 1)
· CELL, as `base.epuck.centre` puts it: the grid's origin is the map frame's, its width runs
along x (our rows) and its height along y (our columns). Header stamps are the sender's
(`stamp` where our message has one; else `when`, what the caller knows: the recording's
publish time, or now).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from base.camera import CAMERA_HEIGHT
from base.epuck import RADIUS, STEP_LENGTH, WHEEL_BASE
from base.floor import CELL, centre
from base.grid import OBSTACLE, frontier_mask
from base.mapstream import MapFollower
from base.messages import Drive, Frame, KnownMap, Log, Mission, Plan, Pose, Report
from seeingeye import palette
from seeingeye.ros2.types import header, make, pose, qos, time_of

MAP = "map"  # the fixed frame


@dataclass(frozen=True)
class Topic:
    """A ROS 2 topic we publish: its type and whether it is latched (transient local)."""

    name: str
    msgtype: str
    latched: bool = False
    depth: int = 10

    @property
    def qos(self) -> Any:
        return qos(self.latched, self.depth)


#: every topic's type, by the name's last part (robots' topics are `/<id>/<last>`)
_TYPES = {
    "/map": ("nav_msgs/msg/OccupancyGrid", True, 1),
    "/tf": ("tf2_msgs/msg/TFMessage", False, 100),
    "/tf_static": ("tf2_msgs/msg/TFMessage", True, 1),
    "/goal": ("geometry_msgs/msg/PoseStamped", True, 1),
    "/markers": ("visualization_msgs/msg/MarkerArray", False, 10),
    "/camera/image/compressed": ("sensor_msgs/msg/CompressedImage", False, 10),
    "/rosout": ("rcl_interfaces/msg/Log", True, 1000),
    "pose": ("geometry_msgs/msg/PoseStamped", False, 10),
    "true_pose": ("geometry_msgs/msg/PoseStamped", False, 10),
    "plan": ("nav_msgs/msg/Path", False, 10),
    "target": ("geometry_msgs/msg/PoseStamped", False, 10),
    "cmd_vel": ("geometry_msgs/msg/Twist", False, 10),
}


def topic(name: str) -> Topic:
    """The topic of a name we publish (`/map`, `/obs1/pose` …); KeyError for any other."""
    msgtype, latched, depth = _TYPES[name] if name in _TYPES else _TYPES[name.rsplit("/", 1)[1]]
    return Topic(name, msgtype, latched, depth)


@dataclass(frozen=True)
class Out:
    """One ROS 2 message: on `topic`, its header's time `stamp` (seconds)."""

    topic: Topic
    message: Any
    stamp: float


def _colour(rgb: palette.Colour, alpha: float = 1.0) -> Any:
    r, g, b = palette.unit(rgb)
    return make("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=alpha)


def _point(cell: tuple[int, int], z: float = 0.0) -> Any:
    x, y = centre(cell)
    return make("geometry_msgs/msg/Point", x=x, y=y, z=z)


def _vector(x: float, y: float, z: float) -> Any:
    return make("geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def grid(known: np.ndarray, stamp: float) -> Any:
    """The known map as an OccupancyGrid: width along x (rows), height along y (columns)."""
    rows, cols = known.shape
    data = np.where(known == OBSTACLE, 100, known).astype(np.int8).T.ravel()
    info = make(
        "nav_msgs/msg/MapMetaData",
        map_load_time=time_of(stamp),
        resolution=CELL,
        width=rows,
        height=cols,
        origin=pose(0.0, 0.0),
    )
    return make("nav_msgs/msg/OccupancyGrid", header=header(stamp), info=info, data=data)


def pose_stamped(x: float, y: float, theta: float, stamp: float) -> Any:
    return make("geometry_msgs/msg/PoseStamped", header=header(stamp), pose=pose(x, y, theta))


class Ros2View:
    """Takes our messages one by one, in the order they were received, and gives the ROS 2
    messages each makes. `roles` (robot → "observer" / "actor"), when known (the bridge
    knows the launch file); else a robot planned for is an observer, any other an actor."""

    def __init__(self, roles: dict[str, str] | None = None) -> None:
        self.roles = dict(roles or {})
        self.maps = MapFollower()
        self.known: np.ndarray | None = None
        self.map_step = -1
        self.poses: dict[str, Pose] = {}
        self.mission: Mission | None = None
        self.goal: tuple[int, int] | None = None
        self.ended = False
        self.late: dict[str, Report] = {}  # reports of steps after the newest map's
        self.camera = False  # /tf_static said

    def take(self, key: str, message: object, when: float) -> list[Out]:
        """The ROS 2 messages of one of ours, received on `key` (relative to the namespace)."""
        parts = key.split("/")
        robot = parts[1] if parts[0] == "robot" and len(parts) >= 3 else ""
        if isinstance(message, Pose) and robot == message.robot:
            return self._pose(message, truth=parts[2] == "truth")
        if isinstance(message, KnownMap):
            return self._map(message, when)
        if isinstance(message, Plan):
            return self._plan(message, when)
        if isinstance(message, Mission):
            return self._mission(message, when)
        if isinstance(message, Report) and robot == message.robot:
            if message.step > self.map_step:
                self.late[robot] = message
            return []
        if isinstance(message, Drive) and robot == message.robot:
            return [self._twist(message)]
        if isinstance(message, Frame):
            return self._frame(message)
        if isinstance(message, Log):
            return [self._log(message)]
        return []

    def _pose(self, p: Pose, truth: bool) -> list[Out]:
        stamped = Out(topic(f"/{p.robot}/{'true_pose' if truth else 'pose'}"),
                      pose_stamped(p.x, p.y, p.theta, p.stamp), p.stamp)  # fmt: skip
        if truth:
            return [stamped]
        self.poses[p.robot] = p
        transform = make(
            "geometry_msgs/msg/TransformStamped",
            header=header(p.stamp),
            child_frame_id=f"{p.robot}/base_link",
            transform=make(
                "geometry_msgs/msg/Transform",
                translation=_vector(p.x, p.y, 0.0),
                rotation=pose(0, 0, p.theta).orientation,
            ),
        )
        tf = make("tf2_msgs/msg/TFMessage", transforms=[transform])
        return [stamped, Out(topic("/tf"), tf, p.stamp)]

    def _map(self, m: KnownMap, when: float) -> list[Out]:
        known = self.maps.take(m)
        if known is None:
            return []
        self.known, self.map_step = known, m.step
        self.late = {r: rep for r, rep in self.late.items() if rep.step > m.step}
        return [Out(topic("/map"), grid(known, when), when)]

    def role(self, robot: str) -> str:
        return self.roles.get(robot, "actor")

    def _plan(self, plan: Plan, when: float) -> list[Out]:
        out = []
        for robot in plan.robots:
            if robot != "?":
                self.roles.setdefault(robot, "observer")
        for robot, target, path in zip(plan.robots, plan.targets, plan.paths, strict=False):
            if robot == "?":
                continue
            steps = [
                make("geometry_msgs/msg/PoseStamped", header=header(when), pose=pose(*centre(c)))
                for c in path
            ]
            nav = make("nav_msgs/msg/Path", header=header(when), poses=steps)
            out.append(Out(topic(f"/{robot}/plan"), nav, when))
            if tuple(target) != (-1, -1):
                out.append(
                    Out(topic(f"/{robot}/target"), pose_stamped(*centre(target), 0.0, when), when)
                )
        if plan.goal is not None and tuple(plan.goal) != self.goal:
            self.goal = (plan.goal[0], plan.goal[1])
            out.append(Out(topic("/goal"), pose_stamped(*centre(self.goal), 0.0, when), when))
        known = self.known if self.map_step == plan.step else None
        out.append(Out(topic("/markers"), self.markers(plan, known, when), when))
        return out

    def markers(self, plan: Plan | None, known: np.ndarray | None, when: float) -> Any:
        """Every robot by role and state (a disc, its id above it), the frontier of the
        step's own map (none when that map never came), the targets and the goal."""
        marker = "visualization_msgs/msg/Marker"
        items = [make(marker, header=header(when), action=3)]  # DELETEALL: last step's go
        lost = set(self.mission.lost) if self.mission else set()
        stuck = set(self.mission.stuck) if self.mission else set()
        for n, robot in enumerate(sorted(self.poses)):
            p = self.poses[robot]
            state = "stuck" if robot in stuck else "lost" if robot in lost else ""
            fill = palette.robot(self.role(robot), state)
            common = {"header": header(when), "id": n, "action": 0}
            items.append(
                make(marker, ns="robots", type=3, pose=pose(p.x, p.y, p.theta, 0.025),
                     scale=_vector(2 * RADIUS, 2 * RADIUS, 0.05), color=_colour(fill), **common)
            )  # fmt: skip
            label = robot + (f" ({state})" if state else "")
            items.append(
                make(marker, ns="labels", type=9, pose=pose(p.x, p.y, 0.0, 0.12), text=label,
                     scale=_vector(0.0, 0.0, 0.06), color=_colour(palette.INK), **common)
            )  # fmt: skip
        if known is not None:
            cells = np.argwhere(frontier_mask(known)).tolist()
            items.append(
                make(marker, header=header(when), ns="frontier", type=6, action=0,
                     pose=pose(0.0, 0.0), scale=_vector(CELL, CELL, 0.005),
                     color=_colour(palette.FRONTIER, 0.8), points=[_point(c) for c in cells])
            )  # fmt: skip
        if plan is not None:
            targets = [t for r, t in zip(plan.robots, plan.targets, strict=False)
                       if r != "?" and tuple(t) != (-1, -1)]  # fmt: skip
            items.append(
                make(marker, header=header(when), ns="targets", type=7, action=0,
                     pose=pose(0.0, 0.0), scale=_vector(0.04, 0.04, 0.04),
                     color=_colour(palette.PATH), points=[_point(t, 0.02) for t in targets])
            )  # fmt: skip
        if self.goal is not None:
            items.append(
                make(marker, header=header(when), ns="goal", type=1, action=0,
                     pose=pose(*centre(self.goal), 0.0, 0.005), scale=_vector(CELL, CELL, 0.01),
                     color=_colour(palette.GOAL, 0.9))
            )  # fmt: skip
        return make("visualization_msgs/msg/MarkerArray", markers=items)

    def _mission(self, mission: Mission, when: float) -> list[Out]:
        self.mission = mission
        if mission.status == "running" or self.ended:
            return []
        self.ended = True
        if self.known is None or not self.late:
            return []
        # the end: the newest map with what the final reports sensed, as the run's JSON has it
        known = self.known.copy()
        for report in self.late.values():
            for r, c, state in report.sensed:
                if 0 <= r < known.shape[0] and 0 <= c < known.shape[1] and -1 <= state <= 1:
                    known[r, c] = state
        self.known = known
        return [Out(topic("/map"), grid(known, when), when)]

    def _twist(self, d: Drive) -> Out:
        left, right = d.left * STEP_LENGTH, d.right * STEP_LENGTH  # m/s of floor
        twist = make(
            "geometry_msgs/msg/Twist",
            linear=_vector((left + right) / 2, 0.0, 0.0),
            angular=_vector(0.0, 0.0, (right - left) / WHEEL_BASE),
        )
        return Out(topic(f"/{d.robot}/cmd_vel"), twist, d.stamp)

    def _frame(self, f: Frame) -> list[Out]:
        image = make(
            "sensor_msgs/msg/CompressedImage",
            header=header(f.stamp, "camera"),
            format=f.format,
            data=np.frombuffer(f.data, np.uint8),
        )
        out = [Out(topic("/camera/image/compressed"), image, f.stamp)]
        if not self.camera and self.known is not None:
            self.camera = True  # above the floor's centre, looking down (z into the floor)
            rows, cols = self.known.shape
            fixed = make(
                "geometry_msgs/msg/TransformStamped",
                header=header(f.stamp),
                child_frame_id="camera",
                transform=make(
                    "geometry_msgs/msg/Transform",
                    translation=_vector(rows * CELL / 2, cols * CELL / 2, CAMERA_HEIGHT),
                    rotation=make("geometry_msgs/msg/Quaternion", x=1.0, w=0.0),
                ),
            )
            tf = make("tf2_msgs/msg/TFMessage", transforms=[fixed])
            out.append(Out(topic("/tf_static"), tf, f.stamp))
        return out

    def _log(self, line: Log) -> Out:
        level = min(5, max(1, line.level)) * 10  # foxglove.Log 1 … 5 → rcl 10 … 50
        log = make(
            "rcl_interfaces/msg/Log",
            stamp=time_of(line.stamp),
            level=level,
            name=line.name,
            msg=line.message,
        )
        return Out(topic("/rosout"), log, line.stamp)
