"""Writes small ROS bags with rosbags' own writers: the messages of a CARMEN log (LaserScan per
scan, Odometry per ODOM line, optionally the scans' reference poses as ground truth), or
hand-made ones."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np
from rangeslam.carmen import CarmenLog

KINDS = ("ros1", "ros2", "mcap")


@dataclass
class ScanMsg:
    stamp: float
    ranges: Sequence[float]
    angle_min: float
    angle_increment: float
    range_min: float = 0.0
    range_max: float = 30.0
    intensities: Sequence[float] = ()
    frame: str = "laser"
    bag_time: float | None = None  # default: the header stamp


@dataclass
class PoseMsg:
    stamp: float
    pose: tuple[float, float, float]
    tv: float = 0.0
    rv: float = 0.0


def bag_path(tmp: Path, kind: str, name: str = "bag") -> Path:
    return tmp / (f"{name}.bag" if kind == "ros1" else f"{name}_{kind}")


class BagWriter:
    """Typed message writing for one bag of KIND (ros1: .bag; ros2: SQLite3 directory; mcap: MCAP
    directory)."""

    def __init__(self, path: Path, kind: str) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.kind = kind
        self.ts = get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)
        if kind == "ros1":
            from rosbags.rosbag1 import Writer as W1
            self.w: Any = W1(path)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as W2
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self.w = W2(path, version=9, storage_plugin=plugin)
        self.conns: dict[str, Any] = {}
        self.seq = 0

    def __enter__(self) -> Self:
        self.w.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.w.close()

    def _t(self, name: str) -> Any:
        return self.ts.types[name]

    def _header(self, stamp: float, frame: str) -> Any:
        ns = round(stamp * 1e9)
        t = self._t("builtin_interfaces/msg/Time")(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        self.seq += 1
        if self.kind == "ros1":
            return self._t("std_msgs/msg/Header")(seq=self.seq, stamp=t, frame_id=frame)
        return self._t("std_msgs/msg/Header")(stamp=t, frame_id=frame)

    def _write(self, topic: str, msgtype: str, msg: Any, stamp: float) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(topic, msgtype, typestore=self.ts)
        data = (self.ts.serialize_ros1(msg, msgtype) if self.kind == "ros1"
                else self.ts.serialize_cdr(msg, msgtype))
        self.w.write(self.conns[topic], round(stamp * 1e9), data)

    def scan(self, topic: str, s: ScanMsg) -> None:
        n = len(s.ranges)
        msg = self._t("sensor_msgs/msg/LaserScan")(
            header=self._header(s.stamp, s.frame), angle_min=s.angle_min,
            angle_max=s.angle_min + (n - 1) * s.angle_increment, angle_increment=s.angle_increment,
            time_increment=0.0, scan_time=0.1, range_min=s.range_min, range_max=s.range_max,
            ranges=np.asarray(s.ranges, dtype=np.float32), intensities=np.asarray(s.intensities, dtype=np.float32))
        self._write(topic, "sensor_msgs/msg/LaserScan", msg, s.stamp if s.bag_time is None else s.bag_time)

    def _pose(self, pose: tuple[float, float, float]) -> Any:
        x, y, th = pose
        return self._t("geometry_msgs/msg/Pose")(
            position=self._t("geometry_msgs/msg/Point")(x=x, y=y, z=0.0),
            orientation=self._quat(th))

    def _quat(self, th: float) -> Any:
        return self._t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2))

    def odometry(self, topic: str, p: PoseMsg, frame: str = "odom", child: str = "base_link") -> None:
        v3 = self._t("geometry_msgs/msg/Vector3")
        msg = self._t("nav_msgs/msg/Odometry")(
            header=self._header(p.stamp, frame), child_frame_id=child,
            pose=self._t("geometry_msgs/msg/PoseWithCovariance")(pose=self._pose(p.pose),
                                                                  covariance=np.zeros(36)),
            twist=self._t("geometry_msgs/msg/TwistWithCovariance")(
                twist=self._t("geometry_msgs/msg/Twist")(linear=v3(x=p.tv, y=0.0, z=0.0),
                                                        angular=v3(x=0.0, y=0.0, z=p.rv)),
                covariance=np.zeros(36)))
        self._write(topic, "nav_msgs/msg/Odometry", msg, p.stamp)

    def tf(self, topic: str, stamp: float, transforms: Iterable[tuple[str, str, tuple[float, float, float]]]) -> None:
        trs = []
        for parent, child, (x, y, th) in transforms:
            trs.append(self._t("geometry_msgs/msg/TransformStamped")(
                header=self._header(stamp, parent), child_frame_id=child,
                transform=self._t("geometry_msgs/msg/Transform")(
                    translation=self._t("geometry_msgs/msg/Vector3")(x=x, y=y, z=0.0), rotation=self._quat(th))))
        self._write(topic, "tf2_msgs/msg/TFMessage", self._t("tf2_msgs/msg/TFMessage")(transforms=trs), stamp)


def write_log_as_bag(log: CarmenLog, path: Path, kind: str, *, gt: bool = True, tf_odom: bool = False) -> None:
    """The scans and ODOM lines of LOG as /scan and /odom (or /tf) messages, in LOG's order; the
    scans' reference poses as /ground_truth when GT."""
    events: list[tuple[int, str, Any]] = [(o.line, "odom", o) for o in log.odom]
    events += [(s.line, "scan", s) for s in log.scans]
    events.sort(key=lambda e: e[0])
    with BagWriter(path, kind) as w:
        for _, what, rec in events:
            if what == "odom":
                if tf_odom:
                    w.tf("/tf", rec.stamp, [("odom", "base_link", rec.pose)])
                else:
                    w.odometry("/odom", PoseMsg(rec.stamp, rec.pose))
                continue
            rem = rec.remissions if rec.remissions is not None else ()
            w.scan("/scan", ScanMsg(rec.stamp, rec.ranges, rec.angle_min, rec.angle_increment, 0.0,
                                    rec.max_range, rem))
            if gt:
                w.odometry("/ground_truth", PoseMsg(rec.stamp, rec.reference), frame="map")
