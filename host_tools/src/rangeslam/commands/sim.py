"""`rangeslam sim`: simulate a robot with a LiDAR or an iToF camera and write a CARMEN log with ground truth."""

from __future__ import annotations

import argparse
import time

from ..errors import InputError

EPILOG = """examples:
  rangeslam sim --world procedural:apartment --sensor lidar --out out/apt --seed 1
  rangeslam sim --world procedural:office:7 --sensor itof --itof-fov 80 --furniture --out out/office
  rangeslam sim --world ../shared/data/worlds/simple_rooms.yaml --sensor lidar --duration 300 \\
      --out out/rooms/log.carmen.gz --gyro
  rangeslam sim --world procedural:apartment:3 --sensor itof --param itof.modulation_hz=30e6 \\
      --param odometry.axle_error=0.05 --out out/apt3 --plot

outputs (in OUTDIR, or beside OUT when it ends in .carmen/.log/.gz):
  log.carmen        ROBOTLASER1 lines (poses = ground truth, remissions = amplitude) + ODOM lines
  gt_traj.txt       stamp x y theta per scan (ground truth)
  gt_walls.pgm/yaml walls-only ground-truth map (map_server format)
  world_full.pgm/yaml the simulated world (walls + furniture)
  meta.json         sensor, seed, world, durations, every model parameter
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="simulate a LiDAR / iToF robot and write a CARMEN log with ground truth",
                       description="Simulate a differential-drive robot touring a world with a 2D LiDAR "
                                   "(LD06-like) or an iToF camera; write a CARMEN log, the ground truth "
                                   "trajectory and maps. Same seed, same bytes.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", required=True, metavar="W",
                   help="map_server YAML, or procedural:apartment|office[:SEED[:AREA_M2]] "
                        "(AREA_M2: an office of that floor area, 400-5000)")
    p.add_argument("--sensor", required=True, metavar="lidar|itof", help="sensor model")
    p.add_argument("--out", required=True, metavar="OUTDIR_OR_LOG",
                   help="output directory, or the log path (.carmen, .log, .gz)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="seconds to drive (the tour is repeated back and forth); default: one closed tour")
    p.add_argument("--furniture", action="store_true",
                   help="add furniture to the simulated world (never to gt_walls)")
    p.add_argument("--gyro", action="store_true", help="fuse a gyro (noise + bias) into the odometry")
    p.add_argument("--itof-fov", type=float, default=None, metavar="DEG",
                   help="iToF horizontal field of view in degrees (default 70)")
    p.add_argument("--speed", type=float, default=None, metavar="M/S",
                   help="cruise speed (default 0.45; robots here drive 0.3-0.6)")
    p.add_argument("--param", action="append", default=[], metavar="SECTION.NAME=VALUE",
                   help="override a model parameter (sections lidar, itof, odometry, planner; see meta.json)")
    p.add_argument("--no-return", default="zero", choices=["zero", "max", "max+1"],
                   help="how the log writes a beam without return: 0 (default), maximum_range, or "
                        "maximum_range + 1, as many drivers do (the log declares maximum_range either way)")
    p.add_argument("--amplitude-scale", type=float, default=1.0, metavar="S",
                   help="write amplitudes times S (e.g. 0.001: real-valued remissions as other loggers write)")
    p.add_argument("--plot", action="store_true", help="also write overview.png (world, truth, odometry)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..sim import simulate

    cfg = simulate.SimConfig(world=args.world, sensor=args.sensor, seed=args.seed,
                             duration_s=args.duration, furniture=args.furniture)
    if args.sensor not in simulate.SENSORS:
        raise InputError(f"unknown sensor '{args.sensor}' (choose from {', '.join(simulate.SENSORS)})")
    cfg.odometry.gyro = bool(args.gyro)
    cfg.log_no_return = args.no_return
    if not (args.amplitude_scale > 0.0):
        raise InputError(f"--amplitude-scale must be positive, got {args.amplitude_scale}")
    cfg.log_amplitude_scale = args.amplitude_scale
    if args.itof_fov is not None:
        cfg.itof.fov_deg = args.itof_fov
    if args.speed is not None:
        cfg.planner.cruise_speed_mps = args.speed
    simulate.apply_overrides(cfg, args.param)
    t0 = time.perf_counter()
    res = simulate.run(cfg, args.out, progress=not args.quiet)
    if args.plot:
        from ..sim.plot import overview

        overview(res, res.out_dir / "overview.png")
    if not args.quiet:
        m = res.meta
        print(f"{res.log_path}: {m['scans']} scans, {m['odom_lines']} odometry lines, "
              f"{m['duration_s']:.1f} s, {m['trajectory_length_m']:.1f} m driven, "
              f"odometry off by {m['odometry_final_error_m']:.2f} m at the end "
              f"({time.perf_counter() - t0:.1f} s)")
    return 0
