"""`rangeslam decode`: turn a capture, a candump log or a raw serial dump into scans, optionally a
CARMEN log."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import InputError, NativeError
from ._drivers_common import SENSORS, run_driver_tool, sensor_arg

EPILOG = """examples:
  rangeslam decode --sensor ld06 ld06.cap --out ld06.carmen
  rangeslam decode --sensor ld06 dump.bin --out ld06.carmen     (raw bytes: cat /dev/ttyUSB0 > dump.bin)
  rangeslam decode dump.bin                                     (which serial sensor is it?)
  rangeslam decode --sensor rplidar 'raw://dump.bin?baud=115200'
  rangeslam run --log ld06.carmen --map-out out/ld06.pgm
  rangeslam decode --sensor tf03_can bus.log            (a `candump -l` log)
  rangeslam decode --sensor canscan 'candump://bus.log' --json

FILE is read by its first bytes: the capture magic (RSCAP) is a capture (`rangeslam record`),
`(` a candump log, anything else a plain byte dump of a serial port (raw://FILE: the stamps are
synthesised at ?baud=, default 230400; see docs/formats/capture.md). Without --sensor every serial
sensor's parser is tried and the one that decodes the file is used. A file in which nothing decodes
is an error that names the sensors whose parser does decode it, if any.
LOG is CARMEN ROBOTLASER1 (one line per scan, per-beam angles resampled to a regular fan, no
return written as 0), so `rangeslam run --log LOG` can map it. Without --out only the counters are
printed. --json prints them as JSON.
"""

#: parsers of byte streams (the CAN ones take frames): what a raw dump can hold
STREAM_SENSORS = ("ld06", "rplidar", "rplidar_express", "ydlidar_x4", "itof")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("decode", help="decode a capture or raw serial dump into scans (CARMEN ROBOTLASER1)",
                       description="Decode recorded sensor traffic with the real protocol parsers.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sensor", type=sensor_arg, choices=SENSORS,
                   help="protocol of the capture (default: the serial sensor whose parser decodes it)")
    p.add_argument("input", metavar="FILE", help="capture, candump log, raw byte dump, or a transport URL")
    p.add_argument("--out", metavar="LOG", help="CARMEN ROBOTLASER1 log to write")
    p.add_argument("--max-range", type=float, default=12.0, help="max range declared in the log (m)")
    p.add_argument("--json", action="store_true", help="print the parser counters as JSON")
    p.set_defaults(func=run)


def input_format(path: str) -> str:
    """How rs_decode reads path: its URL scheme, else capture / candump / raw by the first bytes."""
    if "://" in path:
        return path.split("://", 1)[0]
    with open(path, "rb") as f:
        head = f.read(8)
    if head.startswith(b"RSCAP"):
        return "replay"
    return "candump" if head[:1] == b"(" else "raw"


FORMAT_NAMES = {"replay": "capture", "candump": "candump log", "raw": "raw byte dump"}


def _decode(sensor: str, source: str, max_range: float, out: str | None = None) -> dict:
    cmd = ["--sensor", sensor, "--json", "--max-range", str(max_range), source]
    if out:
        cmd[0:0] = ["--out", out]
    return json.loads(run_driver_tool("rs_decode", cmd).stdout)


def _probe(source: str, max_range: float, skip: str | None = None) -> list[tuple[str, dict]]:
    """(sensor, counters) of every stream parser that assembles a scan from source, most scans first."""
    found = []
    for name in STREAM_SENSORS:
        if name == skip:
            continue
        try:
            stats = _decode(name, source, max_range)
        except (InputError, NativeError):  # e.g. a parser that does not take this file's units
            continue
        if stats["scans"] > 0 and stats["crc_errors"] * 10 <= stats["packets_ok"]:
            found.append((name, stats))
    return sorted(found, key=lambda item: (-item[1]["scans"], item[1]["bytes_skipped"]))


def run(args: argparse.Namespace) -> int:
    if "://" not in args.input and not Path(args.input).is_file():
        what = "is a directory, not a capture" if Path(args.input).is_dir() else "does not exist"
        raise InputError(f"capture {args.input} {what}")
    if not args.max_range > 0:
        raise InputError(f"--max-range must be a positive distance in metres, got {args.max_range}")
    fmt = input_format(args.input)
    kind = FORMAT_NAMES.get(fmt, f"{fmt}:// input")
    sensor = args.sensor
    if sensor is None:
        candidates = _probe(args.input, args.max_range)
        if not candidates:
            raise InputError(f"nothing decodes in {args.input} (read as a {kind}) with any serial sensor's "
                             f"parser ({', '.join(STREAM_SENSORS)}); for a CAN sensor give --sensor "
                             "tf03_can|canscan, for a recording of rangeslam give the capture (.cap)")
        sensor = candidates[0][0]
        if not args.json:  # the JSON names its sensor
            print(f"sensor: {sensor} (its parser decodes {candidates[0][1]['scans']} scans)")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    stats = _decode(sensor, args.input, args.max_range, args.out)
    if stats["scans"] == 0:
        if args.out:
            Path(args.out).unlink(missing_ok=True)  # an empty log would only hide the failure
        others = _probe(args.input, args.max_range, skip=sensor) if fmt in ("raw", "replay") else []
        decodes_as = ", ".join(f"{name} ({counters['scans']} scans)" for name, counters in others)
        hint = (f"it decodes as {decodes_as}: try --sensor {others[0][0]}" if others else
                "no serial sensor's parser decodes it either: check the sensor, and for a raw dump the "
                "line rate (raw://FILE?baud=N) and that it holds the sensor's bytes, not text")
        raise InputError(f"nothing decoded: the {sensor} parser found no scan in {args.input} (read as a {kind}; "
                         f"{stats['bytes_in']} bytes, {stats['bytes_skipped']} skipped, {stats['crc_errors']} "
                         f"CRC errors); {hint}")
    if args.json:
        print(json.dumps({**stats, "format": fmt}, indent=2))
    else:
        print(f"{stats['scans']} scans ({stats['beams']} beams) from {stats['units']} units of a {kind}; "
              f"{stats['crc_errors']} CRC errors, {stats['length_errors']} length errors, "
              f"{stats['bytes_skipped']} bytes skipped" + (f" -> {args.out}" if args.out else ""))
    return 0
