"""`make bench-baselines`: the core's default profile on simulated logs of the shared worlds.

For every world in ../shared/data/worlds and both sensors (2D LiDAR, 80-degree iToF camera), simulate a
log with ground truth, map it with the default profile, and score the map (aligned symmetric
Chamfer distance against the walls-only ground truth) and the trajectory (ATE). These are the
numbers tune-profile has to beat. Odometry alone is printed beside as the in-process baseline.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from tqdm import tqdm

from ..commands.eval_traj import evaluate_files
from ..evaluation import evaluate_maps
from ..native import shared_data
from ..slam_runner import run_slam
from . import ledger

WORLDS = ["small_house", "simple_rooms", "hospital_section", "cave"]
SENSORS = {"lidar": [], "itof": ["--itof-fov", "80"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.baselines", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=180.0, help="simulated seconds per log")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", help="write the table as JSON")
    args = parser.parse_args(argv)
    worlds = shared_data() / "worlds"
    if not worlds.is_dir():
        print(f"bench-baselines: SKIPPED — no shared worlds at {worlds}")
        return 0
    rows = []
    cases = [(w, s) for w in WORLDS for s in SENSORS if (worlds / f"{w}.yaml").exists()]
    with tempfile.TemporaryDirectory() as tmp:
        for world, sensor in tqdm(cases, desc="worlds x sensors", unit="log"):
            out = Path(tmp) / f"{world}-{sensor}"
            subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", str(worlds / f"{world}.yaml"),
                            "--sensor", sensor, "--out", str(out), "--seed", str(args.seed), "--duration",
                            str(args.duration), "--quiet", *SENSORS[sensor]], check=True)
            run = run_slam(out / "log.carmen", map_out=out / "map.pgm", traj_out=out / "traj.txt")
            ev = evaluate_maps(out / "map.yaml", out / "gt_walls.yaml")
            traj = evaluate_files(str(out / "traj.txt"), str(out / "log.carmen"), ref_frame="laser")
            rows.append({"world": world, "sensor": sensor, "scans": run.figures["scans"],
                         "scans_per_s": run.figures["scans_per_s"], "chamfer_mean_m": ev.chamfer_mean_m,
                         "chamfer_median_m": ev.chamfer_median_m, "ate_m": traj["slam"]["ate"]["rmse_m"],
                         "odometry_ate_m": traj.get("odometry", {}).get("ate", {}).get("rmse_m", float("nan")),
                         "health": run.figures.get("health")})
            ledger.record("bench-baselines", f"{world}-{sensor}", "graph", "defaults", rows[-1]["ate_m"], run.figures)
    print(f"\ndefault profile on simulated logs ({args.duration:.0f} s each, seed {args.seed})")
    print(f"{'world':18} {'sensor':6} {'scans':>6} {'scans/s':>8} {'Chamfer mean cm':>15} {'median cm':>9} "
          f"{'ATE m':>7} {'odometry ATE m':>14}")
    for r in rows:
        print(f"{r['world']:18} {r['sensor']:6} {r['scans']:6d} {r['scans_per_s']:8.0f} "
              f"{r['chamfer_mean_m'] * 100:15.2f} {r['chamfer_median_m'] * 100:9.2f} {r['ate_m']:7.3f} "
              f"{r['odometry_ate_m']:14.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
