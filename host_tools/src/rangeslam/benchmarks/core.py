"""`make bench-core`: the graph core on the shared Radish logs.

Per log: scans/s (median of 3 runs, single thread), arena bytes, ATE against the log's reference
poses, and two baselines run in the same process: odometry alone (accuracy) and local SLAM without
loop closure (which splits the time between local matching and loop closure + optimisation).
Also the arena needed for Intel with capacities sized to the log, and how it scales.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from tqdm import tqdm

from ..native import shared_data
from ..profiles.text import load_parameters
from ..slam_runner import run_slam
from ..trajectory import Trajectory, evaluate, load_trajectory, match
from . import ledger

LOGS = ["intel", "aces", "csail", "freiburg-079", "seattle"]
# The profile of these logs' sensor and odometry (one profile for all five, not tuned per log).
PROFILE = Path(__file__).parents[1] / "data" / "profiles" / "radish-sick-lms.yaml"
# Capacities sized to Intel (910 scans): what a robot computer would reserve for this building.
INTEL_SIZED = {"capacity.max_nodes": 1024, "capacity.max_constraints": 4096, "capacity.max_stored_points": 200000}


def ate(traj: Path, log: Path) -> tuple[float, float]:
    """(SLAM ATE rmse, odometry ATE rmse) in metres against the log's reference poses."""
    from ..carmen import read_carmen

    est = load_trajectory(traj)
    carmen = read_carmen(log)
    ref = Trajectory(stamps=carmen.stamps(), poses=carmen.reference_poses("laser"), source=str(log))
    ie, ir = match(est, ref, by="auto")
    slam = evaluate(est.poses[ie], ref.poses[ir])["ate"]["rmse_m"]
    odo_poses, _ = carmen.odometry_poses()
    odo = evaluate(odo_poses[ir], ref.poses[ir])["ate"]["rmse_m"]
    return slam, odo


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.core", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", help="write the table as JSON")
    args = parser.parse_args(argv)
    radish = shared_data() / "radish"
    if not radish.is_dir():
        print(f"bench-core: SKIPPED — no shared Radish logs at {radish}")
        return 0
    profile = load_parameters(PROFILE)
    print(f"profile {PROFILE.name}: {profile}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in tqdm(LOGS, desc="radish logs", unit="log"):
            log = radish / f"{name}-noisy.log.gz"
            if not log.exists():
                print(f"bench-core: {log} missing, skipped")
                continue
            traj = Path(tmp) / f"{name}.txt"
            full = run_slam(log, traj_out=traj, map_out=Path(tmp) / f"{name}.pgm", repeat=args.repeat, params=profile)
            slam_ate, odo_ate = ate(traj, log)
            local = run_slam(log, traj_out=Path(tmp) / f"{name}-local.txt", repeat=args.repeat,
                             params={**profile, "optimize_every_n_nodes": 0})
            local_ate, _ = ate(Path(tmp) / f"{name}-local.txt", log)
            f, lf = full.figures, local.figures
            ledger.record("bench-core", name, "graph", "radish-sick-lms", slam_ate, f)
            ledger.record("bench-core", name, "graph", "radish-sick-lms optimize_every_n_nodes=0", local_ate, lf)
            rows.append({"log": name, "scans": f["scans"], "nodes": f["nodes"], "loop_closures": f["loop_closures"],
                         "scans_per_s": f["scans_per_s"], "wall_s": f["wall_time_s"], "local_wall_s": lf["wall_time_s"],
                         "arena_bytes": f["arena_bytes"], "ate_m": slam_ate, "local_ate_m": local_ate,
                         "odometry_ate_m": odo_ate, "health": f.get("health"), "local_health": lf.get("health")})
        intel = radish / "intel-noisy.log.gz"
        sized = None
        if intel.exists():
            sized = run_slam(intel, traj_out=Path(tmp) / "sized.txt", params={**profile, **INTEL_SIZED}).figures
            sized_ate, _ = ate(Path(tmp) / "sized.txt", intel)
            ledger.record("bench-core", "intel", "graph", ledger.params_tag(INTEL_SIZED, "radish-sick-lms"), sized_ate,
                          sized)
    print("\nrangeslam graph core on the Radish logs (median of %d runs, one thread)" % args.repeat)
    print(f"{'log':14} {'scans':>6} {'loops':>6} {'scans/s':>8} {'local share':>11} {'arena MiB':>9} "
          f"{'ATE m':>7} {'no-loop ATE':>11} {'odometry ATE':>12} {'ATE/odom':>8}")
    for r in rows:
        share = r["local_wall_s"] / r["wall_s"] if r["wall_s"] > 0 else float("nan")
        print(f"{r['log']:14} {r['scans']:6d} {r['loop_closures']:6d} {r['scans_per_s']:8.0f} {share:11.2f} "
              f"{r['arena_bytes'] / 2**20:9.1f} {r['ate_m']:7.3f} {r['local_ate_m']:11.3f} {r['odometry_ate_m']:12.3f} "
              f"{r['ate_m'] / r['odometry_ate_m']:8.3f}")
    print("local share = wall time of local SLAM alone / wall time with loop closure (same process, same log)")
    if sized is not None:
        print(f"\nIntel with capacities sized to the log {INTEL_SIZED}: arena {sized['arena_bytes']} bytes "
              f"({sized['arena_bytes'] / 2**20:.1f} MiB), ATE {sized_ate:.3f} m, {sized['scans_per_s']:.0f} scans/s")
        print("arena scaling: 2 x max_cells_side^2 x 2.7 B (active submaps + pyramids) + 8 B per stored point "
              "+ ~100 B per node + ~700 B per constraint (edge + solver fill) + 32 kB tables; with the likelihood-field "
              "search (recent_scans > 0) also field_cells_side^2 x (1 + levels) B, levels = log2 of the window in cells")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "intel_sized": sized}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
