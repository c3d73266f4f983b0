"""`rangeslam record`: record any sensor link into a capture file."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from ..errors import InputError
from ._drivers_common import SENSORS, run_driver_tool, sensor_arg

EPILOG = """examples:
  rangeslam record --link 'serial:///dev/ttyUSB0?baud=230400' --out ld06.cap --seconds 30
  rangeslam record --link 'serial:///dev/ttyUSB0?baud=115200&dtr=0' --sensor rplidar --out a1.cap
  rangeslam record --link usb://1209:0001 --out itof.cap --seconds 10
  rangeslam record --link can://can0 --out tf03.cap --seconds 5

URL schemes: serial://, usb://VID:PID, can://IFACE[?fd=1|?rxid=ID&txid=ID], replay://FILE,
candump://FILE, loop://. The capture format is documented in docs/formats/capture.md; decode it with
`rangeslam decode`.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("record", help="record a sensor link into a capture file",
                       description="Record what a transport delivers, with arrival time stamps.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--link", required=True, metavar="URL", help="transport URL")
    p.add_argument("--out", required=True, help="capture file to write")
    p.add_argument("--sensor", type=sensor_arg, choices=SENSORS, help="send this sensor's start command after opening")
    p.add_argument("--seconds", type=float, help="stop after this long (default: until the stream ends or Ctrl-C)")
    p.add_argument("--max-bytes", type=int, help="stop after this many bytes")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.seconds is not None and not args.seconds > 0:
        raise InputError(f"--seconds must be positive, got {args.seconds}")
    if args.max_bytes is not None and args.max_bytes <= 0:
        raise InputError(f"--max-bytes must be positive, got {args.max_bytes}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    cmd = ["--link", args.link, "--out", args.out]
    if args.sensor:
        cmd += ["--sensor", args.sensor]
    if args.seconds:
        cmd += ["--seconds", str(args.seconds)]
    if args.max_bytes:
        cmd += ["--max-bytes", str(args.max_bytes)]
    proc = run_driver_tool("rs_record", cmd)
    if re.search(r"\b0 records\b", proc.stderr):
        raise InputError(f"{args.link}: nothing arrived (an empty, damaged or foreign capture, or a silent "
                         "device); nothing recorded")
    print(proc.stderr.strip())
    return 0
