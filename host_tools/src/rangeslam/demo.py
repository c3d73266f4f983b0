"""`make demo`: the main job end to end on data the project generates itself.

Simulates a furnished apartment and an office floor with a 2D LiDAR and an iToF camera, maps each
log with the core, scores the maps against the walls-only ground truth (aligned Chamfer distance)
and the trajectories against the true poses (ATE), and writes map pictures with overlays.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from .commands.eval_traj import evaluate_files
from .evaluation import evaluate_maps
from .evaluation.overlay import write_overlay
from .profiles.text import load_parameters
from .slam_runner import run_slam

CASES = [
    # name, world, sensor, extra simulator arguments, seconds (long enough to visit every room:
    # the Chamfer distance counts unvisited walls too)
    ("apartment-lidar", "procedural:apartment:3", "lidar", [], 240.0),
    ("office-lidar", "procedural:office:2", "lidar", [], 600.0),
    ("apartment-itof", "procedural:apartment:3", "itof", ["--itof-fov", "80"], 240.0),
]

PROFILES = Path(__file__).parent / "data" / "profiles"


def simulate(out: Path, world: str, sensor: str, extra: list[str], duration: float) -> None:
    cmd = [sys.executable, "-m", "rangeslam.cli", "sim", "--world", world, "--sensor", sensor, "--out", str(out),
           "--seed", "1", "--duration", str(duration), "--furniture", "--quiet", *extra]
    subprocess.run(cmd, check=True)


def map_picture(pgm: Path, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    data = pgm.read_bytes()
    header = data.split(b"\n", 4)
    width, height = map(int, header[2].split())
    img = np.frombuffer(header[4][: width * height], dtype=np.uint8).reshape(height, width)
    fig, ax = plt.subplots(figsize=(6, 6 * height / max(width, 1)))
    ax.imshow(img, cmap="gray", vmin=0, vmax=255)
    ax.set_axis_off()
    fig.savefig(png, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="build/demo", help="output folder")
    parser.add_argument("--duration-scale", type=float, default=1.0, help="scale every case's simulated duration")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, world, sensor, extra, seconds in CASES:
        case = out / name
        print(f"[{name}] simulating {world} with a {sensor} ...", flush=True)
        simulate(case, world, sensor, extra, seconds * args.duration_scale)
        params = load_parameters(PROFILES / "itof-80deg.yaml") if sensor == "itof" else {}
        t0 = time.perf_counter()
        run = run_slam(case / "log.carmen", map_out=case / "map.pgm", traj_out=case / "traj.txt", params=params)
        wall = time.perf_counter() - t0
        ev = evaluate_maps(case / "map.yaml", case / "gt_walls.yaml")
        traj = evaluate_files(str(case / "traj.txt"), str(case / "log.carmen"), ref_frame="laser")
        odom_ate = traj.get("odometry", {}).get("ate", {}).get("rmse_m", float("nan"))
        map_picture(case / "map.pgm", case / "map.png")
        write_overlay(case / "overlay.png", ev.gt_points, ev.aligned_map_points,
                      f"{name}: SLAM (blue) vs ground truth (red), Chamfer mean {ev.chamfer_mean_m * 100:.1f} cm")
        fig = run.figures
        rows.append((name, fig["scans"], fig["loop_closures"], fig["scans_per_s"], fig["arena_bytes"],
                     traj["slam"]["ate"]["rmse_m"], ev.chamfer_mean_m, ev.chamfer_median_m, wall, odom_ate))
    print()
    print(f"{'case':18} {'scans':>6} {'loops':>6} {'scans/s':>8} {'arena MiB':>9} {'ATE m':>7} "
          f"{'odometry ATE m':>14} {'Chamfer mean cm':>15} {'median cm':>9}")
    for r in rows:
        print(f"{r[0]:18} {r[1]:6d} {r[2]:6d} {r[3]:8.0f} {r[4] / 2**20:9.1f} {r[5]:7.3f} {r[9]:14.3f} "
              f"{r[6] * 100:15.2f} {r[7] * 100:9.2f}")
    print(f"\nmaps, overlays and trajectories in {out}/<case>/ (map.png, overlay.png, traj.txt)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
