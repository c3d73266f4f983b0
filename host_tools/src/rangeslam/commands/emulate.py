"""`rangeslam emulate`: play a sensor — a scan log becomes that sensor's wire traffic."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ._drivers_common import SENSORS, run_driver_tool, sensor_arg

EPILOG = """examples:
  rangeslam emulate --sensor ld06 --log sim/log.carmen --out ld06.cap
  rangeslam emulate --sensor ld06 --log sim/log.carmen --link 'serial:///dev/pts/3?baud=230400' --pace
  rangeslam emulate --sensor tf03_can --log sim/log.carmen --out bus.log      (candump -l format)
  rangeslam emulate --sensor itof --log exp1.dat --out itof.cap --rate 15

--out FILE writes a capture, a candump log when FILE ends in .log (CAN sensors), or the bare byte
stream when it ends in .bin. --link writes to a transport instead (a pty, a CAN interface).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("emulate", help="turn a scan log into a sensor's byte stream",
                       description="Emulate a sensor from a scan log (CARMEN or Hokuyo).", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sensor", required=True, type=sensor_arg, choices=SENSORS, help="sensor to emulate")
    p.add_argument("--log", required=True, help="scan log (CARMEN FLASER/ROBOTLASER1, plain or .gz; Hokuyo)")
    dest = p.add_mutually_exclusive_group(required=True)
    dest.add_argument("--out", help="capture / candump .log / raw .bin file to write")
    dest.add_argument("--link", metavar="URL", help="transport to write to")
    p.add_argument("--rate", type=float, default=10.0, help="rotation or frame rate in Hz (default 10)")
    p.add_argument("--pace", action="store_true", help="sleep 1/rate between scans")
    p.add_argument("--limit", type=int, help="emulate at most this many scans")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not Path(args.log).is_file():
        raise InputError(f"log {args.log} does not exist")
    if not 0 < args.rate <= 100:
        raise InputError(f"--rate must be in (0, 100] Hz, got {args.rate}")
    cmd = ["--sensor", args.sensor, "--log", args.log, "--rate", str(args.rate)]
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        cmd += ["--out", args.out]
    else:
        cmd += ["--link", args.link]
    if args.pace:
        cmd.append("--pace")
    if args.limit is not None:
        cmd += ["--limit", str(args.limit)]
    proc = run_driver_tool("rs_emulate", cmd)
    print(proc.stderr.strip())
    return 0
