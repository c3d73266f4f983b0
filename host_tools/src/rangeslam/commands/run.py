"""`rangeslam run`: map a log with the core."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from ..errors import InputError
from ..profiles.keys import ALGORITHMS
from ..profiles.text import load_parameters, normalise
from ..slam_runner import RunResult, run_slam
from ..tum import convert_trajectory

EPILOG = """examples:
  rangeslam run --log intel.log.gz --map-out out/intel.pgm --traj-out out/intel.txt
  rangeslam run --log sim/log.carmen --profile tuned.yaml --map-out out/map.pgm
  rangeslam run --log exp1.dat --format hokuyo --set max_range=4 --map-out out/exp1.pgm
  rangeslam run --log sim/log.carmen --map-out out/map.pgm --tum-out out/traj.tum   # then: evo_traj tum

LOG is CARMEN (FLASER, ROBOTLASER1, ODOM; plain or .gz) or a Hokuyo rover log. MAP.pgm gets a
MAP.yaml beside it (ROS map_server). TRAJ has one `stamp x y theta` line per scan;
TUM the same poses as `stamp x y z qx qy qz qw` (z = 0, rotation about z), what evo reads.
A reading at or beyond the maximum range the log declares is "no return", never a wall
(`rangeslam log-info LOG` shows what the log declares). Exit status 3: scans were refused because
a capacity ran out; the message names the key and a value that fits (or use --size-for-log).
Every run prints a health verdict (ok, suspect, broken) from its own evidence: loop closures the
optimised graph strains, low-score local matches, matching that disagrees with odometry beyond its
noise model (thresholds: the health.* keys, docs/core.md). With --strict the exit status is 4 when
the verdict is not ok.
`rs_run --list-keys` (in build/bin) lists every parameter with its bounds and default.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run SLAM on a log, write the map and trajectory",
                       description="Run the rangeslam core on a recorded log.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log", required=True, help="CARMEN log (plain or .gz) or Hokuyo rover log")
    p.add_argument("--profile", help="parameter profile (any layout), or a shipped one by name (rangeslam profiles)")
    p.add_argument("--algorithm", choices=sorted(ALGORITHMS), help="front-end (default: the profile's, else graph)")
    p.add_argument("--map-out", required=True, help="map PGM path (a YAML is written beside it)")
    p.add_argument("--traj-out", help="trajectory output, one `stamp x y theta` line per scan")
    p.add_argument("--tum-out", help="trajectory in TUM format (`stamp x y z qx qy qz qw`, for evo)")
    p.add_argument("--seed", type=int, help="seed of the core's PRNG")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one parameter")
    p.add_argument("--format", default="auto", choices=["auto", "carmen", "hokuyo"], help="log format")
    p.add_argument("--resolution", type=float, help="map resolution in metres (default: the submaps')")
    p.add_argument("--repeat", type=int, default=1, help="run N times and report the median time")
    p.add_argument("--no-odom", action="store_true", help="ignore the log's odometry")
    p.add_argument("--declared-max-range", type=float, metavar="M",
                   help="readings at or beyond M are no return, whatever the log declares (-1: none); "
                        "by default the log's maximum_range / PARAM robot_front_laser_max is honoured")
    p.add_argument("--size-for-log", action="store_true",
                   help="size capacity.* from a pre-pass over the log (prints the sizes), then map")
    p.add_argument("--strict", action="store_true",
                   help="exit with status 4 when the map-health verdict is suspect or broken")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not Path(args.log).is_file():
        raise InputError(f"log {args.log} " + ("is a directory" if Path(args.log).is_dir() else "does not exist"))
    if args.resolution is not None and not args.resolution > 0:
        raise InputError(f"--resolution must be a positive cell size in metres, got {args.resolution}")
    if args.declared_max_range is not None and not (args.declared_max_range > 0 or args.declared_max_range == -1):
        raise InputError(f"--declared-max-range must be positive (or -1: none), got {args.declared_max_range}")
    params = load_parameters(args.profile) if args.profile else {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            params.update(normalise({key: float(value)}, "--set"))
        except ValueError as exc:
            raise InputError(f"--set {key}: {value!r} is not a number") from exc
    Path(args.map_out).parent.mkdir(parents=True, exist_ok=True)
    if args.traj_out:
        Path(args.traj_out).parent.mkdir(parents=True, exist_ok=True)
    if args.tum_out:
        Path(args.tum_out).parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rangeslam-run-") as tmp:
        traj_out = args.traj_out or (str(Path(tmp) / "traj.txt") if args.tum_out else None)
        result = _run(args, params, traj_out)
    health = result.figures.get("health", "ok")
    if args.strict and health != "ok":
        print(f"rangeslam run: map health is {health} (--strict)")
        return 4
    return 0


def _run(args: argparse.Namespace, params: dict, traj_out: str | None) -> RunResult:
    algorithm = ALGORITHMS[args.algorithm] if args.algorithm else None
    result = run_slam(args.log, map_out=args.map_out, traj_out=traj_out, params=params, seed=args.seed,
                      algorithm=algorithm, fmt=args.format, repeat=args.repeat, resolution=args.resolution,
                      no_odom=args.no_odom, quiet=False, declared_max_range=args.declared_max_range,
                      size_for_log=args.size_for_log)
    print(result.stdout, end="")
    if result.stderr:
        print(result.stderr, end="")
    print(f"map            {result.map_pgm} (+ {result.map_yaml.name})" if result.map_yaml else "")
    if result.trajectory and args.traj_out:
        print(f"trajectory     {result.trajectory}")
    if args.tum_out:
        if not traj_out or not Path(traj_out).is_file():
            raise InputError("the run wrote no trajectory to convert to TUM")
        n = convert_trajectory(traj_out, args.tum_out)
        print(f"tum trajectory {args.tum_out} ({n} poses)")
    return result
