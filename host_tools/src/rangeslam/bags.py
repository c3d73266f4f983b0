"""ROS bags (ROS 1 .bag, ROS 2 directories with SQLite3 or MCAP storage, bare .mcap / .db3 files)
to CARMEN logs, through the pure-Python `rosbags` reader.

Scans are ``sensor_msgs/msg/LaserScan``: beam i at ``angle_min + i * angle_increment``; a range that
is not finite or lies outside ``[range_min, range_max]`` (the ROS meaning of "no return") is written
as ``nan``, which both log readers count as invalid; ``intensities`` become remissions (so
the scan's real-valued ``amplitude``) when there is one per beam. Odometry is ``nav_msgs/msg/Odometry`` or
``tf2_msgs/msg/TFMessage`` (the transform ODOM_FRAME -> BASE_FRAME); each message is one ODOM line
and the log readers interpolate it at the scan stamps. The laser mounting comes from a static
transform BASE_FRAME -> the scan's frame (``/tf_static``), or is given, else is zero.

ROBOTLASER1 pose fields are reference poses, never SLAM inputs: ground truth when a ground-truth
topic is given, else the odometry at the scan (so `rangeslam eval-traj` then scores against
odometry, which the file's header says). Angles are written with the shortest decimal that
reproduces their float32 value, ranges to 0.1 mm, stamps to the microsecond.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .carmen import Pose, format_odom
from .evaluation.transform import wrap_angle
from .errors import InputError

LASERSCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TFMESSAGE = "tf2_msgs/msg/TFMessage"
POSE_TYPES = (ODOMETRY, TFMESSAGE)


@dataclass
class ImportOptions:
    scan_topic: str
    odom_topic: str | None = None
    gt_topic: str | None = None
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    gt_frame: str = "map"
    tf_static_topic: str = "/tf_static"
    laser_offset: Pose | None = None  # overrides /tf_static
    stamps: str = "header"  # "header" (message header, bag time when zero) or "bag"
    host: str = "rosbag"


@dataclass
class ImportSummary:
    scans: int = 0
    odom: int = 0
    gt: int = 0
    beams: int = 0
    invalid_ranges: int = 0
    dropped_intensities: int = 0
    laser_offset: Pose = (0.0, 0.0, 0.0)
    offset_source: str = "zero"
    reference: str = "zero"
    scan_frame: str = ""
    first_stamp: float = math.nan
    last_stamp: float = math.nan
    warnings: list[str] = field(default_factory=list)


@dataclass
class _Scan:
    stamp: float
    frame: str
    angle_min: float
    angle_increment: float
    range_max: float
    ranges: np.ndarray  # float32, NaN where invalid: kept compact, formatted on writing
    remissions: np.ndarray | None


def _f32(v: float) -> str:
    """Shortest decimal that reads back as the same float32."""
    return np.format_float_positional(np.float32(v), unique=True, trim="-")


def _frame(name: str) -> str:
    return name.lstrip("/")


def _stamp_s(header_stamp: Any, bag_ns: int, mode: str) -> float:
    if mode == "header":
        ns = int(header_stamp.sec) * 1_000_000_000 + int(header_stamp.nanosec)
        if ns > 0:
            return ns * 1e-9
    return bag_ns * 1e-9


def yaw_of(q: Any) -> float:
    """Yaw (rad) of a geometry_msgs quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def compose(a: Pose, b: Pose) -> Pose:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2]))


class _PoseTrack:
    """Time-ordered poses with the log readers' interpolation (linear x, y; shortest-way yaw)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.p: list[tuple[Pose, float, float]] = []  # pose, tv, rv

    def add(self, t: float, pose: Pose, tv: float, rv: float) -> None:
        self.t.append(t)
        self.p.append((pose, tv, rv))

    def sort(self) -> None:
        order = sorted(range(len(self.t)), key=lambda i: self.t[i])
        self.t = [self.t[i] for i in order]
        self.p = [self.p[i] for i in order]

    def at(self, t: float) -> Pose | None:
        if not self.t:
            return None
        k = bisect.bisect_left(self.t, t)
        if k < len(self.t) and self.t[k] == t:
            return self.p[k][0]
        if k == 0 or k == len(self.t):
            return self.p[0 if k == 0 else -1][0]  # held at the ends
        (a, b), (t0, t1) = (self.p[k - 1][0], self.p[k][0]), (self.t[k - 1], self.t[k])
        f = (t - t0) / (t1 - t0)
        return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), wrap_angle(a[2] + f * wrap_angle(b[2] - a[2])))


def _robotlaser1(s: _Scan, laser: Pose, robot: Pose, host: str) -> str:
    """One ROBOTLASER1 line in the layout of rangeslam.carmen (fov = increment * (n - 1))."""
    n = len(s.ranges)
    fov = _f32(np.float32(s.angle_increment) * np.float32(n - 1))
    pose = [f"{v:.6f}" for v in (*laser, *robot)]
    ranges = [f"{v:.4f}" for v in s.ranges.tolist()]  # NaN prints as nan
    rem = [] if s.remissions is None else [f"{v:.7g}" for v in s.remissions.tolist()]
    parts = ["ROBOTLASER1", "0", _f32(s.angle_min), fov, _f32(s.angle_increment), _f32(s.range_max), "0.01",
             "0", str(n), *ranges, str(len(rem)), *rem, *pose, "0", "0", "0", "0", "0",
             f"{s.stamp:.6f}", host, f"{s.stamp:.6f}"]
    return " ".join(parts) + "\n"


def _open_reader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise InputError("the `rosbags` package is not installed: pip install rosbags") from exc
    if not path.exists():
        raise InputError(f"bag {path} does not exist")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        raise InputError(f"{path} is a directory without metadata.yaml: not a ROS 2 bag")
    if path.is_file() and path.suffix not in (".bag", ".mcap", ".db3"):
        raise InputError(f"{path}: not a ROS bag (expected a .bag file, a .mcap or .db3 file, "
                         "or a ROS 2 bag directory)")
    try:
        return AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
    except Exception as exc:  # rosbags raises its own error types per format
        raise InputError(f"{path}: cannot open as a ROS bag: {exc}") from exc


def topics(path: str | Path) -> dict[str, tuple[str, int]]:
    """topic -> (message type, message count) of a bag."""
    reader = _open_reader(Path(path))
    try:
        with reader:
            return {name: (info.msgtype or "?", info.msgcount) for name, info in reader.topics.items()}
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: cannot read: {exc}") from exc


def _connections(reader: Any, topic: str, wanted: Iterable[str], role: str) -> list[Any]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(f"{c.topic} ({c.msgtype})" for c in reader.connections) or "none"
        raise InputError(f"{role} topic {topic} is not in the bag; topics: {have}")
    wanted = tuple(wanted)
    bad = [c.msgtype for c in conns if c.msgtype not in wanted]
    if bad:
        raise InputError(f"{role} topic {topic} carries {bad[0]}, expected {' or '.join(wanted)}")
    return conns


def _tf_pose(msg: Any, parent: str, child: str) -> list[tuple[Any, Pose]]:
    out = []
    for tr in msg.transforms:
        if _frame(tr.header.frame_id) == parent and _frame(tr.child_frame_id) == child:
            t, q = tr.transform.translation, tr.transform.rotation
            out.append((tr.header.stamp, (float(t.x), float(t.y), yaw_of(q))))
    return out


def import_bag(bag: str | Path, out: TextIO, opts: ImportOptions,
               progress: Callable[[int, int], None] | None = None) -> ImportSummary:
    """Reads BAG and writes a CARMEN log (ROBOTLASER1 + ODOM, in stamp order) to OUT. InputError
    on a missing topic, a wrong message type or a bag with no usable scan. progress(n, total) is
    called with the number of messages read since the last call and the number to read."""
    if opts.stamps not in ("header", "bag"):
        raise InputError(f"unknown stamp source {opts.stamps!r} (header or bag)")
    path = Path(bag)
    reader = _open_reader(path)
    summary = ImportSummary()
    scans: list[_Scan] = []
    odom, gt = _PoseTrack(), _PoseTrack()
    static: dict[tuple[str, str], Pose] = {}
    base, odom_frame = _frame(opts.base_frame), _frame(opts.odom_frame)
    try:
        with reader:
            roles: dict[int, str] = {}
            for c in _connections(reader, opts.scan_topic, (LASERSCAN,), "scan"):
                roles[id(c)] = "scan"
            if opts.odom_topic:
                for c in _connections(reader, opts.odom_topic, POSE_TYPES, "odometry"):
                    roles[id(c)] = "odom"
            if opts.gt_topic:
                if opts.gt_topic == opts.odom_topic:
                    raise InputError("the ground-truth topic cannot be the odometry topic")
                for c in _connections(reader, opts.gt_topic, POSE_TYPES, "ground-truth"):
                    roles[id(c)] = "gt"
            tf_static = [c for c in reader.connections
                         if c.topic == opts.tf_static_topic and c.msgtype == TFMESSAGE and id(c) not in roles]
            for c in tf_static:
                roles[id(c)] = "static"
            conns = [c for c in reader.connections if id(c) in roles]
            total = sum(int(getattr(c, "msgcount", 0) or 0) for c in conns)
            pending = 0
            for conn, bag_ns, raw in reader.messages(connections=conns):
                role = roles[id(conn)]
                msg = reader.deserialize(raw, conn.msgtype)
                if role == "scan":
                    scans.append(_scan(msg, bag_ns, opts.stamps, summary))
                elif role == "static":
                    for tr in msg.transforms:
                        t, q = tr.transform.translation, tr.transform.rotation
                        static[(_frame(tr.header.frame_id), _frame(tr.child_frame_id))] = (
                            float(t.x), float(t.y), yaw_of(q))
                else:
                    track = odom if role == "odom" else gt
                    parent = odom_frame if role == "odom" else _frame(opts.gt_frame)
                    _add_pose(track, msg, conn.msgtype, bag_ns, opts.stamps, parent, base)
                pending += 1
                if progress is not None and pending >= 500:
                    progress(pending, total)
                    pending = 0
            if progress is not None and pending:
                progress(pending, total)
    except InputError:
        raise
    except Exception as exc:  # malformed or truncated bag data
        raise InputError(f"{path}: cannot read: {exc}") from exc

    if not scans:
        raise InputError(f"{path}: no LaserScan message on {opts.scan_topic}")
    if opts.odom_topic and not odom.t:
        raise InputError(f"{path}: no odometry on {opts.odom_topic} (a TF topic needs the transform "
                         f"{odom_frame} -> {base})")
    if opts.gt_topic and not gt.t:
        raise InputError(f"{path}: no ground truth on {opts.gt_topic}")
    odom.sort()
    gt.sort()
    scans.sort(key=lambda s: s.stamp)  # stable: equal stamps keep bag order
    summary.scan_frame = scans[0].frame
    if opts.laser_offset is not None:
        summary.laser_offset, summary.offset_source = opts.laser_offset, "given"
    elif (base, scans[0].frame) in static:
        summary.laser_offset = static[(base, scans[0].frame)]
        summary.offset_source = f"{opts.tf_static_topic} {base} -> {scans[0].frame}"
    elif scans[0].frame and scans[0].frame != base:
        summary.warnings.append(f"no static transform {base} -> {scans[0].frame}: laser offset taken as zero "
                                "(give --laser-offset X,Y,YAW)")
    if summary.dropped_intensities:
        summary.warnings.append(f"{summary.dropped_intensities} scans have intensities but not one per beam: "
                                "written without remissions")
    frames = {s.frame for s in scans}
    if len(frames) > 1:
        summary.warnings.append(f"scans come in {len(frames)} frames ({', '.join(sorted(frames))}); "
                                f"one mounting ({scans[0].frame}) is used for all")
    summary.reference = "ground truth" if opts.gt_topic else ("odometry" if odom.t else "zero")
    summary.scans, summary.odom, summary.gt = len(scans), len(odom.t), len(gt.t)
    summary.first_stamp, summary.last_stamp = scans[0].stamp, scans[-1].stamp
    _write(out, path, scans, odom, gt if opts.gt_topic else odom, summary, opts.host)
    return summary


def _scan(msg: Any, bag_ns: int, mode: str, summary: ImportSummary) -> _Scan:
    r = np.asarray(msg.ranges, dtype=np.float32)
    if r.size == 0:
        raise InputError("a LaserScan message has no range")
    if not (math.isfinite(msg.angle_increment) and msg.angle_increment != 0.0):
        raise InputError(f"a LaserScan message has angle_increment {msg.angle_increment}")
    lo, hi = float(msg.range_min), float(msg.range_max)
    bad = ~np.isfinite(r) | (r < np.float32(lo)) | (r > np.float32(hi))
    summary.invalid_ranges += int(bad.sum())
    summary.beams = max(summary.beams, int(r.size))
    ranges = np.where(bad, np.float32(np.nan), r)
    inten = np.asarray(msg.intensities, dtype=np.float32)
    remissions: np.ndarray | None = None
    if inten.size == r.size:
        remissions = np.where(np.isfinite(inten), inten, np.float32(0.0))
    elif inten.size:
        summary.dropped_intensities += 1
    return _Scan(stamp=_stamp_s(msg.header.stamp, bag_ns, mode), frame=_frame(msg.header.frame_id),
                 angle_min=float(msg.angle_min), angle_increment=float(msg.angle_increment), range_max=hi,
                 ranges=ranges, remissions=remissions)


def _add_pose(track: _PoseTrack, msg: Any, msgtype: str, bag_ns: int, mode: str, parent: str, child: str) -> None:
    if msgtype == ODOMETRY:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        tw = msg.twist.twist
        track.add(_stamp_s(msg.header.stamp, bag_ns, mode), (float(p.x), float(p.y), yaw_of(q)),
                  float(tw.linear.x), float(tw.angular.z))
        return
    for stamp, pose in _tf_pose(msg, parent, child):
        track.add(_stamp_s(stamp, bag_ns, mode), pose, 0.0, 0.0)


def _records(scans: list[_Scan], odom: _PoseTrack) -> Iterator[tuple[float, int, int]]:
    """(stamp, kind, index) in stamp order; at equal stamps ODOM comes first (0 before 1)."""
    recs = [(t, 0, i) for i, t in enumerate(odom.t)] + [(s.stamp, 1, i) for i, s in enumerate(scans)]
    recs.sort()
    return iter(recs)


def _write(out: TextIO, path: Path, scans: list[_Scan], odom: _PoseTrack, ref: _PoseTrack,
           summary: ImportSummary, host: str) -> None:
    out.write(f"# rangeslam import-bag: {path.name}, scans from frame {summary.scan_frame or '?'}\n")
    out.write(f"# ROBOTLASER1 poses: {summary.reference} (reference only); laser offset "
              f"{summary.laser_offset[0]:.6f} {summary.laser_offset[1]:.6f} {summary.laser_offset[2]:.6f} "
              f"({summary.offset_source})\n")
    for _, kind, i in _records(scans, odom):
        if kind == 0:
            pose, tv, rv = odom.p[i]
            out.write(format_odom(odom.t[i], pose, tv, rv, host=host))
            continue
        s = scans[i]
        robot = ref.at(s.stamp) or (0.0, 0.0, 0.0)
        out.write(_robotlaser1(s, compose(robot, summary.laser_offset), robot, host))
