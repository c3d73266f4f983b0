"""`make bench-long-drive`: a long day in one building with the default configuration.

Simulates a robot touring a procedural office back and forth (default: 2 hours of 10 Hz scans from
a 360-beam LiDAR), runs the graph front-end with the defaults, and reports whether any scan was
refused, what the graph keeps (nodes, stored points, constraints, and the nodes retired as
redundant), the arena, the speed and the ATE against the simulator's ground truth. The growth of
what is kept over the drive is plotted: it must flatten once the building has been seen. The log
is generated once and cached (--cache).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from ..commands.eval_traj import evaluate_files
from ..slam_runner import run_slam


def simulate(out: Path, world: str, duration_s: float, seed: int, beams: int) -> Path:
    log = out / "log.carmen"
    if log.exists() and (out / "meta.json").exists():
        return log
    out.mkdir(parents=True, exist_ok=True)
    print(f"simulating {duration_s:.0f} s in {world} (seed {seed}, {beams} beams) into {out} ...", flush=True)
    subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", world, "--sensor", "lidar",
                    "--seed", str(seed), "--duration", str(duration_s), "--param", f"lidar.beams={beams}",
                    "--out", str(out), "--quiet"], check=True)
    return log


def plot_growth(growth: list[list[int]], rate_hz: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    minutes = [row[0] / rate_hz / 60.0 for row in growth]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(minutes, [row[1] for row in growth], label="nodes kept")
    ax.plot(minutes, [row[4] for row in growth], label="nodes retired (redundant)", linestyle="--")
    ax.set_xlabel("drive time (min)")
    ax.set_ylabel("nodes")
    ax2 = ax.twinx()
    ax2.plot(minutes, [row[2] / 1e3 for row in growth], color="tab:green", label="stored points (k)")
    ax2.set_ylabel("stored points (thousands)")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="upper left", fontsize=8)
    ax.set_title("What the graph keeps over a long drive (default configuration)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.long_drive", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cache", type=Path, default=Path("build/bench/long-drive"),
                        help="folder for the simulated log (kept between runs) and the outputs")
    parser.add_argument("--world", default="procedural:office:7")
    parser.add_argument("--duration", type=float, default=7200.0, help="simulated seconds (default 2 hours)")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--beams", type=int, default=360)
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)

    out = args.cache / f"{args.world.replace(':', '-')}-{args.duration:.0f}s-seed{args.seed}-{args.beams}b"
    log = simulate(out, args.world, args.duration, args.seed, args.beams)
    traj = out / "slam.txt"
    print("mapping it with the default configuration ...", flush=True)
    run = run_slam(log, traj_out=traj, map_out=out / "map.pgm")
    f = run.figures
    ate = float(evaluate_files(str(traj), str(log))["slam"]["ate"]["rmse_m"])
    meta = json.loads((out / "meta.json").read_text())
    rate = float(meta["sensor_params"]["rate_hz"])
    plot_growth(f["growth"], rate, out / "growth.png")
    half = [row for row in f["growth"] if row[0] >= f["scans"] / 2][0]
    result = {
        "world": args.world, "duration_s": args.duration, "beams": args.beams, "scans": f["scans"],
        "refused": f["refused"], "nodes": f["nodes"], "nodes_retired": f["nodes_retired"],
        "nodes_at_half_time": half[1], "stored_points": f["stored_points"], "constraints": f["constraints"],
        "arena_bytes": f["arena_bytes"], "scans_per_s": f["scans_per_s"], "ate_m": ate, "health": f["health"],
        "trajectory_length_m": meta.get("trajectory_length_m"), "floor_area_m2": meta["world_info"]["floor_area_m2"],
    }
    print(f"\nlong drive: {args.duration / 3600:.1f} h in {args.world} ({result['floor_area_m2']:.0f} m², "
          f"{result['trajectory_length_m']:.0f} m driven), defaults")
    print(f"  scans {f['scans']}, refused {f['refused']}")
    print(f"  kept: {f['nodes']} nodes ({half[1]} at half time), {f['nodes_retired']} retired as redundant; "
          f"{f['stored_points']} stored points, {f['constraints']} constraints")
    print(f"  arena {f['arena_bytes']} bytes ({f['arena_bytes'] / 2**20:.1f} MiB); {f['scans_per_s']:.0f} scans/s")
    print(f"  ATE {ate:.3f} m; health {f['health']}")
    print(f"  growth plot: {out / 'growth.png'}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0 if f["refused"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
