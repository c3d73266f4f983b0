"""Results into a ROS 2 bag (rosbags, no ROS installation): the map as nav_msgs/OccupancyGrid, the
trajectory as nav_msgs/Path and as tf, so rviz2, `ros2 bag play` and Nav2 tools can show them.

What is written (docs/ros.md):
- ``/map`` (nav_msgs/msg/OccupancyGrid), one message at the last pose's stamp, offered as
  transient-local (latched) like map_server's: cells 100 occupied, 0 free, -1 unknown by the
  map YAML's thresholds, row 0 the lowest y;
- ``/trajectory`` (nav_msgs/msg/Path), one message with every pose;
- ``/tf`` (tf2_msgs/msg/TFMessage), one transform per pose.

The poses are the laser's (what the core tracks): without a mounting they are exported as
``map -> laser``; with the laser's mounting on the robot they become ``map -> base_link`` (the
laser pose composed with the mounting's inverse), plus ``/tf_static`` ``base_link -> laser``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

STORAGES = ("sqlite3", "mcap")


@dataclass(frozen=True)
class ExportSummary:
    bag: Path
    poses: int
    map_size: tuple[int, int]  # width, height in cells
    topics: tuple[str, ...]
    child_frame: str  # what the poses are of: laser, or base_link with a mounting


def _latched() -> Any:
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    never = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
               durability=QosDurability.TRANSIENT_LOCAL, deadline=never, lifespan=never,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=never,
               avoid_ros_namespace_conventions=False)


class _Messages:
    """Typed ROS 2 message constructors from rosbags' Humble typestore."""

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ts = get_typestore(Stores.ROS2_HUMBLE)

    def t(self, name: str) -> Any:
        return self.ts.types[name]

    def header(self, stamp_ns: int, frame: str) -> Any:
        stamp = self.t("builtin_interfaces/msg/Time")(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        return self.t("std_msgs/msg/Header")(stamp=stamp, frame_id=frame)

    def quat(self, yaw: float) -> Any:
        return self.t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    def pose(self, x: float, y: float, yaw: float) -> Any:
        return self.t("geometry_msgs/msg/Pose")(position=self.t("geometry_msgs/msg/Point")(x=x, y=y, z=0.0),
                                                orientation=self.quat(yaw))

    def transform(self, stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
        return self.t("geometry_msgs/msg/TransformStamped")(
            header=self.header(stamp_ns, parent), child_frame_id=child,
            transform=self.t("geometry_msgs/msg/Transform")(
                translation=self.t("geometry_msgs/msg/Vector3")(x=x, y=y, z=0.0), rotation=self.quat(yaw)))


def export_bag(out: str | Path, *, map_yaml: str | Path | None, stamps: np.ndarray | None,
               poses: np.ndarray | None, frame: str = "map",
               laser_offset: tuple[float, float, float] | None = None, storage: str = "sqlite3") -> ExportSummary:
    """Writes the ROS 2 bag directory out (must not exist) from a map_server map and/or N stamps (s)
    with N x 3 laser poses (x, y, yaw in frame); laser_offset is the laser's pose in base_link.
    InputError on bad input or an existing out."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from .sim.worlds import load_map
    from .trajectory import to_base_link

    out = Path(out)
    if out.exists():
        raise InputError(f"{out} exists: rosbag2 writes a new directory")
    if storage not in STORAGES:
        raise InputError(f"unknown storage '{storage}' ({', '.join(STORAGES)})")
    if map_yaml is None and poses is None:
        raise InputError("nothing to export: give a map, a trajectory or both")
    if poses is not None:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        stamps = np.asarray(stamps, dtype=float)
        if len(poses) == 0 or len(stamps) != len(poses):
            raise InputError(f"a trajectory needs one stamp per pose ({len(stamps)} stamps, {len(poses)} poses)")
        if not (np.all(np.isfinite(stamps)) and np.all(stamps >= 0)):
            raise InputError("trajectory stamps must be finite and not negative (ROS time)")
        if laser_offset is not None:
            poses = to_base_link(poses, laser_offset)
    child_frame = "base_link" if laser_offset is not None else "laser"
    grid = load_map(map_yaml) if map_yaml is not None else None
    m = _Messages()
    stamps_ns = [round(float(s) * 1e9) for s in stamps] if poses is not None else []
    map_ns = stamps_ns[-1] if stamps_ns else 0
    out.parent.mkdir(parents=True, exist_ok=True)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    topics: list[str] = []
    with Writer(out, version=8, storage_plugin=plugin) as w:
        def connect(topic: str, msgtype: str, **kw: Any) -> Any:
            topics.append(topic)
            return w.add_connection(topic, msgtype, typestore=m.ts, **kw)

        if laser_offset is not None and poses is not None:
            conn = connect("/tf_static", "tf2_msgs/msg/TFMessage", offered_qos_profiles=[_latched()])
            tfm = m.t("tf2_msgs/msg/TFMessage")(transforms=[m.transform(stamps_ns[0] if stamps_ns else 0, child_frame,
                                                                         "laser", *laser_offset)])
            w.write(conn, stamps_ns[0] if stamps_ns else 0, m.ts.serialize_cdr(tfm, "tf2_msgs/msg/TFMessage"))
        if poses is not None:
            conn = connect("/tf", "tf2_msgs/msg/TFMessage")
            for ns, (x, y, yaw) in zip(stamps_ns, poses):
                tfm = m.t("tf2_msgs/msg/TFMessage")(transforms=[m.transform(ns, frame, child_frame, x, y, yaw)])
                w.write(conn, ns, m.ts.serialize_cdr(tfm, "tf2_msgs/msg/TFMessage"))
            path = m.t("nav_msgs/msg/Path")(
                header=m.header(stamps_ns[-1], frame),
                poses=[m.t("geometry_msgs/msg/PoseStamped")(header=m.header(ns, frame), pose=m.pose(x, y, yaw))
                       for ns, (x, y, yaw) in zip(stamps_ns, poses)])
            conn = connect("/trajectory", "nav_msgs/msg/Path")
            w.write(conn, stamps_ns[-1], m.ts.serialize_cdr(path, "nav_msgs/msg/Path"))
        if grid is not None:
            info = m.t("nav_msgs/msg/MapMetaData")(
                map_load_time=m.header(map_ns, frame).stamp, resolution=float(grid.resolution),
                width=grid.width, height=grid.height, origin=m.pose(*grid.origin))
            msg = m.t("nav_msgs/msg/OccupancyGrid")(header=m.header(map_ns, frame), info=info,
                                                    data=np.ascontiguousarray(grid.grid, dtype=np.int8).ravel())
            conn = connect("/map", "nav_msgs/msg/OccupancyGrid", offered_qos_profiles=[_latched()])
            w.write(conn, map_ns, m.ts.serialize_cdr(msg, "nav_msgs/msg/OccupancyGrid"))
    return ExportSummary(bag=out, poses=0 if poses is None else len(poses),
                         map_size=(grid.width, grid.height) if grid is not None else (0, 0), topics=tuple(topics),
                         child_frame=child_frame)
