"""`rangeslam import-bag`: a ROS 1 / ROS 2 / MCAP bag to a CARMEN log that `rangeslam run` maps."""

from __future__ import annotations

import argparse
import gzip
import math
import os
import sys
from pathlib import Path

from ..errors import InputError

EPILOG = """examples:
  rangeslam import-bag run1.bag --scan-topic /scan --odom-topic /odom --out run1.carmen
  rangeslam import-bag rosbag2_2024_05_01/ --scan-topic /scan --odom-topic /tf --out run2.carmen
  rangeslam import-bag run3.mcap --scan-topic /scan --odom-topic /odom --gt-topic /ground_truth \\
      --out run3.carmen.gz
  rangeslam import-bag run1.bag --list

BAG is a ROS 1 .bag file, a ROS 2 bag directory (SQLite3 or MCAP storage) or a bare .mcap/.db3
file. The scan topic carries sensor_msgs/LaserScan; the odometry topic nav_msgs/Odometry, or TF
(tf2_msgs/TFMessage, the transform --odom-frame -> --base-frame). The laser mounting is read from
/tf_static (--base-frame -> the scan's frame) unless --laser-offset is given. Ranges that are not
finite or outside [range_min, range_max] are written as nan; intensities become remissions.
The ROBOTLASER1 poses are the --gt-topic poses when given, else the odometry (reference only).
Output ending in .gz is gzip-compressed. Then: rangeslam run --log OUT --map-out map.pgm
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("import-bag", help="convert a ROS 1/ROS 2/MCAP bag (LaserScan + odometry) to CARMEN",
                       description="Convert LaserScan and odometry messages of a ROS bag into a CARMEN log "
                                   "(ROBOTLASER1 + ODOM).",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", metavar="BAG", help="ROS 1 .bag, ROS 2 bag directory, or .mcap/.db3 file")
    p.add_argument("--scan-topic", metavar="TOPIC", help="sensor_msgs/LaserScan topic (e.g. /scan)")
    p.add_argument("--odom-topic", metavar="TOPIC", help="nav_msgs/Odometry topic, or a TF topic (e.g. /odom or /tf)")
    p.add_argument("--gt-topic", metavar="TOPIC", help="ground-truth poses (Odometry or TF) for the reference pose fields")
    p.add_argument("--out", metavar="LOG", help="CARMEN log to write (.gz: compressed)")
    p.add_argument("--odom-frame", metavar="FRAME", default="odom", help="TF parent frame of the odometry (default odom)")
    p.add_argument("--base-frame", metavar="FRAME", default="base_link", help="robot frame (default base_link)")
    p.add_argument("--gt-frame", metavar="FRAME", default="map", help="TF parent frame of the ground truth (default map)")
    p.add_argument("--laser-offset", metavar="X,Y,YAW",
                   help="laser pose in the robot frame (m, m, rad); default: from /tf_static, else 0,0,0")
    p.add_argument("--stamps", default="header", choices=["header", "bag"],
                   help="message header stamps (default; bag time where a header stamp is zero) or bag times")
    p.add_argument("--list", action="store_true", help="list the bag's topics and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary (warnings stay)")
    p.set_defaults(func=run)


def _offset(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        vals = tuple(float(v) for v in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"--laser-offset expects X,Y,YAW (three numbers), got {text!r}")
    return vals  # type: ignore[return-value]


def _updater(bar):  # type: ignore[no-untyped-def]
    if bar is None:
        return None

    def update(n: int, total: int) -> None:
        if bar.total != total:
            bar.total = total
        bar.update(n)
    return update


def run(args: argparse.Namespace) -> int:
    from .. import bags

    if args.list:
        for name, (msgtype, count) in sorted(bags.topics(args.bag).items()):
            print(f"{name:30s} {msgtype:32s} {count}")
        return 0
    if not args.scan_topic or not args.out:
        raise InputError("--scan-topic and --out are required (or --list)")
    opts = bags.ImportOptions(scan_topic=args.scan_topic, odom_topic=args.odom_topic, gt_topic=args.gt_topic,
                              odom_frame=args.odom_frame, base_frame=args.base_frame, gt_frame=args.gt_frame,
                              laser_offset=_offset(args.laser_offset), stamps=args.stamps)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    bar = None
    if not args.quiet:
        from tqdm import tqdm
        # disable=None: a bar on a terminal only, never frames in a captured or redirected stderr
        bar = tqdm(desc="import-bag", unit="msg", file=sys.stderr, leave=False, disable=None)
    try:
        with (gzip.open(tmp, "wt", encoding="utf-8", compresslevel=6) if out.name.endswith(".gz")
              else open(tmp, "w", encoding="utf-8")) as fh:
            summary = bags.import_bag(args.bag, fh, opts, progress=_updater(bar))
        os.replace(tmp, out)
    finally:
        if bar is not None:
            bar.close()
        if tmp.exists():
            tmp.unlink()
    for w in summary.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if not args.quiet:
        span = summary.last_stamp - summary.first_stamp
        off = summary.laser_offset
        print(f"scans          {summary.scans} (up to {summary.beams} beams, {span:.1f} s, "
              f"{summary.invalid_ranges} invalid ranges)")
        print(f"odometry       {summary.odom} poses" if summary.odom else "odometry       none")
        print(f"reference      {summary.reference}")
        print(f"laser offset   {off[0]:.3f} {off[1]:.3f} {off[2]:.4f} ({summary.offset_source})")
        print(f"log            {out}")
    return 0
