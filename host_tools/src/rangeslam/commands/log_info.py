"""`rangeslam log-info`: what a log holds, in the figures a user needs to set thresholds."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..loginfo import log_info

EPILOG = """examples:
  rangeslam log-info ../shared/data/radish/intel-noisy.log.gz
  rangeslam log-info robot.log --json info.json
  rangeslam log-info exp1.dat --format hokuyo

It reads the log exactly as `rangeslam run` does (same reader), then prints: beams and field of
view; the maximum range the file declares (message field, PARAM robot_front_laser_max) or the
no-return code found in the data; the range and amplitude distributions of the real returns;
no-return counts; scan and odometry rates; stamp problems. Amplitudes are in the log's own units:
`filter.min_amplitude` is set in those units (the line "amplitude" shows what a threshold drops).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log-info", help="describe a log: beams, ranges, amplitudes, rates, stamp problems",
                       description="Describe a recorded log as the reader sees it.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="CARMEN log (plain or .gz) or Hokuyo rover log")
    p.add_argument("--format", default="auto", choices=["auto", "carmen", "hokuyo"], help="log format")
    p.add_argument("--declared-max-range", type=float, metavar="M",
                   help="take readings at or beyond M as no return (overrides the file; -1: none)")
    p.add_argument("--json", help="also write every figure to this JSON file")
    p.set_defaults(func=run)


def _dist(d: dict[str, Any], unit: str) -> str:
    if not d.get("n"):
        return "none"
    return (f"min {d['min']:.4g}  p01 {d['p01']:.4g}  p05 {d['p05']:.4g}  median {d['p50']:.4g}  "
            f"p95 {d['p95']:.4g}  p99 {d['p99']:.4g}  max {d['max']:.4g}{unit}  (n={d['n']})")


def _max_range_line(info: dict[str, Any]) -> str:
    src = info["max_range_sources"]
    lo, hi = info["declared_max_range_m"]
    parts = []
    if src["message"] or src["param"] or src["option"]:
        rng = f"{lo:g} m" if lo == hi else f"{lo:g}-{hi:g} m"
        how = ", ".join(f"{k} {v}" for k, v in src.items() if v and k in ("message", "param", "option"))
        parts.append(f"declared {rng} ({how} scans)")
    if src["inferred"]:
        parts.append(f"inferred {info['inferred_max_range_m']:g} m from a pile of identical readings "
                     f"({src['inferred']} scans) - check it")
    if src["none"]:
        parts.append(f"not declared for {src['none']} scans: every finite range is a hit")
    return "; ".join(parts)


def report(info: dict[str, Any]) -> str:
    """The human-readable summary."""
    beams = info["beams_min"] if info["beams_min"] == info["beams_max"] else \
        f"{info['beams_min']}-{info['beams_max']}"
    fov = f"{info['fov_deg_min']:.1f}" if abs(info["fov_deg_max"] - info["fov_deg_min"]) < 0.05 else \
        f"{info['fov_deg_min']:.1f}-{info['fov_deg_max']:.1f}"
    period = info["scan_period_s"]
    rate = f"{1.0 / period['p50']:.2f} Hz (median period {period['p50']:.4g} s)" if period.get("n") and \
        period["p50"] > 0 else "unknown"
    total = max(1, info["beams_total"])
    lines = [
        f"format         {info['format']}{' (gzip)' if info['compressed'] else ''}, {info['lines']} lines, "
        f"{info['scans']} scans, {info['odom_lines']} ODOM lines, {info['duration_s']:.1f} s",
        f"beams          {beams} per scan over {fov} deg",
        f"max range      {_max_range_line(info)}",
        f"no return      {info['no_return']} at or beyond the maximum range, {info['invalid']} zero/NaN/inf/negative "
        f"({100.0 * (info['no_return'] + info['invalid']) / total:.1f} % of {info['beams_total']} beams)",
        f"ranges         {_dist(info['range_m'], ' m')}",
    ]
    if info["scans_with_amplitude"]:
        lines.append(f"amplitude      {_dist(info['amplitude'], '')}  (log's units; "
                     f"filter.min_amplitude at p01 drops about 1 % of returns)")
    else:
        lines.append("amplitude      none in this log (filter.min_amplitude has no effect)")
    lines += [
        f"scan rate      {rate}",
        f"odometry       {info['odom_rate_hz']:.2f} lines/s, paired by {info['time_policy']}",
        f"stamps         {info['odom_stamps_bad']} bad ODOM, {info['scan_stamps_bad']} bad scan stamps "
        f"({info['scan_stamps_synthesised']} synthesised); {info['scans_without_odom']} scans without odometry",
    ]
    if info["skipped_lines"] or info["stream_truncated"]:
        lines.append(f"skipped        {info['skipped_lines']} malformed lines"
                     f"{'; compressed data ends early' if info['stream_truncated'] else ''}")
    for w in info.get("warnings", []):
        lines.append(f"note           {w}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if not Path(args.log).is_file():
        raise InputError(f"log {args.log} " + ("is a directory" if Path(args.log).is_dir() else "does not exist"))
    if args.declared_max_range is not None and not (args.declared_max_range > 0 or args.declared_max_range == -1):
        raise InputError(f"--declared-max-range must be positive (or -1: none), got {args.declared_max_range}")
    info = log_info(args.log, args.format, args.declared_max_range)
    print(report(info))
    if args.json:
        Path(args.json).write_text(json.dumps(info, indent=1) + "\n")
    return 0
