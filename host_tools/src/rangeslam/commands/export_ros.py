"""`rangeslam export-ros`: the map and trajectory of a run into a ROS 2 bag (OccupancyGrid, Path, tf)."""

from __future__ import annotations

import argparse
import math

from ..errors import InputError
from ..rosexport import STORAGES, export_bag
from ..trajectory import load_trajectory

EPILOG = """examples:
  rangeslam run --log sim/log.carmen --map-out out/map.pgm --traj-out out/traj.txt
  rangeslam export-ros --map out/map.yaml --traj out/traj.txt --out out/result_bag
  ros2 bag play out/result_bag          # then rviz2: Map on /map, Path on /trajectory, TF
  rangeslam export-ros --map out/map.yaml --out out/map_only --storage mcap

Topics: /map (nav_msgs/msg/OccupancyGrid, latched, at the last pose's stamp; cells 100 occupied,
0 free, -1 unknown by the YAML's thresholds), /trajectory (nav_msgs/msg/Path, every pose),
/tf (tf2_msgs/msg/TFMessage, one transform per pose). TRAJ is `stamp x y theta` per line, the
laser poses --traj-out writes: exported as FRAME -> laser, or, with --laser-offset (the laser's
pose on the robot), as FRAME -> base_link with /tf_static base_link -> laser. The bag is a new
ROS 2 directory (SQLite3 or MCAP storage), written with rosbags: no ROS installation needed.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export-ros", help="write the map and trajectory into a ROS 2 bag",
                       description="Export a map (nav_msgs/OccupancyGrid) and a trajectory (nav_msgs/Path, tf) "
                                   "into a ROS 2 bag.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", metavar="MAP.yaml", help="map_server YAML (as rangeslam run writes it)")
    p.add_argument("--traj", metavar="TRAJ.txt", help="trajectory, one `stamp x y theta` line per pose")
    p.add_argument("--out", required=True, metavar="BAG", help="ROS 2 bag directory to create")
    p.add_argument("--storage", choices=STORAGES, default="sqlite3", help="rosbag2 storage (default sqlite3)")
    p.add_argument("--frame", default="map", help="fixed frame of the map and the poses (default map)")
    p.add_argument("--laser-offset", metavar="X,Y,YAW",
                   help="the laser's pose in base_link (m, rad): export base_link poses and /tf_static")
    p.set_defaults(func=run)


def _offset(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InputError(f"--laser-offset expects X,Y,YAW (three numbers), got {text!r}")
    return values[0], values[1], values[2]


def run(args: argparse.Namespace) -> int:
    if args.map is None and args.traj is None:
        raise InputError("give --map, --traj or both")
    traj = load_trajectory(args.traj) if args.traj else None
    summary = export_bag(args.out, map_yaml=args.map, stamps=traj.stamps if traj else None,
                         poses=traj.poses if traj else None, frame=args.frame, laser_offset=_offset(args.laser_offset), storage=args.storage)
    what = []
    if summary.map_size != (0, 0):
        what.append(f"map {summary.map_size[0]}x{summary.map_size[1]} cells")
    if summary.poses:
        what.append(f"{summary.poses} poses of {summary.child_frame}")
    print(f"{summary.bag}: {', '.join(what)} on {', '.join(summary.topics)}")
    return 0
