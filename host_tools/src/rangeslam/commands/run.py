"""`rangeslam run`: map a log with the core."""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..live import LiveView
from ..profiles.keys import ALGORITHMS
from ..profiles.text import load_parameters, normalise
from ..slam_runner import RunResult, run_slam
from ..trajectory import load_trajectory, to_base_link
from ..tum import planar_to_tum, write_tum

EPILOG = """examples:
  rangeslam run --log intel.log.gz --map-out out/intel.pgm --traj-out out/intel.txt
  rangeslam run --log sim/log.carmen --profile tuned.yaml --map-out out/map.pgm
  rangeslam run --log exp1.dat --format hokuyo --set max_range=4 --map-out out/exp1.pgm
  rangeslam run --log sim/log.carmen --map-out out/map.pgm --tum-out out/traj.tum   # then: evo_traj tum
  rangeslam run --log bag.carmen --map-out out/map.png --tum-out out/base.tum --tum-frame base_link \\
      --laser-offset 0.12,0,0
  rangeslam run --log sim/log.carmen --map-out out/map.pgm --live --pace 2   # watch it: http://127.0.0.1:8765/

LOG is CARMEN (FLASER, ROBOTLASER1, ODOM; plain or .gz), a Hokuyo rover log, a capture (.cap) or
raw://DUMP, a serial sensor's bare bytes (the sensor is detected; docs/formats/capture.md). MAP.pgm gets a
MAP.yaml beside it (ROS map_server); a MAP ending in .png is written as a PNG (same grey values).
TRAJ has one `stamp x y theta` line per scan;
TUM the same poses as `stamp x y z qx qy qz qw` (z = 0, rotation about z), what evo reads.
Poses are the laser's (the core tracks the sensor); --tum-frame base_link writes the robot's instead,
laser pose composed with the inverse of the mounting: --laser-offset X,Y,YAW (the laser in the robot
frame, metres and radians), by default the mounting a ROBOTLASER1 log records (laser vs robot pose).
On a terminal a progress bar shows the scans mapped (stderr; never when it is piped or redirected).
--live [PORT] serves a page on http://127.0.0.1:PORT/ (default 8765; 0: any free port) that shows the
map, the trajectory, the loop closures and the health counters as they grow, updated twice a
second; after the run it keeps serving the final state until Ctrl-C (or for --live-hold S).
--pace F maps at F times the log's own speed (1: as recorded), to watch a short log grow
(docs/live-view.md).
A reading at or beyond the maximum range the log declares is "no return", never a wall
(`rangeslam log-info LOG` shows what the log declares). Exit status 3: scans were refused because
a capacity ran out; the message names the key and a value that fits (or use --size-for-log).
Every run prints a health verdict (ok, suspect, broken) from its own evidence: loop closures the
optimised graph strains, low-score local matches, matching that disagrees with odometry beyond its
noise model (thresholds: the health.* keys, docs/core.md). With --strict the exit status is 4 when
the verdict is not ok.
`rs_run --list-keys` lists every parameter with its bounds and default (`rangeslam programs`: where rs_run is).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run SLAM on a log, write the map and trajectory",
                       description="Run the rangeslam core on a recorded log.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log", required=True, help="CARMEN log (plain or .gz), Hokuyo rover log, capture, or raw://DUMP")
    p.add_argument("--profile", help="parameter profile (any layout), or a shipped one by name (rangeslam profiles)")
    p.add_argument("--algorithm", choices=sorted(ALGORITHMS), help="front-end (default: the profile's, else graph)")
    p.add_argument("--map-out", required=True,
                   help="map image path, .pgm or .png (a map_server YAML is written beside it)")
    p.add_argument("--traj-out", help="trajectory output, one `stamp x y theta` line per scan")
    p.add_argument("--tum-out", help="trajectory in TUM format (`stamp x y z qx qy qz qw`, for evo)")
    p.add_argument("--tum-frame", choices=("laser", "base_link"), default="laser",
                   help="frame of the --tum-out poses (default laser; base_link uses --laser-offset)")
    p.add_argument("--laser-offset", metavar="X,Y,YAW",
                   help="laser pose in the robot frame for --tum-frame base_link (default: the log's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar, even on a terminal")
    p.add_argument("--live", type=int, nargs="?", const=8765, metavar="PORT",
                   help="serve a live view of the run on http://127.0.0.1:PORT/ (default 8765; 0: any free port)")
    p.add_argument("--live-hold", type=float, metavar="S",
                   help="with --live: seconds to keep serving after the run (default: until Ctrl-C)")
    p.add_argument("--pace", type=float, metavar="F",
                   help="map at F times the log's own speed (default: as fast as possible)")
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
    # raw://FILE[?baud=..]: a serial port's bare bytes (docs/formats/capture.md)
    log_file = args.log[len("raw://"):].split("?", 1)[0] if args.log.startswith("raw://") else args.log
    if not Path(log_file).is_file():
        raise InputError(f"log {log_file} " + ("is a directory" if Path(log_file).is_dir() else "does not exist"))
    if args.pace is not None and not (args.pace >= 0.0):
        raise InputError(f"--pace must be 0 (as fast as possible) or a positive speed factor, got {args.pace}")
    if args.live is not None and not (0 <= args.live <= 65535):
        raise InputError(f"--live: {args.live} is not a TCP port (0: any free one)")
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
    offset = _laser_offset(args) if args.tum_out and args.tum_frame == "base_link" else None
    with tempfile.TemporaryDirectory(prefix="rangeslam-run-") as tmp:
        traj_out = args.traj_out or (str(Path(tmp) / "traj.txt") if args.tum_out else None)
        result = _run(args, params, traj_out, Path(tmp), offset)
    health = result.figures.get("health", "ok")
    if args.strict and health != "ok":
        print(f"rangeslam run: map health is {health} (--strict)")
        return 4
    return 0


def _laser_offset(args: argparse.Namespace) -> tuple[float, float, float]:
    """--laser-offset, else the median mounting a ROBOTLASER1 log records; InputError when neither."""
    if args.laser_offset:
        parts = args.laser_offset.split(",")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            values = []
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise InputError(f"--laser-offset expects X,Y,YAW (three numbers), got {args.laser_offset!r}")
        return values[0], values[1], values[2]
    from ..carmen import read_carmen

    try:
        offsets = read_carmen(args.log).sensor_offsets()
    except InputError as exc:
        raise InputError(f"--tum-frame base_link: the log gives no laser mounting ({exc}); "
                         "give --laser-offset X,Y,YAW") from None
    if len(offsets) == 0:
        raise InputError("--tum-frame base_link: the log has no scans to take the mounting from; "
                         "give --laser-offset X,Y,YAW")
    x, y, yaw = np.median(offsets, axis=0)
    return float(x), float(y), float(yaw)


class _ProgressBar:
    """tqdm over the scans, created on the first report (the total is rs_run's)."""

    def __init__(self) -> None:
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="scan", desc="mapping", file=sys.stderr, leave=False,
                            dynamic_ncols=True)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _write_png(pgm: Path, png: Path) -> None:
    """The PGM rs_run wrote as a grey PNG, and the YAML beside it naming the PNG."""
    from PIL import Image

    from ..mapserver import read_pgm, read_yaml, write_yaml

    pixels, _ = read_pgm(pgm)
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode="L").save(png, format="PNG")
    meta = read_yaml(pgm.with_suffix(".yaml"))
    write_yaml(png.with_suffix(".yaml"), png.name, meta.resolution, meta.origin, negate=meta.negate,
               occupied_thresh=meta.occupied_thresh, free_thresh=meta.free_thresh)


def _run(args: argparse.Namespace, params: dict, traj_out: str | None, tmp: Path,
         offset: tuple[float, float, float] | None) -> RunResult:
    algorithm = ALGORITHMS[args.algorithm] if args.algorithm else None
    png = Path(args.map_out) if args.map_out.lower().endswith(".png") else None
    map_out = str(tmp / "map.pgm") if png else args.map_out
    bar = _ProgressBar() if sys.stderr.isatty() and not args.no_progress else None
    live = None
    if args.live is not None:
        (tmp / "live").mkdir()
        live = LiveView(tmp / "live", args.live)
        print(f"live view      {live.url}", flush=True)
    try:
        result = run_slam(args.log, map_out=map_out, traj_out=traj_out, params=params, seed=args.seed,
                          algorithm=algorithm, fmt=args.format, repeat=args.repeat, resolution=args.resolution,
                          no_odom=args.no_odom, quiet=False, declared_max_range=args.declared_max_range,
                          size_for_log=args.size_for_log, progress=bar,
                          live_dir=tmp / "live" if live else None, pace=args.pace)
    except BaseException:
        if live is not None:
            live.close()
        raise
    finally:
        if bar is not None:
            bar.close()
    if png and Path(map_out).is_file():
        _write_png(Path(map_out), png)
        result.map_pgm, result.map_yaml = png, png.with_suffix(".yaml")
    print(result.stdout, end="")
    if result.stderr:
        print(result.stderr, end="")
    print(f"map            {result.map_pgm} (+ {result.map_yaml.name})" if result.map_yaml else "")
    if result.trajectory and args.traj_out:
        print(f"trajectory     {result.trajectory}")
    if args.tum_out:
        if not traj_out or not Path(traj_out).is_file():
            raise InputError("the run wrote no trajectory to convert to TUM")
        traj = load_trajectory(traj_out)
        poses = to_base_link(traj.poses, offset) if offset is not None else traj.poses
        write_tum(args.tum_out, planar_to_tum(traj.stamps, poses))
        frame = (f", base_link, laser offset {offset[0]:.3f} {offset[1]:.3f} {offset[2]:.4f}"
                 if offset is not None else "")
        print(f"tum trajectory {args.tum_out} ({len(poses)} poses{frame})")
    if live is not None:
        _hold(live, args.live_hold)
    return result


def _hold(live: LiveView, hold_s: float | None) -> None:
    """Keeps the final state on the live page for hold_s seconds, or until Ctrl-C."""
    print(f"live view      {live.url} shows the final state "
          + (f"for {hold_s:g} s" if hold_s is not None else "until Ctrl-C"), flush=True)
    try:
        if hold_s is None:
            while True:
                time.sleep(3600)
        time.sleep(max(0.0, hold_s))
    except KeyboardInterrupt:
        pass
    finally:
        live.close()
