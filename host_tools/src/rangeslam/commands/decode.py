"""`rangeslam decode`: turn a capture (or candump log) into scans, optionally a CARMEN log."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import InputError
from ._drivers_common import SENSORS, run_driver_tool, sensor_arg

EPILOG = """examples:
  rangeslam decode --sensor ld06 ld06.cap --out ld06.carmen
  rangeslam run --log ld06.carmen --map-out out/ld06.pgm
  rangeslam decode --sensor tf03_can bus.log            (a `candump -l` log)
  rangeslam decode --sensor canscan 'candump://bus.log' --json

LOG is CARMEN ROBOTLASER1 (one line per scan, per-beam angles resampled to a regular fan, no
return written as 0), so `rangeslam run --log LOG` can map it. Without --out only the counters are
printed. --json prints them as JSON.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("decode", help="decode a capture into scans (CARMEN ROBOTLASER1)",
                       description="Decode recorded sensor traffic with the real protocol parsers.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sensor", required=True, type=sensor_arg, choices=SENSORS, help="protocol of the capture")
    p.add_argument("input", metavar="FILE", help="capture, candump log, or a transport URL")
    p.add_argument("--out", metavar="LOG", help="CARMEN ROBOTLASER1 log to write")
    p.add_argument("--max-range", type=float, default=12.0, help="max range declared in the log (m)")
    p.add_argument("--json", action="store_true", help="print the parser counters as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if "://" not in args.input and not Path(args.input).is_file():
        what = "is a directory, not a capture" if Path(args.input).is_dir() else "does not exist"
        raise InputError(f"capture {args.input} {what}")
    if not args.max_range > 0:
        raise InputError(f"--max-range must be a positive distance in metres, got {args.max_range}")
    cmd = ["--sensor", args.sensor, "--json", "--max-range", str(args.max_range), args.input]
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        cmd[0:0] = ["--out", args.out]
    proc = run_driver_tool("rs_decode", cmd)
    stats = json.loads(proc.stdout)
    if stats["scans"] == 0:
        raise InputError(f"{args.input}: no {args.sensor} scan in it ({stats['units']} units, "
                         f"{stats['bytes_skipped']} bytes skipped): another sensor's traffic, or not a capture?")
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        print(f"{stats['scans']} scans ({stats['beams']} beams) from {stats['units']} units; "
              f"{stats['crc_errors']} CRC errors, {stats['length_errors']} length errors, "
              f"{stats['bytes_skipped']} bytes skipped" + (f" -> {args.out}" if args.out else ""))
    return 0
